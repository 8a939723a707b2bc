//! Where two groups differ: per-vertex two-sample tests over K with permutation inference.
//!
//! The members are first put in Procrustes coordinates ([`crate::kendall::procrustes_coordinates`]:
//! every member's pre-shape aligned onto the Karcher mean's by the orthogonal Procrustes fit in
//! the study's group, then scaled to the members' mean centroid size, so displacements are in
//! the input's units; with `scale: false` each member keeps its own centroid size, a test of
//! form instead of shape). At every vertex `v` of K, with `xᵢ(v)` the point of member `i`:
//!
//! - **Hotelling's T²** of the 3-D displacement (H. Hotelling, "The generalization of Student's
//!   ratio", Ann. Math. Statist. 2, 1931): `T² = (n_a n_b / n) dᵀ S⁻¹ d` with
//!   `d = x̄_b − x̄_a` and `S` the pooled within-group covariance (`n − 2` degrees of freedom);
//!   the test ShapeWorks and SlicerSALT's MFSDA run on their correspondence points;
//! - **Student's t** of the signed displacement along the mean's unit vertex normal `ν(v)`,
//!   `sᵢ = ⟨xᵢ − x̄, ν⟩`: `t = (s̄_b − s̄_a) / √(σ²_pooled (1/n_a + 1/n_b))`, positive where group
//!   b lies outside group a.
//!
//! With [`VertexTestOptions::local_radius`] every member's point at a vertex is first
//! re-expressed in its local frame (`Surface::localized`: the rigid fit of the member's
//! geodesic neighbourhood of the vertex onto the mean's), so that what moves a region rigidly,
//! such as an articulated limb, is no difference.
//!
//! **Inference** (T. E. Nichols & A. P. Holmes, "Nonparametric permutation tests for
//! functional neuroimaging", Hum. Brain Mapp. 15, 2002): `P` seeded label permutations (the
//! same streams as [`super::Permutations`]); the uncorrected p-value
//! `p(v) = (1 + #{π : T²_π(v) ≥ T²(v)}) / (1 + P)`; the family-wise p-value from the
//! permutation distribution of the maximum over K, `p_FWE(v) = (1 + #{π : max_w T²_π(w) ≥
//! T²(v)}) / (1 + P)` (strong control of the family-wise error); the Benjamini–Hochberg
//! q-values of the uncorrected p ([`super::fdr`]); and TFCE over K's edges with the mean's
//! vertex areas ([`super::tfce`]; of `T = √T²` and of the signed `t`), with its own
//! max-statistic p-value. The t test is two-sided (`|t|`, the maximum of `|TFCE|`).
//!
//! **The hot loop.** Both statistics depend on a permutation only through the sum of the
//! permuted group's whitened data. With the centred displacements `cᵢ = xᵢ − x̄`, the total
//! scatter `Σ cᵢcᵢᵀ = LLᵀ` and `zᵢ = L⁻¹cᵢ`, the Sherman–Morrison formula gives exactly
//! `T² = (n − 2) a / (1 − a)` with `a = (n / (n_a n_b)) |Σ_{i ∈ g} zᵢ|²` for either group `g`
//! (and the same for `t²` with the scalar `sᵢ / √Σ sᵢ²`), so a permutation costs the sum of
//! `min(n_a, n_b)` rows of 4 numbers per vertex: for 22 members and K level 5, 11 × 4 × 10,242
//! ≈ 450,000 additions, 4.5·10⁹ for 10,000 permutations, done on tiles of 256 vertices that
//! stay in cache while a chunk of 32 permutations goes over them. Each sum runs over the members
//! in index order, so every map is bitwise the same on any number of threads, and a
//! permutation that reproduces the observed partition reproduces its statistic. The enhancement
//! of a permuted map is a bucket sort and a union–find sweep ([`super::tfce`]) that returns only
//! the map's maximum, two maps per permutation, each chunk's maps in one reused scratch.
//!
//! **Degenerate vertices**: where the total scatter is singular (its smallest Cholesky pivot
//! below `1e-12` of its trace, e.g. every member at the same place) the statistics are 0 and
//! the vertex is listed in `degenerate`.

use super::fdr::bh_qvalues;
use super::tfce::{vertex_areas, Tfce, TfceOptions, TfceScratch};
use super::{Permutations, StatsError};
use crate::options::{require, OptionError};
use crate::procrustes::Group;
use kernel::{merge_chunks, ChunkOut, Kernel, TIE_REL};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use whiten::{from_a, t_of, whiten};

