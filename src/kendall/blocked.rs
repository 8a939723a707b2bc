//! Many distances at once: the `k × k` (or `r × c`) matrix of shape distances by a cache-blocked
//! cross-covariance kernel, for collections of hundreds to thousands of clouds.
//!
//! Every cloud is mapped once to its pre-shape, stored coordinate-major (`x`, `y`, `z` rows,
//! padded with zeros to a multiple of [`LANES`]). The 3 × 3 cross-covariance of a pair,
//! `M = Σ_k p_k q_kᵀ`, is accumulated chunk by chunk over the points ([`CHUNK`] points at a
//! time, in point order): within a chunk in [`LANES`] independent lane sums per entry, reduced at
//! the chunk's end in a fixed order and added to the pair's total. A tile of row clouds × column
//! clouds streams each chunk of its clouds once from memory while all its pairs use it (the
//! chunks of a 64 × 64 tile fit in L2), so the kernel is bound by arithmetic, not memory
//! traffic: 9 multiply-adds per point and pair, 1.8 × 10⁵ flops for a pair of 10,242-point
//! clouds, 9 × 10¹⁰ for the 499,500 pairs of 1,000 clouds.
//!
//! **Determinism**: a pair's `M` is computed by exactly the same sequence of floating-point
//! operations whatever the tile it falls in, the tile size, the thread count or the position of
//! the pair in a register block (every pair has its own accumulators; the chunk size and lane
//! count are constants). So the whole matrix, any tile of it computed apart (e.g. by a
//! distributed worker), and a different thread count give bitwise identical numbers.
//!
//! **Accuracy**: from `M`, the optimal orthogonal fit ([`crate::procrustes::orthogonal_fit`])
//! gives `c = ⟨P, Q̂⟩` and `ρ = atan2(√(1 − c²), c)`. `1 − c²` cancels for close pairs: with `c`
//! accurate to ~`1e-14` after 10⁴ terms, `√(1 − c²)` is accurate to ~`1e-14/ρ` relative, fine
//! above [`CLOSE_RHO`]; a pair estimated below it is recomputed by [`super::distance()`]'s exact
//! path (the residual `‖Q̂ − cP‖` point by point, two more passes over the pair), which keeps
//! ~`1e-8` relative accuracy down to `ρ ≈ 1e-9`.

use super::align::fit_mapped;
use super::preshape::{check_len, scan, sum_sq, Affine};
use super::{Group, KendallError, Kind};
use crate::procrustes::orthogonal_fit;
use rayon::prelude::*;

/// Lane sums per cross-covariance entry within a chunk: 8 doubles, one AVX-512 register (two
/// AVX2 registers); the lanes are points `k ≡ l mod 8`.
pub const LANES: usize = 8;

/// Points per chunk: 512 points of a cloud are 12 KB (3 × 512 doubles), so a 64 × 64 tile's
/// chunks (1.5 MB) stay in L2 while its 4,096 pairs use them, and the per-chunk lane reduction
/// (9 × 7 additions) is negligible against the chunk's 9 × 512 multiply-adds.
pub const CHUNK: usize = 512;

/// Clouds per tile side of [`distance_matrix`]'s parallel work units.
pub const TILE: usize = 64;

/// Pairs estimated closer than this (radians) are recomputed by the exact residual path (see
/// the module documentation): `√(1 − c²)` from a `c` with a `1e-14` error is accurate to
/// `1e-14/ρ²` relative, i.e. `1e-10` at `ρ = 1e-2`, while the residual path keeps `1e-8`
/// down to `ρ = 1e-9`.
pub const CLOSE_RHO: f64 = 1e-2;

/// Pre-shapes of a collection of clouds, coordinate-major and padded, with the maps that made
/// them (for the exact path of close pairs).
pub struct PreshapeBank<'a, S: AsRef<[[f64; 3]]>> {
    shapes: &'a [S],
    /// Index of `shapes[0]` in the caller's numbering (for errors).
    first: usize,
    padded: usize,
    /// Per cloud, `3 × padded` values: x row, y row, z row.
    data: Vec<f64>,
    maps: Vec<Affine>,
}

