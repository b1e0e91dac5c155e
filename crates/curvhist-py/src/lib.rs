//! Thin PyO3 bindings of curvhist-core: numpy arrays in, numpy arrays out, no logic.
//!
//! The Python package `curvhist` wraps these in documented classes; `curvhist._core` is private.
//! Every heavy call releases the GIL. Core errors become `MeshError` (mesh content) or
//! `ValueError` (bad parameters) in [`to_py_error`], the one place errors are converted.

use curvhist_core::analysis::{self, AnalysisOptions, HistogramAnalysis};
use curvhist_core::curvature::{self, Curvature, CurvatureOptions};
use curvhist_core::histogram::{self, Histogram, HistogramSpec};
use curvhist_core::mixture::{self, Component, Mixture};
use curvhist_core::normals::{self, NormalWeighting};
use curvhist_core::repair::{self, RepairOptions, RepairReport};
use curvhist_core::topology::Topology;
use curvhist_core::{Error, Mesh, Vec3};
use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Arc, Mutex, OnceLock};

// ---- rayon after fork ------------------------------------------------------------------------
//
// A process forked after a rayon pool started (Python multiprocessing's default on Linux)
// inherits the pool's state but not its threads: using it would hang. So the heavy calls run in
// a pool of this module's own, tagged with the id of the process that built it; a forked child
// sees another id and builds a pool of its own.

static POOL: Mutex<Option<(u32, Arc<rayon::ThreadPool>)>> = Mutex::new(None);

fn process_pool() -> Option<Arc<rayon::ThreadPool>> {
    let pid = std::process::id();
    let mut slot = POOL.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some((owner, pool)) = slot.as_ref() {
        if *owner == pid {
            return Some(Arc::clone(pool));
        }
    }
    let pool = Arc::new(rayon::ThreadPoolBuilder::new().build().ok()?);
    if let Some(inherited) = slot.replace((pid, Arc::clone(&pool))) {
        std::mem::forget(inherited); // its threads live in the parent: never signal or join them
    }
    Some(pool)
}

/// Release the GIL and run `work` on this process's rayon pool.
pub(crate) fn without_gil<T: Send>(py: Python<'_>, work: impl FnOnce() -> T + Send) -> T {
    py.detach(|| match process_pool() {
        Some(pool) => pool.install(work),
        None => work(), // no thread could be started: run on this one
    })
}

mod primitives;
mod refine;
mod segmentation;

create_exception!(_core, MeshError, PyValueError, "The mesh cannot be processed.");

pub(crate) fn to_py_error(error: Error) -> PyErr {
    match error {
        Error::InvalidParameter(_) => PyValueError::new_err(error.to_string()),
        _ => MeshError::new_err(error.to_string()),
    }
}

// ---- array conversion -------------------------------------------------------------------

/// View an (n, 3) C-contiguous array as rows without copying.
fn rows3<'a, T: numpy::Element + bytemuck::Pod>(
    array: &'a PyReadonlyArray2<'_, T>,
    what: &str,
) -> PyResult<&'a [[T; 3]]> {
    let shape = array.shape();
    if shape[1] != 3 {
        return Err(MeshError::new_err(format!("{what} must have shape (n, 3), got {shape:?}")));
    }
    let flat = array
        .as_slice()
        .map_err(|_| PyValueError::new_err(format!("{what} must be C-contiguous")))?;
    Ok(bytemuck::cast_slice(flat))
}

fn mesh_from_arrays(
    vertices: &PyReadonlyArray2<'_, f64>,
    faces: &PyReadonlyArray2<'_, i64>,
) -> PyResult<Mesh> {
    let vertices = rows3(vertices, "vertices")?.to_vec();
    let faces = rows3(faces, "faces")?;
    Mesh::from_i64_faces(vertices, faces).map_err(to_py_error)
}

fn array_n3<'py>(py: Python<'py>, rows: Vec<Vec3>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = rows.len();
    PyArray1::from_vec(py, rows.into_flattened()).reshape([n, 3])
}

