//! Stage 1a: progressive decimation of a genus-0 surface down to a tetrahedron.
//!
//! [`decimate`] performs quadric-ordered half-edge collapses (Hoppe 1996; Garland & Heckbert 1997)
//! and records them in a [`ProgressiveMesh`], from which vertex splits replay the refinement
//! exactly, coarse to fine — the hierarchy the spherical parametrization is built on
//! (Praun & Hoppe 2003).

pub(crate) mod progressive;
pub(crate) mod quadric;
pub(crate) mod record;

pub use progressive::decimate;
pub(crate) use progressive::decimate_with_progress;
pub use record::{Level, ProgressiveMesh, Record};

use crate::mesh::MeshError;
use serde::Serialize;
use thiserror::Error;

/// Errors of the decimation stage.
#[derive(Debug, Error)]
pub enum DecimateError {
    /// The input is not a closed, connected, consistently oriented genus-0 manifold.
    #[error(transparent)]
    Input(#[from] MeshError),
    /// Asked for fewer than four vertices (the tetrahedron is the smallest closed surface).
    #[error("target of {0} vertices is below 4 (the tetrahedron)")]
    TargetTooSmall(usize),
    /// Asked for a level finer than the input or coarser than the record's base.
    #[error("no level with {requested} vertices: the record spans {coarsest} to {finest}")]
    LevelOutOfRange {
        /// Requested vertex count.
        requested: usize,
        /// Vertex count of the base mesh.
        coarsest: usize,
        /// Vertex count of the input mesh.
        finest: usize,
    },
    /// No collapse satisfies the link condition although more than four vertices remain; cannot
    /// happen on a genus-0 triangulation, so it signals an invalid input that slipped through.
    #[error("no collapse satisfies the link condition with {vertices} vertices left")]
    Stuck {
        /// Vertices left.
        vertices: usize,
    },
    /// A record does not fit the mesh it is replayed on (wrong mesh, or a corrupted file).
    #[error("collapse record does not match the mesh: {0}")]
    RecordMismatch(String),
}

impl DecimateError {
    /// Whether the input is not a closed genus-0 manifold (see [`MeshError::is_invalid_surface`]).
    #[cfg_attr(not(feature = "cli"), allow(dead_code))]
    pub(crate) fn is_invalid_surface(&self) -> bool {
        matches!(self, DecimateError::Input(e) if e.is_invalid_surface())
    }
}

/// Options of [`decimate`]; every field has a default.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DecimateOptions {
    /// Stop when this many vertices remain. Default 4: the tetrahedron, the base of the
    /// parametrization hierarchy.
    pub target_vertices: usize,
    /// A collapse is refused when a moved face would end with shape quality `4√3A/Σℓ²` below
    /// this *and* below its quality before. Default 1e-3 (a smallest angle under ~0.1°): such
    /// slivers carry no reliable normal; faces that thin in the input may stay so.
    pub min_quality: f64,
    /// Weight each face's plane quadric by its area (true) or by 1 (false, the default: area
    /// weights make collapses among small triangles, fine details and tips, look cheap;
    /// docs/results.md, "Decimation").
    pub area_weighted: bool,
}

impl Default for DecimateOptions {
    fn default() -> Self {
        DecimateOptions {
            target_vertices: 4,
            min_quality: 1e-3,
            area_weighted: false,
        }
    }
}

/// Statistics of one [`decimate`] run.
#[derive(Debug, Clone, Default, Serialize)]
pub struct DecimateStats {
    /// Vertices of the input.
    pub input_vertices: usize,
    /// Faces of the input.
    pub input_faces: usize,
    /// Collapses performed.
    pub collapses: usize,
    /// Collapses taken from the fallback heap, i.e. that failed the geometric tests but were the
    /// cheapest link-valid option left.
    pub fallback_collapses: usize,
    /// Popped candidates refused by the link condition.
    pub link_rejections: usize,
    /// Popped candidates refused by the geometric tests (moved to the fallback heap).
    pub geometric_rejections: usize,
    /// Candidates popped from the heaps, stale ones included (work measure).
    pub heap_pops: usize,
    /// Largest quadric cost among the performed collapses (in squared length × area units).
    pub max_cost: f64,
    /// Wall time of the decimation (quadrics, heap and collapses; no file I/O), seconds.
    pub time_s: f64,
}

