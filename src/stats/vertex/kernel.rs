//! The two-sample statistics of one labelling and of a chunk of permutations over all of K,
//! with their exceedance counts and null maxima (of the enhanced maps too).

use super::whiten::{from_a, t_of, tile_maps, Whitened};
use crate::stats::tfce::{Tfce, TfceScratch};

/// Relative tolerance of a tie between a permuted and the observed statistic (as PERMANOVA's:
/// the same partition summed in another order differs by rounding only).
pub(crate) const TIE_REL: f64 = 1e-12;

/// What one chunk of permutations returns.
pub(crate) struct ChunkOut {
    pub(crate) count_t: Vec<u32>,
    pub(crate) count_s: Vec<u32>,
    pub(crate) max_t: Vec<f64>,
    pub(crate) max_s: Vec<f64>,
    pub(crate) max_tfce_t: Vec<f64>,
    pub(crate) max_tfce_s: Vec<f64>,
}

/// The two-sample statistics' constants: the whitened data, the label whose members are
/// summed and its sign, κ = n/(n_a n_b), the degrees of freedom n − 2, and TFCE over K.
pub(crate) struct Kernel<'a> {
    pub(crate) w: &'a Whitened,
    pub(crate) hot_label: usize,
    pub(crate) sign: f64,
    pub(crate) kappa: f64,
    pub(crate) df: f64,
    pub(crate) tfce: Option<Tfce>,
    pub(crate) nv: usize,
}

impl Kernel<'_> {
    /// The members carrying the summed label under `labels`.
    pub(crate) fn hot(&self, labels: &[usize]) -> Vec<usize> {
        (0..labels.len())
            .filter(|&i| labels[i] == self.hot_label)
            .collect()
    }

    /// The T² map and the normal t map of `at` and `sig` (one labelling's kernel output).
    pub(crate) fn t_maps(&self, at: &[f64], sig: &[f64], tmap: &mut [f64], smap: &mut [f64]) {
        for v in 0..self.nv {
            tmap[v] = from_a(at[v], self.df).sqrt();
            smap[v] = t_of(sig[v], self.kappa, self.df, self.sign);
        }
    }

    /// The observed labelling's `a_T` (T²'s monotone transform) and normal sums.
    pub(crate) fn observed(&self, labels: &[usize]) -> (Vec<f64>, Vec<f64>) {
        let hot = self.hot(labels);
        let mut at = vec![0.0; self.nv];
        let mut sig = vec![0.0; self.nv];
        for t in 0..self.w.tiles {
            tile_maps(self.w, t, &hot, self.kappa, &mut at, &mut sig);
        }
        (at, sig)
    }

    /// One chunk of permutations (`labels[r]`): per vertex, how many reach the observed
    /// statistics, and per permutation the maxima over K (of the enhanced maps too).
    pub(crate) fn null_chunk(
        &self,
        labels: &[Vec<usize>],
        r: std::ops::Range<usize>,
        obs_at: &[f64],
        obs_as: &[f64],
    ) -> ChunkOut {
        let (nv, c) = (self.nv, r.len());
        let hots: Vec<Vec<usize>> = r.map(|k| self.hot(&labels[k])).collect();
        let mut at = vec![0.0; c * nv];
        let mut sig = vec![0.0; c * nv];
        for t in 0..self.w.tiles {
            for (k, h) in hots.iter().enumerate() {
                tile_maps(
                    self.w,
                    t,
                    h,
                    self.kappa,
                    &mut at[k * nv..(k + 1) * nv],
                    &mut sig[k * nv..(k + 1) * nv],
                );
            }
        }
        let mut out = ChunkOut {
            count_t: vec![0; nv],
            count_s: vec![0; nv],
            max_t: Vec::with_capacity(c),
            max_s: Vec::with_capacity(c),
            max_tfce_t: Vec::with_capacity(c),
            max_tfce_s: Vec::with_capacity(c),
        };
        let mut scratch = TfceScratch::default();
        let mut tmap = vec![0.0; nv];
        let mut smap = vec![0.0; nv];
        for k in 0..c {
            let at = &at[k * nv..(k + 1) * nv];
            let sig = &sig[k * nv..(k + 1) * nv];
            let (mut mt, mut ms) = (0.0f64, 0.0f64);
            for v in 0..nv {
                let a_s = self.kappa * sig[v] * sig[v];
                out.count_t[v] += u32::from(at[v] >= obs_at[v] * (1.0 - TIE_REL));
                out.count_s[v] += u32::from(a_s >= obs_as[v] * (1.0 - TIE_REL));
                mt = mt.max(at[v]);
                ms = ms.max(a_s);
            }
            out.max_t.push(mt);
            out.max_s.push(ms);
            if let Some(tf) = &self.tfce {
                self.t_maps(at, sig, &mut tmap, &mut smap);
                out.max_tfce_t.push(tf.enhance_max(&tmap, &mut scratch));
                out.max_tfce_s.push(tf.enhance_max(&smap, &mut scratch));
            }
        }
        out
    }
}

/// The chunks' outputs summed and concatenated in chunk order: the exceedance counts of T²
/// and of t, and the null maxima of T², t and their enhanced maps.
pub(crate) fn merge_chunks(outs: Vec<ChunkOut>, nv: usize) -> (Vec<u64>, Vec<u64>, [Vec<f64>; 4]) {
    let mut count_t = vec![0u64; nv];
    let mut count_s = vec![0u64; nv];
    let (mut max_t, mut max_s, mut max_tt, mut max_ts) = (vec![], vec![], vec![], vec![]);
    for o in outs {
        for v in 0..nv {
            count_t[v] += u64::from(o.count_t[v]);
            count_s[v] += u64::from(o.count_s[v]);
        }
        max_t.extend(o.max_t);
        max_s.extend(o.max_s);
        max_tt.extend(o.max_tfce_t);
        max_ts.extend(o.max_tfce_s);
    }
    (count_t, count_s, [max_t, max_s, max_tt, max_ts])
}
