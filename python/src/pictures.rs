//! The pictures of the Python module: `render` (meshes side by side), `write_png` and the
//! bar and scatter charts, each a thin layer over the library's `render` and `plot`.

use crate::convert::*;
use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray3, PyReadonlyArray2};
use pyo3::prelude::*;
use std::path::PathBuf;

/// One panel to render: vertices, faces, optional per-vertex sphere points for a procedural
/// texture, optional label, optional wireframe.
type PanelIn<'py> = (
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, i64>,
    Option<PyReadonlyArray2<'py, f64>>,
    Option<String>,
    Option<bool>,
);

#[pyfunction]
#[pyo3(signature = (panels, options, texture=None))]
pub(crate) fn render<'py>(
    py: Python<'py>,
    panels: Vec<PanelIn<'py>>,
    options: &str,
    texture: Option<&str>,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let opts: sphereshape::render::RenderOptions = options_or(options, "render options")?;
    let tex = match texture {
        Some(t) => Some(
            sphereshape::texture::Texture::from_arg(t)
                .map_err(|e| SphereshapeError::new_err(e.to_string()))?,
        ),
        None => None,
    };
    let mut inputs = Vec::with_capacity(panels.len());
    for (i, (v, f, s, label, wire)) in panels.iter().enumerate() {
        let m = mesh_of(v, f, &format!("panel {i}"))?;
        let s = match s {
            Some(a) => Some(points(&a.as_array(), &format!("panel {i} sphere points"))?),
            None => None,
        };
        inputs.push((m, s, label.clone(), *wire));
    }
    let img = detached(py, || {
        let mut ps = Vec::with_capacity(inputs.len());
        for (m, s, label, wire) in inputs {
            let mut p = match (&tex, s) {
                (Some(t), Some(s)) => {
                    let (tm, _) = sphereshape::texture::textured_mesh(&m, &s).map_err(value)?;
                    sphereshape::render::Panel::textured(tm, t.clone())
                }
                _ => sphereshape::render::Panel::new(m),
            };
            p.label = label;
            p.wireframe = wire;
            ps.push(p);
        }
        Ok(sphereshape::render::render(&ps, &opts)
            .map_err(value)?
            .image)
    })?;
    let (w, h) = (img.width as usize, img.height as usize);
    let a = Array3::from_shape_vec((h, w, 3), img.rgb)
        .map_err(|e| SphereshapeError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py))
}

#[pyfunction]
pub(crate) fn write_png(
    py: Python<'_>,
    path: PathBuf,
    image: numpy::PyReadonlyArray3<'_, u8>,
) -> PyResult<()> {
    let a = image.as_array();
    let (h, w, c) = a.dim();
    if c != 3 {
        return Err(SphereshapeError::new_err(format!(
            "image must be height by width by 3 (RGB), got ({h}, {w}, {c})"
        )));
    }
    let rgb: Vec<u8> = a.iter().copied().collect();
    detached(py, || {
        let img = sphereshape::texture::Image {
            width: w as u32,
            height: h as u32,
            rgb,
        };
        img.write_png(&path).map_err(value)
    })
}

#[pyfunction]
#[pyo3(signature = (path, title, categories, series, y_label=""))]
pub(crate) fn bar_chart(
    py: Python<'_>,
    path: PathBuf,
    title: &str,
    categories: Vec<String>,
    series: Vec<(String, Vec<f64>)>,
    y_label: &str,
) -> PyResult<()> {
    let (title, y_label) = (title.to_string(), y_label.to_string());
    detached(py, || {
        let cats: Vec<&str> = categories.iter().map(String::as_str).collect();
        let refs: Vec<(&str, &[f64])> = series
            .iter()
            .map(|(n, v)| (n.as_str(), v.as_slice()))
            .collect();
        let mut c = sphereshape::plot::BarChart::categories(title, &cats, &refs);
        c.y_label = y_label;
        let width = (600 + 60 * categories.len() as u32).clamp(800, 4000);
        c.write_png(&path, width, 600).map_err(value)
    })
}

#[pyfunction]
#[pyo3(signature = (path, title, series, x_label="", y_label="", log_x=false, log_y=false, legend="upper-right"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn scatter_chart(
    py: Python<'_>,
    path: PathBuf,
    title: &str,
    series: Vec<(String, Vec<f64>, Vec<f64>)>,
    x_label: &str,
    y_label: &str,
    log_x: bool,
    log_y: bool,
    legend: &str,
) -> PyResult<()> {
    use sphereshape::plot::LegendPosition as L;
    let mut c = sphereshape::plot::ScatterChart::new(title);
    c.legend = match legend {
        "upper-right" => L::UpperRight,
        "upper-left" => L::UpperLeft,
        "lower-right" => L::LowerRight,
        "lower-left" => L::LowerLeft,
        "hidden" => L::Hidden,
        other => {
            return Err(PyErr::from(Failure::Value(format!(
            "legend {other:?}: expected upper-right, upper-left, lower-right, lower-left or hidden"
        ))))
        }
    };
    c.x_label = x_label.to_string();
    c.y_label = y_label.to_string();
    c.log_x = log_x;
    c.log_y = log_y;
    for (name, xs, ys) in series {
        if xs.len() != ys.len() {
            return Err(PyErr::from(Failure::Value(format!(
                "series {name}: {} x values but {} y values",
                xs.len(),
                ys.len()
            ))));
        }
        c.series.push(sphereshape::plot::ScatterSeries::new(
            name,
            xs.into_iter().zip(ys).collect(),
        ));
    }
    detached(py, || c.write_png(&path, 900, 600).map_err(value))
}
