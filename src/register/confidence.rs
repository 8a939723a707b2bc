//! Confidence of a registration: how sure the basin decision is and how close the output is to
//! an isometry, in [0, 1].
//!
//! Formula: with D₁ the output's correspondence distortion ([`super::distortion`]) and m the
//! relative margin (K₂ − K₁) / K₁ of the basin decision's key (distortion times final data
//! term, [`super::CandidateScore::decision`]) over the runner-up finalist,
//!
//! c = min(c_m, c_D),  c_m = clamp((m − M_LOW) / (M_HIGH − M_LOW), 0, 1),
//! c_D = clamp((D_HIGH − D₁) / (D_HIGH − D_LOW), 0, 1),
//!
//! and c_m = 1 when there was a single finalist (every other rigid start's first warp step was
//! more than `finalist_ratio` times the best). A result below [`WARN_BELOW`] carries a warning.
//!
//! Why these two: a wrong basin of an intrinsic near-symmetry (left arm on right arm) is found at
//! a small margin over the right one or at a large distortion (the limbs twisted), and a
//! non-isometric pair (two different animals) is at a large distortion whatever the basin; the
//! signature mismatch cannot see either. The levels are calibrated on the correspondence
//! benchmark (validation/correspondence_bench.py, tosca5k and the re-triangulated pose
//! families): every pair above 10 % of √area in geodesic error is below [`WARN_BELOW`], and the
//! levels are set so that as few right pairs as possible are (docs/registration.md gives the
//! measured figures).

/// Margin at and below which the basin decision carries no confidence: the ambiguity margin of
/// the numerics standard ([`super::AMBIGUITY_MARGIN`], 5 %).
pub(crate) const MARGIN_LOW: f64 = 0.05;
/// Margin at and above which the basin decision is fully confident (3× the ambiguity margin;
/// the 0.5 level is a 10 % margin).
pub(crate) const MARGIN_HIGH: f64 = 0.15;
/// Distortion at and below which the output is fully confident (calibrated on the
/// correspondence benchmark, docs/registration.md).
pub(crate) const DISTORTION_LOW: f64 = 1.3;
/// Distortion at and above which the output carries no confidence (the 0.5 level is 1.6).
pub(crate) const DISTORTION_HIGH: f64 = 1.9;
/// A registration whose confidence is below this is warned about.
pub(crate) const WARN_BELOW: f64 = 0.5;

/// The confidence c in [0, 1] of a registration whose output has correspondence distortion
/// `distortion` and whose basin decision had relative margin `margin` (`None`: one finalist).
/// A NaN distortion (unknown, e.g. against a template) leaves the margin term alone.
pub(crate) fn confidence(distortion: f64, margin: Option<f64>) -> f64 {
    let ramp = |x: f64| x.clamp(0.0, 1.0);
    let cm = margin.map_or(1.0, |m| ramp((m - MARGIN_LOW) / (MARGIN_HIGH - MARGIN_LOW)));
    let cd = if distortion.is_nan() {
        1.0
    } else {
        ramp((DISTORTION_HIGH - distortion) / (DISTORTION_HIGH - DISTORTION_LOW))
    };
    cm.min(cd)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn confidence_is_the_weaker_term_and_monotone() {
        assert_eq!(confidence(0.5, None), 1.0);
        assert_eq!(confidence(0.5, Some(1.0)), 1.0);
        assert_eq!(confidence(DISTORTION_HIGH, Some(1.0)), 0.0);
        assert_eq!(confidence(0.5, Some(MARGIN_LOW)), 0.0);
        let mid_m = 0.5 * (MARGIN_LOW + MARGIN_HIGH);
        assert!((confidence(0.5, Some(mid_m)) - 0.5).abs() < 1e-12);
        let mid_d = 0.5 * (DISTORTION_LOW + DISTORTION_HIGH);
        assert!((confidence(mid_d, None) - 0.5).abs() < 1e-12);
        assert!((confidence(mid_d, Some(mid_m)) - 0.5).abs() < 1e-12);
        let mut last = 1.0;
        for i in 0..50 {
            let c = confidence(DISTORTION_LOW + 0.05 * i as f64, Some(0.3));
            assert!(c <= last);
            last = c;
        }
        assert_eq!(confidence(f64::NAN, Some(1.0)), 1.0);
    }
}
