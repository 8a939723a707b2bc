//! The per-member part of a study ([`study_members`]), one function per stage: read, check and
//! parametrize every member ([`param_cached`]), pick the reference, align every good member to
//! it, optionally register the aligned members groupwise, and remesh every good member over K.
//! Every stage goes through the on-disk [`Cache`] and isolates its failures: a member that fails
//! is marked [`MemberStatus::Failed`] with the library's message and the study goes on.
//!
//! **Cache keys** (content hashes, [`crate::pipeline::cache::key`]): the parametrization by the
//! file's hash and the parametrization options; the alignment by the member's and the
//! reference's parametrization keys, the alignment options and the matching level; the
//! registration by its options and every good member's parametrization key and rotation; the
//! remesh by the parametrization key, the rotation, K's level, the quality flag and (with
//! registration) the registration key.
//!
//! Layout: the inputs in `inputs.rs`, the shared state in `work.rs`, one file per stage
//! (`param_stage.rs`, `align_stage.rs`, `register_stage.rs`, `remesh_stage.rs`).

use super::align_stage::{align_stage, choose_reference, medoid_reference};
use super::inputs::prepare;
use super::options::StudyOptions;
use super::param_stage::param_stage;
use super::records::{MemberRecord, MemberStatus};
use super::register_stage::register_stage;
use super::remesh_stage::remesh_stage;
use super::work::*;
use crate::mesh::Mesh;
use crate::pipeline::cache::Cache;
use crate::pipeline::PipelineError;
use crate::progress::Progress;
use crate::sphere::icosphere;
use crate::sphere::rotation::IDENTITY;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The per-member part of a study ([`study_members`]). Serializable without its point clouds
/// and K, which [`Members::reload`] restores from the study folder, so a distributed runner can
/// hand it from one process to another.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Members {
    /// One record per input, in input order.
    pub records: Vec<MemberRecord>,
    /// Indices (into `records`) of the good members, in order.
    pub good: Vec<usize>,
    /// Their remeshes over K (`#K by 3` each), in the order of `good`.
    #[serde(skip)]
    pub clouds: Vec<Vec<[f64; 3]>>,
    /// The reference member (index into `records`), if any member parametrized.
    pub reference: Option<usize>,
    /// How the reference was chosen, in words ([`StudyOptions::reference`]).
    pub reference_rule: String,
    /// K's level.
    pub level: u32,
    /// K.
    #[serde(skip, default = "empty_k")]
    pub k: Mesh,
    /// Seconds per stage: param, reference, align, register, remesh.
    pub times: Vec<(String, f64)>,
    /// Damaged cache entries that were met and recomputed (`Cache::warnings`).
    #[serde(default)]
    pub cache_warnings: Vec<String>,
}

fn empty_k() -> Mesh {
    icosphere(0).unwrap_or_else(|_| unreachable!("level 0 exists"))
}

impl Members {
    /// Restores K and the good members' clouds from the `.npy` files of the study folder `out`
    /// (after deserializing).
    pub fn reload(&mut self, out: &Path) -> Result<(), PipelineError> {
        self.k = icosphere(self.level)?;
        self.clouds = self
            .cloud_paths(out)
            .iter()
            .map(|p| crate::io::read_npy_points(p))
            .collect::<Result<_, _>>()?;
        Ok(())
    }

    /// The names of the good members, in order.
    pub(crate) fn names(&self) -> Vec<String> {
        self.good
            .iter()
            .map(|&i| self.records[i].name.clone())
            .collect()
    }

    /// The `.npy` files of the good members' remeshes (absolute, under the study folder).
    pub fn cloud_paths(&self, out: &Path) -> Vec<PathBuf> {
        self.good
            .iter()
            .filter_map(|&i| self.records[i].remesh.as_ref().map(|r| out.join(&r.points)))
            .collect()
    }
}

/// The per-member stages of a study of `inputs` (files or folders) into `out`: check and
/// parametrize every member, align every good one to the reference, remesh over K; each
/// member's remesh is written to `out/members/NAME_kL.npy`. Progress: the phases "param",
/// "align", "remesh" (one step per member).
pub fn study_members(
    inputs: &[PathBuf],
    out: &Path,
    opts: &StudyOptions,
    progress: &dyn Progress,
) -> Result<Members, PipelineError> {
    let (paths, names, groups) = prepare(inputs, out, opts)?;
    let cache = Cache::new(out.join("cache"));
    let k = icosphere(opts.level)?;
    let s = Stages {
        opts,
        cache: &cache,
        k: &k,
        progress,
    };
    let mut records: Vec<MemberRecord> = names
        .iter()
        .zip(&paths)
        .zip(groups)
        .map(|((n, p), g)| MemberRecord::new(n.clone(), p.display().to_string(), g))
        .collect();
    let mut times = Vec::new();
    let mut work = timed(&mut times, "param", || {
        param_stage(&s, &paths, &mut records)
    });
    // Without a named reference the first pass aligns to the first good member; the medoid's
    // alignment is kept when the medoid is that member, redone otherwise.
    let mut aligned = false;
    let chosen = choose_reference(&records, opts.reference.as_deref());
    let (reference, reference_rule) = match (&opts.reference, chosen) {
        (_, None) => (None, String::new()),
        (Some(_), Some(r)) => (Some(r), "given by name".to_string()),
        (None, Some(first)) => {
            let (m, rule) = timed(&mut times, "reference", || {
                medoid_reference(&s, &mut work, &mut records, first)
            })?;
            aligned = m == first;
            if !aligned {
                records[m].align = None;
                work[m].rotation = IDENTITY;
            }
            (Some(m), rule)
        }
    };
    timed(&mut times, "align", || match reference {
        Some(r) if !aligned => align_stage(&s, &mut work, &mut records, r),
        _ => Ok(()),
    })?;
    let register_key = match &opts.register {
        Some(g) => Some(timed(&mut times, "register", || {
            register_stage(&s, &mut work, &mut records, g)
        })?),
        None => None,
    };
    timed(&mut times, "remesh", || {
        remesh_stage(&s, out, &mut work, &mut records, register_key.as_deref())
    })?;
    let good: Vec<usize> = (0..records.len())
        .filter(|&i| records[i].status == MemberStatus::Ok && work[i].cloud.is_some())
        .collect();
    let clouds = good
        .iter()
        .map(|&i| work[i].cloud.take().unwrap_or_default())
        .collect();
    Ok(Members {
        records,
        good,
        clouds,
        reference,
        reference_rule,
        level: opts.level,
        k,
        times,
        cache_warnings: cache.warnings(),
    })
}
