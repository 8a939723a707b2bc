//! Tests of the search over reparametrizations.

use super::*;
use crate::mesh::geometry::dot;
use crate::optim::rng::SplitMix64;
use crate::register::harmonics::fields_into;
use crate::register::warp::{step_apply, Scratch, Step};

/// A smooth, non-convex test shape over the points `k` (bumps of low degree and an
/// anisotropic stretch).
fn shape(k: &[V3]) -> Vec<V3> {
    k.iter()
        .map(|p| {
            let r = 1.0 + 0.25 * (3.0 * p[0]).sin() * p[1] + 0.2 * p[2] * p[2];
            [1.6 * r * p[0], r * p[1], 0.8 * r * p[2] + 0.1 * p[0] * p[1]]
        })
        .collect()
}

/// A random smooth warp step of `degree` moving no point by more than `amp` radians.
fn random_step(k: &[V3], degree: usize, amp: f64, seed: u64) -> Step {
    let mut rng = SplitMix64::new(seed);
    let nb = field_count(degree);
    let mut c: Vec<f64> = (0..nb).map(|_| rng.normal()).collect();
    let mut s = Scratch::default();
    let mut m = 0.0f64;
    for &p in k {
        fields_into(degree, p, &mut s.e, &mut s.y, &mut s.g);
        let mut d = [0.0; 3];
        for (ci, e) in c.iter().zip(&s.e) {
            for t in 0..3 {
                d[t] += ci * e[t];
            }
        }
        m = m.max(dot(d, d).sqrt());
    }
    c.iter_mut().for_each(|x| *x *= amp / m);
    Step { degree, coeffs: c }
}

fn rot(t: f64) -> [[f64; 3]; 3] {
    let (c, s) = (t.cos(), t.sin());
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

/// The gradient of a step's objective matches central differences of its value, in
/// random directions, at a point away from c = 0.
#[test]
fn step_gradient_matches_finite_differences() {
    let k = icosphere(3).unwrap();
    let kp = k.positions();
    let a = shape(kp);
    // B: another smooth shape over a warped sphere map.
    let psi = random_step(kp, 3, 0.2, 7);
    let mut s = Scratch::default();
    let sigma: Vec<V3> = kp.iter().map(|&p| step_apply(&psi, p, &mut s)).collect();
    let bpos: Vec<V3> = shape(kp).iter().map(|p| [p[0], 1.1 * p[1], p[2]]).collect();
    let b = ParametrizedSurface::from_points(Mesh::new(bpos, k.faces().to_vec()).unwrap(), sigma)
        .unwrap();
    // The last case shrinks two faces' corners 80 % toward their centroids (area ratio
    // about 0.04), so that the free-form step's area barrier acts.
    for (degree, shrink) in [(3, false), (0, false), (0, true)] {
        let mut rng = SplitMix64::new(3);
        let nb = if degree == 0 {
            3 * kp.len()
        } else {
            field_count(degree)
        };
        let mut c: Vec<f64> = (0..nb)
            .map(|_| if degree == 0 { 0.002 } else { 0.01 } * rng.normal())
            .collect();
        if shrink {
            for f in [k.faces()[0], k.faces()[100]] {
                let m = f.iter().fold([0.0; 3], |m, &v| {
                    let p = kp[v as usize];
                    [m[0] + p[0] / 3.0, m[1] + p[1] / 3.0, m[2] + p[2] / 3.0]
                });
                for v in f.map(|v| v as usize) {
                    for d in 0..3 {
                        c[3 * v + d] = 0.8 * (m[d] - kp[v][d]);
                    }
                }
            }
            let qa = field(&a, k.faces());
            let prob = StepObjective::new(&b, k.faces(), &qa, kp, 0, 1e-3, Group::SO3, Vec::new());
            let barrier = prob.area_barrier(&c, None);
            assert!(barrier > 1e-4, "the barrier is not active: {barrier}");
        }
        let (e0, g) =
            srnf_step_objective(&a, k.faces(), &b, kp, degree, 1e-3, Group::SO3, &c).unwrap();
        assert!(e0.is_finite() && e0 > 0.01, "{e0}");
        let h = 1e-6;
        for trial in 0..4 {
            let dir: Vec<f64> = (0..c.len()).map(|_| rng.normal()).collect();
            let at = |t: f64| {
                let x: Vec<f64> = c.iter().zip(&dir).map(|(a, b)| a + t * b).collect();
                srnf_step_objective(&a, k.faces(), &b, kp, degree, 1e-3, Group::SO3, &x)
                    .unwrap()
                    .0
            };
            let fd = (at(h) - at(-h)) / (2.0 * h);
            let an: f64 = g.iter().zip(&dir).map(|(a, b)| a * b).sum();
            assert!(
                (fd - an).abs() < 1e-5 * an.abs().max(1e-3),
                "{degree} {trial}: fd {fd} vs {an}"
            );
        }
    }
}

/// A shape and itself under a known random smooth diffeomorphism of the sphere (and a
/// rotation in space) end at distance ≈ 0, flip-free, and the warp found is the known one.
#[test]
fn recovers_a_known_diffeomorphism() {
    let k = icosphere(3).unwrap();
    let kp = k.positions();
    let a = shape(kp);
    let psi = random_step(kp, 3, 0.25, 11);
    let mut s = Scratch::default();
    let sigma: Vec<V3> = kp.iter().map(|&p| step_apply(&psi, p, &mut s)).collect();
    assert_eq!(count_flips(&sigma, k.faces()), 0);
    let r = rot(0.6);
    let bpos: Vec<V3> = a
        .iter()
        .map(|p| [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2]))
        .collect();
    let b = ParametrizedSurface::from_points(
        Mesh::new(bpos, k.faces().to_vec()).unwrap(),
        sigma.clone(),
    )
    .unwrap();
    let opts = ReparamOptions {
        schedule: vec![
            ReparamStep {
                level: 3,
                degree: 3,
            },
            ReparamStep {
                level: 3,
                degree: 6,
            },
        ],
        lambda: 0.0,
        max_iterations: 500,
        tolerance: 1e-12,
        group: Group::SO3,
    };
    let rp = srnf_reparametrize_surface(&a, &b, &opts).unwrap();
    assert!(rp.distance_before > 0.2, "{}", rp.distance_before);
    assert!(
        rp.distance < 1e-3,
        "{} from {}",
        rp.distance,
        rp.distance_before
    );
    assert_eq!(rp.distortion.flips, 0);
    // γ(k_v) is where the known ψ put k_v.
    let err = rp
        .targets
        .iter()
        .zip(&sigma)
        .map(|(x, y)| crate::sphere::spherical::arc(*x, *y))
        .fold(0.0f64, f64::max);
    assert!(err < 1e-2, "largest arc error {err}");
    // O undoes the rotation.
    for (j, row) in r.iter().enumerate() {
        for (i, x) in row.iter().enumerate() {
            assert!((rp.rotation[i][j] - x).abs() < 1e-3);
        }
    }
}

