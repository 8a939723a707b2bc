//! Many distances at once: the `k × k` (or `r × c`) matrix of shape distances by a cache-blocked
//! cross-covariance kernel, for collections of hundreds to thousands of clouds.
//!
//! **Layout.** Every cloud is mapped once to its pre-shape. Clouds are stored in groups of
//! [`GROUP`] = 8: for every point `k`, the 24 values `x, y, z` of the group's 8 clouds are
//! contiguous (three 64-byte cache lines). Seen as a matrix, a group is 24 rows (cloud,
//! coordinate) by `n` columns (points), and the cross-covariances of all 64 pairs of a row group
//! and a column group are one 24 × 24 block `C = A Bᵀ`: `M_ij[r][c] = C[3a + r][3b + c]` for
//! clouds `i = 8g + a`, `j = 8h + b`. All pairwise `M` are then the symmetric product of a
//! `3k × n` matrix with its transpose, computed as a matrix product is (Goto & van de Geijn,
//! "Anatomy of high-performance matrix multiplication", ACM TOMS 34(3), 2008, §4–6): points in
//! chunks of [`CHUNK`], a panel of 8 columns of `B` (one cache line per point, 16 KB) stays in
//! L1 while the row groups of a tile stream past it from L2, and a register micro-kernel of
//! 24 × 8 entries (24 AVX-512 accumulators, 3 loads and 8 broadcasts per point and 24 fused
//! multiply-adds) does the arithmetic. Written here rather than calling a BLAS because of the
//! determinism contract below, which a BLAS does not make (its summation order depends on its
//! blocking, the matrix sizes and the machine).
//!
//! **Cost.** 9 multiply-adds per point and pair: 1.8 × 10⁵ flops for a pair of 10,242-point
//! clouds, 9.2 × 10¹⁰ for the 499,500 pairs of 1,000 clouds (plus the lower half of the 24 × 24
//! blocks on the diagonal). Per point the micro-kernel performs 24 FMAs against 11 loads, so it is
//! bound by the FMA ports (2 per cycle, 32 flops per cycle per core with AVX-512), not by memory:
//! a 64-cloud tile reads its `2 × 64 × n × 24` bytes once per 64² pairs, 24 flops per byte.
//! Measured figures are in `docs/distributed.md`.
//!
//! **Determinism**: every entry of every pair's `M` is one sequential chain of fused
//! multiply-adds over the points in order, `m ← fma(p_k[r], q_k[c], m)` for `k = 0..n` from
//! `m = 0` (the chunks continue the chain; `f64::mul_add` and the FMA instructions are
//! correctly rounded, so every code path, AVX-512, AVX2 or scalar, gives the same bits). A pair's
//! `M` is thus the same whatever the tile it falls in, the tile size, the thread count, the
//! instruction set or the machine: the whole matrix, any block of it computed apart (e.g. by a
//! distributed worker), and a different thread count give bitwise identical numbers. Entry
//! `M_ji[c][r]` is the chain of the same products in the same order as `M_ij[r][c]`, so
//! `M_ji = M_ijᵀ` exactly.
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

/// Clouds per group: 8 clouds × 3 coordinates are the 24 rows of a micro-kernel, three AVX-512
/// registers of 8 doubles.
pub(crate) const GROUP: usize = 8;

/// Rows of a group (cloud, coordinate), the values stored per point.
const ROWS: usize = 3 * GROUP;

/// Entries of a 24 × 24 block of cross-covariances (column-major: `[col * ROWS + row]`).
const BLOCK: usize = ROWS * ROWS;

/// Points per chunk: a panel of 8 columns is one 64-byte line per point, 256 points are 16 KB
/// and stay in a 48 KB L1 data cache beside the streaming rows; the 8 row groups of a tile are
/// 8 × 256 × 192 B = 384 KB, resident in L2 (2 MB per core) while every column panel passes.
/// The chunk size does not change any result (the chains continue across chunks).
pub(crate) const CHUNK: usize = 128;

/// Clouds per tile side of [`distance_matrix`]'s and [`distance_block`]'s parallel work units
/// (a multiple of [`GROUP`]): 4,096 pairs per task keep the per-task overhead negligible, and a
/// 1,000-cloud matrix still has 136 tasks to share among threads.
pub(crate) const TILE: usize = 64;

