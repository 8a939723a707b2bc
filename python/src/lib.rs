//! `sphereshape._sphereshape`: the compiled half of the Python module. Every function takes and
//! returns numpy arrays (positions float64 `#V by 3`, faces int64 `#F by 3`), options as a JSON
//! object deserialized into the library's own options structs (so defaults and validation live
//! in Rust, once), and statistics as JSON text with the command line's keys. The Python package
//! `sphereshape` wraps these with keyword arguments, dtype conversion and docstrings.
//!
//! Every computation runs with the GIL released (`Python::detach`), inside `catch_unwind`, so
//! other Python threads run meanwhile and no Rust panic reaches Python: errors become
//! `SphereshapeError` (a `ValueError`), `MeshFileError` (an `OSError`) for unreadable files,
//! or the built-in `OSError` subclass of the operating system's error.

use numpy::ndarray::{Array2, Array3, ArrayView2};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::exceptions::{
    PyFileNotFoundError, PyIsADirectoryError, PyOSError, PyPermissionError, PyValueError,
};
use pyo3::prelude::*;
use serde::de::DeserializeOwned;
use sphereshape::io::IoError;
use sphereshape::mesh::Mesh;
use std::path::PathBuf;

mod pictures;

pyo3::create_exception!(
    sphereshape,
    SphereshapeError,
    PyValueError,
    "Bad input or options for sphereshape: the library's message (e.g. \"genus 1\" for a torus)."
);
pyo3::create_exception!(
    sphereshape,
    MeshFileError,
    PyOSError,
    "A mesh or array file that cannot be read or written: the library's message with the file \
     and, for text formats, the line."
);

/// A library error, carried out of the GIL-free section.
enum Failure {
    Io(IoError),
    Value(String),
}

impl From<IoError> for Failure {
    fn from(e: IoError) -> Self {
        Failure::Io(e)
    }
}

fn value<E: std::error::Error>(e: E) -> Failure {
    Failure::Value(error_chain(&e))
}

/// The message of an error and its causes (`source()`), `a: b: c`, like the command line's
/// `{:#}`. A cause whose text the message already contains is left out: some errors' `Display`
/// already includes their source (see `sphereshape::io::IoError`), and a transparent wrapper
/// displays its inner error.
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let text = c.to_string();
        if !out.contains(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
        cause = c.source();
    }
    out
}

/// A surface with its parametrization from arrays; errors name the surface (`what`: "A", "B",
/// "member 3"; `None`: the library's message alone).
fn surface(
    mesh: Mesh,
    sphere: Vec<[f64; 3]>,
    what: Option<&str>,
) -> R<sphereshape::remesh::ParametrizedSurface> {
    sphereshape::remesh::ParametrizedSurface::from_points(mesh, sphere).map_err(|e| match what {
        Some(w) => Failure::Value(format!("{w}: {}", error_chain(&e))),
        None => value(e),
    })
}

impl From<Failure> for PyErr {
    fn from(f: Failure) -> PyErr {
        match f {
            Failure::Value(m) => SphereshapeError::new_err(m),
            Failure::Io(e) => {
                let msg = e.to_string();
                match &e {
                    IoError::Io { error, .. } => match error.kind() {
                        std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(msg),
                        std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(msg),
                        std::io::ErrorKind::IsADirectory => PyIsADirectoryError::new_err(msg),
                        _ => PyOSError::new_err(msg),
                    },
                    _ => MeshFileError::new_err(msg),
                }
            }
        }
    }
}

type R<T> = Result<T, Failure>;

/// Runs `f` without the GIL; a panic becomes a `SphereshapeError` naming it an internal error.
fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> R<T> + Send) -> PyResult<T> {
    let out = py.detach(|| std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)));
    match out {
        Ok(r) => r.map_err(PyErr::from),
        Err(p) => {
            let what = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            Err(SphereshapeError::new_err(format!(
                "internal error (please report it): {what}"
            )))
        }
    }
}

/// Options from JSON text (missing fields take the library's defaults, unknown ones are errors).
fn options<T: DeserializeOwned>(json: &str, what: &str) -> R<T> {
    serde_json::from_str(json).map_err(|e| Failure::Value(format!("{what}: {e}")))
}

fn to_json<T: serde::Serialize>(v: &T) -> R<String> {
    serde_json::to_string(v).map_err(value)
}

fn points(a: &ArrayView2<'_, f64>, what: &str) -> R<Vec<[f64; 3]>> {
    if a.ncols() != 3 {
        return Err(Failure::Value(format!(
            "{what} must be #points by 3, got shape ({}, {})",
            a.nrows(),
            a.ncols()
        )));
    }
    Ok(a.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
}

fn faces(a: &ArrayView2<'_, i64>, what: &str) -> R<Vec<[u32; 3]>> {
    if a.ncols() != 3 {
        return Err(Failure::Value(format!(
            "{what} must be #faces by 3, got shape ({}, {})",
            a.nrows(),
            a.ncols()
        )));
    }
    let mut out = Vec::with_capacity(a.nrows());
    for (i, r) in a.rows().into_iter().enumerate() {
        let mut f = [0u32; 3];
        for k in 0..3 {
            f[k] = u32::try_from(r[k]).map_err(|_| {
                Failure::Value(format!(
                    "{what}: face {i} has vertex index {} (must be in 0..2^32)",
                    r[k]
                ))
            })?;
        }
        out.push(f);
    }
    Ok(out)
}

fn mesh_of(v: &PyReadonlyArray2<'_, f64>, f: &PyReadonlyArray2<'_, i64>, what: &str) -> R<Mesh> {
    let p = points(&v.as_array(), &format!("{what} vertices"))?;
    let t = faces(&f.as_array(), &format!("{what} faces"))?;
    Mesh::new(p, t).map_err(|e| Failure::Value(format!("{what}: {e}")))
}

fn points_array<'py>(py: Python<'py>, p: &[[f64; 3]]) -> Bound<'py, PyArray2<f64>> {
    let a = Array2::from_shape_fn((p.len(), 3), |(i, k)| p[i][k]);
    a.into_pyarray(py)
}

