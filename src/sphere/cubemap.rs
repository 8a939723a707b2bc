//! Cube-map cells over the sphere: a constant-time bucket for any direction, used to seed point
//! location and to tabulate fields on the sphere.
//!
//! A direction belongs to the cube face of its largest coordinate (±x, ±y, ±z); on that face the
//! two other coordinates divided by the largest give gnomonic coordinates (u, v) ∈ [−1, 1]², and
//! the cell is the n × n grid in the *angles* atan(u), atan(v) ∈ [−π/4, π/4] (equiangular cube
//! map: cell areas vary by a factor of about 1.4 over a face instead of 5 for a grid in u, v).

use std::f64::consts::FRAC_PI_4;

/// An equiangular cube map with `n × n` cells on each of the 6 faces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct CubeMap {
    n: usize,
}

impl CubeMap {
    /// `n` cells per face side (at least 1).
    pub(crate) fn new(n: usize) -> Self {
        CubeMap { n: n.max(1) }
    }

    /// Total number of cells, 6 n².
    pub(crate) fn num_cells(&self) -> usize {
        6 * self.n * self.n
    }

    /// Cell of a nonzero direction (need not be unit); index `(face · n + i) · n + j`.
    #[inline]
    pub(crate) fn cell_of(&self, p: [f64; 3]) -> usize {
        let n = self.n;
        let (ax, ay, az) = (p[0].abs(), p[1].abs(), p[2].abs());
        let (face, m, u, v) = if ax >= ay && ax >= az {
            (if p[0] > 0.0 { 0 } else { 1 }, ax, p[1], p[2])
        } else if ay >= az {
            (if p[1] > 0.0 { 2 } else { 3 }, ay, p[2], p[0])
        } else {
            (if p[2] > 0.0 { 4 } else { 5 }, az, p[0], p[1])
        };
        let to_index = |t: f64| {
            let s = (t / m).atan() / (2.0 * FRAC_PI_4) + 0.5;
            ((s * n as f64) as usize).min(n - 1)
        };
        (face * n + to_index(u)) * n + to_index(v)
    }

    /// Unit direction of the centre of cell `c` (inverse of [`CubeMap::cell_of`] at the centre).
    pub(crate) fn cell_center(&self, c: usize) -> [f64; 3] {
        let n = self.n;
        let face = c / (n * n);
        let i = (c / n) % n;
        let j = c % n;
        let g = |k: usize| (((k as f64 + 0.5) / n as f64 - 0.5) * 2.0 * FRAC_PI_4).tan();
        let (u, v) = (g(i), g(j));
        let s = if face.is_multiple_of(2) { 1.0 } else { -1.0 };
        let p = match face / 2 {
            0 => [s, u, v],
            1 => [v, s, u],
            _ => [u, v, s],
        };
        let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        [p[0] / r, p[1] / r, p[2] / r]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centres_fall_in_their_own_cells() {
        for n in [1, 3, 16] {
            let cm = CubeMap::new(n);
            for c in 0..cm.num_cells() {
                assert_eq!(cm.cell_of(cm.cell_center(c)), c, "n {n} cell {c}");
            }
        }
    }
}
