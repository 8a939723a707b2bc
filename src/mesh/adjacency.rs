//! Static face adjacency of a closed, consistently oriented 2-manifold: for every face the face
//! across each of its edges, and for every vertex its incident faces (CSR). Derived once from a
//! [`Mesh`] by sorting half-edges; used by the stages that walk over a fixed triangulation
//! (point location on a parametrized sphere, remeshing, alignment).

use super::{Mesh, MeshError};

/// Vertex → incident faces in compressed form for `nv` vertices: the faces around `v` are
/// `faces_of[offsets[v]..offsets[v + 1]]`, in increasing face order. O(V + F), two passes.
pub(crate) fn vertex_face_csr(nv: usize, faces: &[[u32; 3]]) -> (Vec<u32>, Vec<u32>) {
    let mut offsets = vec![0u32; nv + 1];
    for t in faces {
        for &v in t {
            offsets[v as usize + 1] += 1;
        }
    }
    for v in 0..nv {
        offsets[v + 1] += offsets[v];
    }
    let mut fill = offsets.clone();
    let mut faces_of = vec![0u32; faces.len() * 3];
    for (f, t) in faces.iter().enumerate() {
        for &v in t {
            faces_of[fill[v as usize] as usize] = f as u32;
            fill[v as usize] += 1;
        }
    }
    (offsets, faces_of)
}

/// Vertex → neighbouring vertices (every edge of `faces` both ways, each once) in compressed
/// form for `nv` vertices: the neighbours of `v` are `next[start[v]..start[v + 1]]`, in
/// increasing order. O(E log E) by sorting the directed edges.
pub(crate) fn vertex_vertex_csr(nv: usize, faces: &[[u32; 3]]) -> (Vec<usize>, Vec<u32>) {
    let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(faces.len() * 6);
    for f in faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            pairs.push((a, b));
            pairs.push((b, a));
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    let mut start = vec![0usize; nv + 1];
    for &(a, _) in &pairs {
        start[a as usize + 1] += 1;
    }
    for v in 0..nv {
        start[v + 1] += start[v];
    }
    (start, pairs.into_iter().map(|p| p.1).collect())
}

/// Face-to-face and vertex-to-face adjacency of a closed oriented 2-manifold triangle mesh.
///
/// `neighbors[f][i]` is the face across the edge of face `f` *opposite corner i*, i.e. the edge
/// `(faces[f][(i+1)%3], faces[f][(i+2)%3])`. Vertex incidences are stored compressed:
/// the faces around vertex `v` are `vertex_faces[offsets[v]..offsets[v+1]]` (in no particular
/// order).
#[derive(Debug, Clone)]
pub(crate) struct FaceAdjacency {
    neighbors: Vec<[u32; 3]>,
    offsets: Vec<u32>,
    vertex_faces: Vec<u32>,
}

impl FaceAdjacency {
    /// Builds the adjacency in O(F log F). Fails with [`MeshError::Inconsistent`] naming the edge
    /// when an edge does not have exactly one opposite half-edge (boundary, non-manifold or
    /// inconsistently oriented surface): the walkers that use this structure need a closed
    /// oriented surface.
    pub(crate) fn new(mesh: &Mesh) -> Result<Self, MeshError> {
        let faces = mesh.faces();
        let nv = mesh.num_vertices();
        // Half-edge (a, b) of face f at corner i; sorted by (a, b) so that the twin (b, a) is
        // found by binary search.
        let mut half: Vec<(u32, u32, u32)> = Vec::with_capacity(faces.len() * 3);
        for (f, t) in faces.iter().enumerate() {
            for i in 0..3 {
                half.push((t[(i + 1) % 3], t[(i + 2) % 3], (f * 3 + i) as u32));
            }
        }
        half.sort_unstable();
        for w in half.windows(2) {
            if w[0].0 == w[1].0 && w[0].1 == w[1].1 {
                return Err(MeshError::Inconsistent {
                    element: "edge",
                    index: w[0].0,
                    message: format!(
                        "directed edge ({}, {}) appears in two faces ({} and {}): non-manifold or inconsistently oriented",
                        w[0].0,
                        w[0].1,
                        w[0].2 / 3,
                        w[1].2 / 3
                    ),
                });
            }
        }
        let mut neighbors = vec![[u32::MAX; 3]; faces.len()];
        for &(a, b, slot) in &half {
            let twin = half.binary_search_by(|h| (h.0, h.1).cmp(&(b, a)));
            match twin {
                Ok(k) => {
                    neighbors[(slot / 3) as usize][(slot % 3) as usize] = half[k].2 / 3;
                }
                Err(_) => {
                    return Err(MeshError::Inconsistent {
                        element: "edge",
                        index: a,
                        message: format!(
                            "edge ({a}, {b}) of face {} has no opposite face: the surface is open or inconsistently oriented",
                            slot / 3
                        ),
                    });
                }
            }
        }
        let (offsets, vertex_faces) = vertex_face_csr(nv, faces);
        Ok(FaceAdjacency {
            neighbors,
            offsets,
            vertex_faces,
        })
    }

    /// The three faces across the edges opposite corners 0, 1, 2 of face `f`.
    #[inline]
    pub(crate) fn neighbors(&self, f: u32) -> [u32; 3] {
        self.neighbors[f as usize]
    }

    /// Faces incident to vertex `v` (empty for an isolated vertex).
    #[inline]
    pub(crate) fn vertex_faces(&self, v: u32) -> &[u32] {
        let v = v as usize;
        &self.vertex_faces[self.offsets[v] as usize..self.offsets[v + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetra() -> Mesh {
        Mesh::new(
            vec![
                [1.0, 1.0, 1.0],
                [1.0, -1.0, -1.0],
                [-1.0, 1.0, -1.0],
                [-1.0, -1.0, 1.0],
            ],
            vec![[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]],
        )
        .unwrap()
    }

    #[test]
    fn neighbors_share_the_opposite_edge() {
        let m = tetra();
        let adj = FaceAdjacency::new(&m).unwrap();
        for (f, t) in m.faces().iter().enumerate() {
            for i in 0..3 {
                let g = adj.neighbors(f as u32)[i] as usize;
                assert_ne!(g, f);
                let (a, b) = (t[(i + 1) % 3], t[(i + 2) % 3]);
                let u = m.faces()[g];
                // The neighbour traverses the same edge in the opposite direction.
                let found = (0..3).any(|j| u[j] == b && u[(j + 1) % 3] == a);
                assert!(found, "face {g} does not contain edge ({b}, {a})");
            }
        }
        for v in 0..4 {
            assert_eq!(adj.vertex_faces(v).len(), 3);
        }
    }

    #[test]
    fn open_surface_is_rejected_with_the_edge() {
        let m = Mesh::new(
            vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            vec![[0, 1, 2], [0, 2, 3], [0, 3, 1]],
        )
        .unwrap();
        let e = FaceAdjacency::new(&m).unwrap_err().to_string();
        assert!(e.contains("no opposite face"), "{e}");
    }
}
