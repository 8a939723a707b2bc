//! Group statistics on a distance matrix: what a study of two or more groups of shapes answers
//! (do the groups differ, how sure are we, who is far from its group). Everything here takes
//! plain data, an `n by n` distance matrix (any metric: Kendall's ρ today) and a group label
//! per member, so that the statistics do not depend on how the distances were computed.
//!
//! - `permanova`: Anderson's permutation test of the group difference
//!   (pseudo-F and a p-value from seeded label permutations), and the same test of each
//!   principal mode's scores ([`mode_separation`]);
//! - `nearest`: leave-one-out 1-nearest-neighbour classification by the
//!   distances;
//! - `vertex`: where two groups differ, per vertex of K (Hotelling's T² of the
//!   3-D displacement, t of the normal displacement) with max-statistic family-wise p-values,
//!   `fdr` q-values and `tfce` threshold-free cluster enhancement;
//! - `glm`: the linear model of every vertex (or mode) on a `design` of
//!   covariates, with Freedman–Lane permutations; `adonis`: PERMANOVA of every
//!   term of the design (sequential or marginal sums of squares, as vegan's `adonis2`);
//! - `quality`: compactness, generalization and specificity of the shape model;
//! - `robust`: medians, the median absolute deviation and the outlier rule of a
//!   group (members far from their group's mean).
//!
//! Bad input (a matrix that is not square, symmetric, finite and non-negative with a zero
//! diagonal; labels of another length; fewer than two groups) is a [`StatsError`] naming the
//! offending indices; nothing here panics on it.

pub(crate) mod adonis;
pub(crate) mod design;
pub(crate) mod fdr;
pub(crate) mod glm;
pub(crate) mod nearest;
pub(crate) mod permanova;
pub(crate) mod quality;
pub(crate) mod robust;
pub(crate) mod tfce;
pub(crate) mod vertex;

pub use adonis::{adonis, Adonis, AdonisTerm, SumsOfSquares};
pub use design::{Design, Term};
pub use glm::{linear_model, LinearModel, LinearModelOptions};
pub use nearest::{leave_one_out_1nn, NearestNeighbour};
pub(crate) use permanova::permanova_with;
pub use permanova::{
    mode_separation, permanova, ModeSeparation, Permanova, PermanovaOptions, Permutations,
};
pub use quality::{model_quality, ModelQuality, QualityOptions};
pub(crate) use robust::median;
pub use robust::{outliers, Outlier};
pub use tfce::{tfce, TfceOptions};
pub(crate) use vertex::tests_of;
pub use vertex::{
    two_sample_tests, vertex_tests, Surface, VertexMap, VertexTestOptions, VertexTests,
};

pub use fdr::bh_qvalues;
use thiserror::Error;

/// Every index of `faces` names one of `vertices` vertices. Error: [`StatsError::Face`] with the
/// first face that does not.
pub(crate) fn check_faces(faces: &[[u32; 3]], vertices: usize) -> Result<(), StatsError> {
    for (face, f) in faces.iter().enumerate() {
        if let Some(&index) = f.iter().find(|&&i| i as usize >= vertices) {
            return Err(StatsError::Face {
                face,
                index,
                vertices,
            });
        }
    }
    Ok(())
}

