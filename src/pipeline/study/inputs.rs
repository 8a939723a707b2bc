//! The inputs of a study: files and folders expanded to mesh files with their groups (a
//! folder's name), unique member names, the options validated and the output prepared.

use super::options::StudyOptions;
use crate::io::IoError;
use crate::options::OptionError;
use crate::pipeline::PipelineError;
use std::path::{Path, PathBuf};

/// Whether `f` is a mesh file by its extension (`.obj`, `.ply`, `.off`, `.stl`, `.gii`, `.vtk`,
/// `.vtp`, any case) or a label map ([`crate::volume::is_label_map_path`]).
pub(super) fn is_mesh_file(f: &Path) -> bool {
    f.is_file()
        && (f.extension().is_some_and(|x| {
            ["obj", "ply", "off", "stl", "gii", "vtk", "vtp"]
                .contains(&x.to_string_lossy().to_ascii_lowercase().as_str())
        }) || crate::volume::is_label_map_path(f))
}

/// The last component of `p` as a group name (`"inputs"` when it has none, as for `/` or `.`).
pub(super) fn folder_name(p: &Path) -> String {
    std::fs::canonicalize(p)
        .ok()
        .as_deref()
        .unwrap_or(p)
        .file_name()
        .map_or_else(|| "inputs".into(), |s| s.to_string_lossy().into_owned())
}

/// Mesh files among `paths`, each with its default group: a folder is expanded to the mesh files
/// it contains (sorted by name; `.obj`, `.ply`, `.off`, `.stl`; not recursive), which form the
/// group named after the folder; a file is its own entry in the group of the folder it is in. A
/// path that does not exist is kept: it becomes a failed member with the reader's message.
pub(crate) fn expand_inputs_grouped(paths: &[PathBuf]) -> Vec<(PathBuf, String)> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let group = folder_name(p);
            let mut inside: Vec<PathBuf> = std::fs::read_dir(p)
                .into_iter()
                .flatten()
                .flatten()
                .map(|e| e.path())
                .filter(|f| is_mesh_file(f))
                .collect();
            inside.sort();
            out.extend(inside.into_iter().map(|f| (f, group.clone())));
        } else {
            let parent = p.parent().filter(|q| !q.as_os_str().is_empty());
            let group = folder_name(parent.unwrap_or(Path::new(".")));
            out.push((p.clone(), group));
        }
    }
    out
}

/// Mesh files among `paths`, with folders expanded (`expand_inputs_grouped` without the
/// groups).
pub fn expand_inputs(paths: &[PathBuf]) -> Vec<PathBuf> {
    expand_inputs_grouped(paths)
        .into_iter()
        .map(|(p, _)| p)
        .collect()
}

/// Unique names from file stems (`horse-01`, and `blob_2` for a second `blob`).
pub(super) fn names_of(paths: &[PathBuf]) -> Vec<String> {
    let stems: Vec<String> = paths
        .iter()
        .map(|p| {
            p.file_stem()
                .map_or_else(|| "input".into(), |s| s.to_string_lossy().into_owned())
        })
        .collect();
    let mut out = Vec::with_capacity(stems.len());
    for (i, s) in stems.iter().enumerate() {
        let before = stems[..i].iter().filter(|t| *t == s).count();
        out.push(if before == 0 {
            s.clone()
        } else {
            format!("{s}_{}", before + 1)
        });
    }
    out
}

/// What [`prepare`] returns: the member files, their unique names and their groups.
pub(super) type Prepared = (Vec<PathBuf>, Vec<String>, Vec<String>);

/// The inputs of a study: validated options, the expanded paths with their unique names and
/// groups, the named reference among them, the output and members folders prepared.
pub(super) fn prepare(
    inputs: &[PathBuf],
    out: &Path,
    opts: &StudyOptions,
) -> Result<Prepared, PipelineError> {
    opts.validate()?;
    let (paths, mut groups): (Vec<PathBuf>, Vec<String>) =
        expand_inputs_grouped(inputs).into_iter().unzip();
    if paths.is_empty() {
        return Err(PipelineError::TooFewInputs {
            given: 0,
            needed: 2,
        });
    }
    let names = names_of(&paths);
    if let Some(r) = &opts.reference {
        if !names
            .iter()
            .zip(&paths)
            .any(|(n, p)| n == r || p.display().to_string() == *r)
        {
            return Err(OptionError::new(
                "reference",
                r,
                format!("is not one of the inputs ({})", names.join(", ")),
            )
            .into());
        }
    }
    if let Some(table) = &opts.groups {
        let missing: Vec<&str> = names
            .iter()
            .filter(|n| !table.contains_key(*n))
            .map(String::as_str)
            .collect();
        if !missing.is_empty() {
            return Err(OptionError::new(
                "groups",
                format!("a table of {} names", table.len()),
                format!("has no group for {}", missing.join(", ")),
            )
            .into());
        }
        groups = names.iter().map(|n| table[n].clone()).collect();
    }
    crate::io::prepare_output_dir(out)?;
    let members_dir = out.join("members");
    std::fs::create_dir_all(&members_dir).map_err(|error| IoError::Io {
        path: members_dir.clone(),
        error,
    })?;
    Ok((paths, names, groups))
}
