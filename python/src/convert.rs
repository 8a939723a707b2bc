//! What every binding shares: the library's errors carried out of the GIL-free section and
//! raised as Python exceptions, numpy arrays to and from the library's points and faces, and
//! options and statistics as JSON.

use numpy::ndarray::{Array2, Array3, ArrayView2};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::exceptions::{
    PyFileNotFoundError, PyIsADirectoryError, PyOSError, PyPermissionError, PyValueError,
};
use pyo3::prelude::*;
use serde::de::DeserializeOwned;
use sphereshape::io::IoError;
use sphereshape::mesh::Mesh;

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
pub(crate) enum Failure {
    Io(IoError),
    Value(String),
}

impl From<IoError> for Failure {
    fn from(e: IoError) -> Self {
        Failure::Io(e)
    }
}

pub(crate) fn value<E: std::error::Error>(e: E) -> Failure {
    Failure::Value(error_chain(&e))
}

/// The message of an error and its causes (`source()`), `a: b: c`, like the command line's
/// `{:#}`. A cause whose text the message already contains is left out: some errors' `Display`
/// already includes their source (see `sphereshape::io::IoError`), and a transparent wrapper
/// displays its inner error.
pub(crate) fn error_chain(e: &dyn std::error::Error) -> String {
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
pub(crate) fn surface(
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

pub(crate) type R<T> = Result<T, Failure>;

/// Runs `f` without the GIL; a panic becomes a `SphereshapeError` naming it an internal error.
pub(crate) fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> R<T> + Send) -> PyResult<T> {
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
pub(crate) fn options<T: DeserializeOwned>(json: &str, what: &str) -> R<T> {
    serde_json::from_str(json).map_err(|e| Failure::Value(format!("{what}: {e}")))
}

pub(crate) fn to_json<T: serde::Serialize>(v: &T) -> R<String> {
    serde_json::to_string(v).map_err(value)
}

pub(crate) fn points(a: &ArrayView2<'_, f64>, what: &str) -> R<Vec<[f64; 3]>> {
    if a.ncols() != 3 {
        return Err(Failure::Value(format!(
            "{what} must be #points by 3, got shape ({}, {})",
            a.nrows(),
            a.ncols()
        )));
    }
    Ok(a.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
}

pub(crate) fn faces(a: &ArrayView2<'_, i64>, what: &str) -> R<Vec<[u32; 3]>> {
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

pub(crate) fn mesh_of(
    v: &PyReadonlyArray2<'_, f64>,
    f: &PyReadonlyArray2<'_, i64>,
    what: &str,
) -> R<Mesh> {
    let p = points(&v.as_array(), &format!("{what} vertices"))?;
    let t = faces(&f.as_array(), &format!("{what} faces"))?;
    Mesh::new(p, t).map_err(|e| Failure::Value(format!("{what}: {e}")))
}

pub(crate) fn points_array<'py>(py: Python<'py>, p: &[[f64; 3]]) -> Bound<'py, PyArray2<f64>> {
    let a = Array2::from_shape_fn((p.len(), 3), |(i, k)| p[i][k]);
    a.into_pyarray(py)
}

pub(crate) fn faces_array<'py>(py: Python<'py>, f: &[[u32; 3]]) -> Bound<'py, PyArray2<i64>> {
    let a = Array2::from_shape_fn((f.len(), 3), |(i, k)| i64::from(f[i][k]));
    a.into_pyarray(py)
}

pub(crate) fn clouds_array<'py>(py: Python<'py>, c: &[Vec<[f64; 3]>]) -> Bound<'py, PyArray3<f64>> {
    let n = c.first().map_or(0, |x| x.len());
    Array3::from_shape_fn((c.len(), n, 3), |(i, j, k)| c[i][j][k]).into_pyarray(py)
}

pub(crate) type MeshArrays<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<i64>>);

pub(crate) fn options_or<T: DeserializeOwned>(json: &str, what: &str) -> PyResult<T> {
    options(json, what).map_err(PyErr::from)
}

/// A's mesh and sphere points, then B's.
pub(crate) type PairIn = (Mesh, Vec<[f64; 3]>, Mesh, Vec<[f64; 3]>);

/// The inputs A and B of a pairwise stage (`align`, `register`), checked in the order A's mesh,
/// B's mesh, A's sphere points, B's sphere points: vertices `v`, faces `f` and sphere points `s`,
/// each as `[A, B]`.
pub(crate) fn pair_of(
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
pub(crate) fn pair_surfaces(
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

pub(crate) fn cloud_list(clouds: Vec<PyReadonlyArray2<'_, f64>>) -> R<Vec<Vec<[f64; 3]>>> {
    clouds
        .iter()
        .enumerate()
        .map(|(i, c)| points(&c.as_array(), &format!("cloud {i}")))
        .collect()
}

pub(crate) fn parse<T: std::str::FromStr>(s: &str) -> PyResult<T>
where
    T::Err: std::fmt::Display,
{
    s.parse::<T>()
        .map_err(|e| SphereshapeError::new_err(e.to_string()))
}

/// The rows of a square distance matrix.
pub(crate) fn matrix_rows(d: &PyReadonlyArray2<'_, f64>) -> Vec<Vec<f64>> {
    let a = d.as_array();
    a.rows().into_iter().map(|r| r.to_vec()).collect()
}

/// The coefficients from a preset name or "a0,a1,b1,c1,d1,a2".
pub(crate) fn coefficients(c: &str) -> R<sphereshape::elastic::Coefficients> {
    sphereshape::elastic::Coefficients::parse(c).map_err(value)
}

/// A `T by #V by 3` path as `T·#V` positions.
pub(crate) fn path_of(p: &PyReadonlyArray3<'_, f64>) -> R<(Vec<[f64; 3]>, usize)> {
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

/// The design of a linear model from `[[name, [values...]], ...]` (numbers: a numeric term;
/// strings: a categorical one) over `n` members.
pub(crate) fn design_of_json(json: &str, n: usize) -> R<sphereshape::stats::Design> {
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
pub(crate) fn two_groups(groups: &[String]) -> R<(Vec<usize>, Vec<String>)> {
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