/// Pairs estimated closer than this (radians) are recomputed by the exact residual path (see
/// the module documentation): `√(1 − c²)` from a `c` with a `1e-14` error is accurate to
/// `1e-14/ρ²` relative, i.e. `1e-10` at `ρ = 1e-2`, while the residual path keeps `1e-8`
/// down to `ρ = 1e-9`.
pub(crate) const CLOSE_RHO: f64 = 1e-2;

/// One cache line of the bank: the storage is 64-byte aligned so that every point's 24 values
/// are exactly three lines and a column panel touches one line per point.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct Line([f64; 8]);

/// Pre-shapes of a collection of clouds, in groups of [`GROUP`] interleaved per point (see the
/// module documentation), with the maps that made them (for the exact path of close pairs).
pub(crate) struct PreshapeBank<'a, S: AsRef<[[f64; 3]]>> {
    shapes: &'a [S],
    /// Index of `shapes[0]` in the caller's numbering (for errors).
    first: usize,
    /// Points per cloud.
    n: usize,
    /// `⌈len / 8⌉ × n × 3` lines (the last group padded with zero clouds): group g, point k, values `[x_a, y_a, z_a]` for a = 0..8.
    data: Vec<Line>,
    maps: Vec<Affine>,
}

impl<'a, S: AsRef<[[f64; 3]]> + Sync> PreshapeBank<'a, S> {
    /// Validates and maps every cloud (errors name the cloud as `first + i`); all must have `n`
    /// points (the first cloud's count when `n` is `None`).
    pub(crate) fn new(
        shapes: &'a [S],
        first: usize,
        n: Option<usize>,
    ) -> Result<Self, KendallError> {
        Self::mapped(shapes, first, n, true)
    }

    /// As [`PreshapeBank::new`], but each array is only scaled to unit Frobenius norm, not
    /// centred: for fields that are not point clouds (such as square-root normal fields, whose
    /// mean is part of the shape), so that the bank's distances are those of the unit-norm
    /// fields themselves.
    pub(crate) fn unit_norm(
        shapes: &'a [S],
        first: usize,
        n: Option<usize>,
    ) -> Result<Self, KendallError> {
        Self::mapped(shapes, first, n, false)
    }

    fn mapped(
        shapes: &'a [S],
        first: usize,
        n: Option<usize>,
        centre: bool,
    ) -> Result<Self, KendallError> {
        let n = n
            .or_else(|| shapes.first().map(|s| s.as_ref().len()))
            .unwrap_or(0);
        let maps: Vec<Affine> = shapes
            .par_iter()
            .enumerate()
            .map(|(i, s)| {
                let x = s.as_ref();
                let sc = scan(x, first + i)?;
                check_len(n, x.len(), first + i)?;
                let to = if centre {
                    sc.centring()
                } else {
                    Affine {
                        a: sc.scale,
                        b: [0.0; 3],
                    }
                };
                let size = sum_sq(x, to).sqrt();
                sc.check_size(size, x.len(), first + i)?;
                Ok(to.divided(size))
            })
            .collect::<Result<_, KendallError>>()?;
        let groups = shapes.len().div_ceil(GROUP);
        let mut data = vec![Line([0.0; 8]); groups * n * 3];
        data.par_chunks_mut((n * 3).max(1))
            .enumerate()
            .for_each(|(g, lines)| {
                let vals = lines_as_mut(lines);
                for a in 0..GROUP.min(shapes.len() - g * GROUP) {
                    let (s, m) = (shapes[g * GROUP + a].as_ref(), &maps[g * GROUP + a]);
                    for (k, p) in s.iter().enumerate() {
                        for (r, x) in m.apply(p).into_iter().enumerate() {
                            let (v, i) = ((3 * a + r) / 8, (3 * a + r) % 8);
                            vals[(v * n + k) * 8 + i] = x;
                        }
                    }
                }
            });
        Ok(PreshapeBank {
            shapes,
            first,
            n,
            data,
            maps,
        })
    }

    /// Number of clouds.
    pub(crate) fn len(&self) -> usize {
        self.shapes.len()
    }

    /// The values of group `g` for points `at..at + len`: its three panels of 8 rows, each
    /// `len × 8`, point-major.
    fn rows(&self, g: usize, at: usize, len: usize) -> [&[f64]; 3] {
        let vals = lines_as(&self.data);
        [0, 1, 2].map(|v| {
            let base = ((3 * g + v) * self.n + at) * 8;
            &vals[base..base + len * 8]
        })
    }
}

