//! Remesh-aware terms of the parametrization objective: what a surface's remesh over the common
//! icosphere K looks like depends on where the map puts K's uniformly spread points, which the
//! symmetric `log²` energy alone does not weigh.
//!
//! Two measures of the remesh are targeted (measured in `docs/parametrization-quality.md`):
//!
//! - **Slivers.** A K triangle that falls inside one spherical triangle pulls back by the affine
//!   inverse of that triangle's Jacobian K (singular values σ1 ≥ σ2, anisotropy r = σ1/σ2), so
//!   the smallest angle of the remesh triangle is bounded below by a function of r alone: an
//!   equilateral triangle keeps a min angle ≥ 5° up to r ≈ 13, ≥ 10° up to r ≈ 6.6 (worst
//!   orientation). K's points are uniform on the sphere, so the share of remesh slivers is the
//!   share of the *sphere's* area covered by anisotropic triangles, not of the surface's area
//!   (which weights the energy) nor of the triangle count (which weights the Γ/γ guard). The
//!   predicted sliver share of a map is
//!   `S = Σ_T (A_T / A) d_T s(x_T)`, with `A_T` the surface area of T (the surface scaled to
//!   A = 4π), `d_T = σ1σ2` its area ratio (so `A_T d_T` is its flattened sphere area),
//!   `t = f/(2d) = (r + 1/r)/2`, `x = max(0, t/t_k − 1)` the excess over the knee
//!   `t_k = (τ_k + 1/τ_k)/2`, and `s(x) = x²/(1 + x²)` a smooth step from 0 to 1 (C¹ at the knee,
//!   half-way at t = 2 t_k, i.e. r ≈ 2 τ_k). A triangle far past the knee counts once, however
//!   anisotropic: a long thin part (a hammer's handle) that must stay anisotropic is not pushed
//!   at any price, while triangles near the knee are.
//! - **Sampling density.** The remesh's distance to the surface (Hausdorff) is set by the
//!   spacing of K's points on the surface, `h/σ2` in the worst direction (h = K's spacing on the
//!   sphere), where the surface bends. The L2 stretch of the sphere → surface map,
//!   `(1/σ1² + 1/σ2²)/2 = f/(2d²)` (Sander, Snyder, Gortler & Hoppe 2001, "Texture mapping
//!   progressive meshes"; the energy Praun & Hoppe 2003, "Spherical parametrization and
//!   remeshing", minimize), is the mean squared spacing; weighting it by a measure of the local
//!   curvature, as Sander, Gortler, Snyder & Hoppe (2002, "Signal-specialized parametrization")
//!   weight stretch by a signal, spends sphere area where the surface bends and takes it from
//!   flat parts. The feature term is `F = Σ_T (A_T / A) w_T (f/(2d²) − 1)`, with `w_T` the mean
//!   of its corners' [`feature_weights`].
//!
//! The objective minimized is `E + μ F + 2 λ √(S + ε)` (E the energy, μ =
//! [`RemeshTerms::feature_weight`], λ = [`RemeshTerms::sliver_weight`], ε =
//! [`RemeshTerms::sliver_epsilon`]): the square root makes the price of one more sliver
//! high when a map has few (`λ/√ε` at S = 0) and low when a shape inevitably has many, so one
//! setting drives the slivers of a bunny to zero without spending a hammer's energy on its
//! handle. It is minimized by majorize–minimize: at the start of each level (and before each
//! run of insertions) the concave `2λ√(S + ε)` is replaced by its tangent `π S + const` at the
//! current S, `π = λ/√(S + ε)` (the *price*, [`price`]), an upper bound that touches it there, so
//! every descent step on the per-face objective `E + μF + πS` also lowers the true objective.
//! Within a level the objective is a sum over faces of functions of their three vertices, as
//! before: insertion batches, colour classes and the exact flip test are unchanged, and the
//! price, a single number fixed for a whole level, keeps the result independent of the thread
//! count.
//!
//! The reported energy ([`super::LevelStats::energy`], [`super::MapMetrics`]) is always the pure
//! energy, without these terms or the guard.
//!
//! Costs (measured in `docs/parametrization-quality.md`): the curvature κ is extrinsic, so two
//! poses of one shape get different weights where a joint bends, and their maps agree less than
//! the log² maps do. Intrinsic weights (the Gaussian curvature) cost more energy and agreed
//! little better. And a near-isotropic map of a shape with a
//! continuous symmetry (a surface of revolution) is nearly equivariant under it, so the
//! alignment of two such maps is ambiguous about that rotation (it reports so).

