//! Bindings of the segmentation (Section 4.1): keyword options in (omitted ones take
//! `SegmentationOptions::default()`), labels, tables and the options used out, GIL released.

use curvhist_core::curvature::CurvatureOptions;
use curvhist_core::refine::RefineOptions;
use curvhist_core::segmentation::{
    self, NodeOutcome, SegmentationCurvature, SegmentationOptions, TreeNode,
};
use curvhist_core::Error;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::core_mesh::CoreMesh;
use crate::defaults::{count, histogram_spec, named, optional_count};
use crate::{without_gil, IntoPy};

/// The curvature that drives the thresholds, by its Python name.
struct CurvatureName(SegmentationCurvature);

impl std::str::FromStr for CurvatureName {
    type Err = Error;

    fn from_str(name: &str) -> Result<Self, Error> {
        match name {
            "absmax" => Ok(CurvatureName(SegmentationCurvature::AbsMax)),
            "signedmax" => Ok(CurvatureName(SegmentationCurvature::SignedMax)),
            "mean" => Ok(CurvatureName(SegmentationCurvature::Mean)),
            other => Err(Error::InvalidParameter(format!(
                "unknown curvature {other:?}: expected 'absmax', 'signedmax' or 'mean'"
            ))),
        }
    }
}

fn curvature_name(curvature: SegmentationCurvature) -> &'static str {
    match curvature {
        SegmentationCurvature::AbsMax => "absmax",
        SegmentationCurvature::SignedMax => "signedmax",
        SegmentationCurvature::Mean => "mean",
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

/// The options as Python names them (`Segmentation.options`, the report's), in that order.
pub(crate) fn segmentation_options_dict<'py>(
    py: Python<'py>,
    o: &SegmentationOptions,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("curvature", curvature_name(o.curvature))?;
    d.set_item("rings", o.rings)?;
    d.set_item("keep_edges", o.keep_edges)?;
    d.set_item("bounded_growth", o.bounded_growth)?;
    d.set_item("secondary_split", o.secondary_split)?;
    d.set_item("crease_split", o.crease_split)?;
    d.set_item("multiple_thresholds", o.multiple_thresholds)?;
    d.set_item("valley_fraction", o.valley_fraction)?;
    d.set_item("noise_target", o.noise_target)?;
    d.set_item("max_rings", o.max_rings)?;
    d.set_item("min_region_faces", o.min_region_faces)?;
    d.set_item("erosion", o.erosion)?;
    d.set_item("max_depth", o.max_depth)?;
    d.set_item("normals", o.normal_weighting.name())?;
    d.set_item("bins", o.histogram.bins)?;
    d.set_item("range", vec![o.histogram.lo, o.histogram.hi])?;
    d.set_item("bandwidth", o.histogram.bandwidth)?;
    d.set_item("window", o.window)?;
    d.set_item("refine", o.refine.name())?;
    d.set_item("refine_smoothness", o.refine_options.smoothness)?;
    d.set_item("refine_level", o.refine_options.test_level)?;
    d.set_item("refine_fit_points", o.refine_options.fit_points)?;
    d.set_item("refine_merge", o.refine_options.merge)?;
    d.set_item("refine_boundary", o.refine_options.boundary)?;
    d.set_item("refine_split", o.refine_options.split)?;
    Ok(d)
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

/// Segment a mesh; returns a dict of arrays (labels, values, region columns, neighbour CSR),
/// the recursion tree as a list of dicts and the options used (`options`, every omitted one
/// filled from `SegmentationOptions::default()`).
#[pyfunction]
#[allow(clippy::too_many_arguments)] // the keyword options, one each: their names are the API
#[pyo3(signature = (mesh, *, curvature=None, rings=None, keep_edges=None, bounded_growth=None,
    secondary_split=None, crease_split=None, multiple_thresholds=None, valley_fraction=None,
    noise_target=None, max_rings=None, min_region_faces=None, erosion=None, max_depth=None,
    normals=None, bins=None, lo=None, hi=None, bandwidth=None, window=None, refine=None,
    refine_smoothness=None, refine_merge=None, refine_boundary=None, refine_split=None,
    refine_level=None, refine_fit_points=None))]
