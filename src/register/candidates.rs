//! The rigid starts of a registration and the decision between them.
//!
//! The starts are the rigid stage's screened rotations (its own choice first) and the global
//! search's ([`super::global`]); a start within [`DUPLICATE_DEG`] of an earlier one begins the
//! warp at the same place and is dropped. Each start is scored by the first step of the warp
//! schedule, and the best of every basin (starts within [`FINALIST_SEPARATION_DEG`] share one)
//! whose score is within `finalist_ratio` of the best becomes a finalist. After the finalists
//! have been warped and refined, the lowest product D · M of the correspondence's isometric
//! distortion D and the final data term M wins ([`decide`]); the runner-up is the best
//! finalist whose map differs from the winner's by at least [`SAME_MAP_DEG`].

use super::objective::FeatureField;
use super::optimize::run_schedule;
use super::{
    global, CandidateScore, RegisterOptions, DUPLICATE_DEG, FINALIST_SEPARATION_DEG, SAME_MAP_DEG,
};
use crate::align::AlignResult;
use crate::mesh::Mesh;
use crate::progress::{Progress, Silent};
use crate::sphere::rotation::{mat_t_vec, rotation_angle, rotation_distance, Mat3};

/// The rotations of the rigid stage to start from: every screened candidate of `al` (or its
/// winner alone when `score_candidates` is off), and the index of the rigid stage's own choice.
pub(crate) fn rigid_rotations(al: &AlignResult, opts: &RegisterOptions) -> (Vec<Mat3>, usize) {
    if opts.score_candidates && !al.refinements.is_empty() {
        let r: Vec<Mat3> = al.refinements.iter().map(|d| d.rotation).collect();
        let w = al.best.min(r.len() - 1);
        (r, w)
    } else {
        (vec![al.rotation], 0)
    }
}