impl<'a, S: AsRef<[[f64; 3]]> + Sync> PreshapeBank<'a, S> {
    /// Validates and maps every cloud (errors name the cloud as `first + i`); all must have `n`
    /// points (the first cloud's count when `n` is `None`).
    pub fn new(shapes: &'a [S], first: usize, n: Option<usize>) -> Result<Self, KendallError> {
        let n = n
            .or_else(|| shapes.first().map(|s| s.as_ref().len()))
            .unwrap_or(0);
        let padded = n.div_ceil(LANES) * LANES;
        let maps: Vec<Affine> = shapes
            .par_iter()
            .enumerate()
            .map(|(i, s)| {
                let x = s.as_ref();
                let sc = scan(x, first + i)?;
                check_len(n, x.len(), first + i)?;
                let size = sum_sq(x, sc.centring()).sqrt();
                sc.check_size(size, x.len(), first + i)?;
                Ok(sc.to_preshape(size))
            })
            .collect::<Result<_, KendallError>>()?;
        let mut data = vec![0.0; shapes.len() * 3 * padded];
        data.par_chunks_mut(3 * padded)
            .zip(shapes.par_iter().zip(maps.par_iter()))
            .for_each(|(out, (s, m))| {
                for (k, p) in s.as_ref().iter().enumerate() {
                    let q = m.apply(p);
                    out[k] = q[0];
                    out[padded + k] = q[1];
                    out[2 * padded + k] = q[2];
                }
            });
        Ok(PreshapeBank {
            shapes,
            first,
            padded,
            data,
            maps,
        })
    }

    /// Number of clouds.
    pub fn len(&self) -> usize {
        self.shapes.len()
    }

    /// Whether the bank is empty.
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }

    fn cloud(&self, i: usize) -> &[f64] {
        &self.data[i * 3 * self.padded..(i + 1) * 3 * self.padded]
    }
}

/// One chunk of pre-shape data: the x, y and z rows of `len` points from offset `at`.
#[derive(Clone, Copy)]
struct Rows<'a> {
    x: &'a [f64],
    y: &'a [f64],
    z: &'a [f64],
}

impl<'a> Rows<'a> {
    fn of(cloud: &'a [f64], stride: usize, at: usize, len: usize) -> Self {
        Rows {
            x: &cloud[at..at + len],
            y: &cloud[stride + at..stride + at + len],
            z: &cloud[2 * stride + at..2 * stride + at + len],
        }
    }

    #[inline(always)]
    fn load(&self, k: usize) -> [[f64; LANES]; 3] {
        let mut a = [[0.0f64; LANES]; 3];
        a[0].copy_from_slice(&self.x[k..k + LANES]);
        a[1].copy_from_slice(&self.y[k..k + LANES]);
        a[2].copy_from_slice(&self.z[k..k + LANES]);
        a
    }
}

/// `acc[3r + c][l] += a[r][l] · b[c][l]`, fused (one rounding per term: `f64::mul_add` is
/// correctly rounded on every machine, a single instruction where FMA exists).
#[inline(always)]
fn accumulate(acc: &mut [[f64; LANES]; 9], a: &[[f64; LANES]; 3], b: &[[f64; LANES]; 3]) {
    for r in 0..3 {
        for c in 0..3 {
            let s = &mut acc[3 * r + c];
            for l in 0..LANES {
                s[l] = a[r][l].mul_add(b[c][l], s[l]);
            }
        }
    }
}

/// Adds the lane sums of a chunk to a pair's total, reduced in a fixed (pairwise) order.
#[inline(always)]
fn reduce(acc: &[[f64; LANES]; 9], m: &mut [f64; 9]) {
    for (e, s) in m.iter_mut().zip(acc) {
        let h = [s[0] + s[4], s[1] + s[5], s[2] + s[6], s[3] + s[7]];
        *e += (h[0] + h[2]) + (h[1] + h[3]);
    }
}

/// Adds one chunk's cross-covariances of `p` with `q1` and `q2` to `m1` and `m2`: the two pairs
/// share the loads of `p`, and each pair's arithmetic is exactly that of [`chunk_cov1`].
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+fma", "x86_64+avx2+fma"))]
fn chunk_cov2<'a>(p: Rows<'a>, q1: Rows<'a>, q2: Rows<'a>, m1: &mut [f64; 9], m2: &mut [f64; 9]) {
    let mut acc1 = [[0.0f64; LANES]; 9];
    let mut acc2 = [[0.0f64; LANES]; 9];
    let mut k = 0;
    while k < p.x.len() {
        let a = p.load(k);
        accumulate(&mut acc1, &a, &q1.load(k));
        accumulate(&mut acc2, &a, &q2.load(k));
        k += LANES;
    }
    reduce(&acc1, m1);
    reduce(&acc2, m2);
}

