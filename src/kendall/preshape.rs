//! Pre-shapes: centred, unit-norm configurations, and the streaming kernels shared by the other
//! files.
//!
//! The pre-shape of an `n by 3` configuration `X` is `P = (X − 1 x̄ᵀ) / ‖X − 1 x̄ᵀ‖_F`, a point of
//! the unit sphere `S^{3n-4}` of centred arrays (Kendall 1984; Dryden & Mardia 1998).
//!
//! The kernels scale every cloud by a power of two before squaring (exact, so no digit is lost)
//! so that coordinates anywhere in the f64 range neither overflow nor underflow, and they sum in
//! blocks of 256 points so that the rounding error of a sum grows like `256 + n/256`
//! instead of `n`.

use super::KendallError;
use serde::Serialize;

/// Tolerance for accepting a cloud as a pre-shape (and a vector as tangent) in the functions that
/// require one ([`crate::kendall::exp_map`], [`crate::kendall::log_map`]): `1e-10` on the centroid
/// norm (times `√n`) and on `|‖P‖_F − 1|`.
///
/// [`preshape`] output is within ~`1e-15` of both; `1e-10` accepts pre-shapes that went through
/// arithmetic (sums of geodesic points, file round trips in f64) while still rejecting raw
/// configurations, whose norm is almost never 1 to ten digits.
pub(crate) const PRESHAPE_TOL: f64 = 1e-10;

/// A cloud is degenerate when its RMS distance to the centroid is at most this fraction of its
/// largest coordinate magnitude. Centring rounds each coordinate to about `1.1e-16` of that
/// magnitude, so below `1e-12` fewer than four significant digits of the shape survive: the points
/// are equal to working precision.
pub(crate) const DEGENERATE_REL: f64 = 1e-12;

/// Number of points summed into local accumulators before they are added to the totals
/// (blocked summation). 256 points keep the local sums short while the block loop still
/// vectorises; any value from 64 to 4096 gives the same accuracy within a factor 2.
pub(crate) const BLOCK: usize = 256;

/// How a configuration was mapped to its pre-shape: `P = (X − 1 centroidᵀ) / size`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Normalization {
    /// Centroid `x̄ = (1/n) Σ xᵢ` of the configuration.
    pub centroid: [f64; 3],
    /// Centroid size `‖X − 1 x̄ᵀ‖_F`.
    pub size: f64,
}

/// Per-point affine map `pᵢ = a·xᵢ − b` that turns raw coordinates into (scaled, centred)
/// coordinates inside the kernels without materialising them.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Affine {
    pub a: f64,
    pub b: [f64; 3],
}

impl Affine {
    /// The identity, for clouds that already are pre-shapes.
    pub(crate) const IDENTITY: Affine = Affine {
        a: 1.0,
        b: [0.0; 3],
    };

    /// The map followed by division by `s`. Every pre-shape map is built by this one function so
    /// that the same cloud gives bitwise the same pre-shape on every path.
    pub(crate) fn divided(self, s: f64) -> Affine {
        Affine {
            a: self.a / s,
            b: [self.b[0] / s, self.b[1] / s, self.b[2] / s],
        }
    }

    #[inline(always)]
    pub(crate) fn apply(&self, x: &[f64; 3]) -> [f64; 3] {
        [
            self.a * x[0] - self.b[0],
            self.a * x[1] - self.b[1],
            self.a * x[2] - self.b[2],
        ]
    }
}

/// Result of the first pass over a raw cloud.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Scan {
    /// Power of two with `max|x|·scale` in `[0.5, 1)` (or up to 4 for `|x|` near `f64::MAX`).
    pub scale: f64,
    /// Centroid of the scaled cloud.
    pub centroid: [f64; 3],
    /// Largest scaled coordinate magnitude.
    pub max_scaled: f64,
}

impl Scan {
    /// The map to scaled, centred coordinates.
    pub(crate) fn centring(self) -> Affine {
        Affine {
            a: self.scale,
            b: self.centroid,
        }
    }

