//! Log and exp maps on the pre-shape sphere and shape-space geodesics.
//!
//! On the unit sphere of centred `n by 3` arrays (Kendall 1984; Dryden & Mardia 1998):
//!
//! * `exp_P(v) = cos‖v‖ P + (sin‖v‖/‖v‖) v` for `v` tangent at `P` (centred, `⟨v, P⟩ = 0`);
//! * `log_P(Q) = (ρ/sin ρ)(Q − cP)` with `c = ⟨P, Q⟩`, `ρ = atan2(‖Q − cP‖, c)`;
//! * after optimal alignment `Q̂` of `Q` onto `P`, `Λ(t) = cos(ρt) P + sin(ρt) (Q̂ − cP)/‖Q̂ − cP‖`,
//!   `t ∈ [0, 1]`, is the shape-space geodesic (it is horizontal: `P Q̂ᵀ` is symmetric), and
//!   `log_P(Q̂)` is the horizontal lift of the shape-space log.
//!
//! `sin x / x` and `x / sin x` use their Taylor series below `1e-4` so that both are
//! smooth through 0 (no 0/0) and `log_P(exp_P(εv)) = εv` to rounding for tiny `ε`.

use super::align::{fit_raw, Alignment, Group};
use super::preshape::{
    centroid_norm, check_finite, check_len, check_preshape, inner, mat_vec, norm, PRESHAPE_TOL,
};
use super::KendallError;
use rayon::prelude::*;
use serde::Serialize;

/// Below this argument `sin x / x` and `x / sin x` use three Taylor terms: the first omitted term
/// is `x⁶/5040 < 2e-28`, far below rounding, while above it the direct quotient is accurate to
/// a few ulps.
pub(crate) const SERIES_BELOW: f64 = 1e-4;

/// A log is refused (as antipodal) when `c < 0` and `‖Q − cP‖` is below this: the direction
/// `(Q − cP)/‖Q − cP‖` then carries a relative error above `1e-8` from the rounding of `Q − cP`.
pub(crate) const CUT_LOCUS_RESIDUAL: f64 = 1e-8;

/// `sin x / x`, smooth through 0.
pub(crate) fn sinc(x: f64) -> f64 {
    if x.abs() < SERIES_BELOW {
        let x2 = x * x;
        1.0 - x2 / 6.0 + x2 * x2 / 120.0
    } else {
        x.sin() / x
    }
}

/// `x / sin x`, smooth through 0 (for `|x| < π`).
pub(crate) fn x_over_sin(x: f64) -> f64 {
    if x.abs() < SERIES_BELOW {
        let x2 = x * x;
        1.0 + x2 / 6.0 + 7.0 * x2 * x2 / 360.0
    } else {
        x / x.sin()
    }
}

/// Reject a non-finite geodesic parameter.
fn check_t(t: f64) -> Result<(), KendallError> {
    if !t.is_finite() {
        return Err(crate::options::OptionError::new("t", t, "must be finite").into());
    }
    Ok(())
}

/// Shape-space geodesic between two configurations, from [`geodesic`]:
/// `Λ(t) = cos(ρt) P + sin(ρt) U` with `U = (Q̂ − cP)/‖Q̂ − cP‖`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Geodesic {
    /// Group the alignment was computed in.
    pub group: Group,
    /// `Λ(0) = P`, the pre-shape of the first configuration (`n by 3`).
    pub start: Vec<[f64; 3]>,
    /// Unit tangent `U` at `P` (`n by 3`); all zeros when `Q̂ = P` (constant path).
    pub direction: Vec<[f64; 3]>,
    /// Length `ρ` of the geodesic (the Riemannian distance).
    pub rho: f64,
    /// The alignment of the second configuration onto the first.
    pub alignment: Alignment,
}

impl Geodesic {
    /// `Λ(t)` (`n by 3`), a pre-shape. `t = 0` gives `P` exactly and `t = 1` gives `Q̂` to rounding;
    /// values outside `[0, 1]` extrapolate along the great circle (minimising only up to `ρt ≤ π/2`).
    /// Error: [`KendallError::Option`] for a non-finite `t`.
    pub fn point(&self, t: f64) -> Result<Vec<[f64; 3]>, KendallError> {
        check_t(t)?;
        Ok(self.eval(t))
    }