fn faces_array<'py>(py: Python<'py>, f: &[[u32; 3]]) -> Bound<'py, PyArray2<i64>> {
    let a = Array2::from_shape_fn((f.len(), 3), |(i, k)| i64::from(f[i][k]));
    a.into_pyarray(py)
}

fn clouds_array<'py>(py: Python<'py>, c: &[Vec<[f64; 3]>]) -> Bound<'py, PyArray3<f64>> {
    let n = c.first().map_or(0, |x| x.len());
    Array3::from_shape_fn((c.len(), n, 3), |(i, j, k)| c[i][j][k]).into_pyarray(py)
}

type MeshArrays<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<i64>>);

#[pyfunction]
fn read_mesh<'py>(py: Python<'py>, path: PathBuf) -> PyResult<MeshArrays<'py>> {
    let m = detached(py, || Ok(sphereshape::io::read_mesh(&path)?.mesh))?;
    Ok((points_array(py, m.positions()), faces_array(py, m.faces())))
}

#[pyfunction]
fn write_mesh(
    py: Python<'_>,
    path: PathBuf,
    v: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
) -> PyResult<()> {
    let m = mesh_of(&v, &f, "mesh")?;
    detached(py, || Ok(sphereshape::io::write_mesh(&path, &m)?))
}

#[pyfunction]
fn check(
    py: Python<'_>,
    v: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
) -> PyResult<String> {
    let m = mesh_of(&v, &f, "mesh")?;
    detached(py, || to_json(&sphereshape::mesh::check::check(&m).stats()))
}

