//! The core's option defaults, published to Python, and the reading of keyword options: an
//! option left out (None) takes the core's `Default`; a given one is converted here and
//! validated by the core, each in one place with one message.

use std::str::FromStr;

use curvhist_core::analysis::AnalysisOptions;
use curvhist_core::curvature::CurvatureOptions;
use curvhist_core::histogram::HistogramSpec;
use curvhist_core::primitives::PrimitiveOptions;
use curvhist_core::quality::SHARP_RATIO;
use curvhist_core::repair::RepairOptions;
use curvhist_core::segmentation::SegmentationOptions;
use curvhist_core::Error;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::segmentation::segmentation_options_dict;

/// A count option: `default` when not given, an error naming it when negative.
pub(crate) fn count(name: &str, given: Option<i64>, default: usize) -> Result<usize, Error> {
    match given {
        None => Ok(default),
        Some(value) => usize::try_from(value).map_err(|_| {
            Error::InvalidParameter(format!("{name} must be a non-negative integer, got {value}"))
        }),
    }
}

/// An optional count option (None = automatic), an error naming it when negative.
pub(crate) fn optional_count(name: &str, given: Option<i64>) -> Result<Option<usize>, Error> {
    given.map(|value| count(name, Some(value), 0)).transpose()
}

/// A named option (`default` when not given), parsed by the core's `FromStr`.
pub(crate) fn named<T: FromStr<Err = Error>>(given: Option<&str>, default: T) -> Result<T, Error> {
    given.map_or(Ok(default), T::from_str)
}

/// Histogram spec from optional fields over `base`.
pub(crate) fn histogram_spec(
    base: HistogramSpec,
    bins: Option<i64>,
    lo: Option<f64>,
    hi: Option<f64>,
    bandwidth: Option<f64>,
) -> Result<HistogramSpec, Error> {
    Ok(HistogramSpec {
        bins: count("bins", bins, base.bins)?,
        lo: lo.unwrap_or(base.lo),
        hi: hi.unwrap_or(base.hi),
        bandwidth: bandwidth.unwrap_or(base.bandwidth),
    })
}

fn histogram_dict<'py>(py: Python<'py>, h: &HistogramSpec) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("bins", h.bins)?;
    d.set_item("lo", h.lo)?;
    d.set_item("hi", h.hi)?;
    d.set_item("bandwidth", h.bandwidth)?;
    Ok(d)
}

fn analysis_dict<'py>(py: Python<'py>, a: &AnalysisOptions) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("window", a.window)?;
    d.set_item("fit_mixture", a.fit_mixture)?;
    d.set_item("max_em_iterations", a.max_em_iterations)?;
    d.set_item("min_mode_mass", a.min_mode_mass)?;
    Ok(d)
}

fn primitive_dict<'py>(py: Python<'py>, p: &PrimitiveOptions) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("mode", p.mode.name())?;
    d.set_item("min_faces", p.min_faces)?;
    d.set_item("max_fit_points", p.max_fit_points)?;
    d.set_item("screen_points", p.screen_points)?;
    d.set_item("early_stop", p.early_stop)?;
    d.set_item("min_inlier_share", p.min_inlier_share)?;
    d.set_item("model_f_critical", p.model_f_critical)?;
    d.set_item("inlier_sigmas", p.inlier_sigmas)?;
    d.set_item("distance_floor", p.distance_floor)?;
    d.set_item("distance_cap", p.distance_cap)?;
    d.set_item("fixed_distance_tolerance", p.fixed_distance_tolerance)?;
    d.set_item("fixed_curvature_tolerance", p.fixed_curvature_tolerance)?;
    Ok(d)
}

/// The core's defaults of every option the bindings take, by stage: `histogram`, `analysis`,
/// `curvature`, `repair`, `segmentation` (keyed as `Segmentation.options`), `primitives`,
/// `quality`.
#[pyfunction]
pub(crate) fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("histogram", histogram_dict(py, &HistogramSpec::default())?)?;
    d.set_item("analysis", analysis_dict(py, &AnalysisOptions::default())?)?;
    let curvature = CurvatureOptions::default();
    let c = PyDict::new(py);
    c.set_item("rings", curvature.rings)?;
    c.set_item("normals", curvature.normal_weighting.name())?;
    d.set_item("curvature", c)?;
    let repair = RepairOptions::default();
    let r = PyDict::new(py);
    r.set_item("weld", repair.weld)?;
    r.set_item("orient", repair.orient)?;
    d.set_item("repair", r)?;
    d.set_item("segmentation", segmentation_options_dict(py, &SegmentationOptions::default())?)?;
    d.set_item("primitives", primitive_dict(py, &PrimitiveOptions::default())?)?;
    let q = PyDict::new(py);
    q.set_item("sharp_ratio", SHARP_RATIO)?;
    d.set_item("quality", q)?;
    Ok(d)
}
