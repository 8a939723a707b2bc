//! Greedy quadric-ordered half-edge collapses down to a target vertex count (Hoppe 1996
//! progressive meshes with Garland–Heckbert 1997 costs, as used by Praun & Hoppe 2003).
//!
//! A collapse `removed → survivor` keeps the survivor at its input position, so every level's
//! vertices are a subset of the input's; it costs `(Q_removed + Q_survivor)(x_survivor)`.
//!
//! The heap holds one entry per undirected edge, for its cheaper direction (the quadric sum is
//! shared, so both directions cost one evaluation). Entries are invalidated lazily: every vertex
//! carries a version stamp bumped when its quadric changes (it survived a collapse), and an entry
//! is stale when a stamp it recorded is no longer current. A collapse `n → s` changes the cost of
//! the edges at `s` only, so only those are pushed again.
//!
//! A popped candidate must pass the link condition (topology, symmetric in the two vertices) and
//! the geometric tests (no moved face turns its normal by 90° or more, none becomes a sliver);
//! both are evaluated lazily at pop time. If the cheaper direction fails the geometry, the other
//! direction is pushed with its own cost. A refused edge is parked with both of its vertices: its
//! verdict can only change when the neighbourhood of one of them changes (the geometric test reads
//! the fan of the removed vertex, the link condition the neighbour sets of both), and then it is
//! pushed again. Directions failing only the geometry also go to a fallback heap: when the main
//! heap runs dry before the target (at most the last handful of vertices of spiky shapes), the
//! cheapest fallback collapse that satisfies the link condition is taken anyway. Every
//! triangulated sphere other than the tetrahedron has an edge satisfying the link condition, so a
//! genus-0 input always reaches four vertices.

use super::quadric::Quadric;
use super::{DecimateError, DecimateOptions, DecimateStats, ProgressiveMesh};
use crate::mesh::connectivity::Connectivity;
use crate::mesh::geometry::{dot, triangle_cross, triangle_quality};
use crate::mesh::Mesh;
use crate::progress::{self, Progress, Silent};
use dary_heap::QuaternaryHeap;
use std::cmp::Ordering;
use std::collections::HashSet;
use std::time::Instant;

/// A collapse candidate with the stamps of its endpoints when it was evaluated.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    cost: f64,
    removed: u32,
    survivor: u32,
    stamp_removed: u32,
    stamp_survivor: u32,
    /// True while the opposite direction has not been tried for this evaluation of the edge.
    reverse_untried: bool,
}

impl PartialEq for Candidate {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl Eq for Candidate {}
impl PartialOrd for Candidate {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Candidate {
    /// Reversed so that the (max-)heap pops the cheapest; ties broken by vertex indices, then
    /// by the remaining fields, so that the order is total: the sequence popped depends on the
    /// heap's contents only, not on its layout, and dropping stale entries changes nothing.
    fn cmp(&self, o: &Self) -> Ordering {
        o.cost
            .total_cmp(&self.cost)
            .then_with(|| o.removed.cmp(&self.removed))
            .then_with(|| o.survivor.cmp(&self.survivor))
            .then_with(|| self.reverse_untried.cmp(&o.reverse_untried))
            .then_with(|| self.stamp_removed.cmp(&o.stamp_removed))
            .then_with(|| self.stamp_survivor.cmp(&o.stamp_survivor))
    }
}

/// The main heap is purged of stale entries when it holds more than this many times the live
/// edges (plus 1,024). A purge is one linear pass (retain, then heapify) and leaves only current
/// entries (about one per live edge), so the heap grows by more than the live edges
/// between two purges: a constant cost per pushed entry, and a heap within about twice its
/// live size instead of every entry ever pushed.
const STALE_FACTOR: usize = 2;

#[inline]
fn edge_key(a: u32, b: u32) -> u64 {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    ((lo as u64) << 32) | hi as u64
}

/// The decimation in progress: the connectivity, the vertices' quadrics and stamps, the heap of
/// candidates and the fallback heap, the parked edges.
struct State<'a> {
    conn: Connectivity,
    pos: &'a [[f64; 3]],
    quadrics: Vec<Quadric>,
    stamps: Vec<u32>,
    heap: QuaternaryHeap<Candidate>,
    fallback: QuaternaryHeap<Candidate>,
    min_quality: f64,
    /// Refused edges, parked with each of their two vertices until its neighbourhood changes.
    parked: Vec<Vec<(u32, u32)>>,
    /// Parked edges not yet pushed again, so the two parked copies give one new heap entry.
    parked_keys: HashSet<u64>,
    /// Heap pops (stale entries included), for the statistics.
    pops: usize,
}

impl<'a> State<'a> {
    /// The start: every vertex's quadric (the sum of its faces' plane quadrics), every edge a
    /// candidate in the heap.
    fn new(mesh: &'a Mesh, opts: &DecimateOptions) -> Self {
        let pos = mesh.positions();
        let nv = mesh.num_vertices();
        let mut quadrics = vec![Quadric::default(); nv];
        for f in mesh.faces() {
            let q = Quadric::of_triangle(
                pos[f[0] as usize],
                pos[f[1] as usize],
                pos[f[2] as usize],
                opts.area_weighted,
            );
            for &v in f {
                quadrics[v as usize] = quadrics[v as usize].add(&q);
            }
        }
        let mut st = State {
            conn: Connectivity::new(mesh),
            pos,
            quadrics,
            stamps: vec![0; nv],
            heap: QuaternaryHeap::new(),
            fallback: QuaternaryHeap::new(),
            min_quality: opts.min_quality,
            parked: vec![Vec::new(); nv],
            parked_keys: HashSet::new(),
            pops: 0,
        };
        let mut initial = Vec::with_capacity(3 * nv);
        for f in mesh.faces() {
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                // Each undirected edge appears once with a < b in a closed oriented mesh.
                if a < b {
                    initial.push(st.edge_candidate(a, b));
                }
            }
        }
        st.heap = QuaternaryHeap::from(initial);
        st
    }