fn faces_array<'py>(py: Python<'py>, faces: &[[u32; 3]]) -> PyResult<Bound<'py, PyArray2<i64>>> {
    let flat: Vec<i64> = faces.iter().flat_map(|f| f.map(i64::from)).collect();
    PyArray1::from_vec(py, flat).reshape([faces.len(), 3])
}

pub(crate) fn parse_weighting(name: &str) -> PyResult<NormalWeighting> {
    match name {
        "area" => Ok(NormalWeighting::Area),
        "angle" => Ok(NormalWeighting::Angle),
        "max" => Ok(NormalWeighting::Max),
        other => Err(PyValueError::new_err(format!(
            "unknown normal weighting {other:?}: expected 'area', 'angle' or 'max'"
        ))),
    }
}

// ---- mesh handle: the validated mesh and its topology, built once --------------------------

/// A validated mesh held in Rust with its topology, so later stages reuse it.
#[pyclass(frozen)]
pub(crate) struct CoreMesh {
    pub(crate) mesh: Mesh,
    topology: OnceLock<Topology>,
}

impl CoreMesh {
    /// The topology, built on first use (with the GIL released).
    pub(crate) fn topology(&self, py: Python<'_>) -> &Topology {
        if let Some(topology) = self.topology.get() {
            return topology;
        }
        let built = without_gil(py, || Topology::build(&self.mesh));
        self.topology.get_or_init(|| built)
    }
}

#[pymethods]
impl CoreMesh {
    #[new]
    fn new(
        vertices: PyReadonlyArray2<'_, f64>,
        faces: PyReadonlyArray2<'_, i64>,
    ) -> PyResult<Self> {
        let mesh = mesh_from_arrays(&vertices, &faces)?;
        Ok(CoreMesh { mesh, topology: OnceLock::new() })
    }

    /// Edge and boundary statistics.
    fn topology_summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = self.topology(py);
        let d = PyDict::new(py);
        d.set_item("mean_edge_length", t.mean_edge_length)?;
        d.set_item("edge_count", t.edge_count)?;
        d.set_item("boundary_edge_count", t.boundary_edge_count)?;
        d.set_item("non_manifold_edge_count", t.non_manifold_edge_count)?;
        d.set_item("boundary_vertex_count", t.boundary_vertex.iter().filter(|&&b| b).count())?;
        Ok(d)
    }

    fn boundary_vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_slice(py, &self.topology(py).boundary_vertex)
    }

    fn vertex_neighbors<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<u64>>, Bound<'py, PyArray1<u32>>) {
        let csr = &self.topology(py).vertex_neighbors;
        let offsets: Vec<u64> = csr.offsets.iter().map(|&o| o as u64).collect();
        (PyArray1::from_vec(py, offsets), PyArray1::from_slice(py, &csr.indices))
    }

    fn face_normals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let normals = without_gil(py, || normals::face_normals(&self.mesh));
        array_n3(py, normals)
    }

    fn vertex_normals<'py>(
        &self,
        py: Python<'py>,
        weighting: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let weighting = parse_weighting(weighting)?;
        let topology = self.topology(py);
        let normals = without_gil(py, || normals::vertex_normals(&self.mesh, topology, weighting));
        array_n3(py, normals)
    }

    /// Principal curvatures (Beniere et al.), returned as a dict of arrays.
    fn curvature<'py>(
        &self,
        py: Python<'py>,
        rings: usize,
        weighting: &str,
    ) -> PyResult<Bound<'py, PyDict>> {
        let options = CurvatureOptions { rings, normal_weighting: parse_weighting(weighting)? };
        let topology = self.topology(py);
        let result = without_gil(py, || curvature::compute(&self.mesh, topology, &options))
            .map_err(to_py_error)?;
        curvature_dict(py, result)
    }
}

fn curvature_dict(py: Python<'_>, c: Curvature) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("kmin", PyArray1::from_vec(py, c.kmin))?;
    d.set_item("kmax", PyArray1::from_vec(py, c.kmax))?;
    d.set_item("mean", PyArray1::from_vec(py, c.mean))?;
    d.set_item("gauss", PyArray1::from_vec(py, c.gauss))?;
    d.set_item("dmin", array_n3(py, c.dmin)?)?;
    d.set_item("dmax", array_n3(py, c.dmax)?)?;
    d.set_item("normals", array_n3(py, c.normals)?)?;
    d.set_item("undefined_count", c.undefined_count)?;
    Ok(d)
}

