//! Batches of vertex splits whose insertions do not interact, inserted and relaxed in parallel
//! with exactly the result of inserting them one after another.
//!
//! Inserting split j ([`insert::place_split`], then [`ParamOptions::local_passes`] Newton passes
//! over the restored vertex n and its 1-ring) writes the positions of the closed 1-ring N(n) and
//! reads those of the closed 2-ring N²(n) (a Newton step at w reads w's star). The split itself
//! only changes adjacency inside N(s) of its survivor s (new edges all end at n), so N²(n) after
//! the split lies inside N²(s) ∪ {n} before it. Splits are taken in the progressive mesh's order
//! and a split joins the current batch only if its region R = N²(s) ∪ {n}, taken just before the
//! split, is disjoint from the regions of the batch's members. Then no member reads what another
//! writes, no split of the batch changes the adjacency, faces or frames another member reads, and
//! the members commute: running them in parallel gives bit for bit what the sequential order
//! gives. Each member keeps the `inv_area`, `inv_faces` of its own moment in the sequence.
//!
//! Each worker runs its share of the batch on its own copy of the positions (safe Rust, no shared
//! mutation); the writes are then applied to the master and to every copy. The copies cost one
//! position array per thread (0.7 MB per thread on a 30k-vertex mesh).
//!
//! [`insert::place_split`]: super::insert::place_split
//! [`ParamOptions::local_passes`]: super::ParamOptions::local_passes

use super::insert::place_split;
use super::objective::{Guard, Objective, Params};
use super::optimize::newton_step;
use super::{Energy, Flatten, ParamError, SurfaceFrame};
use crate::mesh::connectivity::{Collapse, Connectivity};
use rayon::prelude::*;

/// One split waiting in a batch, with the objective's normalizations at its moment.
#[derive(Debug, Clone, Copy)]
pub(super) struct Member<'a> {
    /// The split (already applied to the connectivity).
    pub rec: &'a Collapse,
    /// 1 / surface area of the level after this split.
    pub inv_area: f64,
    /// 1 / live face count after this split.
    pub inv_faces: f64,
}

/// Region bookkeeping: stamps of the vertices claimed by the current batch.
#[derive(Debug, Clone)]
struct Regions {
    stamp: Vec<u32>,
    generation: u32,
    ring: Vec<u32>,
    ring2: Vec<u32>,
    region: Vec<u32>,
}

impl Regions {
    /// Bookkeeping for `slots` vertex slots.
    fn new(slots: usize) -> Self {
        Regions {
            stamp: vec![0; slots],
            generation: 1,
            ring: Vec::new(),
            ring2: Vec::new(),
            region: Vec::new(),
        }
    }

    /// Starts a new (empty) batch.
    fn clear(&mut self) {
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.stamp.fill(0);
            self.generation = 1;
        }
    }

    /// Called before `rec` is applied to `conn`: `true` and its region claimed if it is disjoint
    /// from the batch's, else `false` and nothing claimed.
    fn try_claim(&mut self, conn: &Connectivity, rec: &Collapse) -> bool {
        self.region.clear();
        self.region.push(rec.survivor);
        self.region.push(rec.removed);
        conn.one_ring_into(rec.survivor, &mut self.ring);
        for i in 0..self.ring.len() {
            let w = self.ring[i];
            self.region.push(w);
            conn.one_ring_into(w, &mut self.ring2);
            self.region.extend_from_slice(&self.ring2);
        }
        let g = self.generation;
        if self.region.iter().any(|&v| self.stamp[v as usize] == g) {
            return false;
        }
        for &v in &self.region {
            self.stamp[v as usize] = g;
        }
        true
    }
}

/// Positions written by one worker: (vertex, new position).
type Writes = Vec<(u32, [f64; 3])>;