#[pyfunction]
fn decimate<'py>(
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
fn icosphere(py: Python<'_>, level: u32) -> PyResult<MeshArrays<'_>> {
    let k = detached(py, || sphereshape::sphere::icosphere(level).map_err(value))?;
    Ok((points_array(py, k.positions()), faces_array(py, k.faces())))
}

#[pyfunction]
#[pyo3(signature = (v, f, options, init=None))]
fn parametrize<'py>(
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
            None => sphereshape::param::parametrize(&m, &opts),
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

fn options_or<T: DeserializeOwned>(json: &str, what: &str) -> PyResult<T> {
    options(json, what).map_err(PyErr::from)
}

/// A's mesh and sphere points, then B's.
type PairIn = (Mesh, Vec<[f64; 3]>, Mesh, Vec<[f64; 3]>);

/// The inputs A and B of a pairwise stage (`align`, `register`), checked in the order A's mesh,
/// B's mesh, A's sphere points, B's sphere points: vertices `v`, faces `f` and sphere points `s`,
/// each as `[A, B]`.
fn pair_of(
    v: [&PyReadonlyArray2<'_, f64>; 2],
    f: [&PyReadonlyArray2<'_, i64>; 2],
    s: [&PyReadonlyArray2<'_, f64>; 2],
) -> R<PairIn> {
    let a = mesh_of(v[0], f[0], "A")?;
    let b = mesh_of(v[1], f[1], "B")?;
    let sa = points(&s[0].as_array(), "A's sphere points")?;
    let sb = points(&s[1].as_array(), "B's sphere points")?;
    Ok((a, sa, b, sb))
}

/// A's and B's parametrized surfaces from [`pair_of`]'s meshes and sphere points.
fn pair_surfaces(
    a: Mesh,
    sa: Vec<[f64; 3]>,
    b: Mesh,
    sb: Vec<[f64; 3]>,
) -> R<(
    sphereshape::remesh::ParametrizedSurface,
    sphereshape::remesh::ParametrizedSurface,
)> {
    Ok((surface(a, sa, Some("A"))?, surface(b, sb, Some("B"))?))
}

type RemeshOut<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, String);

#[pyfunction]
#[pyo3(signature = (v, f, s, level, normal_source="vertex", quality=true))]
#[allow(clippy::too_many_arguments)]
fn remesh<'py>(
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

#[pyfunction]
#[pyo3(signature = (va, fa, sa, vb, fb, sb, options, ground_truth=false))]
#[allow(clippy::too_many_arguments)]
fn align<'py>(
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
fn register<'py>(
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
        let mut r = sphereshape::register::register(&pa, &pb, &opts).map_err(value)?;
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

type GroupOut<'py> = (
    Vec<Bound<'py, PyArray2<f64>>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray3<f64>>,
    String,
);

#[pyfunction]
fn register_group<'py>(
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
        sphereshape::register::group::register_group(&surfaces, &opts).map_err(value)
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

fn cloud_list(clouds: Vec<PyReadonlyArray2<'_, f64>>) -> R<Vec<Vec<[f64; 3]>>> {
    clouds
        .iter()
        .enumerate()
        .map(|(i, c)| points(&c.as_array(), &format!("cloud {i}")))
        .collect()
}

fn parse<T: std::str::FromStr>(s: &str) -> PyResult<T>
where
    T::Err: std::fmt::Display,
{
    s.parse::<T>()
        .map_err(|e| SphereshapeError::new_err(e.to_string()))
}

#[pyfunction]
#[pyo3(signature = (x, y, group="o3", kind="riemannian"))]
fn distance(
    py: Python<'_>,
    x: PyReadonlyArray2<'_, f64>,
    y: PyReadonlyArray2<'_, f64>,
    group: &str,
    kind: &str,
) -> PyResult<f64> {
    let (g, k) = (parse(group)?, parse(kind)?);
    let x = points(&x.as_array(), "X")?;
    let y = points(&y.as_array(), "Y")?;
    detached(py, || {
        sphereshape::kendall::distance(&x, &y, g, k).map_err(value)
    })
}

#[pyfunction]
#[pyo3(signature = (clouds, group="o3", kind="riemannian"))]
fn distance_matrix<'py>(
    py: Python<'py>,
    clouds: Vec<PyReadonlyArray2<'_, f64>>,
    group: &str,
    kind: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (g, k) = (parse(group)?, parse(kind)?);
    let c = cloud_list(clouds)?;
    let m = detached(py, || {
        sphereshape::kendall::pairwise_distances(&c, g, k).map_err(value)
    })?;
    let n = m.len();
    Ok(Array2::from_shape_fn((n, n), |(i, j)| m[i][j]).into_pyarray(py))
}

/// The rows of a square distance matrix.
fn matrix_rows(d: &PyReadonlyArray2<'_, f64>) -> Vec<Vec<f64>> {
    let a = d.as_array();
    a.rows().into_iter().map(|r| r.to_vec()).collect()
}

#[pyfunction]
#[pyo3(signature = (distances, groups, options="{}"))]
fn permanova(
    py: Python<'_>,
    distances: PyReadonlyArray2<'_, f64>,
    groups: Vec<String>,
    options: &str,
) -> PyResult<String> {
    let opts: sphereshape::stats::PermanovaOptions = options_or(options, "permanova options")?;
    let d = matrix_rows(&distances);
    detached(py, || {
        let (labels, names) = sphereshape::stats::group_indices(&groups);
        let r = sphereshape::stats::permanova(&d, &labels, &opts).map_err(value)?;
        let mut j = serde_json::to_value(&r).map_err(value)?;
        j["group_names"] = serde_json::json!(names);
        to_json(&j)
    })
}

#[pyfunction]
fn read_groups_csv(path: PathBuf) -> PyResult<std::collections::BTreeMap<String, String>> {
    Ok(sphereshape::pipeline::study::read_groups_csv(&path).map_err(value)?)
}

#[pyfunction]
fn nearest_neighbour(
    py: Python<'_>,
    distances: PyReadonlyArray2<'_, f64>,
    groups: Vec<String>,
) -> PyResult<String> {
    let d = matrix_rows(&distances);
    detached(py, || {
        let (labels, names) = sphereshape::stats::group_indices(&groups);
        let r = sphereshape::stats::leave_one_out_1nn(&d, &labels).map_err(value)?;
        let mut j = serde_json::to_value(&r).map_err(value)?;
        j["group_names"] = serde_json::json!(names);
        to_json(&j)
    })
}

#[pyfunction]
#[pyo3(signature = (clouds, group="o3", method="karcher", options="{}"))]
fn mean<'py>(
    py: Python<'py>,
    clouds: Vec<PyReadonlyArray2<'_, f64>>,
    group: &str,
    method: &str,
    options: &str,
) -> PyResult<(Bound<'py, PyArray2<f64>>, String)> {
    let g = parse(group)?;
    let m: sphereshape::kendall::MeanMethod = parse(method)?;
    let opts: sphereshape::kendall::MeanOptions = options_or(options, "mean options")?;
    let c = cloud_list(clouds)?;
    let (mu, stats) = detached(py, || {
        let st = sphereshape::kendall::mean_stats(&c, g, m, &opts).map_err(value)?;
        Ok((st.report.result.mean.clone(), to_json(&st)?))
    })?;
    Ok((points_array(py, &mu), stats))
}

#[pyfunction]
#[pyo3(signature = (x, y, ts, group="o3"))]
fn geodesic<'py>(
    py: Python<'py>,
    x: PyReadonlyArray2<'_, f64>,
    y: PyReadonlyArray2<'_, f64>,
    ts: Vec<f64>,
    group: &str,
) -> PyResult<(Bound<'py, PyArray3<f64>>, f64)> {
    let g = parse(group)?;
    let x = points(&x.as_array(), "X")?;
    let y = points(&y.as_array(), "Y")?;
    let (frames, rho) = detached(py, || {
        let geo = sphereshape::kendall::geodesic(&x, &y, g).map_err(value)?;
        let mut out = Vec::with_capacity(ts.len());
        for &t in &ts {
            out.push(geo.point(t).map_err(value)?);
        }
        Ok((out, geo.rho))
    })?;
    Ok((clouds_array(py, &frames), rho))
}