// ---- repair -----------------------------------------------------------------------------

fn report_dict<'py>(py: Python<'py>, r: &RepairReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("welded_vertices", r.welded_vertices)?;
    d.set_item("degenerate_faces", r.degenerate_faces)?;
    d.set_item("duplicate_faces", r.duplicate_faces)?;
    d.set_item("unreferenced_vertices", r.unreferenced_vertices)?;
    d.set_item("flipped_faces", r.flipped_faces)?;
    d.set_item("components", r.components)?;
    d.set_item("closed_components", r.closed_components)?;
    d.set_item("non_orientable_components", r.non_orientable_components)?;
    d.set_item("boundary_edges", r.boundary_edges)?;
    d.set_item("non_manifold_edges", r.non_manifold_edges)?;
    Ok(d)
}

type RepairOutput<'py> = (
    CoreMesh,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<i64>>,
    Bound<'py, PyDict>,
    Bound<'py, PyArray1<u32>>,
    Bound<'py, PyArray1<u32>>,
);

/// Validate and repair; returns (core mesh, vertices, faces, report, vertex_map, face_origin).
/// The core mesh is the repaired mesh itself, so it is not validated and copied a second time.
#[pyfunction]
fn repair_mesh<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray2<'py, f64>,
    faces: PyReadonlyArray2<'py, i64>,
    weld: bool,
    orient: bool,
) -> PyResult<RepairOutput<'py>> {
    let mesh = mesh_from_arrays(&vertices, &faces)?;
    let repaired = without_gil(py, || repair::repair(mesh, RepairOptions { weld, orient }))
        .map_err(to_py_error)?;
    let report = report_dict(py, &repaired.report)?;
    let vertices_out = array_n3(py, repaired.mesh.vertices().to_vec())?;
    let faces_out = faces_array(py, repaired.mesh.faces())?;
    let core = CoreMesh { mesh: repaired.mesh, topology: OnceLock::new() };
    Ok((
        core,
        vertices_out,
        faces_out,
        report,
        PyArray1::from_vec(py, repaired.vertex_map),
        PyArray1::from_vec(py, repaired.face_origin),
    ))
}

// ---- histograms and analysis ------------------------------------------------------------

fn spec(bins: usize, lo: f64, hi: f64, bandwidth: f64) -> HistogramSpec {
    HistogramSpec { bins, lo, hi, bandwidth }
}

type KdeOutput<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>, usize, usize);
type KdeFunction = fn(&[f64], &HistogramSpec) -> curvhist_core::Result<Histogram>;

/// Run one of the core's KDE functions with the GIL released and return its arrays.
fn run_kde<'py>(
    py: Python<'py>,
    kde_function: KdeFunction,
    values: &PyReadonlyArray1<'py, f64>,
    spec: HistogramSpec,
) -> PyResult<KdeOutput<'py>> {
    let values =
        values.as_slice().map_err(|_| PyValueError::new_err("values must be contiguous"))?;
    let h = without_gil(py, || kde_function(values, &spec)).map_err(to_py_error)?;
    Ok((
        PyArray1::from_vec(py, h.centers),
        PyArray1::from_vec(py, h.density),
        h.sample_count,
        h.nonfinite_count,
    ))
}

/// Kernel-density histogram (eq. 4-5): (centers, density, sample_count, nonfinite_count).
#[pyfunction]
fn kde<'py>(
    py: Python<'py>,
    values: PyReadonlyArray1<'py, f64>,
    bins: usize,
    lo: f64,
    hi: f64,
    bandwidth: f64,
) -> PyResult<KdeOutput<'py>> {
    run_kde(py, histogram::kde, &values, spec(bins, lo, hi, bandwidth))
}

/// The O(n x bins) sum of eq. 4, for tests.
#[pyfunction]
fn kde_brute_force<'py>(
    py: Python<'py>,
    values: PyReadonlyArray1<'py, f64>,
    bins: usize,
    lo: f64,
    hi: f64,
    bandwidth: f64,
) -> PyResult<KdeOutput<'py>> {
    run_kde(py, histogram::kde_brute_force, &values, spec(bins, lo, hi, bandwidth))
}

