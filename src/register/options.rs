//! Options of the registration stage: [`RegisterOptions`] with its warp schedule
//! ([`StepSpec`]) and the untangling's options ([`UntangleOptions`]), nested as the rigid
//! stage's are ([`AlignOptions`]).

use super::spectral::SpectralStep;
use crate::align::AlignOptions;
use crate::options::{require, OptionError};
use serde::{Deserialize, Serialize};

/// The registration's rigid-stage options: [`AlignOptions::default`] with 6 refined candidates
/// instead of 12 (see [`RegisterOptions::align`]).
pub(crate) fn rigid_defaults() -> AlignOptions {
    AlignOptions {
        top: 6,
        ..AlignOptions::default()
    }
}

/// Reads [`RegisterOptions::align`]: the fields given, over [`rigid_defaults`] (not over
/// [`AlignOptions::default`], which a nested object would otherwise start from), with
/// [`AlignOptions`]' own checks of names and types.
fn align_over_rigid_defaults<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<AlignOptions, D::Error> {
    crate::options::over_base(d, rigid_defaults(), "the rigid defaults")
}

/// One warp step of the schedule: harmonic degree and penalty weight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepSpec {
    /// Highest spherical-harmonic degree L (2L(L+2) coefficients).
    pub degree: usize,
    /// Penalty weight λ of Σ l(l+1) c².
    pub lambda: f64,
}

/// Options of the untangling of the warp's targets ([`super::untangle::untangle`]; every field
/// has a default, JSON objects may give any subset).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UntangleOptions {
    /// Regularity weight μ (default 1: the data and the regularity terms are both counted per
    /// element, a vertex one edge from its target against a triangle at twice its reference's
    /// distortion).
    pub weight: f64,
    /// Cap on the ε rounds (default 30; the shared pose pairs need 2–3).
    pub rounds: usize,
    /// Cap on the L-BFGS iterations of one round (default 100).
    pub iterations: usize,
}

impl Default for UntangleOptions {
    fn default() -> Self {
        UntangleOptions {
            weight: 1.0,
            rounds: 30,
            iterations: 100,
        }
    }
}

/// Options of [`super::register`] (every field has a default; JSON objects may give any subset).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RegisterOptions {
    /// Options of the rigid stage (default `rigid_defaults`: [`AlignOptions::default`] with
    /// `top` 6, normal fields on the level-5 icosphere, where the rigid alignment was measured;
    /// every screened candidate is then scored by a warp step, and the global search over SO(3)
    /// supplies the starts the rigid screen misses, so more candidates would only lengthen that
    /// stage). A JSON object gives any subset, the other fields keeping these defaults.
    #[serde(deserialize_with = "align_over_rigid_defaults")]
    pub align: AlignOptions,
    /// Score every screened rigid candidate by the first warp step and keep the lowest
    /// (default true: on `smpl_pair` the rigid winner puts the woman's back on the man's front,
    /// 0.52 √area after registration, the rescored candidate 0.025); false keeps the rigid
    /// stage's own winner.
    pub score_candidates: bool,
    /// Add the rotations of a global search over SO(3) of the signatures' correlation
    /// (`super::global`) to the candidates (default true: every rigid candidate can lie in a
    /// wrong basin, docs/registration.md).
    pub global_search: bool,
    /// Finalists: the best candidate of each basin whose first warp step is within this factor
    /// of the best first step is carried through the whole warp and decided by the
    /// correspondence's isometric distortion (default 4; the first step cannot tell an
    /// intrinsic near-symmetry from the truth, see docs/registration.md).
    pub finalist_ratio: f64,
    /// At most this many finalists (default 5; each costs one signature warp and one spectral
    /// refinement).
    pub max_finalists: usize,
    /// Laplace–Beltrami eigenpairs per surface (default 100; fewer register less accurately,
    /// docs/results.md, "Measurements behind the defaults").
    pub eigenpairs: usize,
    /// Diffusion times of the heat kernel signatures (default 8; more did not help).
    pub times: usize,
    /// Level of the icosphere whose vertices are the objective's samples (default 4: 2,562
    /// points, ~4° apart, finer than the finest step's fields).
    pub sample_level: u32,
    /// Warp steps, coarse to fine (default degrees 4, 4, 8, 8 with λ = 0.01).
    pub schedule: Vec<StepSpec>,
    /// Stages of the spectral refinement after the warp (`super::spectral`; default k = 10,
    /// 20, 30, 40, 60, 80, 100 with degrees 4 … 16, λ = 1e-3; empty turns it off).
    pub spectral: Vec<SpectralStep>,
    /// Weight μ of the spectral stages' area barrier over B's triangles (default 0.1).
    pub spectral_barrier: f64,
    /// Weight μ of the per-step area-distortion barrier (μ/#faces) Σ ln²(det/det₀) over the
    /// sample triangulation (default 1; without a barrier the fold-refusing line search stalls,
    /// docs/results.md, "Measurements behind the defaults").
    pub barrier: f64,
    /// L-BFGS iteration cap per warp step (default 100).
    pub max_iterations: usize,
    /// Relative decrease per iteration below which a warp step stops (after 3 in a row; default
    /// 1e-5).
    pub tol: f64,
    /// Options of the untangling of the warp's targets ([`super::untangle`], default
    /// [`UntangleOptions::default`]).
    pub untangle: UntangleOptions,
    /// Path steps N of the fallback homotopy projection (`super::project`, default 16).
    pub projection_steps: usize,
    /// Cap on the fallback projection's final passes (default 30).
    pub projection_passes: usize,
}

