//! The group table of a study from a CSV file ([`read_groups_csv`]): rows `name,group`, an
//! optional header row `name,group`, fields quoted as RFC 4180 allows (`"a,b"`, `""` for a
//! quote inside), blank lines and lines starting with `#` skipped.

use crate::io::IoError;
use crate::options::OptionError;
use crate::pipeline::PipelineError;
use std::collections::BTreeMap;
use std::path::Path;

/// The fields of one CSV line (RFC 4180 quoting; no line breaks inside fields). `None` for an
/// unterminated quote.
pub(super) fn fields(line: &str) -> Option<Vec<String>> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            (true, '"') => quoted = false,
            (true, c) => cur.push(c),
            (false, '"') if cur.is_empty() => quoted = true,
            (false, ',') => out.push(std::mem::take(&mut cur)),
            (false, c) => cur.push(c),
        }
    }
    if quoted {
        return None;
    }
    out.push(cur);
    Some(out.into_iter().map(|f| f.trim().to_string()).collect())
}

/// The group table `name → group` of the CSV file `path` (module docs). Errors: the file cannot
/// be read ([`PipelineError::Io`]); a row without exactly two non-empty fields, or a name given
/// two different groups ([`PipelineError::Option`] on `groups`, with the line number).
pub fn read_groups_csv(path: &Path) -> Result<BTreeMap<String, String>, PipelineError> {
    let text = std::fs::read_to_string(path).map_err(|error| IoError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    parse_groups_csv(&text, &path.display().to_string())
}

/// [`read_groups_csv`] of the text of a file called `what` in messages.
pub(crate) fn parse_groups_csv(
    text: &str,
    what: &str,
) -> Result<BTreeMap<String, String>, PipelineError> {
    let mut table = BTreeMap::new();
    let bad = |line: usize, why: String| -> PipelineError {
        OptionError::new("groups", format!("{what} line {line}"), why).into()
    };
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim_start_matches('\u{feff}').trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let f = fields(line).ok_or_else(|| bad(i + 1, "has an unterminated quote".into()))?;
        if f.len() != 2 || f[0].is_empty() || f[1].is_empty() {
            return Err(bad(
                i + 1,
                format!("is `{line}`, not `name,group` (two non-empty fields)"),
            ));
        }
        if table.is_empty()
            && f[0].eq_ignore_ascii_case("name")
            && f[1].eq_ignore_ascii_case("group")
        {
            continue;
        }
        if let Some(old) = table.insert(f[0].clone(), f[1].clone()) {
            if old != f[1] {
                return Err(bad(
                    i + 1,
                    format!(
                        "gives {} the group {}, an earlier line gave {old}",
                        f[0], f[1]
                    ),
                ));
            }
        }
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_with_header_quotes_and_comments() {
        let t = parse_groups_csv(
            "name,group\n# horses first\nhorse-01,horse\n\"cat, 02\",cat\n\n\"a\"\"b\",  other \n",
            "g.csv",
        )
        .unwrap();
        assert_eq!(t.len(), 3);
        assert_eq!(t["horse-01"], "horse");
        assert_eq!(t["cat, 02"], "cat");
        assert_eq!(t["a\"b"], "other");
    }

    #[test]
    fn malformed_rows_name_their_line() {
        let e = parse_groups_csv("a,x\nb\n", "g.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("g.csv line 2") && e.contains("`b`"), "{e}");
        let e = parse_groups_csv("a,x\na,y\n", "g.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 2") && e.contains("earlier line gave x"),
            "{e}"
        );
        let e = parse_groups_csv("\"a,x\n", "g.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unterminated"), "{e}");
        // The same row twice is allowed.
        assert_eq!(parse_groups_csv("a,x\na,x\n", "g.csv").unwrap().len(), 1);
    }
}