/// Errors of the group statistics.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum StatsError {
    /// The matrix is not square: row `row` has `len` entries, `n` expected.
    #[error("the distance matrix is not square: row {row} has {len} entries, {n} expected")]
    NotSquare {
        /// The offending row.
        row: usize,
        /// Its length.
        len: usize,
        /// The number of rows.
        n: usize,
    },
    /// Entry `(i, j)` is not a distance (negative, not finite, a non-zero diagonal, or not equal
    /// to `(j, i)`).
    #[error("distance ({i}, {j}) = {value} is not a distance: {why}")]
    NotADistance {
        /// Row.
        i: usize,
        /// Column.
        j: usize,
        /// The entry.
        value: f64,
        /// What is wrong with it.
        why: &'static str,
    },
    /// `labels` has `len` entries for `n` members.
    #[error("{len} group labels for {n} members")]
    LabelCount {
        /// Labels given.
        len: usize,
        /// Members.
        n: usize,
    },
    /// Fewer than two groups, or no member left beyond one per group: the statistic is not
    /// defined.
    #[error("{groups} group(s) of {n} members: the test needs at least 2 groups and more members than groups")]
    TooFewGroups {
        /// Groups present.
        groups: usize,
        /// Members.
        n: usize,
    },
    /// Member `member`'s cloud has `len` points, `expected` (the mean's) expected.
    #[error("member {member} has {len} points, the mean has {expected}")]
    CloudSize {
        /// The member.
        member: usize,
        /// Its points.
        len: usize,
        /// The mean's points.
        expected: usize,
    },
    /// `len` per-vertex values were given for a mesh of `vertices` vertices.
    #[error("{len} values for a mesh of {vertices} vertices")]
    ValueCount {
        /// The number of values given.
        len: usize,
        /// The number of vertices of the mesh.
        vertices: usize,
    },
    /// Face `face` has the vertex index `index`, beyond the `vertices` vertices.
    #[error("face {face} has vertex {index}, but the mesh has {vertices} vertices")]
    Face {
        /// The face.
        face: usize,
        /// The offending index.
        index: u32,
        /// Vertices of the mesh.
        vertices: usize,
    },
    /// A term of a linear model lies in the span of the intercept and the other terms.
    #[error("the term {term} is collinear with the intercept and the other terms (it cannot be tested apart from them)")]
    Collinear {
        /// The term.
        term: String,
    },
    /// A covariate value is missing or not a number.
    #[error("covariate {column} of member {member}: {why}")]
    Covariate {
        /// The member.
        member: usize,
        /// The column.
        column: String,
        /// What is wrong.
        why: String,
    },
    /// An option is out of its range.
    #[error(transparent)]
    Option(#[from] crate::options::OptionError),
    /// The alignment of the members onto their mean failed.
    #[error(transparent)]
    Kendall(#[from] crate::kendall::KendallError),
    /// Scores of member `member` have `len` entries, `modes` expected.
    #[error("the scores of member {member} have {len} entries, {modes} expected")]
    ScoreCount {
        /// The member.
        member: usize,
        /// Its entries.
        len: usize,
        /// Modes of the first member.
        modes: usize,
    },
    /// The local frame of member `member` at vertex `vertex` could not be fitted.
    #[error("the local frame of member {member} at vertex {vertex} could not be fitted: {source}")]
    LocalFrame {
        /// The member.
        member: usize,
        /// The vertex of K.
        vertex: usize,
        /// Why the rigid fit failed (non-finite points).
        source: crate::procrustes::ProcrustesError,
    },
}

/// Checks that `d` is an `n by n` distance matrix (square, finite, non-negative, zero diagonal,
/// symmetric to the bit) and that `labels` has `n` entries. Returns `n`.
pub(crate) fn check_matrix(d: &[Vec<f64>], labels: &[usize]) -> Result<usize, StatsError> {
    let n = d.len();
    for (i, row) in d.iter().enumerate() {
        if row.len() != n {
            return Err(StatsError::NotSquare {
                row: i,
                len: row.len(),
                n,
            });
        }
        for (j, &x) in row.iter().enumerate() {
            let why = if !x.is_finite() {
                Some("not finite")
            } else if x < 0.0 {
                Some("negative")
            } else if i == j && x != 0.0 {
                Some("a non-zero diagonal")
            } else if x != d[j][i] {
                Some("the matrix is not symmetric")
            } else {
                None
            };
            if let Some(why) = why {
                return Err(StatsError::NotADistance {
                    i,
                    j,
                    value: x,
                    why,
                });
            }
        }
    }
    if labels.len() != n {
        return Err(StatsError::LabelCount {
            len: labels.len(),
            n,
        });
    }
    Ok(n)
}

/// The members (indices) of group `g` among dense `labels`, in order.
pub(crate) fn members_of(labels: &[usize], g: usize) -> Vec<usize> {
    (0..labels.len()).filter(|&i| labels[i] == g).collect()
}

/// The distance matrix `|x_i − x_j|` of numbers on a line (`N by N`).
pub(crate) fn line_distances(xs: &[f64]) -> Vec<Vec<f64>> {
    xs.iter()
        .map(|a| xs.iter().map(|b| (a - b).abs()).collect())
        .collect()
}

/// Dense group indices `0..a` (in order of first appearance) of arbitrary group names, and the
/// names in that order.
pub fn group_indices<S: AsRef<str>>(names: &[S]) -> (Vec<usize>, Vec<String>) {
    let mut groups: Vec<String> = Vec::new();
    let labels = names
        .iter()
        .map(|g| {
            let g = g.as_ref();
            match groups.iter().position(|x| x == g) {
                Some(i) => i,
                None => {
                    groups.push(g.to_string());
                    groups.len() - 1
                }
            }
        })
        .collect();
    (labels, groups)
}