use super::flatten::{invariants, Flatten, SurfaceFrame};
use super::Scalar;
use crate::mesh::connectivity::Connectivity;
use crate::mesh::geometry::{cross, dot, norm, sub, triangle_cross, vertex_normals};
use crate::mesh::Mesh;
use crate::options::{require, OptionError};
use serde::{Deserialize, Serialize};

/// Exponent p of the curvature ratio in [`feature_weights`]: `w_v ∝ (κ_v / κ̄)^p`. With p = 2 the
/// term concentrates on the most curved parts (tips, creases), where the Hausdorff distance is
/// taken, and a crease, which p = 1 under-weights (p = 1, 2, 3 compared in docs/results.md,
/// "Measurements behind the defaults").
pub(crate) const FEATURE_POWER: i32 = 2;

/// Weights of the remesh-aware terms (see the module docs), with their defaults. Every default
/// was chosen on `paper/bunny_hr`, `paper/spot_hr`, `family/sumner_horse_closed/horse_ref` and
/// `hard/hammer` remeshed over K level 6 (`sphereshape ablate --remesh-level 6 --remesh-terms
/// ...`, the other settings at their defaults; the figures are in
/// `docs/parametrization-quality.md`, against the Praun–Hoppe map's remesh; the settings one
/// step from each default are compared in docs/results.md, "Measurements behind the
/// defaults").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RemeshTerms {
    /// Weight μ of the curvature-weighted stretch F. Default 0.06: a smaller Hausdorff distance
    /// than the Praun–Hoppe map's on the four meshes while the log² energy stays below that
    /// map's (docs/parametrization-quality.md, "Why the remesh-aware defaults").
    pub feature_weight: f64,
    /// Weight λ of the sliver share, in units of the energy (`2λ√(S + ε)`). Default 0.4: fewer
    /// remesh slivers than the Praun–Hoppe map at a lower log² energy on the meshes measured
    /// (hammer's thin handle is the limit on both counts).
    pub sliver_weight: f64,
    /// Knee τ_k of the sliver step on Γ/γ. Default 8: below the ≈ 13 where the affine pullback of
    /// an equilateral triangle first has a 5° angle, since K triangles straddling a bend lose a
    /// few degrees more.
    pub sliver_knee: f64,
    /// ε of `√(S + ε)`: the price at S = 0 is λ/√ε. Default 0.005 (a share of 0.5 %).
    pub sliver_epsilon: f64,
}

impl Default for RemeshTerms {
    fn default() -> Self {
        RemeshTerms {
            feature_weight: 0.06,
            sliver_weight: 0.4,
            sliver_knee: 8.0,
            sliver_epsilon: 0.005,
        }
    }
}

