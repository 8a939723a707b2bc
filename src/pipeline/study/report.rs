//! The report of a study: `report.md` and a self-contained `report.html`, one file that opens
//! offline wherever it is copied: no external style or script, the pictures embedded as
//! `data:image/png;base64` URLs (the PNGs stay in the study folder, and `report.md` links
//! them), and the 3D viewer's section (`viewer`) inline. A section per picture listed in
//! [`StudySummary::pictures`]: a study that drew none still has its tables.

use super::records::MemberStatus;
use super::summary::StudySummary;
use crate::io::atomic::write_atomic;
use crate::pipeline::PipelineError;
use base64::Engine as _;
use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

/// Escapes text for HTML.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or("–".to_string(), |v| format!("{v:.digits$}"))
}

/// Rows of the per-member table: name, status, V, F, energy, flips, max Γ/γ, rotation, the
/// registered map's log² energy and mean move, remesh Hausdorff %, < 5° %, time, notes.
fn member_rows(s: &StudySummary) -> Vec<(MemberStatus, [String; 13])> {
    s.shapes
        .iter()
        .map(|m| {
            let p = m.param.as_ref();
            let a = m.align.as_ref();
            let r = m.remesh.as_ref();
            let mut notes: Vec<String> = Vec::new();
            if let Some(e) = &m.error {
                notes.push(e.clone());
            }
            if let Some(w) = a.and_then(|a| a.warning.clone()) {
                notes.push(w);
            }
            if let Some(r) = r {
                notes.extend(r.warnings.iter().cloned());
            }
            if s.reference.as_deref() == Some(m.name.as_str()) {
                notes.push("the reference".into());
            }
            let cells = [
                m.name.clone(),
                m.status.to_string(),
                p.map_or("–".into(), |p| p.vertices.to_string()),
                p.map_or("–".into(), |p| p.faces.to_string()),
                opt(p.map(|p| p.energy), 4),
                p.map_or("–".into(), |p| p.flips.to_string()),
                opt(p.map(|p| p.max_anisotropy), 1),
                a.map_or("–".into(), |a| format!("{:.1}°", a.rotation_angle_deg)),
                m.register.as_ref().map_or("–".into(), |g| {
                    format!("{:.4} (moved {:.1}°)", g.log2_after, g.mean_move_deg)
                }),
                opt(r.and_then(|r| r.hausdorff_rel).map(|h| 100.0 * h), 3),
                opt(r.and_then(|r| r.below_5deg_percent), 1),
                format!("{:.2}", m.time_s),
                notes.join("; "),
            ];
            (m.status, cells)
        })
        .collect()
}

const HEADERS: [&str; 13] = [
    "member",
    "status",
    "V",
    "F",
    "log² energy",
    "flips",
    "max Γ/γ",
    "rotation",
    "registered log²",
    "Hausdorff %",
    "< 5° %",
    "time s",
    "notes",
];