/// Permutations per parallel chunk (their maps, 32 × 2 × #V numbers, stay in the second level).
const CHUNK: usize = 32;

/// Options of the per-vertex tests.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VertexTestOptions {
    /// Random label permutations `P` (default 9,999: family-wise p-values down to 1e-4).
    pub permutations: usize,
    /// Their seed (default 0).
    pub seed: u64,
    /// The level at which vertices are counted as flagged in the record (default 0.05).
    pub alpha: f64,
    /// Threshold-free cluster enhancement (default `Some` with `H = 2`, `E = 1`); `None` skips
    /// it (most of the time of the permutations: docs/results.md, "Per-vertex group tests").
    pub tfce: Option<TfceOptions>,
    /// Procrustes with scale (default true: every member scaled to the mean centroid size, a
    /// test of shape); false keeps each member's size (a test of form).
    pub scale: bool,
    /// Local frames (module `local` docs): `Some(r)` re-expresses every member's point at a
    /// vertex after the rigid fit of its geodesic neighbourhood of radius `r √area` (of the
    /// mean) onto the mean's, so that what moves a region rigidly (articulation, a turned
    /// limb) is not a difference; `None` (default) tests the positions after the one global
    /// Procrustes fit. `r` in `(0, 1]`; 0.16 suits articulated bodies (docs/study.md).
    pub local_radius: Option<f64>,
}

impl Default for VertexTestOptions {
    fn default() -> Self {
        VertexTestOptions {
            permutations: 9_999,
            seed: 0,
            alpha: 0.05,
            tfce: Some(TfceOptions::default()),
            scale: true,
            local_radius: None,
        }
    }
}

impl VertexTestOptions {
    /// Rejects `alpha` outside `(0, 1)`, non-finite or negative TFCE exponents and a local
    /// radius outside `(0, 1]`.
    pub(crate) fn validate(&self) -> Result<(), OptionError> {
        if let Some(r) = self.local_radius {
            check_local_radius(r)?;
        }
        require(
            self.alpha > 0.0 && self.alpha < 1.0,
            "alpha",
            self.alpha,
            "must be in (0, 1)",
        )?;
        if let Some(t) = self.tfce {
            t.validate()?;
        }
        Ok(())
    }
}

/// A local-frame radius (in √area of the mean) must lie in `(0, 1]`: 1 already reaches the
/// whole of a sphere from any vertex (its geodesic diameter is 0.89 √area), so a larger radius
/// is no longer local.
fn check_local_radius(r: f64) -> Result<(), OptionError> {
    require(r > 0.0 && r <= 1.0, "local_radius", r, "must be in (0, 1]")
}

/// The surface data of the per-vertex tests: every member in Procrustes coordinates over K and
/// the mean with its normals and vertex areas.
#[derive(Debug, Clone)]
pub struct Surface {
    /// The members (`N`, each `#V by 3`, in the input's units).
    pub points: Vec<Vec<[f64; 3]>>,
    /// The mean shape (`#V by 3`, at the mean size).
    pub mean: Vec<[f64; 3]>,
    /// Its area-weighted unit vertex normals (`#V by 3`).
    pub normals: Vec<[f64; 3]>,
    /// K's faces.
    pub faces: Vec<[u32; 3]>,
    /// The mean's vertex areas (a third of each incident face's area; `#V`).
    pub areas: Vec<f64>,
}

impl Surface {
    /// The surface data of `points` (members in Procrustes coordinates, `#V by 3` each) around
    /// `mean` over `faces`. Errors: [`StatsError::CloudSize`], [`StatsError::Face`].
    pub fn new(
        points: Vec<Vec<[f64; 3]>>,
        mean: Vec<[f64; 3]>,
        faces: Vec<[u32; 3]>,
    ) -> Result<Self, StatsError> {
        let nv = mean.len();
        if let Some((member, p)) = points.iter().enumerate().find(|(_, p)| p.len() != nv) {
            return Err(StatsError::CloudSize {
                member,
                len: p.len(),
                expected: nv,
            });
        }
        super::check_faces(&faces, nv)?;
        let mesh_normals = {
            let mut n = vec![[0.0f64; 3]; nv];
            for f in &faces {
                let [p, q, r] = f.map(|i| mean[i as usize]);
                let c = crate::mesh::geometry::triangle_cross(p, q, r);
                for &i in f {
                    for k in 0..3 {
                        n[i as usize][k] += c[k];
                    }
                }
            }
            n.into_iter()
                .map(|v| crate::mesh::geometry::normalize(v).unwrap_or([0.0; 3]))
                .collect()
        };
        let areas = vertex_areas(&mean, &faces);
        Ok(Surface {
            points,
            mean,
            normals: mesh_normals,
            faces,
            areas,
        })
    }

