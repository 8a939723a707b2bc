//! The covariates of a study from a CSV file ([`read_covariates_csv`]): a header row
//! `name,COLUMN,…`, then one row per member (name = file stem), RFC 4180 quotes, blank lines
//! and `#` comments skipped. A column whose every value is a finite number is numeric, any
//! other is categorical (its values are level names). A missing value (an empty field, `NA`,
//! `NaN`) is an error naming the member and the column; so is a member of the study missing
//! from the table ([`design_of`]).

use super::groups::fields;
use crate::io::IoError;
use crate::options::OptionError;
use crate::pipeline::PipelineError;
use crate::stats::Design;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// A table of covariates: column names and each member's raw values (text, in column order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Covariates {
    /// The columns after `name`, in file order.
    pub columns: Vec<String>,
    /// Every member's values, by name.
    pub rows: BTreeMap<String, Vec<String>>,
}

/// Whether a field is a missing value.
fn missing(v: &str) -> bool {
    v.is_empty() || v.eq_ignore_ascii_case("na") || v.eq_ignore_ascii_case("nan")
}

/// The covariates table of the CSV file `path` (module docs). Errors: the file cannot be read
/// ([`PipelineError::Io`]); no header, a row of another width, a missing value, a name given
/// twice ([`PipelineError::Option`] on `covariates`, with the line, the member and the column).
#[cfg_attr(not(feature = "cli"), allow(dead_code))]
pub(crate) fn read_covariates_csv(path: &Path) -> Result<Covariates, PipelineError> {
    let text = std::fs::read_to_string(path).map_err(|error| IoError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    parse_covariates_csv(&text, &path.display().to_string())
}

/// `read_covariates_csv` of the text of a file called `what` in messages.
pub fn parse_covariates_csv(text: &str, what: &str) -> Result<Covariates, PipelineError> {
    let bad = |line: usize, why: String| -> PipelineError {
        OptionError::new("covariates", format!("{what} line {line}"), why).into()
    };
    let mut header: Option<Vec<String>> = None;
    let mut rows = BTreeMap::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim_start_matches('\u{feff}').trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let f = fields(line).ok_or_else(|| bad(i + 1, "has an unterminated quote".into()))?;
        let Some(h) = &header else {
            if f.len() < 2 || !f[0].eq_ignore_ascii_case("name") {
                return Err(bad(
                    i + 1,
                    format!("is `{line}`, not a header `name,COLUMN,…` (a name column, then at least one covariate)"),
                ));
            }
            if let Some(c) = f[1..].iter().position(|c| c.is_empty()) {
                return Err(bad(i + 1, format!("column {} has no name", c + 2)));
            }
            header = Some(f);
            continue;
        };
        if f.len() != h.len() {
            return Err(bad(
                i + 1,
                format!("has {} fields, the header has {}", f.len(), h.len()),
            ));
        }
        if f[0].is_empty() {
            return Err(bad(i + 1, "has no name".into()));
        }
        if let Some(c) = f[1..].iter().position(|v| missing(v)) {
            return Err(bad(
                i + 1,
                format!(
                    "member {} has no value of {} (`{}`): missing values are not allowed",
                    f[0],
                    h[c + 1],
                    f[c + 1]
                ),
            ));
        }
        if rows.insert(f[0].clone(), f[1..].to_vec()).is_some() {
            return Err(bad(i + 1, format!("gives {} a second row", f[0])));
        }
    }
    let Some(h) = header else {
        return Err(bad(
            0,
            "is empty: a header `name,COLUMN,…` is needed".into(),
        ));
    };
    Ok(Covariates {
        columns: h[1..].to_vec(),
        rows,
    })
}

/// The design of the members `names` (in order): the group term `group` when there are two
/// groups or more (`groups`, one per member), then every covariate column in file order
/// (numeric or categorical, module docs). Errors: a member missing from the table, or a
/// column of one value ([`PipelineError::Option`] on `covariates`, naming them).
pub(crate) fn design_of(
    names: &[String],
    groups: &[String],
    covariates: Option<&Covariates>,
) -> Result<Design, PipelineError> {
    let n = names.len();
    let mut d = Design::new(n);
    let distinct = |v: &[String]| {
        let mut s: Vec<&String> = v.iter().collect();
        s.sort();
        s.dedup();
        s.len()
    };
    if distinct(groups) > 1 {
        d = d.categorical("group", groups)?;
    }
    let Some(c) = covariates else {
        return Ok(d);
    };
    let mut values: Vec<&Vec<String>> = Vec::with_capacity(n);
    for nm in names {
        values.push(c.rows.get(nm).ok_or_else(|| {
            OptionError::new(
                "covariates",
                nm,
                format!(
                    "member {nm} has no row in the covariates table (columns: {})",
                    c.columns.join(", ")
                ),
            )
        })?);
    }
    for (k, col) in c.columns.iter().enumerate() {
        if col == "group" && d.term("group").is_some() {
            return Err(OptionError::new(
                "covariates",
                col,
                "a covariate may not be called `group`: that is the study's group term",
            )
            .into());
        }
        let raw: Vec<String> = values.iter().map(|v| v[k].clone()).collect();
        if distinct(&raw) < 2 {
            return Err(OptionError::new(
                "covariates",
                col,
                format!("column {col} has the same value for every member: it cannot be a term"),
            )
            .into());
        }
        let nums: Option<Vec<f64>> = raw
            .iter()
            .map(|v| v.parse::<f64>().ok().filter(|x| x.is_finite()))
            .collect();
        d = match nums {
            Some(x) => d.numeric(col, &x)?,
            None => d.categorical(col, &raw)?,
        };
    }
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_of_numbers_and_levels() {
        let c = parse_covariates_csv(
            "name,age,sex\n# comment\na,30,f\n\"b\",41.5,m\nc,50,m\n",
            "c.csv",
        )
        .unwrap();
        assert_eq!(c.columns, vec!["age", "sex"]);
        let names: Vec<String> = ["a", "b", "c"].map(String::from).to_vec();
        let groups: Vec<String> = ["x", "y", "x"].map(String::from).to_vec();
        let d = design_of(&names, &groups, Some(&c)).unwrap();
        let terms: Vec<&str> = d.terms.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(terms, vec!["group", "age", "sex"]);
        assert!(d.terms[1].is_numeric() && !d.terms[2].is_numeric());
        assert_eq!(d.terms[1].columns[0], vec![30.0, 41.5, 50.0]);
    }

    #[test]
    fn missing_values_and_members_are_named() {
        let e = parse_covariates_csv("name,age,sex\na,30,f\nb,,m\n", "c.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 3") && e.contains("member b") && e.contains("age"),
            "{e}"
        );
        let e = parse_covariates_csv("name,age\na,NA\n", "c.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("member a") && e.contains("age"), "{e}");
        let e = parse_covariates_csv("name,age\na,1,2\n", "c.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("2 fields") || e.contains("3 fields"), "{e}");
        let c = parse_covariates_csv("name,age\na,1\nb,2\n", "c.csv").unwrap();
        let names: Vec<String> = ["a", "z"].map(String::from).to_vec();
        let e = design_of(&names, &names, Some(&c)).unwrap_err().to_string();
        assert!(e.contains("member z"), "{e}");
    }
}
