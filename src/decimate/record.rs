//! The progressive mesh: input mesh + ordered collapse record, with exact replay by vertex splits
//! and level-of-detail extraction.

use super::DecimateError;
use crate::mesh::connectivity::{Collapse, Connectivity};
use crate::mesh::Mesh;
use serde::{Deserialize, Serialize};

/// A progressive mesh (Hoppe 1996): the input mesh and the collapses that decimate it, in order,
/// plus the live faces of the base mesh that remains after the last collapse.
///
/// Collapse `i` maps level `V − i` to level `V − i − 1` (levels are named by vertex count);
/// vertex split `i` (its inverse) goes back up. Vertex and face indices are those of the input.
#[derive(Debug, Clone)]
pub struct ProgressiveMesh {
    /// The input (finest) mesh.
    pub input: Mesh,
    /// Collapses in the order they were performed.
    pub collapses: Vec<Collapse>,
    /// Quadric cost of each collapse when it was taken.
    pub costs: Vec<f64>,
    /// Whether each collapse came from the fallback (failed the geometric tests).
    pub fallback: Vec<bool>,
    /// Live faces of the base mesh as `(face slot, corners)`; 4 faces for the tetrahedron.
    pub base_faces: Vec<(u32, [u32; 3])>,
}

/// A mesh of the hierarchy at one level: compacted mesh plus the input index of each vertex.
#[derive(Debug, Clone)]
pub struct Level {
    /// The level's mesh (vertices in increasing input index, positions equal to the input's).
    pub mesh: Mesh,
    /// `vertex_ids[i]` is the input index of level vertex `i` (#V_level).
    pub vertex_ids: Vec<u32>,
}

/// Serializable form of a progressive mesh's record (everything but the input geometry), written
/// by `sphereshape decimate --record` as JSON.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Record {
    /// Format tag, `"sphereshape-collapse-record"`.
    pub format: String,
    /// Vertices of the input mesh.
    pub input_vertices: usize,
    /// Faces of the input mesh.
    pub input_faces: usize,
    /// Base mesh faces as `(slot, corners)`.
    pub base_faces: Vec<(u32, [u32; 3])>,
    /// Collapses in order.
    pub collapses: Vec<Collapse>,
    /// Quadric cost of each collapse.
    pub costs: Vec<f64>,
    /// Fallback flag of each collapse.
    pub fallback: Vec<bool>,
}

impl ProgressiveMesh {
    /// Vertex count of the base (coarsest) mesh.
    pub fn base_vertices(&self) -> usize {
        self.input.num_vertices() - self.collapses.len()
    }

    /// Connectivity of the base mesh (all other vertex and face slots dead), ready for
    /// [`Connectivity::split`] in reverse collapse order.
    pub(crate) fn base_connectivity(&self) -> Result<Connectivity, DecimateError> {
        Ok(Connectivity::from_live_faces(
            self.input.num_vertices(),
            self.input.num_faces(),
            &self.base_faces,
        )?)
    }

    /// Replays every vertex split from the base back to the input and returns the restored
    /// connectivity; [`ProgressiveMesh::verify_replay`] compares it with the input.
    pub fn replay_all(&self) -> Result<Connectivity, DecimateError> {
        let mut c = self.base_connectivity()?;
        for rec in self.collapses.iter().rev() {
            c.split(rec)?;
        }
        Ok(c)
    }

    /// Checks that replaying all splits restores the input exactly: every face slot live with the
    /// input's corners, every vertex live. Positions are never touched by splits, so they are
    /// bitwise the input's.
    pub fn verify_replay(&self) -> Result<(), DecimateError> {
        let c = self.replay_all()?;
        for (fi, f) in self.input.faces().iter().enumerate() {
            if !c.is_face_alive(fi as u32) || c.face(fi as u32) != *f {
                return Err(DecimateError::RecordMismatch(format!(
                    "face {fi} is {:?} after replay, {:?} in the input",
                    c.face(fi as u32),
                    f
                )));
            }
        }
        if c.live_vertices() != self.input.num_vertices() {
            return Err(DecimateError::RecordMismatch(format!(
                "{} live vertices after replay, {} in the input",
                c.live_vertices(),
                self.input.num_vertices()
            )));
        }
        Ok(())
    }

    /// The level-of-detail mesh with `num_vertices` vertices: the input after its first
    /// `V − num_vertices` collapses (or, equivalently, the base after the last splits), taking
    /// whichever side needs fewer operations.
    pub fn level(&self, num_vertices: usize) -> Result<Level, DecimateError> {
        let v = self.input.num_vertices();
        let base = self.base_vertices();
        if num_vertices > v || num_vertices < base {
            return Err(DecimateError::LevelOutOfRange {
                requested: num_vertices,
                coarsest: base,
                finest: v,
            });
        }
        let k = v - num_vertices; // collapses to apply from the input
        let conn = if k <= self.collapses.len() - k {
            let mut c = Connectivity::new(&self.input);
            for rec in &self.collapses[..k] {
                c.collapse(rec.removed, rec.survivor)?;
            }
            c
        } else {
            let mut c = self.base_connectivity()?;
            for rec in self.collapses[k..].iter().rev() {
                c.split(rec)?;
            }
            c
        };
        let (mesh, vertex_ids) = conn.to_mesh(self.input.positions())?;
        Ok(Level { mesh, vertex_ids })
    }

    /// The serializable record (everything but the input geometry).
    pub fn record(&self) -> Record {
        Record {
            format: "sphereshape-collapse-record".into(),
            input_vertices: self.input.num_vertices(),
            input_faces: self.input.num_faces(),
            base_faces: self.base_faces.clone(),
            collapses: self.collapses.clone(),
            costs: self.costs.clone(),
            fallback: self.fallback.clone(),
        }
    }

    /// Rebuilds a progressive mesh from `input` and a saved `record`, checking that the record
    /// fits the mesh (counts, then an exact replay).
    pub fn from_record(input: Mesh, record: Record) -> Result<Self, DecimateError> {
        if record.input_vertices != input.num_vertices() || record.input_faces != input.num_faces()
        {
            return Err(DecimateError::RecordMismatch(format!(
                "record is for {} vertices and {} faces, mesh has {} and {}",
                record.input_vertices,
                record.input_faces,
                input.num_vertices(),
                input.num_faces()
            )));
        }
        let n = record.collapses.len();
        if record.costs.len() != n || record.fallback.len() != n {
            return Err(DecimateError::RecordMismatch(
                "per-collapse arrays differ in length".into(),
            ));
        }
        let pm = ProgressiveMesh {
            input,
            collapses: record.collapses,
            costs: record.costs,
            fallback: record.fallback,
            base_faces: record.base_faces,
        };
        pm.verify_replay()?;
        Ok(pm)
    }
}