#[pyfunction]
fn second_derivative<'py>(
    py: Python<'py>,
    density: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    Ok(PyArray1::from_vec(py, analysis::second_derivative(density.as_slice()?)))
}

fn mixture_dict<'py>(py: Python<'py>, m: &Mixture) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let components: Vec<(f64, f64, f64)> =
        m.components.iter().map(|c| (c.weight, c.mean, c.std)).collect();
    d.set_item("components", components)?;
    d.set_item("iterations", m.iterations)?;
    d.set_item("converged", m.converged)?;
    d.set_item("log_likelihood", m.log_likelihood)?;
    Ok(d)
}

fn analysis_dict<'py>(py: Python<'py>, a: &HistogramAnalysis) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("raw_peaks", a.extrema.peaks.clone())?;
    d.set_item("raw_valleys", a.extrema.valleys.clone())?;
    d.set_item("peaks", a.significant.peaks.clone())?;
    d.set_item("valleys", a.significant.valleys.clone())?;
    d.set_item("mean", a.moments.mean)?;
    d.set_item("std", a.moments.std)?;
    match &a.mixture {
        Some(m) => d.set_item("mixture", mixture_dict(py, m)?)?,
        None => d.set_item("mixture", py.None())?,
    }
    Ok(d)
}

/// Peaks, valleys, moments and mixture of a histogram (Section 3.2).
#[pyfunction]
#[allow(clippy::too_many_arguments)] // the fields of AnalysisOptions, one argument each
fn analyze_histogram<'py>(
    py: Python<'py>,
    centers: PyReadonlyArray1<'py, f64>,
    density: PyReadonlyArray1<'py, f64>,
    sample_count: usize,
    window: usize,
    fit_mixture: bool,
    max_em_iterations: usize,
    min_mode_mass: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let histogram = Histogram {
        centers: centers.as_slice()?.to_vec(),
        density: density.as_slice()?.to_vec(),
        sample_count,
        nonfinite_count: 0,
    };
    if histogram.centers.len() != histogram.density.len() {
        return Err(PyValueError::new_err("centers and density must have the same length"));
    }
    let options = AnalysisOptions { window, fit_mixture, max_em_iterations, min_mode_mass };
    let result = without_gil(py, || analysis::analyze(&histogram, &options));
    analysis_dict(py, &result)
}

/// EM from a given start: `initial` is a list of (weight, mean, std).
#[pyfunction]
fn fit_mixture<'py>(
    py: Python<'py>,
    centers: PyReadonlyArray1<'py, f64>,
    density: PyReadonlyArray1<'py, f64>,
    initial: Vec<(f64, f64, f64)>,
    max_iterations: usize,
    tolerance: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let initial: Vec<Component> =
        initial.into_iter().map(|(weight, mean, std)| Component { weight, mean, std }).collect();
    let (centers, density) = (centers.as_slice()?, density.as_slice()?);
    if centers.len() != density.len() {
        return Err(PyValueError::new_err("centers and density must have the same length"));
    }
    let m =
        without_gil(py, || mixture::fit_em(centers, density, &initial, max_iterations, tolerance));
    mixture_dict(py, &m)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MeshError", m.py().get_type::<MeshError>())?;
    m.add("InternalError", m.py().get_type::<PyRuntimeError>())?;
    m.add_class::<CoreMesh>()?;
    m.add_function(wrap_pyfunction!(repair_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(kde, m)?)?;
    m.add_function(wrap_pyfunction!(kde_brute_force, m)?)?;
    m.add_function(wrap_pyfunction!(second_derivative, m)?)?;
    m.add_function(wrap_pyfunction!(analyze_histogram, m)?)?;
    m.add_function(wrap_pyfunction!(fit_mixture, m)?)?;
    m.add_function(wrap_pyfunction!(segmentation::segment, m)?)?;
    m.add_function(wrap_pyfunction!(refine::split_regions, m)?)?;
    primitives::register(m)?;
    Ok(())
}
