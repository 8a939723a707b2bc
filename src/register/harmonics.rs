//! Real spherical harmonics up to a degree L and the tangent vector fields built from their
//! gradients, the basis of the warp ([`super::warp`]).
//!
//! For a unit point p = (x, y, z) and 0 ≤ m ≤ l,
//!
//! Y_l^m(p) = N_lm Q_l^m(z) C_m(x, y),  Y_l^{−m}(p) = N_lm Q_l^m(z) S_m(x, y)  (m > 0),
//!
//! with C_m + i S_m = (x + i y)^m, Q_l^m = d^m P_l / dz^m (P_l the Legendre polynomial) and
//! N_lm = √((2l+1)/(4π) (l−m)!/(l+m)!), times √2 for m > 0: the orthonormal real harmonics
//! (Y_l^m = P_l^m(cos θ) cos mφ up to N_lm, since P_l^m(z) = (1−z²)^{m/2} Q_l^m(z) and
//! (x + iy)^m = (1−z²)^{m/2} e^{imφ} on the sphere; the Condon–Shortley sign is dropped, which
//! only flips signs of basis functions). The products are polynomials in (x, y, z), so their
//! surface gradient is the tangent projection of the Euclidean one, ∇_S Y = (I − ppᵀ)∇Y, with
//! ∂C_m/∂x = m C_{m−1}, ∂C_m/∂y = −m S_{m−1}, ∂S_m/∂x = m S_{m−1}, ∂S_m/∂y = m C_{m−1} and
//! dQ_l^m/dz = Q_l^{m+1}. No angle is formed, so the poles need no special case.
//!
//! Recurrences (Abramowitz & Stegun 8.5.3 differentiated m times): Q_m^m = (2m−1)!!,
//! Q_{m+1}^m = (2m+1) z Q_m^m, (l−m) Q_l^m = (2l−1) z Q_{l−1}^m − (l+m−1) Q_{l−2}^m.
//!
//! Vector fields (Kurtek, Klassen, Ding, Jacobson, Jacobson, Avison & Gore, "Parameterization-
//! invariant shape comparisons of anatomical surfaces", IEEE TMI 2011, section III-B): for each
//! harmonic of degree l ≥ 1, the gradient field ∇_S Y / √(l(l+1)) and the rotated field
//! p × ∇_S Y / √(l(l+1)); both have unit L² norm on the sphere (∫|∇_S Y|² = l(l+1) ∫Y²), and all
//! 2((L+1)² − 1) = 2L(L+2) of them are L²-orthonormal (Hodge decomposition), so a penalty
//! Σ l(l+1) c² on the coefficients is the H¹ (Dirichlet) norm of the displacement.

/// Number of harmonics of degree ≤ `l_max`: (L+1)².
pub(crate) fn harmonic_count(l_max: usize) -> usize {
    (l_max + 1) * (l_max + 1)
}

/// Number of tangent fields of degree 1..=`l_max`: 2L(L+2).
pub(crate) fn field_count(l_max: usize) -> usize {
    2 * (harmonic_count(l_max) - 1)
}

/// Degree l of every tangent field, in the order of [`fields`].
pub(crate) fn field_degrees(l_max: usize) -> Vec<usize> {
    let mut out = Vec::with_capacity(field_count(l_max));
    for l in 1..=l_max {
        for _ in 0..(2 * l + 1) {
            out.push(l);
            out.push(l);
        }
    }
    out
}

/// Values and Euclidean gradients of every real harmonic of degree ≤ `l_max` at the unit point
/// `p`, ordered by l, then m = 0, 1, −1, 2, −2, ...: `(values, gradients)` pushed into `y` and
/// `g` (cleared first, (L+1)² entries each).
#[allow(clippy::needless_range_loop)] // (l, m) index three tables at once
pub(crate) fn harmonics_into(l_max: usize, p: [f64; 3], y: &mut Vec<f64>, g: &mut Vec<[f64; 3]>) {
    let [x, yy, z] = p;
    let n = l_max + 2;
    // C_m, S_m for m = 0..=l_max.
    let mut c = vec![0.0; n];
    let mut s = vec![0.0; n];
    c[0] = 1.0;
    for m in 1..n {
        c[m] = x * c[m - 1] - yy * s[m - 1];
        s[m] = x * s[m - 1] + yy * c[m - 1];
    }
    // q[m][l] = Q_l^m(z) for l ≥ m (zero below), m up to l_max + 1 for the z-derivative.
    let mut q = vec![vec![0.0; n]; n];
    let mut dfact = 1.0; // (2m−1)!!
    for m in 0..n {
        if m > 0 {
            dfact *= (2 * m - 1) as f64;
        }
        q[m][m] = dfact;
        if m + 1 < n {
            q[m][m + 1] = (2 * m + 1) as f64 * z * dfact;
        }
        for l in (m + 2)..n {
            q[m][l] = ((2 * l - 1) as f64 * z * q[m][l - 1] - (l + m - 1) as f64 * q[m][l - 2])
                / (l - m) as f64;
        }
    }
    y.clear();
    g.clear();
    for l in 0..=l_max {
        for m in 0..=l {
            // (l−m)!/(l+m)! as a product, exact enough for l ≤ 32.
            let mut ratio = 1.0;
            for k in (l - m + 1)..=(l + m) {
                ratio /= k as f64;
            }
            let mut nlm = ((2 * l + 1) as f64 / (4.0 * std::f64::consts::PI) * ratio).sqrt();
            if m > 0 {
                nlm *= std::f64::consts::SQRT_2;
            }
            let qv = q[m][l];
            let dq = if m < l { q[m + 1][l] } else { 0.0 };
            let mf = m as f64;
            let (cm1, sm1) = if m > 0 {
                (c[m - 1], s[m - 1])
            } else {
                (0.0, 0.0)
            };
            // cos part
            y.push(nlm * qv * c[m]);
            g.push([nlm * qv * mf * cm1, -nlm * qv * mf * sm1, nlm * dq * c[m]]);
            if m > 0 {
                y.push(nlm * qv * s[m]);
                g.push([nlm * qv * mf * sm1, nlm * qv * mf * cm1, nlm * dq * s[m]]);
            }
        }
    }
}

