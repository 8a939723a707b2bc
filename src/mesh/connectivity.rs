//! Mutable connectivity of a closed oriented triangle mesh: 1-rings, half-edge collapse under the
//! link condition, its exact inverse (vertex split), and a full consistency validator.
//!
//! This is the "equivalent of a half-edge structure" used by the progressive mesh: faces keep
//! their slot (index) for the whole life of the structure, each vertex keeps the list of its live
//! incident faces, and edges/half-edges are derived on demand from the faces' cyclic order. Keeping
//! face slots stable is what lets a [`Collapse`] record be undone *exactly*: a vertex split puts back
//! the very same face indices with the very same corners (Hoppe 1996, progressive meshes).

use super::{Mesh, MeshError};
use serde::{Deserialize, Serialize};

/// Record of one half-edge collapse `removed → survivor` (the survivor keeps its position).
///
/// `left` and `right` are the apexes of the two faces on the collapsed edge: the face in which
/// `survivor` follows `removed` (cyclic order `removed, survivor, right`) has apex `right`; the
/// face in which `removed` follows `survivor` has apex `left`. A vertex split gives back `removed`
/// with the 1-ring `survivor, left, …, right` (the `faces_changed` faces).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Collapse {
    /// Vertex removed by the collapse (index in the input mesh).
    pub removed: u32,
    /// Vertex that survives, keeping its position.
    pub survivor: u32,
    /// Apex of the removed face `(survivor, removed, left)`.
    pub left: u32,
    /// Apex of the removed face `(removed, survivor, right)`.
    pub right: u32,
    /// Slots of the two faces deleted by the collapse: `[left face, right face]`.
    pub faces_removed: [u32; 2],
    /// Corners of the two deleted faces as they were at collapse time, same order as
    /// `faces_removed`.
    pub removed_face_corners: [[u32; 3]; 2],
    /// Slots of the faces in which `removed` was replaced by `survivor`.
    pub faces_changed: Vec<u32>,
}

/// Mutable face-slot connectivity with per-vertex incident-face lists (see the module docs).
///
/// Invariants kept by [`Connectivity::collapse`] and [`Connectivity::split`], checked by
/// [`Connectivity::validate`]: every live face has three distinct live corners, every live vertex
/// lists exactly its live faces, and the live faces form a closed oriented 2-manifold.
#[derive(Debug, Clone)]
pub struct Connectivity {
    faces: Vec<[u32; 3]>,
    face_alive: Vec<bool>,
    vertex_faces: Vec<Vec<u32>>,
    vertex_alive: Vec<bool>,
    live_vertices: usize,
    live_faces: usize,
    /// Scratch marks for neighbourhood intersections (stamp-based so they never need clearing).
    mark: Vec<u32>,
    stamp: u32,
}

impl Connectivity {
    /// Builds the structure from a mesh, all faces and all referenced vertices live. The mesh
    /// should satisfy [`Mesh::require_genus_zero`] (or at least be a closed oriented manifold);
    /// [`Connectivity::validate`] tells if it is not.
    pub fn new(mesh: &Mesh) -> Self {
        let nv = mesh.num_vertices();
        let mut vertex_faces: Vec<Vec<u32>> = vec![Vec::new(); nv];
        for (fi, f) in mesh.faces().iter().enumerate() {
            for &v in f {
                vertex_faces[v as usize].push(fi as u32);
            }
        }
        let vertex_alive: Vec<bool> = vertex_faces.iter().map(|l| !l.is_empty()).collect();
        let live_vertices = vertex_alive.iter().filter(|&&a| a).count();
        Connectivity {
            faces: mesh.faces().to_vec(),
            face_alive: vec![true; mesh.num_faces()],
            vertex_faces,
            vertex_alive,
            live_vertices,
            live_faces: mesh.num_faces(),
            mark: vec![0; nv],
            stamp: 0,
        }
    }

