//! Pareto fronts of parametrization trade-offs: which results are not beaten on every measure at
//! once by another one. The ablation scores every map by its log² energy, the Hausdorff distance
//! of its remesh over K and the share of remesh triangles with a min angle below 5°
//! ([`RemeshTradeoff`]), all to be minimized; no single setting is best on all three, and the
//! non-dominated set is what a user chooses from.
//!
//! Point a *dominates* point b when a ≤ b in every coordinate and a < b in at least one. The
//! front is the set of points dominated by no other point. Points with a NaN coordinate (e.g. a
//! failed remesh) are never on the front and dominate nothing; equal points do not dominate each
//! other, so duplicates are all on the front or all off it. The direct pairwise test costs
//! O(n² N) for n points of N coordinates, nothing for the tens to hundreds of rows of an
//! ablation (a sort-based algorithm would only pay off in the thousands).

#[cfg(feature = "pictures")]
use crate::plot::{palette, LegendPosition, Marker, ScatterChart, ScatterSeries};
use serde::Serialize;
use std::io::Write;

/// The three measures of one parametrization that the ablation trades off, all lower-is-better.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub(crate) struct RemeshTradeoff {
    /// log² energy of the map (pure energy, as in [`super::MapMetrics::energies`]).
    pub log2_energy: f64,
    /// Two-sided Hausdorff distance of its remesh over K to the surface / bounding-box diagonal.
    pub hausdorff_rel: f64,
    /// Percent of the remesh triangles with a min angle below 5°.
    pub below_5deg_percent: f64,
}

impl RemeshTradeoff {
    /// The coordinates `[log2_energy, hausdorff_rel, below_5deg_percent]`.
    pub(crate) fn coordinates(&self) -> [f64; 3] {
        [
            self.log2_energy,
            self.hausdorff_rel,
            self.below_5deg_percent,
        ]
    }
}

/// Does `a` dominate `b` (≤ everywhere, < somewhere; false if either has a NaN).
pub(crate) fn dominates<const N: usize>(a: &[f64; N], b: &[f64; N]) -> bool {
    let mut strictly = false;
    for k in 0..N {
        if a[k].is_nan() || b[k].is_nan() || a[k] > b[k] {
            return false;
        }
        strictly |= a[k] < b[k];
    }
    strictly
}

/// Indices (increasing) of the points that no other point dominates, NaN points excluded.
pub(crate) fn non_dominated<const N: usize>(points: &[[f64; N]]) -> Vec<usize> {
    (0..points.len())
        .filter(|&i| {
            !points[i].iter().any(|x| x.is_nan())
                && !points.iter().any(|q| dominates(q, &points[i]))
        })
        .collect()
}

/// Indices (increasing) of the Pareto front of `items` over (log² energy, Hausdorff, share below
/// 5°).
pub(crate) fn pareto_front(items: &[RemeshTradeoff]) -> Vec<usize> {
    let pts: Vec<[f64; 3]> = items.iter().map(RemeshTradeoff::coordinates).collect();
    non_dominated(&pts)
}

/// One scored result of an ablation, for [`write_markdown`] and [`charts`].
#[derive(Debug, Clone)]
pub(crate) struct Labelled {
    /// Name of the configuration (e.g. `log2 exp 50 default`).
    pub label: String,
    /// Its measures.
    pub tradeoff: RemeshTradeoff,
    /// Whether it is the configuration of `ParamOptions::default()` (marked in both outputs).
    pub is_default: bool,
}

