//! Studies of collections: member order and names, failures isolated with their reasons, the
//! outputs and report, the cache (a rerun recomputes nothing, a changed input only itself),
//! and results independent of the number of members processed at once.

use crate::common::{assert_keys, read_json};
use sphereshape::pipeline::{study, StudyOptions};
use sphereshape::progress::Silent;
use std::path::{Path, PathBuf};

/// Three small genus-0 shapes, a torus and a garbage file in `dir`, in that order.
fn inputs(dir: &Path) -> Vec<PathBuf> {
    let shapes = [
        ("blob.obj", sphereshape::shapes::bumpy_blob(2)),
        ("peanut.obj", sphereshape::shapes::peanut(2)),
        ("blob2.obj", sphereshape::shapes::bumpy_blob(3)),
        ("torus.obj", sphereshape::shapes::torus(12, 8)),
    ];
    let mut out = Vec::new();
    for (name, m) in shapes {
        let p = dir.join(name);
        sphereshape::io::write_mesh(&p, &m).unwrap();
        out.push(p);
    }
    let g = dir.join("garbage.obj");
    std::fs::write(&g, b"this is not a mesh\n").unwrap();
    out.push(g);
    out
}

/// The tests' base study: level 3, the rigid alignment only (`study --no-register`); the
/// registration has its own test below.
fn opts() -> StudyOptions {
    StudyOptions {
        level: 3,
        register: None,
        ..StudyOptions::default()
    }
}

#[test]
fn failures_are_isolated_and_the_outputs_written() {
    let d = crate::common::tmpdir("study", "isolation");
    let ins = inputs(&d);
    let out = d.join("out");
    let s = study(&ins, &out, &opts(), &Silent).unwrap();
    let names: Vec<&str> = s.shapes.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["blob", "peanut", "blob2", "torus", "garbage"]);
    let status: Vec<&str> = s.shapes.iter().map(|m| m.status.as_str()).collect();
    assert_eq!(status, ["ok", "ok", "ok", "failed", "failed"]);
    assert!(s.shapes[3].error.as_deref().unwrap().contains("genus 1"));
    assert!(s.shapes[4]
        .error
        .as_deref()
        .unwrap()
        .contains("garbage.obj"));
    assert_eq!(s.names, ["blob", "peanut", "blob2"]);
    assert_eq!(s.reference.as_deref(), Some("blob"));
    // The matrix: symmetric, zero diagonal; the two blobs (the same shape at two resolutions)
    // closer to each other than to the peanut.
    let m = &s.distances;
    assert_eq!(m.len(), 3);
    for (i, row) in m.iter().enumerate() {
        assert_eq!(row[i], 0.0);
        for (j, &d) in row.iter().enumerate() {
            assert_eq!(d, m[j][i]);
        }
    }
    assert!(m[0][2] < m[0][1] && m[0][2] < m[1][2], "{m:?}");
    assert_eq!(s.farthest.as_ref().unwrap().2, m[0][1].max(m[1][2]));
    crate::common::assert_files(
        &out,
        &[
            "summary.json",
            "distances.csv",
            "mean.obj",
            "mean.npy",
            "report.md",
            "report.html",
            "thumbnails.png",
            "distances.png",
            "mds.png",
            "mean.png",
            "pca_modes.png",
            "pca_variance.png",
            "geodesic.png",
            "members/blob_k3.npy",
        ],
    );
    let j = read_json(&out.join("summary.json"));
    assert_keys(
        &j,
        &[
            "shapes",
            "names",
            "distances",
            "mean",
            "pca",
            "time_s",
            "mds",
        ],
    );
    let pca = &j["pca"];
    let cum = pca["cumulative"].as_array().unwrap();
    assert!((cum.last().unwrap().as_f64().unwrap() - 1.0).abs() < 1e-12);
    // The report lists the failures with their reasons and embeds every picture (the PNG
    // file's bytes as a data: URL) and the 3D viewer.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("genus 1") && html.contains("garbage.obj"));
    // One self-contained file: every picture embedded, none linked.
    assert_eq!(
        html.matches("src=\"data:image/png;base64,").count(),
        s.pictures.len()
    );
    for p in &s.pictures {
        assert!(!html.contains(&format!("src=\"{p}\"")), "{p}");
    }
    use base64::Engine as _;
    for p in &s.pictures {
        let png = std::fs::read(out.join(p)).unwrap();
        let url = base64::engine::general_purpose::STANDARD.encode(png);
        assert!(
            html.contains(&format!("src=\"data:image/png;base64,{url}\"")),
            "{p}"
        );
    }
    assert_eq!(html.matches("<img ").count(), s.pictures.len());
    assert!(html.contains("<section id=\"viewer\">") && !html.contains("https://"));
    // The reference is the medoid of the first rigid pass, said so.
    assert!(s.reference_rule.contains("medoid"), "{}", s.reference_rule);
}

