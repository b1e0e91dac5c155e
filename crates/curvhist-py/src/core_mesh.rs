//! The mesh handle (validated mesh and its topology, built once), its per-vertex queries
//! (normals, curvature) and the repair that makes it.

use std::sync::{Arc, Mutex, OnceLock};

use curvhist_core::curvature::{self, Curvature, CurvatureOptions};
use curvhist_core::normals::{self, NormalWeighting};
use curvhist_core::repair::{self, RepairOptions, RepairReport};
use curvhist_core::topology::Topology;
use curvhist_core::{Error, Mesh, Vec3};
use numpy::ndarray::{ArrayView1, ArrayView2};
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{array_n3, faces_array, rows3, slice};
use crate::defaults::{count, named};
use crate::{without_gil, IntoPy};

fn mesh_from_arrays(
    vertices: &PyReadonlyArray2<'_, f64>,
    faces: &PyReadonlyArray2<'_, i64>,
) -> Result<Mesh, Error> {
    let vertices = rows3(vertices, "vertices")?.to_vec();
    let faces = rows3(faces, "faces")?;
    Mesh::from_i64_faces(vertices, faces)
}

/// A mesh from the arrays of a file as read: float64 or float32 coordinates (widened
/// exactly while copied), int64 or int32 indices; no intermediate float64/int64 copy.
fn mesh_from_file_arrays(vertices: &Bound<'_, PyAny>, faces: &Bound<'_, PyAny>) -> PyResult<Mesh> {
    let vertices: Vec<Vec3> = if let Ok(wide) = vertices.extract::<PyReadonlyArray2<'_, f64>>() {
        rows3(&wide, "vertices").or_raise()?.to_vec()
    } else {
        let narrow = vertices.extract::<PyReadonlyArray2<'_, f32>>()?;
        let rows = rows3(&narrow, "vertices").or_raise()?;
        rows.iter().map(|row| row.map(f64::from)).collect()
    };
    if let Ok(narrow) = faces.extract::<PyReadonlyArray2<'_, i32>>() {
        return Mesh::from_signed_faces(vertices, rows3(&narrow, "faces").or_raise()?).or_raise();
    }
    let wide = faces.extract::<PyReadonlyArray2<'_, i64>>()?;
    Mesh::from_signed_faces(vertices, rows3(&wide, "faces").or_raise()?).or_raise()
}

/// A CSR as (offsets, indices) arrays.
type CsrArrays<'py> = (Bound<'py, PyArray1<u64>>, Bound<'py, PyArray1<u32>>);
/// The curvatures kept while sharing is on, by the options that computed them.
type SharedCurvatures = Vec<(CurvatureOptions, Arc<Curvature>)>;

/// A validated mesh held in Rust with its topology, so later stages reuse it.
///
/// While curvature sharing is on (`share_curvature(True)`, the pipeline's doing for one
/// analysis), each curvature computed for this mesh is kept by its options and handed to every
/// later request, from Python or from the segmentation: one computation per scale.
#[pyclass(frozen)]
pub(crate) struct CoreMesh {
    pub(crate) mesh: Mesh,
    topology: OnceLock<Topology>,
    shared: Mutex<Option<SharedCurvatures>>,
}

/// Keeps a shared curvature alive while numpy arrays view its columns.
#[pyclass(frozen)]
struct CurvatureOwner {
    _curvature: Arc<Curvature>,
}

impl CoreMesh {
    fn with_mesh(mesh: Mesh) -> Self {
        CoreMesh { mesh, topology: OnceLock::new(), shared: Mutex::new(None) }
    }

    /// A mesh whose topology is known already (the repair's).
    fn with_topology(mesh: Mesh, topology: Option<Topology>) -> Self {
        let core = CoreMesh::with_mesh(mesh);
        if let Some(topology) = topology {
            let _ = core.topology.set(topology);
        }
        core
    }

