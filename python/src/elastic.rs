//! Elastic metrics: square-root normal fields, the H² metric, its geodesics and means, and the
//! SRNF distance modulo reparametrization.

use crate::convert::*;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;

#[pyfunction]
pub(crate) fn srnf<'py>(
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
pub(crate) fn srnf_distance(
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
pub(crate) fn h2_norm2(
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
pub(crate) fn path_energy(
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
pub(crate) fn path_energy_gradient<'py>(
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
pub(crate) fn h2_geodesic<'py>(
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
        let frames = st.report.take_frames();
        Ok((frames, to_json(&st)?))
    })?;
    Ok((clouds_array(py, &fr), stats))
}

#[pyfunction]
#[pyo3(signature = (clouds, f, options="{}"))]
pub(crate) fn h2_mean<'py>(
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
pub(crate) fn metric_distance_matrix<'py>(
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

pub(crate) type ReparamOut<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, String);

#[pyfunction]
#[pyo3(signature = (a, b, f, group="o3", options=None))]
pub(crate) fn srnf_reparametrize<'py>(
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
pub(crate) fn srnf_step_objective<'py>(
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