    /// The members of `clouds` (any pose, scale and position; `#V by 3` each, in
    /// correspondence) in Procrustes coordinates around their Karcher mean in `group`
    /// ([`crate::kendall::procrustes_coordinates`]), over `faces`.
    pub(crate) fn of_clouds(
        clouds: &[Vec<[f64; 3]>],
        faces: &[[u32; 3]],
        group: Group,
        scale: bool,
    ) -> Result<Self, StatsError> {
        let mean =
            crate::kendall::karcher_mean(clouds, group, &crate::kendall::MeanOptions::default())?;
        let (points, m) = crate::kendall::procrustes_coordinates(clouds, &mean.mean, group, scale)?;
        Surface::new(points, m, faces.to_vec())
    }

    /// The same surface data with every member's points in local frames of radius
    /// `radius · √area` (module `local` docs; the mean, normals and areas unchanged). Errors:
    /// [`StatsError::Option`] for a radius outside `(0, 1]`, [`StatsError::LocalFrame`].
    pub(crate) fn localized(&self, radius: f64) -> Result<Self, StatsError> {
        check_local_radius(radius)?;
        let points =
            local::local_points(&self.points, &self.mean, &self.faces, &self.areas, radius)?;
        Ok(Surface {
            points,
            ..self.clone()
        })
    }
}

/// One per-vertex statistic with its permutation inference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VertexMap {
    /// The statistic per vertex (`#V`): T², or the signed t.
    pub statistic: Vec<f64>,
    /// Uncorrected permutation p-values.
    pub p: Vec<f64>,
    /// Family-wise (max-statistic) p-values.
    pub p_fwe: Vec<f64>,
    /// Benjamini–Hochberg q-values of `p`.
    pub q: Vec<f64>,
    /// The enhanced map (empty without TFCE).
    pub tfce: Vec<f64>,
    /// Its family-wise p-values (empty without TFCE).
    pub p_tfce: Vec<f64>,
    /// The maximum of the statistic over K under each permutation (`P`; of `|t|` for t).
    pub null_max: Vec<f64>,
    /// The maximum of the enhanced map (of its absolute value) under each permutation.
    pub null_max_tfce: Vec<f64>,
    /// Vertices with `p_fwe ≤ alpha`.
    pub flagged_fwe: usize,
    /// Vertices with `q ≤ alpha`.
    pub flagged_q: usize,
    /// Vertices with `p_tfce ≤ alpha`.
    pub flagged_tfce: usize,
}

/// The result of [`two_sample_tests`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VertexTests {
    /// Members `N`.
    pub members: usize,
    /// Vertices `#V`.
    pub vertices: usize,
    /// Members in group a (label 0) and group b (label 1).
    pub sizes: [usize; 2],
    /// Permutations `P`.
    pub permutations: usize,
    /// Their seed.
    pub seed: u64,
    /// The level of the flagged counts.
    pub alpha: f64,
    /// The radius of the local frames (`None`: the global Procrustes frame).
    pub local_radius: Option<f64>,
    /// Hotelling's T² of the 3-D displacement.
    pub hotelling: VertexMap,
    /// Student's t of the displacement along the mean's normal.
    pub normal: VertexMap,
    /// The mean difference `x̄_b − x̄_a` per vertex (`#V by 3`, input units).
    pub difference: Vec<[f64; 3]>,
    /// Its component along the mean's normal (`#V`, input units; > 0: b outside a).
    pub effect: Vec<f64>,
    /// Vertices whose scatter is singular (statistics 0 there).
    pub degenerate: Vec<usize>,
}

/// `(1 + #{x ∈ sorted : x ≥ v (1 − tie)}) / (1 + P)` by binary search in the ascending `sorted`.
fn exceed_p(sorted: &[f64], v: f64) -> f64 {
    let thr = v * (1.0 - TIE_REL);
    let below = sorted.partition_point(|&x| x < thr);
    (1 + sorted.len() - below) as f64 / (1 + sorted.len()) as f64
}