    /// The curvature with `options`: the shared one when sharing is on and it was computed
    /// already, else computed (and kept when sharing is on). Call without the GIL.
    pub(crate) fn shared_curvature(
        &self,
        topology: &Topology,
        options: &CurvatureOptions,
    ) -> Result<Arc<Curvature>, Error> {
        let kept = |shared: &SharedCurvatures| {
            shared.iter().find(|(o, _)| o == options).map(|(_, c)| Arc::clone(c))
        };
        if let Some(found) = self.lock_shared().as_ref().and_then(kept) {
            return Ok(found);
        }
        let computed = Arc::new(curvature::compute(&self.mesh, topology, options)?);
        if let Some(shared) = self.lock_shared().as_mut() {
            if let Some(found) = kept(shared) {
                return Ok(found); // computed meanwhile by another thread: keep one
            }
            shared.push((*options, Arc::clone(&computed)));
        }
        Ok(computed)
    }

    /// The curvature with `options` as [`Self::shared_curvature`] gives it, no longer kept for
    /// later requests: its last users are the caller and whoever holds it already, so that it
    /// is freed as soon as they let go. Call without the GIL.
    pub(crate) fn take_shared_curvature(
        &self,
        topology: &Topology,
        options: &CurvatureOptions,
    ) -> Result<Arc<Curvature>, Error> {
        let taken = self.shared_curvature(topology, options)?;
        if let Some(shared) = self.lock_shared().as_mut() {
            shared.retain(|(kept, _)| kept != options);
        }
        Ok(taken)
    }

    /// Whether curvature sharing is on.
    pub(crate) fn shares_curvature(&self) -> bool {
        self.lock_shared().is_some()
    }

    fn lock_shared(&self) -> std::sync::MutexGuard<'_, Option<SharedCurvatures>> {
        self.shared.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// The topology, built on first use (with the GIL released; Ctrl-C stops the build and
    /// leaves nothing cached).
    pub(crate) fn topology(&self, py: Python<'_>) -> PyResult<&Topology> {
        if let Some(topology) = self.topology.get() {
            return Ok(topology);
        }
        let built = without_gil(py, || Topology::try_build(&self.mesh)).or_raise()?;
        Ok(self.topology.get_or_init(|| built))
    }
}

#[pymethods]
impl CoreMesh {
    #[new]
    fn new(
        vertices: PyReadonlyArray2<'_, f64>,
        faces: PyReadonlyArray2<'_, i64>,
    ) -> PyResult<Self> {
        let mesh = mesh_from_arrays(&vertices, &faces).or_raise()?;
        Ok(CoreMesh::with_mesh(mesh))
    }

