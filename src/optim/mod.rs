//! Shared numerics of the optimizing stages (parametrization, registration), a leaf module that
//! depends on no stage: an inlinable `atan2` (`atan`), dual numbers for exact derivatives (`dual`), closed-form symmetric
//! 2 × 2 eigen-solvers (`eigen`), the L-BFGS memory, restart and Armijo backtracking
//! (`lbfgs`), the preconditioned L-BFGS driver on sphere points (`tangent`), vector helpers
//! (`vector`) and the seeded SplitMix64 generator (`rng`).
//!
//! Every routine is deterministic: fixed-order sums, no dependence on the thread count, and the
//! same IEEE operations in the same order wherever a stage's results are pinned bit for bit.

pub(crate) mod atan;
pub use dual::Dual2;
pub use rng::{SplitMix64, GOLDEN_GAMMA};
pub(crate) mod cholesky;
pub(crate) mod dual;
pub(crate) mod eigen;
pub(crate) mod lbfgs;
pub(crate) mod rng;
pub(crate) mod tangent;
pub(crate) mod vector;
