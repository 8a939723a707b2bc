//! Group statistics: PERMANOVA, leave-one-out nearest neighbour, per-vertex tests, TFCE,
//! q-values, linear models, adonis and model quality.

use crate::convert::*;
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use std::path::PathBuf;

#[pyfunction]
#[pyo3(signature = (distances, groups, options="{}"))]
pub(crate) fn permanova(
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
pub(crate) fn read_groups_csv(
    path: PathBuf,
) -> PyResult<std::collections::BTreeMap<String, String>> {
    Ok(sphereshape::pipeline::study::read_groups_csv(&path).map_err(value)?)
}

#[pyfunction]
pub(crate) fn nearest_neighbour(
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
#[pyo3(signature = (points, mean, faces, groups, options="{}"))]
pub(crate) fn two_sample_tests(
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
pub(crate) fn vertex_tests(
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
        let (r, s) = sphereshape::stats::vertex_tests(&c, &f, &labels, g, &opts).map_err(value)?;
        let mut j = serde_json::to_value(&r).map_err(value)?;
        j["group_names"] = serde_json::json!(names);
        j["mean"] = serde_json::json!(s.mean);
        j["normals"] = serde_json::json!(s.normals);
        j["points"] = serde_json::json!(s.points);
        to_json(&j)
    })
}

#[pyfunction]
#[pyo3(signature = (values, vertices, faces, h=2.0, e=1.0))]
pub(crate) fn tfce<'py>(
    py: Python<'py>,
    values: Vec<f64>,
    vertices: PyReadonlyArray2<'_, f64>,
    faces: PyReadonlyArray2<'_, i64>,
    h: f64,
    e: f64,
) -> PyResult<Vec<f64>> {
    let v = self::points(&vertices.as_array(), "vertices")?;
    let f = self::faces(&faces.as_array(), "faces")?;
    let opts = sphereshape::stats::TfceOptions { h, e };
    detached(py, || {
        sphereshape::stats::tfce(&values, &v, &f, &opts).map_err(value)
    })
}

#[pyfunction]
pub(crate) fn bh_qvalues(p: Vec<f64>) -> Vec<f64> {
    sphereshape::stats::bh_qvalues(&p)
}

#[pyfunction]
#[pyo3(signature = (responses, design, term, options="{}"))]
pub(crate) fn linear_model(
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
pub(crate) fn adonis(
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
pub(crate) fn model_quality(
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
