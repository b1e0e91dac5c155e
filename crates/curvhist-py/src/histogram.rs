//! Bindings of the histograms (Section 3.1, eq. 4-5) and their analysis (Section 3.2).

use curvhist_core::analysis::{self, AnalysisOptions, HistogramAnalysis};
use curvhist_core::histogram::{self, Histogram, HistogramSpec};
use curvhist_core::mixture::{self, Component, Mixture};
use curvhist_core::Error;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::slice;
use crate::defaults::{count, histogram_spec};
use crate::{without_gil, IntoPy};

type KdeOutput<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>, usize, usize);
type KdeFunction = fn(&[f64], &HistogramSpec) -> curvhist_core::Result<Histogram>;

/// Run one of the core's KDE functions with the GIL released and return its arrays; spec
/// fields omitted take `HistogramSpec::default()`.
fn run_kde<'py>(
    py: Python<'py>,
    kde_function: KdeFunction,
    values: &PyReadonlyArray1<'py, f64>,
    (bins, lo, hi, bandwidth): (Option<i64>, Option<f64>, Option<f64>, Option<f64>),
) -> PyResult<KdeOutput<'py>> {
    let spec = histogram_spec(HistogramSpec::default(), bins, lo, hi, bandwidth).or_raise()?;
    let values = slice(values, "values").or_raise()?;
    let h = without_gil(py, || kde_function(values, &spec)).or_raise()?;
    Ok((
        PyArray1::from_vec(py, h.centers),
        PyArray1::from_vec(py, h.density),
        h.sample_count,
        h.nonfinite_count,
    ))
}

/// Kernel-density histogram (eq. 4-5): (centers, density, sample_count, nonfinite_count).
#[pyfunction]
#[pyo3(signature = (values, bins=None, lo=None, hi=None, bandwidth=None))]
fn kde<'py>(
    py: Python<'py>,
    values: PyReadonlyArray1<'py, f64>,
    bins: Option<i64>,
    lo: Option<f64>,
    hi: Option<f64>,
    bandwidth: Option<f64>,
) -> PyResult<KdeOutput<'py>> {
    run_kde(py, histogram::kde, &values, (bins, lo, hi, bandwidth))
}

/// The O(n x bins) sum of eq. 4, for tests.
#[pyfunction]
#[pyo3(signature = (values, bins=None, lo=None, hi=None, bandwidth=None))]
fn kde_brute_force<'py>(
    py: Python<'py>,
    values: PyReadonlyArray1<'py, f64>,
    bins: Option<i64>,
    lo: Option<f64>,
    hi: Option<f64>,
    bandwidth: Option<f64>,
) -> PyResult<KdeOutput<'py>> {
    run_kde(py, histogram::kde_brute_force, &values, (bins, lo, hi, bandwidth))
}

/// Second derivative of a density (eq. 6), by central differences.
#[pyfunction]
fn second_derivative<'py>(
    py: Python<'py>,
    density: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let density = slice(&density, "density").or_raise()?;
    Ok(PyArray1::from_vec(py, analysis::second_derivative(density)))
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

/// Centers and density of equal length.
fn same_length<'a>(
    centers: &'a PyReadonlyArray1<'_, f64>,
    density: &'a PyReadonlyArray1<'_, f64>,
) -> Result<(&'a [f64], &'a [f64]), Error> {
    let (centers, density) = (slice(centers, "centers")?, slice(density, "density")?);
    if centers.len() != density.len() {
        return Err(Error::LengthMismatch {
            what: "density (one value per bin centre)",
            expected: centers.len(),
            found: density.len(),
        });
    }
    Ok((centers, density))
}

/// Peaks, valleys, moments and mixture of a histogram (Section 3.2); options omitted take
/// `AnalysisOptions::default()`.
#[pyfunction]
#[allow(clippy::too_many_arguments)] // the arrays and the keyword options, one each
#[pyo3(signature = (centers, density, sample_count, *, window=None, fit_mixture=None,
    max_em_iterations=None, min_mode_mass=None))]
fn analyze_histogram<'py>(
    py: Python<'py>,
    centers: PyReadonlyArray1<'py, f64>,
    density: PyReadonlyArray1<'py, f64>,
    sample_count: usize,
    window: Option<i64>,
    fit_mixture: Option<bool>,
    max_em_iterations: Option<i64>,
    min_mode_mass: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let (centers, density) = same_length(&centers, &density).or_raise()?;
    let histogram = Histogram {
        centers: centers.to_vec(),
        density: density.to_vec(),
        sample_count,
        nonfinite_count: 0,
    };
    let base = AnalysisOptions::default();
    let options = AnalysisOptions {
        window: count("window", window, base.window).or_raise()?,
        fit_mixture: fit_mixture.unwrap_or(base.fit_mixture),
        max_em_iterations: count("max_em_iterations", max_em_iterations, base.max_em_iterations)
            .or_raise()?,
        min_mode_mass: min_mode_mass.unwrap_or(base.min_mode_mass),
    };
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
    let (centers, density) = same_length(&centers, &density).or_raise()?;
    let m =
        without_gil(py, || mixture::fit_em(centers, density, &initial, max_iterations, tolerance));
    mixture_dict(py, &m)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(kde, m)?)?;
    m.add_function(wrap_pyfunction!(kde_brute_force, m)?)?;
    m.add_function(wrap_pyfunction!(second_derivative, m)?)?;
    m.add_function(wrap_pyfunction!(analyze_histogram, m)?)?;
    m.add_function(wrap_pyfunction!(fit_mixture, m)?)?;
    Ok(())
}
