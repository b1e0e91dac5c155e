//! Bindings of the segmentation (Section 4.1): options in, labels and tables out, GIL released.

use curvhist_core::histogram::HistogramSpec;
use curvhist_core::refine::{RefineMode, RefineOptions};
use curvhist_core::segmentation::{self, Driver, NodeOutcome, SegmentationOptions, TreeNode};
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::{parse_weighting, to_py_error, without_gil, CoreMesh};

fn parse_driver(name: &str) -> PyResult<Driver> {
    match name {
        "absmax" => Ok(Driver::AbsMax),
        "signedmax" => Ok(Driver::SignedMax),
        "mean" => Ok(Driver::Mean),
        other => Err(PyValueError::new_err(format!(
            "unknown curvature {other:?}: expected 'absmax', 'signedmax' or 'mean'"
        ))),
    }
}

fn outcome_name(outcome: NodeOutcome) -> &'static str {
    match outcome {
        NodeOutcome::Split => "split",
        NodeOutcome::NoThreshold => "no_threshold",
        NodeOutcome::SingleRegion => "single_region",
        NodeOutcome::DepthLimit => "depth_limit",
        NodeOutcome::TooSmall => "too_small",
    }
}

fn node_dict<'py>(py: Python<'py>, n: &TreeNode) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("id", n.id)?;
    d.set_item("parent", n.parent)?;
    d.set_item("depth", n.depth)?;
    d.set_item("secondary", n.secondary)?;
    d.set_item("creases", n.creases)?;
    d.set_item("face_count", n.face_count)?;
    d.set_item("vertex_count", n.vertex_count)?;
    d.set_item("peaks", n.peaks.clone())?;
    d.set_item("valleys", n.valleys.clone())?;
    d.set_item("mean", n.mean)?;
    d.set_item("std", n.std)?;
    d.set_item("thresholds", n.thresholds.clone())?;
    d.set_item("uniform_intervals", n.uniform_intervals.clone())?;
    d.set_item("candidates", n.candidates)?;
    d.set_item("real_regions", n.real_regions)?;
    d.set_item("edge_faces", n.edge_faces)?;
    d.set_item("children", n.children.clone())?;
    d.set_item("region", n.region)?;
    d.set_item("outcome", outcome_name(n.outcome))?;
    Ok(d)
}

/// Segment a mesh; returns a dict of arrays (labels, values, region columns, neighbour CSR) and
/// the recursion tree as a list of dicts.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (mesh, driver, bins, lo, hi, bandwidth, window, valley_fraction,
    multiple_thresholds, rings, noise_target, max_rings, normals, min_region_faces, erosion,
    max_depth, keep_edges, bounded_growth=true, secondary_split=true, crease_split=true, refine="fit",
    refine_smoothness=2.0, refine_merge=true, refine_boundary=true, refine_split=true))]
pub(crate) fn segment<'py>(
    py: Python<'py>,
    mesh: PyRef<'py, CoreMesh>,
    driver: &str,
    bins: usize,
    lo: f64,
    hi: f64,
    bandwidth: f64,
    window: usize,
    valley_fraction: f64,
    multiple_thresholds: bool,
    rings: Option<usize>,
    noise_target: f64,
    max_rings: usize,
    normals: &str,
    min_region_faces: usize,
    erosion: Option<usize>,
    max_depth: usize,
    keep_edges: bool,
    bounded_growth: bool,
    secondary_split: bool,
    crease_split: bool,
    refine: &str,
    refine_smoothness: f64,
    refine_merge: bool,
    refine_boundary: bool,
    refine_split: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let refine_options = RefineOptions {
        smoothness: refine_smoothness,
        merge: refine_merge,
        boundary: refine_boundary,
        split: refine_split,
        ..RefineOptions::default()
    };
    let options = SegmentationOptions {
        driver: parse_driver(driver)?,
        histogram: HistogramSpec { bins, lo, hi, bandwidth },
        window,
        valley_fraction,
        multiple_thresholds,
        rings,
        noise_target,
        max_rings,
        normal_weighting: parse_weighting(normals)?,
        min_region_faces,
        erosion,
        max_depth,
        keep_edges,
        bounded_growth,
        secondary_split,
        crease_split,
        refine: RefineMode::parse(refine).map_err(to_py_error)?,
        refine_options,
    };
    let core = &*mesh;
    let topology = core.topology(py);
    let result = without_gil(py, || segmentation::segment(&core.mesh, topology, &options))
        .map_err(to_py_error)?;
    let d = PyDict::new(py);
    let regions = &result.regions;
    let column =
        |f: &dyn Fn(&segmentation::Region) -> i64| -> Vec<i64> { regions.iter().map(f).collect() };
    d.set_item("labels", PyArray1::from_vec(py, result.labels.clone()))?;
    d.set_item("values", PyArray1::from_vec(py, result.values.clone()))?;
    d.set_item("rings", result.rings)?;
    d.set_item("noise_one_ring", result.noise_one_ring)?;
    d.set_item("noise_used", result.noise_used)?;
    d.set_item("region_label", PyArray1::from_vec(py, column(&|r| r.label as i64)))?;
    d.set_item("region_faces", PyArray1::from_vec(py, column(&|r| r.face_count as i64)))?;
    d.set_item("region_core_faces", PyArray1::from_vec(py, column(&|r| r.core_face_count as i64)))?;
    d.set_item("region_vertices", PyArray1::from_vec(py, column(&|r| r.vertex_count as i64)))?;
    d.set_item(
        "region_node",
        PyArray1::from_vec(py, column(&|r| r.node.map_or(-1, |n| n as i64))),
    )?;
    let areas: Vec<f64> = regions.iter().map(|r| r.area).collect();
    let means: Vec<f64> = regions.iter().map(|r| r.mean_value).collect();
    d.set_item("region_area", PyArray1::from_vec(py, areas))?;
    d.set_item("region_mean_value", PyArray1::from_vec(py, means))?;
    let mut offsets = vec![0i64];
    let mut indices: Vec<i64> = Vec::new();
    for r in regions {
        indices.extend(r.neighbors.iter().map(|&n| n as i64));
        offsets.push(indices.len() as i64);
    }
    d.set_item("neighbor_offsets", PyArray1::from_vec(py, offsets))?;
    d.set_item("neighbor_indices", PyArray1::from_vec(py, indices))?;
    let tree: Vec<Bound<'py, PyDict>> =
        result.tree.iter().map(|n| node_dict(py, n)).collect::<PyResult<_>>()?;
    d.set_item("tree", tree)?;
    if let Some(r) = &result.refinement {
        let kinds: Vec<&str> = r.kinds.iter().map(|k| k.name()).collect();
        d.set_item("region_type", kinds)?;
        d.set_item("region_fit_ratio", PyArray1::from_vec(py, r.fit_ratios.clone()))?;
        d.set_item("noise_sigma", r.noise.sigma)?;
        d.set_item("noise_sigma_measured", r.noise.measured)?;
        d.set_item("noise_sigma_floor", r.noise.floor)?;
        d.set_item("refine_merges", r.merges)?;
        d.set_item("refine_splits", r.splits)?;
        d.set_item("refine_moved_faces", r.moved_faces)?;
    }
    Ok(d)
}