/// The 2L(L+2) unit tangent fields of degree 1..=`l_max` at the unit point `p` (see the module
/// documentation), in pairs (gradient field, rotated field) per harmonic, pushed into `out`
/// (cleared first). `y`, `g` are scratch buffers.
pub(crate) fn fields_into(
    l_max: usize,
    p: [f64; 3],
    out: &mut Vec<[f64; 3]>,
    y: &mut Vec<f64>,
    g: &mut Vec<[f64; 3]>,
) {
    harmonics_into(l_max, p, y, g);
    out.clear();
    let mut idx = 1;
    for l in 1..=l_max {
        let inv = 1.0 / ((l * (l + 1)) as f64).sqrt();
        for _ in 0..(2 * l + 1) {
            let e = g[idx];
            let d = e[0] * p[0] + e[1] * p[1] + e[2] * p[2];
            let t = [
                (e[0] - d * p[0]) * inv,
                (e[1] - d * p[1]) * inv,
                (e[2] - d * p[2]) * inv,
            ];
            out.push(t);
            out.push([
                p[1] * t[2] - p[2] * t[1],
                p[2] * t[0] - p[0] * t[2],
                p[0] * t[1] - p[1] * t[0],
            ]);
            idx += 1;
        }
    }
}

/// [`fields_into`] with fresh buffers.
#[cfg(test)]
pub(crate) fn fields(l_max: usize, p: [f64; 3]) -> Vec<[f64; 3]> {
    let (mut out, mut y, mut g) = (Vec::new(), Vec::new(), Vec::new());
    fields_into(l_max, p, &mut out, &mut y, &mut g);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sphere::icosphere::icosphere;

    /// Quadrature over a level-5 icosphere (vertex areas ≈ 4π/#V) checks orthonormality of the
    /// harmonics and of the tangent fields to the quadrature's accuracy.
    #[test]
    fn orthonormal_on_the_sphere() {
        let k = icosphere(5).unwrap();
        let pts = k.positions();
        // Quadrature weights: a third of the spherical area of every incident triangle (K's
        // vertices are not equally spaced: equal weights are off by 1e-2 on these products; these
        // weights reach 1.3e-5 at level 5 up to degree 4).
        let mut wv = vec![0.0; pts.len()];
        for f in k.faces() {
            let a = crate::sphere::spherical::signed_area(
                pts[f[0] as usize],
                pts[f[1] as usize],
                pts[f[2] as usize],
            );
            for &v in f {
                wv[v as usize] += a / 3.0;
            }
        }
        let l_max = 4;
        let nh = harmonic_count(l_max);
        let nf = field_count(l_max);
        let mut gram_h = vec![0.0; nh * nh];
        let mut gram_f = vec![0.0; nf * nf];
        let (mut y, mut g) = (Vec::new(), Vec::new());
        for (&p, &w) in pts.iter().zip(&wv) {
            harmonics_into(l_max, p, &mut y, &mut g);
            let f = fields(l_max, p);
            for i in 0..nh {
                for j in 0..nh {
                    gram_h[i * nh + j] += w * y[i] * y[j];
                }
            }
            for i in 0..nf {
                for j in 0..nf {
                    let d = f[i][0] * f[j][0] + f[i][1] * f[j][1] + f[i][2] * f[j][2];
                    gram_f[i * nf + j] += w * d;
                }
            }
        }
        for i in 0..nh {
            for j in 0..nh {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!(
                    (gram_h[i * nh + j] - e).abs() < 1e-4,
                    "Y {i} {j}: {}",
                    gram_h[i * nh + j]
                );
            }
        }
        for i in 0..nf {
            for j in 0..nf {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((gram_f[i * nf + j] - e).abs() < 1e-4, "field {i} {j}");
            }
        }
    }

    /// The Euclidean gradients match central differences of the values.
    #[test]
    fn gradients_match_finite_differences() {
        let p = [0.3, -0.5, 0.81];
        let (mut y0, mut g0) = (Vec::new(), Vec::new());
        harmonics_into(6, p, &mut y0, &mut g0);
        let h = 1e-6;
        for d in 0..3 {
            let (mut yp, mut ym, mut gg) = (Vec::new(), Vec::new(), Vec::new());
            let mut pp = p;
            pp[d] += h;
            harmonics_into(6, pp, &mut yp, &mut gg);
            let mut pm = p;
            pm[d] -= h;
            harmonics_into(6, pm, &mut ym, &mut gg);
            for i in 0..y0.len() {
                let fd = (yp[i] - ym[i]) / (2.0 * h);
                assert!((fd - g0[i][d]).abs() < 1e-6 * (1.0 + fd.abs()), "{i} {d}");
            }
        }
    }
}
