//! Topological and geometric diagnosis of a triangle mesh (`sphereshape check`).
//!
//! Everything later in the pipeline requires a closed, connected, consistently oriented,
//! edge- and vertex-manifold surface of genus 0 without degenerate or duplicate faces. This module
//! measures every one of those properties and names the offending elements, so that a user learns
//! *what* is wrong and *where*, not just that something is.

use super::geometry::{bounding_box, dot, norm, signed_volume, surface_area, triangle_cross};
use super::Mesh;
use serde::Serialize;

/// A face whose corners are (numerically) collinear: `|e1 × e2| ≤ DEGENERATE_REL · ℓ_max²`.
///
/// `|e1 × e2| / ℓ_max²` is about the sine of the smallest angle. Exactly collinear points rounded to
/// f64 give values near 1e-16; 1e-12 leaves four orders of magnitude for rounding of the input
/// while any triangle a later stage can still orient (smallest angle above ~1e-10°) passes.
pub const DEGENERATE_REL: f64 = 1e-12;

/// How many element indices a problem message lists before summarizing the rest; the full lists
/// stay in the report (and its JSON).
const LIST_IN_MESSAGE: usize = 12;

/// Result of [`check`]: counts, measures and every problem, with element indices (0-based).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct CheckReport {
    /// Number of vertices #V (unreferenced ones included, as trimesh counts them).
    pub vertices: usize,
    /// Number of distinct undirected edges #E.
    pub edges: usize,
    /// Number of faces #F.
    pub faces: usize,
    /// Euler characteristic χ = V − E + F.
    pub euler_characteristic: i64,
    /// Genus g = (2 − χ) / 2, defined only for a closed, connected, orientable 2-manifold.
    pub genus: Option<i64>,
    /// Connected components of the referenced vertices (through face edges).
    pub components: usize,
    /// Vertices no face refers to.
    pub unreferenced_vertices: Vec<u32>,
    /// Edges `[u, v]` (u < v) with exactly one incident face.
    pub boundary_edges: Vec<[u32; 2]>,
    /// Edges `[u, v]` (u < v) with three or more incident faces.
    pub non_manifold_edges: Vec<[u32; 2]>,
    /// Vertices whose incident faces form more than one fan (bow-ties, pinched vertices).
    pub non_manifold_vertices: Vec<u32>,
    /// True when every interior edge is traversed once in each direction by its two faces.
    pub consistently_oriented: bool,
    /// Edges `[u, v]` (u < v) whose two faces traverse them in the same direction.
    pub inconsistent_edges: Vec<[u32; 2]>,
    /// Faces to flip to make each component consistent (the smaller side of each component's
    /// orientation classes), or empty when consistent or non-orientable.
    pub flipped_faces: Vec<u32>,
    /// False when no choice of face orientations is consistent (a Möbius-like surface), or when the
    /// surface is not edge-manifold (orientability then is not defined).
    pub orientable: bool,
    /// Faces with a repeated vertex index or collinear corners (see [`DEGENERATE_REL`]).
    pub degenerate_faces: Vec<u32>,
    /// Pairs `[first, duplicate]` of faces on the same three vertices.
    pub duplicate_faces: Vec<[u32; 2]>,
    /// Total area Σ A_f.
    pub area: f64,
    /// Signed enclosed volume (meaningful for closed surfaces; positive when outward oriented).
    pub volume: f64,
    /// Bounding box minimum corner.
    pub bbox_min: [f64; 3],
    /// Bounding box maximum corner.
    pub bbox_max: [f64; 3],
    /// Every reason the mesh is not a valid genus-0 input, as messages naming element indices.
    pub problems: Vec<String>,
    /// Facts worth knowing that do not disqualify the mesh (e.g. inward orientation).
    pub warnings: Vec<String>,
}

/// The statistics of a check: the report with the file and the verdict. The command line's
/// JSON (`check --json`) and the Python module's dict are this struct serialized, so their keys
/// are the same.
#[derive(Debug, Clone, Serialize)]
pub struct CheckStats {
    /// The mesh's file (`None` for a mesh given as arrays, from Python).
    pub path: Option<String>,
    /// [`CheckReport::is_valid_sphere`].
    pub valid: bool,
    /// The report.
    #[serde(flatten)]
    pub report: CheckReport,
}