/// Two folders of two shapes each: `blobs/` (the bumpy blob at two resolutions) and `peanuts/`.
fn two_groups(dir: &Path) -> Vec<PathBuf> {
    let mut folders = Vec::new();
    for (group, make) in [
        (
            "blobs",
            sphereshape::shapes::bumpy_blob as fn(u32) -> sphereshape::mesh::Mesh,
        ),
        ("peanuts", sphereshape::shapes::peanut),
    ] {
        let g = dir.join(group);
        std::fs::create_dir_all(&g).unwrap();
        for level in [2, 3] {
            sphereshape::io::write_mesh(&g.join(format!("{group}{level}.obj")), &make(level))
                .unwrap();
        }
        folders.push(g);
    }
    folders
}

#[test]
fn folders_are_groups_and_the_groups_are_compared() {
    let d = crate::common::tmpdir("study", "groups");
    let folders = two_groups(&d);
    let out = d.join("out");
    let s = study(&folders, &out, &opts(), &Silent).unwrap();
    let groups: Vec<(&str, Vec<&str>)> = s
        .groups
        .iter()
        .map(|g| {
            (
                g.name.as_str(),
                g.members.iter().map(String::as_str).collect(),
            )
        })
        .collect();
    assert_eq!(
        groups,
        [
            ("blobs", vec!["blobs2", "blobs3"]),
            ("peanuts", vec!["peanuts2", "peanuts3"])
        ]
    );
    assert_eq!(s.shapes[2].group, "peanuts");
    // The same shape at two resolutions is its own nearest neighbour: 1-NN is exact, and the
    // grouping explains nearly all of the squared distances.
    let nn = s.nearest_neighbour.as_ref().unwrap();
    assert_eq!(nn.accuracy, 1.0);
    assert_eq!(nn.nearest, ["blobs3", "blobs2", "peanuts3", "peanuts2"]);
    let t = s.permanova.as_ref().unwrap();
    assert!(t.r_squared > 0.9, "{t:?}");
    // 2 + 2 members have 3 partitions, 2 of 6 labellings give the observed F: p ≈ 1/3.
    assert!(
        (t.p_value - 1.0 / 3.0).abs() < 4.0 * t.p_standard_error,
        "{t:?}"
    );
    assert_eq!(t.permutations, 9_999);
    // Each group's mean is nearer its own members than the other group's mean is.
    let (a, b) = (&s.groups[0], &s.groups[1]);
    assert!(a.dispersion_mean < s.group_mean_distances[0][1] / 2.0);
    assert!(b.dispersion_mean < s.group_mean_distances[0][1] / 2.0);
    assert_eq!(s.group_geodesic.as_ref().unwrap().0, "blobs");
    crate::common::assert_files(
        &out,
        &[
            "group_means/blobs.obj",
            "group_means/peanuts.obj",
            "group_means.png",
            "group_geodesic.png",
        ],
    );
    let j = read_json(&out.join("summary.json"));
    assert_keys(
        &j,
        &[
            "groups",
            "permanova",
            "nearest_neighbour",
            "mode_separation",
            "outliers",
            "group_mean_distances",
            "group_geodesic",
            "reference_rule",
            "cache_warnings",
        ],
    );
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("id=\"groups\"") && html.contains("PERMANOVA"));
    // A table of groups instead of the folders: one group for everything but peanuts3.
    let table: std::collections::BTreeMap<String, String> = [
        ("blobs2", "x"),
        ("blobs3", "x"),
        ("peanuts2", "x"),
        ("peanuts3", "y"),
    ]
    .into_iter()
    .map(|(a, b)| (a.to_string(), b.to_string()))
    .collect();
    let by_table = StudyOptions {
        groups: Some(table.clone()),
        ..opts()
    };
    let t = study(&folders, &d.join("table"), &by_table, &Silent).unwrap();
    assert_eq!(t.groups.len(), 2);
    assert_eq!(t.groups[1].members, ["peanuts3"]);
    assert_eq!(t.distances, s.distances);
    // A member missing from the table is an error before any work, naming it.
    let mut short = table;
    short.remove("blobs3");
    let e = study(
        &folders,
        &d.join("short"),
        &StudyOptions {
            groups: Some(short),
            ..opts()
        },
        &Silent,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("no group for blobs3"), "{e}");
}

