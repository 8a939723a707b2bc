//! Threshold-free cluster enhancement over a triangle mesh.
//!
//! **Formula** (S. M. Smith & T. E. Nichols, "Threshold-free cluster enhancement: addressing
//! problems of smoothing, threshold dependence and localisation in cluster inference",
//! NeuroImage 44, 2009): the enhanced value of vertex `v` with statistic `f_v > 0` is
//! `TFCE(v) = ∫₀^{f_v} e(h)^E h^H dh`, where `e(h)` is the extent of the cluster containing `v`
//! among the vertices with `f ≥ h` (connected through the mesh's edges), measured as the sum of
//! the vertex areas of its members. Defaults `H = 2`, `E = 1`: the values Smith & Nichols and
//! Winkler's PALM (`-tfce2D`) use for surfaces (the volume default `E = 0.5` is for 3-D
//! neighbourhoods). Signed maps are enhanced by sign: the positive part over clusters of
//! positive vertices, the negative part over clusters of negative vertices, with the sign kept.
//!
//! **Exact, not stepped.** FSL and PALM integrate in steps `dh` (100 per map); here the
//! integral is exact. `e(h)` is constant between consecutive values of the map, so the integral
//! is a sum of pieces `e^E (h₁^{H+1} − h₂^{H+1})/(H + 1)`. The vertices are added in decreasing
//! order of `f` into a union–find forest whose roots carry the running integral of their
//! cluster as a potential (a member's value is the sum of the potentials on its path to the
//! root; a root attached under another subtracts the new root's potential, so later pieces
//! reach both), so one map costs one sort and `O(#edges α)` union–find steps, instead of a
//! connected-components pass per step. The reference (`validation/vertex_reference.py`)
//! computes the same sum with one connected-components pass per distinct value.
//!
//! **Why by hand.** The permutation tests enhance two maps per permutation (20,000 maps of
//! 10,242 vertices for 10,000 permutations), so the enhancement must cost little more than
//! reading the map: the order comes from a bucket sort in `O(#V)` (not a comparison sort), the
//! forest lives in one flat array of nodes with path halving, the scratch is reused without
//! clearing (only the states the last map set are reset), and a permutation asks for the
//! maximum only ([`Tfce::enhance_max`]), read at the local maxima instead of at every vertex.
//! The order is total (`|f|` descending, then the vertex index), so the result does not depend
//! on threads.

use super::{check_faces, StatsError};
use crate::options::{require, OptionError};
use serde::{Deserialize, Serialize};

/// Options of the enhancement.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TfceOptions {
    /// The height exponent `H` (default 2).
    pub h: f64,
    /// The extent exponent `E` (default 1, for surfaces).
    pub e: f64,
}

impl Default for TfceOptions {
    fn default() -> Self {
        TfceOptions { h: 2.0, e: 1.0 }
    }
}

impl TfceOptions {
    /// Rejects a negative or non-finite `h` and a non-positive or non-finite `e`.
    pub(crate) fn validate(&self) -> Result<(), OptionError> {
        require(
            self.h.is_finite() && self.h >= 0.0,
            "tfce.h",
            self.h,
            "must be ≥ 0",
        )?;
        require(
            self.e.is_finite() && self.e > 0.0,
            "tfce.e",
            self.e,
            "must be > 0",
        )
    }
}

/// The threshold-free cluster enhancement of `values` (`#V`, any sign; zeros and non-finite
/// values are left out of every cluster and enhanced to 0) over the triangle mesh `positions`
/// (`#V by 3`) and `faces` (`#F by 3`), with each vertex's extent a third of the area of its
/// faces (module docs: Smith & Nichols 2009, exact integral, `H = 2`, `E = 1` by default).
/// Errors: [`StatsError::ValueCount`], [`StatsError::Face`], [`StatsError::Option`].
pub fn tfce(
    values: &[f64],
    positions: &[[f64; 3]],
    faces: &[[u32; 3]],
    opts: &TfceOptions,
) -> Result<Vec<f64>, StatsError> {
    opts.validate()?;
    let nv = positions.len();
    if values.len() != nv {
        return Err(StatsError::ValueCount {
            len: values.len(),
            vertices: nv,
        });
    }
    check_faces(faces, nv)?;
    let t = Tfce::new(nv, faces, vertex_areas(positions, faces), *opts);
    let mut out = vec![0.0; nv];
    t.enhance(values, &mut out, &mut TfceScratch::default());
    Ok(out)
}