fn lines_as(lines: &[Line]) -> &[f64] {
    // SAFETY: `Line` is `repr(C)` over `[f64; 8]` with no padding (64 bytes, align 64), so a
    // slice of lines is a contiguous slice of 8 × len doubles.
    unsafe { std::slice::from_raw_parts(lines.as_ptr().cast::<f64>(), lines.len() * 8) }
}

fn lines_as_mut(lines: &mut [Line]) -> &mut [f64] {
    // SAFETY: as in `lines_as`; the borrow is exclusive.
    unsafe { std::slice::from_raw_parts_mut(lines.as_mut_ptr().cast::<f64>(), lines.len() * 8) }
}

/// A panel micro-kernel: continues the chains of the 24 × 8 block `c[u * 24 + row]` (columns
/// `u = 0..8` of a 24 × 24 block, each 24 rows) over `len` points, `c[u][8v + i] ←
/// fma(a[v][8k + i], b[8k + u], c[u][8v + i])` in point order: `a` is a row group's three
/// panels and `b` one column panel, each `len × 8`, point-major.
pub(crate) type Panel = fn(a: [&[f64]; 3], b: &[f64], len: usize, c: &mut [f64]);

/// The fastest panel kernel this processor runs; all of them give the same bits.
pub(crate) fn panel_kernel() -> Panel {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return simd::panel_avx512;
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return simd::panel_avx2;
        }
    }
    panel_scalar
}

/// Checks the slice lengths every panel kernel relies on: the panels hold `len` points of 8
/// values and `c` at least 8 columns of 24.
#[inline(always)]
fn check_panel(a: [&[f64]; 3], b: &[f64], len: usize, c: &[f64]) {
    assert!(a.iter().all(|x| x.len() >= 8 * len) && b.len() >= 8 * len && c.len() >= 8 * ROWS);
}