#[test]
fn a_damaged_cache_entry_is_recomputed_with_a_warning() {
    let d = crate::common::tmpdir("study", "damaged");
    let ins: Vec<PathBuf> = inputs(&d).into_iter().take(3).collect();
    let out = d.join("out");
    let first = study(&ins, &out, &opts(), &Silent).unwrap();
    assert!(first.cache_warnings.is_empty());
    // Flip the lowest bit of one coordinate of every cached map (a change far below what any
    // range check could see) and of every cached remesh.
    let mut flipped = 0;
    for stage in ["param", "remesh"] {
        for e in std::fs::read_dir(out.join("cache").join(stage))
            .unwrap()
            .flatten()
        {
            let p = e.path();
            if p.extension().is_some_and(|x| x == "bin") {
                let mut b = std::fs::read(&p).unwrap();
                let n = b.len();
                b[n - 8] ^= 1;
                std::fs::write(&p, b).unwrap();
                flipped += 1;
            }
        }
    }
    assert_eq!(flipped, 6);
    let again = study(&ins, &out, &opts(), &Silent).unwrap();
    assert_eq!(again.cache_warnings.len(), 6, "{:#?}", again.cache_warnings);
    assert!(again.cache_warnings[0].contains("damaged"));
    for m in &again.shapes {
        assert!(m.is_ok(), "{}: {:?}", m.name, m.error);
        assert!(!m.param.as_ref().unwrap().cached, "{}", m.name);
    }
    assert_eq!(again.distances, first.distances);
    // Rewritten: the third run uses the cache again, without warnings.
    let third = study(&ins, &out, &opts(), &Silent).unwrap();
    assert!(third.cache_warnings.is_empty());
    assert!(third
        .shapes
        .iter()
        .all(|m| m.param.as_ref().unwrap().cached));
}