/// One statistic's map with its p-values: uncorrected from the exceedance `counts` of
/// `permutations`, family-wise from the null maxima `null_a` of its transform `obs_a`, q-values,
/// and the TFCE p-values of `enhanced` from `null_tfce`; vertices flagged at `alpha`.
fn vertex_map(
    statistic: Vec<f64>,
    obs_a: &[f64],
    counts: &[u64],
    null_a: Vec<f64>,
    enhanced: Vec<f64>,
    null_tfce: Vec<f64>,
    (permutations, alpha, df): (usize, f64, f64),
) -> VertexMap {
    let sorted = |x: &[f64]| {
        let mut s = x.to_vec();
        s.sort_by(f64::total_cmp);
        s
    };
    let p: Vec<f64> = counts
        .iter()
        .map(|&k| (1 + k) as f64 / (1 + permutations) as f64)
        .collect();
    let sa = sorted(&null_a);
    let p_fwe: Vec<f64> = obs_a.iter().map(|&a| exceed_p(&sa, a)).collect();
    let q = bh_qvalues(&p);
    let st = sorted(&null_tfce);
    let p_tfce: Vec<f64> = if enhanced.is_empty() {
        Vec::new()
    } else {
        enhanced.iter().map(|&x| exceed_p(&st, x.abs())).collect()
    };
    let count = |x: &[f64]| x.iter().filter(|&&p| p <= alpha).count();
    VertexMap {
        flagged_fwe: count(&p_fwe),
        flagged_q: count(&q),
        flagged_tfce: count(&p_tfce),
        statistic,
        p,
        p_fwe,
        q,
        tfce: enhanced,
        p_tfce,
        null_max: null_a.iter().map(|&a| from_a(a, df)).collect(),
        null_max_tfce: null_tfce,
    }
}

/// The mean difference x̄_b − x̄_a per vertex and its component along the mean's normal.
fn mean_difference(
    surface: &Surface,
    labels: &[usize],
    (na, nb): (usize, usize),
) -> (Vec<[f64; 3]>, Vec<f64>) {
    let difference: Vec<[f64; 3]> = (0..surface.mean.len())
        .map(|v| {
            let mut d = [0.0; 3];
            for (p, &l) in surface.points.iter().zip(labels) {
                let wgt = if l == 1 {
                    1.0 / nb as f64
                } else {
                    -1.0 / na as f64
                };
                for k in 0..3 {
                    d[k] += wgt * p[v][k];
                }
            }
            d
        })
        .collect();
    let effect = difference
        .iter()
        .zip(&surface.normals)
        .map(|(d, nu)| d[0] * nu[0] + d[1] * nu[1] + d[2] * nu[2])
        .collect();
    (difference, effect)
}

/// The sizes of groups 0 and 1 of `labels` (one per member of `n`); an error unless both are
/// present, nothing else is, and `n ≥ 5`.
fn two_group_sizes(labels: &[usize], n: usize) -> Result<(usize, usize), StatsError> {
    if labels.len() != n {
        return Err(StatsError::LabelCount {
            len: labels.len(),
            n,
        });
    }
    let na = labels.iter().filter(|&&l| l == 0).count();
    let nb = labels.iter().filter(|&&l| l == 1).count();
    if na == 0 || nb == 0 || na + nb != n || n < 5 {
        let groups = usize::from(na > 0) + usize::from(nb > 0);
        return Err(StatsError::TooFewGroups { groups, n });
    }
    Ok((na, nb))
}

/// Per-vertex two-sample tests of the groups `labels` (0 = a, 1 = b; one per member) on the
/// surface data `surface` (module docs; in local frames first with `opts.local_radius`, see
/// `Surface::localized`), with `opts.permutations` seeded permutations. Errors:
/// [`StatsError::LabelCount`]; [`StatsError::TooFewGroups`] unless both groups are present and
/// there are at least 5 members (Hotelling's T² in 3-D needs `n − 2 ≥ 3`); [`StatsError::Option`];
/// [`StatsError::LocalFrame`].
pub fn two_sample_tests(
    surface: &Surface,
    labels: &[usize],
    opts: &VertexTestOptions,
) -> Result<VertexTests, StatsError> {
    opts.validate()?;
    two_group_sizes(labels, surface.points.len())?;
    match opts.local_radius {
        Some(r) => tests_of(&surface.localized(r)?, labels, opts),
        None => tests_of(surface, labels, opts),
    }
}

