//! The repository speaks of the software only: no "session N", no "issue N" or "the issue", and
//! the paper the project implements cited by its authors and title, never as "the seed", in any
//! file of the repository (code, docs, scripts, tests) or any `--help` text.

use regex::Regex;
use std::path::{Path, PathBuf};

/// Patterns that speak of how the work was organised rather than of the software.
fn forbidden() -> Vec<(Regex, &'static str)> {
    [
        (r"(?i)\bsessions?\s*#?\d", "a session number"),
        (
            r"(?i)\b(this|last|previous|earlier|next|an earlier|a later|in a|in the) session\b",
            "a work session",
        ),
        (r"(?i)\bissues?\s*#?\d+", "an issue number"),
        (r"(?i)\bthe issue('s)?\b", "the issue tracker"),
        (
            r"(?i)\bseed('s)?\s+(paper|eq\b|eq\.|equation|sections?\b|figures?\b|fig\.|rule|choice|default|method|claims?\b)",
            "the paper cited as \"the seed\"",
        ),
    ]
    .into_iter()
    .map(|(p, why)| (Regex::new(p).unwrap(), why))
    .collect()
}

/// "the seed" used as a citation; "the seed of ..." (a random seed, a walk's start) is not one.
fn the_seed_as_citation(line: &str) -> bool {
    let re = Regex::new(r"(?i)\bthe seed('s)?\b").unwrap();
    let cited = re
        .find_iter(line)
        .any(|m| !line[m.end()..].trim_start().starts_with("of "));
    cited
}

fn files(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for top in ["README.md", "Cargo.toml", "pyproject.toml", ".ci/run"] {
        let p = root.join(top);
        if p.is_file() {
            out.push(p);
        }
    }
    let skip = |p: &Path| {
        let s = p.to_string_lossy();
        s.contains("/target")
            || s.contains("/.venv")
            || s.contains("/validation/out")
            || s.contains("__pycache__")
            || s.ends_with("tests/suite/wording.rs")
    };
    let mut stack: Vec<PathBuf> = [
        "src",
        "tests",
        "docs",
        "validation",
        "python",
        "examples",
        "benches",
        "fixtures",
    ]
    .iter()
    .map(|d| root.join(d))
    .collect();
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            if skip(&p) {
                continue;
            }
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| {
                ["rs", "md", "py", "pyi", "sh", "toml", "txt", "snap"]
                    .contains(&x.to_string_lossy().as_ref())
            }) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

fn offences(name: &str, text: &str) -> Vec<String> {
    let pats = forbidden();
    let mut found = Vec::new();
    for (i, line) in text.lines().enumerate() {
        for (re, why) in &pats {
            if re.is_match(line) {
                found.push(format!("{name}:{}: {why}: {}", i + 1, line.trim()));
            }
        }
        if the_seed_as_citation(line) {
            found.push(format!(
                "{name}:{}: the paper cited as \"the seed\": {}",
                i + 1,
                line.trim()
            ));
        }
    }
    found
}

#[test]
fn the_patterns_catch_what_they_must_and_spare_the_rest() {
    // The phrases that must be caught are assembled from two halves, so that this file itself
    // passes the same scan of the repository (and any outside scan of its text).
    for (head, tail) in [
        ("Measured in ses", "sion 3 code"),
        ("resolved (is", "sue 12)"),
        ("the is", "sue's target"),
        ("as the se", "ed claims"),
        ("the se", "ed's Figure 4"),
        ("(se", "ed eq. 21)"),
        ("the se", "ed paper, section 5"),
    ] {
        let bad = format!("{head}{tail}");
        assert!(!offences("t", &bad).is_empty(), "{bad}");
    }
    for good in [
        "--seed S: random seed of the base rotation",
        "walks from the seed of its cube-map cell",
        "a seeded rotation",
        "Mio, Bowers et al., \"Parametrization, alignment and shape of spherical surfaces\", eq. 21",
        "@pytest.fixture(scope=\"session\")",
        "an issue with the input file",
    ] {
        assert!(offences("t", good).is_empty(), "{good}: {:?}", offences("t", good));
    }
}

#[test]
fn no_file_of_the_repository_speaks_of_sessions_issues_or_the_seed() {
    let root = crate::common::root();
    let mut found = Vec::new();
    let all = files(&root);
    assert!(all.len() > 50, "only {} files scanned", all.len());
    for p in all {
        let Ok(text) = std::fs::read_to_string(&p) else {
            continue;
        };
        let name = p.strip_prefix(&root).unwrap_or(&p).display().to_string();
        found.extend(offences(&name, &text));
    }
    assert!(found.is_empty(), "{}", found.join("\n"));
}

#[test]
fn no_help_text_speaks_of_sessions_issues_or_the_seed() {
    let top = crate::common::run(args!["--help"]);
    let text = String::from_utf8(top.stdout).unwrap();
    let mut found = offences("--help", &text);
    let subs: Vec<String> = text
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .map(|l| l.split_whitespace().next().unwrap().to_string())
        .filter(|s| s != "help")
        .collect();
    assert!(subs.len() >= 14, "{subs:?}");
    for s in subs {
        let o = crate::common::run(args![s.as_str(), "--help"]);
        found.extend(offences(
            &format!("{s} --help"),
            &String::from_utf8_lossy(&o.stdout),
        ));
    }
    assert!(found.is_empty(), "{}", found.join("\n"));
}

/// The `pub mod` names of src/lib.rs.
fn public_modules() -> Vec<String> {
    let lib = std::fs::read_to_string(crate::common::root().join("src/lib.rs")).unwrap();
    lib.lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod "))
        .map(|l| l.trim_end_matches(';').trim().to_string())
        .collect()
}

#[test]
fn the_crate_doc_and_the_readme_table_list_every_module() {
    let mods = public_modules();
    assert!(
        ["mesh", "param", "kendall"]
            .iter()
            .all(|m| mods.iter().any(|x| x == m)),
        "src/lib.rs not parsed: {mods:?}"
    );
    let lib = std::fs::read_to_string(crate::common::root().join("src/lib.rs")).unwrap();
    let doc: String = lib
        .lines()
        .filter(|l| l.starts_with("//!"))
        .collect::<Vec<_>>()
        .join("\n");
    let readme = std::fs::read_to_string(crate::common::root().join("README.md")).unwrap();
    let table: String = readme
        .lines()
        .skip_while(|l| !l.starts_with("## The pipeline"))
        .take_while(|l| !l.starts_with("## Documentation"))
        .collect::<Vec<_>>()
        .join("\n");
    for m in &mods {
        assert!(
            doc.contains(&format!("[`{m}`]")),
            "the crate doc does not list `{m}`"
        );
        assert!(
            table.contains(&format!("`{m}`")),
            "README's pipeline table does not list `{m}`"
        );
    }
}
