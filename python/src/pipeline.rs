//! The stages chained: the chain, the ablation, shapes in correspondence, the study and its
//! parts, and every operation's default options.

use crate::convert::*;
use numpy::{PyArray2, PyArray3, PyReadonlyArray2};
use pyo3::prelude::*;
use std::path::PathBuf;

/// Per member: sphere points, aligned sphere points, remesh positions, remesh normals, and the
/// registered sphere points with the chain's `register` option.
pub(crate) type MemberArrays<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Option<Bound<'py, PyArray2<f64>>>,
);

pub(crate) type ChainOut<'py> = (Vec<MemberArrays<'py>>, MeshArrays<'py>, String);

#[pyfunction]
pub(crate) fn chain<'py>(
    py: Python<'py>,
    meshes: Vec<(PyReadonlyArray2<'py, f64>, PyReadonlyArray2<'py, i64>)>,
    options: &str,
) -> PyResult<ChainOut<'py>> {
    let opts: sphereshape::pipeline::ChainOptions = options_or(options, "chain options")?;
    let mut ms = Vec::with_capacity(meshes.len());
    for (i, (v, f)) in meshes.iter().enumerate() {
        ms.push(mesh_of(v, f, &format!("mesh {i}"))?);
    }
    let c = detached(py, || {
        sphereshape::pipeline::chain(&ms, &opts, &sphereshape::progress::Silent).map_err(value)
    })?;
    let mut members = Vec::with_capacity(c.members.len());
    let mut stats = Vec::with_capacity(c.members.len());
    for (m, mesh) in c.members.iter().zip(&ms) {
        members.push((
            points_array(py, &m.parametrization.sphere),
            points_array(py, &m.aligned_sphere()),
            points_array(py, m.remesh.mesh.positions()),
            points_array(py, &m.remesh.normals),
            m.registered.as_ref().map(|r| points_array(py, r)),
        ));
        stats.push(serde_json::json!({
            "param": m.parametrization.report(mesh.num_faces(), &opts.param),
            "align": m.alignment,
            "warnings": m.alignment.as_ref().and_then(|r| r.warning()).into_iter().collect::<Vec<_>>(),
            "rotation": m.rotation,
            "time_s": m.time_s,
        }));
    }
    let j = serde_json::json!({
        "level": c.level,
        "members": stats,
        "registration": c.registration,
        "time_s": c.time_s,
        "options": opts,
    });
    Ok((
        members,
        (
            points_array(py, c.k.positions()),
            faces_array(py, c.k.faces()),
        ),
        to_json(&j)?,
    ))
}

#[pyfunction]
#[pyo3(signature = (meshes, names, options, out=None))]
pub(crate) fn ablate(
    py: Python<'_>,
    meshes: Vec<(PyReadonlyArray2<'_, f64>, PyReadonlyArray2<'_, i64>)>,
    names: Vec<String>,
    options: &str,
    out: Option<PathBuf>,
) -> PyResult<String> {
    let opts: sphereshape::pipeline::AblationOptions = options_or(options, "ablate options")?;
    if names.len() != meshes.len() {
        return Err(SphereshapeError::new_err(format!(
            "{} names for {} meshes",
            names.len(),
            meshes.len()
        )));
    }
    let mut inputs = Vec::with_capacity(meshes.len());
    for (i, (v, f)) in meshes.iter().enumerate() {
        let m = mesh_of(v, f, &names[i]).map_err(|f| match f {
            Failure::Value(m) => m,
            Failure::Io(e) => e.to_string(),
        });
        inputs.push((names[i].clone(), m));
    }
    detached(py, || {
        let t = std::time::Instant::now();
        if let Some(d) = &out {
            sphereshape::io::prepare_output_dir(d)?;
        }
        let a = sphereshape::pipeline::ablate(&inputs, &opts, &sphereshape::progress::Silent)
            .map_err(value)?;
        let pictures = match &out {
            Some(d) => a.write_report(d).map_err(value)?,
            None => Vec::new(),
        };
        let mut stats = a.stats(pictures, t.elapsed().as_secs_f64());
        stats.output = out.as_ref().map(|d| d.display().to_string());
        let mut j = serde_json::to_value(&stats).map_err(value)?;
        if let Some(o) = j.as_object_mut() {
            o.insert("rows".into(), serde_json::to_value(&a.rows).map_err(value)?);
        }
        to_json(&j)
    })
}

pub(crate) type ShapesOut<'py> = (
    Vec<String>,
    Bound<'py, PyArray3<f64>>,
    Option<Bound<'py, PyArray2<i64>>>,
    f64,
    Option<u32>,
);

#[pyfunction]
#[pyo3(signature = (paths, template=None))]
pub(crate) fn load_shapes(
    py: Python<'_>,
    paths: Vec<PathBuf>,
    template: Option<PathBuf>,
) -> PyResult<ShapesOut<'_>> {
    let set = detached(py, || {
        sphereshape::pipeline::load_shapes(&paths, template.as_deref()).map_err(value)
    })?;
    let level = set.k_level();
    Ok((
        set.names.clone(),
        clouds_array(py, &set.clouds),
        set.faces.as_ref().map(|f| faces_array(py, f)),
        set.mean_size,
        level,
    ))
}

