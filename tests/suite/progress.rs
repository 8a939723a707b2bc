//! Progress reporting: every phase announced with a number of steps ends with its counter at
//! that number (phases whose steps run in parallel count them as they finish, loops that stop
//! early report their total), phases are balanced and the counts never go back. Small
//! generated shapes: seconds.

use crate::common::small_register_options;
use sphereshape::progress::Progress;
use sphereshape::register::group::GroupOptions;
use sphereshape::remesh::ParametrizedSurface;
use std::sync::Mutex;

/// A phase as recorded: name, total, last count.
type Phase = (String, Option<u64>, u64);

/// Records every phase: open ones on a stack, finished ones in order, and every count that went
/// back.
#[derive(Default)]
struct Recorder {
    open: Mutex<Vec<Phase>>,
    ended: Mutex<Vec<Phase>>,
    backwards: Mutex<Vec<String>>,
}

impl Progress for Recorder {
    fn begin(&self, phase: &str, total: Option<u64>) {
        self.open
            .lock()
            .unwrap()
            .push((phase.to_string(), total, 0));
    }
    fn advance(&self, done: u64) {
        let mut open = self.open.lock().unwrap();
        let p = open.last_mut().expect("advance outside of any phase");
        if done < p.2 {
            self.backwards
                .lock()
                .unwrap()
                .push(format!("{}: {} after {}", p.0, done, p.2));
        }
        p.2 = done;
    }
    fn end(&self) {
        let p = self.open.lock().unwrap().pop().expect("end without begin");
        self.ended.lock().unwrap().push(p);
    }
}

impl Recorder {
    /// Asserts that every phase ended, each with a total at it, and returns the phases' names.
    fn assert_complete(&self, what: &str) -> Vec<String> {
        let open = self.open.lock().unwrap();
        assert!(open.is_empty(), "{what}: phases left open: {open:?}");
        let back = self.backwards.lock().unwrap();
        assert!(back.is_empty(), "{what}: counts went back: {back:?}");
        let ended = self.ended.lock().unwrap();
        let short: Vec<String> = ended
            .iter()
            .filter(|(_, total, done)| total.is_some_and(|t| *done != t))
            .map(|(name, total, done)| format!("{name}: {done}/{}", total.unwrap_or(0)))
            .collect();
        assert!(
            short.is_empty(),
            "{what}: phases ended short of their total: {short:?}"
        );
        ended.iter().map(|p| p.0.clone()).collect()
    }
}

fn parametrized(mesh: sphereshape::mesh::Mesh) -> ParametrizedSurface {
    let p =
        sphereshape::param::parametrize(&mesh, &Default::default(), &sphereshape::progress::Silent)
            .unwrap();
    let s = mesh.with_positions(p.sphere).unwrap();
    ParametrizedSurface::new(mesh, &s).unwrap()
}

#[test]
fn parametrization_phases_end_at_their_totals() {
    let rec = Recorder::default();
    let mesh = sphereshape::shapes::bumpy_blob(3);
    sphereshape::param::parametrize(&mesh, &Default::default(), &rec).unwrap();
    let names = rec.assert_complete("parametrize");
    // The final sweeps converge before their bound; the Newton rounds follow.
    for want in [
        "decimation",
        "vertex splits",
        "final sweeps",
        "projected Newton rounds",
    ] {
        assert!(
            names.iter().any(|n| n == want),
            "no phase {want} in {names:?}"
        );
    }
}

#[test]
fn pairwise_and_groupwise_registration_phases_end_at_their_totals() {
    let a = parametrized(sphereshape::shapes::peanut(2));
    let b = parametrized(sphereshape::shapes::bumpy_blob(2));
    let c = parametrized(sphereshape::shapes::peanut(3));
    let rec = Recorder::default();
    sphereshape::register::register(&a, &b, &small_register_options(), &rec).unwrap();
    let names = rec.assert_complete("register");
    assert!(names.iter().any(|n| n == "warp"), "{names:?}");

    // The groupwise phases run their members in parallel: one step as each finishes.
    let rec = Recorder::default();
    let opts = GroupOptions {
        pairwise: small_register_options(),
        level: 2,
        max_rounds: 1,
        ..GroupOptions::default()
    };
    sphereshape::register::group::register_group(&[a, b, c], &opts, &rec).unwrap();
    let names = rec.assert_complete("register_group");
    for want in ["eigenpairs", "chain", "round 1"] {
        assert!(
            names.iter().any(|n| n == want),
            "no phase {want} in {names:?}"
        );
    }
}

#[test]
fn chain_ablation_and_study_phases_end_at_their_totals() {
    use sphereshape::pipeline::{ablate, chain, study};
    let meshes = [
        sphereshape::shapes::peanut(2),
        sphereshape::shapes::bumpy_blob(2),
        sphereshape::shapes::peanut(3),
    ];
    let rec = Recorder::default();
    let opts = sphereshape::pipeline::ChainOptions {
        level: 2,
        ..Default::default()
    };
    chain(&meshes, &opts, &rec).unwrap();
    rec.assert_complete("chain");

    let rec = Recorder::default();
    let inputs: Vec<_> = meshes
        .iter()
        .enumerate()
        .map(|(i, m)| (format!("mesh {i}"), Ok(m.clone())))
        .collect();
    let opts = sphereshape::pipeline::AblationOptions {
        energies: vec![sphereshape::param::Energy::Log2],
        flattens: vec![sphereshape::param::Flatten::Exp],
        guards: vec![Some(50.0)],
        ..Default::default()
    };
    ablate(&inputs, &opts, &rec).unwrap();
    rec.assert_complete("ablate");

    let d = crate::common::tmpdir("progress", "study");
    let paths: Vec<_> = meshes
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let p = d.join(format!("m{i}.obj"));
            sphereshape::io::write_mesh(&p, m).unwrap();
            p
        })
        .collect();
    let rec = Recorder::default();
    let opts = sphereshape::pipeline::StudyOptions {
        level: 2,
        pca_modes: 1,
        register: Some(GroupOptions {
            pairwise: small_register_options(),
            level: 2,
            max_rounds: 1,
            ..GroupOptions::default()
        }),
        ..Default::default()
    };
    study(&paths, &d.join("out"), &opts, &rec).unwrap();
    let names = rec.assert_complete("study");
    for want in ["param", "align", "eigenpairs", "round 1", "remesh"] {
        assert!(
            names.iter().any(|n| n == want),
            "no phase {want} in {names:?}"
        );
    }
}
