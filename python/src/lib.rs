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

mod convert;
mod elastic;
mod pictures;
mod pipeline;
mod shape_space;
mod stats;
mod surfaces;

use convert::{MeshFileError, SphereshapeError};
use pyo3::prelude::*;

/// The compiled module.
#[pymodule]
fn _sphereshape(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("SphereshapeError", m.py().get_type::<SphereshapeError>())?;
    m.add("MeshFileError", m.py().get_type::<MeshFileError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(surfaces::read_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(surfaces::write_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(surfaces::check, m)?)?;
    m.add_function(wrap_pyfunction!(surfaces::decimate, m)?)?;
    m.add_function(wrap_pyfunction!(surfaces::icosphere, m)?)?;
    m.add_function(wrap_pyfunction!(surfaces::parametrize, m)?)?;
    m.add_function(wrap_pyfunction!(surfaces::vertex_distortion, m)?)?;
    m.add_function(wrap_pyfunction!(surfaces::remesh, m)?)?;
    m.add_function(wrap_pyfunction!(surfaces::remesh_surface, m)?)?;
    m.add_function(wrap_pyfunction!(surfaces::align, m)?)?;
    m.add_function(wrap_pyfunction!(surfaces::register, m)?)?;
    m.add_function(wrap_pyfunction!(surfaces::register_group, m)?)?;
    m.add_function(wrap_pyfunction!(shape_space::distance, m)?)?;
    m.add_function(wrap_pyfunction!(shape_space::distance_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(stats::permanova, m)?)?;
    m.add_function(wrap_pyfunction!(stats::nearest_neighbour, m)?)?;
    m.add_function(wrap_pyfunction!(stats::read_groups_csv, m)?)?;
    m.add_function(wrap_pyfunction!(shape_space::mean, m)?)?;
    m.add_function(wrap_pyfunction!(shape_space::geodesic, m)?)?;
    m.add_function(wrap_pyfunction!(shape_space::pca, m)?)?;
    m.add_function(wrap_pyfunction!(elastic::srnf, m)?)?;
    m.add_function(wrap_pyfunction!(elastic::srnf_distance, m)?)?;
    m.add_function(wrap_pyfunction!(elastic::h2_norm2, m)?)?;
    m.add_function(wrap_pyfunction!(elastic::path_energy, m)?)?;
    m.add_function(wrap_pyfunction!(elastic::path_energy_gradient, m)?)?;
    m.add_function(wrap_pyfunction!(elastic::h2_geodesic, m)?)?;
    m.add_function(wrap_pyfunction!(elastic::h2_mean, m)?)?;
    m.add_function(wrap_pyfunction!(elastic::metric_distance_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(elastic::srnf_reparametrize, m)?)?;
    m.add_function(wrap_pyfunction!(elastic::srnf_step_objective, m)?)?;
    m.add_function(wrap_pyfunction!(pictures::render, m)?)?;
    m.add_function(wrap_pyfunction!(pictures::write_png, m)?)?;
    m.add_function(wrap_pyfunction!(pictures::bar_chart, m)?)?;
    m.add_function(wrap_pyfunction!(pictures::scatter_chart, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::chain, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::ablate, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::load_shapes, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::k_level, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::rotation_recovery, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::default_options, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::expand_inputs, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::study, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::study_members, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::study_finish, m)?)?;
    m.add_function(wrap_pyfunction!(pipeline::param_cached, m)?)?;
    m.add_function(wrap_pyfunction!(shape_space::distance_block, m)?)?;
    m.add_function(wrap_pyfunction!(stats::two_sample_tests, m)?)?;
    m.add_function(wrap_pyfunction!(stats::vertex_tests, m)?)?;
    m.add_function(wrap_pyfunction!(shape_space::procrustes_coordinates, m)?)?;
    m.add_function(wrap_pyfunction!(stats::tfce, m)?)?;
    m.add_function(wrap_pyfunction!(stats::bh_qvalues, m)?)?;
    m.add_function(wrap_pyfunction!(stats::linear_model, m)?)?;
    m.add_function(wrap_pyfunction!(stats::adonis, m)?)?;
    m.add_function(wrap_pyfunction!(stats::model_quality, m)?)?;
    Ok(())
}