    /// The next candidate: the cheapest of the heap, else of the fallback heap (marked so);
    /// an error when both are empty.
    fn pop(&mut self) -> Result<(Candidate, bool), DecimateError> {
        self.pops += 1;
        match self.heap.pop() {
            Some(c) => Ok((c, false)),
            None => match self.fallback.pop() {
                Some(c) => Ok((c, true)),
                None => Err(DecimateError::Stuck {
                    vertices: self.conn.live_vertices(),
                }),
            },
        }
    }

    /// Both directions of edge (a, b) cost one quadric sum; returns the cheaper direction.
    fn edge_candidate(&self, a: u32, b: u32) -> Candidate {
        let q = self.quadrics[a as usize].add(&self.quadrics[b as usize]);
        let (ca, cb) = (q.eval(self.pos[b as usize]), q.eval(self.pos[a as usize]));
        // `ca` = cost of a → b (a removed, b kept at its position).
        let (removed, survivor, cost) = if ca <= cb { (a, b, ca) } else { (b, a, cb) };
        Candidate {
            cost,
            removed,
            survivor,
            stamp_removed: self.stamps[removed as usize],
            stamp_survivor: self.stamps[survivor as usize],
            reverse_untried: true,
        }
    }

    /// The single direction `removed → survivor`.
    fn directed_candidate(&self, removed: u32, survivor: u32) -> Candidate {
        let q = self.quadrics[removed as usize].add(&self.quadrics[survivor as usize]);
        Candidate {
            cost: q.eval(self.pos[survivor as usize]),
            removed,
            survivor,
            stamp_removed: self.stamps[removed as usize],
            stamp_survivor: self.stamps[survivor as usize],
            reverse_untried: false,
        }
    }

    /// Drops the stale entries of the main heap once they outnumber the live edges
    /// (3 × live vertices − 6 on a sphere) by [`STALE_FACTOR`]: every collapse leaves the old
    /// entries of the survivor's edges behind, and popping them costs as much as popping live
    /// ones. The order is total, so what is popped afterwards is unchanged.
    fn purge_stale(&mut self) {
        let live_edges = 3 * self.conn.live_vertices();
        if self.heap.len() <= STALE_FACTOR * live_edges + 1024 {
            return;
        }
        let mut entries = std::mem::take(&mut self.heap).into_vec();
        entries.retain(|c| self.is_current(c));
        self.heap = QuaternaryHeap::from(entries);
    }

    fn is_current(&self, c: &Candidate) -> bool {
        self.conn.is_vertex_alive(c.removed)
            && self.conn.is_vertex_alive(c.survivor)
            && self.stamps[c.removed as usize] == c.stamp_removed
            && self.stamps[c.survivor as usize] == c.stamp_survivor
    }

    /// Geometric admissibility of moving `removed` onto `survivor`: every face that keeps
    /// existing and moves must not turn its normal by 90° or more and must keep a shape quality
    /// of at least `min_quality` (or not get worse than it already was).
    fn geometry_ok(&self, removed: u32, survivor: u32) -> bool {
        let ps = self.pos[survivor as usize];
        for &f in self.conn.vertex_faces(removed) {
            let c = self.conn.face(f);
            if c.contains(&survivor) {
                continue;
            }
            let p = c.map(|v| self.pos[v as usize]);
            let q = [0, 1, 2].map(|k| if c[k] == removed { ps } else { p[k] });
            let before = triangle_cross(p[0], p[1], p[2]);
            let after = triangle_cross(q[0], q[1], q[2]);
            if dot(before, after) <= 0.0 {
                return false;
            }
            let qa = triangle_quality(q[0], q[1], q[2]);
            if qa < self.min_quality && qa < triangle_quality(p[0], p[1], p[2]) {
                return false;
            }
        }
        true
    }

    /// Pushes every edge at `v`, freshly evaluated.
    fn push_edges_of(&mut self, v: u32, ring: &mut Vec<u32>) {
        self.conn.one_ring_into(v, ring);
        for &w in ring.iter() {
            let c = self.edge_candidate(v, w);
            self.heap.push(c);
        }
    }