/// The constants shared by every member's objective.
#[derive(Debug, Clone, Copy)]
pub(super) struct Shared<'a> {
    /// Surface frames by face slot.
    pub frames: &'a [SurfaceFrame],
    /// Energy.
    pub energy: Energy,
    /// Flattening.
    pub flatten: Flatten,
    /// stretch6 weight.
    pub w6: f64,
    /// Guard.
    pub guard: Option<Guard>,
    /// Newton passes after each insertion.
    pub local_passes: usize,
    /// Remesh-aware terms at the price of the last relaxed level, if on.
    pub remesh: Option<super::remesh_terms::Active<'a>>,
    /// Over-relaxation.
    pub omega: f64,
}

/// Inserts one split and relaxes its restored vertex and 1-ring in `sphere`; returns the
/// vertices it wrote (the restored vertex first).
fn insert_one(
    shared: &Shared,
    conn: &Connectivity,
    sphere: &mut [[f64; 3]],
    m: &Member,
) -> Result<Vec<u32>, ParamError> {
    let params = Params {
        frames: shared.frames,
        energy: shared.energy,
        flatten: shared.flatten,
        w6: shared.w6,
        inv_area: m.inv_area,
        guard: shared.guard,
        inv_faces: m.inv_faces,
        remesh: shared.remesh,
    };
    let q = place_split(
        &Objective {
            params: &params,
            conn,
            sphere,
        },
        m.rec,
    )?;
    sphere[m.rec.removed as usize] = q;
    let mut local = vec![m.rec.removed];
    local.extend(conn.one_ring(m.rec.removed));
    for _ in 0..shared.local_passes {
        for &v in &local {
            let step = newton_step(
                &Objective {
                    params: &params,
                    conn,
                    sphere,
                },
                v,
                shared.omega,
            );
            sphere[v as usize] = step.position;
        }
    }
    Ok(local)
}

/// Inserts and relaxes every member of `batch` (in the order given when there is one worker
/// copy, in parallel otherwise: the result is the same), writing the results into `sphere` and
/// every array of `copies` (which must equal `sphere` on entry and do on exit). An empty
/// `copies` runs on `sphere` directly.
fn run(
    shared: &Shared,
    conn: &Connectivity,
    sphere: &mut [[f64; 3]],
    copies: &mut [Vec<[f64; 3]>],
    batch: &[Member],
) -> Result<(), ParamError> {
    if copies.len() < 2 || batch.len() < 2 {
        for m in batch {
            let wrote = insert_one(shared, conn, sphere, m)?;
            for c in copies.iter_mut() {
                for &v in &wrote {
                    c[v as usize] = sphere[v as usize];
                }
            }
        }
        return Ok(());
    }
    let per = batch.len().div_ceil(copies.len());
    let writes: Vec<Result<Writes, ParamError>> = copies
        .par_iter_mut()
        .zip(batch.par_chunks(per))
        .map(|(copy, chunk)| {
            let mut out = Vec::new();
            for m in chunk {
                for v in insert_one(shared, conn, copy, m)? {
                    out.push((v, copy[v as usize]));
                }
            }
            Ok(out)
        })
        .collect();
    for w in writes {
        for (v, p) in w? {
            sphere[v as usize] = p;
            for c in copies.iter_mut() {
                c[v as usize] = p;
            }
        }
    }
    Ok(())
}

/// The pending batch of the coarse-to-fine replay: call [`Batcher::admit`] before applying a
/// split to the connectivity and [`Batcher::push`] after, [`Batcher::flush`] before anything that
/// reads all positions (a level's relaxation), and [`Batcher::resync`] after anything that moved
/// them outside the batcher.
#[derive(Debug)]
pub(super) struct Batcher<'a> {
    regions: Regions,
    pending: Vec<Member<'a>>,
    /// One position array per worker thread (none with one thread).
    copies: Vec<Vec<[f64; 3]>>,
}