    /// [`Geodesic::point`] into a caller-provided `n by 3` buffer (no allocation). Errors:
    /// [`KendallError::Option`] for a non-finite `t`, [`KendallError::SizeMismatch`]
    /// (`shape = 0`) for a buffer of the wrong length.
    pub fn point_into(&self, t: f64, out: &mut [[f64; 3]]) -> Result<(), KendallError> {
        check_t(t)?;
        check_len(self.start.len(), out.len(), 0)?;
        if t == 0.0 {
            out.copy_from_slice(&self.start);
            return Ok(());
        }
        let (s, c) = (self.rho * t).sin_cos();
        for ((o, p), u) in out.iter_mut().zip(&self.start).zip(&self.direction) {
            for k in 0..3 {
                o[k] = c * p[k] + s * u[k];
            }
        }
        Ok(())
    }

    /// `count` equally spaced frames `Λ(k/(count − 1))`, `k = 0..count` (`Λ(0)` alone for
    /// `count = 1`, nothing for 0), each `n by 3`.
    pub fn frames(&self, count: usize) -> Vec<Vec<[f64; 3]>> {
        let denom = count.saturating_sub(1).max(1) as f64;
        // In parallel: for 40,962-point clouds the cost is mostly first-touch page faults of
        // the fresh frames, which two cores absorb twice as fast.
        (0..count)
            .into_par_iter()
            .map(|k| self.eval(k as f64 / denom))
            .collect()
    }

    /// `Λ(t)` for a finite `t`, built by one pass (no zero-fill of the output first).
    fn eval(&self, t: f64) -> Vec<[f64; 3]> {
        if t == 0.0 {
            return self.start.clone();
        }
        let (s, c) = (self.rho * t).sin_cos();
        self.start
            .iter()
            .zip(&self.direction)
            .map(|(p, u)| {
                [
                    c * p[0] + s * u[0],
                    c * p[1] + s * u[1],
                    c * p[2] + s * u[2],
                ]
            })
            .collect()
    }
}

/// Geodesic in shape space from configuration `p` to configuration `q` (`n by 3` each):
/// pre-shapes, optimal alignment `Q̂` of `q` onto `P` in `group`, and
/// `Λ(t) = cos(ρt) P + sin(ρt) (Q̂ − cP)/‖Q̂ − cP‖`, the constant path when `Q̂ = P`.
///
/// Errors (`shape` 0 for `p`, 1 for `q`): [`KendallError::Empty`], [`KendallError::NonFinite`],
/// [`KendallError::Degenerate`], [`KendallError::SizeMismatch`].
pub fn geodesic(p: &[[f64; 3]], q: &[[f64; 3]], group: Group) -> Result<Geodesic, KendallError> {
    let (f, np, nq) = fit_raw(p, q, group)?;
    let start: Vec<[f64; 3]> = p.iter().map(|x| f.tx.apply(x)).collect();
    let c = f.cos();
    // The residual is exactly 0 only for identical inputs; then the path is constant.
    let inv = if f.residual > 0.0 && p != q {
        1.0 / f.residual
    } else {
        0.0
    };
    let direction = start
        .iter()
        .zip(q)
        .map(|(pp, y)| {
            let e = mat_vec(&f.fit.rotation, &f.ty.apply(y));
            [
                (e[0] - c * pp[0]) * inv,
                (e[1] - c * pp[1]) * inv,
                (e[2] - c * pp[2]) * inv,
            ]
        })
        .collect();
    let rho = if inv == 0.0 { 0.0 } else { f.rho };
    Ok(Geodesic {
        group,
        start,
        direction,
        rho,
        alignment: f.to_alignment(group, np, nq),
    })
}