/// Writes a markdown section for one mesh: a heading, then a table with one row per result of
/// the front (`front`, indices into `items`), sorted by log² energy, numbered as in [`charts`],
/// and the rows of dominated defaults after it; the default is marked `default`.
pub(crate) fn write_markdown(
    w: &mut dyn Write,
    title: &str,
    items: &[Labelled],
    front: &[usize],
) -> std::io::Result<()> {
    writeln!(w, "\n### Pareto front: {title}\n")?;
    writeln!(
        w,
        "Non-dominated over (log2 energy, remesh Hausdorff, remesh triangles with min angle < 5°), \
         {} of {} results.\n",
        front.len(),
        items.len()
    )?;
    writeln!(
        w,
        "| # | configuration | E log2 | remesh Hausdorff % | < 5° % | on the front |"
    )?;
    writeln!(w, "|---|---|---|---|---|---|")?;
    for (n, i) in ordered(items, front).into_iter().enumerate() {
        let it = &items[i];
        let t = &it.tradeoff;
        writeln!(
            w,
            "| {} | {}{} | {:.4} | {:.3} | {:.2} | {} |",
            n + 1,
            it.label,
            if it.is_default { " (default)" } else { "" },
            t.log2_energy,
            100.0 * t.hausdorff_rel,
            t.below_5deg_percent,
            if front.contains(&i) { "yes" } else { "no" }
        )?;
    }
    Ok(())
}

/// The rows [`write_markdown`] lists and [`charts`] numbers: the front sorted by log² energy,
/// then the defaults that are not on it.
fn ordered(items: &[Labelled], front: &[usize]) -> Vec<usize> {
    let mut rows = front.to_vec();
    rows.sort_by(|&a, &b| {
        items[a]
            .tradeoff
            .log2_energy
            .total_cmp(&items[b].tradeoff.log2_energy)
    });
    rows.extend((0..items.len()).filter(|i| items[*i].is_default && !front.contains(i)));
    rows
}