/// The graph of a triangle mesh with vertex areas, for [`Tfce::enhance`]: the edges in
/// compressed rows (each vertex's neighbours in increasing order) and each vertex's area (a
/// third of the area of its faces).
#[derive(Debug, Clone)]
pub(crate) struct Tfce {
    start: Vec<usize>,
    next: Vec<u32>,
    area: Vec<f64>,
    opts: TfceOptions,
}

/// One node of the union–find forest: its parent, and for a root the extent of its cluster,
/// `h^{H+1}` of the height its running integral has reached and its potential (module docs).
#[derive(Debug, Default, Clone, Copy)]
struct Node {
    parent: u32,
    ext: f64,
    last: f64,
    pot: f64,
}

/// Scratch space of one enhancement (reused across the permutations of one thread, so a map
/// allocates nothing once the first has sized it).
#[derive(Debug, Default, Clone)]
pub(crate) struct TfceScratch {
    /// The nonzero vertices with `|f|`, in decreasing `|f|`, ties by increasing index.
    order: Vec<(f64, u32)>,
    /// The same before the sort, and the buckets' starts of the sort.
    unsorted: Vec<(f64, u32)>,
    starts: Vec<u32>,
    nodes: Vec<Node>,
    /// 0: not yet added; 1: added, positive; 2: added, negative. All 0 between sweeps.
    state: Vec<u8>,
    /// The vertices that had no added neighbour of their sign when added (local maxima of
    /// `|f|` within their sign): the maximum of the enhanced map is at one of them.
    leaves: Vec<u32>,
}

/// Buckets of at most this many vertices are put in order by insertion; larger ones (a map
/// whose values crowd into few buckets) by the library's sort.
const INSERTION: usize = 16;

/// A vertex's neighbours are tested in groups of this many (one group for the icosphere's
/// valences of 5 and 6).
const GATHER: usize = 8;

/// How many vertices ahead of the sweep their rows are read ([`Tfce::sweep`]).
const AHEAD: usize = 4;

impl Tfce {
    /// The graph of `faces` over `vertices` vertices with the vertex `areas` (`#V`). Faces with
    /// an index out of range are skipped by the caller's check ([`super::StatsError`]).
    pub(crate) fn new(
        vertices: usize,
        faces: &[[u32; 3]],
        areas: Vec<f64>,
        opts: TfceOptions,
    ) -> Self {
        let (start, next) = crate::mesh::adjacency::vertex_vertex_csr(vertices, faces);
        Tfce {
            start,
            next,
            area: areas,
            opts,
        }
    }

    /// The enhanced map of `f` (`#V`, any sign) into `out` (module docs).
    pub(crate) fn enhance(&self, f: &[f64], out: &mut [f64], s: &mut TfceScratch) {
        self.sweep(f, s);
        out.iter_mut().for_each(|x| *x = 0.0);
        let TfceScratch { order, nodes, .. } = s;
        for &(_, v) in order.iter() {
            let val = self.value(nodes, v as usize);
            out[v as usize] = if f[v as usize] > 0.0 { val } else { -val };
        }
    }

    /// The maximum over the vertices of `|TFCE(f)|` ([`Tfce::enhance`]), 0 for a zero map: what
    /// a permutation test needs of each permuted map. It is taken over the local maxima of `|f|`
    /// within their sign only: a vertex `v` lies, at every height `h ≤ |f_v|`, in the cluster of
    /// any vertex `u` that was in its cluster when `v` was added (`|f_u| ≥ |f_v|`), so
    /// `TFCE(u) ≥ TFCE(v)`, and every cluster holds one of those maxima. It equals the maximum
    /// of [`Tfce::enhance`]'s map to rounding (the sums of potentials run over the same paths).
    pub(crate) fn enhance_max(&self, f: &[f64], s: &mut TfceScratch) -> f64 {
        self.sweep(f, s);
        let TfceScratch { leaves, nodes, .. } = s;
        leaves
            .iter()
            .fold(0.0f64, |m, &v| m.max(self.value(nodes, v as usize)))
    }

