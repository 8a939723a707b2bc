//! The report of an ablation: `results.csv`, `results.json`, `results.md`, `convergence.csv`,
//! one `convergence_<mesh>.png` per mesh, `summary.png` and, with remesh scores, one
//! `remesh_min_angle_<mesh>.png` and one `pareto_<mesh>.png` per mesh (the Pareto front over log²
//! energy, remesh Hausdorff and share of remesh slivers, also tabulated in `results.md`, see
//! [`crate::param::pareto`]). Every file is written atomically.

use super::ablation::{guard_name, remesh_terms_name, Ablation, AblationRow};
use super::files::short_names;
use super::PipelineError;
use crate::io::atomic::write_atomic;
use crate::io::IoError;
use crate::param::pareto::{self, Labelled};
use crate::param::Energy;
use serde::Serialize;
use std::io::Write;
use std::path::Path;

/// Writes `value` as pretty JSON (floats in their shortest round-trip form), atomically.
pub(crate) fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), IoError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| IoError::Format {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    write_atomic(path, |w| {
        w.write_all(text.as_bytes())?;
        w.write_all(b"\n")
    })
}

/// The keys of a row (energy, flatten, guard, remesh terms) joined by `sep`, as every table of
/// the report lists them.
fn row_keys(r: &AblationRow, sep: &str) -> String {
    [
        r.energy_name.name(),
        r.flatten.name(),
        &guard_name(r.max_anisotropy_threshold),
        &remesh_terms_name(r.remesh_terms),
    ]
    .join(sep)
}

impl Ablation {
    /// Writes the report into `dir` (created if missing); returns the names of the PNGs written.
    pub fn write_report(&self, dir: &Path) -> Result<Vec<String>, PipelineError> {
        std::fs::create_dir_all(dir).map_err(|error| IoError::Io {
            path: dir.to_path_buf(),
            error,
        })?;
        let names: Vec<&str> = Energy::ALL.iter().map(|e| e.name()).collect();
        write_atomic(&dir.join("results.csv"), |w| self.write_csv(w, &names))?;
        write_json(&dir.join("results.json"), &self.rows)?;
        let fronts = self.pareto_fronts();
        write_atomic(&dir.join("results.md"), |w| {
            self.write_markdown(w, &names, &fronts)
        })?;
        write_atomic(&dir.join("convergence.csv"), |w| self.write_convergence(w))?;
        super::ablation_pictures::write_pictures(self, dir, &fronts)
    }

    /// `results.csv`: one row per combination (its keys, status, every measure, every
    /// energy, the remesh scores), full precision; a failed one has its error and empty measures.
    fn write_csv(&self, w: &mut impl Write, names: &[&str]) -> std::io::Result<()> {
        write!(w, "mesh,vertices,energy,flatten,guard,remesh_terms,status,error,flips,cover_degree,l2_efficiency,mean_angle_distortion,mean_abs_log_area_ratio,max_anisotropy,time_s")?;
        for n in names {
            write!(w, ",E_{n}")?;
        }
        if self.options.remesh_level.is_some() {
            write!(w, ",remesh_level,remesh_hausdorff_rel,remesh_mean_min_angle_deg,remesh_below_5deg_percent,remesh_below_10deg_percent,remesh_above_45deg_percent,remesh_mean_aspect_ratio")?;
        }
        writeln!(w)?;
        for r in &self.rows {
            let Some(m) = &r.metrics else {
                // A failed combination: its keys and error, the measures empty.
                writeln!(
                    w,
                    "{},{},{},failed,{}{}",
                    r.mesh,
                    r.vertices,
                    row_keys(r, ","),
                    r.error.as_deref().unwrap_or(""),
                    ",".repeat(
                        7 + names.len()
                            + if self.options.remesh_level.is_some() {
                                7
                            } else {
                                0
                            }
                    )
                )?;
                continue;
            };
            write!(
                w,
                "{},{},{},ok,,{},{:?},{:?},{:?},{:?},{:?},{:?}",
                r.mesh,
                r.vertices,
                row_keys(r, ","),
                m.flips,
                m.cover_degree,
                m.l2_efficiency,
                m.mean_angle_distortion,
                m.mean_abs_log_area_ratio,
                m.max_anisotropy,
                r.time_s
            )?;
            for n in names {
                write!(w, ",{:?}", m.energies[*n])?;
            }
            if let Some(q) = &r.remesh {
                write!(
                    w,
                    ",{},{:?},{:?},{:?},{:?},{:?},{:?}",
                    q.level,
                    q.hausdorff_rel,
                    q.mean_min_angle_deg,
                    q.below_5deg_percent,
                    q.below_10deg_percent,
                    q.above_45deg_percent,
                    q.mean_aspect_ratio
                )?;
            }
            writeln!(w)?;
        }
        Ok(())
    }