    /// Builds a structure with `num_vertices` vertex slots and `num_faces` face slots of which only
    /// `live` (slot, corners) are present: the base mesh of a progressive mesh, from which
    /// vertex splits replay the refinement.
    pub(crate) fn from_live_faces(
        num_vertices: usize,
        num_faces: usize,
        live: &[(u32, [u32; 3])],
    ) -> Result<Self, MeshError> {
        let mut c = Connectivity {
            faces: vec![[0; 3]; num_faces],
            face_alive: vec![false; num_faces],
            vertex_faces: vec![Vec::new(); num_vertices],
            vertex_alive: vec![false; num_vertices],
            live_vertices: 0,
            live_faces: 0,
            mark: vec![0; num_vertices],
            stamp: 0,
        };
        for &(slot, corners) in live {
            let s = slot as usize;
            if s >= num_faces || c.face_alive[s] {
                return Err(MeshError::Inconsistent {
                    element: "face",
                    index: slot,
                    message: "slot out of range or given twice".into(),
                });
            }
            for &v in &corners {
                if v as usize >= num_vertices {
                    return Err(MeshError::IndexOutOfRange {
                        face: s,
                        index: v as u64,
                        vertices: num_vertices,
                    });
                }
            }
            c.faces[s] = corners;
            c.face_alive[s] = true;
            c.live_faces += 1;
            for &v in &corners {
                c.vertex_faces[v as usize].push(slot);
                if !c.vertex_alive[v as usize] {
                    c.vertex_alive[v as usize] = true;
                    c.live_vertices += 1;
                }
            }
        }
        Ok(c)
    }

    /// Number of vertex slots (live or not).
    pub(crate) fn num_vertex_slots(&self) -> usize {
        self.vertex_alive.len()
    }

    /// Number of face slots (live or not).
    pub(crate) fn num_face_slots(&self) -> usize {
        self.faces.len()
    }

    /// Number of live vertices.
    pub fn live_vertices(&self) -> usize {
        self.live_vertices
    }

    /// Number of live faces.
    pub fn live_faces(&self) -> usize {
        self.live_faces
    }

    /// True when vertex `v` is live.
    pub(crate) fn is_vertex_alive(&self, v: u32) -> bool {
        self.vertex_alive.get(v as usize).copied().unwrap_or(false)
    }

    /// True when face slot `f` is live.
    pub(crate) fn is_face_alive(&self, f: u32) -> bool {
        self.face_alive.get(f as usize).copied().unwrap_or(false)
    }

    /// Corners of face slot `f` (meaningful only while it is live).
    pub fn face(&self, f: u32) -> [u32; 3] {
        self.faces[f as usize]
    }

    /// Live faces incident to `v`, in no particular order.
    pub(crate) fn vertex_faces(&self, v: u32) -> &[u32] {
        &self.vertex_faces[v as usize]
    }

    /// Live faces as `(slot, corners)`, by increasing slot.
    pub(crate) fn live_face_list(&self) -> Vec<(u32, [u32; 3])> {
        (0..self.faces.len())
            .filter(|&f| self.face_alive[f])
            .map(|f| (f as u32, self.faces[f]))
            .collect()
    }

    /// The corner (0, 1 or 2) of face `f` at vertex `v` (2 when `v` is not among the first two).
    #[inline]
    pub(crate) fn corner_of(&self, f: u32, v: u32) -> usize {
        let c = self.faces[f as usize];
        if c[0] == v {
            0
        } else if c[1] == v {
            1
        } else {
            2
        }
    }

    /// Corners `(a, b)` following `v` in face `f`: the face is `(v, a, b)` up to rotation.
    #[inline]
    fn others(&self, f: u32, v: u32) -> (u32, u32) {
        let c = self.faces[f as usize];
        let j = self.corner_of(f, v);
        (c[(j + 1) % 3], c[(j + 2) % 3])
    }

    /// The 1-ring of `v` in counter-clockwise order (seen from outside), appended to `out`
    /// (cleared first). Starts at the ring vertex following `v` in its lowest-slot face, so the
    /// order is deterministic. For a non-manifold vertex the walk stops after one fan.
    pub(crate) fn one_ring_into(&self, v: u32, out: &mut Vec<u32>) {
        out.clear();
        let fs = &self.vertex_faces[v as usize];
        let Some(&f0) = fs.iter().min() else {
            return;
        };
        let (first, mut next) = self.others(f0, v);
        out.push(first);
        let limit = fs.len();
        while next != first && out.len() < limit {
            out.push(next);
            // The face (v, next, x) continues the fan.
            let mut found = None;
            for &f in fs {
                let (a, b) = self.others(f, v);
                if a == next {
                    found = Some(b);
                    break;
                }
            }
            match found {
                Some(b) => next = b,
                None => break,
            }
        }
    }

    /// The 1-ring of `v` in counter-clockwise order (allocating convenience form of
    /// `Connectivity::one_ring_into`).
    pub fn one_ring(&self, v: u32) -> Vec<u32> {
        let mut out = Vec::new();
        self.one_ring_into(v, &mut out);
        out
    }

