//! The study's numeric tables: a header and one row per vertex, mode or member, written as CSV
//! (every number in its shortest form that reads back to the same bits) and, where asked, as
//! the same matrix in `.npy` (float64).

use crate::pipeline::files::write_text;
use crate::pipeline::PipelineError;
use std::path::Path;

/// `x` in CSV: the shortest form that reads back to the same bits.
pub(super) fn num(x: f64) -> String {
    format!("{x:?}")
}

/// Writes the rows (`#rows` by `columns.len()`) as `stem.csv` (with the header) and
/// `stem.npy` under `out`, returning both files (relative).
pub(super) fn write_table(
    out: &Path,
    stem: &str,
    columns: &[String],
    rows: &[Vec<f64>],
    npy: bool,
) -> Result<Vec<String>, PipelineError> {
    let mut csv = columns.join(",");
    csv.push('\n');
    for r in rows {
        csv.push_str(&r.iter().map(|&x| num(x)).collect::<Vec<_>>().join(","));
        csv.push('\n');
    }
    let file = format!("{stem}.csv");
    write_text(&out.join(&file), &csv)?;
    let mut files = vec![file];
    if npy {
        let flat: Vec<f64> = rows.iter().flatten().copied().collect();
        let f = format!("{stem}.npy");
        crate::io::write_npy_f64_matrix(&out.join(&f), rows.len(), columns.len(), &flat)?;
        files.push(f);
    }
    Ok(files)
}
