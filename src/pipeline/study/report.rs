//! The report of a study: `report.md` and a self-contained `report.html`, one file that opens
//! offline wherever it is copied: no external style or script, the pictures embedded as
//! `data:image/png;base64` URLs (the PNGs stay in the study folder, and `report.md` links
//! them), and the 3D viewer's section (`viewer`) inline. A section per picture listed in
//! [`StudySummary::pictures`] (a study that drew none still has its tables), the members'
//! table with its advice once per kind (footnotes), and with several groups the answer to the
//! question a study of groups asks: do they differ (PERMANOVA, its p-value and R²), how well
//! the distances tell them apart (leave-one-out nearest neighbour), where (the principal modes
//! that separate them) and who is far from its group (outliers, with the reason).

use super::records::MemberStatus;
use super::summary::StudySummary;
use crate::io::atomic::write_atomic;
use crate::pipeline::PipelineError;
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

/// A note of the members' table: the finding, and the footnote of its advice when the note ends
/// with one of [`crate::advice::FOOTNOTED`] (so the advice is printed once per kind).
fn split_note(note: &str) -> (String, Option<&'static crate::advice::Advice>) {
    for a in crate::advice::FOOTNOTED {
        if let Some(finding) = note.strip_suffix(a.text) {
            let finding = finding.trim_end().trim_end_matches(['.', ':', ';', ',']);
            return (finding.to_string(), Some(a));
        }
    }
    (note.to_string(), None)
}

