//! A global search over SO(3) of the feature correlation: rotations R of B's sphere that put
//! B's heat kernel signatures where A's are, whatever the rotation of either map.
//!
//! The rigid stage ([`crate::align`]) matches normal fields, which change with every bent leg,
//! and screens its candidates by descent from a coarse set; on pose pairs whose maps differ by
//! more than a rotation its candidates can all lie in wrong basins (on cat-reference → cat-05
//! every one of them is 0.27–0.30 √area off after registration, the best rotation given the
//! truth 0.15). The signatures are intrinsic, so their correlation over the sphere does not
//! depend on the pose. This search evaluates
//!
//! E(R) = (1/#S) Σ_s ‖F_A(s) − F_B(Rᵀ s)‖²
//!
//! over the vertices s of an icosphere of level [`SAMPLE_LEVEL`] for every rotation of a grid
//! covering SO(3) ([`rotation_grid`]: the image of the z-axis at the vertices of an icosphere
//! of level [`AXIS_LEVEL`], spins every [`SPIN_STEP_DEG`]°), with F_B read from a
//! latitude–longitude raster ([`Raster`], bilinear, built once), keeps the best [`KEEP`]
//! rotations at least [`SEPARATION_DEG`]° apart, and polishes each by a pattern search (steps of
//! 8° down to 1° about the three axes). The survivors join the rigid stage's candidates, and the registration
//! decides between all of them by its own objective.
//!
//! Cost: 162 × 36 = 5,832 rotations × 642 samples × (9 + 8 × 4) flops ≈ 0.15 Gflop, about 0.1 s
//! on one core; the raster is 128 × 64 located points.

use super::objective::FeatureField;
use crate::mesh::Mesh;
use crate::sphere::icosphere::icosphere;
use crate::sphere::rotation::{exp_so3, mat_mul, mat_t_vec, rotation_distance, Mat3};
use rayon::prelude::*;

/// Icosphere level of the samples (642 points, about 8° apart).
pub(crate) const SAMPLE_LEVEL: u32 = 3;
/// Icosphere level of the axis directions of the grid (162 directions, about 17° apart).
pub(crate) const AXIS_LEVEL: u32 = 2;
/// Spin step of the grid, degrees.
pub(crate) const SPIN_STEP_DEG: f64 = 10.0;
/// Rotations kept from the grid.
pub(crate) const KEEP: usize = 4;
/// Least angle between two kept rotations, degrees (distinct basins, not neighbours on the
/// grid).
pub(crate) const SEPARATION_DEG: f64 = 30.0;
/// Latitude rows of the raster (twice as many longitude columns): 1.4° cells.
const ROWS: usize = 128;

/// B's features on a latitude–longitude grid (cell centres), bilinear in between.
pub(crate) struct Raster {
    dim: usize,
    values: Vec<f64>,
}

impl Raster {
    /// Samples `field` at the cell centres.
    pub(crate) fn new(field: &FeatureField) -> Self {
        let cols = 2 * ROWS;
        let pts: Vec<[f64; 3]> = (0..ROWS)
            .flat_map(|i| {
                let th = (i as f64 + 0.5) * std::f64::consts::PI / ROWS as f64;
                (0..cols).map(move |j| {
                    let ph = (j as f64 + 0.5) * 2.0 * std::f64::consts::PI / cols as f64;
                    [th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()]
                })
            })
            .collect();
        Raster {
            dim: field.dim,
            values: field.sample(&pts),
        }
    }