impl CheckReport {
    /// The statistics of this report (the file is `None`; the command line names it).
    pub fn stats(self) -> CheckStats {
        CheckStats {
            path: None,
            valid: self.is_valid_sphere(),
            report: self,
        }
    }

    /// True for a closed, connected, consistently oriented 2-manifold of genus 0 with no
    /// degenerate, duplicate or unreferenced element: the input every later stage requires.
    pub fn is_valid_sphere(&self) -> bool {
        self.problems.is_empty()
    }
}

/// Tiny union–find with path halving, used for components and orientation classes.
struct UnionFind {
    parent: Vec<u32>,
}

impl UnionFind {
    fn new(n: usize) -> Self {
        UnionFind {
            parent: (0..n as u32).collect(),
        }
    }
    fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let g = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = g;
            x = g;
        }
        x
    }
    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.parent[ra.max(rb) as usize] = ra.min(rb);
        }
    }
}

/// One directed use of an undirected edge by a face.
#[derive(Clone, Copy)]
struct EdgeUse {
    key: u64,
    face: u32,
    /// True when the face traverses the edge from its smaller to its larger vertex.
    forward: bool,
}

fn edge_key(a: u32, b: u32) -> (u64, bool) {
    if a < b {
        (((a as u64) << 32) | b as u64, true)
    } else {
        (((b as u64) << 32) | a as u64, false)
    }
}

fn key_pair(key: u64) -> [u32; 2] {
    [(key >> 32) as u32, key as u32]
}

fn list<T: std::fmt::Display>(items: impl Iterator<Item = T>, total: usize) -> String {
    let shown: Vec<String> = items.take(LIST_IN_MESSAGE).map(|x| x.to_string()).collect();
    if total > LIST_IN_MESSAGE {
        format!(
            "{} ... and {} more",
            shown.join(", "),
            total - LIST_IN_MESSAGE
        )
    } else {
        shown.join(", ")
    }
}

fn pair_str(p: &[u32; 2]) -> String {
    format!("({}, {})", p[0], p[1])
}

/// Diagnoses `mesh`: counts, manifoldness, orientation, genus, degenerate and duplicate faces,
/// area, volume and bounding box; fills [`CheckReport::problems`] with every failure, naming
/// element indices. Runs in O(F log F).
pub fn check(mesh: &Mesh) -> CheckReport {
    let nv = mesh.num_vertices();
    let faces = mesh.faces();
    let nf = faces.len();
    let pos = mesh.positions();

    let EdgeClasses {
        edges,
        boundary_edges,
        non_manifold_edges,
        inconsistent_edges,
        adjacency,
    } = edge_classes(faces);

    let (components, unreferenced_vertices) = components(nv, faces);

    let non_manifold_vertices = non_manifold_vertices(nv, faces);

    // Orientation classes: faces joined across a manifold edge must agree (opposite traversal);
    // a parity union-find finds the faces to flip, or proves non-orientability.
    let edge_manifold = non_manifold_edges.is_empty();
    let (orientable, flipped_faces) = if edge_manifold {
        orientation_classes(nf, &adjacency, !inconsistent_edges.is_empty())
    } else {
        (false, Vec::new())
    };

    let degenerate_faces = degenerate_faces(faces, pos);
    let duplicate_faces = duplicate_faces(faces);

    let euler = nv as i64 - edges as i64 + nf as i64;
    let closed = boundary_edges.is_empty();
    let manifold = edge_manifold && non_manifold_vertices.is_empty();
    let genus = if closed
        && manifold
        && orientable
        && components == 1
        && unreferenced_vertices.is_empty()
    {
        Some((2 - euler) / 2)
    } else {
        None
    };

    let (bbox_min, bbox_max) = bounding_box(mesh);
    let area = surface_area(mesh);
    let volume = signed_volume(mesh);

    let mut report = CheckReport {
        vertices: nv,
        edges,
        faces: nf,
        euler_characteristic: euler,
        genus,
        components,
        unreferenced_vertices,
        boundary_edges,
        non_manifold_edges,
        non_manifold_vertices,
        consistently_oriented: inconsistent_edges.is_empty(),
        inconsistent_edges,
        flipped_faces,
        orientable,
        degenerate_faces,
        duplicate_faces,
        area,
        volume,
        bbox_min,
        bbox_max,
        problems: Vec::new(),
        warnings: Vec::new(),
    };
    report.problems = problems(&report);
    if report.problems.is_empty() && report.volume < 0.0 {
        report.warnings.push(format!(
            "faces are oriented inward (signed volume {:e} < 0)",
            report.volume
        ));
    }
    report
}