/// Adds one chunk's cross-covariance of `p` and `q` to `m`.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+fma", "x86_64+avx2+fma"))]
fn chunk_cov1<'a>(p: Rows<'a>, q: Rows<'a>, m: &mut [f64; 9]) {
    let mut acc = [[0.0f64; LANES]; 9];
    let mut k = 0;
    while k < p.x.len() {
        accumulate(&mut acc, &p.load(k), &q.load(k));
        k += LANES;
    }
    reduce(&acc, m);
}

/// The cross-covariances of every pair of a tile: rows `r0..r1` of `rows` against columns
/// `c0..c1` of `cols`, chunk by chunk so each chunk of the tile's clouds is read from memory
/// once. Returns them row-major.
fn tile_cov<S: AsRef<[[f64; 3]]> + Sync>(
    rows: &PreshapeBank<'_, S>,
    cols: &PreshapeBank<'_, S>,
    (r0, r1): (usize, usize),
    (c0, c1): (usize, usize),
) -> Vec<[f64; 9]> {
    let (nr, nc) = (r1 - r0, c1 - c0);
    let mut m = vec![[0.0f64; 9]; nr * nc];
    let stride = rows.padded;
    let mut at = 0;
    while at < stride {
        let len = CHUNK.min(stride - at);
        for i in 0..nr {
            let p = Rows::of(rows.cloud(r0 + i), stride, at, len);
            let row = &mut m[i * nc..(i + 1) * nc];
            let mut pairs = row.chunks_exact_mut(2);
            let mut j = 0;
            for two in &mut pairs {
                let (a, b) = two.split_at_mut(1);
                let q1 = Rows::of(cols.cloud(c0 + j), stride, at, len);
                let q2 = Rows::of(cols.cloud(c0 + j + 1), stride, at, len);
                chunk_cov2(p, q1, q2, &mut a[0], &mut b[0]);
                j += 2;
            }
            if let [last] = pairs.into_remainder() {
                chunk_cov1(p, Rows::of(cols.cloud(c0 + j), stride, at, len), last);
            }
        }
        at += len;
    }
    m
}

/// The distance of one pair from its cross-covariance, or by the exact path when close.
fn pair_distance<S: AsRef<[[f64; 3]]> + Sync>(
    rows: &PreshapeBank<'_, S>,
    i: usize,
    cols: &PreshapeBank<'_, S>,
    j: usize,
    m: &[f64; 9],
    group: Group,
    kind: Kind,
) -> Result<f64, KendallError> {
    let (x, y) = (rows.shapes[i].as_ref(), cols.shapes[j].as_ref());
    if x == y {
        return Ok(0.0);
    }
    // Every pair is evaluated with the cloud of the lower global index as P, so that a pair met
    // as (i, j) in one tile and as (j, i) in another gives the same bits (the products and
    // sums of M are the same either way, but the SVD of Mᵀ need not round like that of M).
    let swap = rows.first + i > cols.first + j;
    let mat = if swap {
        [[m[0], m[3], m[6]], [m[1], m[4], m[7]], [m[2], m[5], m[8]]]
    } else {
        [[m[0], m[1], m[2]], [m[3], m[4], m[5]], [m[6], m[7], m[8]]]
    };
    let fit = orthogonal_fit(&mat, group)?;
    let c = fit.trace.clamp(-1.0, 1.0);
    let rho = (1.0 - c * c).max(0.0).sqrt().atan2(c);
    if rho < CLOSE_RHO {
        let (f, _, _) = if swap {
            fit_mapped(y, cols.maps[j], x, rows.maps[i], group)?
        } else {
            fit_mapped(x, rows.maps[i], y, cols.maps[j], group)?
        };
        return Ok(kind.from_rho(f.rho));
    }
    Ok(kind.from_rho(rho))
}