#[test]
fn the_cache_reuses_everything_and_a_changed_input_only_itself() {
    let d = crate::common::tmpdir("study", "cache");
    let ins = inputs(&d);
    let out = d.join("out");
    let first = study(&ins, &out, &opts(), &Silent).unwrap();
    assert!(first.shapes[..3]
        .iter()
        .all(|m| !m.param.as_ref().unwrap().cached));
    let again = study(&ins, &out, &opts(), &Silent).unwrap();
    for m in &again.shapes[..3] {
        assert!(m.param.as_ref().unwrap().cached, "{}", m.name);
        assert!(m.remesh.as_ref().unwrap().cached, "{}", m.name);
        if let Some(a) = &m.align {
            assert!(a.cached, "{}", m.name);
        }
    }
    // Bitwise the same results.
    assert_eq!(first.distances, again.distances);
    // Change one member (not the reference): only it is recomputed.
    sphereshape::io::write_mesh(&ins[1], &sphereshape::shapes::peanut(3)).unwrap();
    let third = study(&ins, &out, &opts(), &Silent).unwrap();
    let cached: Vec<bool> = third.shapes[..3]
        .iter()
        .map(|m| m.param.as_ref().unwrap().cached)
        .collect();
    assert_eq!(cached, [true, false, true]);
    assert!(third.shapes[2].align.as_ref().unwrap().cached);
    assert!(!third.shapes[1].align.as_ref().unwrap().cached);
    assert_eq!(third.distances[0][2], first.distances[0][2]);
    // Other options are other keys: a different level recomputes the remeshes only.
    let level2 = StudyOptions { level: 2, ..opts() };
    let fourth = study(&ins, &out, &level2, &Silent).unwrap();
    assert!(fourth.shapes[0].param.as_ref().unwrap().cached);
    assert!(!fourth.shapes[0].remesh.as_ref().unwrap().cached);
}

#[test]
fn results_do_not_depend_on_the_members_processed_at_once() {
    let d = crate::common::tmpdir("study", "jobs");
    let ins: Vec<PathBuf> = inputs(&d).into_iter().take(3).collect();
    let with_jobs = |dir: &str, jobs| {
        study(
            &ins,
            &d.join(dir),
            &StudyOptions { jobs, ..opts() },
            &Silent,
        )
        .unwrap()
    };
    let (a, b) = (with_jobs("a", 1), with_jobs("b", 3));
    assert_eq!(a.distances, b.distances);
    assert_eq!(
        std::fs::read(d.join("a/mean.npy")).unwrap(),
        std::fs::read(d.join("b/mean.npy")).unwrap()
    );
}

