//! Bindings of primitive detection and quality: arrays in, dicts of numbers out, GIL released.
//! Detection options are keywords; omitted ones take `PrimitiveOptions::default()`.

use curvhist_core::fitting::{PrimitiveType, Shape};
use curvhist_core::mixture::{Component, Mixture};
use curvhist_core::primitives::{self, CurvatureView, PrimitiveOptions, RegionPrimitive};
use curvhist_core::quality;
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::arrays::{rows3, slice};
use crate::core_mesh::CoreMesh;
use crate::defaults::{count, named};
use crate::{without_gil, IntoPy};

fn params_dict<'py>(py: Python<'py>, shape: &Shape) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match *shape {
        Shape::Plane { normal, offset } => {
            d.set_item("normal", normal.to_vec())?;
            d.set_item("offset", offset)?;
        }
        Shape::Sphere { center, radius } => {
            d.set_item("center", center.to_vec())?;
            d.set_item("radius", radius)?;
        }
        Shape::Cylinder { axis, point, radius } => {
            d.set_item("axis", axis.to_vec())?;
            d.set_item("point", point.to_vec())?;
            d.set_item("radius", radius)?;
        }
        Shape::Cone { apex, axis, half_angle } => {
            d.set_item("apex", apex.to_vec())?;
            d.set_item("axis", axis.to_vec())?;
            d.set_item("half_angle", half_angle)?;
        }
        Shape::Torus { center, axis, major_radius, minor_radius } => {
            d.set_item("center", center.to_vec())?;
            d.set_item("axis", axis.to_vec())?;
            d.set_item("major_radius", major_radius)?;
            d.set_item("minor_radius", minor_radius)?;
        }
    }
    Ok(d)
}

fn region_dict<'py>(py: Python<'py>, r: &RegionPrimitive) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("label", r.label)?;
    d.set_item("type", r.kind.name())?;
    d.set_item("fitted_type", r.fitted_kind.name())?;
    d.set_item("curvature_type", r.curvature_kind.name())?;
    d.set_item("type_reason", &r.type_reason)?;
    match &r.shape {
        Some(shape) => d.set_item("fitted_params", params_dict(py, shape)?)?,
        None => d.set_item("fitted_params", PyDict::new(py))?,
    }
    d.set_item("rms", r.rms)?;
    d.set_item("inlier_share", r.inlier_share)?;
    d.set_item("accepted", r.accepted)?;
    d.set_item("noise_sigma", r.noise_sigma)?;
    d.set_item("noise_count", r.noise_count)?;
    d.set_item("noise_source", r.noise_source)?;
    d.set_item("quality", r.quality)?;
    d.set_item("convex", r.convex)?;
    d.set_item("face_count", r.face_count)?;
    d.set_item("vertex_count", r.vertex_count)?;
    d.set_item("erosion", r.erosion)?;
    d.set_item("misfit_ratio", r.misfit_ratio)?;
    d.set_item("residual_correlation", r.residual_structure.correlation)?;
    d.set_item("residual_mean_square", r.residual_structure.mean_square)?;
    d.set_item("mesh_noise_sigma", r.mesh_noise_sigma)?;
    let t = PyDict::new(py);
    t.set_item("plane_zero", r.tolerances.plane_zero)?;
    t.set_item("sphere_interval", r.tolerances.sphere_interval.to_vec())?;
    t.set_item("cylinder_zero", r.tolerances.cylinder_zero)?;
    t.set_item("distance", r.tolerances.distance)?;
    t.set_item("curvature_noise_sigma", r.tolerances.curvature_noise_sigma)?;
    d.set_item("tolerances", t)?;
    let s = &r.stats;
    let st = PyDict::new(py);
    st.set_item("count", s.count)?;
    st.set_item("kmin_mean", s.kmin_mean)?;
    st.set_item("kmin_std", s.kmin_std)?;
    st.set_item("kmax_mean", s.kmax_mean)?;
    st.set_item("kmax_std", s.kmax_std)?;
    st.set_item("mean_mean", s.mean_mean)?;
    st.set_item("mean_std", s.mean_std)?;
    st.set_item("kmin_mode", s.kmin_mode)?;
    st.set_item("kmax_mode", s.kmax_mode)?;
    st.set_item("small_median", s.small_median)?;
    st.set_item("small_spread", s.small_spread)?;
    st.set_item("large_median", s.large_median)?;
    st.set_item("large_spread", s.large_spread)?;
    st.set_item("mean_spread", s.mean_spread)?;
    st.set_item("small_direction_coherence", s.small_direction_coherence)?;
    d.set_item("stats", st)?;
    let candidates: Vec<(&str, f64)> = r.candidates.iter().map(|(k, v)| (k.name(), *v)).collect();
    d.set_item("candidates", candidates)?;
    Ok(d)
}

fn quality_dict<'py>(py: Python<'py>, q: &quality::RegionQuality) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("count", q.count)?;
    d.set_item("min", q.min)?;
    d.set_item("max", q.max)?;
    d.set_item("mean_sigma_min", q.mean_sigma_min)?;
    d.set_item("mean_sigma_max", q.mean_sigma_max)?;
    d.set_item("mean_sigma_mean", q.mean_sigma_mean)?;
    d.set_item("weighted_sigma_min", q.weighted_sigma_min)?;
    d.set_item("weighted_sigma_max", q.weighted_sigma_max)?;
    d.set_item("weighted_sigma_mean", q.weighted_sigma_mean)?;
    d.set_item("weighted_quality", q.weighted_quality)?;
    d.set_item("noise_sigma", q.noise_sigma)?;
    d.set_item("noise_count", q.noise_count)?;
    Ok(d)
}