#[pyfunction]
#[pyo3(signature = (points, faces=None))]
pub(crate) fn k_level(
    points: usize,
    faces: Option<PyReadonlyArray2<'_, i64>>,
) -> PyResult<Option<u32>> {
    let f = match &faces {
        Some(a) => Some(self::faces(&a.as_array(), "faces")?),
        None => None,
    };
    Ok(sphereshape::pipeline::k_level(points, f.as_deref()))
}

#[pyfunction]
pub(crate) fn rotation_recovery(
    py: Python<'_>,
    v: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
    s: PyReadonlyArray2<'_, f64>,
    rotation: [[f64; 3]; 3],
    options: &str,
) -> PyResult<String> {
    let m = mesh_of(&v, &f, "mesh")?;
    let s = points(&s.as_array(), "sphere points")?;
    let opts: sphereshape::align::AlignOptions = options_or(options, "align options")?;
    detached(py, || {
        let ps = surface(m, s, None)?;
        let r = sphereshape::pipeline::rotation_recovery(&ps, &rotation, &opts).map_err(value)?;
        to_json(&r)
    })
}

#[pyfunction]
pub(crate) fn expand_inputs(paths: Vec<PathBuf>) -> Vec<String> {
    sphereshape::pipeline::study::expand_inputs(&paths)
        .iter()
        .map(|p| p.display().to_string())
        .collect()
}

#[pyfunction]
pub(crate) fn study(
    py: Python<'_>,
    inputs: Vec<PathBuf>,
    out: PathBuf,
    options: &str,
) -> PyResult<String> {
    let opts: sphereshape::pipeline::StudyOptions = options_or(options, "study options")?;
    detached(py, || {
        let s = sphereshape::pipeline::study(&inputs, &out, &opts, &sphereshape::progress::Silent)
            .map_err(value)?;
        to_json(&s)
    })
}

#[pyfunction]
pub(crate) fn study_members(
    py: Python<'_>,
    inputs: Vec<PathBuf>,
    out: PathBuf,
    options: &str,
) -> PyResult<(String, Vec<String>)> {
    let opts: sphereshape::pipeline::StudyOptions = options_or(options, "study options")?;
    detached(py, || {
        let m = sphereshape::pipeline::study_members(
            &inputs,
            &out,
            &opts,
            &sphereshape::progress::Silent,
        )
        .map_err(value)?;
        let paths = m
            .cloud_paths(&out)
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        Ok((to_json(&m)?, paths))
    })
}

#[pyfunction]
pub(crate) fn study_finish(
    py: Python<'_>,
    out: PathBuf,
    options: &str,
    members: &str,
    distances: PyReadonlyArray2<'_, f64>,
) -> PyResult<String> {
    let opts: sphereshape::pipeline::StudyOptions = options_or(options, "study options")?;
    let mut m: sphereshape::pipeline::Members = options_or(members, "study members")?;
    let d = distances.as_array();
    let d: Vec<Vec<f64>> = d.rows().into_iter().map(|r| r.to_vec()).collect();
    detached(py, || {
        m.reload(&out).map_err(value)?;
        let s =
            sphereshape::pipeline::study_finish(&out, &opts, &m, d, &sphereshape::progress::Silent)
                .map_err(value)?;
        to_json(&s)
    })
}

#[pyfunction]
pub(crate) fn param_cached(
    py: Python<'_>,
    path: PathBuf,
    cache: PathBuf,
    options: &str,
) -> PyResult<(String, String)> {
    let opts: sphereshape::param::ParamOptions = options_or(options, "parametrize options")?;
    detached(py, || {
        let c = sphereshape::pipeline::Cache::new(cache);
        let p = sphereshape::pipeline::study::param_cached(&path, &c, &opts).map_err(value)?;
        Ok((p.key.0, to_json(&p.summary)?))
    })
}

/// Default options of each stage as JSON (for the docstrings and for `sphereshape.defaults()`).
#[pyfunction]
pub(crate) fn default_options() -> PyResult<String> {
    to_json(&serde_json::json!({
        "parametrize": sphereshape::param::ParamOptions::default(),
        "align": sphereshape::align::AlignOptions::default(),
        "chain": sphereshape::pipeline::ChainOptions::default(),
        "remesh_surface": sphereshape::pipeline::SurfaceRemeshOptions::default(),
        "register": sphereshape::register::RegisterOptions::default(),
        "register_group": sphereshape::register::group::GroupOptions::default(),
        "ablate": sphereshape::pipeline::AblationOptions::default(),
        "mean": sphereshape::kendall::MeanOptions::default(),
        "h2_geodesic": sphereshape::elastic::GeodesicOptions::default(),
        "h2_mean": sphereshape::elastic::MeanOptions::default(),
        "h2_coefficients": sphereshape::elastic::Coefficients::default(),
        "render": sphereshape::render::RenderOptions::default(),
        "study": sphereshape::pipeline::StudyOptions::default(),
        "vertex_tests": sphereshape::stats::VertexTestOptions::default(),
        "linear_model": sphereshape::stats::LinearModelOptions::default(),
        "model_quality": sphereshape::stats::QualityOptions::default(),
    }))
    .map_err(PyErr::from)
}
