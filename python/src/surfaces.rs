//! Surfaces: read and write meshes, check, decimate, the icosphere, parametrize, remesh, align
//! and register (pairwise and groupwise).

use crate::convert::*;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray2};
use pyo3::prelude::*;
use std::path::PathBuf;

#[pyfunction]
pub(crate) fn read_mesh<'py>(py: Python<'py>, path: PathBuf) -> PyResult<MeshArrays<'py>> {
    let m = detached(py, || Ok(sphereshape::io::read_mesh(&path)?.mesh))?;
    Ok((points_array(py, m.positions()), faces_array(py, m.faces())))
}

#[pyfunction]
pub(crate) fn write_mesh(
    py: Python<'_>,
    path: PathBuf,
    v: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
) -> PyResult<()> {
    let m = mesh_of(&v, &f, "mesh")?;
    detached(py, || Ok(sphereshape::io::write_mesh(&path, &m)?))
}

#[pyfunction]
pub(crate) fn check(
    py: Python<'_>,
    v: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
) -> PyResult<String> {
    let m = mesh_of(&v, &f, "mesh")?;
    detached(py, || to_json(&sphereshape::mesh::check::check(&m).stats()))
}

#[pyfunction]
pub(crate) fn decimate<'py>(
    py: Python<'py>,
    v: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
    vertices: usize,
) -> PyResult<(MeshArrays<'py>, String)> {
    let m = mesh_of(&v, &f, "mesh")?;
    let (level, stats) = detached(py, || {
        if vertices > m.num_vertices() {
            return Err(Failure::Value(format!(
                "vertices = {vertices} is more than the input's {} vertices",
                m.num_vertices()
            )));
        }
        let opts = sphereshape::decimate::DecimateOptions {
            target_vertices: vertices.max(4),
            ..Default::default()
        };
        let (pm, stats) = sphereshape::decimate::decimate(&m, &opts).map_err(value)?;
        let level = pm.level(vertices).map_err(value)?;
        let report = sphereshape::decimate::DecimateReport::new(&pm, &level, &opts, stats);
        Ok((level.mesh, to_json(&report)?))
    })?;
    Ok((
        (
            points_array(py, level.positions()),
            faces_array(py, level.faces()),
        ),
        stats,
    ))
}

#[pyfunction]
pub(crate) fn icosphere(py: Python<'_>, level: u32) -> PyResult<MeshArrays<'_>> {
    let k = detached(py, || sphereshape::sphere::icosphere(level).map_err(value))?;
    Ok((points_array(py, k.positions()), faces_array(py, k.faces())))
}

#[pyfunction]
#[pyo3(signature = (v, f, options, init=None))]
pub(crate) fn parametrize<'py>(
    py: Python<'py>,
    v: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
    options: &str,
    init: Option<PyReadonlyArray2<'_, f64>>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, String)> {
    let m = mesh_of(&v, &f, "mesh")?;
    let opts: sphereshape::param::ParamOptions = options_or(options, "parametrize options")?;
    let init = match &init {
        Some(a) => Some(points(&a.as_array(), "init")?),
        None => None,
    };
    let (sphere, stats) = detached(py, || {
        let r = match &init {
            None => sphereshape::param::parametrize(&m, &opts, &sphereshape::progress::Silent),
            Some(s) => sphereshape::param::refine(&m, s, &opts),
        }
        .map_err(value)?;
        let stats = to_json(&sphereshape::param::ParamStats::new(
            r.report(m.num_faces(), &opts),
        ))?;
        Ok((r.sphere, stats))
    })?;
    Ok((points_array(py, &sphere), stats))
}

pub(crate) type Distortion<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
);

#[pyfunction]
pub(crate) fn vertex_distortion<'py>(
    py: Python<'py>,
    v: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
    s: PyReadonlyArray2<'_, f64>,
) -> PyResult<Distortion<'py>> {
    let m = mesh_of(&v, &f, "mesh")?;
    let sphere = points(&s.as_array(), "S")?;
    let d = detached(py, || {
        sphereshape::param::vertex_distortion(&m, &sphere).map_err(value)
    })?;
    Ok((
        d.log2_energy.into_pyarray(py),
        d.angle_distortion.into_pyarray(py),
        d.log_area_ratio.into_pyarray(py),
    ))
}

pub(crate) type RemeshOut<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, String);

#[pyfunction]
#[pyo3(signature = (v, f, s, level, normal_source="vertex", quality=true))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn remesh<'py>(
    py: Python<'py>,
    v: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
    s: PyReadonlyArray2<'_, f64>,
    level: u32,
    normal_source: &str,
    quality: bool,
) -> PyResult<RemeshOut<'py>> {
    let m = mesh_of(&v, &f, "mesh")?;
    let sphere = points(&s.as_array(), "sphere points")?;
    let source: sphereshape::remesh::NormalSource = normal_source
        .parse()
        .map_err(|e| SphereshapeError::new_err(format!("{e}")))?;
    let (p, n, stats) = detached(py, || {
        let k = sphereshape::sphere::icosphere(level).map_err(value)?;
        let ps = surface(m.clone(), sphere, None)?;
        let r = sphereshape::remesh::remesh(&ps, &k, source).map_err(value)?;
        let stats = to_json(&sphereshape::remesh::RemeshStats::new(
            r.report(&m, level, source, quality),
        ))?;
        Ok((r.mesh.positions().to_vec(), r.normals, stats))
    })?;
    Ok((points_array(py, &p), points_array(py, &n), stats))
}