/// The coefficients from a preset name or "a0,a1,b1,c1,d1,a2".
fn coefficients(c: &str) -> R<sphereshape::elastic::Coefficients> {
    sphereshape::elastic::Coefficients::parse(c).map_err(value)
}

/// A `T by #V by 3` path as `T·#V` positions.
fn path_of(p: &PyReadonlyArray3<'_, f64>) -> R<(Vec<[f64; 3]>, usize)> {
    let a = p.as_array();
    let (t, n, d) = a.dim();
    if d != 3 || t < 2 || n == 0 {
        return Err(Failure::Value(format!(
            "path must be T by #V by 3 with T >= 2, got shape ({t}, {n}, {d})"
        )));
    }
    let mut out = Vec::with_capacity(t * n);
    for i in 0..t {
        for v in 0..n {
            out.push([a[[i, v, 0]], a[[i, v, 1]], a[[i, v, 2]]]);
        }
    }
    Ok((out, n))
}

#[pyfunction]
fn srnf<'py>(
    py: Python<'py>,
    v: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let q = points(&v.as_array(), "V")?;
    let t = faces(&f.as_array(), "F")?;
    sphereshape::elastic::check_shape(&q, &t, 0)
        .or_else(|e| match e {
            sphereshape::elastic::ElasticError::ZeroArea { .. } => Ok(()),
            e => Err(e),
        })
        .map_err(value)?;
    let field = detached(py, || Ok(sphereshape::elastic::srnf_field(&q, &t)))?;
    Ok(points_array(py, &field))
}

#[pyfunction]
#[pyo3(signature = (a, b, f, group="so3"))]
fn srnf_distance(
    py: Python<'_>,
    a: PyReadonlyArray2<'_, f64>,
    b: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
    group: &str,
) -> PyResult<f64> {
    let g = parse(group)?;
    let (a, b) = (points(&a.as_array(), "A")?, points(&b.as_array(), "B")?);
    let t = faces(&f.as_array(), "F")?;
    detached(py, || {
        Ok(sphereshape::elastic::srnf_distance(&a, &b, &t, g)
            .map_err(value)?
            .distance)
    })
}

#[pyfunction]
#[pyo3(signature = (q, h, f, coefficients="stretch"))]
fn h2_norm2(
    py: Python<'_>,
    q: PyReadonlyArray2<'_, f64>,
    h: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
    coefficients: &str,
) -> PyResult<f64> {
    let c = self::coefficients(coefficients)?;
    let (q, h) = (points(&q.as_array(), "q")?, points(&h.as_array(), "h")?);
    let t = faces(&f.as_array(), "F")?;
    if q.len() != h.len() {
        return Err(Failure::Value(format!("h has {} rows, q has {}", h.len(), q.len())).into());
    }
    sphereshape::elastic::check_shape(&q, &t, 0).map_err(value)?;
    sphereshape::elastic::check_shape(&h, &[], 1)
        .or_else(|e| match e {
            sphereshape::elastic::ElasticError::NoFaces => Ok(()),
            e => Err(e),
        })
        .map_err(value)?;
    detached(py, || Ok(sphereshape::elastic::h2_norm2(&q, &h, &t, &c)))
}

#[pyfunction]
#[pyo3(signature = (path, f, coefficients="stretch"))]
fn path_energy(
    py: Python<'_>,
    path: PyReadonlyArray3<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
    coefficients: &str,
) -> PyResult<f64> {
    let c = self::coefficients(coefficients)?;
    let (p, n) = path_of(&path)?;
    let t = faces(&f.as_array(), "F")?;
    sphereshape::elastic::check_path(&p, n, &t).map_err(value)?;
    detached(py, || {
        Ok(sphereshape::elastic::path_energy(&p, n, &t, &c, None, None))
    })
}

#[pyfunction]
#[pyo3(signature = (path, f, coefficients="stretch"))]
fn path_energy_gradient<'py>(
    py: Python<'py>,
    path: PyReadonlyArray3<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
    coefficients: &str,
) -> PyResult<(f64, Bound<'py, PyArray3<f64>>)> {
    let c = self::coefficients(coefficients)?;
    let (p, n) = path_of(&path)?;
    let t = faces(&f.as_array(), "F")?;
    sphereshape::elastic::check_path(&p, n, &t).map_err(value)?;
    let (e, g) = detached(py, || {
        let mut g = vec![[0.0; 3]; p.len()];
        let e = sphereshape::elastic::path_energy(&p, n, &t, &c, Some(&mut g), None);
        Ok((e, g))
    })?;
    let frames: Vec<Vec<[f64; 3]>> = g.chunks(n).map(|c| c.to_vec()).collect();
    Ok((e, clouds_array(py, &frames)))
}

#[pyfunction]
#[pyo3(signature = (x, y, f, options="{}"))]
fn h2_geodesic<'py>(
    py: Python<'py>,
    x: PyReadonlyArray2<'_, f64>,
    y: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
    options: &str,
) -> PyResult<(Bound<'py, PyArray3<f64>>, String)> {
    let o: sphereshape::elastic::GeodesicOptions = options_or(options, "h2 geodesic options")?;
    let (x, y) = (points(&x.as_array(), "X")?, points(&y.as_array(), "Y")?);
    let t = faces(&f.as_array(), "F")?;
    let (fr, stats) = detached(py, || {
        let mut st =
            sphereshape::elastic::h2_geodesic_stats(&x, &y, &t, &o, &sphereshape::progress::Silent)
                .map_err(value)?;
        let frames = st
            .report
            .h2
            .as_mut()
            .map(|g| std::mem::take(&mut g.frames))
            .unwrap_or_default();
        Ok((frames, to_json(&st)?))
    })?;
    Ok((clouds_array(py, &fr), stats))
}

