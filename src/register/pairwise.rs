//! The pairwise driver: the entry points ([`register`], [`register_to`] with a prepared
//! [`RegisterTarget`] that the groupwise registration reuses), the rigid stage and B's
//! signatures, then the starts and their decision ([`super::candidates`]), the finalists' warp
//! and refinement ([`super::finalist`]) and the bijective map ([`super::bijective`]).

use super::bijective::bijective_map;
use super::candidates;
use super::confidence::{confidence, WARN_BELOW};
use super::features::{self, Spectrum};
use super::finalist::{refine_finalists, warp_finalists, FieldPair, Finalist};
use super::objective::FeatureField;
use super::spectral::SpectralPair;
use super::{RegisterError, RegisterOptions, RegisterTimes, Registration};
use super::{AMBIGUITY_MARGIN, MISMATCH_WARNING};
use crate::align::{align_to_with_progress, AlignTarget};
use crate::progress::{phase, Progress};
use crate::remesh::ParametrizedSurface;
use crate::sphere::icosphere::icosphere;
use crate::sphere::rotation::{rotation_distance, Mat3};
use std::time::Instant;

/// Features of a surface: row-major #V × times.
pub(crate) fn flat(rows: &[Vec<f64>]) -> Vec<f64> {
    rows.iter().flatten().copied().collect()
}

/// A's side of a registration, prepared once and reused for every B registered onto it: A
/// remeshed over K (the rigid stage's target), A's diffusion times and signatures.
pub struct RegisterTarget<'a> {
    /// A with its parametrization.
    pub surface: &'a ParametrizedSurface,
    /// The rigid stage's target (A's normals and points over K).
    pub align: AlignTarget,
    /// Diffusion times of the signatures (A's spectrum; B's signatures use the same).
    pub times: Vec<f64>,
    /// A's signatures, #V_A rows of `times.len()` values, row-major.
    pub features: Vec<f64>,
    /// A's eigenpairs (the spectral refinement's functional maps).
    pub spectrum: Spectrum,
}

impl<'a> RegisterTarget<'a> {
    /// Prepares A (rigid-stage target, eigenpairs, signatures) under `opts`.
    pub fn new(a: &'a ParametrizedSurface, opts: &RegisterOptions) -> Result<Self, RegisterError> {
        opts.validate()?;
        let spec = features::spectrum(&a.surface, opts.eigenpairs, 0)?;
        Self::with_spectrum(a, &spec, opts)
    }

    fn with_spectrum(
        a: &'a ParametrizedSurface,
        spec: &Spectrum,
        opts: &RegisterOptions,
    ) -> Result<Self, RegisterError> {
        let times = features::diffusion_times(spec, opts.times);
        let features = flat(&features::heat_signatures(spec, &times));
        let align = AlignTarget::new(a, opts.align.level, opts.align.normals)?;
        Ok(RegisterTarget {
            surface: a,
            align,
            times,
            features,
            spectrum: spec.clone(),
        })
    }

    fn field(&self) -> FeatureField<'_> {
        FeatureField {
            locator: &self.surface.locator,
            values: &self.features,
            dim: self.times.len(),
        }
    }
}

/// Registers B onto A (see the [module documentation](super)): returns B's registered sphere
/// points and the record. `a`, `b`: surfaces with their parametrizations (any connectivity
/// each).
///
/// Reports its phases ("eigenpairs", "rigid alignment", "rigid candidates", "warp",
/// "untangling", "check") to `progress`. A's and B's eigenpairs are computed in parallel.
pub fn register(
    a: &ParametrizedSurface,
    b: &ParametrizedSurface,
    opts: &RegisterOptions,
    progress: &dyn Progress,
) -> Result<Registration, RegisterError> {
    let t0 = Instant::now();
    opts.validate()?;
    let mut before = RegisterTimes::default();
    let t = Instant::now();
    let (sa, sb) = phase(progress, "eigenpairs", None, || {
        rayon::join(
            || features::spectrum(&a.surface, opts.eigenpairs, 0),
            || features::spectrum(&b.surface, opts.eigenpairs, 1),
        )
    });
    let (sa, sb) = (sa?, sb?);
    before.features_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let target = RegisterTarget::with_spectrum(a, &sa, opts)?;
    before.align_s = t.elapsed().as_secs_f64();
    register_after(&target, b, &sb, opts, progress, (t0, before))
}

