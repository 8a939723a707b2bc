//! The H² Fréchet mean of a family by the inductive (sequential) mean along geodesics.
//!
//! **Method.** `μ_1 = s_1`, and `μ_k` is the point at `t = 1/k` of the H² geodesic from
//! `μ_{k−1}` to `s_k` (Sturm, "Probability measures on metric spaces of nonpositive curvature",
//! 2003; Ho, Cheng, Salehian, Vemuri & Vemuri, "Recursive Karcher expectation estimators and
//! geometric law of large numbers", AISTATS 2013): `k − 1` geodesic solves for `k` shapes, each
//! with its own `T_k = k ⌈(T − 1)/k⌉ + 1` shapes so that `t = 1/k` is a node of the path.
//! Every member is centred, scaled to unit area and turned onto the running mean by
//! [`super::geodesic::aligned_endpoints`]; the result is in the first member's frame.
//!
//! **Why this and not a Karcher iteration.** A Karcher step needs the H² logarithm of every
//! member at the current mean, i.e. `k` geodesic solves per iteration and several iterations;
//! the inductive mean needs `k − 1` solves in all. It depends on the order of the members;
//! [`H2Mean::frechet`] reports the mean's Fréchet function `Σ_i d(μ, s_i)²` (one more solve per
//! member) so that the estimate can be judged against, e.g., the best member.

use super::geodesic::{h2_geodesic_with_progress, GeodesicOptions};
use super::ElasticError;
use crate::progress::{Progress, Silent};
use serde::{Deserialize, Serialize};

type V3 = [f64; 3];

/// Options of [`h2_mean`] (every field has a default; a JSON object may give any subset, the
/// nested `geodesic` too, an unknown name is an error).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MeanOptions {
    /// The geodesics' options (their `frames` is the `T` above, default 9).
    pub geodesic: GeodesicOptions,
    /// Whether to evaluate the Fréchet function at the mean (one geodesic per member; default
    /// true).
    pub frechet: bool,
}

impl Default for MeanOptions {
    fn default() -> Self {
        MeanOptions {
            geodesic: GeodesicOptions::default(),
            frechet: true,
        }
    }
}

impl MeanOptions {
    /// Checks every option's range (the geodesics').
    pub fn validate(&self) -> Result<(), ElasticError> {
        self.geodesic.validate()
    }
}

/// An H² mean and its diagnostics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct H2Mean {
    /// The mean shape, `#V by 3` (near unit area).
    #[serde(skip)]
    pub mean: Vec<V3>,
    /// The energy of each inductive step's geodesic (`k − 1` values).
    pub step_energies: Vec<f64>,
    /// Whether every geodesic solve converged.
    pub converged: bool,
    /// `d(μ, s_i)` for every member, when asked for.
    pub distances: Option<Vec<f64>>,
    /// `Σ_i d(μ, s_i)²`, when asked for.
    pub frechet: Option<f64>,
    /// L-BFGS iterations over all solves.
    pub iterations: usize,
}

/// The inductive H² mean of `shapes` (each `#V by 3`, in correspondence on `faces`).
pub fn h2_mean<S: AsRef<[V3]> + Sync>(
    shapes: &[S],
    faces: &[[u32; 3]],
    options: &MeanOptions,
) -> Result<H2Mean, ElasticError> {
    h2_mean_with_progress(shapes, faces, options, &Silent)
}

/// [`h2_mean`] with progress (one phase per geodesic solve).
pub(crate) fn h2_mean_with_progress<S: AsRef<[V3]> + Sync>(
    shapes: &[S],
    faces: &[[u32; 3]],
    options: &MeanOptions,
    progress: &dyn Progress,
) -> Result<H2Mean, ElasticError> {
    options.validate()?;
    super::check_shapes(shapes, faces)?;
    let first = shapes[0].as_ref();
    let mut mean = super::geodesic::unit_area(first, faces);
    let mut step_energies = Vec::new();
    let mut converged = true;
    let mut iterations = 0;
    let t = options.geodesic.frames.max(3) - 1;
    for (k, s) in shapes.iter().enumerate().skip(1) {
        let k1 = k + 1;
        let frames = k1 * t.div_ceil(k1) + 1;
        let o = GeodesicOptions {
            frames,
            ..options.geodesic
        };
        let g = h2_geodesic_with_progress(&mean, s.as_ref(), faces, &o, progress)?;
        converged &= g.converged;
        iterations += g.stages.iter().map(|s| s.iterations).sum::<usize>();
        step_energies.push(g.energy);
        mean = g.frames[(frames - 1) / k1].clone();
    }
    let (distances, frechet) = if options.frechet {
        let mut d = Vec::with_capacity(shapes.len());
        for s in shapes {
            let g =
                h2_geodesic_with_progress(&mean, s.as_ref(), faces, &options.geodesic, progress)?;
            converged &= g.converged;
            iterations += g.stages.iter().map(|s| s.iterations).sum::<usize>();
            d.push(g.distance);
        }
        let f = d.iter().map(|x| x * x).sum();
        (Some(d), Some(f))
    } else {
        (None, None)
    };
    Ok(H2Mean {
        mean,
        step_energies,
        converged,
        distances,
        frechet,
        iterations,
    })
}