/// The edges of `faces` by how many faces use them: the count of undirected edges, the boundary
/// (one use), non-manifold (three or more) and inconsistently oriented (two uses in one
/// direction) edges, and the face adjacency across manifold edges.
struct EdgeClasses {
    edges: usize,
    boundary_edges: Vec<[u32; 2]>,
    non_manifold_edges: Vec<[u32; 2]>,
    inconsistent_edges: Vec<[u32; 2]>,
    /// Face-adjacency pairs across manifold edges: (f, g, same_direction).
    adjacency: Vec<(u32, u32, bool)>,
}

/// [`EdgeClasses`] of `faces`, from the directed edge uses sorted by undirected edge.
fn edge_classes(faces: &[[u32; 3]]) -> EdgeClasses {
    let nf = faces.len();
    // Directed edge uses, sorted so that the uses of one undirected edge are adjacent.
    let mut uses: Vec<EdgeUse> = Vec::with_capacity(3 * nf);
    for (fi, f) in faces.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            if a == b {
                continue;
            }
            let (key, forward) = edge_key(a, b);
            uses.push(EdgeUse {
                key,
                face: fi as u32,
                forward,
            });
        }
    }
    uses.sort_unstable_by_key(|u| (u.key, u.face));

    let mut edges = 0usize;
    let mut boundary_edges = Vec::new();
    let mut non_manifold_edges = Vec::new();
    let mut inconsistent_edges = Vec::new();
    let mut adjacency: Vec<(u32, u32, bool)> = Vec::with_capacity(3 * nf / 2);
    let mut i = 0;
    while i < uses.len() {
        let mut j = i + 1;
        while j < uses.len() && uses[j].key == uses[i].key {
            j += 1;
        }
        edges += 1;
        let pair = key_pair(uses[i].key);
        match j - i {
            1 => boundary_edges.push(pair),
            2 => {
                let same = uses[i].forward == uses[i + 1].forward;
                if same {
                    inconsistent_edges.push(pair);
                }
                adjacency.push((uses[i].face, uses[i + 1].face, same));
            }
            _ => non_manifold_edges.push(pair),
        }
        i = j;
    }

    EdgeClasses {
        edges,
        boundary_edges,
        non_manifold_edges,
        inconsistent_edges,
        adjacency,
    }
}

/// The connected components over the referenced vertices, and the unreferenced vertices.
fn components(nv: usize, faces: &[[u32; 3]]) -> (usize, Vec<u32>) {
    let mut uf = UnionFind::new(nv);
    let mut referenced = vec![false; nv];
    for f in faces {
        for &v in f {
            referenced[v as usize] = true;
        }
        uf.union(f[0], f[1]);
        uf.union(f[1], f[2]);
    }
    let unreferenced_vertices: Vec<u32> = (0..nv as u32)
        .filter(|&v| !referenced[v as usize])
        .collect();
    let mut components = 0;
    for v in 0..nv as u32 {
        if referenced[v as usize] && uf.find(v) == v {
            components += 1;
        }
    }

    (components, unreferenced_vertices)
}

/// Faces with a repeated vertex or collinear corners (cross product below
/// [`DEGENERATE_REL`] times the longest squared edge).
fn degenerate_faces(faces: &[[u32; 3]], pos: &[[f64; 3]]) -> Vec<u32> {
    let mut degenerate_faces = Vec::new();
    for (fi, f) in faces.iter().enumerate() {
        if f[0] == f[1] || f[1] == f[2] || f[2] == f[0] {
            degenerate_faces.push(fi as u32);
            continue;
        }
        let (a, b, c) = (pos[f[0] as usize], pos[f[1] as usize], pos[f[2] as usize]);
        let cr = norm(triangle_cross(a, b, c));
        let l2 = [(a, b), (b, c), (c, a)]
            .iter()
            .map(|&(x, y)| {
                let d = super::geometry::sub(x, y);
                dot(d, d)
            })
            .fold(0.0, f64::max);
        if cr <= DEGENERATE_REL * l2 || l2 == 0.0 {
            degenerate_faces.push(fi as u32);
        }
    }
    degenerate_faces
}

