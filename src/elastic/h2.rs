//! The discrete H² metric `G_q(h, h)` on a triangulation, the discrete path energy of a path of
//! shapes, and the path energy's exact gradient (hand-written reverse mode).
//!
//! **Formula** (docs/elastic.md, from Su, Bauer, Preston, Laga & Klassen, JMIV 2020, and
//! Hartman, Sukurdeep, Klassen, Charon & Bauer, IJCV 2023). Per face with `e1 = q_j − q_i`,
//! `e2 = q_k − q_i`, `d1 = h_j − h_i`, `d2 = h_k − h_i`, `g = [e_r·e_s]`, `D = det g`,
//! `B = [e_r·d_s]`, `σ = g22 B11 − g12 (B12 + B21) + g11 B22` (`= D tr(g⁻¹B)`),
//! `δ = B11 B22 − ((B12 + B21)/2)²`, `β = (B12 − B21)/2`, `c_s = (e1 × e2)·d_s` and
//! `τ = g22 c1² − 2 g12 c1 c2 + g11 c2²`, the first-order terms `a_f (a1|A_m|² + b1|A_+|² +
//! c1|A_⊥|² + d1|A_0|²)` are
//!
//! `f = (a1 + b1) σ²/(4 D^{3/2}) − a1 δ/√D + d1 β²/√D + c1 τ/(2 D^{3/2})`,
//!
//! the zeroth order term is `a0 Σ_v m_v |h_v|²` with the lumped area `m_v = Σ_{f∋v} √D_f/6`,
//! and the second-order term `a2 Σ_v |(L h)_v|²/m_v` with the cotangent Laplacian, whose
//! per-face cotangents are `cot_i = g12/√D`, `cot_j = (g11 − g12)/√D`,
//! `cot_k = (g22 − g12)/√D`. The path energy of `q_0 … q_{T−1}` is
//! `E = (T − 1) Σ_i G_{(q_i + q_{i+1})/2}(q_{i+1} − q_i)`.
//!
//! **Why by hand.** The gradient is the reverse-mode derivative of the scalar chain above (σ,
//! δ, β, τ, D → g, B, c → edge vectors): about 330 flops per face and step for energy and
//! gradient together, against 18 forward passes of 18-component dual numbers (the crate's
//! [`crate::optim::dual`] types) for the same result. The finite-difference test below checks
//! it to 1e-7 relative, and `validation/elastic_check.py` checks the energy against a numpy
//! reference written from the formulas to 1e-10.
//!
//! **Cost and determinism.** Each step of the path is one pass over the vertices (areas and
//! `L h`) and one over the faces (energy and adjoints), `O(#F)`; steps run in parallel, each into
//! its own buffers, and are summed in step order, so results are bitwise the same for any
//! thread count.

use super::coefficients::Coefficients;
use crate::mesh::geometry::{cross, dot, sub};
use rayon::prelude::*;

type V3 = [f64; 3];

#[inline(always)]
fn axpy(y: &mut V3, a: f64, x: V3) {
    y[0] += a * x[0];
    y[1] += a * x[1];
    y[2] += a * x[2];
}

/// Per-face Gram entries and `D` of the base triangle.
#[inline(always)]
fn gram(e1: V3, e2: V3) -> (f64, f64, f64, f64) {
    let (g11, g12, g22) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
    (g11, g12, g22, g11 * g22 - g12 * g12)
}

/// One step's quantities: the metric at `base` applied to `h` (`#V by 3` each).
struct Step<'a> {
    base: &'a [V3],
    h: &'a [V3],
}