/// The picture `out/file` as a `data:image/png;base64,…` URL.
fn png_data_url(out: &Path, file: &str) -> Result<String, PipelineError> {
    let bytes = crate::io::read_bytes(&out.join(file))?;
    Ok(format!(
        "data:image/png;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    ))
}

/// Writes `report.md` and `report.html` into `out`; `viewer` is the 3D viewer's HTML section
/// (`viewer::viewer_section`, empty for none), put after the introduction.
pub(super) fn write_report(
    out: &Path,
    s: &StudySummary,
    viewer: &str,
) -> Result<(), PipelineError> {
    let failed = s.shapes.iter().filter(|m| !m.is_ok()).count();
    let rows = member_rows(s);
    let total: f64 = s.time_s.iter().map(|(_, t)| t).sum();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Study of {} shapes\n\n{} members in shape space ({} failed), remeshed over the icosphere K level {} and aligned to `{}`; Kendall distances in {}. {:.1} s in all ({}).\n",
        s.shapes.len(),
        s.names.len(),
        failed,
        s.options.level,
        s.reference.as_deref().unwrap_or("–"),
        s.options.group,
        total,
        s.time_s
            .iter()
            .map(|(k, t)| format!("{k} {t:.1} s"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(md, "## Members\n");
    let _ = writeln!(md, "| {} |", HEADERS.join(" | "));
    let _ = writeln!(md, "|{}", "---|".repeat(HEADERS.len()));
    for (_, r) in &rows {
        let cells: Vec<String> = r.iter().map(|c| c.replace('|', "/")).collect();
        let _ = writeln!(md, "| {} |", cells.join(" | "));
    }
    let sections = [
        ("thumbnails.png", "Members through K", "every member aligned onto the mean and textured with one checkerboard through K: a square lands on corresponding parts of every shape"),
        ("distances.png", "Distances", "Kendall distance ρ between every pair (also distances.csv)"),
        ("mds.png", "Who is close to whom", "classical MDS of the distance matrix"),
        ("mean.png", "Mean shape", "the Karcher mean (mean.obj, mean.npy)"),
        ("pca_modes.png", "Principal modes", "tangent PCA at the mean: each mode at −2σ, the mean and +2σ"),
        ("pca_variance.png", "Variance explained", "per mode and cumulated"),
        ("geodesic.png", "Geodesic", "the shortest path in shape space between the two farthest members"),
    ];
    for (file, title, what) in sections {
        if s.pictures.iter().any(|p| p == file) {
            let _ = writeln!(md, "\n## {title}\n\n![{what}]({file})\n\n{what}.");
        }
    }
    if let Some((a, b, d)) = &s.farthest {
        let _ = writeln!(md, "\nFarthest pair: `{a}` and `{b}`, ρ = {d:.4}.");
    }
    let var: Vec<String> = s
        .pca
        .variance
        .iter()
        .take(5)
        .map(|v| format!("{:.1} %", 100.0 * v))
        .collect();
    let _ = writeln!(
        md,
        "\nVariance explained by the first modes: {}.",
        var.join(", ")
    );
    write_atomic(&out.join("report.md"), |w| w.write_all(md.as_bytes()))?;

    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Study of {} shapes</title>\n<style>body{{font-family:sans-serif;margin:2em;max-width:1400px}}table{{border-collapse:collapse;font-size:13px}}td,th{{border:1px solid #ccc;padding:3px 6px;text-align:right}}td:first-child,td:last-child,th:first-child,th:last-child{{text-align:left}}tr.failed{{background:#fde8e8}}img{{max-width:100%;border:1px solid #eee}}figure{{margin:1.5em 0}}</style></head><body>\n",
        s.shapes.len()
    );
    let _ = writeln!(
        h,
        "<h1>Study of {} shapes</h1><p>{} members in shape space ({} failed), remeshed over the icosphere K level {} and aligned to <code>{}</code>; Kendall distances in {}. {:.1} s in all.</p>",
        s.shapes.len(),
        s.names.len(),
        failed,
        s.options.level,
        esc(s.reference.as_deref().unwrap_or("–")),
        s.options.group,
        total
    );
    h.push_str(viewer);
    let _ = write!(h, "<h2>Members</h2><table id=\"members\"><tr>");
    for c in HEADERS {
        let _ = write!(h, "<th>{}</th>", esc(c));
    }
    let _ = writeln!(h, "</tr>");
    for (status, r) in &rows {
        let class = status.as_str();
        let _ = write!(h, "<tr class=\"{class}\">");
        for c in r {
            let _ = write!(h, "<td>{}</td>", esc(c));
        }
        let _ = writeln!(h, "</tr>");
    }
    let _ = writeln!(h, "</table>");
    for (file, title, what) in sections {
        if s.pictures.iter().any(|p| p == file) {
            let _ = writeln!(
                h,
                "<figure><h2>{}</h2><img src=\"{}\" alt=\"{}\"><figcaption>{}.</figcaption></figure>",
                esc(title),
                png_data_url(out, file)?,
                esc(what),
                esc(what)
            );
        }
    }
    let _ = writeln!(h, "</body></html>");
    write_atomic(&out.join("report.html"), |w| w.write_all(h.as_bytes()))?;
    Ok(())
}