/// Pairs (first face of the group, duplicate) of faces with the same three vertices.
fn duplicate_faces(faces: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut sorted: Vec<([u32; 3], u32)> = faces
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let mut s = *f;
            s.sort_unstable();
            (s, i as u32)
        })
        .collect();
    sorted.sort_unstable();
    let mut duplicate_faces = Vec::new();
    for w in sorted.windows(2) {
        if w[0].0 == w[1].0 {
            duplicate_faces.push([w[0].1, w[1].1]);
        }
    }
    // Report each duplicate against the first face of its group.
    let mut first = std::collections::HashMap::new();
    for d in duplicate_faces.iter_mut() {
        let key = {
            let mut s = faces[d[0] as usize];
            s.sort_unstable();
            s
        };
        let f0 = *first.entry(key).or_insert(d[0]);
        d[0] = f0;
    }

    duplicate_faces
}

/// Every failure of the check in words, naming element indices.
fn problems(r: &CheckReport) -> Vec<String> {
    let CheckReport {
        boundary_edges,
        non_manifold_edges,
        non_manifold_vertices,
        inconsistent_edges,
        flipped_faces,
        orientable,
        components,
        unreferenced_vertices,
        genus,
        euler_characteristic: euler,
        degenerate_faces,
        duplicate_faces,
        ..
    } = r;
    let (orientable, components, genus, euler) = (*orientable, *components, *genus, *euler);
    let edge_manifold = non_manifold_edges.is_empty();
    let mut problems = Vec::new();
    if !boundary_edges.is_empty() {
        problems.push(format!(
            "open: {} boundary edges: {}",
            boundary_edges.len(),
            list(boundary_edges.iter().map(pair_str), boundary_edges.len())
        ));
    }
    if !non_manifold_edges.is_empty() {
        problems.push(format!(
            "{} non-manifold edges (3 or more faces): {}",
            non_manifold_edges.len(),
            list(
                non_manifold_edges.iter().map(pair_str),
                non_manifold_edges.len()
            )
        ));
    }
    if !non_manifold_vertices.is_empty() {
        problems.push(format!(
            "{} non-manifold vertices (faces around them form several fans): {}",
            non_manifold_vertices.len(),
            list(non_manifold_vertices.iter(), non_manifold_vertices.len())
        ));
    }
    if !inconsistent_edges.is_empty() {
        let mut msg =
            format!(
            "inconsistent orientation: {} edges traversed in the same direction by both faces: {}",
            inconsistent_edges.len(),
            list(inconsistent_edges.iter().map(pair_str), inconsistent_edges.len())
        );
        if orientable && !flipped_faces.is_empty() {
            msg.push_str(&format!(
                "; flipping {} faces fixes it: {}",
                flipped_faces.len(),
                list(flipped_faces.iter(), flipped_faces.len())
            ));
        } else if edge_manifold {
            msg.push_str("; the surface is not orientable");
        }
        problems.push(msg);
    }
    if components > 1 {
        problems.push(format!("{components} connected components (expected 1)"));
    }
    if !unreferenced_vertices.is_empty() {
        problems.push(format!(
            "{} unreferenced vertices: {}",
            unreferenced_vertices.len(),
            list(unreferenced_vertices.iter(), unreferenced_vertices.len())
        ));
    }
    match genus {
        Some(0) => {}
        Some(g) => problems.push(format!("genus {g} (χ = {euler}); expected genus 0 (χ = 2)")),
        None => {
            if euler != 2 && problems.is_empty() {
                problems.push(format!("Euler characteristic {euler}, expected 2"));
            }
        }
    }
    if !degenerate_faces.is_empty() {
        problems.push(format!(
            "{} degenerate faces (repeated vertex or collinear corners): {}",
            degenerate_faces.len(),
            list(degenerate_faces.iter(), degenerate_faces.len())
        ));
    }
    if !duplicate_faces.is_empty() {
        problems.push(format!(
            "{} duplicate faces (same three vertices as an earlier face): {}",
            duplicate_faces.len(),
            list(
                duplicate_faces
                    .iter()
                    .map(|d| format!("{} = {}", d[1], d[0])),
                duplicate_faces.len()
            )
        ));
    }
    problems
}