fn segment<'py>(
    py: Python<'py>,
    mesh: PyRef<'py, CoreMesh>,
    curvature: Option<&str>,
    rings: Option<i64>,
    keep_edges: Option<bool>,
    bounded_growth: Option<bool>,
    secondary_split: Option<bool>,
    crease_split: Option<bool>,
    multiple_thresholds: Option<bool>,
    valley_fraction: Option<f64>,
    noise_target: Option<f64>,
    max_rings: Option<i64>,
    min_region_faces: Option<i64>,
    erosion: Option<i64>,
    max_depth: Option<i64>,
    normals: Option<&str>,
    bins: Option<i64>,
    lo: Option<f64>,
    hi: Option<f64>,
    bandwidth: Option<f64>,
    window: Option<i64>,
    refine: Option<&str>,
    refine_smoothness: Option<f64>,
    refine_merge: Option<bool>,
    refine_boundary: Option<bool>,
    refine_split: Option<bool>,
    refine_level: Option<f64>,
    refine_fit_points: Option<i64>,
) -> PyResult<Bound<'py, PyDict>> {
    let base = SegmentationOptions::default();
    let refine_base = base.refine_options;
    let refine_options = RefineOptions {
        smoothness: refine_smoothness.unwrap_or(refine_base.smoothness),
        merge: refine_merge.unwrap_or(refine_base.merge),
        boundary: refine_boundary.unwrap_or(refine_base.boundary),
        split: refine_split.unwrap_or(refine_base.split),
        test_level: refine_level.unwrap_or(refine_base.test_level),
        fit_points: count("refine_fit_points", refine_fit_points, refine_base.fit_points)
            .or_raise()?,
        ..refine_base
    };
    let options = SegmentationOptions {
        curvature: named(curvature, CurvatureName(base.curvature)).or_raise()?.0,
        histogram: histogram_spec(base.histogram, bins, lo, hi, bandwidth).or_raise()?,
        window: count("window", window, base.window).or_raise()?,
        valley_fraction: valley_fraction.unwrap_or(base.valley_fraction),
        multiple_thresholds: multiple_thresholds.unwrap_or(base.multiple_thresholds),
        rings: optional_count("rings", rings).or_raise()?.or(base.rings),
        noise_target: noise_target.unwrap_or(base.noise_target),
        max_rings: count("max_rings", max_rings, base.max_rings).or_raise()?,
        normal_weighting: named(normals, base.normal_weighting).or_raise()?,
        min_region_faces: count("min_region_faces", min_region_faces, base.min_region_faces)
            .or_raise()?,
        erosion: optional_count("erosion", erosion).or_raise()?.or(base.erosion),
        max_depth: count("max_depth", max_depth, base.max_depth).or_raise()?,
        keep_edges: keep_edges.unwrap_or(base.keep_edges),
        bounded_growth: bounded_growth.unwrap_or(base.bounded_growth),
        secondary_split: secondary_split.unwrap_or(base.secondary_split),
        crease_split: crease_split.unwrap_or(base.crease_split),
        refine: named(refine, base.refine).or_raise()?,
        refine_options,
    };
    let core = &*mesh;
    let topology = core.topology(py)?;
    let result = without_gil(py, || {
        if !core.shares_curvature() {
            return segmentation::segment(&core.mesh, topology, &options);
        }
        // The pipeline's curvatures (one ring, and any scale computed already) are reused.
        // The one ring that only chooses the scale is taken out of the shared ones: the
        // segmentation drops it before computing the wider rings, and nothing else needs it
        // then (the pipeline's result holds it, or not: `keep_curvature`), so the two are not
        // held at once.
        let shared = |rings: usize| {
            let curvature = CurvatureOptions { rings, normal_weighting: options.normal_weighting };
            if rings == 1 && options.rings.is_none() {
                core.take_shared_curvature(topology, &curvature)
            } else {
                core.shared_curvature(topology, &curvature)
            }
        };
        segmentation::segment_with_curvature(&core.mesh, topology, &options, &shared)
    })
    .or_raise()?;
    let d = result_dict(py, &result)?;
    d.set_item("options", segmentation_options_dict(py, &options)?)?;
    Ok(d)
}

fn result_dict<'py>(
    py: Python<'py>,
    result: &segmentation::Segmentation,
) -> PyResult<Bound<'py, PyDict>> {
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
    let stages = PyDict::new(py);
    let s = &result.seconds;
    for (stage, lap) in [
        ("scale", s.scale),
        ("surface", s.surface),
        ("root", s.root),
        ("subtrees", s.subtrees),
        ("handback", s.handback),
        ("table", s.table),
        ("refine", s.refine),
    ] {
        stages.set_item(stage, (lap.wall, lap.cpu))?;
    }
    d.set_item("stage_seconds", stages)?;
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
        let seconds = PyDict::new(py);
        seconds.set_item("fit", r.seconds.fit)?;
        seconds.set_item("boundary", r.seconds.boundary)?;
        seconds.set_item("split", r.seconds.split)?;
        seconds.set_item("merge", r.seconds.merge)?;
        d.set_item("refine_seconds", seconds)?;
    }
    Ok(d)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(segment, m)?)?;
    Ok(())
}