impl RemeshTerms {
    /// Parses a specification: `none` (no remesh terms: the pure energy), `on`
    /// ([`RemeshTerms::default`]), or `key=value` pairs joined by `:` overriding the defaults,
    /// keys `feature`, `sliver`, `knee`, `epsilon` (e.g. `feature=0.03:knee=10`).
    #[cfg_attr(not(feature = "cli"), allow(dead_code))]
    pub(crate) fn parse_spec(s: &str) -> Result<Option<RemeshTerms>, OptionError> {
        let s = s.trim();
        if s == "none" {
            return Ok(None);
        }
        let mut t = RemeshTerms::default();
        if s == "on" {
            return Ok(Some(t));
        }
        let bad = |why: &str| OptionError::new("remesh_terms", format!("{s:?}"), why);
        for kv in s.split(':') {
            let (k, v) = kv
                .split_once('=')
                .ok_or_else(|| bad("expected none, on or key=value[:key=value...]"))?;
            let v: f64 = v
                .trim()
                .parse()
                .map_err(|_| bad(&format!("`{v}` is not a number")))?;
            match k.trim() {
                "feature" => t.feature_weight = v,
                "sliver" => t.sliver_weight = v,
                "knee" => t.sliver_knee = v,
                "epsilon" => t.sliver_epsilon = v,
                other => {
                    return Err(bad(&format!(
                        "unknown key `{other}` (feature, sliver, knee, epsilon)"
                    )))
                }
            }
        }
        t.validate()?;
        Ok(Some(t))
    }

    /// The specification [`RemeshTerms::parse_spec`] reads back: `on`, or the keys that
    /// differ from the defaults.
    pub(crate) fn spec(&self) -> String {
        let d = RemeshTerms::default();
        let mut parts = Vec::new();
        for (key, v, dv) in [
            ("feature", self.feature_weight, d.feature_weight),
            ("sliver", self.sliver_weight, d.sliver_weight),
            ("knee", self.sliver_knee, d.sliver_knee),
            ("epsilon", self.sliver_epsilon, d.sliver_epsilon),
        ] {
            if v != dv {
                parts.push(format!("{key}={v}"));
            }
        }
        if parts.is_empty() {
            "on".into()
        } else {
            parts.join(":")
        }
    }

    /// Rejects out-of-range weights: μ and λ finite and ≥ 0, the knee finite and > 1, ε finite
    /// and > 0.
    pub fn validate(&self) -> Result<(), OptionError> {
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        require(
            nonneg(self.feature_weight),
            "remesh.feature_weight",
            self.feature_weight,
            "must be finite and ≥ 0",
        )?;
        require(
            nonneg(self.sliver_weight),
            "remesh.sliver_weight",
            self.sliver_weight,
            "must be finite and ≥ 0",
        )?;
        require(
            self.sliver_knee.is_finite() && self.sliver_knee > 1.0,
            "remesh.sliver_knee",
            self.sliver_knee,
            "must be finite and > 1",
        )?;
        require(
            self.sliver_epsilon.is_finite() && self.sliver_epsilon > 0.0,
            "remesh.sliver_epsilon",
            self.sliver_epsilon,
            "must be finite and > 0",
        )
    }

    /// `t_k = (τ_k + 1/τ_k)/2` of the knee.
    pub(crate) fn knee_t(&self) -> f64 {
        0.5 * (self.sliver_knee + 1.0 / self.sliver_knee)
    }
}