#[cfg(feature = "pictures")]
/// Two scatter charts of one mesh's results: log² energy against the remesh Hausdorff distance
/// (% of the diagonal) and against the share of remesh triangles below 5° (%). Dominated results
/// are grey discs, the front blue discs numbered as in [`write_markdown`], the default an orange
/// ring around its point. Results with a non-finite measure are left out.
pub(crate) fn charts(title: &str, items: &[Labelled], front: &[usize]) -> [ScatterChart; 2] {
    let numbers: Vec<(usize, String)> = ordered(items, front)
        .into_iter()
        .enumerate()
        .map(|(n, i)| (i, (n + 1).to_string()))
        .collect();
    let finite = |i: usize| {
        items[i]
            .tradeoff
            .coordinates()
            .iter()
            .all(|x| x.is_finite())
    };
    let panel = |y_label: &str, y: &dyn Fn(&RemeshTradeoff) -> f64| {
        let mut c = ScatterChart::new(format!("{title}: {y_label}"));
        c.x_label = "log2 energy".into();
        c.y_label = y_label.into();
        c.legend = LegendPosition::UpperRight;
        let point = |i: usize| (items[i].tradeoff.log2_energy, y(&items[i].tradeoff));
        let dominated: Vec<(f64, f64)> = (0..items.len())
            .filter(|&i| finite(i) && !front.contains(&i))
            .map(point)
            .collect();
        if !dominated.is_empty() {
            let mut s = ScatterSeries::new("dominated", dominated);
            s.color = Some([150, 150, 150]);
            s.size = 4;
            c.series.push(s);
        }
        let on: Vec<usize> = front.iter().copied().filter(|&i| finite(i)).collect();
        if !on.is_empty() {
            let mut s = ScatterSeries::new("Pareto front", on.iter().map(|&i| point(i)).collect());
            s.color = Some(palette(0));
            s.labels = on
                .iter()
                .map(|i| {
                    numbers
                        .iter()
                        .find(|(j, _)| j == i)
                        .map_or(String::new(), |(_, n)| n.clone())
                })
                .collect();
            c.series.push(s);
        }
        let defaults: Vec<(f64, f64)> = (0..items.len())
            .filter(|&i| finite(i) && items[i].is_default)
            .map(point)
            .collect();
        if !defaults.is_empty() {
            let mut s = ScatterSeries::new("default", defaults);
            s.color = Some(palette(1));
            s.marker = Marker::Ring;
            s.size = 9;
            c.series.push(s);
        }
        c
    };
    [
        panel("remesh Hausdorff (% of diagonal)", &|t| {
            100.0 * t.hausdorff_rel
        }),
        panel("remesh triangles with min angle < 5° (%)", &|t| {
            t.below_5deg_percent
        }),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn front_of_a_known_set() {
        let p = [
            [1.0, 5.0],      // 0: front (best x)
            [2.0, 3.0],      // 1: front
            [3.0, 3.0],      // 2: dominated by 1
            [4.0, 1.0],      // 3: front (best y)
            [2.0, 3.0],      // 4: duplicate of 1: front too
            [5.0, 5.0],      // 5: dominated by everything
            [f64::NAN, 0.0], // 6: NaN: never on the front, dominates nothing
        ];
        assert_eq!(non_dominated(&p), vec![0, 1, 3, 4]);
        assert!(dominates(&p[1], &p[2]));
        assert!(!dominates(&p[1], &p[4]) && !dominates(&p[4], &p[1]));
        assert!(!dominates(&p[6], &p[3]) && !dominates(&p[3], &p[6]));
        // Every dominated point is dominated by a front point (a front exists for any finite set).
        let front = non_dominated(&p);
        for i in [2, 5] {
            assert!(front.iter().any(|&j| dominates(&p[j], &p[i])));
        }
        assert!(non_dominated::<2>(&[]).is_empty());
    }

    #[test]
    fn remesh_tradeoffs_in_three_measures() {
        let t = |e, h, s| RemeshTradeoff {
            log2_energy: e,
            hausdorff_rel: h,
            below_5deg_percent: s,
        };
        let items = [
            t(0.30, 0.0031, 5.4), // lowest energy: front
            t(0.34, 0.0026, 0.0), // front
            t(0.37, 0.0030, 0.8), // dominated by the second
            t(0.35, 0.0025, 0.1), // best Hausdorff: front
        ];
        assert_eq!(pareto_front(&items), vec![0, 1, 3]);
    }

    #[test]
    fn markdown_lists_the_front_by_energy_and_a_dominated_default() {
        let t = |e, h, s| RemeshTradeoff {
            log2_energy: e,
            hausdorff_rel: h,
            below_5deg_percent: s,
        };
        let items: Vec<Labelled> = [
            ("a", t(0.34, 0.0026, 0.0), false),
            ("b", t(0.30, 0.0031, 5.4), false),
            ("c", t(0.37, 0.0030, 0.8), true),
        ]
        .into_iter()
        .map(|(l, tr, d)| Labelled {
            label: l.into(),
            tradeoff: tr,
            is_default: d,
        })
        .collect();
        let front = pareto_front(&items.iter().map(|i| i.tradeoff).collect::<Vec<_>>());
        assert_eq!(front, vec![0, 1]);
        let mut out = Vec::new();
        write_markdown(&mut out, "m", &items, &front).unwrap();
        let md = String::from_utf8(out).unwrap();
        let rows: Vec<&str> = md
            .lines()
            .filter(|l| l.starts_with("| ") && !l.starts_with("| #"))
            .collect();
        assert_eq!(rows.len(), 3, "{md}");
        assert!(
            rows[0].starts_with("| 1 | b |") && rows[0].ends_with("| yes |"),
            "{md}"
        );
        assert!(rows[1].starts_with("| 2 | a |"), "{md}");
        assert!(
            rows[2].starts_with("| 3 | c (default) |") && rows[2].ends_with("| no |"),
            "{md}"
        );
        #[cfg(feature = "pictures")]
        let [h, s] = charts("m", &items, &front);
        #[cfg(feature = "pictures")]
        for c in [&h, &s] {
            assert_eq!(c.series.len(), 3);
            assert_eq!(c.series[1].labels, vec!["2".to_string(), "1".to_string()]);
            c.validate().unwrap();
        }
    }
}