#[pyfunction]
#[pyo3(signature = (clouds, f, options="{}"))]
fn h2_mean<'py>(
    py: Python<'py>,
    clouds: Vec<PyReadonlyArray2<'_, f64>>,
    f: PyReadonlyArray2<'_, i64>,
    options: &str,
) -> PyResult<(Bound<'py, PyArray2<f64>>, String)> {
    let o: sphereshape::elastic::MeanOptions = options_or(options, "h2 mean options")?;
    let c = cloud_list(clouds)?;
    let t = faces(&f.as_array(), "F")?;
    let (mu, stats) = detached(py, || {
        let mut st =
            sphereshape::elastic::h2_mean_stats(&c, &t, &o, &sphereshape::progress::Silent)
                .map_err(value)?;
        let mean = std::mem::take(&mut st.report.mean.mean);
        Ok((mean, to_json(&st)?))
    })?;
    Ok((points_array(py, &mu), stats))
}

#[pyfunction]
#[pyo3(signature = (clouds, f, metric, group="o3", options="{}"))]
fn metric_distance_matrix<'py>(
    py: Python<'py>,
    clouds: Vec<PyReadonlyArray2<'_, f64>>,
    f: Option<PyReadonlyArray2<'_, i64>>,
    metric: &str,
    group: &str,
    options: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let m: sphereshape::elastic::Metric = parse(metric)?;
    let g = parse(group)?;
    let o: sphereshape::elastic::GeodesicOptions = options_or(options, "h2 geodesic options")?;
    let c = cloud_list(clouds)?;
    let t = match &f {
        Some(f) => Some(faces(&f.as_array(), "F")?),
        None => None,
    };
    let d = detached(py, || {
        sphereshape::elastic::distance_matrix(&c, t.as_deref(), m, g, &o).map_err(value)
    })?;
    let n = d.len();
    Ok(Array2::from_shape_fn((n, n), |(i, j)| d[i][j]).into_pyarray(py))
}

type ReparamOut<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, String);

#[pyfunction]
#[pyo3(signature = (a, b, f, group="o3", options=None))]
fn srnf_reparametrize<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'_, f64>,
    b: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
    group: &str,
    options: Option<&str>,
) -> PyResult<ReparamOut<'py>> {
    let mut o: sphereshape::elastic::ReparamOptions = match options {
        Some(j) => serde_json::from_str(j).map_err(value)?,
        None => Default::default(),
    };
    if options.is_none() {
        o.group = parse(group)?;
    }
    let (a, b) = (points(&a.as_array(), "A")?, points(&b.as_array(), "B")?);
    let t = faces(&f.as_array(), "F")?;
    let (res, tg, stats) = detached(py, || {
        let r = sphereshape::elastic::srnf_reparametrize(&a, &b, &t, &o).map_err(value)?;
        let stats = to_json(&r)?;
        Ok((r.resampled, r.targets, stats))
    })?;
    Ok((points_array(py, &res), points_array(py, &tg), stats))
}

#[pyfunction]
#[pyo3(signature = (a, f, bv, bf, bs, base, degree, lam, c, group="so3"))]
#[allow(clippy::too_many_arguments)]
fn srnf_step_objective<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
    bv: PyReadonlyArray2<'_, f64>,
    bf: PyReadonlyArray2<'_, i64>,
    bs: PyReadonlyArray2<'_, f64>,
    base: PyReadonlyArray2<'_, f64>,
    degree: usize,
    lam: f64,
    c: Vec<f64>,
    group: &str,
) -> PyResult<(f64, Vec<f64>)> {
    let g = parse(group)?;
    let a = points(&a.as_array(), "A")?;
    let t = faces(&f.as_array(), "F")?;
    let bv = points(&bv.as_array(), "BV")?;
    let bf = faces(&bf.as_array(), "BF")?;
    let bs = points(&bs.as_array(), "BS")?;
    let base = points(&base.as_array(), "base")?;
    detached(py, || {
        let mesh = sphereshape::mesh::Mesh::new(bv, bf).map_err(value)?;
        let ps = sphereshape::remesh::ParametrizedSurface::from_points(mesh, bs).map_err(value)?;
        sphereshape::elastic::srnf_step_objective(&a, &t, &ps, &base, degree, lam, g, &c)
            .map_err(value)
    })
}

type PcaOut<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray3<f64>>, String);

#[pyfunction]
#[pyo3(signature = (clouds, group="o3"))]
fn pca<'py>(
    py: Python<'py>,
    clouds: Vec<PyReadonlyArray2<'_, f64>>,
    group: &str,
) -> PyResult<PcaOut<'py>> {
    let g = parse(group)?;
    let c = cloud_list(clouds)?;
    let (mu, modes, stats) = detached(py, || {
        let run = sphereshape::kendall::karcher_pca(&c, g).map_err(value)?;
        let stats = to_json(&run.stats())?;
        Ok((run.mean.mean, run.pca.modes, stats))
    })?;
    Ok((points_array(py, &mu), clouds_array(py, &modes), stats))
}