    /// Parks a refused edge with both of its vertices.
    fn park(&mut self, a: u32, b: u32) {
        if self.parked_keys.insert(edge_key(a, b)) {
            self.parked[a as usize].push((a, b));
            self.parked[b as usize].push((a, b));
        }
    }

    /// The neighbourhood of `v` changed: its parked edges get another chance.
    fn unpark(&mut self, v: u32) {
        let list = std::mem::take(&mut self.parked[v as usize]);
        for (a, b) in list {
            if self.parked_keys.remove(&edge_key(a, b))
                && self.conn.is_vertex_alive(a)
                && self.conn.is_vertex_alive(b)
            {
                let c = self.edge_candidate(a, b);
                self.heap.push(c);
            }
        }
    }
}

/// Runs greedy half-edge collapses on a genus-0 `mesh` until `opts.target_vertices` remain
/// (default 4, the tetrahedron), returning the progressive mesh (collapse record) and statistics.
///
/// Errors: the input is not a closed genus-0 manifold, or the target is below 4.
pub fn decimate(
    mesh: &Mesh,
    opts: &DecimateOptions,
) -> Result<(ProgressiveMesh, DecimateStats), DecimateError> {
    decimate_with_progress(mesh, opts, &Silent)
}

/// [`decimate`] reporting the phase "decimation" to `progress` (one step per collapse).
pub(crate) fn decimate_with_progress(
    mesh: &Mesh,
    opts: &DecimateOptions,
    progress: &dyn Progress,
) -> Result<(ProgressiveMesh, DecimateStats), DecimateError> {
    let total = mesh.num_vertices().saturating_sub(opts.target_vertices) as u64;
    progress::phase(progress, "decimation", Some(total), || {
        decimate_impl(mesh, opts, progress)
    })
}

fn decimate_impl(
    mesh: &Mesh,
    opts: &DecimateOptions,
    progress: &dyn Progress,
) -> Result<(ProgressiveMesh, DecimateStats), DecimateError> {
    let t0 = Instant::now();
    mesh.require_genus_zero()?;
    if opts.target_vertices < 4 {
        return Err(DecimateError::TargetTooSmall(opts.target_vertices));
    }
    let nv = mesh.num_vertices();
    let mut st = State::new(mesh, opts);

    let mut stats = DecimateStats {
        input_vertices: nv,
        input_faces: mesh.num_faces(),
        ..Default::default()
    };
    let n_collapses = nv.saturating_sub(opts.target_vertices);
    let mut collapses = Vec::with_capacity(n_collapses);
    let mut fallback_flags = Vec::with_capacity(n_collapses);
    let mut costs = Vec::with_capacity(n_collapses);
    let mut ring = Vec::with_capacity(16);
    let mut ring2 = Vec::with_capacity(16);

    while st.conn.live_vertices() > opts.target_vertices {
        let (cand, is_fallback) = st.pop()?;
        if !st.is_current(&cand) {
            continue;
        }
        let (n, s) = (cand.removed, cand.survivor);
        if st.conn.check_collapse(n, s).is_err() {
            stats.link_rejections += 1;
            if !is_fallback {
                st.park(n, s);
            }
            continue;
        }
        if !is_fallback && !st.geometry_ok(n, s) {
            stats.geometric_rejections += 1;
            st.fallback.push(cand);
            if cand.reverse_untried {
                let rev = st.directed_candidate(s, n);
                st.heap.push(rev);
            } else {
                st.park(n, s);
            }
            continue;
        }
        // Ring of the removed vertex before the collapse: all of these get a new fan.
        st.conn.one_ring_into(n, &mut ring);
        let rec = st.conn.collapse(n, s)?;
        st.quadrics[s as usize] = st.quadrics[s as usize].add(&st.quadrics[n as usize]);
        st.stamps[s as usize] = st.stamps[s as usize].wrapping_add(1);
        st.stamps[n as usize] = st.stamps[n as usize].wrapping_add(1);
        st.unpark(n);
        for &v in &ring {
            st.unpark(v);
        }
        st.push_edges_of(s, &mut ring2);
        st.purge_stale();
        if is_fallback {
            stats.fallback_collapses += 1;
        }
        stats.max_cost = stats.max_cost.max(cand.cost);
        collapses.push(rec);
        fallback_flags.push(is_fallback);
        costs.push(cand.cost);
        if collapses.len() % 4096 == 0 {
            progress.advance(collapses.len() as u64);
        }
    }
    progress.advance(collapses.len() as u64);
    stats.collapses = collapses.len();
    stats.heap_pops = st.pops;
    stats.time_s = t0.elapsed().as_secs_f64();
    let base_faces = st.conn.live_face_list();
    Ok((
        ProgressiveMesh {
            input: mesh.clone(),
            collapses,
            costs,
            fallback: fallback_flags,
            base_faces,
        },
        stats,
    ))
}