    /// `h^{H+1}`, by multiplication for the default `H = 2`.
    fn pow_h(&self, x: f64) -> f64 {
        let hp = self.opts.h + 1.0;
        if hp == 3.0 {
            x * x * x
        } else {
            x.powf(hp)
        }
    }

    /// `ext^E`, without a power for the surface default `E = 1` and the volume one `E = 0.5`
    /// (a power per union would cost more than the rest of the enhancement).
    fn pow_e(&self, x: f64) -> f64 {
        let e = self.opts.e;
        if e == 1.0 {
            x
        } else if e == 0.5 {
            x.sqrt()
        } else {
            x.powf(e)
        }
    }

    /// Adds to root `r`'s potential the piece of its integral from the height it has reached
    /// down to the height whose `h^{H+1}` is `hpow`, times `H + 1` (the potentials are kept in
    /// that unit and [`Tfce::value`] divides once). Closing twice at the same height adds 0.
    fn close(&self, nodes: &mut [Node], r: usize, hpow: f64) {
        let n = &mut nodes[r];
        let piece = self.pow_e(n.ext) * (n.last - hpow);
        n.pot += piece;
        n.last = hpow;
    }

    /// The enhanced `|value|` of an added vertex after the sweep: the sum of the potentials on
    /// its path, the root's closed down to height 0 first (module docs).
    fn value(&self, nodes: &mut [Node], v: usize) -> f64 {
        let (mut sum, mut x) = (0.0, v);
        loop {
            let p = nodes[x].parent as usize;
            if p == x {
                break;
            }
            sum += nodes[x].pot;
            x = p;
        }
        self.close(nodes, x, 0.0);
        (sum + nodes[x].pot) / (self.opts.h + 1.0)
    }

    /// Puts the nonzero finite vertices of `f` in `s.order` (decreasing `|f|`, ties by
    /// increasing index: a total order, so the result does not depend on threads), by a
    /// counting sort into `#order` buckets of equal width in `|f|` followed by an insertion
    /// sort within each bucket: `O(#V)` for any spread-out map, where a comparison sort costs
    /// `#V log #V` comparisons of unpredictable outcome.
    fn sort(&self, f: &[f64], s: &mut TfceScratch) {
        s.unsorted.clear();
        s.unsorted.extend(
            f.iter()
                .enumerate()
                .filter(|(_, x)| **x != 0.0 && x.is_finite())
                .map(|(v, x)| (x.abs(), v as u32)),
        );
        let m = s.unsorted.len();
        s.order.clear();
        s.order.resize(m, (0.0, 0));
        if m == 0 {
            return;
        }
        let hmax = s.unsorted.iter().fold(0.0f64, |a, e| a.max(e.0));
        let mut scale = m as f64 / hmax;
        if !scale.is_finite() {
            scale = 0.0; // one bucket, sorted by the fallback
        }
        // Non-decreasing in decreasing |f| (each rounding step is monotone), so the buckets
        // come in the order of the sort.
        let bucket = |h: f64| (((hmax - h) * scale) as usize).min(m - 1);
        s.starts.clear();
        s.starts.resize(m + 1, 0);
        for e in &s.unsorted {
            s.starts[bucket(e.0) + 1] += 1;
        }
        for b in 0..m {
            s.starts[b + 1] += s.starts[b];
        }
        // Stable: within a bucket the vertices stay in increasing index.
        for &e in &s.unsorted {
            let b = bucket(e.0);
            s.order[s.starts[b] as usize] = e;
            s.starts[b] += 1;
        }
        let mut lo = 0;
        for b in 0..m {
            let hi = s.starts[b] as usize;
            let part = &mut s.order[lo..hi];
            if part.len() > INSERTION {
                part.sort_unstable_by_key(|&(h, v)| (!h.to_bits(), v));
            } else {
                for i in 1..part.len() {
                    let e = part[i];
                    let mut j = i;
                    // Strictly larger moves ahead, so ties keep the order of their indices.
                    while j > 0 && part[j - 1].0 < e.0 {
                        part[j] = part[j - 1];
                        j -= 1;
                    }
                    part[j] = e;
                }
            }
            lo = hi;
        }
    }