/// Pass 1 of [`step_energy`]: the lumped vertex areas `m` (a third of each face's area,
/// `√D/2`, to each corner) and, for the Laplacian term (`second`), `y = L h` with the cotangent
/// Laplacian `L` of `base` (unnormalized: `m` divides later). `None` when a face has no area.
fn areas_and_laplacian(
    base: &[V3],
    h: &[V3],
    faces: &[[u32; 3]],
    second: bool,
) -> Option<(Vec<f64>, Vec<V3>)> {
    let n = base.len();
    let mut m = vec![0.0; n];
    let mut y = if second {
        vec![[0.0; 3]; n]
    } else {
        Vec::new()
    };
    for f in faces {
        let [i, j, k] = f.map(|v| v as usize);
        let (e1, e2) = (sub(base[j], base[i]), sub(base[k], base[i]));
        let (g11, g12, g22, d) = gram(e1, e2);
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let sd = d.sqrt();
        let third = sd / 6.0;
        m[i] += third;
        m[j] += third;
        m[k] += third;
        if second {
            let w = 0.5 / sd;
            // Edge jk opposite i, ki opposite j, ij opposite k.
            for (u, v, cot) in [(j, k, g12), (k, i, g11 - g12), (i, j, g22 - g12)] {
                let duv = sub(h[v], h[u]);
                axpy(&mut y[u], w * cot, duv);
                axpy(&mut y[v], -w * cot, duv);
            }
        }
    }
    Some((m, y))
}

/// The adjoints one face of [`step_energy`] accumulates into: of `D`, of the Gram entries
/// `g11, g12, g22` and of `h` at its three corners.
struct Adjoints<'a> {
    d: &'a mut f64,
    g: [&'a mut f64; 3],
    h: &'a mut [V3; 3],
}

/// The Laplacian term's adjoints on the face `corner` (`i, j, k`) with Gram entries `gram`
/// and `(√D, D^{3/2})`, from `ybar = ∂E/∂y`: `y_u += w cot (h_v − h_u)`, `y_v −= w cot (h_v −
/// h_u)`, `w = 1/(2√D)`; edge jk is opposite i, ki opposite j, ij opposite k.
fn laplacian_adjoint(
    corner: [usize; 3],
    (g11, g12, g22): (f64, f64, f64),
    (sd, d32): (f64, f64),
    h: &[V3],
    ybar: &[V3],
    adj: &mut Adjoints,
) {
    let w = 0.5 / sd;
    for (lu, lv, which) in [(1usize, 2usize, 0usize), (2, 0, 1), (0, 1, 2)] {
        let (u, v) = (corner[lu], corner[lv]);
        let cot = [g12, g11 - g12, g22 - g12][which];
        let duv = sub(h[v], h[u]);
        let yd = sub(ybar[u], ybar[v]);
        // ∂E/∂(w cot), then through w = 1/(2√D) and the cotangent's numerator.
        let wcb = dot(yd, duv);
        let cotb = w * wcb;
        *adj.d += -0.25 * cot * wcb / d32;
        match which {
            0 => *adj.g[1] += cotb,
            1 => {
                *adj.g[0] += cotb;
                *adj.g[1] -= cotb;
            }
            _ => {
                *adj.g[2] += cotb;
                *adj.g[1] -= cotb;
            }
        }
        let t = w * cot;
        axpy(&mut adj.h[lv], t, yd);
        axpy(&mut adj.h[lu], -t, yd);
    }
}

/// The vertex terms of [`step_energy`]: `Σ_v a0 m_v |h_v|² + a2 |y_v|²/m_v` over the lumped
/// areas `m` and `y = L h` (pass 1), and with `gh` (`∂/∂h`, added into) their adjoints of `m`
/// and `y` for pass 2 (empty without a gradient).
fn vertex_terms(
    h: &[V3],
    (m, y): (&[f64], &[V3]),
    c: &Coefficients,
    mut gh: Option<&mut [V3]>,
) -> (f64, Vec<f64>, Vec<V3>) {
    let n = h.len();
    let second = c.a2 > 0.0;
    let with_grad = gh.is_some();
    let mut energy = 0.0;
    let (mut mbar, mut ybar) = if with_grad {
        (
            vec![0.0; n],
            if second {
                vec![[0.0; 3]; n]
            } else {
                Vec::new()
            },
        )
    } else {
        (Vec::new(), Vec::new())
    };
    for v in 0..n {
        let hh = dot(h[v], h[v]);
        energy += c.a0 * m[v] * hh;
        if second {
            let yy = dot(y[v], y[v]);
            energy += c.a2 * yy / m[v];
            if with_grad {
                ybar[v] = y[v].map(|t| 2.0 * c.a2 * t / m[v]);
                mbar[v] = c.a0 * hh - c.a2 * yy / (m[v] * m[v]);
            }
        } else if with_grad {
            mbar[v] = c.a0 * hh;
        }
        if let Some(gh) = gh.as_mut() {
            axpy(&mut gh[v], 2.0 * c.a0 * m[v], h[v]);
        }
    }
    (energy, mbar, ybar)
}

