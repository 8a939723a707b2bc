//! SplitMix64: the crate's one seeded pseudo-random generator (seeded rotations of the
//! parametrizer, test and benchmark data).
//!
//! **Formula.** State `s ← s + 0x9E37_79B9_7F4A_7C15` (the golden-ratio increment, mod 2⁶⁴),
//! output `z = mix(s)` with `z ← (z ⊕ z≫30)·0xBF58_476D_1CE4_E5B9`,
//! `z ← (z ⊕ z≫27)·0x94D0_49BB_1331_11EB`, `z ⊕ z≫31`. Reference: G. L. Steele, D. Lea &
//! C. H. Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014 (the mixer is
//! Stafford's variant 13).
//!
//! **Why.** Tiny, seedable, no dependency, and the same stream on every machine and build, so
//! seeded results (and the tests that pin them) are reproducible. Not for cryptography. Uniform
//! floats take the top 53 bits, `(z ≫ 11) / 2⁵³`, exactly representable.

/// The golden-ratio increment of the SplitMix64 state.
pub const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64 generator (see the module documentation); the state is the public field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// A generator whose first output mixes `seed + GOLDEN_GAMMA`.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    /// Next 64 random bits.
    #[inline]
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(GOLDEN_GAMMA);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1) with 53 random bits.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [−1, 1): `2 u − 1` with `u` = [`Self::uniform`].
    #[inline]
    pub(crate) fn symmetric(&mut self) -> f64 {
        self.uniform() * 2.0 - 1.0
    }

    /// Uniform in [lo, hi): `lo + (hi − lo) u`.
    #[inline]
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Standard normal by Box–Muller, `√(−2 ln(1 − u)) cos(2π v)` (two uniforms per draw).
    pub fn normal(&mut self) -> f64 {
        let u = 1.0 - self.uniform();
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_stream() {
        // The published first outputs of SplitMix64 seeded with 0 (as in the reference
        // implementation splitmix64.c).
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        let mut r = SplitMix64::new(7);
        for _ in 0..1000 {
            let (u, s) = (r.uniform(), r.symmetric());
            assert!((0.0..1.0).contains(&u) && (-1.0..1.0).contains(&s));
        }
    }
}
