//! What the two VTK readers ([`super::vtk`], [`super::vtp`]) share: one cell's corner list to
//! triangles, and multi-component point-data arrays to one named array per component.

use std::collections::BTreeMap;
use std::path::Path;

use super::{fan_triangulate, IoError};

/// Checks cell `cell`'s corners `conn` (vertex indices below `nv`, at least 3) and appends its
/// triangles to `faces`: a polygon fan-triangulated, a strip (`strip`) as its alternating
/// triangles. `corners` is scratch space. Returns whether a polygon with more than 3 corners
/// was split.
pub(crate) fn add_cell(
    path: &Path,
    cell: usize,
    conn: &[f64],
    nv: usize,
    strip: bool,
    corners: &mut Vec<u32>,
    faces: &mut Vec<[u32; 3]>,
) -> Result<bool, IoError> {
    corners.clear();
    for &v in conn {
        if !(v >= 0.0 && v.fract() == 0.0 && v < nv as f64) {
            return Err(IoError::element(
                path,
                "polygon",
                cell,
                format!("vertex index {v} outside 0..{nv}"),
            ));
        }
        corners.push(v as u32);
    }
    let m = corners.len();
    if m < 3 {
        return Err(IoError::element(
            path,
            "polygon",
            cell,
            format!("{m} corners"),
        ));
    }
    if strip {
        for i in 0..m - 2 {
            let (a, b, c) = (corners[i], corners[i + 1], corners[i + 2]);
            faces.push(if i % 2 == 0 { [a, b, c] } else { [b, a, c] });
        }
        return Ok(false);
    }
    fan_triangulate(corners, faces);
    Ok(m > 3)
}

/// Stores the `ncomp`-component array `v` (interleaved, one tuple per vertex) as `name` when
/// it has one component, else as `name_0`, `name_1`, ... .
pub(crate) fn insert_numbered(
    props: &mut BTreeMap<String, Vec<f64>>,
    name: &str,
    v: &[f64],
    ncomp: usize,
) {
    insert_components(props, name, v, ncomp, |k| k.to_string());
}

/// Stores the 3-component array `v` (interleaved) as `name_x`, `name_y`, `name_z`.
pub(crate) fn insert_xyz(props: &mut BTreeMap<String, Vec<f64>>, name: &str, v: &[f64]) {
    insert_components(props, name, v, 3, |k| ["x", "y", "z"][k].to_string());
}

/// Stores `v` as `name` (one component) or one array `name_{suffix(k)}` per component `k`.
fn insert_components(
    props: &mut BTreeMap<String, Vec<f64>>,
    name: &str,
    v: &[f64],
    ncomp: usize,
    suffix: impl Fn(usize) -> String,
) {
    if ncomp == 1 {
        props.insert(name.to_string(), v.to_vec());
        return;
    }
    for k in 0..ncomp {
        props.insert(
            format!("{name}_{}", suffix(k)),
            v.iter().skip(k).step_by(ncomp).copied().collect(),
        );
    }
}
