//! Every remedy a message suggests can be followed as printed: each `(command, arguments)` of
//! [`crate::advice::ALL`] parses with this command line's own parser, every `--flag` in a
//! string of the library is one of those, and every `--flag` in a string of a command's module
//! is one of that command's (or a global) flags.

use super::Cli;
use clap::{CommandFactory, Parser};
use std::collections::BTreeSet;
use std::path::Path;

/// `sphereshape COMMAND <placeholders for the required arguments> ARGS`.
fn argv(cmd: &clap::Command, name: &str, args: &str) -> Vec<String> {
    let mut v = vec!["sphereshape".to_string(), name.to_string()];
    let given: Vec<&str> = args.split_whitespace().collect();
    for a in cmd.get_arguments().filter(|a| a.is_required_set()) {
        if a.get_long()
            .is_some_and(|l| given.contains(&format!("--{l}").as_str()))
        {
            continue;
        }
        let n = a.get_num_args().map_or(1, |r| r.min_values().max(1));
        if a.is_positional() {
            v.extend((0..n).map(|i| format!("input{i}.obj")));
        } else if let Some(l) = a.get_long() {
            // A required number (remesh's `--level`) gets a number, anything else a file name.
            let value = if l == "level" { "3" } else { "out.obj" };
            v.push(format!("--{l}"));
            v.extend((0..n).map(|_| value.to_string()));
        }
    }
    v.extend(args.split_whitespace().map(String::from));
    v
}

#[test]
fn every_remedy_parses_with_the_command_it_names() {
    let root = Cli::command();
    let mut checked = 0;
    for a in crate::advice::ALL {
        for (name, args) in a.flags {
            let cmd = root
                .find_subcommand(name)
                .unwrap_or_else(|| panic!("{}: no command `{name}`", a.kind));
            let v = argv(cmd, name, args);
            if let Err(e) = Cli::try_parse_from(&v) {
                panic!("{}: `{}` does not parse: {e}", a.kind, v.join(" "));
            }
            checked += 1;
        }
    }
    assert!(checked >= 20, "{checked}");
}

/// The `--flags` inside string literals of `text` outside comments and test modules, each with
/// the command the literal names (`sphereshape CMD ...`), if any.
fn flags_in_strings(text: &str) -> BTreeSet<(String, Option<String>)> {
    let mut out = BTreeSet::new();
    let body = text.split("#[cfg(test)]").next().unwrap_or("");
    for line in body.lines() {
        let t = line.trim_start();
        if t.starts_with("//") {
            continue;
        }
        // Odd-numbered pieces between quotes are inside string literals (the sources keep
        // literals on one line per piece; escaped quotes are rare and only shorten a piece).
        for (i, piece) in line.split('"').enumerate() {
            if i % 2 == 0 {
                continue;
            }
            let named = piece.split("sphereshape ").nth(1).and_then(|r| {
                r.split(|c: char| !c.is_ascii_lowercase())
                    .next()
                    .map(String::from)
            });
            let b = piece.as_bytes();
            let mut k = 0;
            while k + 2 < b.len() {
                if b[k] == b'-'
                    && b[k + 1] == b'-'
                    && b[k + 2].is_ascii_lowercase()
                    && (k == 0 || !b[k - 1].is_ascii_alphanumeric() && b[k - 1] != b'-')
                {
                    let end = piece[k + 2..]
                        .find(|c: char| !(c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-'))
                        .map_or(piece.len(), |e| k + 2 + e);
                    out.insert((
                        piece[k..end].trim_end_matches('-').to_string(),
                        named.clone(),
                    ));
                    k = end;
                } else {
                    k += 1;
                }
            }
        }
    }
    out
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn every_flag_a_message_names_is_accepted_where_it_is_shown() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let root = Cli::command();
    let global: BTreeSet<String> = root
        .get_arguments()
        .filter_map(|a| a.get_long().map(|l| format!("--{l}")))
        .chain(["--help".to_string(), "--version".to_string()])
        .collect();
    let flags_of = |c: &clap::Command| -> BTreeSet<String> {
        c.get_arguments()
            .filter_map(|a| a.get_long().map(|l| format!("--{l}")))
            .chain(global.iter().cloned())
            .collect()
    };
    let any_command: BTreeSet<String> = root.get_subcommands().flat_map(flags_of).collect();
    let advised: BTreeSet<String> = crate::advice::ALL
        .iter()
        .flat_map(|a| a.flags.iter())
        .filter_map(|(_, args)| args.split_whitespace().next().map(String::from))
        .collect();
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut bad = Vec::new();
    let mut seen = 0;
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap();
        let text = std::fs::read_to_string(f).unwrap();
        let flags = flags_in_strings(&text);
        seen += flags.len();
        let in_cli = rel.starts_with("cli");
        let accepted: BTreeSet<String> = if in_cli {
            let stem = rel.file_stem().unwrap().to_string_lossy().into_owned();
            // `shapes.rs` holds the arguments shared by distance, mean, pca and geodesic.
            let name = if stem == "shapes" {
                "distance".to_string()
            } else {
                stem
            };
            match root.find_subcommand(&name) {
                Some(c) => flags_of(c),
                // `mod.rs` speaks of every command ("give --json PATH").
                None => any_command.clone(),
            }
        } else {
            advised.clone()
        };
        for (fl, named) in flags {
            let ok = match named.as_deref().and_then(|n| root.find_subcommand(n)) {
                Some(c) => flags_of(c).contains(&fl),
                None => accepted.contains(&fl),
            };
            if !ok {
                bad.push(format!("{}: {fl}", rel.display()));
            }
        }
    }
    assert!(seen >= 15, "found only {seen} flags: the scan is broken");
    assert!(bad.is_empty(), "flags named in messages but not accepted there (library messages must use crate::advice): {bad:#?}");
}