/// The footnotes of the members' table: the advice kinds used, numbered in order of first use.
struct Footnotes(Vec<&'static crate::advice::Advice>);

impl Footnotes {
    /// The note with its footnote marker (`finding [n]`).
    fn mark(&mut self, note: &str) -> String {
        let (finding, advice) = split_note(note);
        match advice {
            None => finding,
            Some(a) => {
                let n = match self.0.iter().position(|b| std::ptr::eq(*b, a)) {
                    Some(i) => i + 1,
                    None => {
                        self.0.push(a);
                        self.0.len()
                    }
                };
                format!("{finding} [{n}]")
            }
        }
    }
}

/// Rows of the per-member table: name, group, status, V, F, energy, flips, max Γ/γ, rotation,
/// the registered map's log² energy and mean move, remesh Hausdorff %, < 5° %, time, notes
/// (advice as footnote markers into `notes`).
fn member_rows(s: &StudySummary, notes_out: &mut Footnotes) -> Vec<(MemberStatus, [String; 14])> {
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
                notes.push(notes_out.mark(&w));
            }
            if let Some(r) = r {
                notes.extend(r.warnings.iter().map(|w| notes_out.mark(w)));
            }
            if let Some(g) = &m.register {
                notes.extend(g.warnings.iter().map(|w| notes_out.mark(w)));
            }
            if s.reference.as_deref() == Some(m.name.as_str()) {
                notes.push("the reference".into());
            }
            if let Some(o) = s.outliers.iter().find(|o| o.name == m.name) {
                notes.push(format!("outlier: {}", o.reason));
            }
            let cells = [
                m.name.clone(),
                m.group.clone(),
                m.status.to_string(),
                p.map_or("–".into(), |p| p.vertices.to_string()),
                p.map_or("–".into(), |p| p.faces.to_string()),
                opt(p.map(|p| p.energy), 4),
                p.map_or("–".into(), |p| p.flips.to_string()),
                opt(p.map(|p| p.max_anisotropy), 1),
                a.map_or("–".into(), |a| format!("{:.1}°", a.rotation_angle_deg)),
                m.register.as_ref().map_or("–".into(), |g| {
                    format!(
                        "{:.4} (moved {:.1}°{})",
                        g.log2_after,
                        g.mean_move_deg,
                        g.confidence
                            .map_or(String::new(), |c| format!(", confidence {c:.2}"))
                    )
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

const HEADERS: [&str; 14] = [
    "member",
    "group",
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

/// The groups section, as Markdown-like lines of text (title, then paragraphs and tables as
/// rows of cells), shared by report.md and report.html.
struct GroupSection {
    /// Paragraphs, in order.
    paragraphs: Vec<String>,
    /// Header and rows of the per-group table.
    table: (Vec<String>, Vec<Vec<String>>),
    /// Header and rows of the per-mode table (empty without the test).
    modes: (Vec<String>, Vec<Vec<String>>),
}

/// The principal modes always shown in the groups' mode table (the others only when their
/// p-value is below 0.05; every mode is in summary.json).
const SHOWN_MODES: usize = 5;

/// The p-value in words with its Monte-Carlo error.
fn p_text(p: f64, se: f64, perms: usize) -> String {
    if p <= 1.0 / (perms as f64 + 1.0) + 1e-15 {
        format!(
            "p = {p:.4} (the smallest {perms} permutations can give: none reached the observed F)"
        )
    } else {
        format!("p = {p:.4} ± {se:.4} ({perms} permutations)")
    }
}

fn group_section(s: &StudySummary) -> Option<GroupSection> {
    if s.groups.len() < 2 {
        return None;
    }
    let mut paragraphs = Vec::new();
    let list: Vec<String> = s
        .groups
        .iter()
        .map(|g| format!("{} ({} members)", g.name, g.members.len()))
        .collect();
    paragraphs.push(format!("{} groups: {}.", s.groups.len(), list.join(", ")));
    if let Some(t) = &s.permanova {
        paragraphs.push(format!(
            "Do the groups differ? PERMANOVA (Anderson 2001) on the {} distances: pseudo-F = {:.4}, {}, seed {}; the grouping explains R² = {:.1} % of the squared distances.",
            metric_name(s.options.metric, s.options.reparametrize),
            t.pseudo_f,
            p_text(t.p_value, t.p_standard_error, t.permutations),
            t.seed,
            100.0 * t.r_squared
        ));
    }
    if let Some(nn) = &s.nearest_neighbour {
        let per: Vec<String> = s
            .groups
            .iter()
            .zip(&nn.per_group)
            .map(|(g, a)| format!("{} {:.0} %", g.name, 100.0 * a))
            .collect();
        let wrong = if nn.misclassified.is_empty() {
            "none misclassified".to_string()
        } else {
            format!("misclassified: {}", nn.misclassified.join(", "))
        };
        paragraphs.push(format!(
            "How well do the distances tell them apart? Leave-one-out nearest neighbour: {:.1} % of the members are nearest to a member of their own group ({}; {wrong}{}).",
            100.0 * nn.accuracy,
            per.join(", "),
            if nn.ties > 0 { format!("; {} ties across groups", nn.ties) } else { String::new() }
        ));
    }
    if let Some((a, b, d)) = &s.group_geodesic {
        paragraphs.push(format!(
            "The means of {a} and {b} are ρ = {d:.4} apart (group_geodesic.png: the geodesic between them)."
        ));
    }
    if s.outliers.is_empty() {
        paragraphs.push("No member is far from its group's mean (ρ beyond the group's median + 3 × 1.4826 × MAD; groups of 4 members or more).".into());
    } else {
        let o: Vec<String> = s
            .outliers
            .iter()
            .map(|o| format!("{} ({})", o.name, o.reason))
            .collect();
        paragraphs.push(format!("Far from their group's mean: {}.", o.join("; ")));
    }
    let table = (
        [
            "group",
            "members",
            "mean",
            "dispersion (mean ρ to the mean)",
            "median ρ",
        ]
        .map(String::from)
        .to_vec(),
        s.groups
            .iter()
            .map(|g| {
                vec![
                    g.name.clone(),
                    g.members.len().to_string(),
                    g.mean.clone(),
                    format!("{:.4}", g.dispersion_mean),
                    format!("{:.4}", g.dispersion_median),
                ]
            })
            .collect(),
    );
    let mut head = vec!["mode".to_string(), "variance %".to_string()];
    head.extend(s.groups.iter().map(|g| format!("{} mean (σ)", g.name)));
    head.extend(["F", "p", "R² %"].map(String::from));
    let modes = (
        head,
        s.mode_separation
            .iter()
            .filter(|m| m.mode < SHOWN_MODES || m.p_value < 0.05)
            .map(|m| {
                let mut r = vec![
                    (m.mode + 1).to_string(),
                    s.pca
                        .variance
                        .get(m.mode)
                        .map_or("–".into(), |v| format!("{:.1}", 100.0 * v)),
                ];
                r.extend(m.group_means_sd.iter().map(|x| format!("{x:+.2}")));
                r.push(format!("{:.3}", m.f));
                r.push(format!("{:.4}", m.p_value));
                r.push(format!("{:.1}", 100.0 * m.r_squared));
                r
            })
            .collect(),
    );
    Some(GroupSection {
        paragraphs,
        table,
        modes,
    })
}

/// A Markdown table.
fn md_table(md: &mut String, head: &[String], rows: &[Vec<String>]) {
    let _ = writeln!(md, "| {} |", head.join(" | "));
    let _ = writeln!(md, "|{}", "---|".repeat(head.len()));
    for r in rows {
        let cells: Vec<String> = r.iter().map(|c| c.replace('|', "/")).collect();
        let _ = writeln!(md, "| {} |", cells.join(" | "));
    }
}

/// An HTML table with `id`.
fn html_table(h: &mut String, id: &str, head: &[String], rows: &[Vec<String>]) {
    let _ = write!(h, "<table id=\"{id}\"><tr>");
    for c in head {
        let _ = write!(h, "<th>{}</th>", esc(c));
    }
    let _ = writeln!(h, "</tr>");
    for r in rows {
        let _ = write!(h, "<tr>");
        for c in r {
            let _ = write!(h, "<td>{}</td>", esc(c));
        }
        let _ = writeln!(h, "</tr>");
    }
    let _ = writeln!(h, "</table>");
}

/// The pictures' sections: file, title, caption.
const SECTIONS: [(&str, &str, &str); 9] = [
    ("thumbnails.png", "Members through K", "every member aligned onto the mean and textured with one checkerboard through K: a square lands on corresponding parts of every shape"),
    ("distances.png", "Distances", "the distance between every pair, under the study's metric (also distances.csv)"),
    ("mds.png", "Who is close to whom", "classical MDS of the distance matrix, one colour per group"),
    ("mean.png", "Mean shape", "the Karcher mean of all members (mean.obj, mean.npy)"),
    ("group_means.png", "Group means", "the Karcher mean of all members and of every group (group_means/), on one scale"),
    ("group_geodesic.png", "Between the group means", "the shortest path in shape space between the two group means farthest apart"),
    ("pca_modes.png", "Principal modes", "tangent PCA at the mean: each mode at −2σ, the mean and +2σ"),
    ("pca_variance.png", "Variance explained", "per mode and cumulated"),
    ("geodesic.png", "Geodesic", "the shortest path in shape space between the two farthest members"),
];

/// The pictures of `s` in the report's order, each with its title and caption: the fixed
/// [`SECTIONS`] drawn, then every pair of groups' per-vertex maps (`vertex_tests/A_vs_B.png`),
/// then the model's quality curves (`model_quality.png`).
fn picture_sections(s: &StudySummary) -> Vec<(String, String, String)> {
    let drawn = |f: &str| s.pictures.iter().any(|p| p == f);
    let mut out: Vec<(String, String, String)> = SECTIONS
        .iter()
        .filter(|(f, _, _)| drawn(f))
        .map(|(f, t, w)| (f.to_string(), t.to_string(), w.to_string()))
        .collect();
    if let Some(v) = &s.vertex_tests {
        for c in &v.contrasts {
            let file = format!("{}.png", c.files[0].trim_end_matches(".csv"));
            if drawn(&file) {
                let (a, b) = (&c.groups[0], &c.groups[1]);
                out.push((
                    file,
                    format!("Where {a} and {b} differ"),
                    format!(
                        "the mean coloured by −log10 of the family-wise p of Hotelling's T² per vertex ({} permutations, max-statistic), and by the effect, the signed displacement along the mean's normal {b} − {a} in the input's units (also {} and {})",
                        v.permutations, c.files[0], c.files[1]
                    ),
                ));
            }
        }
    }
    if drawn("model_quality.png") {
        out.push((
            "model_quality.png".into(),
            "Model quality".into(),
            "generalization (leave-one-out reconstruction error) and specificity (distance of random model samples to the nearest member) in the input's units, and compactness (cumulated variance), by number of modes".into(),
        ));
    }
    out
}

/// The picture `out/file` as a `data:image/png;base64,…` URL.
fn png_data_url(out: &Path, file: &str) -> Result<String, PipelineError> {
    use base64::Engine as _;
    let bytes = crate::io::read_bytes(&out.join(file))?;
    Ok(format!(
        "data:image/png;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    ))
}

/// Writes `report.md` (pictures linked) and `report.html` (one self-contained file: pictures
/// embedded, and the interactive `viewer` fragment, which may be empty) into `out`.
pub(super) fn write_report(
    out: &Path,
    s: &StudySummary,
    viewer: &str,
) -> Result<(), PipelineError> {
    let mut foot = Footnotes(Vec::new());
    let rows = member_rows(s, &mut foot);
    let parts = Parts {
        intro: intro(s),
        groups: group_section(s),
        rows,
        foot,
        sections: picture_sections(s),
    };
    let md = markdown(s, &parts);
    write_atomic(&out.join("report.md"), |w| w.write_all(md.as_bytes()))?;
    let h = html(out, s, &parts, viewer)?;
    write_atomic(&out.join("report.html"), |w| w.write_all(h.as_bytes()))?;
    Ok(())
}

/// What both forms of the report show: the introduction, the groups, the members' rows and
/// their footnotes, the pictures' sections.
struct Parts {
    intro: String,
    groups: Option<GroupSection>,
    rows: Vec<(MemberStatus, [String; 14])>,
    foot: Footnotes,
    sections: Vec<(String, String, String)>,
}

/// The report's introduction: the members, groups, K, the reference, the metric and the time,
/// and the members whose registration is doubtful, named.
fn intro(s: &StudySummary) -> String {
    let failed = s.shapes.iter().filter(|m| !m.is_ok()).count();
    let total: f64 = s.time_s.iter().map(|(_, t)| t).sum();
    let intro = format!(
        "{} members in shape space ({} failed) in {} group(s), remeshed over the icosphere K level {} and aligned to `{}`, {}; {}{} distances in {}. {:.1} s in all",
        s.names.len(),
        failed,
        s.groups.len(),
        s.options.level,
        s.reference.as_deref().unwrap_or("–"),
        if s.reference_rule.is_empty() { "no member parametrized" } else { s.reference_rule.as_str() },
        if s.options.register.is_some() { "registered groupwise into dense correspondence; " } else { "" },
        metric_name(s.options.metric, s.options.reparametrize),
        s.options.group,
        total
    );
    // The members whose registration is doubtful, named (the study inherits the pairwise
    // confidence of the chain registration that decided each member's basin).
    let doubtful: Vec<String> = s
        .shapes
        .iter()
        .filter_map(|m| {
            let c = m.register.as_ref()?.confidence?;
            (c < crate::register::confidence::WARN_BELOW).then(|| format!("{} ({c:.2})", m.name))
        })
        .collect();
    if s.options.register.is_none() {
        intro
    } else if doubtful.is_empty() {
        format!(
            "{intro}. Every registration has confidence at least {}",
            crate::register::confidence::WARN_BELOW
        )
    } else {
        format!(
            "{intro}. Doubtful correspondence (confidence below {}): {}",
            crate::register::confidence::WARN_BELOW,
            doubtful.join(", ")
        )
    }
}

/// The report in Markdown.
fn markdown(s: &StudySummary, parts: &Parts) -> String {
    let times = s
        .time_s
        .iter()
        .map(|(k, t)| format!("{k} {t:.1} s"))
        .collect::<Vec<_>>()
        .join(", ");
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Study of {} shapes\n\n{} ({times}).\n",
        s.shapes.len(),
        parts.intro
    );
    if let Some(g) = &parts.groups {
        let _ = writeln!(md, "## Groups\n");
        for p in &g.paragraphs {
            let _ = writeln!(md, "{p}\n");
        }
        md_table(&mut md, &g.table.0, &g.table.1);
        if !g.modes.1.is_empty() {
            let _ = writeln!(md, "\nWhere do they differ? The principal modes that separate the groups (the first {SHOWN_MODES} and any other with p < 0.05; each mode's scores tested with the same permutations):\n");
            md_table(&mut md, &g.modes.0, &g.modes.1);
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(md, "## Members\n");
    let head: Vec<String> = HEADERS.iter().map(|h| h.to_string()).collect();
    let cells: Vec<Vec<String>> = parts.rows.iter().map(|(_, r)| r.to_vec()).collect();
    md_table(&mut md, &head, &cells);
    for (n, a) in parts.foot.0.iter().enumerate() {
        let _ = writeln!(md, "\n[{}] {}.", n + 1, a.text);
    }
    for (file, title, what) in parts.sections.iter() {
        let _ = writeln!(md, "\n## {title}\n\n![{what}]({file})\n\n{what}.");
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
    md
}

/// The report in HTML, the pictures inlined and the 3D `viewer` after the groups.
fn html(
    out: &Path,
    s: &StudySummary,
    parts: &Parts,
    viewer: &str,
) -> Result<String, PipelineError> {
    let Parts {
        intro,
        groups,
        rows,
        foot,
        sections,
    } = parts;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Study of {} shapes</title>\n<style>body{{font-family:sans-serif;margin:2em;max-width:1400px}}table{{border-collapse:collapse;font-size:13px;margin:0.5em 0}}td,th{{border:1px solid #ccc;padding:3px 6px;text-align:right}}td:first-child,td:last-child,th:first-child,th:last-child{{text-align:left}}tr.failed{{background:#fde8e8}}img{{max-width:100%;border:1px solid #eee}}figure{{margin:1.5em 0}}.foot{{font-size:13px}}</style></head><body>\n",
        s.shapes.len()
    );
    let _ = writeln!(
        h,
        "<h1>Study of {} shapes</h1><p>{}.</p>",
        s.shapes.len(),
        esc(&intro.replace('`', ""))
    );
    if let Some(g) = &groups {
        let _ = writeln!(h, "<section id=\"groups\"><h2>Groups</h2>");
        for p in &g.paragraphs {
            let _ = writeln!(h, "<p>{}</p>", esc(p));
        }
        html_table(&mut h, "group-table", &g.table.0, &g.table.1);
        if !g.modes.1.is_empty() {
            let _ = writeln!(h, "<p>Where do they differ? The principal modes that separate the groups (the first {SHOWN_MODES} and any other with p &lt; 0.05; each mode's scores tested with the same permutations):</p>");
            html_table(&mut h, "mode-table", &g.modes.0, &g.modes.1);
        }
        let _ = writeln!(h, "</section>");
    }
    let _ = writeln!(h, "{viewer}");
    let _ = write!(h, "<h2>Members</h2><table id=\"members\"><tr>");
    for c in HEADERS {
        let _ = write!(h, "<th>{}</th>", esc(c));
    }
    let _ = writeln!(h, "</tr>");
    for (status, r) in rows.iter() {
        let class = status.as_str();
        let _ = write!(h, "<tr class=\"{class}\">");
        for c in r {
            let _ = write!(h, "<td>{}</td>", esc(c));
        }
        let _ = writeln!(h, "</tr>");
    }
    let _ = writeln!(h, "</table>");
    for (n, a) in foot.0.iter().enumerate() {
        let _ = writeln!(h, "<p class=\"foot\">[{}] {}.</p>", n + 1, esc(a.text));
    }
    for (file, title, what) in sections.iter() {
        let _ = writeln!(
            h,
            "<figure><h2>{}</h2><img src=\"{}\" alt=\"{}\"><figcaption>{}.</figcaption></figure>",
            esc(title),
            png_data_url(out, file)?,
            esc(what),
            esc(what)
        );
    }
    let _ = writeln!(h, "</body></html>");
    Ok(h)
}

/// How the report names the distances' metric, and for the elastic ones whether the pairs were
/// compared modulo reparametrization (the means, modes and geodesics are Kendall's whatever it
/// is).
fn metric_name(m: crate::elastic::Metric, reparametrize: bool) -> String {
    let modulo = if reparametrize {
        "modulo reparametrization"
    } else {
        "as parametrized"
    };
    match m {
        crate::elastic::Metric::Kendall => "Kendall".to_string(),
        crate::elastic::Metric::Srnf => {
            format!("SRNF (square-root normal field, {modulo}; means and modes in Kendall's space)")
        }
        crate::elastic::Metric::H2 => format!(
            "H² (elastic, default coefficients, {modulo}; means and modes in Kendall's space)"
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::metric_name;
    use crate::elastic::Metric;

    /// The report says whether elastic distances were taken modulo reparametrization.
    #[test]
    fn the_metric_names_the_reparametrization() {
        assert_eq!(metric_name(Metric::Kendall, true), "Kendall");
        assert!(metric_name(Metric::Srnf, true).contains("modulo reparametrization"));
        assert!(metric_name(Metric::H2, true).contains("modulo reparametrization"));
        assert!(metric_name(Metric::Srnf, false).contains("as parametrized"));
        assert!(metric_name(Metric::H2, false).contains("as parametrized"));
    }
}