    /// The map to the pre-shape, given the centred size of the scaled cloud.
    pub(crate) fn to_preshape(self, scaled_size: f64) -> Affine {
        self.centring().divided(scaled_size)
    }

    /// Normalization in the caller's units.
    pub(crate) fn normalization(self, scaled_size: f64) -> Normalization {
        let inv = 1.0 / self.scale;
        Normalization {
            centroid: [
                self.centroid[0] * inv,
                self.centroid[1] * inv,
                self.centroid[2] * inv,
            ],
            size: scaled_size * inv,
        }
    }

    /// Reject a cloud whose centred size is at the rounding level (see [`DEGENERATE_REL`]).
    pub(crate) fn check_size(
        &self,
        scaled_size: f64,
        n: usize,
        shape: usize,
    ) -> Result<(), KendallError> {
        // A NaN size is rejected too.
        if scaled_size.is_nan()
            || scaled_size <= DEGENERATE_REL * (n as f64).sqrt() * self.max_scaled
        {
            return Err(KendallError::Degenerate { shape, points: n });
        }
        Ok(())
    }
}

/// Power of two `s` with `m·s` in `[0.5, 1)` for a normal `m > 0`. Multiplying by it is exact,
/// unlike dividing by `m`.
fn pow2_scale(m: f64) -> f64 {
    let biased = ((m.to_bits() >> 52) & 0x7ff) as i64;
    // m ∈ [2^(e-1), 2^e) with e = biased − 1022; the wanted scale is 2^(−e), whose biased exponent
    // is 1023 − e. Clamping to the normal range only matters for |x| ≥ 2^1022, where m·s ends up
    // in [1, 4): still far from overflow in the sums of squares.
    let scale_biased = (1023 - (biased - 1022)).clamp(1, 2046) as u64;
    f64::from_bits(scale_biased << 52)
}

/// Locate the first non-finite coordinate (the slow path after a fast check failed).
fn non_finite_error(x: &[[f64; 3]], shape: usize) -> KendallError {
    for (point, p) in x.iter().enumerate() {
        for (coord, &value) in p.iter().enumerate() {
            if !value.is_finite() {
                return KendallError::NonFinite {
                    shape,
                    point,
                    coord,
                    value,
                };
            }
        }
    }
    // Unreachable when called after a failed check; kept total rather than panicking.
    KendallError::Empty { shape }
}

/// One branch-free pass: `(Σ xᵢ, max |x|, all finite)`. Non-finite values are detected by
/// accumulating `v · 0`, which is NaN exactly for NaN and ±∞; four lanes of independent
/// accumulators let the loop vectorise (a per-value `is_finite` branch was 7× slower).
fn sum_max_finite(x: &[[f64; 3]]) -> ([f64; 3], f64, bool) {
    let mut sum = [0.0f64; 3];
    let mut mx = [0.0f64; 4];
    let mut flag = [0.0f64; 4];
    for block in x.chunks(BLOCK) {
        let mut s = [[0.0f64; 3]; 4];
        let chunks = block.chunks_exact(4);
        let rest = chunks.remainder();
        for c in chunks {
            for l in 0..4 {
                for k in 0..3 {
                    let v = c[l][k];
                    s[l][k] += v;
                    flag[l] += v * 0.0;
                    let a = v.abs();
                    mx[l] = if a > mx[l] { a } else { mx[l] };
                }
            }
        }
        for p in rest {
            for k in 0..3 {
                s[0][k] += p[k];
                flag[0] += p[k] * 0.0;
                mx[0] = mx[0].max(p[k].abs());
            }
        }
        for k in 0..3 {
            sum[k] += (s[0][k] + s[1][k]) + (s[2][k] + s[3][k]);
        }
    }
    let finite = flag.iter().all(|f| !f.is_nan());
    (sum, mx[0].max(mx[1]).max(mx[2].max(mx[3])), finite)
}

