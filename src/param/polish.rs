//! The final guard pass of the finest level: squeezes the few triangles that the soft sliver
//! guard left just above its threshold τ back below it.
//!
//! The soft guard `λ (t/t_τ − 1)²` balances its penalty against the energy's pull, so a few
//! hundred triangles end a hair above τ. The pass moves only
//! the vertices of those triangles and their neighbours, under a guard [`POLISH_STIFFNESS`] times
//! stiffer with its knee at [`POLISH_MARGIN`]·τ, one vertex at a time in increasing index
//! (deterministic, independent of the thread count). Every step is a flip-free Newton step of
//! the optimizer, so the map stays bijective.

use super::flatten;
use super::objective::{Guard, Objective, Params};
use super::optimize::newton_step;
use crate::mesh::connectivity::Connectivity;
use rayon::prelude::*;

/// Stiffness of the final guard pass: its guard weight is this multiple of
/// [`ParamOptions::guard_weight`]. 100 makes the penalty of a triangle 2 % past the knee
/// (≈ 100·λ·0.02²/#F) outweigh the energy gradient that held it there under the soft guard, while
/// the pass only moves the few vertices of offending triangles, so the energy barely changes.
pub(crate) const POLISH_STIFFNESS: f64 = 100.0;

/// Knee of the final guard pass as a fraction of τ (0.995): a knee exactly at τ leaves the
/// triangles balanced a hair above τ again; 0.5 % inside lands them below τ, and a deeper knee
/// squeezes them further than needed, at a higher energy (docs/results.md, "Measurements
/// behind the defaults").
pub(crate) const POLISH_MARGIN: f64 = 0.995;

/// Final guard pass: for up to `rounds` rounds, every vertex of a live face whose Γ/γ exceeds
/// `tau`, and every neighbour of such a vertex, takes one Newton step ([`newton_step`], over-relaxation `omega`) on the objective of
/// `params` with its guard replaced by one [`POLISH_STIFFNESS`] times stiffer with knee
/// [`POLISH_MARGIN`]·τ. Vertices are visited one at a time in increasing index (deterministic,
/// independent of the thread count); each step is flip-free as every step of the optimizer is.
/// Returns the number of faces still above τ.
pub(crate) fn polish_guard(
    params: &Params,
    conn: &Connectivity,
    sphere: &mut [[f64; 3]],
    live: &[u32],
    tau: f64,
    rounds: usize,
    omega: f64,
) -> usize {
    let t_tau = 0.5 * (tau + 1.0 / tau);
    let knee = POLISH_MARGIN * tau;
    let Some(g) = params.guard else {
        return 0;
    };
    let stiff = Params {
        guard: Some(Guard {
            t_max: 0.5 * (knee + 1.0 / knee),
            weight: g.weight * POLISH_STIFFNESS,
        }),
        ..*params
    };
    let offending = |f: u32, sphere: &[[f64; 3]]| -> bool {
        let p = conn.face(f).map(|v| sphere[v as usize]);
        let (ff, d) = flatten::invariants(p, &params.frames[f as usize], params.flatten);
        ff / (2.0 * d) > t_tau
    };
    // One full scan; afterwards only the faces around moved vertices can change their verdict,
    // and every offending face is among them (its corners move), so rescanning those gives the
    // same set as a full scan.
    let mut bad: Vec<u32> = live
        .par_iter()
        .copied()
        .filter(|&f| offending(f, sphere))
        .collect();
    let mut seen = vec![false; conn.num_face_slots()];
    let mut ring = Vec::new();
    for _ in 0..rounds {
        if bad.is_empty() {
            break;
        }
        let mut verts: Vec<u32> = bad.iter().flat_map(|&f| conn.face(f)).collect();
        // Their neighbours move too, so that the energy around a squeezed sliver relaxes with it.
        for v in verts.clone() {
            conn.one_ring_into(v, &mut ring);
            verts.extend_from_slice(&ring);
        }
        verts.sort_unstable();
        verts.dedup();
        for &v in &verts {
            let step = newton_step(
                &Objective {
                    params: &stiff,
                    conn,
                    sphere,
                },
                v,
                omega,
            );
            sphere[v as usize] = step.position;
        }
        let mut near = Vec::new();
        for &v in &verts {
            for &f in conn.vertex_faces(v) {
                if !seen[f as usize] {
                    seen[f as usize] = true;
                    near.push(f);
                }
            }
        }
        for &f in &near {
            seen[f as usize] = false;
        }
        near.sort_unstable();
        bad = near.into_iter().filter(|&f| offending(f, sphere)).collect();
    }
    bad.len()
}