    /// `results.md`: the table of `write_csv` at display precision, then every mesh's Pareto
    /// front.
    fn write_markdown(
        &self,
        w: &mut impl Write,
        names: &[&str],
        fronts: &[(String, String, Vec<Labelled>, Vec<usize>)],
    ) -> std::io::Result<()> {
        write!(
            w,
            "| mesh | minimized | flatten | guard | remesh terms | flips | l2 eff | max Γ/γ | time s |"
        )?;
        for n in names {
            write!(w, " E {n} |")?;
        }
        let extra = if self.options.remesh_level.is_some() {
            write!(
                w,
                " remesh Hausdorff % | min angle mean | < 5° % | < 10° % | ≥ 45° % | mean R/2r |"
            )?;
            6
        } else {
            0
        };
        writeln!(w)?;
        writeln!(w, "|{}", "---|".repeat(9 + names.len() + extra))?;
        for r in &self.rows {
            let Some(m) = &r.metrics else {
                writeln!(
                    w,
                    "| {} | {} | failed: {} |{}",
                    r.mesh,
                    row_keys(r, " | "),
                    r.error.as_deref().unwrap_or("").replace('|', "/"),
                    " |".repeat(3 + names.len() + extra)
                )?;
                continue;
            };
            write!(
                w,
                "| {} | {} | {} | {:.4} | {:.1} | {:.2} |",
                r.mesh,
                row_keys(r, " | "),
                m.flips,
                m.l2_efficiency,
                m.max_anisotropy,
                r.time_s
            )?;
            for n in names {
                write!(w, " {:.4} |", m.energies[*n])?;
            }
            if let Some(q) = &r.remesh {
                write!(
                    w,
                    " {:.3} | {:.1}° | {:.2} | {:.1} | {:.1} | {:.2} |",
                    100.0 * q.hausdorff_rel,
                    q.mean_min_angle_deg,
                    q.below_5deg_percent,
                    q.below_10deg_percent,
                    q.above_45deg_percent,
                    q.mean_aspect_ratio
                )?;
            }
            writeln!(w)?;
        }
        for (mesh, _, items, front) in fronts {
            pareto::write_markdown(w, mesh, items, front)?;
        }
        Ok(())
    }

    /// `convergence.csv`: the objective after every sweep of every level of every combination.
    fn write_convergence(&self, w: &mut impl Write) -> std::io::Result<()> {
        writeln!(
            w,
            "mesh,energy,flatten,guard,remesh_terms,level_vertices,sweep,objective"
        )?;
        for r in &self.rows {
            for l in &r.levels {
                for (k, e) in l.history.iter().enumerate() {
                    writeln!(
                        w,
                        "{},{},{},{},{:?}",
                        r.mesh,
                        row_keys(r, ","),
                        l.vertices,
                        k,
                        e
                    )?;
                }
            }
        }
        Ok(())
    }

    /// Per mesh with remesh scores: its name, its short file name, its scored rows as
    /// [`Labelled`] results and the indices of their Pareto front ([`pareto::pareto_front`]).
    pub(crate) fn pareto_fronts(&self) -> Vec<(String, String, Vec<Labelled>, Vec<usize>)> {
        let mut meshes: Vec<&str> = Vec::new();
        for r in self.rows.iter().filter(|r| r.tradeoff().is_some()) {
            if !meshes.contains(&r.mesh.as_str()) {
                meshes.push(&r.mesh);
            }
        }
        let short = short_names(&meshes);
        meshes
            .iter()
            .zip(short)
            .map(|(&mesh, name)| {
                let items: Vec<Labelled> = self
                    .rows
                    .iter()
                    .filter(|r| r.mesh == mesh)
                    .filter_map(|r| {
                        Some(Labelled {
                            label: r.label(),
                            tradeoff: r.tradeoff()?,
                            is_default: r.is_default(),
                        })
                    })
                    .collect();
                let points: Vec<_> = items.iter().map(|i| i.tradeoff).collect();
                let front = pareto::pareto_front(&points);
                (mesh.to_string(), name, items, front)
            })
            .collect()
    }
}