impl<'a> Batcher<'a> {
    /// An empty batch for the positions `sphere` (#V slots), with one worker copy per rayon
    /// thread when there is more than one.
    pub(super) fn new(sphere: &[[f64; 3]]) -> Self {
        let threads = rayon::current_num_threads();
        Batcher {
            regions: Regions::new(sphere.len()),
            pending: Vec::new(),
            copies: if threads > 1 {
                vec![sphere.to_vec(); threads]
            } else {
                Vec::new()
            },
        }
    }

    /// Makes room for `rec` before it is applied to `conn`: if its region meets the batch's, the
    /// batch is inserted first ([`Batcher::flush`]); then the region is claimed.
    pub(super) fn admit(
        &mut self,
        shared: &Shared,
        conn: &Connectivity,
        sphere: &mut [[f64; 3]],
        rec: &Collapse,
    ) -> Result<(), ParamError> {
        if !self.regions.try_claim(conn, rec) {
            self.flush(shared, conn, sphere)?;
            let claimed = self.regions.try_claim(conn, rec);
            debug_assert!(claimed, "a region always fits an empty batch");
        }
        Ok(())
    }

    /// Adds a split admitted and applied to the connectivity.
    pub(super) fn push(&mut self, m: Member<'a>) {
        self.pending.push(m);
    }

    /// Inserts and relaxes every pending split (in parallel, see the module docs) and empties
    /// the batch.
    pub(super) fn flush(
        &mut self,
        shared: &Shared,
        conn: &Connectivity,
        sphere: &mut [[f64; 3]],
    ) -> Result<(), ParamError> {
        run(shared, conn, sphere, &mut self.copies, &self.pending)?;
        self.pending.clear();
        self.regions.clear();
        Ok(())
    }

    /// Copies `sphere` into the worker copies (after positions moved outside the batcher).
    pub(super) fn resync(&mut self, sphere: &[[f64; 3]]) {
        for c in &mut self.copies {
            c.copy_from_slice(sphere);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decimate::{decimate, DecimateOptions};
    use crate::shapes::bumpy_blob;
    use std::collections::HashSet;

    fn closed_ring(conn: &Connectivity, v: u32) -> HashSet<u32> {
        let mut s: HashSet<u32> = conn.one_ring(v).into_iter().collect();
        s.insert(v);
        s
    }

    #[test]
    fn batched_splits_neither_read_nor_write_each_other() {
        let mesh = bumpy_blob(3);
        let (pm, _) = decimate(&mesh, &DecimateOptions::default()).unwrap();
        let mut conn = pm.base_connectivity().unwrap();
        let mut regions = Regions::new(mesh.num_vertices());
        let mut batch: Vec<&Collapse> = Vec::new();
        let (mut batches, mut largest) = (0, 0);
        let check = |conn: &Connectivity, batch: &[&Collapse]| {
            // After every split of the batch: member i writes N[n_i], reads N²[n_i].
            let writes: Vec<HashSet<u32>> =
                batch.iter().map(|r| closed_ring(conn, r.removed)).collect();
            let reads: Vec<HashSet<u32>> = writes
                .iter()
                .map(|w| w.iter().flat_map(|&x| closed_ring(conn, x)).collect())
                .collect();
            for (i, w) in writes.iter().enumerate() {
                for (j, r) in reads.iter().enumerate() {
                    assert!(i == j || w.is_disjoint(r), "members {i} and {j}");
                }
            }
        };
        for rec in pm.collapses.iter().rev() {
            if !regions.try_claim(&conn, rec) {
                check(&conn, &batch);
                batches += 1;
                largest = largest.max(batch.len());
                batch.clear();
                regions.clear();
                assert!(regions.try_claim(&conn, rec));
            }
            conn.split(rec).unwrap();
            batch.push(rec);
        }
        check(&conn, &batch);
        // Batching groups splits even on this small mesh (several splits per batch).
        assert!(largest >= 4, "largest batch {largest}");
        assert!(3 * batches < 2 * pm.collapses.len(), "{batches} batches");
    }
}
