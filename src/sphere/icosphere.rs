//! The icosphere K: the regular icosahedron subdivided L times (each triangle into four), all
//! vertices projected to the unit sphere. Level L has 10·4^L + 2 vertices and 20·4^L faces.
//!
//! The vertex order is part of the project's contract (remeshed point clouds of different shapes
//! are in correspondence through it): the 12 icosahedron vertices first, then, level by level,
//! one new vertex per edge in the order the edges are first met while visiting the faces of the
//! previous level in order, each face's edges in the order (a,b), (b,c), (c,a). Every level's
//! vertices are therefore a prefix of the next level's.

use super::SphereError;
use crate::mesh::geometry::{add, normalize};
use crate::mesh::Mesh;
use crate::options::{require, OptionError};
use std::collections::HashMap;

/// Largest supported level: 10·4^8 + 2 = 655,362 vertices (≈ 30 MB of positions and faces).
pub(crate) const MAX_LEVEL: u32 = 8;

/// Checks an option that names an icosphere level: `level` ≤ [`MAX_LEVEL`], or the
/// [`OptionError`] `option NAME = L: must be at most 8` (the bound formatted from
/// [`MAX_LEVEL`], so every stage's message follows the constant).
pub(crate) fn require_level(option: &'static str, level: u32) -> Result<(), OptionError> {
    require(
        level <= MAX_LEVEL,
        option,
        level,
        &format!("must be at most {MAX_LEVEL}"),
    )
}

/// Number of vertices of the level-`level` icosphere, 10·4^L + 2.
pub(crate) fn icosphere_vertex_count(level: u32) -> usize {
    10 * 4usize.pow(level) + 2
}

/// The unit icosphere at subdivision level `level` (0..=`MAX_LEVEL`), faces oriented
/// outward (det[a, b, c] > 0), vertex order as described in the module docs.
pub fn icosphere(level: u32) -> Result<Mesh, SphereError> {
    if level > MAX_LEVEL {
        return Err(SphereError::LevelTooHigh {
            level,
            max: MAX_LEVEL,
        });
    }
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let raw = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let mut pos: Vec<[f64; 3]> = raw.iter().map(|&p| normalize(p).unwrap_or(p)).collect();
    let mut faces: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level {
        let mut mid: HashMap<u64, u32> = HashMap::with_capacity(faces.len() * 3 / 2);
        let mut next = Vec::with_capacity(faces.len() * 4);
        pos.reserve(faces.len() * 3 / 2);
        for &[a, b, c] in &faces {
            let mut m = |u: u32, v: u32, pos: &mut Vec<[f64; 3]>| -> u32 {
                let key = if u < v {
                    ((u as u64) << 32) | v as u64
                } else {
                    ((v as u64) << 32) | u as u64
                };
                *mid.entry(key).or_insert_with(|| {
                    let s = add(pos[u as usize], pos[v as usize]);
                    // u and v are never antipodal, so the midpoint is never 0.
                    pos.push(normalize(s).unwrap_or(s));
                    (pos.len() - 1) as u32
                })
            };
            let ab = m(a, b, &mut pos);
            let bc = m(b, c, &mut pos);
            let ca = m(c, a, &mut pos);
            next.push([a, ab, ca]);
            next.push([b, bc, ab]);
            next.push([c, ca, bc]);
            next.push([ab, bc, ca]);
        }
        faces = next;
    }
    // Cannot fail: positions are finite unit vectors and indices are in range by construction.
    Mesh::new(pos, faces).map_err(|_| SphereError::LevelTooHigh {
        level,
        max: MAX_LEVEL,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::geometry::{cross, dot, norm};

    #[test]
    fn counts_orientation_and_prefix_order() {
        let prev = icosphere(2).unwrap();
        let m = icosphere(3).unwrap();
        assert_eq!(m.num_vertices(), icosphere_vertex_count(3));
        assert_eq!(m.num_faces(), 20 * 64);
        for p in m.positions() {
            assert!((norm(*p) - 1.0).abs() < 1e-15);
        }
        for f in m.faces() {
            let [a, b, c] = f.map(|i| m.positions()[i as usize]);
            assert!(dot(a, cross(b, c)) > 0.0, "face {f:?} not outward");
        }
        assert_eq!(&m.positions()[..prev.num_vertices()], prev.positions());
        assert!(m.require_genus_zero().is_ok());
        assert!(icosphere(MAX_LEVEL + 1).is_err());
    }
}