/// The remesh's points, its normals, the map made for it and the stats JSON.
pub(crate) type SurfaceRemeshOut<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    String,
);

#[pyfunction]
#[pyo3(signature = (v, f, options))]
pub(crate) fn remesh_surface<'py>(
    py: Python<'py>,
    v: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
    options: &str,
) -> PyResult<SurfaceRemeshOut<'py>> {
    let m = mesh_of(&v, &f, "mesh")?;
    let opts: sphereshape::pipeline::SurfaceRemeshOptions =
        options_or(options, "remesh_surface options")?;
    let (p, n, s, stats) = detached(py, || {
        let r = sphereshape::pipeline::remesh_surface(&m, &opts).map_err(value)?;
        let stats = to_json(&sphereshape::report::Stats::<
            sphereshape::remesh::RemeshFiles,
            _,
        >::new(r.report))?;
        Ok((
            r.remesh.mesh.positions().to_vec(),
            r.remesh.normals,
            r.parametrization.sphere,
            stats,
        ))
    })?;
    Ok((
        points_array(py, &p),
        points_array(py, &n),
        points_array(py, &s),
        stats,
    ))
}

#[pyfunction]
#[pyo3(signature = (va, fa, sa, vb, fb, sb, options, ground_truth=false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn align<'py>(
    py: Python<'py>,
    va: PyReadonlyArray2<'_, f64>,
    fa: PyReadonlyArray2<'_, i64>,
    sa: PyReadonlyArray2<'_, f64>,
    vb: PyReadonlyArray2<'_, f64>,
    fb: PyReadonlyArray2<'_, i64>,
    sb: PyReadonlyArray2<'_, f64>,
    options: &str,
    ground_truth: bool,
) -> PyResult<(Bound<'py, PyArray2<f64>>, String)> {
    let (a, sa, b, sb) = pair_of([&va, &vb], [&fa, &fb], [&sa, &sb])?;
    let opts: sphereshape::align::AlignOptions = options_or(options, "align options")?;
    let (aligned, stats) = detached(py, || {
        opts.validate().map_err(value)?;
        let (pa, pb) = pair_surfaces(a, sa, b, sb.clone())?;
        let st = sphereshape::align::align_stats(&pa, &pb, &opts, ground_truth).map_err(value)?;
        Ok((st.report.result.rotate(&sb), to_json(&st)?))
    })?;
    Ok((points_array(py, &aligned), stats))
}

#[pyfunction]
#[pyo3(signature = (va, fa, sa, vb, fb, sb, options, ground_truth=false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn register<'py>(
    py: Python<'py>,
    va: PyReadonlyArray2<'_, f64>,
    fa: PyReadonlyArray2<'_, i64>,
    sa: PyReadonlyArray2<'_, f64>,
    vb: PyReadonlyArray2<'_, f64>,
    fb: PyReadonlyArray2<'_, i64>,
    sb: PyReadonlyArray2<'_, f64>,
    options: &str,
    ground_truth: bool,
) -> PyResult<(Bound<'py, PyArray2<f64>>, String)> {
    let (a, sa, b, sb) = pair_of([&va, &vb], [&fa, &fb], [&sa, &sb])?;
    let opts: sphereshape::register::RegisterOptions = options_or(options, "register options")?;
    let (sphere, stats) = detached(py, || {
        opts.validate().map_err(value)?;
        let (pa, pb) = pair_surfaces(a, sa, b, sb)?;
        let mut r =
            sphereshape::register::register(&pa, &pb, &opts, &sphereshape::progress::Silent)
                .map_err(value)?;
        let truth = if ground_truth {
            Some(sphereshape::register::truth::ground_truth(&pa, &pb, &r).map_err(value)?)
        } else {
            None
        };
        let sphere = std::mem::take(&mut r.sphere);
        Ok((sphere, to_json(&r.stats(truth))?))
    })?;
    Ok((points_array(py, &sphere), stats))
}

pub(crate) type GroupOut<'py> = (
    Vec<Bound<'py, PyArray2<f64>>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray3<f64>>,
    String,
);

#[pyfunction]
pub(crate) fn register_group<'py>(
    py: Python<'py>,
    members: Vec<(
        PyReadonlyArray2<'py, f64>,
        PyReadonlyArray2<'py, i64>,
        PyReadonlyArray2<'py, f64>,
    )>,
    options: &str,
) -> PyResult<GroupOut<'py>> {
    let opts: sphereshape::register::group::GroupOptions =
        options_or(options, "register_group options")?;
    let mut ms = Vec::with_capacity(members.len());
    for (i, (v, f, s)) in members.iter().enumerate() {
        ms.push((
            mesh_of(v, f, &format!("member {i}"))?,
            points(&s.as_array(), &format!("member {i} sphere points"))?,
        ));
    }
    let g = detached(py, || {
        let surfaces: Vec<sphereshape::remesh::ParametrizedSurface> = ms
            .into_iter()
            .enumerate()
            .map(|(i, (m, s))| surface(m, s, Some(&format!("member {i}"))))
            .collect::<R<_>>()?;
        sphereshape::register::group::register_group(
            &surfaces,
            &opts,
            &sphereshape::progress::Silent,
        )
        .map_err(value)
    })?;
    let stats = serde_json::json!({
        "record": g,
        "options": opts,
    });
    Ok((
        g.spheres.iter().map(|s| points_array(py, s)).collect(),
        points_array(py, &g.mean),
        clouds_array(py, &g.remeshes),
        to_json(&stats)?,
    ))
}