    /// Joins the clusters of roots `a` and `b` at the height whose `h^{H+1}` is `hpow`, both
    /// closed down to it first; returns the new root. The larger cluster stays the root (ties:
    /// the lower index), so paths stay short.
    fn union(&self, nodes: &mut [Node], a: usize, b: usize, hpow: f64) -> usize {
        self.close(nodes, a, hpow);
        self.close(nodes, b, hpow);
        let (root, child) =
            if (nodes[a].ext, std::cmp::Reverse(a)) >= (nodes[b].ext, std::cmp::Reverse(b)) {
                (a, b)
            } else {
                (b, a)
            };
        let (rp, cext) = (nodes[root].pot, nodes[child].ext);
        let c = &mut nodes[child];
        c.parent = root as u32;
        c.pot -= rp;
        nodes[root].ext += cext;
        root
    }

    /// The sweep of the module docs over `f`: afterwards `s.order` lists the added vertices,
    /// `s.leaves` the local maxima and `s.nodes` the forest (roots not yet closed at 0).
    ///
    /// **What bounds it.** Per map of `#V` vertices (K level 5: 10,242 vertices, 61,440
    /// directed edges), the sort reads and writes `#V` pairs of 16 bytes twice (counting,
    /// scattering) and the sweep reads, per vertex, its row of neighbours (6 on average, 4
    /// bytes each), their 1-byte states and, for the half already added, a `find` through
    /// 32-byte nodes: about 1 MB touched, all of it in the second-level cache (the forest is
    /// 330 KB), so memory bandwidth (≈ 0.1 ms per map at 10 GB/s) is not the bound. The bound
    /// is the latency of the dependent loads: about 10⁵ loads per map at ≈ 4 ns each from the
    /// second-level cache, ≈ 0.4 ms per map if they were serialized, and the branches on the
    /// neighbours' states, which no ordering makes predictable. Hence the neighbours of the
    /// same sign are gathered without a branch and each row is read a few vertices ahead of
    /// its turn; the measured time per map (docs/results.md, "Per-vertex group tests") is
    /// within 1.1× of that figure for the sweep, the sort a quarter of it. A breadth-first
    /// renumbering of the vertices for locality did not change it.
    fn sweep(&self, f: &[f64], s: &mut TfceScratch) {
        let n = self.area.len();
        // Reset the states the previous sweep set (its `order`), or size the scratch.
        if s.state.len() == n {
            for &(_, v) in &s.order {
                s.state[v as usize] = 0;
            }
        } else {
            s.state.clear();
            s.state.resize(n, 0);
            s.nodes.clear();
            s.nodes.resize(n, Node::default());
        }
        self.sort(f, s);
        s.leaves.clear();
        let TfceScratch {
            order,
            nodes,
            state,
            leaves,
            ..
        } = s;
        for (i, &(h, v32)) in order.iter().enumerate() {
            // The row and the value of the vertex `AHEAD` places on, read now and not waited
            // for: a prefetch without `unsafe`, so that they are in the first-level cache when
            // that vertex's turn comes (the branches on the neighbours' states keep the
            // processor from reading that far ahead itself). A few vertices ahead: far enough for
            // the loads to land, near enough that the rows are still cached.
            // (`get`: the last vertex's row may be empty, its start the end of the rows.)
            if let Some(&(_, u)) = order.get(i + AHEAD) {
                let u = u as usize;
                std::hint::black_box(self.next.get(self.start[u]).copied());
                std::hint::black_box(f[u]);
            }
            let v = v32 as usize;
            let hpow = self.pow_h(h);
            let sign = if f[v] > 0.0 { 1u8 } else { 2u8 };
            state[v] = sign;
            nodes[v] = Node {
                parent: v32,
                ext: self.area[v],
                last: hpow,
                pot: 0.0,
            };
            let mut rv = v;
            let mut leaf = true;
            for chunk in self.next[self.start[v]..self.start[v + 1]].chunks(GATHER) {
                // The neighbours of the same sign already added, gathered without a branch:
                // whether a neighbour is in is a coin flip that no branch predictor learns.
                let mut same = [0u32; GATHER];
                let mut k = 0;
                for &w in chunk {
                    same[k] = w;
                    k += (state[w as usize] == sign) as usize;
                }
                leaf &= k == 0;
                for &w in &same[..k] {
                    let a = find(nodes, w as usize);
                    if a != rv {
                        rv = self.union(nodes, a, rv, hpow);
                    }
                }
            }
            if leaf {
                leaves.push(v32);
            }
        }
    }
}