/// Per member: sphere points, aligned sphere points, remesh positions, remesh normals, and the
/// registered sphere points with the chain's `register` option.
type MemberArrays<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Option<Bound<'py, PyArray2<f64>>>,
);
type ChainOut<'py> = (Vec<MemberArrays<'py>>, MeshArrays<'py>, String);

#[pyfunction]
fn chain<'py>(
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
        sphereshape::pipeline::chain(&ms, &opts).map_err(value)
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
fn ablate(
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
        let a = sphereshape::pipeline::ablate(&inputs, &opts).map_err(value)?;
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

type ShapesOut<'py> = (
    Vec<String>,
    Bound<'py, PyArray3<f64>>,
    Option<Bound<'py, PyArray2<i64>>>,
    f64,
    Option<u32>,
);

#[pyfunction]
#[pyo3(signature = (paths, template=None))]
fn load_shapes(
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
fn k_level(points: usize, faces: Option<PyReadonlyArray2<'_, i64>>) -> PyResult<Option<u32>> {
    let f = match &faces {
        Some(a) => Some(self::faces(&a.as_array(), "faces")?),
        None => None,
    };
    Ok(sphereshape::pipeline::k_level(points, f.as_deref()))
}

#[pyfunction]
fn rotation_recovery(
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
fn expand_inputs(paths: Vec<PathBuf>) -> Vec<String> {
    sphereshape::pipeline::study::expand_inputs(&paths)
        .iter()
        .map(|p| p.display().to_string())
        .collect()
}

#[pyfunction]
fn study(py: Python<'_>, inputs: Vec<PathBuf>, out: PathBuf, options: &str) -> PyResult<String> {
    let opts: sphereshape::pipeline::StudyOptions = options_or(options, "study options")?;
    detached(py, || {
        let s = sphereshape::pipeline::study(&inputs, &out, &opts, &sphereshape::progress::Silent)
            .map_err(value)?;
        to_json(&s)
    })
}

#[pyfunction]
fn study_members(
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
fn study_finish(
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
fn param_cached(
    py: Python<'_>,
    path: PathBuf,
    cache: PathBuf,
    options: &str,
) -> PyResult<(String, String)> {
    let opts: sphereshape::param::ParamOptions = options_or(options, "parametrize options")?;
    detached(py, || {
        let c = sphereshape::pipeline::cache::Cache::new(cache);
        let (k, _, _, summary) =
            sphereshape::pipeline::study::param_cached(&path, &c, &opts).map_err(value)?;
        Ok((k.0, to_json(&summary)?))
    })
}

#[pyfunction]
#[pyo3(signature = (rows, first_row, cols, first_col, group="o3", kind="riemannian"))]
fn distance_block<'py>(
    py: Python<'py>,
    rows: Vec<PyReadonlyArray2<'_, f64>>,
    first_row: usize,
    cols: Vec<PyReadonlyArray2<'_, f64>>,
    first_col: usize,
    group: &str,
    kind: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (g, k) = (parse(group)?, parse(kind)?);
    let r = cloud_list(rows)?;
    let c = cloud_list(cols)?;
    let m = detached(py, || {
        sphereshape::kendall::distance_block(&r, first_row, &c, first_col, g, k).map_err(value)
    })?;
    let (nr, nc) = (m.len(), m.first().map_or(0, |x| x.len()));
    Ok(Array2::from_shape_fn((nr, nc), |(i, j)| m[i][j]).into_pyarray(py))
}

/// The design of a linear model from `[[name, [values...]], ...]` (numbers: a numeric term;
/// strings: a categorical one) over `n` members.
fn design_of_json(json: &str, n: usize) -> R<sphereshape::stats::Design> {
    let v: Vec<(String, Vec<serde_json::Value>)> =
        serde_json::from_str(json).map_err(|e| Failure::Value(format!("design: {e}")))?;
    let mut d = sphereshape::stats::Design::new(n);
    for (name, values) in v {
        let nums: Option<Vec<f64>> = values.iter().map(|x| x.as_f64()).collect();
        d = match nums {
            Some(x) => d.numeric(&name, &x).map_err(value)?,
            None => {
                let levels: Vec<String> = values
                    .iter()
                    .map(|x| x.as_str().map_or_else(|| x.to_string(), str::to_string))
                    .collect();
                d.categorical(&name, &levels).map_err(value)?
            }
        };
    }
    Ok(d)
}

/// Dense 0/1 labels of a two-group list of names (in order of first appearance).
fn two_groups(groups: &[String]) -> R<(Vec<usize>, Vec<String>)> {
    let (labels, names) = sphereshape::stats::group_indices(groups);
    if names.len() != 2 {
        return Err(Failure::Value(format!(
            "groups: the per-vertex two-sample tests need exactly 2 groups, got {} ({})",
            names.len(),
            names.join(", ")
        )));
    }
    Ok((labels, names))
}

#[pyfunction]
#[pyo3(signature = (points, mean, faces, groups, options="{}"))]
fn two_sample_tests(
    py: Python<'_>,
    points: Vec<PyReadonlyArray2<'_, f64>>,
    mean: PyReadonlyArray2<'_, f64>,
    faces: PyReadonlyArray2<'_, i64>,
    groups: Vec<String>,
    options: &str,
) -> PyResult<String> {
    let opts: sphereshape::stats::VertexTestOptions = options_or(options, "vertex test options")?;
    let p = cloud_list(points)?;
    let m = self::points(&mean.as_array(), "mean")?;
    let f = self::faces(&faces.as_array(), "faces")?;
    detached(py, || {
        let (labels, names) = two_groups(&groups)?;
        let s = sphereshape::stats::Surface::new(p, m, f).map_err(value)?;
        let r = sphereshape::stats::two_sample_tests(&s, &labels, &opts).map_err(value)?;
        let mut j = serde_json::to_value(&r).map_err(value)?;
        j["group_names"] = serde_json::json!(names);
        j["normals"] = serde_json::json!(s.normals);
        j["areas"] = serde_json::json!(s.areas);
        to_json(&j)
    })
}

#[pyfunction]
#[pyo3(signature = (clouds, faces, groups, group="o3", options="{}"))]
fn vertex_tests(
    py: Python<'_>,
    clouds: Vec<PyReadonlyArray2<'_, f64>>,
    faces: PyReadonlyArray2<'_, i64>,
    groups: Vec<String>,
    group: &str,
    options: &str,
) -> PyResult<String> {
    let opts: sphereshape::stats::VertexTestOptions = options_or(options, "vertex test options")?;
    let g = parse(group)?;
    let c = cloud_list(clouds)?;
    let f = self::faces(&faces.as_array(), "faces")?;
    detached(py, || {
        let (labels, names) = two_groups(&groups)?;
        let s = sphereshape::stats::Surface::of_clouds(&c, &f, g, opts.scale).map_err(value)?;
        let r = sphereshape::stats::two_sample_tests(&s, &labels, &opts).map_err(value)?;
        let mut j = serde_json::to_value(&r).map_err(value)?;
        j["group_names"] = serde_json::json!(names);
        j["mean"] = serde_json::json!(s.mean);
        j["normals"] = serde_json::json!(s.normals);
        j["points"] = serde_json::json!(s.points);
        to_json(&j)
    })
}

/// Every member's Procrustes coordinates (members by #K by 3) and the aligned mean (#K by 3).
type CoordinatesAndMean<'py> = (Bound<'py, PyArray3<f64>>, Bound<'py, PyArray2<f64>>);

#[pyfunction]
#[pyo3(signature = (clouds, mean, group="o3", scale=true))]
fn procrustes_coordinates<'py>(
    py: Python<'py>,
    clouds: Vec<PyReadonlyArray2<'_, f64>>,
    mean: PyReadonlyArray2<'_, f64>,
    group: &str,
    scale: bool,
) -> PyResult<CoordinatesAndMean<'py>> {
    let g = parse(group)?;
    let c = cloud_list(clouds)?;
    let m = self::points(&mean.as_array(), "mean")?;
    let (p, mu) = detached(py, || {
        sphereshape::kendall::procrustes_coordinates(&c, &m, g, scale).map_err(value)
    })?;
    Ok((clouds_array(py, &p), points_array(py, &mu)))
}

#[pyfunction]
#[pyo3(signature = (values, vertices, faces, h=2.0, e=1.0))]
fn tfce<'py>(
    py: Python<'py>,
    values: Vec<f64>,
    vertices: PyReadonlyArray2<'_, f64>,
    faces: PyReadonlyArray2<'_, i64>,
    h: f64,
    e: f64,
) -> PyResult<Vec<f64>> {
    let v = self::points(&vertices.as_array(), "vertices")?;
    let f = self::faces(&faces.as_array(), "faces")?;
    let _ = py;
    if values.len() != v.len() {
        return Err(
            Failure::Value(format!("values: {} for {} vertices", values.len(), v.len())).into(),
        );
    }
    if let Some(i) = f.iter().flatten().find(|&&i| i as usize >= v.len()) {
        return Err(
            Failure::Value(format!("faces: vertex {i} beyond {} vertices", v.len())).into(),
        );
    }
    let areas = sphereshape::stats::vertex_areas(&v, &f);
    let t =
        sphereshape::stats::Tfce::new(v.len(), &f, areas, sphereshape::stats::TfceOptions { h, e });
    let mut out = vec![0.0; v.len()];
    t.enhance(
        &values,
        &mut out,
        &mut sphereshape::stats::TfceScratch::default(),
    );
    Ok(out)
}

