//! The design of a linear model over the members: an intercept and named terms, each numeric
//! (one column) or categorical (treatment coding: one indicator column per level after the
//! first, levels in order of first appearance, as R's default `contr.treatment`).

use super::StatsError;
use serde::{Deserialize, Serialize};

/// One term of a [`Design`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Term {
    /// Its name (a covariate's column name, or `group`).
    pub name: String,
    /// Its columns (`r`, each `N` long).
    pub columns: Vec<Vec<f64>>,
    /// The levels of a categorical term in order of first appearance (the first is the
    /// baseline); empty for a numeric term.
    pub levels: Vec<String>,
}

impl Term {
    /// Whether the term is numeric (a continuous covariate).
    #[cfg(test)]
    pub(crate) fn is_numeric(&self) -> bool {
        self.levels.is_empty()
    }
}

/// The design: an intercept (implicit) and the terms, in order (the order of the sequential
/// sums of squares).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Design {
    /// Members `N`.
    pub members: usize,
    /// The terms.
    pub terms: Vec<Term>,
}

impl Design {
    /// An intercept-only design of `members` members.
    pub fn new(members: usize) -> Self {
        Design {
            members,
            terms: Vec::new(),
        }
    }

    /// Adds the numeric term `name` (`N` values). Errors: [`StatsError::LabelCount`] for
    /// another length, [`StatsError::Covariate`] for a non-finite value.
    pub fn numeric(mut self, name: &str, values: &[f64]) -> Result<Self, StatsError> {
        self.check_len(values.len())?;
        if let Some(i) = values.iter().position(|x| !x.is_finite()) {
            return Err(StatsError::Covariate {
                member: i,
                column: name.to_string(),
                why: format!("{} is not a finite number", values[i]),
            });
        }
        self.terms.push(Term {
            name: name.to_string(),
            columns: vec![values.to_vec()],
            levels: Vec::new(),
        });
        Ok(self)
    }

    /// Adds the categorical term `name` (`N` level names). Errors:
    /// [`StatsError::LabelCount`] for another length.
    pub fn categorical<S: AsRef<str>>(
        mut self,
        name: &str,
        values: &[S],
    ) -> Result<Self, StatsError> {
        self.check_len(values.len())?;
        let (labels, levels) = super::group_indices(values);
        let columns = (1..levels.len())
            .map(|l| {
                labels
                    .iter()
                    .map(|&x| f64::from(u8::from(x == l)))
                    .collect()
            })
            .collect();
        self.terms.push(Term {
            name: name.to_string(),
            columns,
            levels,
        });
        Ok(self)
    }

    /// The index of the term called `name`.
    pub fn term(&self, name: &str) -> Option<usize> {
        self.terms.iter().position(|t| t.name == name)
    }

    fn check_len(&self, len: usize) -> Result<(), StatsError> {
        if len != self.members {
            return Err(StatsError::LabelCount {
                len,
                n: self.members,
            });
        }
        Ok(())
    }

    /// The intercept column and the columns of the terms `which`, in order.
    pub(crate) fn columns(&self, which: impl Iterator<Item = usize>) -> Vec<Vec<f64>> {
        let mut cols = vec![vec![1.0; self.members]];
        for t in which {
            cols.extend(self.terms[t].columns.iter().cloned());
        }
        cols
    }
}

/// An orthonormal basis `Q` (columns, each `N`) and the triangular factor `R` (`r by r`, rows).
pub(crate) type Factors = (Vec<Vec<f64>>, Vec<Vec<f64>>);

/// An orthonormal basis of the span of `cols` (each `N`) by modified Gram–Schmidt, done twice
/// (one pass loses orthogonality in proportion to the condition number), after projecting out
/// the orthonormal `against`; with the triangular factor `R` (`cols = Q R` after the
/// projection). `Err(j)` when column `j` lies in the span of the others (its norm after
/// projection is below `1e-10` of its norm before).
pub(crate) fn orthonormal(cols: &[Vec<f64>], against: &[Vec<f64>]) -> Result<Factors, usize> {
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let r = cols.len();
    let mut q: Vec<Vec<f64>> = Vec::with_capacity(r);
    let mut rr = vec![vec![0.0; r]; r];
    for (j, c) in cols.iter().enumerate() {
        let before = dot(c, c).sqrt();
        let mut v = c.clone();
        for _ in 0..2 {
            for b in against {
                let d = dot(b, &v);
                v.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
            }
            for (i, b) in q.iter().enumerate() {
                let d = dot(b, &v);
                rr[i][j] += d;
                v.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
            }
        }
        let nrm = dot(&v, &v).sqrt();
        // Also a NaN norm: the comparison is false.
        if nrm.partial_cmp(&(1e-10 * before)) != Some(std::cmp::Ordering::Greater) {
            return Err(j);
        }
        rr[j][j] = nrm;
        v.iter_mut().for_each(|x| *x /= nrm);
        q.push(v);
    }
    Ok((q, rr))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn treatment_coding_and_a_collinear_column() {
        let d = Design::new(4)
            .categorical("sex", &["f", "m", "m", "f"])
            .unwrap()
            .numeric("age", &[30.0, 40.0, 50.0, 60.0])
            .unwrap();
        assert_eq!(d.terms[0].columns, vec![vec![0.0, 1.0, 1.0, 0.0]]);
        assert_eq!(d.terms[0].levels, vec!["f", "m"]);
        assert_eq!(d.term("age"), Some(1));
        let cols = d.columns(0..2);
        let (q, _) = orthonormal(&cols, &[]).unwrap();
        for a in 0..3 {
            for b in 0..3 {
                let x: f64 = q[a].iter().zip(&q[b]).map(|(x, y)| x * y).sum();
                assert!((x - f64::from(u8::from(a == b))).abs() < 1e-14);
            }
        }
        let twice = vec![vec![1.0; 4], vec![2.0; 4]];
        assert_eq!(orthonormal(&twice, &[]).unwrap_err(), 1);
        assert!(matches!(
            Design::new(2).numeric("x", &[1.0, f64::NAN]),
            Err(StatsError::Covariate { member: 1, .. })
        ));
    }
}