/// First pass: validation (non-empty, finite), power-of-two scale and centroid.
pub(crate) fn scan(x: &[[f64; 3]], shape: usize) -> Result<Scan, KendallError> {
    if x.is_empty() {
        return Err(KendallError::Empty { shape });
    }
    let (mut sum, max_abs, finite) = sum_max_finite(x);
    if !finite {
        return Err(non_finite_error(x, shape));
    }
    // Below the smallest normal number a cloud cannot carry any shape information; this also
    // covers the all-zero cloud.
    if max_abs < f64::MIN_POSITIVE {
        return Err(KendallError::Degenerate {
            shape,
            points: x.len(),
        });
    }
    let scale = pow2_scale(max_abs);
    if sum.iter().all(|s| s.is_finite()) {
        // Scaling by a power of two is exact, so this equals the sum of the scaled points.
        sum = sum.map(|s| s * scale);
    } else {
        // The raw sum overflowed (|x| near f64::MAX): sum the scaled points instead.
        sum = [0.0; 3];
        for p in x {
            for k in 0..3 {
                sum[k] += p[k] * scale;
            }
        }
    }
    let inv_n = 1.0 / x.len() as f64;
    Ok(Scan {
        scale,
        centroid: sum.map(|s| s * inv_n),
        max_scaled: max_abs * scale,
    })
}

/// `Σ ‖a·xᵢ − b‖²`, blocked, two lanes: the same summation order as the norms in
/// [`cross_cov`], so that a cloud's size, and hence its pre-shape, is bitwise the same whichever
/// pass computed it.
pub(crate) fn sum_sq(x: &[[f64; 3]], t: Affine) -> f64 {
    let mut total = 0.0;
    for block in x.chunks(BLOCK) {
        let mut s = [0.0f64; 2];
        let chunks = block.chunks_exact(2);
        let rest = chunks.remainder();
        for c in chunks {
            for l in 0..2 {
                let d = t.apply(&c[l]);
                s[l] += d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            }
        }
        for p in rest {
            let d = t.apply(p);
            s[0] += d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        }
        total += s[0] + s[1];
    }
    total
}

/// Accumulate one point pair into the eleven cross-covariance sums of lane `s`.
#[inline(always)]
fn cc_point(s: &mut [f64; 11], d: [f64; 3], e: [f64; 3]) {
    s[0] += d[0] * e[0];
    s[1] += d[0] * e[1];
    s[2] += d[0] * e[2];
    s[3] += d[1] * e[0];
    s[4] += d[1] * e[1];
    s[5] += d[1] * e[2];
    s[6] += d[2] * e[0];
    s[7] += d[2] * e[1];
    s[8] += d[2] * e[2];
    s[9] += d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    s[10] += e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
}

/// One fused pass over two clouds: the cross-covariance `M = Σ dᵢ eᵢᵀ` (row-major 3 × 3) of the
/// mapped points `dᵢ = tx(xᵢ)`, `eᵢ = ty(yᵢ)`, and the squared norms `Σ‖dᵢ‖²`, `Σ‖eᵢ‖²`.
/// Two lanes of eleven accumulators (measured fastest of 1, 2 and 4 lanes). The caller
/// guarantees equal lengths.
pub(crate) fn cross_cov(
    x: &[[f64; 3]],
    tx: Affine,
    y: &[[f64; 3]],
    ty: Affine,
) -> ([[f64; 3]; 3], f64, f64) {
    let mut m = [0.0f64; 11];
    for (bx, by) in x.chunks(BLOCK).zip(y.chunks(BLOCK)) {
        let mut s = [[0.0f64; 11]; 2];
        let (cx, cy) = (bx.chunks_exact(2), by.chunks_exact(2));
        let (rx, ry) = (cx.remainder(), cy.remainder());
        for (p, q) in cx.zip(cy) {
            cc_point(&mut s[0], tx.apply(&p[0]), ty.apply(&q[0]));
            cc_point(&mut s[1], tx.apply(&p[1]), ty.apply(&q[1]));
        }
        for (p, q) in rx.iter().zip(ry) {
            cc_point(&mut s[0], tx.apply(p), ty.apply(q));
        }
        for k in 0..11 {
            m[k] += s[0][k] + s[1][k];
        }
    }
    (
        [[m[0], m[1], m[2]], [m[3], m[4], m[5]], [m[6], m[7], m[8]]],
        m[9],
        m[10],
    )
}