#[pyfunction]
fn bh_qvalues(p: Vec<f64>) -> Vec<f64> {
    sphereshape::stats::bh_qvalues(&p)
}

#[pyfunction]
#[pyo3(signature = (responses, design, term, options="{}"))]
fn linear_model(
    py: Python<'_>,
    responses: PyReadonlyArray2<'_, f64>,
    design: &str,
    term: &str,
    options: &str,
) -> PyResult<String> {
    let opts: sphereshape::stats::LinearModelOptions = options_or(options, "linear model options")?;
    let y = matrix_rows(&responses);
    detached(py, || {
        let d = design_of_json(design, y.len())?;
        let k = d
            .term(term)
            .ok_or_else(|| Failure::Value(format!("term {term} is not in the design")))?;
        let r = sphereshape::stats::linear_model(&y, &d, k, &opts).map_err(value)?;
        to_json(&r)
    })
}

#[pyfunction]
#[pyo3(signature = (distances, design, by="sequential", options="{}"))]
fn adonis(
    py: Python<'_>,
    distances: PyReadonlyArray2<'_, f64>,
    design: &str,
    by: &str,
    options: &str,
) -> PyResult<String> {
    let opts: sphereshape::stats::PermanovaOptions = options_or(options, "permanova options")?;
    let which: sphereshape::stats::SumsOfSquares = parse(by)?;
    let d = matrix_rows(&distances);
    detached(py, || {
        let des = design_of_json(design, d.len())?;
        let r = sphereshape::stats::adonis(&d, &des, which, &opts).map_err(value)?;
        to_json(&r)
    })
}