/// Per-vertex curvature weights of `mesh` (#V values, area-weighted mean 1): with `n_v` the
/// area-weighted vertex normal, `θ_v` the largest angle between `n_v` and the normal of a face at
/// v (atan2 of cross and dot) and `ℓ_v` the mean length of the edges at v, `κ_v = θ_v / ℓ_v` (a
/// curvature: at a smooth point θ ≈ κ ℓ / 2; at a crease θ is half the dihedral turn, so creases
/// and tips weigh most), and `w_v = (κ_v / κ̄)^p` with p = [`FEATURE_POWER`], rescaled so that
/// `Σ a_v w_v = Σ a_v` (a_v a third of the area of the faces at v; κ̄ the a-weighted mean of
/// κ). Invariant under scaling and rigid motions of the mesh. A vertex with a non-finite κ
/// (zero-length edges) gets weight 0; if no vertex has a positive finite κ (impossible for a
/// closed surface) every weight is 1.
pub(crate) fn feature_weights(mesh: &Mesh) -> Vec<f64> {
    let x = mesh.positions();
    let normals = vertex_normals(mesh);
    let nv = mesh.num_vertices();
    let mut theta = vec![0.0f64; nv];
    let mut edge_sum = vec![0.0f64; nv];
    let mut edge_count = vec![0u32; nv];
    let mut vertex_area = vec![0.0f64; nv];
    for f in mesh.faces() {
        let c = triangle_cross(x[f[0] as usize], x[f[1] as usize], x[f[2] as usize]);
        let twice_area = norm(c);
        let n = c.map(|t| t / twice_area);
        for k in 0..3 {
            let v = f[k] as usize;
            let nn = normals[v];
            theta[v] = theta[v].max(norm(cross(nn, n)).atan2(dot(nn, n)));
            // In a closed manifold every edge at v leaves v (as v → next corner) in exactly one
            // of its two faces, so this visits each edge at v once.
            edge_sum[v] += norm(sub(x[f[(k + 1) % 3] as usize], x[v]));
            edge_count[v] += 1;
            vertex_area[v] += twice_area / 6.0;
        }
    }
    let kappa: Vec<f64> = (0..nv)
        .map(|v| {
            let k = theta[v] * edge_count[v] as f64 / edge_sum[v];
            if k.is_finite() {
                k
            } else {
                0.0
            }
        })
        .collect();
    let total_area: f64 = vertex_area.iter().sum();
    let mean = |w: &[f64]| w.iter().zip(&vertex_area).map(|(a, b)| a * b).sum::<f64>() / total_area;
    let k_mean = mean(&kappa);
    if !(k_mean > 0.0 && k_mean.is_finite()) {
        return vec![1.0; nv];
    }
    let mut w: Vec<f64> = kappa
        .iter()
        .map(|k| (k / k_mean).powi(FEATURE_POWER))
        .collect();
    let w_mean = mean(&w);
    for t in &mut w {
        *t /= w_mean;
    }
    w
}

/// The sliver step `s(x) = x²/(1 + x²)` of `x = t/t_k − 1` for `t > t_k`, else 0 (see the
/// module docs).
#[inline(always)]
pub(crate) fn sliver_step<D: Scalar>(t: D, t_knee: f64) -> D {
    if t.re() > t_knee {
        let x = t * (1.0 / t_knee) - 1.0;
        let x2 = x * x;
        x2 / (x2 + 1.0)
    } else {
        D::cst(0.0)
    }
}

/// The predicted sliver share `S = Σ_T (A_T / A) d_T s(x_T)` over the faces `live` of the
/// current map (`frames` of the level, scaled to total area A = 4π, indexed by face slot), summed
/// in the order of `live` (deterministic).
pub(crate) fn sliver_share(
    conn: &Connectivity,
    sphere: &[[f64; 3]],
    frames: &[SurfaceFrame],
    live: &[u32],
    flatten: Flatten,
    t_knee: f64,
) -> f64 {
    let (mut sum, mut area) = (0.0, 0.0);
    for &f in live {
        let s = &frames[f as usize];
        let p = conn.face(f).map(|v| sphere[v as usize]);
        let (ff, d): (f64, f64) = invariants(p, s, flatten);
        sum += s.area * d * sliver_step(ff / (2.0 * d), t_knee);
        area += s.area;
    }
    sum / area
}

/// The price `π = λ / √(S + ε)` of the sliver share at share `share` (the slope of `2λ√(S + ε)`).
pub(crate) fn price(terms: &RemeshTerms, share: f64) -> f64 {
    terms.sliver_weight / (share.max(0.0) + terms.sliver_epsilon).sqrt()
}

/// The remesh terms of one level: per-vertex weights, μ, the knee and the level's price.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Active<'a> {
    /// [`feature_weights`] by vertex.
    pub weights: &'a [f64],
    /// μ.
    pub feature_weight: f64,
    /// `t_k` of the knee.
    pub t_knee: f64,
    /// The price π of the level.
    pub price: f64,
}

