//! What the shape-space subcommands share: loading shapes in correspondence (files, or raw
//! meshes through the chain with `--chain L`), and pictures of pre-shapes with one scale and one
//! view.

use crate::io::write_mesh;
use crate::io::write_npy_positions;
use crate::pipeline::why_not_over_k;
use crate::pipeline::{chain, load_shapes, shapes_from_chain, ChainOptions, ShapeSet};
use crate::procrustes::Group;
use crate::render::{render, Panel, RenderOptions, Rendered, Up, View};
use crate::sphere::icosphere;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// Options shared by the shape-space subcommands.
#[derive(clap::Args)]
pub(crate) struct ShapeArgs {
    /// Orthogonal group quotiented out: o3 (rotations and reflections, as Mio, Bowers et al.)
    /// or so3 (rotations only). Default o3 (with `--options`: the file's `group`, o3 when it
    /// has none).
    #[arg(long, value_parser = super::named::<Group>())]
    pub(crate) group: Option<Group>,
    /// Mesh giving the faces when every input is an `.npy` cloud.
    #[arg(long)]
    pub(crate) template: Option<PathBuf>,
    /// Inputs are raw closed genus-0 meshes of any connectivity: parametrize each (`param`
    /// defaults), align each parametrization to the first input's (`align` defaults, on K of
    /// level min(L, 5)), remesh each over the icosphere K of level L, then analyse the remeshes.
    #[arg(long, value_name = "L", value_parser = clap::value_parser!(u32).range(1..=8))]
    pub(crate) chain: Option<u32>,
    /// With `--chain`: also write, per input, its sphere (`NAME_sphere.obj`), aligned sphere
    /// (`NAME_aligned_sphere.obj`) and remesh over K (`NAME_kL.obj`, `NAME_kL.npy`) into DIR.
    #[arg(long, value_name = "DIR", requires = "chain")]
    pub(crate) chain_dir: Option<PathBuf>,
    /// With `--chain`: register the family groupwise after the alignment (every member
    /// registered to the first, then to the family's evolving Karcher mean; `register`
    /// defaults) and remesh each input through its registered map (also written as
    /// `NAME_registered_sphere.obj` with `--chain-dir`).
    #[arg(long, requires = "chain")]
    pub(crate) register: bool,
}

impl ShapeArgs {
    /// The group: `--group`, or the library's default (o3).
    pub(crate) fn group(&self) -> Group {
        self.group.unwrap_or_default()
    }
}

/// The shape metric and the H² options shared by `geodesic`, `distance`, `mean` and `study`.
#[derive(clap::Args, Clone)]
pub(crate) struct MetricArgs {
    /// Shape metric: kendall (Kendall's shape space of the point clouds), srnf (square-root
    /// normal fields, distances only) or h2 (the second-order Sobolev elastic metric; needs
    /// the shapes' faces). See docs/elastic.md.
    #[arg(long, value_parser = super::named::<crate::elastic::Metric>(), default_value_t = crate::elastic::Metric::Kendall)]
    pub(crate) metric: crate::elastic::Metric,
    /// H² coefficients: a preset (stretch, second-order, bend, first-order, h1) or six numbers
    /// a0,a1,b1,c1,d1,a2 (default: the options' `coefficients`, the stretch preset).
    #[arg(long)]
    pub(crate) coefficients: Option<String>,
    /// H²: a stage of path straightening stops when the energy fell by less than this,
    /// relative, over the options' `window` iterations (default: the options' `tolerance`,
    /// 1e-7).
    #[arg(long)]
    pub(crate) tolerance: Option<f64>,
    /// H²: iterations per stage at most (default: the options' `max_iterations`, 5000).
    #[arg(long)]
    pub(crate) max_iterations: Option<usize>,
    /// srnf and h2 on shapes over the icosphere K: compare the shapes as parametrized, without
    /// the default search over reparametrizations of the second shape of every pair (B's
    /// sphere map composed with a flip-free warp minimizing the SRNF distance; docs/elastic.md).
    #[arg(long)]
    pub(crate) no_reparam: bool,
}

