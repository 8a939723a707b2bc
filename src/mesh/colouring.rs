//! Greedy vertex colouring of a triangulation: classes of vertices no two of which share an
//! edge, so that per-vertex updates of one class read only vertices of other classes and can run
//! in parallel with a result independent of the thread count.
//!
//! **Method.** First-fit greedy colouring: visit the vertices in the given order and give each
//! the smallest colour not used by an already coloured neighbour; at most `max degree + 1`
//! colours. The classes depend only on the order, so they are the same on every run.

use super::connectivity::Connectivity;

/// Greedy colouring of the live vertices in `order` so that adjacent vertices differ: returns
/// the colour classes (each an independent set, safe to relax in parallel), each class in visit
/// order.
pub(crate) fn colour_classes(conn: &Connectivity, order: &[u32]) -> Vec<Vec<u32>> {
    let mut colour = vec![u32::MAX; conn.num_vertex_slots()];
    let mut classes: Vec<Vec<u32>> = Vec::new();
    let mut ring = Vec::new();
    let mut used: Vec<bool> = Vec::new();
    for &v in order {
        conn.one_ring_into(v, &mut ring);
        used.clear();
        used.resize(classes.len() + 1, false);
        for &w in &ring {
            let c = colour[w as usize];
            if (c as usize) < used.len() {
                used[c as usize] = true;
            }
        }
        let c = used.iter().position(|&u| !u).unwrap_or(classes.len());
        if c == classes.len() {
            classes.push(Vec::new());
        }
        classes[c].push(v);
        colour[v as usize] = c as u32;
    }
    classes
}