/// Vertices whose link is not connected: the faces around v, joined when they share an edge at v,
/// form more than one group. Uses a CSR vertex→face incidence so that the work is O(F).
fn non_manifold_vertices(nv: usize, faces: &[[u32; 3]]) -> Vec<u32> {
    let (start, inc) = super::adjacency::vertex_face_csr(nv, faces);
    let mut out = Vec::new();
    // Scratch buffers reused across vertices (no allocation per vertex).
    let mut link: Vec<(u32, u32)> = Vec::new();
    let mut parent: Vec<usize> = Vec::new();
    for v in 0..nv {
        let around = &inc[start[v] as usize..start[v + 1] as usize];
        if around.len() < 2 {
            continue;
        }
        // Link of v: for each face, the edge between its two other corners. The link is connected
        // iff faces chain through shared neighbours.
        link.clear();
        for &fi in around {
            let f = faces[fi as usize];
            let k = f.iter().position(|&x| x == v as u32).unwrap_or(0);
            link.push((f[(k + 1) % 3], f[(k + 2) % 3]));
        }
        parent.clear();
        parent.extend(0..link.len());
        fn root(p: &mut [usize], mut x: usize) -> usize {
            while p[x] != x {
                p[x] = p[p[x]];
                x = p[x];
            }
            x
        }
        for a in 0..link.len() {
            for b in (a + 1)..link.len() {
                let (x, y) = (link[a], link[b]);
                if x.0 == y.0 || x.0 == y.1 || x.1 == y.0 || x.1 == y.1 {
                    let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                    parent[ra] = rb;
                }
            }
        }
        let r0 = root(&mut parent, 0);
        if (1..link.len()).any(|a| root(&mut parent, a) != r0) {
            out.push(v as u32);
        }
    }
    out
}

/// Splits faces into orientation classes with a parity union-find over manifold edges.
/// Returns (orientable, faces to flip); the flip set is the smaller class of each component.
fn orientation_classes(
    nf: usize,
    adjacency: &[(u32, u32, bool)],
    any_inconsistent: bool,
) -> (bool, Vec<u32>) {
    if !any_inconsistent {
        return (true, Vec::new());
    }
    // parity[f] relative to its root; iterative find with parity accumulation.
    let mut parent: Vec<u32> = (0..nf as u32).collect();
    let mut parity = vec![false; nf];
    fn find(parent: &mut [u32], parity: &mut [bool], x: u32) -> (u32, bool) {
        let mut path = Vec::new();
        let mut cur = x;
        while parent[cur as usize] != cur {
            path.push(cur);
            cur = parent[cur as usize];
        }
        let root = cur;
        // Compress, accumulating parity from the root down.
        let mut acc = false;
        for &node in path.iter().rev() {
            acc ^= parity[node as usize];
            parity[node as usize] = acc;
            parent[node as usize] = root;
        }
        (root, parity[x as usize] && x != root)
    }
    let mut orientable = true;
    for &(f, g, same) in adjacency {
        // `same` direction means f and g disagree: they need opposite flip states.
        let (rf, pf) = find(&mut parent, &mut parity, f);
        let (rg, pg) = find(&mut parent, &mut parity, g);
        if rf == rg {
            if (pf ^ pg) != same {
                orientable = false;
            }
        } else {
            parent[rg as usize] = rf;
            parity[rg as usize] = pf ^ pg ^ same;
        }
    }
    if !orientable {
        return (false, Vec::new());
    }
    let mut class: Vec<(u32, bool)> = (0..nf as u32)
        .map(|f| find(&mut parent, &mut parity, f))
        .collect();
    // Per component, flip the minority class.
    let mut counts = std::collections::HashMap::<u32, (usize, usize)>::new();
    for &(r, p) in &class {
        let e = counts.entry(r).or_default();
        if p {
            e.1 += 1;
        } else {
            e.0 += 1;
        }
    }
    let flipped = class
        .iter_mut()
        .enumerate()
        .filter(|(_, (r, p))| {
            let (even, odd) = counts[r];
            // Flip the odd class when it is the minority (ties: flip odd, relative to the root).
            if odd <= even {
                *p
            } else {
                !*p
            }
        })
        .map(|(f, _)| f as u32)
        .collect();
    (true, flipped)
}