/// Shape-space log: the tangent vector `log_P(Q̂) = (ρ/sin ρ)(Q̂ − cP)` at the pre-shape `P` of
/// configuration `p`, with `Q̂` the alignment of configuration `q` onto `P` in `group` (`n by 3`
/// each). Its norm is `ρ`; it is horizontal, so `exp_map(&preshape(p)?, &v)` gives `Q̂`.
/// Errors as [`geodesic`].
pub fn log_aligned(
    p: &[[f64; 3]],
    q: &[[f64; 3]],
    group: Group,
) -> Result<Vec<[f64; 3]>, KendallError> {
    let (f, _, _) = fit_raw(p, q, group)?;
    if p == q {
        return Ok(vec![[0.0; 3]; p.len()]);
    }
    let c = f.cos();
    let k = x_over_sin(f.rho);
    Ok(p.iter()
        .zip(q)
        .map(|(x, y)| {
            let d = f.tx.apply(x);
            let e = mat_vec(&f.fit.rotation, &f.ty.apply(y));
            [
                k * (e[0] - c * d[0]),
                k * (e[1] - c * d[1]),
                k * (e[2] - c * d[2]),
            ]
        })
        .collect())
}

/// Sphere log at pre-shape `p` of pre-shape `q` (`n by 3`, no alignment):
/// `log_P(Q) = (ρ/sin ρ)(Q − cP)`, `c = ⟨P, Q⟩`, `ρ = atan2(‖Q − cP‖, c)`; exactly 0 for `Q = P`.
///
/// Errors: [`KendallError::NotPreShape`] (either input off the sphere by more than
/// `PRESHAPE_TOL`; `shape` 0 or 1), [`KendallError::SizeMismatch`], [`KendallError::CutLocus`]
/// for `Q ≈ −P` (`c < 0` and `‖Q − cP‖ < 1e-8`), where the log is undefined.
pub fn log_map(p: &[[f64; 3]], q: &[[f64; 3]]) -> Result<Vec<[f64; 3]>, KendallError> {
    check_preshape(p, 0)?;
    check_preshape(q, 1)?;
    check_len(p.len(), q.len(), 1)?;
    if p == q {
        return Ok(vec![[0.0; 3]; p.len()]);
    }
    let c = inner(p, q);
    let w: Vec<[f64; 3]> = p
        .iter()
        .zip(q)
        .map(|(a, b)| [b[0] - c * a[0], b[1] - c * a[1], b[2] - c * a[2]])
        .collect();
    let s = norm(&w);
    if c < 0.0 && s < CUT_LOCUS_RESIDUAL {
        return Err(KendallError::CutLocus {
            cos: c,
            residual: s,
        });
    }
    let k = x_over_sin(s.atan2(c));
    Ok(w.into_iter()
        .map(|x| [k * x[0], k * x[1], k * x[2]])
        .collect())
}

/// Sphere exp at pre-shape `p` of tangent vector `v` (`n by 3` each):
/// `exp_P(v) = cos‖v‖ P + (sin‖v‖/‖v‖) v`; `exp_P(0) = P` exactly.
///
/// Errors: [`KendallError::NotPreShape`] for `p` (`shape = 0`); [`KendallError::NonFinite`],
/// [`KendallError::Empty`], [`KendallError::SizeMismatch`] for `v` (`shape = 1`);
/// [`KendallError::NotTangent`] when `v` has a centroid or a component along `P` larger than
/// `PRESHAPE_TOL` × `max(1, ‖v‖)`.
pub fn exp_map(p: &[[f64; 3]], v: &[[f64; 3]]) -> Result<Vec<[f64; 3]>, KendallError> {
    check_preshape(p, 0)?;
    check_finite(v, 1)?;
    check_len(p.len(), v.len(), 1)?;
    let theta = norm(v);
    let cn = centroid_norm(v);
    let ip = inner(p, v);
    let tol = PRESHAPE_TOL * theta.max(1.0);
    if cn.is_nan() || ip.is_nan() || cn > tol || ip.abs() > tol {
        return Err(KendallError::NotTangent {
            shape: 1,
            centroid_norm: cn,
            inner: ip,
        });
    }
    Ok(exp_unchecked(p, v, theta))
}

/// `exp_P(v)` without checks, given `θ = ‖v‖`.
pub(crate) fn exp_unchecked(p: &[[f64; 3]], v: &[[f64; 3]], theta: f64) -> Vec<[f64; 3]> {
    if theta == 0.0 {
        return p.to_vec();
    }
    let (c, k) = (theta.cos(), sinc(theta));
    p.iter()
        .zip(v)
        .map(|(a, b)| {
            [
                c * a[0] + k * b[0],
                c * a[1] + k * b[1],
                c * a[2] + k * b[2],
            ]
        })
        .collect()
}