/// Registers B onto a prepared target (A's features computed once for many B, e.g. a family
/// registered to one reference); otherwise as [`register`].
///
/// Reports its phases (those of [`register`]) to `progress`.
pub fn register_to(
    target: &RegisterTarget,
    b: &ParametrizedSurface,
    opts: &RegisterOptions,
    progress: &dyn Progress,
) -> Result<Registration, RegisterError> {
    let t0 = Instant::now();
    opts.validate()?;
    let t = Instant::now();
    let sb = phase(progress, "eigenpairs", None, || {
        features::spectrum(&b.surface, opts.eigenpairs, 1)
    })?;
    let before = RegisterTimes {
        features_s: t.elapsed().as_secs_f64(),
        ..RegisterTimes::default()
    };
    register_after(target, b, &sb, opts, progress, (t0, before))
}

/// [`register_prepared`] after the work of a public entry point begun at `start.0`, whose
/// seconds on features and on A's side (`start.1`) are added to the record's phases.
fn register_after(
    target: &RegisterTarget,
    b: &ParametrizedSurface,
    sb: &Spectrum,
    opts: &RegisterOptions,
    progress: &dyn Progress,
    start: (Instant, RegisterTimes),
) -> Result<Registration, RegisterError> {
    let (t0, before) = start;
    let mut r = register_prepared(target, b, sb, opts, progress)?;
    r.times.features_s += before.features_s;
    r.times.align_s += before.align_s;
    r.time_s = t0.elapsed().as_secs_f64();
    Ok(r)
}

/// The rigid stage, B's signatures, the warp and the bijective map, with B's spectrum given.
pub(crate) fn register_prepared(
    target: &RegisterTarget,
    b: &ParametrizedSurface,
    sb: &Spectrum,
    opts: &RegisterOptions,
    progress: &dyn Progress,
) -> Result<Registration, RegisterError> {
    let t0 = Instant::now();
    let t = Instant::now();
    let al = phase(progress, "rigid alignment", None, || {
        align_to_with_progress(&target.align, b, &opts.align, progress)
    })?;
    let align_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let fb = flat(&features::heat_signatures(sb, &target.times));
    let features_s = t.elapsed().as_secs_f64();
    let field_b = FeatureField {
        locator: &b.locator,
        values: &fb,
        dim: target.times.len(),
    };
    let ks = icosphere(opts.sample_level)?;
    let (rotations, winner) = candidates::rigid_rotations(&al, opts);
    let spectra = SpectralPair {
        a: &target.spectrum,
        locator: &target.surface.locator,
        b: sb,
        locator_b: &b.locator,
    };
    let field_a = target.field();
    let pair = FieldPair {
        a: target.surface,
        field_a: &field_a,
        b,
        field_b: &field_b,
        ks: &ks,
        spectral: Some(&spectra),
    };
    let mut r = register_fields(&pair, &rotations, winner, opts, progress)?;
    r.times.align_s = align_s;
    r.times.features_s = features_s;
    r.time_s = t0.elapsed().as_secs_f64();
    Ok(r)
}