/// Primitives of every labelled region: (list of region dicts, region-quality dict).
/// (64 lines, 22 of them the parameter list: one line per keyword option keeps the names, the
/// Python API, greppable.)
#[pyfunction]
#[allow(clippy::too_many_arguments)] // the curvature columns and the keyword options, one each
#[pyo3(signature = (mesh, labels, kmin, kmax, dmin, dmax, normals, rings, *, mode=None,
    min_faces=None, max_fit_points=None, screen_points=None, early_stop=None,
    min_inlier_share=None, model_f_critical=None, inlier_sigmas=None, distance_floor=None,
    distance_cap=None, fixed_distance_tolerance=None, fixed_curvature_tolerance=None))]
fn detect_primitives<'py>(
    py: Python<'py>,
    mesh: PyRef<'py, CoreMesh>,
    labels: PyReadonlyArray1<'py, i64>,
    kmin: PyReadonlyArray1<'py, f64>,
    kmax: PyReadonlyArray1<'py, f64>,
    dmin: PyReadonlyArray2<'py, f64>,
    dmax: PyReadonlyArray2<'py, f64>,
    normals: PyReadonlyArray2<'py, f64>,
    rings: i64,
    mode: Option<&str>,
    min_faces: Option<i64>,
    max_fit_points: Option<i64>,
    screen_points: Option<i64>,
    early_stop: Option<bool>,
    min_inlier_share: Option<f64>,
    model_f_critical: Option<f64>,
    inlier_sigmas: Option<f64>,
    distance_floor: Option<f64>,
    distance_cap: Option<f64>,
    fixed_distance_tolerance: Option<f64>,
    fixed_curvature_tolerance: Option<f64>,
) -> PyResult<(Bound<'py, PyList>, Bound<'py, PyDict>)> {
    let base = PrimitiveOptions::default();
    let options = PrimitiveOptions {
        mode: named(mode, base.mode).or_raise()?,
        min_faces: count("min_faces", min_faces, base.min_faces).or_raise()?,
        max_fit_points: count("max_fit_points", max_fit_points, base.max_fit_points).or_raise()?,
        screen_points: count("screen_points", screen_points, base.screen_points).or_raise()?,
        early_stop: early_stop.unwrap_or(base.early_stop),
        min_inlier_share: min_inlier_share.unwrap_or(base.min_inlier_share),
        model_f_critical: model_f_critical.unwrap_or(base.model_f_critical),
        inlier_sigmas: inlier_sigmas.unwrap_or(base.inlier_sigmas),
        distance_floor: distance_floor.unwrap_or(base.distance_floor),
        distance_cap: distance_cap.unwrap_or(base.distance_cap),
        fixed_distance_tolerance: fixed_distance_tolerance.unwrap_or(base.fixed_distance_tolerance),
        fixed_curvature_tolerance: fixed_curvature_tolerance
            .unwrap_or(base.fixed_curvature_tolerance),
        ..base
    };
    let view = CurvatureView {
        kmin: slice(&kmin, "kmin").or_raise()?,
        kmax: slice(&kmax, "kmax").or_raise()?,
        dmin: rows3(&dmin, "dmin").or_raise()?,
        dmax: rows3(&dmax, "dmax").or_raise()?,
        normals: rows3(&normals, "normals").or_raise()?,
        rings: count("rings", Some(rings), 0).or_raise()?,
    };
    let labels = slice(&labels, "labels").or_raise()?;
    let topology = mesh.topology(py)?;
    let core_mesh = &mesh.mesh;
    let (regions, summary) = without_gil(py, || {
        primitives::detect(core_mesh, topology, &view, labels, &options).map(|r| {
            let q = quality::region_quality(&r);
            (r, q)
        })
    })
    .or_raise()?;
    let list = PyList::empty(py);
    for r in &regions {
        list.append(region_dict(py, r)?)?;
    }
    Ok((list, quality_dict(py, &summary)?))
}

/// Table 4a statistics of a mixture given as (weights, means, stds).
#[pyfunction]
fn mixture_quality<'py>(
    py: Python<'py>,
    components: Vec<(f64, f64, f64)>,
    sharp_ratio: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let mixture = Mixture {
        components: components
            .into_iter()
            .map(|(weight, mean, std)| Component { weight, mean, std })
            .collect(),
        iterations: 0,
        converged: true,
        log_likelihood: f64::NAN,
    };
    let q = quality::mixture_quality(&mixture, sharp_ratio);
    let d = PyDict::new(py);
    d.set_item("stds", q.stds)?;
    d.set_item("weights", q.weights)?;
    d.set_item("means", q.means)?;
    d.set_item("outlier", q.outlier)?;
    d.set_item("mean", q.mean)?;
    d.set_item("weighted_mean", q.weighted_mean)?;
    d.set_item("mean_without_outliers", q.mean_without_outliers)?;
    d.set_item("weighted_mean_without_outliers", q.weighted_mean_without_outliers)?;
    Ok(d)
}

/// Eq. 10 verdict name for a deviation and a kernel width.
#[pyfunction]
fn quality_verdict(sigma: f64, bandwidth: f64) -> &'static str {
    quality::verdict(sigma, bandwidth).name()
}

/// Names of the primitive types, simplest first, then "other".
#[pyfunction]
fn primitive_types() -> Vec<&'static str> {
    PrimitiveType::FITTED.iter().map(|k| k.name()).chain(["other"]).collect()
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(detect_primitives, m)?)?;
    m.add_function(wrap_pyfunction!(mixture_quality, m)?)?;
    m.add_function(wrap_pyfunction!(quality_verdict, m)?)?;
    m.add_function(wrap_pyfunction!(primitive_types, m)?)?;
    Ok(())
}
