//! Bindings of the bilateral normal filter (bench only: it is no stage of the pipeline), and of
//! the eq. 3 curvature from given vertex normals, so that `bench/normal_filtering_synthetic.py`
//! can feed the estimator with filtered normals.

use curvhist_core::curvature;
use curvhist_core::normal_filter::{self, BilateralOptions};
use numpy::{PyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{array_n3, rows3};
use crate::core_mesh::CoreMesh;
use crate::{without_gil, IntoPy};

/// Bilateral normal filtering (Zheng et al. 2011) then vertex update; returns a dict with the
/// updated `vertices`, the filtered `face_normals` and the `vertex_normals` made from them.
#[pyfunction]
#[pyo3(signature = (mesh, sigma_range, sigma_spatial, normal_iterations, vertex_iterations))]
fn bilateral_filter<'py>(
    py: Python<'py>,
    mesh: PyRef<'py, CoreMesh>,
    sigma_range: f64,
    sigma_spatial: f64,
    normal_iterations: usize,
    vertex_iterations: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let options =
        BilateralOptions { sigma_range, sigma_spatial, normal_iterations, vertex_iterations };
    let core = &*mesh;
    let topology = core.topology(py)?;
    let (filtered, vertex_normals) = without_gil(py, || {
        let filtered = normal_filter::bilateral_filter(&core.mesh, topology, &options)?;
        let vertex_normals = filtered.vertex_normals(&core.mesh, topology);
        Ok((filtered, vertex_normals))
    })
    .or_raise()?;
    let d = PyDict::new(py);
    d.set_item("vertices", array_n3(py, filtered.vertices)?)?;
    d.set_item("face_normals", array_n3(py, filtered.face_normals)?)?;
    d.set_item("vertex_normals", array_n3(py, vertex_normals)?)?;
    Ok(d)
}

/// Principal curvatures (eq. 3) of the mesh with the given unit vertex normals: `kmin`, `kmax`.
#[pyfunction]
fn curvature_from_normals<'py>(
    py: Python<'py>,
    mesh: PyRef<'py, CoreMesh>,
    normals: PyReadonlyArray2<'py, f64>,
    rings: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let normals = rows3(&normals, "normals").or_raise()?.to_vec();
    let core = &*mesh;
    let topology = core.topology(py)?;
    let result =
        without_gil(py, || curvature::principal_curvatures(&core.mesh, topology, &normals, rings))
            .or_raise()?;
    let d = PyDict::new(py);
    d.set_item("kmin", PyArray1::from_vec(py, result.kmin))?;
    d.set_item("kmax", PyArray1::from_vec(py, result.kmax))?;
    Ok(d)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(bilateral_filter, m)?)?;
    m.add_function(wrap_pyfunction!(curvature_from_normals, m)?)?;
    Ok(())
}