impl Active<'_> {
    /// The per-area density added to the energy density of a face with invariants `(f, d)` and
    /// corners `c`: `μ w_T (f/(2d²) − 1) + π d s(x)`, with `w_T` the mean corner weight.
    #[inline(always)]
    pub(crate) fn density<D: Scalar>(&self, f: D, d: D, c: [u32; 3]) -> D {
        let w = (self.weights[c[0] as usize]
            + self.weights[c[1] as usize]
            + self.weights[c[2] as usize])
            * (1.0 / 3.0);
        let mut e = (f / (d * d * 2.0) - 1.0) * (self.feature_weight * w);
        let t = f / (d * 2.0);
        if t.re() > self.t_knee {
            e += d * sliver_step(t, self.t_knee) * self.price;
        }
        e
    }
}

/// The remesh terms prepared for one mesh: its weights and the options.
#[derive(Debug, Clone)]
pub(crate) struct Prepared {
    /// [`feature_weights`] of the input mesh (levels of the coarse-to-fine schedule use the
    /// same vertices, so the same weights).
    pub weights: Vec<f64>,
    /// The options.
    pub terms: RemeshTerms,
}

impl Prepared {
    /// Weights of `mesh` under `terms`.
    pub(crate) fn new(mesh: &Mesh, terms: RemeshTerms) -> Self {
        Prepared {
            weights: feature_weights(mesh),
            terms,
        }
    }

    /// The price of the map `sphere` on the faces `live` (see [`price`], [`sliver_share`]).
    pub(crate) fn price_at(
        &self,
        conn: &Connectivity,
        sphere: &[[f64; 3]],
        frames: &[SurfaceFrame],
        live: &[u32],
        flatten: Flatten,
    ) -> f64 {
        let s = sliver_share(conn, sphere, frames, live, flatten, self.terms.knee_t());
        price(&self.terms, s)
    }