/// The `r × c` block of distances between the clouds `rows` and `cols` (each `n by 3`, all in
/// correspondence), row-major: entry `[i][j]` is the distance of `rows[i]` and `cols[j]`.
/// `first_row`/`first_col` number the clouds in errors. Bitwise equal to the same entries of
/// [`distance_matrix`] over any collection containing these clouds (see the module
/// documentation); in parallel over 64 × 64 tiles.
pub fn distance_block<S: AsRef<[[f64; 3]]> + Sync>(
    rows: &[S],
    first_row: usize,
    cols: &[S],
    first_col: usize,
    group: Group,
    kind: Kind,
) -> Result<Vec<Vec<f64>>, KendallError> {
    let n = rows
        .first()
        .or(cols.first())
        .map(|s| s.as_ref().len())
        .ok_or(KendallError::NoShapes)?;
    let rb = PreshapeBank::new(rows, first_row, Some(n))?;
    let cb = PreshapeBank::new(cols, first_col, Some(n))?;
    let tiles: Vec<(usize, usize)> = (0..rows.len().div_ceil(TILE))
        .flat_map(|a| (0..cols.len().div_ceil(TILE)).map(move |b| (a, b)))
        .collect();
    let blocks: Vec<Vec<f64>> = tiles
        .par_iter()
        .map(|&(a, b)| {
            let (r0, r1) = (a * TILE, ((a + 1) * TILE).min(rows.len()));
            let (c0, c1) = (b * TILE, ((b + 1) * TILE).min(cols.len()));
            let m = tile_cov(&rb, &cb, (r0, r1), (c0, c1));
            let nc = c1 - c0;
            let mut out = Vec::with_capacity(m.len());
            for (idx, mm) in m.iter().enumerate() {
                out.push(pair_distance(
                    &rb,
                    r0 + idx / nc,
                    &cb,
                    c0 + idx % nc,
                    mm,
                    group,
                    kind,
                )?);
            }
            Ok(out)
        })
        .collect::<Result<_, KendallError>>()?;
    let mut out = vec![vec![0.0; cols.len()]; rows.len()];
    for ((a, b), block) in tiles.iter().zip(blocks) {
        let (r0, c0) = (a * TILE, b * TILE);
        let nc = ((b + 1) * TILE).min(cols.len()) - c0;
        for (idx, d) in block.into_iter().enumerate() {
            out[r0 + idx / nc][c0 + idx % nc] = d;
        }
    }
    Ok(out)
}

/// The symmetric `k × k` matrix of distances between `shapes` (each `n by 3`, in
/// correspondence) by the blocked kernel: the upper triangle's tiles in parallel, mirrored. The
/// diagonal is exactly 0 and `[i][j]` equals `[j][i]` bit for bit. Errors: those of
/// [`super::distance()`], `shape` being the index in `shapes`; [`KendallError::NoShapes`] for an
/// empty slice.
pub fn distance_matrix<S: AsRef<[[f64; 3]]> + Sync>(
    shapes: &[S],
    group: Group,
    kind: Kind,
) -> Result<Vec<Vec<f64>>, KendallError> {
    let k = shapes.len();
    if k == 0 {
        return Err(KendallError::NoShapes);
    }
    let bank = PreshapeBank::new(shapes, 0, None)?;
    let nt = k.div_ceil(TILE);
    let tiles: Vec<(usize, usize)> = (0..nt).flat_map(|a| (a..nt).map(move |b| (a, b))).collect();
    let blocks: Vec<Vec<(usize, usize, f64)>> = tiles
        .par_iter()
        .map(|&(a, b)| {
            let (r0, r1) = (a * TILE, ((a + 1) * TILE).min(k));
            let (c0, c1) = (b * TILE, ((b + 1) * TILE).min(k));
            let m = tile_cov(&bank, &bank, (r0, r1), (c0, c1));
            let nc = c1 - c0;
            let mut out = Vec::new();
            for (idx, mm) in m.iter().enumerate() {
                let (i, j) = (r0 + idx / nc, c0 + idx % nc);
                if j > i {
                    out.push((i, j, pair_distance(&bank, i, &bank, j, mm, group, kind)?));
                }
            }
            Ok(out)
        })
        .collect::<Result<_, KendallError>>()?;
    let mut out = vec![vec![0.0; k]; k];
    for block in blocks {
        for (i, j, d) in block {
            out[i][j] = d;
            out[j][i] = d;
        }
    }
    Ok(out)
}