    /// The mesh's vertices, (n, 3) float64, viewing the core's (no copy).
    fn vertices<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        vertices_view(slf)
    }

    /// The mesh's faces, (m, 3) int32 viewing the core's (int64 copy past 2^31 vertices).
    fn faces<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        faces_view(slf)
    }

    /// Turn curvature sharing on (keep each curvature computed, hand it to later requests)
    /// or off (forget the kept ones; arrays already returned stay valid).
    fn share_curvature(&self, on: bool) {
        *self.lock_shared() = on.then(Vec::new);
    }

    /// Edge and boundary statistics.
    fn topology_summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = self.topology(py)?;
        let d = PyDict::new(py);
        d.set_item("mean_edge_length", t.mean_edge_length)?;
        d.set_item("edge_count", t.edge_count)?;
        d.set_item("boundary_edge_count", t.boundary_edge_count)?;
        d.set_item("non_manifold_edge_count", t.non_manifold_edge_count)?;
        d.set_item("boundary_vertex_count", t.boundary_vertex.iter().filter(|&&b| b).count())?;
        Ok(d)
    }

    fn boundary_vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        Ok(PyArray1::from_slice(py, &self.topology(py)?.boundary_vertex))
    }

    fn vertex_neighbors<'py>(&self, py: Python<'py>) -> PyResult<CsrArrays<'py>> {
        let csr = &self.topology(py)?.vertex_neighbors;
        let offsets: Vec<u64> = csr.offsets.iter().map(|&o| o as u64).collect();
        Ok((PyArray1::from_vec(py, offsets), PyArray1::from_slice(py, &csr.indices)))
    }

    /// Triangle areas (the same bits as `curvhist.geometry.triangle_areas`).
    fn face_areas<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, without_gil(py, || self.mesh.face_areas()))
    }

    /// Per face (`faces`: their numbers, default all) the mean of `per_vertex` over its
    /// corners with a finite value, NaN where none has one.
    #[pyo3(signature = (per_vertex, faces=None))]
    fn face_means<'py>(
        &self,
        py: Python<'py>,
        per_vertex: PyReadonlyArray1<'py, f64>,
        faces: Option<PyReadonlyArray1<'py, u32>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let values = slice(&per_vertex, "per-vertex values").or_raise()?;
        let chosen = faces.as_ref().map(|f| slice(f, "faces")).transpose().or_raise()?;
        let means = without_gil(py, || self.mesh.face_means(values, chosen)).or_raise()?;
        Ok(PyArray1::from_vec(py, means))
    }

    fn face_normals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let normals = without_gil(py, || normals::face_normals(&self.mesh));
        array_n3(py, normals)
    }

    /// Unit vertex normals; `weighting` omitted: the curvature's default.
    #[pyo3(signature = (weighting=None))]
    fn vertex_normals<'py>(
        &self,
        py: Python<'py>,
        weighting: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let default = CurvatureOptions::default().normal_weighting;
        let weighting: NormalWeighting = named(weighting, default).or_raise()?;
        let topology = self.topology(py)?;
        let normals = without_gil(py, || normals::vertex_normals(&self.mesh, topology, weighting));
        array_n3(py, normals)
    }

    /// Principal curvatures (Beniere et al.), returned as a dict of arrays; options omitted
    /// take `CurvatureOptions::default()`.
    #[pyo3(signature = (rings=None, weighting=None))]
    fn curvature<'py>(
        &self,
        py: Python<'py>,
        rings: Option<i64>,
        weighting: Option<&str>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let base = CurvatureOptions::default();
        let options = CurvatureOptions {
            rings: count("rings", rings, base.rings).or_raise()?,
            normal_weighting: named(weighting, base.normal_weighting).or_raise()?,
        };
        let topology = self.topology(py)?;
        if self.shares_curvature() {
            let shared =
                without_gil(py, || self.shared_curvature(topology, &options)).or_raise()?;
            return shared_curvature_dict(py, shared);
        }
        let result =
            without_gil(py, || curvature::compute(&self.mesh, topology, &options)).or_raise()?;
        curvature_dict(py, result)
    }
}