impl MetricArgs {
    /// The H² geodesic options: `base` (the library's defaults, or an options file) with these
    /// flags over it, checked.
    pub(crate) fn geodesic_options(
        &self,
        base: crate::elastic::GeodesicOptions,
    ) -> Result<crate::elastic::GeodesicOptions> {
        let mut o = base;
        if let Some(c) = &self.coefficients {
            o.coefficients = crate::elastic::Coefficients::parse(c)?;
        }
        if let Some(t) = self.tolerance {
            o.tolerance = t;
        }
        if let Some(m) = self.max_iterations {
            o.max_iterations = m;
        }
        o.reparametrize &= !self.no_reparam;
        o.validate()?;
        Ok(o)
    }
}

/// Options of type `T` from a JSON file (any subset of its fields, the others at the library's
/// defaults; an unknown name is an error), or the defaults without a file.
pub(crate) fn options_file<T: serde::de::DeserializeOwned + Default>(
    path: Option<&std::path::Path>,
    what: &str,
) -> Result<T> {
    let Some(p) = path else {
        return Ok(T::default());
    };
    let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not valid {what}", p.display()))
}

/// Loads the inputs as shapes in correspondence: files (meshes of one connectivity, `.npy`
/// clouds), or with `--chain L` raw meshes through the pipeline first.
pub(crate) fn load(
    inputs: &[PathBuf],
    args: &ShapeArgs,
    progress: &super::CliProgress,
) -> Result<ShapeSet> {
    let Some(level) = args.chain else {
        return Ok(load_shapes(inputs, args.template.as_deref())?);
    };
    if args.template.is_some() {
        anyhow::bail!(
            "--template and --chain exclude each other: the chain's remeshes have K's faces"
        );
    }
    if let Some(d) = &args.chain_dir {
        crate::io::prepare_output_dir(d)?;
    }
    let mut meshes = Vec::with_capacity(inputs.len());
    for p in inputs {
        meshes.push(super::load_mesh(p)?);
    }
    let names: Vec<String> = inputs.iter().map(|p| p.display().to_string()).collect();
    let opts = ChainOptions {
        level,
        register: args
            .register
            .then(crate::register::group::GroupOptions::default),
        ..ChainOptions::default()
    };
    let chain = chain(&meshes, &opts, progress).map_err(|e| match e {
        crate::pipeline::PipelineError::Input { index, source, .. } => {
            anyhow::anyhow!(
                "{}",
                super::about(&inputs[index].display().to_string(), &source.to_string())
            )
        }
        e => e.into(),
    })?;
    for (i, m) in chain.members.iter().enumerate() {
        if let Some(w) = m.alignment.as_ref().and_then(|r| r.warning()) {
            progress.println(&format!(
                "sphereshape: warning: aligning {} to {}: {w}",
                inputs[i].display(),
                inputs[0].display()
            ));
        }
    }
    if let Some(d) = &args.chain_dir {
        for (p, m) in inputs.iter().zip(&chain.members) {
            let stem = p
                .file_stem()
                .map_or_else(|| "input".into(), |s| s.to_string_lossy().into_owned());
            let mesh = super::load_mesh(p)?;
            write_mesh(
                &d.join(format!("{stem}_sphere.obj")),
                &mesh.with_positions(m.parametrization.sphere.clone())?,
            )?;
            write_mesh(
                &d.join(format!("{stem}_aligned_sphere.obj")),
                &mesh.with_positions(m.aligned_sphere())?,
            )?;
            if let Some(r) = &m.registered {
                write_mesh(
                    &d.join(format!("{stem}_registered_sphere.obj")),
                    &mesh.with_positions(r.clone())?,
                )?;
            }
            write_mesh(&d.join(format!("{stem}_k{level}.obj")), &m.remesh.mesh)?;
            write_npy_positions(
                &d.join(format!("{stem}_k{level}.npy")),
                m.remesh.mesh.positions(),
            )?;
        }
    }
    println!(
        "chain: {} inputs parametrized, aligned to {}{} and remeshed over K level {level} ({} points) in {:.2} s",
        inputs.len(),
        inputs[0].display(),
        match &chain.registration {
            Some(r) => format!(
                ", registered groupwise ({} rounds, {:.2} s)",
                r.rounds.len(),
                r.time_s
            ),
            None => String::new(),
        },
        chain.k.num_vertices(),
        chain.time_s
    );
    Ok(shapes_from_chain(&chain, &names)?)
}