/// [`two_sample_tests`] on surface data already in the frames `opts` asks for (the study
/// localizes its members once for all its contrasts and models).
pub(crate) fn tests_of(
    surface: &Surface,
    labels: &[usize],
    opts: &VertexTestOptions,
) -> Result<VertexTests, StatsError> {
    let n = surface.points.len();
    let (na, nb) = two_group_sizes(labels, n)?;
    let nv = surface.mean.len();
    let (w, degenerate) = whiten(&surface.points, &surface.normals);
    // Sum the smaller group (fewer additions); its sum is −(the other's), hence the sign.
    let hot_label = usize::from(nb < na);
    let kernel = Kernel {
        w: &w,
        hot_label,
        sign: if hot_label == 0 { -1.0 } else { 1.0 },
        kappa: n as f64 / (na * nb) as f64,
        df: (n - 2) as f64,
        tfce: opts
            .tfce
            .map(|o| Tfce::new(nv, &surface.faces, surface.areas.clone(), o)),
        nv,
    };
    let (kappa, df, sign) = (kernel.kappa, kernel.df, kernel.sign);

    // The observed maps, through the permutations' own kernel.
    let (obs_at, obs_sig) = kernel.observed(labels);
    let obs_as: Vec<f64> = obs_sig.iter().map(|s| kappa * s * s).collect();
    let (obs_tfce_t, obs_tfce_s) = match &kernel.tfce {
        Some(tf) => {
            let mut tmap = vec![0.0; nv];
            let mut smap = vec![0.0; nv];
            kernel.t_maps(&obs_at, &obs_sig, &mut tmap, &mut smap);
            let mut scratch = TfceScratch::default();
            let mut a = vec![0.0; nv];
            let mut b = vec![0.0; nv];
            tf.enhance(&tmap, &mut a, &mut scratch);
            tf.enhance(&smap, &mut b, &mut scratch);
            (a, b)
        }
        None => (Vec::new(), Vec::new()),
    };

    let perms = Permutations::new(
        labels,
        &super::PermanovaOptions {
            permutations: opts.permutations,
            seed: opts.seed,
        },
    );
    let chunks: Vec<std::ops::Range<usize>> = (0..opts.permutations)
        .step_by(CHUNK)
        .map(|s| s..(s + CHUNK).min(opts.permutations))
        .collect();
    let outs: Vec<ChunkOut> = chunks
        .par_iter()
        .map(|r| kernel.null_chunk(&perms.labels, r.clone(), &obs_at, &obs_as))
        .collect();
    let (count_t, count_s, [max_t, max_s, max_tt, max_ts]) = merge_chunks(outs, nv);
    let alpha = opts.alpha;
    let consts = (opts.permutations, alpha, df);
    let t2: Vec<f64> = obs_at.iter().map(|&a| from_a(a, df)).collect();
    let tvals: Vec<f64> = obs_sig.iter().map(|&s| t_of(s, kappa, df, sign)).collect();
    let hotelling = vertex_map(t2, &obs_at, &count_t, max_t, obs_tfce_t, max_tt, consts);
    let mut normal = vertex_map(tvals, &obs_as, &count_s, max_s, obs_tfce_s, max_ts, consts);
    normal.null_max = normal.null_max.iter().map(|x| x.sqrt()).collect();
    let (difference, effect) = mean_difference(surface, labels, (na, nb));
    Ok(VertexTests {
        members: n,
        vertices: nv,
        sizes: [na, nb],
        permutations: opts.permutations,
        seed: opts.seed,
        alpha,
        local_radius: opts.local_radius,
        hotelling,
        normal,
        difference,
        effect,
        degenerate,
    })
}

/// [`two_sample_tests`] on raw clouds: `clouds` (`N`, each `#V by 3`, in correspondence, any
/// pose) put in Procrustes coordinates around their Karcher mean in `group`
/// (`Surface::of_clouds`, with `opts.scale`), in local frames with `opts.local_radius`
/// (`Surface::localized`), over `faces`, tested by `labels` (0/1). Returns the tests and the
/// surface data they were computed on.
pub fn vertex_tests(
    clouds: &[Vec<[f64; 3]>],
    faces: &[[u32; 3]],
    labels: &[usize],
    group: Group,
    opts: &VertexTestOptions,
) -> Result<(VertexTests, Surface), StatsError> {
    opts.validate()?;
    two_group_sizes(labels, clouds.len())?;
    let mut surface = Surface::of_clouds(clouds, faces, group, opts.scale)?;
    if let Some(r) = opts.local_radius {
        surface = surface.localized(r)?;
    }
    Ok((tests_of(&surface, labels, opts)?, surface))
}

mod kernel;
mod local;
mod whiten;

#[cfg(test)]
mod tests;
