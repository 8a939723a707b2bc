//! Embedding of the base tetrahedron on the unit sphere.

use super::ParamError;
use crate::mesh::connectivity::Connectivity;
use crate::sphere::spherical::orientation;

/// Regular tetrahedron inscribed in the unit sphere.
const TETRA: [[f64; 3]; 4] = {
    let s = 0.577_350_269_189_625_8; // 1/√3
    [[s, s, s], [s, -s, -s], [-s, s, -s], [-s, -s, s]]
};

/// Places the four live vertices of `conn` (the base tetrahedron) at the vertices of a regular
/// tetrahedron, in increasing vertex order, mirrored if needed so that every base face is
/// positively oriented (the same orientation as the outward-oriented surface), then applies
/// `rotation` (rows of a 3×3 rotation matrix).
pub(super) fn embed_base(
    conn: &Connectivity,
    sphere: &mut [[f64; 3]],
    rotation: [[f64; 3]; 3],
) -> Result<(), ParamError> {
    let verts: Vec<u32> = (0..conn.num_vertex_slots() as u32)
        .filter(|&v| conn.is_vertex_alive(v))
        .collect();
    if verts.len() != 4 {
        return Err(ParamError::BaseNotTetrahedron(verts.len()));
    }
    let rot = |p: [f64; 3]| {
        [0, 1, 2].map(|i| rotation[i][0] * p[0] + rotation[i][1] * p[1] + rotation[i][2] * p[2])
    };
    let faces = conn.live_face_list();
    for mirror in [false, true] {
        for (k, &v) in verts.iter().enumerate() {
            let idx = if mirror && k >= 2 { 5 - k } else { k };
            sphere[v as usize] = rot(TETRA[idx]);
        }
        let ok = faces.iter().all(|(_, c)| {
            let p = c.map(|w| sphere[w as usize]);
            orientation(p[0], p[1], p[2]) > 0
        });
        if ok {
            return Ok(());
        }
    }
    Err(ParamError::BaseNotTetrahedron(4))
}