    /// F(p) into `out` (bilinear in the cell-centre grid, longitude wrapping).
    fn eval(&self, p: [f64; 3], out: &mut [f64]) {
        let cols = 2 * ROWS;
        let th = p[2].clamp(-1.0, 1.0).acos();
        let ph = p[1].atan2(p[0]).rem_euclid(2.0 * std::f64::consts::PI);
        let y = (th * ROWS as f64 / std::f64::consts::PI - 0.5).clamp(0.0, (ROWS - 1) as f64);
        let x = ph * cols as f64 / (2.0 * std::f64::consts::PI) - 0.5;
        let i0 = (y.floor() as usize).min(ROWS - 2);
        let fy = y - i0 as f64;
        let xf = x.floor();
        let fx = x - xf;
        let j0 = (xf as isize).rem_euclid(cols as isize) as usize;
        let j1 = (j0 + 1) % cols;
        let d = self.dim;
        let at = |i: usize, j: usize| &self.values[(i * cols + j) * d..][..d];
        let w = [
            (1.0 - fy) * (1.0 - fx),
            (1.0 - fy) * fx,
            fy * (1.0 - fx),
            fy * fx,
        ];
        let rows = [at(i0, j0), at(i0, j1), at(i0 + 1, j0), at(i0 + 1, j1)];
        for (k, o) in out.iter_mut().enumerate() {
            *o = w[0] * rows[0][k] + w[1] * rows[1][k] + w[2] * rows[2][k] + w[3] * rows[3][k];
        }
    }
}

/// The rotation taking the z-axis to `axis` (unit) by the least angle, followed by a spin ψ
/// about `axis`.
fn rotation_to(axis: [f64; 3], spin: f64) -> Mat3 {
    // z × axis = (−a_y, a_x, 0); the angle from atan2 of |z × axis| and z · axis.
    let (sx, sy) = (-axis[1], axis[0]);
    let sn = (sx * sx + sy * sy).sqrt();
    let tilt = sn.atan2(axis[2]);
    let base = if sn > 1e-12 {
        exp_so3([sx / sn * tilt, sy / sn * tilt, 0.0])
    } else if axis[2] > 0.0 {
        exp_so3([0.0; 3])
    } else {
        exp_so3([std::f64::consts::PI, 0.0, 0.0])
    };
    mat_mul(
        &exp_so3([axis[0] * spin, axis[1] * spin, axis[2] * spin]),
        &base,
    )
}

/// The grid over SO(3): every icosphere direction of [`AXIS_LEVEL`] as the image of the
/// z-axis, with every spin of [`SPIN_STEP_DEG`].
pub(crate) fn rotation_grid() -> Vec<Mat3> {
    let dirs = icosphere(AXIS_LEVEL).expect("a fixed, valid level");
    let spins = (360.0 / SPIN_STEP_DEG).round() as usize;
    dirs.positions()
        .iter()
        .flat_map(|&d| {
            (0..spins).map(move |k| rotation_to(d, (k as f64 * SPIN_STEP_DEG).to_radians()))
        })
        .collect()
}

/// E(R) for the samples `s` with A's features `fa` (#S × dim).
fn energy(raster: &Raster, s: &[[f64; 3]], fa: &[f64], r: &Mat3) -> f64 {
    let d = raster.dim;
    let mut f = vec![0.0; d];
    let mut e = 0.0;
    for (i, p) in s.iter().enumerate() {
        raster.eval(mat_t_vec(r, *p), &mut f);
        for k in 0..d {
            let x = fa[i * d + k] - f[k];
            e += x * x;
        }
    }
    e / s.len() as f64
}

/// The global search (module documentation): up to [`KEEP`] rotations R (B's sphere → A's
/// frame), best first, each with its E(R), pairwise at least [`SEPARATION_DEG`] apart.
pub(crate) fn search(field_a: &FeatureField, field_b: &FeatureField) -> Vec<(Mat3, f64)> {
    let samples: Mesh = icosphere(SAMPLE_LEVEL).expect("a fixed, valid level");
    let s = samples.positions();
    let fa = field_a.sample(s);
    let raster = Raster::new(field_b);
    let grid = rotation_grid();
    let scores: Vec<f64> = grid
        .par_iter()
        .map(|r| energy(&raster, s, &fa, r))
        .collect();
    let mut order: Vec<usize> = (0..grid.len()).collect();
    order.sort_by(|&a, &b| scores[a].total_cmp(&scores[b]).then(a.cmp(&b)));
    let mut kept: Vec<(Mat3, f64)> = Vec::new();
    for &i in &order {
        if kept.len() == KEEP {
            break;
        }
        let far = kept
            .iter()
            .all(|(r, _)| rotation_distance(r, &grid[i]).to_degrees() >= SEPARATION_DEG);
        if far {
            kept.push((grid[i], scores[i]));
        }
    }
    let mut polished: Vec<(Mat3, f64)> = kept
        .into_par_iter()
        .map(|(r, e)| polish(&raster, s, &fa, r, e))
        .collect();
    // Two starts may polish into one minimum: keep the better of any closer than the
    // separation.
    polished.sort_by(|a, b| a.1.total_cmp(&b.1));
    let mut out: Vec<(Mat3, f64)> = Vec::new();
    for (r, e) in polished {
        if out
            .iter()
            .all(|(q, _)| rotation_distance(q, &r).to_degrees() >= SEPARATION_DEG)
        {
            out.push((r, e));
        }
    }
    out
}