#[pyfunction]
#[pyo3(signature = (points, options="{}"))]
fn model_quality(
    py: Python<'_>,
    points: Vec<PyReadonlyArray2<'_, f64>>,
    options: &str,
) -> PyResult<String> {
    let opts: sphereshape::stats::QualityOptions = options_or(options, "model quality options")?;
    let p = cloud_list(points)?;
    detached(py, || {
        let r = sphereshape::stats::model_quality(&p, &opts).map_err(value)?;
        to_json(&r)
    })
}

/// Default options of each stage as JSON (for the docstrings and for `sphereshape.defaults()`).
#[pyfunction]
fn default_options() -> PyResult<String> {
    to_json(&serde_json::json!({
        "parametrize": sphereshape::param::ParamOptions::default(),
        "align": sphereshape::align::AlignOptions::default(),
        "chain": sphereshape::pipeline::ChainOptions::default(),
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

/// The compiled module.
#[pymodule]
fn _sphereshape(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SphereshapeError", m.py().get_type::<SphereshapeError>())?;
    m.add("MeshFileError", m.py().get_type::<MeshFileError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(read_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(write_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(decimate, m)?)?;
    m.add_function(wrap_pyfunction!(icosphere, m)?)?;
    m.add_function(wrap_pyfunction!(parametrize, m)?)?;
    m.add_function(wrap_pyfunction!(remesh, m)?)?;
    m.add_function(wrap_pyfunction!(align, m)?)?;
    m.add_function(wrap_pyfunction!(register, m)?)?;
    m.add_function(wrap_pyfunction!(register_group, m)?)?;
    m.add_function(wrap_pyfunction!(distance, m)?)?;
    m.add_function(wrap_pyfunction!(distance_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(permanova, m)?)?;
    m.add_function(wrap_pyfunction!(nearest_neighbour, m)?)?;
    m.add_function(wrap_pyfunction!(read_groups_csv, m)?)?;
    m.add_function(wrap_pyfunction!(mean, m)?)?;
    m.add_function(wrap_pyfunction!(geodesic, m)?)?;
    m.add_function(wrap_pyfunction!(pca, m)?)?;
    m.add_function(wrap_pyfunction!(srnf, m)?)?;
    m.add_function(wrap_pyfunction!(srnf_distance, m)?)?;
    m.add_function(wrap_pyfunction!(h2_norm2, m)?)?;
    m.add_function(wrap_pyfunction!(path_energy, m)?)?;
    m.add_function(wrap_pyfunction!(path_energy_gradient, m)?)?;
    m.add_function(wrap_pyfunction!(h2_geodesic, m)?)?;
    m.add_function(wrap_pyfunction!(h2_mean, m)?)?;
    m.add_function(wrap_pyfunction!(metric_distance_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(srnf_reparametrize, m)?)?;
    m.add_function(wrap_pyfunction!(srnf_step_objective, m)?)?;
    m.add_function(wrap_pyfunction!(pictures::render, m)?)?;
    m.add_function(wrap_pyfunction!(pictures::write_png, m)?)?;
    m.add_function(wrap_pyfunction!(pictures::bar_chart, m)?)?;
    m.add_function(wrap_pyfunction!(pictures::scatter_chart, m)?)?;
    m.add_function(wrap_pyfunction!(chain, m)?)?;
    m.add_function(wrap_pyfunction!(ablate, m)?)?;
    m.add_function(wrap_pyfunction!(load_shapes, m)?)?;
    m.add_function(wrap_pyfunction!(k_level, m)?)?;
    m.add_function(wrap_pyfunction!(rotation_recovery, m)?)?;
    m.add_function(wrap_pyfunction!(default_options, m)?)?;
    m.add_function(wrap_pyfunction!(expand_inputs, m)?)?;
    m.add_function(wrap_pyfunction!(study, m)?)?;
    m.add_function(wrap_pyfunction!(study_members, m)?)?;
    m.add_function(wrap_pyfunction!(study_finish, m)?)?;
    m.add_function(wrap_pyfunction!(param_cached, m)?)?;
    m.add_function(wrap_pyfunction!(distance_block, m)?)?;
    m.add_function(wrap_pyfunction!(two_sample_tests, m)?)?;
    m.add_function(wrap_pyfunction!(vertex_tests, m)?)?;
    m.add_function(wrap_pyfunction!(procrustes_coordinates, m)?)?;
    m.add_function(wrap_pyfunction!(tfce, m)?)?;
    m.add_function(wrap_pyfunction!(bh_qvalues, m)?)?;
    m.add_function(wrap_pyfunction!(linear_model, m)?)?;
    m.add_function(wrap_pyfunction!(adonis, m)?)?;
    m.add_function(wrap_pyfunction!(model_quality, m)?)?;
    Ok(())
}
