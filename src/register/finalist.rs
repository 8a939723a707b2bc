//! The finalists carried to the end: each warped through the whole signature schedule, then
//! refined spectrally, and measured by its correspondence's isometric distortion, so that
//! [`super::candidates::decide`] can choose by D · M.

use super::candidates::{decision_key, target_at};
use super::distortion::correspondence_distortion;
use super::objective::FeatureField;
use super::optimize::{run_schedule, WarpRun};
use super::spectral::{self, SpectralPair};
use super::{CandidateScore, RegisterOptions};
use crate::mesh::Mesh;
use crate::progress::{Offset, Progress};
use crate::remesh::ParametrizedSurface;
use crate::sphere::rotation::{mat_vec, Mat3};

/// The two sides of a registration as the warp sees them: A's surface and features, B's
/// surface and features, the samples K of the warp, and the eigenpairs of the spectral
/// refinement (none: no refinement).
pub(crate) struct FieldPair<'a> {
    /// A with its parametrization.
    pub a: &'a ParametrizedSurface,
    /// A's features.
    pub field_a: &'a FeatureField<'a>,
    /// B with its parametrization.
    pub b: &'a ParametrizedSurface,
    /// B's features.
    pub field_b: &'a FeatureField<'a>,
    /// The warp's samples (an icosphere).
    pub ks: &'a Mesh,
    /// Both spectra for the refinement.
    pub spectral: Option<&'a SpectralPair<'a>>,
}

impl FieldPair<'_> {
    /// The isometric distortion of B's vertices sent to `targets` on A's sphere.
    pub(crate) fn distortion(&self, targets: &[[f64; 3]]) -> f64 {
        correspondence_distortion(&self.a.surface, &self.a.locator, &self.b.surface, targets)
    }

    /// B's vertices turned by `rotation` (the warp's starting points).
    pub(crate) fn start(&self, rotation: &Mat3) -> Vec<[f64; 3]> {
        self.b
            .locator
            .points()
            .iter()
            .map(|p| mat_vec(rotation, *p))
            .collect()
    }
}

/// A finalist carried through the warp (and the refinement): its candidate index, its warp,
/// the decision key, the signature warp alone (kept in case the refined targets cannot be
/// untangled) and its targets for B's vertices.
pub(crate) struct Finalist {
    pub index: usize,
    pub run: WarpRun,
    pub decision: f64,
    pub plain: Option<WarpRun>,
    pub targets: Vec<[f64; 3]>,
}

/// Warps every finalist (indices into `starts`) through the whole signature schedule, one
/// progress step per schedule step of every finalist; records each one's final mismatch in
/// `scores`.
pub(crate) fn warp_finalists(
    pair: &FieldPair,
    starts: &[(Mat3, &'static str)],
    finalists: &[usize],
    scores: &mut [CandidateScore],
    opts: &RegisterOptions,
    progress: &dyn Progress,
) -> Vec<(usize, WarpRun)> {
    let per_run = opts.schedule.len() as u64;
    progress.begin("warp", Some(finalists.len() as u64 * per_run));
    let mut runs = Vec::new();
    for (j, &i) in finalists.iter().enumerate() {
        let target = target_at(pair.field_b, pair.ks, &starts[i].0);
        let run = run_schedule(
            pair.field_a,
            pair.ks.positions(),
            pair.ks.faces(),
            &target,
            &opts.schedule,
            opts,
            &Offset::new(progress, j as u64 * per_run),
        );
        if let Some(s) = scores.get_mut(i) {
            s.warped = Some(run.after);
        }
        runs.push((i, run));
    }
    progress.end();
    runs
}

/// The spectral refinement of every warped finalist (when the pair has spectra and the
/// options a refinement schedule) and its decision key: the correspondence's isometric
/// distortion times the final data term (the data term alone cannot tell an intrinsic
/// near-symmetry from the truth). Records the distortions and keys in `scores`.
pub(crate) fn refine_finalists(
    pair: &FieldPair,
    starts: &[(Mat3, &'static str)],
    runs: Vec<(usize, WarpRun)>,
    scores: &mut [CandidateScore],
    opts: &RegisterOptions,
    progress: &dyn Progress,
) -> Vec<Finalist> {
    let refine = pair.spectral.filter(|_| !opts.spectral.is_empty());
    if refine.is_some() {
        progress.begin(
            "spectral refinement",
            Some((opts.spectral.len() * runs.len()) as u64),
        );
    }
    let kp = pair.ks.positions();
    let mut done = Vec::new();
    for (j, (i, run)) in runs.into_iter().enumerate() {
        let rotation = starts[i].0;
        let start = pair.start(&rotation);
        let plain_targets = run.warp.apply_all(&start);
        let d_sig = pair.distortion(&plain_targets);
        let f = match refine {
            Some(spectra) => {
                let refined = spectral::refine(
                    spectra,
                    plain_targets,
                    (kp, pair.ks.faces()),
                    &rotation,
                    run.warp.apply_all(kp),
                    &opts.spectral,
                    (opts.spectral_barrier, opts.max_iterations, opts.tol),
                    &Offset::new(progress, (j * opts.spectral.len()) as u64),
                );
                let last = refined.stats.last().map_or(f64::NAN, |s| s.data);
                let plain = run.clone();
                let mut full = run;
                full.warp.steps.extend(refined.steps);
                full.steps.extend(refined.stats);
                let targets = full.warp.apply_all(&start);
                let d_ref = pair.distortion(&targets);
                if let Some(s) = scores.get_mut(i) {
                    s.refined = Some(last);
                    s.refined_distortion = Some(d_ref);
                }
                Finalist {
                    index: i,
                    run: full,
                    decision: decision_key(d_ref, last),
                    plain: Some(plain),
                    targets,
                }
            }
            None => Finalist {
                index: i,
                decision: decision_key(d_sig, run.after),
                run,
                plain: None,
                targets: plain_targets,
            },
        };
        if let Some(s) = scores.get_mut(i) {
            s.distortion = Some(d_sig);
            s.decision = Some(f.decision);
        }
        done.push(f);
    }
    if refine.is_some() {
        progress.end();
    }
    done
}