/// Pattern search about the three axes, steps 8°, 4°, 2°, 1°.
fn polish(raster: &Raster, s: &[[f64; 3]], fa: &[f64], mut r: Mat3, mut e: f64) -> (Mat3, f64) {
    let axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for step in [8.0f64, 4.0, 2.0, 1.0] {
        loop {
            let mut improved = false;
            for a in &axes {
                for sign in [1.0, -1.0] {
                    let w = sign * step.to_radians();
                    let t = mat_mul(&exp_so3([a[0] * w, a[1] * w, a[2] * w]), &r);
                    let et = energy(raster, s, fa, &t);
                    if et < e {
                        (r, e) = (t, et);
                        improved = true;
                    }
                }
            }
            if !improved {
                break;
            }
        }
    }
    (r, e)
}

#[cfg(test)]
mod tests {
    use crate::register::test_support::surface;

    #[test]
    fn global_search_finds_a_known_rotation_of_the_map() {
        use super::{search, SEPARATION_DEG};
        use crate::register::features::{diffusion_times, heat_signatures, spectrum};
        use crate::register::objective::FeatureField;
        use crate::remesh::ParametrizedSurface;
        use crate::sphere::rotation::{
            mat_mul, mat_vec, quaternion_to_matrix, rotation_angle, transpose,
        };
        // The bumpy blob (no symmetry) and the same surface with its sphere turned by R0: the
        // search must return R0ᵀ (B's sphere back onto A's) first, within its 1° polishing step.
        let mesh = crate::shapes::bumpy_blob(3);
        let (a, sa) = surface(mesh.clone());
        let r0 = quaternion_to_matrix([0.3, -0.5, 0.7, 0.4]);
        let sb: Vec<[f64; 3]> = sa.iter().map(|p| mat_vec(&r0, *p)).collect();
        let b = ParametrizedSurface::new(mesh.clone(), &mesh.with_positions(sb).unwrap()).unwrap();
        let spec = spectrum(&mesh, 30, 0).unwrap();
        let times = diffusion_times(&spec, 8);
        assert_eq!(heat_signatures(&spec, &times).len(), mesh.num_vertices());
        let f: Vec<f64> = heat_signatures(&spec, &times)
            .into_iter()
            .flatten()
            .collect();
        let (fa, fb) = (
            FeatureField {
                locator: &a.locator,
                values: &f,
                dim: times.len(),
            },
            FeatureField {
                locator: &b.locator,
                values: &f,
                dim: times.len(),
            },
        );
        let found = search(&fa, &fb);
        assert!(!found.is_empty());
        let err = rotation_angle(&mat_mul(&found[0].0, &r0)).to_degrees();
        assert!(err < 1.5, "the best rotation is {err}° from R0ᵀ");
        // The others are distinct basins with a larger mismatch.
        for w in found.windows(2) {
            assert!(w[0].1 <= w[1].1);
        }
        for (r, e) in &found[1..] {
            let apart = rotation_angle(&mat_mul(r, &transpose(&found[0].0))).to_degrees();
            let min = SEPARATION_DEG;
            assert!(apart >= min && *e > found[0].1, "{apart}° {e}");
        }
    }
}