/// The root of `v`, halving the path: each visited node is hung on its grandparent, its
/// potential adding its parent's so that every member's sum of potentials to the root stays
/// the same. Paths are `O(log #V)` with union by extent.
fn find(nodes: &mut [Node], mut v: usize) -> usize {
    loop {
        let p = nodes[v].parent as usize;
        if p == v {
            return v;
        }
        let g = nodes[p].parent as usize;
        if g == p {
            return p;
        }
        let pp = nodes[p].pot;
        let x = &mut nodes[v];
        x.pot += pp;
        x.parent = g as u32;
        v = g;
    }
}

/// The vertex areas of a mesh: a third of the area of each face to each of its corners (`#V`).
pub(crate) fn vertex_areas(positions: &[[f64; 3]], faces: &[[u32; 3]]) -> Vec<f64> {
    let mut a = vec![0.0; positions.len()];
    for f in faces {
        let [p, q, r] = f.map(|i| positions[i as usize]);
        let c = crate::mesh::geometry::triangle_cross(p, q, r);
        let third = crate::mesh::geometry::norm(c) / 6.0;
        for &i in f {
            a[i as usize] += third;
        }
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A path of `n` vertices as degenerate "faces" would not do; use a strip of triangles
    /// (vertices 0..n on a line, each consecutive pair joined).
    fn strip(n: usize) -> Vec<[u32; 3]> {
        (0..n as u32 - 2).map(|i| [i, i + 1, i + 2]).collect()
    }

    /// Asserts that the enhanced map `out` equals the brute-force integral `b` to 1e-12
    /// (relative above 1): the two sum the same slabs in other orders.
    fn assert_matches_brute(out: &[f64], b: &[f64]) {
        for (v, (x, y)) in out.iter().zip(b).enumerate() {
            assert!((x - y).abs() <= 1e-12 * y.abs().max(1.0), "{v}: {x} {y}");
        }
    }

    /// The integral by brute force: for each threshold between distinct values, the
    /// components of the vertices at or above it (breadth-first search), as the reference does.
    fn brute(t: &Tfce, f: &[f64], o: TfceOptions) -> Vec<f64> {
        let n = f.len();
        let mut out = vec![0.0; n];
        for sign in [1.0, -1.0] {
            let g: Vec<f64> = f.iter().map(|x| (x * sign).max(0.0)).collect();
            let mut vals: Vec<f64> = g.iter().copied().filter(|&x| x > 0.0).collect();
            vals.sort_by(|a, b| b.total_cmp(a));
            vals.dedup();
            vals.push(0.0);
            for k in 0..vals.len() - 1 {
                let (hi, lo) = (vals[k], vals[k + 1]);
                let mut seen = vec![false; n];
                for s in 0..n {
                    if seen[s] || g[s] < hi {
                        continue;
                    }
                    let mut comp = vec![s];
                    seen[s] = true;
                    let mut i = 0;
                    while i < comp.len() {
                        let v = comp[i];
                        i += 1;
                        for &w in &t.next[t.start[v]..t.start[v + 1]] {
                            let w = w as usize;
                            if !seen[w] && g[w] >= hi {
                                seen[w] = true;
                                comp.push(w);
                            }
                        }
                    }
                    let ext: f64 = comp.iter().map(|&v| t.area[v]).sum();
                    let piece =
                        ext.powf(o.e) * (hi.powf(o.h + 1.0) - lo.powf(o.h + 1.0)) / (o.h + 1.0);
                    for &v in &comp {
                        out[v] += sign * piece;
                    }
                }
            }
        }
        out
    }

    #[test]
    fn one_vertex_is_the_closed_form() {
        let t = Tfce::new(3, &[[0, 1, 2]], vec![0.5, 1.0, 1.0], TfceOptions::default());
        let mut out = vec![0.0; 3];
        t.enhance(&[2.0, 0.0, 0.0], &mut out, &mut TfceScratch::default());
        // ∫₀² 0.5 h² dh = 0.5 · 8/3.
        assert!((out[0] - 4.0 / 3.0).abs() < 1e-15, "{out:?}");
        assert_eq!(&out[1..], &[0.0, 0.0]);
    }

    #[test]
    fn the_union_find_integral_equals_the_brute_force_one() {
        let n = 40;
        let faces = strip(n);
        let mut rng = crate::optim::rng::SplitMix64::new(5);
        let areas: Vec<f64> = (0..n).map(|_| rng.range(0.5, 1.5)).collect();
        for o in [TfceOptions::default(), TfceOptions { h: 2.0, e: 0.5 }] {
            let t = Tfce::new(n, &faces, areas.clone(), o);
            let mut s = TfceScratch::default();
            for _ in 0..20 {
                let mut f: Vec<f64> = (0..n).map(|_| rng.range(-3.0, 3.0)).collect();
                f[7] = f[8]; // a tie
                f[20] = 0.0;
                let mut out = vec![0.0; n];
                t.enhance(&f, &mut out, &mut s);
                let b = brute(&t, &f, o);
                assert_matches_brute(&out, &b);
                assert!(out.iter().zip(&f).all(|(x, y)| x * y >= 0.0));
            }
        }
    }

    /// Maps over K level 3 (642 vertices) of three kinds: spread out (normal), crowded into a
    /// few values (many ties, buckets past the insertion limit) and one huge value among small
    /// ones (every other vertex in the last bucket), with zeros and both signs.
    fn maps(rng: &mut crate::optim::rng::SplitMix64, n: usize) -> Vec<Vec<f64>> {
        let normal: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let crowded: Vec<f64> = (0..n)
            .map(|_| (rng.range(-4.0, 4.0)).round() * 0.5)
            .collect();
        let mut spike: Vec<f64> = (0..n).map(|_| rng.range(-1e-3, 1e-3)).collect();
        spike[17] = 1e6;
        spike[18] = f64::NAN;
        vec![normal, crowded, spike]
    }

    #[test]
    fn the_bucket_sort_is_the_total_order() {
        let k = crate::sphere::icosphere(3).unwrap();
        let n = k.num_vertices();
        let t = Tfce::new(n, k.faces(), vec![1.0; n], TfceOptions::default());
        let mut rng = crate::optim::rng::SplitMix64::new(11);
        let mut s = TfceScratch::default();
        for f in maps(&mut rng, n) {
            t.sort(&f, &mut s);
            let mut want: Vec<(u64, u32)> = f
                .iter()
                .enumerate()
                .filter(|(_, x)| **x != 0.0 && x.is_finite())
                .map(|(v, x)| (!x.abs().to_bits(), v as u32))
                .collect();
            want.sort_unstable();
            let got: Vec<(u64, u32)> = s.order.iter().map(|&(h, v)| (!h.to_bits(), v)).collect();
            assert_eq!(got, want);
        }
    }

    #[test]
    fn the_maximum_is_the_maximum_of_the_enhanced_map() {
        let k = crate::sphere::icosphere(3).unwrap();
        let n = k.num_vertices();
        let areas = vertex_areas(k.positions(), k.faces());
        let mut rng = crate::optim::rng::SplitMix64::new(12);
        for o in [TfceOptions::default(), TfceOptions { h: 2.0, e: 0.5 }] {
            let t = Tfce::new(n, k.faces(), areas.clone(), o);
            // One scratch across maps of every kind, as a chunk of permutations uses it.
            let mut s = TfceScratch::default();
            for f in maps(&mut rng, n) {
                let mut out = vec![0.0; n];
                t.enhance(&f, &mut out, &mut s);
                let want = out.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                let got = t.enhance_max(&f, &mut s);
                assert!(want > 0.0);
                assert!((got - want).abs() <= 1e-12 * want, "{got} {want}");
                let b = brute(&t, &f, o);
                assert_matches_brute(&out, &b);
            }
            assert_eq!(t.enhance_max(&vec![0.0; n], &mut s), 0.0);
        }
    }

    #[test]
    fn a_wider_cluster_is_enhanced_more() {
        // Two plateaus of height 2 on a strip: 3 vertices and 10 vertices wide.
        let n = 30;
        let t = Tfce::new(n, &strip(n), vec![1.0; n], TfceOptions::default());
        let mut f = vec![0.0; n];
        for x in &mut f[2..5] {
            *x = 2.0;
        }
        for x in &mut f[12..22] {
            *x = 2.0;
        }
        let mut out = vec![0.0; n];
        t.enhance(&f, &mut out, &mut TfceScratch::default());
        assert!(out[16] > 2.0 * out[3], "{} {}", out[16], out[3]);
        assert_eq!(out[8], 0.0);
    }

    #[test]
    fn the_entry_point_is_the_enhancement_and_refuses_bad_input_by_name() {
        let k = crate::sphere::icosphere(2).unwrap();
        let n = k.num_vertices();
        let mut rng = crate::optim::rng::SplitMix64::new(13);
        let f: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let o = TfceOptions::default();
        let got = tfce(&f, k.positions(), k.faces(), &o).unwrap();
        let t = Tfce::new(n, k.faces(), vertex_areas(k.positions(), k.faces()), o);
        assert_eq!(got, brute_bits(&t, &f, o));
        assert_eq!(
            tfce(&f[1..], k.positions(), k.faces(), &o),
            Err(StatsError::ValueCount {
                len: n - 1,
                vertices: n
            })
        );
        let mut faces = k.faces().to_vec();
        faces[9][2] = n as u32;
        assert_eq!(
            tfce(&f, k.positions(), &faces, &o),
            Err(StatsError::Face {
                face: 9,
                index: n as u32,
                vertices: n
            })
        );
        for bad in [
            TfceOptions { h: -1.0, e: 1.0 },
            TfceOptions { h: 2.0, e: 0.0 },
        ] {
            let e = tfce(&f, k.positions(), k.faces(), &bad).unwrap_err();
            assert!(matches!(e, StatsError::Option(_)), "{e}");
        }
    }

    #[test]
    fn a_vertex_in_no_face_is_its_own_cluster_of_no_extent() {
        // The last vertex is in no face: its row of neighbours is empty and ends the rows,
        // so the sweep must not read past them when it looks ahead.
        let k = crate::sphere::icosphere(1).unwrap();
        let mut positions = k.positions().to_vec();
        positions.push([2.0, 0.0, 0.0]);
        let n = positions.len();
        let mut rng = crate::optim::rng::SplitMix64::new(14);
        let mut f: Vec<f64> = (0..n).map(|_| rng.range(0.5, 1.5)).collect();
        f[n - 1] = 0.1; // the smallest value: last in the order
        let got = tfce(&f, &positions, k.faces(), &TfceOptions::default()).unwrap();
        assert_eq!(got[n - 1], 0.0);
        let t = Tfce::new(
            n,
            k.faces(),
            vertex_areas(&positions, k.faces()),
            TfceOptions::default(),
        );
        assert_eq!(got, brute_bits(&t, &f, TfceOptions::default()));
    }

    /// The union–find enhancement itself (what [`tfce`] must return bit for bit).
    fn brute_bits(t: &Tfce, f: &[f64], o: TfceOptions) -> Vec<f64> {
        let mut out = vec![0.0; f.len()];
        t.enhance(f, &mut out, &mut TfceScratch::default());
        let b = brute(t, f, o);
        for (x, y) in out.iter().zip(&b) {
            assert!((x - y).abs() <= 1e-12 * y.abs().max(1.0), "{x} {y}");
        }
        out
    }

    #[test]
    fn vertex_areas_sum_to_the_surface_area() {
        let k = crate::sphere::icosphere(2).unwrap();
        let a = vertex_areas(k.positions(), k.faces());
        let total = crate::mesh::geometry::surface_area(&k);
        assert!((a.iter().sum::<f64>() - total).abs() < 1e-12 * total);
    }
}