/// Scores the rigid starts (`rotations`, `winner` the rigid stage's own choice, plus the global
/// search's) by the first schedule step, carries the finalists through the warp and the
/// refinement, decides by D · M and makes the winner's map bijective.
pub(crate) fn register_fields(
    pair: &FieldPair,
    rotations: &[Mat3],
    winner: usize,
    opts: &RegisterOptions,
    progress: &dyn Progress,
) -> Result<Registration, RegisterError> {
    let t0 = Instant::now();
    let mut times = RegisterTimes::default();
    let t = Instant::now();
    let starts = candidates::distinct_starts(rotations, winner, pair.field_a, pair.field_b, opts);
    let mut scores =
        candidates::score(&starts, pair.field_a, pair.field_b, pair.ks, opts, progress);
    times.candidates_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let finalists = candidates::finalists(&scores, opts);
    let runs = warp_finalists(pair, &starts, &finalists, &mut scores, opts, progress);
    times.warp_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let mut done = refine_finalists(pair, &starts, runs, &mut scores, opts, progress);
    times.spectral_s = t.elapsed().as_secs_f64();
    let keys: Vec<(f64, usize, &[[f64; 3]])> = done
        .iter()
        .map(|f| (f.decision, f.index, f.targets.as_slice()))
        .collect();
    let (winner, runner_up) = candidates::decide(&keys);
    for f in &done {
        if let Some(s) = scores.get_mut(f.index) {
            s.arc_to_winner_deg =
                Some(candidates::mean_arc(&f.targets, &done[winner].targets).to_degrees());
        }
    }
    let runner_up = runner_up.map(|j| (done[j].index, done[j].decision));
    let ambiguous =
        runner_up.is_some_and(|(_, d)| d <= done[winner].decision * (1.0 + AMBIGUITY_MARGIN));
    let Finalist {
        index: chosen,
        run,
        decision: run_final,
        plain: signature_only,
        ..
    } = done.swap_remove(winner);
    let rotation = starts[chosen].0;
    let mut r = bijective_map(pair.b, &rotation, &run, opts, progress, &mut times)?;
    if let (Some(_), Some(plain)) = (&r.final_step.projection, &signature_only) {
        // The untangling of the refined targets failed: the signature warp's targets are
        // tried before the homotopy projection is accepted.
        let alt = bijective_map(pair.b, &rotation, plain, opts, progress, &mut times)?;
        if alt.final_step.projection.is_none() {
            r = alt;
            r.final_step.spectral_dropped = true;
        }
    }
    r.rigid_winner = chosen == 0;
    r.ambiguous = ambiguous;
    r.distortion = pair.distortion(&r.sphere);
    r.basin_margin = runner_up.map(|(_, d)| (d - run_final) / run_final);
    r.confidence = confidence(r.distortion, r.basin_margin);
    let runner_up = runner_up.map(|(i, d)| (rotation_distance(&starts[i].0, &rotation), d));
    r.warnings = warnings(&r, run.after, run_final, ambiguous, runner_up);
    r.candidates = scores;
    r.times = times;
    r.time_s = t0.elapsed().as_secs_f64();
    Ok(r)
}

/// The warnings of a registration: two finalists too close to decide (`runner_up`: its angle
/// from the winner's start, radians, and its decision key against the winner's `decision`), a
/// signature mismatch left above [`MISMATCH_WARNING`] after the warp (`mismatch`), a confidence
/// below [`WARN_BELOW`].
fn warnings(
    r: &Registration,
    mismatch: f64,
    decision: f64,
    ambiguous: bool,
    runner_up: Option<(f64, f64)>,
) -> Vec<String> {
    let mut out = Vec::new();
    if ambiguous {
        out.push(format!(
            "two rigid starts {:.0}° apart end within {:.0} % of each other's decision key, \
             distortion times mismatch ({:.4} and {:.4}): the correspondence may be that of a \
             near-symmetry",
            runner_up.map_or(0.0, |r| r.0).to_degrees(),
            100.0 * AMBIGUITY_MARGIN,
            decision,
            runner_up.map_or(f64::NAN, |r| r.1),
        ));
    }
    if mismatch > MISMATCH_WARNING {
        out.push(format!(
            "the signatures still disagree after the warp (mismatch {mismatch:.3}, above \
             {MISMATCH_WARNING}). {}",
            crate::advice::REGISTER_MISMATCH.text
        ));
    }
    if r.confidence < WARN_BELOW {
        out.push(format!(
            "low confidence {:.2} (below {WARN_BELOW}): the correspondence's distortion is {:.3}{}; \
             the map may put a part on its mirror image or the shapes may not be isometric",
            r.confidence,
            r.distortion,
            r.basin_margin.map_or(String::new(), |m| format!(
                ", {:.0} % below the runner-up basin's",
                100.0 * m / (1.0 + m)
            )),
        ));
    }
    out
}