    /// The two faces on edge (a, b) as `(face where b follows a, face where a follows b)`, or
    /// `None` if the edge is not shared by exactly those two faces.
    pub(crate) fn edge_faces(&self, a: u32, b: u32) -> Option<(u32, u32)> {
        let mut ab = None;
        let mut ba = None;
        for &f in &self.vertex_faces[a as usize] {
            let (x, y) = self.others(f, a);
            if x == b {
                if ab.is_some() {
                    return None;
                }
                ab = Some(f);
            } else if y == b {
                if ba.is_some() {
                    return None;
                }
                ba = Some(f);
            }
        }
        Some((ab?, ba?))
    }

    /// Two fresh, distinct mark values (stamps advance by two; on wrap-around the marks are
    /// cleared so an old mark can never equal a fresh stamp).
    fn next_stamps(&mut self) -> (u32, u32) {
        if self.stamp >= u32::MAX - 2 {
            self.mark.iter_mut().for_each(|m| *m = 0);
            self.stamp = 0;
        }
        self.stamp += 2;
        (self.stamp - 1, self.stamp)
    }

    /// Checks whether the half-edge collapse `removed → survivor` is topologically valid:
    /// the vertices are live and joined by an edge with two faces, the mesh has more than four
    /// vertices, and the **link condition** holds — the common neighbours of the two vertices are
    /// exactly the two apexes of the edge's faces (Dey et al. 1999; Hoppe 1996). On a closed
    /// manifold this is exactly the condition under which the result is again a closed manifold
    /// of the same genus. Returns the failure reason.
    pub(crate) fn check_collapse(
        &mut self,
        removed: u32,
        survivor: u32,
    ) -> Result<(u32, u32, u32, u32), &'static str> {
        if removed == survivor || !self.is_vertex_alive(removed) || !self.is_vertex_alive(survivor)
        {
            return Err("vertices are not two distinct live vertices");
        }
        if self.live_vertices <= 4 {
            return Err("the mesh is a tetrahedron");
        }
        // Face (removed, survivor, right) and face (survivor, removed, left).
        let (f_right, f_left) = self
            .edge_faces(removed, survivor)
            .ok_or("not an edge with exactly two faces")?;
        let right = self.others(f_right, removed).1;
        let left = self.others(f_left, survivor).1;
        if left == right {
            return Err("both faces of the edge have the same apex");
        }
        let (s, s2) = self.next_stamps();
        for &f in &self.vertex_faces[removed as usize] {
            let (a, b) = self.others(f, removed);
            self.mark[a as usize] = s;
            self.mark[b as usize] = s;
        }
        let mut common = 0;
        for i in 0..self.vertex_faces[survivor as usize].len() {
            let f = self.vertex_faces[survivor as usize][i];
            let (a, b) = self.others(f, survivor);
            for x in [a, b] {
                // Each neighbour shows up in two faces of the fan: re-marking with s2 counts it once.
                if self.mark[x as usize] == s && x != removed {
                    self.mark[x as usize] = s2;
                    common += 1;
                }
            }
        }
        if common != 2 || self.mark[left as usize] != s2 || self.mark[right as usize] != s2 {
            return Err("link condition fails (the edge's vertices share a neighbour other than the two apexes)");
        }
        Ok((left, right, f_left, f_right))
    }

    /// Performs the half-edge collapse `removed → survivor` after `Connectivity::check_collapse`
    /// succeeds, returning the record that [`Connectivity::split`] undoes exactly.
    pub fn collapse(&mut self, removed: u32, survivor: u32) -> Result<Collapse, MeshError> {
        let (left, right, f_left, f_right) =
            self.check_collapse(removed, survivor).map_err(|reason| {
                MeshError::InvalidCollapse {
                    removed,
                    survivor,
                    reason,
                }
            })?;
        let removed_face_corners = [self.faces[f_left as usize], self.faces[f_right as usize]];
        for &f in &[f_left, f_right] {
            self.face_alive[f as usize] = false;
            for v in self.faces[f as usize] {
                self.vertex_faces[v as usize].retain(|&g| g != f);
            }
        }
        self.live_faces -= 2;
        let moved = std::mem::take(&mut self.vertex_faces[removed as usize]);
        for &f in &moved {
            for c in self.faces[f as usize].iter_mut() {
                if *c == removed {
                    *c = survivor;
                }
            }
        }
        self.vertex_faces[survivor as usize].extend_from_slice(&moved);
        self.vertex_alive[removed as usize] = false;
        self.live_vertices -= 1;
        Ok(Collapse {
            removed,
            survivor,
            left,
            right,
            faces_removed: [f_left, f_right],
            removed_face_corners,
            faces_changed: moved,
        })
    }

    /// Vertex split: the exact inverse of the collapse `rec`, which must be the last collapse not
    /// yet undone. Restores the removed vertex, the two deleted face slots with their corners, and
    /// the changed faces' corners.
    ///
    /// The record is checked against the structure before anything changes, so a record that
    /// does not fit (read from a corrupted file, or replayed on the wrong mesh) is an error and
    /// leaves the structure as it was: every index in range; `removed` dead and `survivor` live;
    /// the two face slots distinct and dead, their corners the faces `(survivor, removed, left)`
    /// and `(removed, survivor, right)` up to rotation with four distinct vertices, `left` and
    /// `right` live; the changed faces distinct, live and containing `survivor`. Whether the
    /// result is again a closed manifold is the caller's to check ([`Connectivity::validate`],
    /// or the comparison with the input in a full replay).
    pub fn split(&mut self, rec: &Collapse) -> Result<(), MeshError> {
        let (n, s) = (rec.removed, rec.survivor);
        let invalid = |reason| MeshError::InvalidCollapse {
            removed: n,
            survivor: s,
            reason,
        };
        let nv = self.vertex_alive.len();
        let (left, right) = (rec.left, rec.right);
        if [n, s, left, right].iter().any(|&v| v as usize >= nv) {
            return Err(invalid("split: vertex index out of range"));
        }
        if self.is_vertex_alive(n) || !self.is_vertex_alive(s) {
            return Err(invalid("split: removed vertex is live or survivor is not"));
        }
        if !self.is_vertex_alive(left) || !self.is_vertex_alive(right) || left == right {
            return Err(invalid("split: apexes are not two distinct live vertices"));
        }
        let [f_left, f_right] = rec.faces_removed;
        for &f in &rec.faces_removed {
            if f as usize >= self.faces.len() || self.is_face_alive(f) {
                return Err(MeshError::Inconsistent {
                    element: "face",
                    index: f,
                    message: "split: face slot to restore is live or out of range".into(),
                });
            }
        }
        let rotation_of = |c: [u32; 3], want: [u32; 3]| {
            (0..3).any(|k| [c[k], c[(k + 1) % 3], c[(k + 2) % 3]] == want)
        };
        if f_left == f_right
            || !rotation_of(rec.removed_face_corners[0], [s, n, left])
            || !rotation_of(rec.removed_face_corners[1], [n, s, right])
        {
            return Err(invalid(
                "split: restored faces are not (survivor, removed, left) and (removed, survivor, right)",
            ));
        }
        for (i, &f) in rec.faces_changed.iter().enumerate() {
            if !self.is_face_alive(f) || !self.faces[f as usize].contains(&s) {
                return Err(MeshError::Inconsistent {
                    element: "face",
                    index: f,
                    message: format!(
                        "split: changed face is not a live face containing survivor {s}"
                    ),
                });
            }
            if rec.faces_changed[..i].contains(&f) {
                return Err(MeshError::Inconsistent {
                    element: "face",
                    index: f,
                    message: "split: changed face listed twice".into(),
                });
            }
        }

        self.vertex_faces[s as usize].retain(|f| !rec.faces_changed.contains(f));
        for &f in &rec.faces_changed {
            for c in self.faces[f as usize].iter_mut() {
                if *c == s {
                    *c = n;
                }
            }
        }
        self.vertex_faces[n as usize] = rec.faces_changed.clone();
        self.vertex_alive[n as usize] = true;
        self.live_vertices += 1;
        for (k, &f) in rec.faces_removed.iter().enumerate() {
            self.faces[f as usize] = rec.removed_face_corners[k];
            self.face_alive[f as usize] = true;
            for v in rec.removed_face_corners[k] {
                self.vertex_faces[v as usize].push(f);
            }
        }
        self.live_faces += 2;
        Ok(())
    }

    /// Full consistency check: live faces have three distinct live corners; each live vertex lists
    /// exactly its live faces; every directed edge of a live face has exactly one opposite
    /// directed edge (closed, consistently oriented, edge-manifold); each vertex's faces form one
    /// closed fan (vertex-manifold); and χ = V − E + F = 2. O(F log F).
    pub fn validate(&self) -> Result<(), MeshError> {
        let bad = |element, index, message: String| {
            Err(MeshError::Inconsistent {
                element,
                index,
                message,
            })
        };
        let mut incidence = vec![0usize; self.vertex_alive.len()];
        let mut directed: Vec<(u32, u32)> = Vec::with_capacity(3 * self.live_faces);
        let mut live_faces = 0;
        for (fi, f) in self.faces.iter().enumerate() {
            if !self.face_alive[fi] {
                continue;
            }
            live_faces += 1;
            if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
                return bad("face", fi as u32, format!("repeated corner {f:?}"));
            }
            for k in 0..3 {
                let v = f[k];
                if !self.is_vertex_alive(v) {
                    return bad("face", fi as u32, format!("corner {v} is not live"));
                }
                if !self.vertex_faces[v as usize].contains(&(fi as u32)) {
                    return bad("vertex", v, format!("does not list its face {fi}"));
                }
                incidence[v as usize] += 1;
                directed.push((v, f[(k + 1) % 3]));
            }
        }
        if live_faces != self.live_faces {
            return bad(
                "face",
                0,
                format!("live face count {} != {}", self.live_faces, live_faces),
            );
        }
        let mut live_vertices = 0;
        for (v, &alive) in self.vertex_alive.iter().enumerate() {
            if alive {
                live_vertices += 1;
                if self.vertex_faces[v].len() != incidence[v] {
                    return bad(
                        "vertex",
                        v as u32,
                        format!(
                            "lists {} faces, {} live faces use it",
                            self.vertex_faces[v].len(),
                            incidence[v]
                        ),
                    );
                }
                if incidence[v] < 3 {
                    return bad("vertex", v as u32, format!("valence {} < 3", incidence[v]));
                }
                let ring = self.one_ring(v as u32);
                if ring.len() != incidence[v] {
                    return bad(
                        "vertex",
                        v as u32,
                        format!(
                            "faces form more than one fan ({} of {} in the first)",
                            ring.len(),
                            incidence[v]
                        ),
                    );
                }
            } else if !self.vertex_faces[v].is_empty() {
                return bad("vertex", v as u32, "dead vertex lists faces".into());
            }
        }
        if live_vertices != self.live_vertices {
            return bad(
                "vertex",
                0,
                format!(
                    "live vertex count {} != {}",
                    self.live_vertices, live_vertices
                ),
            );
        }
        directed.sort_unstable();
        for w in directed.windows(2) {
            if w[0] == w[1] {
                return bad("edge", w[0].0, format!("directed edge ({}, {}) used twice (inconsistent orientation or non-manifold)", w[0].0, w[0].1));
            }
        }
        for &(a, b) in &directed {
            if directed.binary_search(&(b, a)).is_err() {
                return bad(
                    "edge",
                    a,
                    format!("edge ({a}, {b}) has no opposite half-edge (boundary)"),
                );
            }
        }
        let edges = directed.len() / 2;
        let chi = live_vertices as i64 - edges as i64 + live_faces as i64;
        if chi != 2 {
            return bad("vertex", 0, format!("Euler characteristic {chi} != 2"));
        }
        Ok(())
    }

    /// Compacts the live part into a [`Mesh`] with the given positions (indexed by vertex slot):
    /// vertices in increasing slot order, faces in increasing slot order. Also returns the slot
    /// of every output vertex (`#V_live`), so output vertex `i` is input vertex `ids[i]`.
    pub fn to_mesh(&self, positions: &[[f64; 3]]) -> Result<(Mesh, Vec<u32>), MeshError> {
        let mut index = vec![u32::MAX; self.vertex_alive.len()];
        let mut ids = Vec::with_capacity(self.live_vertices);
        let mut pos = Vec::with_capacity(self.live_vertices);
        for (v, &alive) in self.vertex_alive.iter().enumerate() {
            if alive {
                index[v] = ids.len() as u32;
                ids.push(v as u32);
                pos.push(*positions.get(v).ok_or(MeshError::CountMismatch {
                    expected: self.vertex_alive.len(),
                    got: positions.len(),
                })?);
            }
        }
        let faces = self
            .faces
            .iter()
            .zip(&self.face_alive)
            .filter(|(_, &a)| a)
            .map(|(f, _)| {
                [
                    index[f[0] as usize],
                    index[f[1] as usize],
                    index[f[2] as usize],
                ]
            })
            .collect();
        Ok((Mesh::new(pos, faces)?, ids))
    }
}
