//! The per-vertex data whitened by each vertex's pooled scatter (its Cholesky factor), in
//! tiles of vertices sized for the first-level cache, and the kernel of one labelling over a
//! tile; T² from its monotone transform and t from the normal sums.

use rayon::prelude::*;

/// Vertices per tile of the hot loop (4 sums of 256 numbers: 8 KB, in the first-level cache).
pub(crate) const TILE: usize = 256;

/// Smallest Cholesky pivot, relative to the trace of the scatter, of a non-degenerate vertex.
pub(crate) const PIVOT_REL: f64 = 1e-12;

/// The whitened data in tiles: `blocks[((tile · N) + i) · 4·TILE ..]` holds member `i`'s
/// `z_x, z_y, z_z` and normal `z_s` of the tile's vertices, each `TILE` long.
pub(crate) struct Whitened {
    pub(crate) blocks: Vec<f64>,
    pub(crate) tiles: usize,
    pub(crate) n: usize,
    pub(crate) nv: usize,
}

impl Whitened {
    pub(crate) fn block(&self, tile: usize, i: usize) -> &[f64] {
        let o = (tile * self.n + i) * 4 * TILE;
        &self.blocks[o..o + 4 * TILE]
    }
}

/// The lower Cholesky factor of a symmetric 3 × 3 matrix, `None` if a pivot is below `tol`.
pub(crate) fn cholesky3(s: &[[f64; 3]; 3], tol: f64) -> Option<[[f64; 3]; 3]> {
    let mut l = [[0.0; 3]; 3];
    for j in 0..3 {
        let mut d = s[j][j];
        for x in &l[j][..j] {
            d -= x * x;
        }
        if d.is_nan() || d <= tol {
            return None;
        }
        l[j][j] = d.sqrt();
        for i in j + 1..3 {
            let mut x = s[i][j];
            for (a, b) in l[i][..j].iter().zip(&l[j][..j]) {
                x -= a * b;
            }
            l[i][j] = x / l[j][j];
        }
    }
    Some(l)
}

pub(crate) fn whiten(points: &[Vec<[f64; 3]>], normals: &[[f64; 3]]) -> (Whitened, Vec<usize>) {
    let n = points.len();
    let nv = normals.len();
    let tiles = nv.div_ceil(TILE);
    let inv_n = 1.0 / n as f64;
    let per_tile: Vec<(Vec<f64>, Vec<usize>)> = (0..tiles)
        .into_par_iter()
        .map(|t| {
            let mut blk = vec![0.0; n * 4 * TILE];
            let mut degenerate = Vec::new();
            for j in 0..TILE {
                let v = t * TILE + j;
                if v >= nv {
                    break;
                }
                let mut mean = [0.0; 3];
                for p in points {
                    for k in 0..3 {
                        mean[k] += p[v][k] * inv_n;
                    }
                }
                let c: Vec<[f64; 3]> = points
                    .iter()
                    .map(|p| [p[v][0] - mean[0], p[v][1] - mean[1], p[v][2] - mean[2]])
                    .collect();
                let mut s = [[0.0; 3]; 3];
                for x in &c {
                    for a in 0..3 {
                        for b in 0..3 {
                            s[a][b] += x[a] * x[b];
                        }
                    }
                }
                let trace = s[0][0] + s[1][1] + s[2][2];
                let nu = normals[v];
                let sc: Vec<f64> = c
                    .iter()
                    .map(|x| x[0] * nu[0] + x[1] * nu[1] + x[2] * nu[2])
                    .collect();
                let ss: f64 = sc.iter().map(|x| x * x).sum();
                match cholesky3(&s, PIVOT_REL * trace) {
                    Some(l) if trace > 0.0 => {
                        for (i, x) in c.iter().enumerate() {
                            let z0 = x[0] / l[0][0];
                            let z1 = (x[1] - l[1][0] * z0) / l[1][1];
                            let z2 = (x[2] - l[2][0] * z0 - l[2][1] * z1) / l[2][2];
                            let o = i * 4 * TILE;
                            blk[o + j] = z0;
                            blk[o + TILE + j] = z1;
                            blk[o + 2 * TILE + j] = z2;
                            blk[o + 3 * TILE + j] = if ss > PIVOT_REL * trace {
                                sc[i] / ss.sqrt()
                            } else {
                                0.0
                            };
                        }
                    }
                    _ => degenerate.push(v),
                }
            }
            (blk, degenerate)
        })
        .collect();
    let mut blocks = Vec::with_capacity(tiles * n * 4 * TILE);
    let mut degenerate = Vec::new();
    for (b, d) in per_tile {
        blocks.extend(b);
        degenerate.extend(d);
    }
    (
        Whitened {
            blocks,
            tiles,
            n,
            nv,
        },
        degenerate,
    )
}

/// The two maps of one labelling: `a_T` (the squared norm of the summed whitened 3-D data
/// times `κ = n/(n_a n_b)`) and the summed whitened normal data `σ` of the members `hot`, for
/// the vertices of `tile`, into `at[..]` and `sig[..]` (offset by the tile's first vertex).
#[inline]
pub(crate) fn tile_maps(
    w: &Whitened,
    tile: usize,
    hot: &[usize],
    kappa: f64,
    at: &mut [f64],
    sig: &mut [f64],
) {
    let mut acc = [0.0f64; 4 * TILE];
    for kb in (0..4 * TILE).step_by(8) {
        let mut a = [0.0f64; 8];
        for &i in hot {
            let b = &w.block(tile, i)[kb..kb + 8];
            for l in 0..8 {
                a[l] += b[l];
            }
        }
        acc[kb..kb + 8].copy_from_slice(&a);
    }
    let first = tile * TILE;
    let m = TILE.min(w.nv - first);
    for j in 0..m {
        let (x, y, z) = (acc[j], acc[TILE + j], acc[2 * TILE + j]);
        at[first + j] = kappa * (x * x + y * y + z * z);
        sig[first + j] = acc[3 * TILE + j];
    }
}

/// `T² = (n − 2) a / (1 − a)` (∞ where the within-group scatter vanishes).
pub(crate) fn from_a(a: f64, df: f64) -> f64 {
    if a < 1.0 {
        df * a / (1.0 - a)
    } else {
        f64::INFINITY
    }
}

/// The signed t of the summed normal data `sig` (`sign` turns the hot group's sum into
/// `s̄_b − s̄_a`).
pub(crate) fn t_of(sig: f64, kappa: f64, df: f64, sign: f64) -> f64 {
    let t2 = from_a(kappa * sig * sig, df);
    if sig == 0.0 {
        0.0
    } else {
        sign * sig.signum() * t2.sqrt()
    }
}