/// `R·v` for a row-major 3 × 3 matrix.
#[inline(always)]
pub(crate) fn mat_vec(r: &[[f64; 3]; 3], v: &[f64; 3]) -> [f64; 3] {
    [
        r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
        r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
        r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2],
    ]
}

/// `Σ ‖R eᵢ − c dᵢ‖²` with `dᵢ = tx(xᵢ)`, `eᵢ = ty(yᵢ)`: the squared residual `‖Q̂ − cP‖²`
/// computed point by point. Forming it as `1 − c²` instead would cancel catastrophically for
/// nearby shapes, which is exactly the arccos problem.
///
/// The maps are folded into one affine expression per point, `wᵢ = A yᵢ − γ xᵢ − β` with
/// `A = a_y R`, `γ = c a_x`, `β = R b_y − c b_x`, which halves the work; its rounding is of the
/// same order as centring first (both subtract the centroid once per coordinate).
pub(crate) fn residual_sq(
    x: &[[f64; 3]],
    tx: Affine,
    y: &[[f64; 3]],
    ty: Affine,
    r: &[[f64; 3]; 3],
    c: f64,
) -> f64 {
    let a = r.map(|row| row.map(|v| v * ty.a));
    let g = c * tx.a;
    let rb = mat_vec(r, &ty.b);
    let beta = [
        rb[0] - c * tx.b[0],
        rb[1] - c * tx.b[1],
        rb[2] - c * tx.b[2],
    ];
    let point = |p: &[f64; 3], q: &[f64; 3]| -> f64 {
        let w0 = a[0][0] * q[0] + a[0][1] * q[1] + a[0][2] * q[2] - g * p[0] - beta[0];
        let w1 = a[1][0] * q[0] + a[1][1] * q[1] + a[1][2] * q[2] - g * p[1] - beta[1];
        let w2 = a[2][0] * q[0] + a[2][1] * q[1] + a[2][2] * q[2] - g * p[2] - beta[2];
        w0 * w0 + w1 * w1 + w2 * w2
    };
    pair_sum(x, y, point)
}

/// `Σᵢ point(xᵢ, yᵢ)` over two clouds of equal length (the caller guarantees it): blocks of
/// [`BLOCK`] points, four lanes of independent accumulators within a block (the remainder on lane
/// 0), lanes added as `(s₀ + s₁) + (s₂ + s₃)` and blocks in order, so the summation order is
/// fixed whatever `point` computes.
#[inline(always)]
fn pair_sum(x: &[[f64; 3]], y: &[[f64; 3]], point: impl Fn(&[f64; 3], &[f64; 3]) -> f64) -> f64 {
    let mut total = 0.0;
    for (bx, by) in x.chunks(BLOCK).zip(y.chunks(BLOCK)) {
        let mut s = [0.0f64; 4];
        let (cx, cy) = (bx.chunks_exact(4), by.chunks_exact(4));
        let (rx, ry) = (cx.remainder(), cy.remainder());
        for (p, q) in cx.zip(cy) {
            for l in 0..4 {
                s[l] += point(&p[l], &q[l]);
            }
        }
        for (p, q) in rx.iter().zip(ry) {
            s[0] += point(p, q);
        }
        total += (s[0] + s[1]) + (s[2] + s[3]);
    }
    total
}