/// The columns of a shared curvature as numpy arrays viewing it (no copy; the arrays keep it
/// alive). Python marks them read-only: the segmentation reads the same memory.
fn shared_curvature_dict(py: Python<'_>, c: Arc<Curvature>) -> PyResult<Bound<'_, PyDict>> {
    let owner = Bound::new(py, CurvatureOwner { _curvature: Arc::clone(&c) })?.into_any();
    let d = PyDict::new(py);
    for (name, column) in
        [("kmin", &c.kmin), ("kmax", &c.kmax), ("mean", &c.mean), ("gauss", &c.gauss)]
    {
        // SAFETY: the vector lives in the Arc that `owner` holds and is never changed again.
        let array =
            unsafe { PyArray1::borrow_from_array(&ArrayView1::from(&column[..]), owner.clone()) };
        d.set_item(name, array)?;
    }
    for (name, rows) in [("dmin", &c.dmin), ("dmax", &c.dmax), ("normals", &c.normals)] {
        let view = ArrayView2::from_shape((rows.len(), 3), rows.as_flattened())
            .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
        // SAFETY: as above.
        let array = unsafe { PyArray2::borrow_from_array(&view, owner.clone()) };
        d.set_item(name, array)?;
    }
    d.set_item("undefined_count", c.undefined_count)?;
    Ok(d)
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

fn report_dict<'py>(py: Python<'py>, r: &RepairReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("welded_vertices", r.welded_vertices)?;
    d.set_item("near_welded_vertices", r.near_welded_vertices)?;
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
    Bound<'py, CoreMesh>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyAny>,
    Bound<'py, PyDict>,
    Bound<'py, PyArray1<u32>>,
    Bound<'py, PyArray1<u32>>,
);

/// Validate and repair; returns (core mesh, vertices, faces, report, vertex_map, face_origin).
/// `vertices` float64 or float32, `faces` int64 or int32 (a file's arrays as read). The core
/// mesh is the repaired mesh itself, so it is not validated and copied a second time.
/// Options omitted take `RepairOptions::default()`; `weld_tolerance` is a share of the
/// bounding-box diagonal within which vertices weld.
#[pyfunction]
#[pyo3(signature = (vertices, faces, weld=None, orient=None, weld_tolerance=None))]
fn repair_mesh<'py>(
    py: Python<'py>,
    vertices: &Bound<'py, PyAny>,
    faces: &Bound<'py, PyAny>,
    weld: Option<bool>,
    orient: Option<bool>,
    weld_tolerance: Option<f64>,
) -> PyResult<RepairOutput<'py>> {
    let mesh = mesh_from_file_arrays(vertices, faces)?;
    let base = RepairOptions::default();
    let options = RepairOptions {
        weld: weld.unwrap_or(base.weld),
        weld_tolerance: weld_tolerance.unwrap_or(base.weld_tolerance),
        orient: orient.unwrap_or(base.orient),
    };
    let repaired = without_gil(py, || repair::repair(mesh, options)).or_raise()?;
    let report = report_dict(py, &repaired.report)?;
    let core = Bound::new(py, CoreMesh::with_topology(repaired.mesh, repaired.topology))?;
    let vertices_out = vertices_view(&core)?;
    let faces_out = faces_view(&core)?;
    Ok((
        core,
        vertices_out,
        faces_out,
        report,
        PyArray1::from_vec(py, repaired.vertex_map),
        PyArray1::from_vec(py, repaired.face_origin),
    ))
}

/// The core mesh's vertices as an (n, 3) float64 array viewing them (no second copy of the
/// mesh's largest array; the array keeps the core mesh alive, which never changes them).
fn vertices_view<'py>(core: &Bound<'py, CoreMesh>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let vertices = core.get().mesh.vertices();
    let view = ArrayView2::from_shape((vertices.len(), 3), vertices.as_flattened())
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    // SAFETY: the vertices live in the frozen CoreMesh that `core` holds; they are never
    // changed or moved while it lives.
    Ok(unsafe { PyArray2::borrow_from_array(&view, core.clone().into_any()) })
}

/// The core mesh's faces as an (m, 3) int32 array viewing them (no second copy; numpy's
/// signed type, so that index arithmetic behaves as usual). Indices are below the vertex
/// count, so the u32 bits read as the same int32 values when the mesh has fewer than 2^31
/// vertices; a larger mesh gets an int64 copy.
fn faces_view<'py>(core: &Bound<'py, CoreMesh>) -> PyResult<Bound<'py, PyAny>> {
    let mesh = &core.get().mesh;
    if mesh.vertex_count() > i32::MAX as usize {
        return Ok(faces_array(core.py(), mesh.faces())?.into_any());
    }
    let flat: &[i32] = bytemuck::cast_slice(mesh.faces().as_flattened());
    let view = ArrayView2::from_shape((mesh.face_count(), 3), flat)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    // SAFETY: as for `vertices_view`: the faces live in the frozen CoreMesh that `core`
    // holds and are never changed or moved while it lives.
    Ok(unsafe { PyArray2::borrow_from_array(&view, core.clone().into_any()) }.into_any())
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<CoreMesh>()?;
    m.add_function(wrap_pyfunction!(repair_mesh, m)?)?;
    Ok(())
}