/// A free-form step whose start has a face of its level turned over (a warp flip-free on a
/// finer level of K can leave one on a coarser level) starts from a finite objective, exempts
/// that face from the flip test and still descends.
#[test]
fn a_step_starts_from_a_turned_face() {
    let k = icosphere(3).unwrap();
    let kp = k.positions();
    let a = shape(kp);
    let bpos: Vec<V3> = shape(kp).iter().map(|p| [p[0], 1.1 * p[1], p[2]]).collect();
    let b =
        ParametrizedSurface::from_points(Mesh::new(bpos, k.faces().to_vec()).unwrap(), kp.to_vec())
            .unwrap();
    // Vertex 0 pushed past its first neighbour turns the faces beyond over.
    let f0 = k.faces().iter().find(|f| f.contains(&0)).unwrap();
    let n = *f0.iter().find(|&&v| v != 0).unwrap() as usize;
    let mut base = kp.to_vec();
    let w = [0, 1, 2].map(|d| 2.2 * kp[n][d] - 1.2 * kp[0][d]);
    let l = dot(w, w).sqrt();
    base[0] = w.map(|t| t / l);
    let turned = count_flips(&base, k.faces());
    assert!(turned > 0);
    let qa = field(&a, k.faces());
    let prob = StepObjective::new(&b, k.faces(), &qa, &base, 0, 1e-3, Group::SO3, Vec::new());
    assert_eq!(prob.turned_at_start(), turned);
    let opts = ReparamOptions::default();
    let (_, ev, st) = minimize_step(&prob, &opts, 3, 0);
    assert_eq!(st.turned_at_start, turned);
    assert!(st.start.is_finite(), "{}", st.start);
    assert!(st.iterations > 0 && st.end < 0.9 * st.start, "{st:?}");
    assert_eq!(ev.flips, 0);
}