#[test]
fn cli_exit_codes_and_a_folder_input() {
    let d = crate::common::tmpdir("study", "cli");
    let ins = inputs(&d);
    // Folders are expanded to the meshes they hold.
    let o = crate::common::run(args![
        "study",
        &d,
        "--level",
        "2",
        "-o",
        d.join("out"),
        "-q"
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let err = String::from_utf8_lossy(&o.stderr);
    crate::common::assert_mentions(&err, &["torus.obj failed", "genus 1"]);
    let j = read_json(&d.join("out/summary.json"));
    assert_eq!(j["shapes"].as_array().unwrap().len(), 5);
    // One good member: exit 1, the failures still recorded.
    let o = crate::common::run(args![
        "study",
        &ins[0],
        &ins[3],
        "--level",
        "2",
        "-o",
        d.join("one"),
        "-q"
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(d.join("one/summary.json").is_file());
    // Bad options: exit 2 before any work.
    let o = crate::common::run(args![
        "study",
        &ins[0],
        "--reference",
        "nobody",
        "-o",
        d.join("bad")
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("reference"));
}

#[test]
fn registration_changes_the_remeshes_is_cached_and_keeps_failures_listed() {
    use sphereshape::register::group::GroupOptions;
    let d = crate::common::tmpdir("study", "register");
    let ins = inputs(&d);
    let reg = StudyOptions {
        register: Some(GroupOptions {
            pairwise: crate::common::small_register_options(),
            max_rounds: 1,
            ..GroupOptions::default()
        }),
        ..opts()
    };
    let rigid = study(&ins, &d.join("rigid"), &opts(), &Silent).unwrap();
    let first = study(&ins, &d.join("reg"), &reg, &Silent).unwrap();
    // The torus and the garbage file are still listed with their reasons.
    assert_eq!(first.names, rigid.names);
    assert!(first.shapes[3..].iter().all(|m| m.status == "failed"));
    let stage = |s: &sphereshape::pipeline::StudySummary, name: &str| {
        s.time_s.iter().find(|(n, _)| n == name).map(|(_, t)| *t)
    };
    assert!(stage(&rigid, "register").is_none());
    assert!(stage(&first, "register").is_some());
    // Every registered member carries its registration's figures: a bijective map (0 flips,
    // cover degree 1) that moved the correspondence, its log² energy beside the aligned map's.
    assert!(rigid.shapes.iter().all(|m| m.register.is_none()));
    for m in &first.shapes[..3] {
        let g = m.register.as_ref().expect("a registered member's figures");
        assert_eq!(g.flips, 0, "{}", m.name);
        assert!((g.cover_degree - 1.0).abs() < 1e-9, "{}", m.name);
        assert!(g.log2_before.is_finite() && g.log2_after.is_finite());
        assert!(!g.cached);
    }
    assert!(first.shapes[..3]
        .iter()
        .any(|m| m.register.as_ref().unwrap().mean_move_deg > 0.0));
    // The registered maps move K's points on the members: other remeshes, other distances.
    assert_ne!(first.distances, rigid.distances);
    // A rerun takes the registered maps from the cache: the same bits, every remesh cached.
    let again = study(&ins, &d.join("reg"), &reg, &Silent).unwrap();
    assert_eq!(again.distances, first.distances);
    assert!(again.shapes[..3]
        .iter()
        .all(|m| m.register.as_ref().is_some_and(|g| g.cached)));
    assert!(again.shapes[..3]
        .iter()
        .all(|m| m.remesh.as_ref().unwrap().cached));
}

#[test]
fn a_failed_members_message_keeps_its_commas_in_the_summary() {
    // Two good members and an open cube, whose message lists its boundary edges as `(a, b)`.
    let test = "a_failed_members_message_keeps_its_commas_in_the_summary";
    let cube = shared_data_or_return!(test).join("fixtures/negative_cube_open.obj");
    let d = crate::common::tmpdir("study", "commas");
    let mut ins: Vec<PathBuf> = inputs(&d).into_iter().take(2).collect();
    ins.push(cube);
    let out = d.join("out");
    let s = study(&ins, &out, &opts(), &Silent).unwrap();
    let edges =
        "8 boundary edges: (1, 9), (1, 19), (3, 16), (3, 19), (5, 8), (5, 9), (7, 8), (7, 16)";
    let cube = &s.shapes[2];
    assert_eq!(cube.status, "failed");
    assert!(cube.error.as_deref().unwrap().contains(edges), "{cube:?}");
    // summary.json holds the message as the library wrote it, commas and all.
    let j = read_json(&out.join("summary.json"));
    assert_eq!(j["shapes"][2]["status"], "failed");
    let e = j["shapes"][2]["error"].as_str().unwrap();
    assert!(e.contains(edges), "{e}");
    assert_eq!(Some(e), cube.error.as_deref());
    assert_eq!(j["shapes"][0]["status"], "ok");
}

/// Two folders of three shapes each (the bumpy blob and the peanut at three resolutions).
fn two_groups_of_three(dir: &Path) -> Vec<PathBuf> {
    let mut folders = Vec::new();
    for (group, make) in [
        (
            "blobs",
            sphereshape::shapes::bumpy_blob as fn(u32) -> sphereshape::mesh::Mesh,
        ),
        ("peanuts", sphereshape::shapes::peanut),
    ] {
        let g = dir.join(group);
        std::fs::create_dir_all(&g).unwrap();
        for level in [2, 3, 4] {
            sphereshape::io::write_mesh(&g.join(format!("{group}{level}.obj")), &make(level))
                .unwrap();
        }
        folders.push(g);
    }
    folders
}

#[test]
fn vertex_tests_covariates_and_exports_are_written_and_listed() {
    let d = crate::common::tmpdir("study", "vertex");
    let folders = two_groups_of_three(&d);
    let csv = "name,age,site\nblobs2,30,x\nblobs3,41,y\nblobs4,52,x\npeanuts2,33,y\npeanuts3,47,x\npeanuts4,58,y\n";
    let covariates = sphereshape::pipeline::study::parse_covariates_csv(csv, "c.csv").unwrap();
    let o = StudyOptions {
        level: 2,
        vertex_tests: Some(sphereshape::stats::VertexTestOptions {
            permutations: 199,
            ..Default::default()
        }),
        covariates: Some(covariates.clone()),
        test: Some("age".into()),
        ..opts()
    };
    let out = d.join("out");
    let s = study(&folders, &out, &o, &Silent).unwrap();
    let v = s.vertex_tests.as_ref().unwrap();
    assert_eq!(v.contrasts.len(), 1);
    let c = &v.contrasts[0];
    assert_eq!(c.groups, ["blobs".to_string(), "peanuts".to_string()]);
    assert_eq!(c.sizes, [3, 3]);
    // The blob and the peanut differ everywhere, but 3 + 3 members have 20 partitions (10 up
    // to the swap of equal groups): the smallest p is 2/20 by the exact count, so nothing is
    // flagged at 0.05 and the permutation p-values reach about 0.1, not below.
    assert!(
        c.hotelling.min_p_fwe > 0.05 && c.hotelling.min_p_fwe < 0.2,
        "{c:?}"
    );
    let header = std::fs::read_to_string(out.join(&c.files[0])).unwrap();
    let first = header.lines().next().unwrap();
    assert_eq!(
        first,
        sphereshape::pipeline::study::CONTRAST_COLUMNS.join(",")
    );
    assert_eq!(header.lines().count(), 1 + 162);
    let (shape, _) = sphereshape::io::read_npy_f64_matrix(&out.join(&c.files[1])).unwrap();
    assert_eq!(shape, vec![162, 25]);
    let m = v.model.as_ref().unwrap();
    assert_eq!(m.term, "age");
    assert_eq!(m.nuisance, ["group", "site"]);
    assert_eq!(m.df, [1, 2]);
    assert_eq!(v.adonis.len(), 2);
    let names: Vec<&str> = v.adonis[0].terms.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["group", "age", "site"]);
    for f in m.files.iter().chain(&v.exports).chain(
        ["vertex_tests/blobs_vs_peanuts.png", "model_quality.png"]
            .iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .iter(),
    ) {
        assert!(out.join(f).is_file(), "{f}");
    }
    let scores = std::fs::read_to_string(out.join("pca_scores.csv")).unwrap();
    assert!(scores.starts_with("name,group,mode_1,"), "{scores}");
    assert_eq!(scores.lines().count(), 7);
    let q = s.model_quality.as_ref().unwrap();
    assert_eq!(q.compactness.len(), 5);
    assert!((q.compactness[4] - 1.0).abs() < 1e-12);
    let j = read_json(&out.join("summary.json"));
    assert_keys(&j, &["vertex_tests", "model_quality"]);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("id=\"viewer-color\"") && html.contains("effect peanuts − blobs"));
    // Every picture embedded, the per-vertex maps and the model's quality curves among them.
    assert_eq!(html.matches("<img ").count(), s.pictures.len());
    assert!(html.contains("Where blobs and peanuts differ") && html.contains("Model quality"));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains("(vertex_tests/blobs_vs_peanuts.png)") && md.contains("(model_quality.png)")
    );
    // A member without a row of covariates, and an unknown term, are errors naming them.
    let mut short = covariates.clone();
    short.rows.remove("peanuts3");
    let e = study(
        &folders,
        &d.join("short"),
        &StudyOptions {
            covariates: Some(short),
            ..o.clone()
        },
        &Silent,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("member peanuts3"), "{e}");
    let e = study(
        &folders,
        &d.join("term"),
        &StudyOptions {
            test: Some("weight".into()),
            ..o
        },
        &Silent,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("weight") && e.contains("group, age, site"),
        "{e}"
    );
}
