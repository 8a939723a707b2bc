//! Kendall's shape space: distances, the mean, the geodesic, tangent PCA, Procrustes
//! coordinates and blocks of the distance matrix.

use crate::convert::*;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArray2};
use pyo3::prelude::*;

#[pyfunction]
#[pyo3(signature = (x, y, group="o3", kind="riemannian"))]
pub(crate) fn distance(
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
pub(crate) fn distance_matrix<'py>(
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

#[pyfunction]
#[pyo3(signature = (clouds, group="o3", method="karcher", options="{}"))]
pub(crate) fn mean<'py>(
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
pub(crate) fn geodesic<'py>(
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

pub(crate) type PcaOut<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray3<f64>>, String);

#[pyfunction]
#[pyo3(signature = (clouds, group="o3"))]
pub(crate) fn pca<'py>(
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

#[pyfunction]
#[pyo3(signature = (rows, first_row, cols, first_col, group="o3", kind="riemannian"))]
pub(crate) fn distance_block<'py>(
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

/// Every member's Procrustes coordinates (members by #K by 3) and the aligned mean (#K by 3).
pub(crate) type CoordinatesAndMean<'py> = (Bound<'py, PyArray3<f64>>, Bound<'py, PyArray2<f64>>);

#[pyfunction]
#[pyo3(signature = (clouds, mean, group="o3", scale=true))]
pub(crate) fn procrustes_coordinates<'py>(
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