/// Energy of one step, and when `grad` is given, `∂/∂base` and `∂/∂h` added into it (`#V` each).
/// Returns `+∞` when a face of `base` has no area (the metric is undefined there).
fn step_energy(
    s: &Step,
    faces: &[[u32; 3]],
    c: &Coefficients,
    mut grad: Option<(&mut [V3], &mut [V3])>,
) -> f64 {
    let (base, h) = (s.base, s.h);
    let second = c.a2 > 0.0;
    let Some((m, y)) = areas_and_laplacian(base, h, faces, second) else {
        return f64::INFINITY;
    };
    let (mut energy, mbar, ybar) = vertex_terms(h, (&m, &y), c, grad.as_mut().map(|g| &mut *g.1));
    // Pass 2: first-order face terms, and the adjoints of everything that depends on faces.
    let (ab, a1, c1, d1) = (c.a1 + c.b1, c.a1, c.c1, c.d1);
    for f in faces {
        let [i, j, k] = f.map(|v| v as usize);
        let (e1, e2) = (sub(base[j], base[i]), sub(base[k], base[i]));
        let (d1v, d2v) = (sub(h[j], h[i]), sub(h[k], h[i]));
        let (g11, g12, g22, d) = gram(e1, e2);
        let sd = d.sqrt();
        let d32 = d * sd;
        let (b11, b12, b21, b22) = (dot(e1, d1v), dot(e1, d2v), dot(e2, d1v), dot(e2, d2v));
        let ssum = b12 + b21;
        let sigma = g22 * b11 - g12 * ssum + g11 * b22;
        let half = 0.5 * ssum;
        let delta = b11 * b22 - half * half;
        let beta = 0.5 * (b12 - b21);
        let nrm = cross(e1, e2);
        let (cc1, cc2) = (dot(nrm, d1v), dot(nrm, d2v));
        let tau = g22 * cc1 * cc1 - 2.0 * g12 * cc1 * cc2 + g11 * cc2 * cc2;
        energy += ab * sigma * sigma / (4.0 * d32) - a1 * delta / sd
            + d1 * beta * beta / sd
            + c1 * tau / (2.0 * d32);
        let Some((gb, gh)) = grad.as_mut() else {
            continue;
        };
        // Adjoints of the scalar chain.
        let sbar = ab * sigma / (2.0 * d32);
        let dlbar = -a1 / sd;
        let bbar = 2.0 * d1 * beta / sd;
        let tbar = c1 / (2.0 * d32);
        let d52 = d32 * d;
        let mut dbar = -3.0 * ab * sigma * sigma / (8.0 * d52) + a1 * delta / (2.0 * d32)
            - d1 * beta * beta / (2.0 * d32)
            - 3.0 * c1 * tau / (4.0 * d52);
        // Lumped areas: m_v += √D/6 for the face's three vertices.
        dbar += (mbar[i] + mbar[j] + mbar[k]) / (12.0 * sd);
        let (mut g11b, mut g12b, mut g22b) = (sbar * b22, -sbar * ssum, sbar * b11);
        let b11b = sbar * g22 + dlbar * b22;
        let b22b = sbar * g11 + dlbar * b11;
        let b12b = -sbar * g12 - dlbar * half + 0.5 * bbar;
        let b21b = -sbar * g12 - dlbar * half - 0.5 * bbar;
        g22b += tbar * cc1 * cc1;
        g12b -= 2.0 * tbar * cc1 * cc2;
        g11b += tbar * cc2 * cc2;
        let c1b = 2.0 * tbar * (g22 * cc1 - g12 * cc2);
        let c2b = 2.0 * tbar * (g11 * cc2 - g12 * cc1);
        // Adjoints of h at the face's corners (local 0, 1, 2 = i, j, k).
        let mut hb = [[0.0; 3]; 3];
        if second {
            let mut adj = Adjoints {
                d: &mut dbar,
                g: [&mut g11b, &mut g12b, &mut g22b],
                h: &mut hb,
            };
            laplacian_adjoint([i, j, k], (g11, g12, g22), (sd, d32), h, &ybar, &mut adj);
        }
        g11b += dbar * g22;
        g22b += dbar * g11;
        g12b -= 2.0 * dbar * g12;
        let mut e1b = [0.0; 3];
        let mut e2b = [0.0; 3];
        axpy(&mut e1b, 2.0 * g11b, e1);
        axpy(&mut e1b, g12b, e2);
        axpy(&mut e2b, 2.0 * g22b, e2);
        axpy(&mut e2b, g12b, e1);
        axpy(&mut e1b, b11b, d1v);
        axpy(&mut e1b, b12b, d2v);
        axpy(&mut e2b, b21b, d1v);
        axpy(&mut e2b, b22b, d2v);
        axpy(&mut e1b, c1b, cross(e2, d1v));
        axpy(&mut e1b, c2b, cross(e2, d2v));
        axpy(&mut e2b, c1b, cross(d1v, e1));
        axpy(&mut e2b, c2b, cross(d2v, e1));
        let mut d1b = [0.0; 3];
        let mut d2b = [0.0; 3];
        axpy(&mut d1b, b11b, e1);
        axpy(&mut d1b, b21b, e2);
        axpy(&mut d1b, c1b, nrm);
        axpy(&mut d2b, b12b, e1);
        axpy(&mut d2b, b22b, e2);
        axpy(&mut d2b, c2b, nrm);
        for t in 0..3 {
            gb[i][t] -= e1b[t] + e2b[t];
            gb[j][t] += e1b[t];
            gb[k][t] += e2b[t];
            gh[i][t] += hb[0][t] - d1b[t] - d2b[t];
            gh[j][t] += hb[1][t] + d1b[t];
            gh[k][t] += hb[2][t] + d2b[t];
        }
    }
    energy
}