/// The distinct starts: `rotations[winner]` first, the other rigid rotations, then the global
/// search's (when `opts.global_search`), each with its source; a start within
/// [`DUPLICATE_DEG`] of an earlier one is dropped.
pub(crate) fn distinct_starts(
    rotations: &[Mat3],
    winner: usize,
    field_a: &FeatureField,
    field_b: &FeatureField,
    opts: &RegisterOptions,
) -> Vec<(Mat3, &'static str)> {
    let mut all: Vec<(Mat3, &'static str)> = vec![(rotations[winner], "rigid")];
    all.extend(
        rotations
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != winner)
            .map(|(_, r)| (*r, "rigid")),
    );
    if opts.global_search {
        all.extend(
            global::search(field_a, field_b)
                .into_iter()
                .map(|(r, _)| (r, "global")),
        );
    }
    let mut starts: Vec<(Mat3, &'static str)> = Vec::new();
    for c in all {
        if starts
            .iter()
            .all(|(r, _)| rotation_distance(r, &c.0).to_degrees() >= DUPLICATE_DEG)
        {
            starts.push(c);
        }
    }
    starts
}

/// B's features at the samples `ks` seen through `rotation` (the warp's target).
pub(crate) fn target_at(field_b: &FeatureField, ks: &Mesh, rotation: &Mat3) -> Vec<f64> {
    let q: Vec<[f64; 3]> = ks
        .positions()
        .iter()
        .map(|v| mat_t_vec(rotation, *v))
        .collect();
    field_b.sample(&q)
}

/// Every start scored by the first step of the schedule (none when there is only one start:
/// it is the finalist).
pub(crate) fn score(
    starts: &[(Mat3, &'static str)],
    field_a: &FeatureField,
    field_b: &FeatureField,
    ks: &Mesh,
    opts: &RegisterOptions,
    progress: &dyn Progress,
) -> Vec<CandidateScore> {
    let mut scores = Vec::new();
    if starts.len() < 2 {
        return scores;
    }
    progress.begin("rigid candidates", Some(starts.len() as u64));
    for (i, (r, source)) in starts.iter().enumerate() {
        let target = target_at(field_b, ks, r);
        let first = run_schedule(
            field_a,
            ks.positions(),
            ks.faces(),
            &target,
            &opts.schedule[..1],
            opts,
            &Silent,
        );
        let score = first.steps.first().map_or(first.before, |s| s.value);
        scores.push(CandidateScore {
            rotation: *r,
            angle_deg: rotation_angle(r).to_degrees(),
            rigid: first.before,
            first_step: score,
            source,
            warped: None,
            refined: None,
            distortion: None,
            refined_distortion: None,
            arc_to_winner_deg: None,
            decision: None,
        });
        progress.advance(i as u64 + 1);
    }
    progress.end();
    scores
}

/// Indices of the finalists among `scores` (the one start when there are no scores): the
/// best-scoring candidate of every basin (candidates within [`FINALIST_SEPARATION_DEG`] of a
/// better one belong to its basin) whose first step is within `opts.finalist_ratio` of the
/// best, at most `opts.max_finalists`.
pub(crate) fn finalists(scores: &[CandidateScore], opts: &RegisterOptions) -> Vec<usize> {
    if scores.is_empty() {
        return vec![0];
    }
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| {
        scores[a]
            .first_step
            .total_cmp(&scores[b].first_step)
            .then(a.cmp(&b))
    });
    let best = scores[order[0]].first_step;
    let (ratio, maxf) = (opts.finalist_ratio, opts.max_finalists);
    let mut out: Vec<usize> = Vec::new();
    for &i in &order {
        if scores[i].first_step > best * ratio || out.len() == maxf {
            break;
        }
        let apart = out.iter().all(|&j| {
            rotation_distance(&scores[j].rotation, &scores[i].rotation).to_degrees()
                >= FINALIST_SEPARATION_DEG
        });
        if apart {
            out.push(i);
        }
    }
    out
}

/// The decision between finalists: the product D · M of the correspondence's isometric
/// distortion D and the data term M at the end of the finalist's warp (the spectral-embedding
/// mismatch after the refinement, else the signature mismatch), i.e. the sum of their logs, so
/// that neither scale matters and a relative change of either counts the same. D separates the
/// basins of an intrinsic near-symmetry, whose data terms are near-equal (the limbs must be
/// twisted to match); M separates a basin whose warp matches the features far better at a
/// somewhat larger distortion (measured in docs/registration.md). A data term that is not
/// finite leaves D alone.
pub(crate) fn decision_key(distortion: f64, mismatch: f64) -> f64 {
    if mismatch.is_finite() && mismatch > 0.0 {
        distortion * mismatch
    } else {
        distortion
    }
}

/// The winner (lowest decision key, ties to the earlier candidate index) and the runner-up
/// among finalists given as (decision key, candidate index, targets): the best
/// finalist whose map differs from the winner's by a mean arc of at least [`SAME_MAP_DEG`] over
/// B's vertices (finalists from different starts that end at the same map are one basin, not a
/// competitor).
pub(crate) fn decide(done: &[(f64, usize, &[[f64; 3]])]) -> (usize, Option<usize>) {
    let by = |a: &(usize, &(f64, usize, &[[f64; 3]])), b: &(usize, &(f64, usize, &[[f64; 3]]))| {
        a.1 .0.total_cmp(&b.1 .0).then(a.1 .1.cmp(&b.1 .1))
    };
    let w = done.iter().enumerate().min_by(by).map_or(0, |(j, _)| j);
    let r = done
        .iter()
        .enumerate()
        .filter(|(j, f)| *j != w && mean_arc(f.2, done[w].2).to_degrees() >= SAME_MAP_DEG)
        .min_by(by)
        .map(|(j, _)| j);
    (w, r)
}

/// Mean great-circle arc (radians) between two point sets of one order (unit vectors).
pub(crate) fn mean_arc(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let n = a.len().max(1) as f64;
    a.iter()
        .zip(b)
        .map(|(p, q)| crate::sphere::spherical::arc(*p, *q))
        .sum::<f64>()
        / n
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_decision_weighs_relative_changes_of_both_terms_alike() {
        // Twice the distortion at half the mismatch is a tie; a finite data term scales D.
        assert_eq!(
            super::decision_key(2.0, 0.05),
            super::decision_key(1.0, 0.1)
        );
        assert!(super::decision_key(1.0, 0.1) < super::decision_key(1.1, 0.1));
        assert_eq!(super::decision_key(1.5, f64::NAN), 1.5);
        assert_eq!(super::decision_key(1.5, 0.0), 1.5);
    }

    #[test]
    fn the_runner_up_is_the_best_finalist_of_another_map() {
        let n = [0.0, 0.6, 0.8f64];
        let pts = |t: f64| -> Vec<[f64; 3]> {
            n.iter()
                .map(|&z| {
                    let r = (1.0 - z * z).sqrt();
                    [r * t.cos(), r * t.sin(), z]
                })
                .collect()
        };
        let (a, near, far) = (pts(0.0), pts(0.05), pts(1.5));
        // The second-best finalist ends 2-3° from the winner: one basin, so the runner-up is
        // the third, whatever its distortion.
        let done = [
            (1.0, 4, far.as_slice()),
            (0.5, 2, a.as_slice()),
            (0.51, 3, near.as_slice()),
        ];
        assert_eq!(super::decide(&done), (1, Some(0)));
        // Ties go to the earlier candidate.
        let tie = [(0.5, 3, far.as_slice()), (0.5, 1, a.as_slice())];
        assert_eq!(super::decide(&tie), (1, Some(0)));
        let alone = [(0.7, 0, a.as_slice()), (0.9, 1, near.as_slice())];
        assert_eq!(super::decide(&alone), (0, None));
    }
}