/// Writes a pre-shape as a mesh at the inputs' mean size, or explains why it cannot.
pub(crate) fn write_preshape_mesh(
    path: &Path,
    preshape: &[[f64; 3]],
    set: &ShapeSet,
) -> Result<()> {
    let Some(mesh) = set.mesh_of(preshape) else {
        anyhow::bail!(
            "{}: the inputs have no faces (all .npy); give --template MESH to write meshes",
            path.display()
        );
    };
    write_mesh(path, &mesh?)?;
    Ok(())
}

/// The icosphere K (level and mesh) the shapes live over, or the one-line error of a feature
/// (`what`) that needs shapes remeshed over K.
pub(crate) fn require_k(set: &ShapeSet, what: &str) -> Result<(u32, crate::mesh::Mesh)> {
    let points = set.clouds.first().map_or(0, |c| c.len());
    match set.k_level() {
        Some(l) => Ok((l, icosphere(l)?)),
        None => anyhow::bail!(
            "{what} needs shapes remeshed over the icosphere K (`sphereshape remesh --level L`), but {}",
            why_not_over_k(points, set.faces.as_deref())
        ),
    }
}

/// Picture options shared by `geodesic`, `pca` and `mean` (the same meaning as in `render`).
#[derive(clap::Args, Clone)]
pub(crate) struct PictureArgs {
    /// Camera azimuth,elevation in degrees of the picture (one fixed view for every panel),
    /// measured in the up frame (`--up`).
    #[arg(long, default_value = "30,20", value_parser = super::view::parse_view, allow_hyphen_values = true)]
    pub(crate) view: (f64, f64),
    /// Up in the picture: auto (the shapes' own upright frame, one for every panel, as
    /// `render --up auto`) or a world axis x, y, z, -x, -y, -z.
    #[arg(long, value_parser = super::named::<Up>(), default_value_t = Up::Auto, allow_hyphen_values = true)]
    pub(crate) up: Up,
    /// Picture size WxH (default: 320 × 320 per panel).
    #[arg(long, value_parser = super::parse_size)]
    pub(crate) size: Option<(u32, u32)>,
}

impl PictureArgs {
    /// Render options for `columns × rows` panels, all at one scale (the largest bounding
    /// sphere), so growth and shrinkage along a path stay visible.
    pub(crate) fn options(&self, columns: u32, rows: u32) -> RenderOptions {
        let (width, height) = self.size.unwrap_or((320 * columns, 320 * rows));
        RenderOptions {
            width,
            height,
            columns: Some(columns),
            view: View {
                azimuth_deg: self.view.0,
                elevation_deg: self.view.1,
                up: self.up,
            },
            same_scale: true,
            ..RenderOptions::default()
        }
    }
}

/// Renders the panels (row-major, `columns` per row) and writes the PNG atomically.
pub(crate) fn write_picture(
    path: &Path,
    panels: &[Panel],
    columns: u32,
    args: &PictureArgs,
) -> Result<Rendered> {
    let columns = columns.max(1);
    let rows = (panels.len() as u32).div_ceil(columns).max(1);
    let r = render(panels, &args.options(columns, rows))
        .with_context(|| format!("rendering {}", path.display()))?;
    r.image.write_png(path)?;
    super::view::print_view_notes(r.orientation.as_ref());
    Ok(r)
}