/// `G_q(h, h)`: the squared H² norm of the tangent vector `h` (`#V by 3`) at the shape `q`
/// (`#V by 3`) on the faces `faces` (`#F by 3`, vertex indices), with the coefficients `c`.
/// `+∞` when a face of `q` has no area. Inputs are not checked (see [`super::check_path`]).
pub fn h2_norm2(q: &[V3], h: &[V3], faces: &[[u32; 3]], c: &Coefficients) -> f64 {
    step_energy(&Step { base: q, h }, faces, c, None)
}

/// The discrete path energy `E = (T − 1) Σ_i G_{(q_i + q_{i+1})/2}(q_{i+1} − q_i)` of the path
/// `path` of `T = path.len() / n` shapes of `n` vertices each, stored one after the other
/// (`T·n` positions), and, when `grad` is given (`T·n`), its gradient with respect to every
/// position (endpoints included), overwritten. The per-step terms `(T − 1) G(…)` go to
/// `steps` when given (`T − 1`). `+∞` when a face collapses on the way.
pub fn path_energy(
    path: &[V3],
    n: usize,
    faces: &[[u32; 3]],
    c: &Coefficients,
    grad: Option<&mut [V3]>,
    steps: Option<&mut Vec<f64>>,
) -> f64 {
    let t = path.len() / n.max(1);
    if t < 2 {
        if let Some(g) = grad {
            g.fill([0.0; 3]);
        }
        return 0.0;
    }
    let w = (t - 1) as f64;
    let want = grad.is_some();
    let per: Vec<(f64, Vec<V3>, Vec<V3>)> = (0..t - 1)
        .into_par_iter()
        .map(|i| {
            let (a, b) = (&path[i * n..(i + 1) * n], &path[(i + 1) * n..(i + 2) * n]);
            let base: Vec<V3> = a
                .iter()
                .zip(b)
                .map(|(x, y)| {
                    [
                        0.5 * (x[0] + y[0]),
                        0.5 * (x[1] + y[1]),
                        0.5 * (x[2] + y[2]),
                    ]
                })
                .collect();
            let h: Vec<V3> = a.iter().zip(b).map(|(x, y)| sub(*y, *x)).collect();
            if want {
                let (mut gb, mut gh) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
                let e = step_energy(
                    &Step { base: &base, h: &h },
                    faces,
                    c,
                    Some((&mut gb, &mut gh)),
                );
                (w * e, gb, gh)
            } else {
                let e = step_energy(&Step { base: &base, h: &h }, faces, c, None);
                (w * e, Vec::new(), Vec::new())
            }
        })
        .collect();
    let energy = per.iter().map(|p| p.0).sum();
    if let Some(s) = steps {
        *s = per.iter().map(|p| p.0).collect();
    }
    if let Some(g) = grad {
        g.fill([0.0; 3]);
        for (i, (_, gb, gh)) in per.iter().enumerate() {
            for v in 0..n {
                for d in 0..3 {
                    // base = (a + b)/2, h = b − a.
                    g[i * n + v][d] += w * (0.5 * gb[v][d] - gh[v][d]);
                    g[(i + 1) * n + v][d] += w * (0.5 * gb[v][d] + gh[v][d]);
                }
            }
        }
    }
    energy
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::elastic::coefficients::Preset;
    use crate::optim::rng::SplitMix64;
    use crate::sphere::icosphere;

    pub(crate) fn sphere(level: u32) -> (Vec<V3>, Vec<[u32; 3]>) {
        let s = icosphere(level).unwrap();
        (s.positions().to_vec(), s.faces().to_vec())
    }

    fn bumped(p: &[V3], a: f64, seed: u64) -> Vec<V3> {
        let mut r = SplitMix64::new(seed);
        let (f1, f2, f3) = (r.range(1.0, 3.0), r.range(1.0, 3.0), r.range(0.0, 6.0));
        p.iter()
            .map(|x| {
                let s = 1.0 + a * (f1 * x[0] + f3).sin() * (f2 * x[1]).cos();
                [1.3 * s * x[0], s * x[1], 0.8 * s * x[2]]
            })
            .collect()
    }

    /// The four first-order terms with unit coefficients sum to the Dirichlet energy
    /// `Σ_edges ½(cot α + cot β) |h_u − h_v|²`, computed here edge by edge from angles.
    #[test]
    fn first_order_terms_sum_to_the_dirichlet_energy() {
        let (p, f) = sphere(2);
        let q = bumped(&p, 0.2, 1);
        let h = bumped(&p, 0.3, 2);
        let c = Coefficients::from_array([0.0, 1.0, 1.0, 1.0, 1.0, 0.0]);
        let g = h2_norm2(&q, &h, &f, &c);
        let mut dir = 0.0;
        for t in &f {
            let [i, j, k] = t.map(|v| v as usize);
            for (a, b, o) in [(i, j, k), (j, k, i), (k, i, j)] {
                let (u, v) = (sub(q[a], q[o]), sub(q[b], q[o]));
                let cot = dot(u, v) / {
                    let c = cross(u, v);
                    dot(c, c).sqrt()
                };
                let d = sub(h[a], h[b]);
                dir += 0.5 * cot * dot(d, d);
            }
        }
        assert!((g - dir).abs() <= 1e-12 * dir, "{g} vs {dir}");
    }

    /// The gradient of the path energy against central differences, for every preset, at
    /// every kind of position (endpoints and interior).
    #[test]
    fn gradient_matches_central_differences() {
        let (p, f) = sphere(2);
        let n = p.len();
        let t = 4;
        let a = bumped(&p, 0.2, 3);
        let b = bumped(&p, 0.25, 4);
        let mut r = SplitMix64::new(9);
        let mut path = Vec::with_capacity(t * n);
        for i in 0..t {
            let s = i as f64 / (t - 1) as f64;
            for v in 0..n {
                let mut x = [0.0; 3];
                for d in 0..3 {
                    x[d] = (1.0 - s) * a[v][d] + s * b[v][d] + 0.01 * r.symmetric();
                }
                path.push(x);
            }
        }
        for preset in Preset::ALL {
            let c = preset.coefficients();
            let mut g = vec![[0.0; 3]; path.len()];
            let e = path_energy(&path, n, &f, &c, Some(&mut g), None);
            assert!(e.is_finite() && e > 0.0);
            let dir: Vec<V3> = (0..path.len())
                .map(|_| [r.symmetric(), r.symmetric(), r.symmetric()])
                .collect();
            let analytic: f64 = g.iter().zip(&dir).map(|(x, y)| dot(*x, *y)).sum();
            let eps = 1e-6;
            let shifted = |s: f64| {
                let q: Vec<V3> = path
                    .iter()
                    .zip(&dir)
                    .map(|(x, y)| [x[0] + s * y[0], x[1] + s * y[1], x[2] + s * y[2]])
                    .collect();
                path_energy(&q, n, &f, &c, None, None)
            };
            let numeric = (shifted(eps) - shifted(-eps)) / (2.0 * eps);
            let rel = (analytic - numeric).abs() / numeric.abs();
            assert!(rel < 1e-7, "{preset}: {analytic} vs {numeric} ({rel:e})");
        }
    }

    /// Energy and gradient are bitwise the same on 1 and 3 threads, and the energy of the
    /// reversed path is the same; the scaling path's energy has its closed form
    /// `2 b1 A0 (λ − 1)²` under the stretching term alone.
    #[test]
    fn threads_reversal_and_scaling() {
        let (p, f) = sphere(2);
        let n = p.len();
        let q = bumped(&p, 0.2, 5);
        let mut path = Vec::new();
        for i in 0..5 {
            let s = 1.0 + i as f64 * 0.25;
            path.extend(q.iter().map(|x| x.map(|t| t * s)));
        }
        let c = Preset::SecondOrder.coefficients();
        let run = |threads: usize, path: &[V3]| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let mut g = vec![[0.0; 3]; path.len()];
                    let e = path_energy(path, n, &f, &c, Some(&mut g), None);
                    (e, g)
                })
        };
        let (e1, g1) = run(1, &path);
        let (e3, g3) = run(3, &path);
        assert_eq!(e1.to_bits(), e3.to_bits());
        assert!(g1
            .iter()
            .zip(&g3)
            .all(|(a, b)| a.map(f64::to_bits) == b.map(f64::to_bits)));
        let rev: Vec<V3> = (0..5)
            .rev()
            .flat_map(|i| path[i * n..(i + 1) * n].to_vec())
            .collect();
        let er = path_energy(&rev, n, &f, &c, None, None);
        assert!((er - e1).abs() <= 1e-13 * e1);
        let b1 = Coefficients::from_array([0.0, 0.0, 3.0, 0.0, 0.0, 0.0]);
        let area: f64 = f
            .iter()
            .map(|t| {
                let [i, j, k] = t.map(|v| v as usize);
                let c = cross(sub(q[j], q[i]), sub(q[k], q[i]));
                0.5 * dot(c, c).sqrt()
            })
            .sum();
        let e = path_energy(&path, n, &f, &b1, None, None);
        let want = 2.0 * 3.0 * area * 1.0f64.powi(2);
        assert!((e - want).abs() <= 1e-12 * want, "{e} vs {want}");
    }
}