impl Default for RegisterOptions {
    fn default() -> Self {
        RegisterOptions {
            align: rigid_defaults(),
            score_candidates: true,
            global_search: true,
            finalist_ratio: 4.0,
            max_finalists: 5,
            eigenpairs: 100,
            times: 8,
            sample_level: 4,
            schedule: vec![
                StepSpec {
                    degree: 4,
                    lambda: 1e-2,
                },
                StepSpec {
                    degree: 4,
                    lambda: 1e-2,
                },
                StepSpec {
                    degree: 8,
                    lambda: 1e-2,
                },
                StepSpec {
                    degree: 8,
                    lambda: 1e-2,
                },
            ],
            spectral: [
                (10, 4),
                (20, 6),
                (30, 8),
                (40, 10),
                (60, 12),
                (80, 14),
                (100, 16),
            ]
            .iter()
            .map(|&(k, degree)| SpectralStep {
                k,
                degree,
                lambda: 1e-3,
            })
            .collect(),
            spectral_barrier: 0.1,
            barrier: 1.0,
            max_iterations: 100,
            tol: 1e-5,
            untangle: UntangleOptions::default(),
            projection_steps: 16,
            projection_passes: 30,
        }
    }
}

impl RegisterOptions {
    /// Checks every option's range.
    pub fn validate(&self) -> Result<(), OptionError> {
        self.align.validate()?;
        require(
            self.finalist_ratio >= 1.0,
            "finalist_ratio",
            self.finalist_ratio,
            "at least 1 (the best candidate is always a finalist)",
        )?;
        require(
            self.max_finalists >= 1,
            "max_finalists",
            self.max_finalists,
            "at least 1",
        )?;
        require(
            self.eigenpairs >= 2,
            "eigenpairs",
            self.eigenpairs,
            "at least 2 (the constant and one mode)",
        )?;
        require(
            self.times >= 1,
            "times",
            self.times,
            "at least one diffusion time",
        )?;
        require(
            self.sample_level <= 6,
            "sample_level",
            self.sample_level,
            "at most 6 (40,962 samples)",
        )?;
        require(
            !self.schedule.is_empty(),
            "schedule",
            "[]",
            "at least one warp step",
        )?;
        for s in &self.schedule {
            require(
                (1..=32).contains(&s.degree),
                "schedule.degree",
                s.degree,
                "between 1 and 32",
            )?;
            require(
                s.lambda >= 0.0 && s.lambda.is_finite(),
                "schedule.lambda",
                s.lambda,
                "finite and non-negative",
            )?;
        }
        for s in &self.spectral {
            require(
                s.k >= 2,
                "spectral.k",
                s.k,
                "at least 2 (capped at the eigenpairs)",
            )?;
            require(
                (1..=32).contains(&s.degree),
                "spectral.degree",
                s.degree,
                "between 1 and 32",
            )?;
            require(
                s.lambda >= 0.0 && s.lambda.is_finite(),
                "spectral.lambda",
                s.lambda,
                "finite and non-negative",
            )?;
        }
        for (name, v) in [
            ("barrier", self.barrier),
            ("spectral_barrier", self.spectral_barrier),
            ("tol", self.tol),
            ("untangle.weight", self.untangle.weight),
        ] {
            require(
                v >= 0.0 && v.is_finite(),
                name,
                v,
                "finite and non-negative",
            )?;
        }
        require(
            self.untangle.weight > 0.0,
            "untangle.weight",
            self.untangle.weight,
            "positive",
        )?;
        require(
            self.projection_steps >= 1,
            "projection_steps",
            self.projection_steps,
            "at least 1",
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod align_defaults_tests {
    use super::*;

    #[test]
    fn a_partial_align_object_keeps_the_registrations_own_defaults() {
        let o: RegisterOptions = serde_json::from_str(r#"{"align": {"level": 3}}"#).unwrap();
        assert_eq!((o.align.level, o.align.top), (3, 6));
        assert_eq!(o.align.angles, AlignOptions::default().angles);
        let o: RegisterOptions = serde_json::from_str(r#"{"align": {"top": 9}}"#).unwrap();
        assert_eq!(
            (o.align.level, o.align.top),
            (AlignOptions::default().level, 9)
        );
        let o: RegisterOptions = serde_json::from_str("{}").unwrap();
        assert_eq!(o.align.top, 6);
        // The same checks of names and types as a plain AlignOptions object.
        let e = serde_json::from_str::<RegisterOptions>(r#"{"align": {"topp": 9}}"#).unwrap_err();
        assert!(e.to_string().contains("topp"), "{e}");
        assert!(serde_json::from_str::<RegisterOptions>(r#"{"align": {"top": "x"}}"#).is_err());
        assert!(serde_json::from_str::<RegisterOptions>(r#"{"align": 3}"#).is_err());
    }
}