/// Frobenius inner product `⟨X, Y⟩ = Σᵢ xᵢ·yᵢ`, blocked, four lanes. The caller guarantees equal
/// lengths.
pub(crate) fn inner(x: &[[f64; 3]], y: &[[f64; 3]]) -> f64 {
    pair_sum(x, y, |p, q| p[0] * q[0] + p[1] * q[1] + p[2] * q[2])
}

/// Frobenius norm.
pub(crate) fn norm(x: &[[f64; 3]]) -> f64 {
    sum_sq(x, Affine::IDENTITY).sqrt()
}

/// `√n · ‖(1/n) Σ xᵢ‖`, the norm of the centroid component of `x` (the part that leaves the
/// space of centred arrays).
pub(crate) fn centroid_norm(x: &[[f64; 3]]) -> f64 {
    let (sum, _, _) = sum_max_finite(x);
    (sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]).sqrt() / (x.len() as f64).sqrt()
}

/// Validate a raw cloud and return its scan and the centred size of the scaled cloud.
pub(crate) fn scan_and_size(x: &[[f64; 3]], shape: usize) -> Result<(Scan, f64), KendallError> {
    let s = scan(x, shape)?;
    let size = sum_sq(x, s.centring()).sqrt();
    s.check_size(size, x.len(), shape)?;
    Ok((s, size))
}

/// Check that two clouds have the same number of points (cloud `shape` against `expected`).
pub(crate) fn check_len(expected: usize, got: usize, shape: usize) -> Result<(), KendallError> {
    if expected != got {
        return Err(KendallError::SizeMismatch {
            shape,
            expected,
            got,
        });
    }
    Ok(())
}

/// Pre-shape of an `n by 3` configuration: centred, scaled to unit Frobenius norm.
///
/// `P = (X − 1 x̄ᵀ) / ‖X − 1 x̄ᵀ‖_F` (Dryden & Mardia 1998). The result is centred and of unit
/// norm to about `1e-15`. Errors: [`KendallError::Empty`], [`KendallError::NonFinite`] (NaN or
/// infinite coordinate, with its indices) and [`KendallError::Degenerate`] (all points equal to
/// working precision), each with `shape = 0`.
pub fn preshape(x: &[[f64; 3]]) -> Result<Vec<[f64; 3]>, KendallError> {
    let (s, size) = scan_and_size(x, 0)?;
    let t = s.to_preshape(size);
    Ok(x.iter().map(|p| t.apply(p)).collect())
}

/// Centroid and centroid size of an `n by 3` configuration, i.e. how [`preshape`] maps it:
/// `P = (X − 1 centroidᵀ) / size`. Same errors as [`preshape`].
pub fn normalization(x: &[[f64; 3]]) -> Result<Normalization, KendallError> {
    let (s, size) = scan_and_size(x, 0)?;
    Ok(s.normalization(size))
}

/// Check that an `n by 3` cloud is a pre-shape: finite, centroid norm (times `√n`) and
/// `|‖P‖_F − 1|` both at most [`PRESHAPE_TOL`]. `shape` is the index reported in the error.
pub(crate) fn check_preshape(p: &[[f64; 3]], shape: usize) -> Result<(), KendallError> {
    check_finite(p, shape)?;
    let c = centroid_norm(p);
    let nrm = norm(p);
    if c.is_nan() || nrm.is_nan() || c > PRESHAPE_TOL || (nrm - 1.0).abs() > PRESHAPE_TOL {
        return Err(KendallError::NotPreShape {
            shape,
            centroid_norm: c,
            norm: nrm,
        });
    }
    Ok(())
}

/// Reject empty clouds and non-finite coordinates.
pub(crate) fn check_finite(x: &[[f64; 3]], shape: usize) -> Result<(), KendallError> {
    if x.is_empty() {
        return Err(KendallError::Empty { shape });
    }
    if !sum_max_finite(x).2 {
        return Err(non_finite_error(x, shape));
    }
    Ok(())
}
