//! The remedies the library's messages suggest, each with the command-line flags it names and
//! the commands that accept them, so that every piece of advice can be followed as printed: a
//! test of the command line parses every `(command, arguments)` pair of [`ALL`] with the
//! command line's own parser, and another finds every `--flag` in the library's messages and
//! requires it to be one of [`ALL`]'s.
//!
//! A message that ends with the text of one of `FOOTNOTED` prints the finding first and this
//! advice last, so that a report can show the finding per member and the advice once per kind.

/// One remedy: its text (as printed, after the finding) and the flags it names.
#[derive(Debug)]
pub struct Advice {
    /// What the advice is about (`align-ambiguous`, `remesh-slivers`, ...).
    pub kind: &'static str,
    /// The advice as printed.
    pub text: &'static str,
    /// `(command, arguments)` pairs that the advice names, each accepted by that command.
    pub flags: &'static [(&'static str, &'static str)],
}

/// An ambiguous alignment ([`crate::align::AlignResult::warning`]).
pub(crate) const ALIGN_AMBIGUOUS: Advice = Advice {
    kind: "align-ambiguous",
    text: "The shape may be nearly symmetric (front/back, left/right); check the aligned result, \
           or compare the candidates' choice by `--select objective` and by `--select shape` \
           (flags of align and study)",
    flags: &[
        ("align", "--select objective"),
        ("align", "--select shape"),
        ("study", "--select objective"),
        ("study", "--select shape"),
    ],
};

/// Many slivers in a remesh ([`crate::remesh::QualityReport::warnings`]).
pub(crate) const REMESH_SLIVERS: Advice = Advice {
    kind: "remesh-slivers",
    text: "A parametrization with a higher price on slivers helps (`--remesh-terms sliver=0.6`, \
           a flag of param, study and of remesh without a sphere, or `--max-anisotropy 10`, a \
           flag of param and study), at some cost in distortion",
    flags: &[
        ("param", "--remesh-terms sliver=0.6"),
        ("remesh", "--remesh-terms sliver=0.6"),
        ("param", "--max-anisotropy 10"),
        ("study", "--remesh-terms sliver=0.6"),
        ("study", "--max-anisotropy 10"),
    ],
};

/// A remesh far from its input ([`crate::remesh::QualityReport::warnings`]).
pub(crate) const REMESH_HAUSDORFF: Advice = Advice {
    kind: "remesh-hausdorff",
    text: "A finer K (`--level 6` has 4× the points of level 5; a flag of remesh and study) or a \
           parametrization with less area distortion (`--energy stretch`, a flag of param and \
           study) helps",
    flags: &[
        ("remesh", "--level 6"),
        ("study", "--level 6"),
        ("param", "--energy stretch"),
        ("study", "--energy stretch"),
    ],
};

/// Signatures that still disagree after a registration ([`crate::register`]).
pub(crate) const REGISTER_MISMATCH: Advice = Advice {
    kind: "register-mismatch",
    text: "The maps may not correspond; make both with param's defaults (`--remesh-terms none`)",
    flags: &[("param", "--remesh-terms none")],
};

/// Shapes that do not share a connectivity ([`crate::pipeline::shapes`]).
pub(crate) const USE_CHAIN: Advice = Advice {
    kind: "use-chain",
    text: "for meshes of different connectivity use `--chain 5` (any level L; a flag of \
           distance, mean, pca and geodesic; Rust: pipeline::chain, Python: sphereshape.chain), \
           which parametrizes, aligns and remeshes them over the icosphere K first",
    flags: &[
        ("distance", "--chain 5"),
        ("mean", "--chain 5"),
        ("pca", "--chain 5"),
        ("geodesic", "--chain 5"),
    ],
};

/// `.npy` clouds of K without faces ([`crate::pipeline::shapes`]).
pub(crate) const USE_TEMPLATE: Advice = Advice {
    kind: "use-template",
    text: "give K itself as the template mesh (`--template K.obj`, a flag of distance, mean, pca \
           and geodesic)",
    flags: &[
        ("distance", "--template K.obj"),
        ("mean", "--template K.obj"),
        ("pca", "--template K.obj"),
        ("geodesic", "--template K.obj"),
    ],
};

/// A parametrization level or the final level stopped by its sweep cap
/// ([`crate::param::ParamReport`]'s phase notes).
pub(crate) const SWEEP_CAPS: Advice = Advice {
    kind: "sweep-caps",
    text: "raise the caps (`--level-sweeps 400`, `--final-sweeps 4000`, flags of param)",
    flags: &[
        ("param", "--level-sweeps 400"),
        ("param", "--final-sweeps 4000"),
    ],
};

/// A label map whose surface has tunnels ([`crate::volume::VolumeError::Genus`]).
pub(crate) const LABEL_TUNNELS: Advice = Advice {
    kind: "label-tunnels",
    text: "a morphological closing of radius R voxels fills tunnels up to about 2R voxels wide \
           (`--close 1`, a flag of surface, or the option `closing` of the library's \
           SurfaceOptions)",
    flags: &[("surface", "--close 1")],
};

/// An ambiguous upright view ([`crate::view::Orientation::notes`]).
pub(crate) const VIEW_AMBIGUOUS: Advice = Advice {
    kind: "view-ambiguous",
    text: "give the view yourself: `--up y` (or x, z, -x, -y, -z) and `--view 30,20` (flags of \
           render, mean, pca, geodesic and study)",
    flags: &[
        ("render", "--up y"),
        ("render", "--view 30,20"),
        ("mean", "--up y"),
        ("mean", "--view 30,20"),
        ("pca", "--up y"),
        ("pca", "--view 30,20"),
        ("geodesic", "--up y"),
        ("geodesic", "--view 30,20"),
        ("study", "--up y"),
        ("study", "--view 30,20"),
    ],
};

/// The advice a report prints once per kind, as a footnote.
pub(crate) const FOOTNOTED: &[&Advice] = &[&ALIGN_AMBIGUOUS, &REMESH_SLIVERS, &REMESH_HAUSDORFF];

/// Every remedy of the library.
pub const ALL: &[&Advice] = &[
    &ALIGN_AMBIGUOUS,
    &REMESH_SLIVERS,
    &REMESH_HAUSDORFF,
    &REGISTER_MISMATCH,
    &USE_CHAIN,
    &USE_TEMPLATE,
    &SWEEP_CAPS,
    &LABEL_TUNNELS,
    &VIEW_AMBIGUOUS,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_advice_quotes_the_flags_it_names() {
        for a in ALL {
            assert!(!a.flags.is_empty(), "{}", a.kind);
            for (_, args) in a.flags {
                assert!(
                    a.text.contains(&format!("`{args}`")) || a.text.contains(args),
                    "{}: {args}",
                    a.kind
                );
            }
        }
    }
}