/// The statistics of a decimation to one level: the command line's stats JSON and the Python
/// module's stats dict are this struct serialized, so their keys are the same.
#[derive(Debug, Clone, Serialize)]
pub struct DecimateReport {
    /// The mesh's file (`None` for a mesh given as arrays, from Python).
    pub input: Option<String>,
    /// The output file (`None` from Python).
    pub output: Option<String>,
    /// Vertices of the level.
    pub vertices: usize,
    /// Faces of the level.
    pub faces: usize,
    /// Vertices of the coarsest mesh the decimation reached.
    pub decimated_to: usize,
    /// The collapse record's file, if written (`None` from Python).
    pub record: Option<String>,
    /// The options used.
    pub options: DecimateOptions,
    /// The run's statistics.
    #[serde(flatten)]
    pub run: DecimateStats,
    /// Collapses per second of the run.
    pub collapses_per_second: f64,
    /// `vertex_ids[i]` is the input index of the level's vertex `i`.
    pub vertex_ids: Vec<u32>,
}

impl DecimateReport {
    /// The statistics of `level` of the decimation `pm`, made with `opts` in the run `run`
    /// (the files are `None`; the command line names them).
    pub fn new(
        pm: &ProgressiveMesh,
        level: &Level,
        opts: &DecimateOptions,
        run: DecimateStats,
    ) -> Self {
        DecimateReport {
            input: None,
            output: None,
            vertices: level.mesh.num_vertices(),
            faces: level.mesh.num_faces(),
            decimated_to: pm.base_vertices(),
            record: None,
            options: opts.clone(),
            collapses_per_second: run.collapses as f64 / run.time_s.max(1e-12),
            run,
            vertex_ids: level.vertex_ids.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::connectivity::Connectivity;
    use crate::mesh::Mesh;

    fn bumpy(level: u32) -> Mesh {
        crate::shapes::bumpy_blob(level)
    }

    #[test]
    fn reaches_tetrahedron_with_invariants_after_every_collapse_and_replays_exactly() {
        let m = bumpy(3);
        let (pm, stats) = decimate(&m, &DecimateOptions::default()).unwrap();
        assert_eq!(pm.base_vertices(), 4);
        assert_eq!(pm.base_faces.len(), 4);
        assert_eq!(stats.collapses, m.num_vertices() - 4);
        let mut c = Connectivity::new(&m);
        for rec in &pm.collapses {
            c.collapse(rec.removed, rec.survivor).unwrap();
            c.validate().unwrap();
        }
        pm.verify_replay().unwrap();
        let lvl = pm.level(100).unwrap();
        assert_eq!(lvl.mesh.num_vertices(), 100);
        assert!(lvl.mesh.require_genus_zero().is_ok());
        for (i, &id) in lvl.vertex_ids.iter().enumerate() {
            assert_eq!(lvl.mesh.positions()[i], m.positions()[id as usize]);
        }
    }

    #[test]
    fn stopping_early_gives_a_prefix_of_the_full_sequence() {
        let m = bumpy(2);
        let (full, _) = decimate(&m, &DecimateOptions::default()).unwrap();
        let opts = DecimateOptions {
            target_vertices: 50,
            ..Default::default()
        };
        let (part, _) = decimate(&m, &opts).unwrap();
        assert_eq!(part.collapses[..], full.collapses[..part.collapses.len()]);
        assert_eq!(part.base_vertices(), 50);
    }

    #[test]
    fn rejects_bad_targets_and_inputs() {
        let m = bumpy(1);
        let opts = DecimateOptions {
            target_vertices: 3,
            ..Default::default()
        };
        assert!(matches!(
            decimate(&m, &opts),
            Err(DecimateError::TargetTooSmall(3))
        ));
        let open = Mesh::new(m.positions().to_vec(), m.faces()[1..].to_vec()).unwrap();
        assert!(matches!(
            decimate(&open, &DecimateOptions::default()),
            Err(DecimateError::Input(_))
        ));
    }
}