    /// The terms of a level with price `price`.
    pub(crate) fn active(&self, price: f64) -> Active<'_> {
        Active {
            weights: &self.weights,
            feature_weight: self.terms.feature_weight,
            t_knee: self.terms.knee_t(),
            price,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_round_trips_and_rejects_garbage() {
        assert_eq!(RemeshTerms::parse_spec("none"), Ok(None));
        assert_eq!(
            RemeshTerms::parse_spec("on"),
            Ok(Some(RemeshTerms::default()))
        );
        let t = RemeshTerms::parse_spec("feature=0.03:knee=10")
            .unwrap()
            .unwrap();
        assert_eq!(t.feature_weight, 0.03);
        assert_eq!(t.sliver_knee, 10.0);
        assert_eq!(t.sliver_weight, RemeshTerms::default().sliver_weight);
        assert_eq!(t.spec(), "feature=0.03:knee=10");
        assert_eq!(RemeshTerms::parse_spec(&t.spec()), Ok(Some(t)));
        assert_eq!(RemeshTerms::default().spec(), "on");
        for bad in ["feature", "feature=x", "colour=1", ""] {
            assert!(RemeshTerms::parse_spec(bad).is_err(), "{bad}");
        }
        assert!(RemeshTerms::parse_spec("knee=1").is_err());
        let mut t = RemeshTerms::default();
        assert!(t.validate().is_ok());
        t.sliver_knee = 1.0;
        assert_eq!(t.validate().unwrap_err().option, "remesh.sliver_knee");
        t = RemeshTerms {
            sliver_epsilon: 0.0,
            ..Default::default()
        };
        assert!(t.validate().is_err());
        t = RemeshTerms {
            feature_weight: f64::NAN,
            ..Default::default()
        };
        assert!(t.validate().is_err());
        // Partial JSON takes the defaults for the missing keys; unknown keys are refused.
        let j: RemeshTerms = serde_json::from_str(r#"{"sliver_knee": 9.0}"#).unwrap();
        assert_eq!(j.sliver_knee, 9.0);
        assert_eq!(j.feature_weight, RemeshTerms::default().feature_weight);
        assert!(serde_json::from_str::<RemeshTerms>(r#"{"knee": 9.0}"#).is_err());
    }

    #[test]
    fn sliver_step_is_c1_at_the_knee_and_saturates() {
        use crate::optim::dual::HyperDual2;
        let tk = 0.5 * (8.0 + 1.0 / 8.0);
        assert_eq!(sliver_step(tk * 0.999, tk), 0.0);
        assert_eq!(sliver_step(tk, tk), 0.0);
        // Value and slope vanish at the knee from above (C¹): s ≈ (t/t_k − 1)² there.
        let just_above = HyperDual2::var(tk * (1.0 + 1e-6), 0);
        let s = sliver_step(just_above, tk);
        assert!(s.v < 1e-11 && s.g[0].abs() < 1e-5 / tk, "{s:?}");
        // Half-way at t = 2 t_k, and bounded by 1.
        assert!((sliver_step(2.0 * tk, tk) - 0.5).abs() < 1e-15);
        assert!(sliver_step(1e6 * tk, tk) < 1.0 && sliver_step(1e6 * tk, tk) > 0.999);
    }

    #[test]
    fn price_falls_with_the_share() {
        let t = RemeshTerms::default();
        let p0 = price(&t, 0.0);
        assert!((p0 - t.sliver_weight / t.sliver_epsilon.sqrt()).abs() < 1e-12);
        assert!(price(&t, 0.3) < p0 / 7.0);
        // The price is the slope of 2λ√(S + ε).
        let g = |s: f64| 2.0 * t.sliver_weight * (s + t.sliver_epsilon).sqrt();
        let h = 1e-7;
        assert!(((g(0.1 + h) - g(0.1 - h)) / (2.0 * h) - price(&t, 0.1)).abs() < 1e-6);
    }

    #[test]
    fn feature_weights_have_mean_one_and_follow_curvature() {
        // A stretched icosphere (ellipsoid 3:1:1): the pointed ends curve most.
        let k = crate::sphere::icosphere::icosphere(3).unwrap();
        let m = k
            .with_positions(
                k.positions()
                    .iter()
                    .map(|p| [3.0 * p[0], p[1], p[2]])
                    .collect(),
            )
            .unwrap();
        let w = feature_weights(&m);
        assert_eq!(w.len(), m.num_vertices());
        assert!(w.iter().all(|&t| t >= 0.0 && t.is_finite()));
        // Area-weighted mean 1.
        let x = m.positions();
        let mut a = vec![0.0; m.num_vertices()];
        for f in m.faces() {
            let ar = norm(triangle_cross(
                x[f[0] as usize],
                x[f[1] as usize],
                x[f[2] as usize],
            )) / 6.0;
            for &v in f {
                a[v as usize] += ar;
            }
        }
        let mean = w.iter().zip(&a).map(|(p, q)| p * q).sum::<f64>() / a.iter().sum::<f64>();
        assert!((mean - 1.0).abs() < 1e-12, "{mean}");
        // The tip (largest x) weighs more than a point on the waist (x = 0).
        let tip = (0..x.len())
            .max_by(|&i, &j| x[i][0].total_cmp(&x[j][0]))
            .unwrap();
        let waist = (0..x.len())
            .min_by(|&i, &j| x[i][0].abs().total_cmp(&x[j][0].abs()))
            .unwrap();
        assert!(w[tip] > 4.0 * w[waist], "{} {}", w[tip], w[waist]);
        // Scale invariance.
        let big = m
            .with_positions(x.iter().map(|p| p.map(|t| 7.5 * t)).collect())
            .unwrap();
        let wb = feature_weights(&big);
        assert!(w
            .iter()
            .zip(&wb)
            .all(|(p, q)| (p - q).abs() <= 1e-12 * p.max(1.0)));
    }
}