/// The portable panel kernel (and the definition of the others' arithmetic).
pub(crate) fn panel_scalar(a: [&[f64]; 3], b: &[f64], len: usize, c: &mut [f64]) {
    check_panel(a, b, len, c);
    for u in 0..8 {
        for row in 0..ROWS {
            let (v, i) = (row / 8, row % 8);
            let mut s = c[u * ROWS + row];
            for k in 0..len {
                s = a[v][8 * k + i].mul_add(b[8 * k + u], s);
            }
            c[u * ROWS + row] = s;
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod simd {
    //! The x86-64 panel kernels. Each entry's chain is the scalar kernel's: one FMA per point in
    //! point order, only several entries at once.
    use super::{check_panel, ROWS};
    use std::arch::x86_64::*;

    /// 24 × 8 with AVX-512: one 8-row vector of each of `a`'s panels per point, each of the 8
    /// columns of `b` broadcast, 24 accumulators (of 32 registers).
    pub(super) fn panel_avx512(a: [&[f64]; 3], b: &[f64], len: usize, c: &mut [f64]) {
        check_panel(a, b, len, c);
        // SAFETY: selected only where AVX-512F is detected; the lengths are checked above and
        // every access below is within them (8 values per point 0..len of each panel, 8
        // columns of 24 of `c`).
        unsafe { avx512(a.map(|x| x.as_ptr()), b.as_ptr(), len, c.as_mut_ptr()) }
    }

    #[target_feature(enable = "avx512f")]
    unsafe fn avx512(a: [*const f64; 3], b: *const f64, len: usize, c: *mut f64) {
        unsafe {
            let mut acc = [[_mm512_setzero_pd(); 3]; 8];
            for (u, col) in acc.iter_mut().enumerate() {
                for (v, x) in col.iter_mut().enumerate() {
                    *x = _mm512_loadu_pd(c.add(u * ROWS + 8 * v));
                }
            }
            for k in 0..len {
                let x = a.map(|p| _mm512_loadu_pd(p.add(8 * k)));
                let pb = b.add(8 * k);
                for (u, col) in acc.iter_mut().enumerate() {
                    let s = _mm512_set1_pd(*pb.add(u));
                    for (v, y) in col.iter_mut().enumerate() {
                        *y = _mm512_fmadd_pd(x[v], s, *y);
                    }
                }
            }
            for (u, col) in acc.iter().enumerate() {
                for (v, x) in col.iter().enumerate() {
                    _mm512_storeu_pd(c.add(u * ROWS + 8 * v), *x);
                }
            }
        }
    }

    /// 24 × 8 with AVX2 + FMA, as four 12 × 4 micro-tiles: 12 accumulators, three 4-row
    /// vectors and one broadcast (16 registers).
    pub(super) fn panel_avx2(a: [&[f64]; 3], b: &[f64], len: usize, c: &mut [f64]) {
        check_panel(a, b, len, c);
        // SAFETY: selected only where AVX2 and FMA are detected; lengths as in `panel_avx512`.
        // Rows 12h..12h + 12 are the 4-value quarters 3h..3h + 3 of the panels' 8-value rows.
        unsafe {
            for h in 0..2 {
                let quarters = [0, 1, 2].map(|j| {
                    let q = 3 * h + j;
                    a[q / 2].as_ptr().add(4 * (q % 2))
                });
                for t in 0..2 {
                    avx2(
                        quarters,
                        b.as_ptr().add(4 * t),
                        len,
                        c.as_mut_ptr().add(4 * t * ROWS + 12 * h),
                    );
                }
            }
        }
    }

    #[target_feature(enable = "avx2,fma")]
    unsafe fn avx2(a: [*const f64; 3], b: *const f64, len: usize, c: *mut f64) {
        unsafe {
            let mut acc = [[_mm256_setzero_pd(); 3]; 4];
            for (u, col) in acc.iter_mut().enumerate() {
                for (v, x) in col.iter_mut().enumerate() {
                    *x = _mm256_loadu_pd(c.add(u * ROWS + 4 * v));
                }
            }
            for k in 0..len {
                let x = a.map(|p| _mm256_loadu_pd(p.add(8 * k)));
                let pb = b.add(8 * k);
                for (u, col) in acc.iter_mut().enumerate() {
                    let s = _mm256_broadcast_sd(&*pb.add(u));
                    for (v, y) in col.iter_mut().enumerate() {
                        *y = _mm256_fmadd_pd(x[v], s, *y);
                    }
                }
            }
            for (u, col) in acc.iter().enumerate() {
                for (v, x) in col.iter().enumerate() {
                    _mm256_storeu_pd(c.add(u * ROWS + 4 * v), *x);
                }
            }
        }
    }
}

/// The 24 × 24 cross-covariance blocks of a tile: row groups `g0..g1` of `rows` against column
/// groups `h0..h1` of `cols`, row-major over (row group, column group). With `upper`, blocks
/// whose row group is after their column group are skipped (left zero): `rows` and `cols` are
/// then the same bank and only pairs `i < j` are wanted.
fn tile_cov<S: AsRef<[[f64; 3]]> + Sync>(
    rows: &PreshapeBank<'_, S>,
    cols: &PreshapeBank<'_, S>,
    (g0, g1): (usize, usize),
    (h0, h1): (usize, usize),
    upper: bool,
) -> Vec<[f64; BLOCK]> {
    let panel = panel_kernel();
    let nh = h1 - h0;
    let mut blocks = vec![[0.0f64; BLOCK]; (g1 - g0) * nh];
    let n = rows.n;
    let mut at = 0;
    while at < n {
        let len = CHUNK.min(n - at);
        for g in g0..g1 {
            let a = rows.rows(g, at, len);
            for h in h0.max(if upper { g } else { 0 })..h1 {
                let b = cols.rows(h, at, len);
                let c = &mut blocks[(g - g0) * nh + (h - h0)];
                for t in 0..3 {
                    panel(a, b[t], len, &mut c[8 * t * ROWS..]);
                }
            }
        }
        at += len;
    }
    blocks
}

/// Pair `(a, b)`'s cross-covariance `M[r][c] = Σ_k p_k[r] q_k[c]` from its 24 × 24 block.
#[inline]
fn pair_cov(block: &[f64; BLOCK], a: usize, b: usize) -> [f64; 9] {
    let mut m = [0.0; 9];
    for r in 0..3 {
        for c in 0..3 {
            m[3 * r + c] = block[(3 * b + c) * ROWS + 3 * a + r];
        }
    }
    m
}

/// Tiles of `TILE` clouds of a bank of `len` clouds, as group ranges.
fn tile_groups(len: usize) -> Vec<(usize, usize)> {
    let per = TILE / GROUP;
    let groups = len.div_ceil(GROUP);
    (0..groups.div_ceil(per))
        .map(|t| (t * per, ((t + 1) * per).min(groups)))
        .collect()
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
        return Ok(kind.of_rho(f.rho));
    }
    Ok(kind.of_rho(rho))
}

/// The `r × c` block of distances between the clouds `rows` and `cols` (each `n by 3`, all in
/// correspondence), row-major: entry `[i][j]` is the distance of `rows[i]` and `cols[j]`.
/// `first_row`/`first_col` number the clouds in errors. Bitwise equal to the same entries of
/// `distance_matrix` over any collection containing these clouds (see the module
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
    let (rt, ct) = (tile_groups(rows.len()), tile_groups(cols.len()));
    let tiles: Vec<((usize, usize), (usize, usize))> = rt
        .iter()
        .flat_map(|&r| ct.iter().map(move |&c| (r, c)))
        .collect();
    let blocks: Vec<Vec<(usize, usize, f64)>> = tiles
        .par_iter()
        .map(|&((g0, g1), (h0, h1))| {
            let m = tile_cov(&rb, &cb, (g0, g1), (h0, h1), false);
            let mut out = Vec::with_capacity(m.len() * GROUP * GROUP);
            for g in g0..g1 {
                for h in h0..h1 {
                    let block = &m[(g - g0) * (h1 - h0) + (h - h0)];
                    for a in 0..GROUP.min(rows.len() - g * GROUP) {
                        for b in 0..GROUP.min(cols.len() - h * GROUP) {
                            let (i, j) = (g * GROUP + a, h * GROUP + b);
                            let mm = pair_cov(block, a, b);
                            out.push((i, j, pair_distance(&rb, i, &cb, j, &mm, group, kind)?));
                        }
                    }
                }
            }
            Ok(out)
        })
        .collect::<Result<_, KendallError>>()?;
    let mut out = vec![vec![0.0; cols.len()]; rows.len()];
    for block in blocks {
        for (i, j, d) in block {
            out[i][j] = d;
        }
    }
    Ok(out)
}

/// The symmetric `k × k` matrix of distances between `shapes` (each `n by 3`, in
/// correspondence) by the blocked kernel: the upper triangle's tiles in parallel, mirrored. The
/// diagonal is exactly 0 and `[i][j]` equals `[j][i]` bit for bit. Errors: those of
/// [`super::distance()`], `shape` being the index in `shapes`; [`KendallError::NoShapes`] for an
/// empty slice.
pub(crate) fn distance_matrix<S: AsRef<[[f64; 3]]> + Sync>(
    shapes: &[S],
    group: Group,
    kind: Kind,
) -> Result<Vec<Vec<f64>>, KendallError> {
    if shapes.is_empty() {
        return Err(KendallError::NoShapes);
    }
    bank_matrix(&PreshapeBank::new(shapes, 0, None)?, group, kind)
}

/// The symmetric matrix of distances between unit-norm fields (`n by 3` arrays that are scaled
/// to unit Frobenius norm but not centred, `PreshapeBank::unit_norm`) by the same kernel,
/// with the same determinism: with `kind` [`Kind::Partial`], entry `[i][j]` is
/// `min_R ‖x̂_i − R x̂_j‖` (`x̂ = x/‖x‖`), the distance of square-root normal fields.
pub(crate) fn unit_norm_distance_matrix<S: AsRef<[[f64; 3]]> + Sync>(
    fields: &[S],
    group: Group,
    kind: Kind,
) -> Result<Vec<Vec<f64>>, KendallError> {
    if fields.is_empty() {
        return Err(KendallError::NoShapes);
    }
    bank_matrix(&PreshapeBank::unit_norm(fields, 0, None)?, group, kind)
}

fn bank_matrix<S: AsRef<[[f64; 3]]> + Sync>(
    bank: &PreshapeBank<'_, S>,
    group: Group,
    kind: Kind,
) -> Result<Vec<Vec<f64>>, KendallError> {
    let k = bank.len();
    let ts = tile_groups(k);
    let tiles: Vec<((usize, usize), (usize, usize))> = (0..ts.len())
        .flat_map(|a| (a..ts.len()).map(move |b| (a, b)))
        .map(|(a, b)| (ts[a], ts[b]))
        .collect();
    let blocks: Vec<Vec<(usize, usize, f64)>> = tiles
        .par_iter()
        .map(|&((g0, g1), (h0, h1))| {
            let m = tile_cov(bank, bank, (g0, g1), (h0, h1), true);
            let mut out = Vec::new();
            for g in g0..g1 {
                for h in h0.max(g)..h1 {
                    let block = &m[(g - g0) * (h1 - h0) + (h - h0)];
                    for a in 0..GROUP.min(k - g * GROUP) {
                        for b in 0..GROUP.min(k - h * GROUP) {
                            let (i, j) = (g * GROUP + a, h * GROUP + b);
                            if j > i {
                                let mm = pair_cov(block, a, b);
                                out.push((
                                    i,
                                    j,
                                    pair_distance(bank, i, bank, j, &mm, group, kind)?,
                                ));
                            }
                        }
                    }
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

#[cfg(test)]
mod tests {
    use super::*;

    use crate::optim::rng::SplitMix64;

    fn clouds(k: usize, n: usize, seed: u64) -> Vec<Vec<[f64; 3]>> {
        let mut rng = SplitMix64::new(seed);
        let base: Vec<[f64; 3]> = (0..n)
            .map(|_| [rng.symmetric(), rng.symmetric(), rng.symmetric()])
            .collect();
        (0..k)
            .map(|_| {
                base.iter()
                    .map(|p| p.map(|x| x + 0.3 * rng.symmetric()))
                    .collect()
            })
            .collect()
    }

    #[test]
    fn every_panel_kernel_gives_the_scalar_bits() {
        let mut rng = SplitMix64::new(1);
        // 37 points: not a multiple of any vector width, and two calls continue one chain.
        let len = 37;
        let a: Vec<Vec<f64>> = (0..3)
            .map(|_| (0..8 * len).map(|_| rng.symmetric()).collect())
            .collect();
        let b: Vec<Vec<f64>> = (0..3)
            .map(|_| (0..8 * len).map(|_| rng.symmetric()).collect())
            .collect();
        let start: Vec<f64> = (0..BLOCK).map(|_| rng.symmetric()).collect();
        let run = |panel: Panel| {
            let mut c = start.clone();
            for t in 0..3 {
                let head = [0, 1, 2].map(|v| &a[v][..8 * 20]);
                let tail = [0, 1, 2].map(|v| &a[v][8 * 20..]);
                panel(head, &b[t][..8 * 20], 20, &mut c[8 * t * ROWS..]);
                panel(tail, &b[t][8 * 20..], len - 20, &mut c[8 * t * ROWS..]);
            }
            c
        };
        let reference = run(panel_scalar);
        // The definition, entry by entry: one FMA chain per entry in point order.
        for col in 0..ROWS {
            for row in 0..ROWS {
                let mut s = start[col * ROWS + row];
                for k in 0..len {
                    s = a[row / 8][8 * k + row % 8].mul_add(b[col / 8][8 * k + col % 8], s);
                }
                assert_eq!(s.to_bits(), reference[col * ROWS + row].to_bits());
            }
        }
        let same = |c: &[f64]| {
            c.iter()
                .zip(&reference)
                .all(|(x, y)| x.to_bits() == y.to_bits())
        };
        assert!(same(&run(panel_kernel())));
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                assert!(same(&run(simd::panel_avx2)));
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                assert!(same(&run(simd::panel_avx512)));
            }
        }
    }

    #[test]
    fn blocks_equal_the_matrix_bitwise_and_match_single_distances() {
        // 75 clouds: a partial last group and a partial second tile.
        let cs = clouds(75, 301, 2);
        for (group, kind) in [(Group::O3, Kind::Riemannian), (Group::SO3, Kind::Full)] {
            let full = distance_matrix(&cs, group, kind).unwrap();
            for (r0, r1, c0, c1) in [(0, 75, 0, 75), (5, 42, 30, 75), (70, 75, 0, 9)] {
                let b = distance_block(&cs[r0..r1], r0, &cs[c0..c1], c0, group, kind).unwrap();
                for i in r0..r1 {
                    for j in c0..c1 {
                        assert_eq!(
                            b[i - r0][j - c0].to_bits(),
                            full[i][j].to_bits(),
                            "({i}, {j})"
                        );
                    }
                }
            }
            for i in 0..75 {
                assert_eq!(full[i][i], 0.0);
                for j in 0..75 {
                    assert_eq!(full[i][j].to_bits(), full[j][i].to_bits());
                    let d = super::super::distance(&cs[i], &cs[j], group, kind).unwrap();
                    // Different summation orders of the same M: a few ulps of the distance.
                    assert!(
                        (d - full[i][j]).abs() <= 1e-14,
                        "({i}, {j}): {d} vs {}",
                        full[i][j]
                    );
                }
            }
        }
    }

    #[test]
    fn thread_count_does_not_change_a_bit() {
        let cs = clouds(70, 260, 3);
        let with = |t: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
                .install(|| distance_matrix(&cs, Group::O3, Kind::Riemannian).unwrap())
        };
        let (one, three) = (with(1), with(3));
        assert!(one
            .iter()
            .flatten()
            .zip(three.iter().flatten())
            .all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}
