//! Temporary binding of the region split (`curvhist_core::refine::split`) for the split bench
//! (`bench/split_synthetic.py`); the refinement's own binding replaces it.

use crate::core_mesh::CoreMesh;
use crate::{to_py_error, without_gil};
use curvhist_core::normals;
use curvhist_core::refine::split::{split_region, SplitContext};
use curvhist_core::Error;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use rayon::prelude::*;

/// Split the regions `regions` of `labels` (one label per face); returns the new labels (the
/// parts of a split region get fresh labels above the largest one, the first part keeps the
/// region's) and, per region, the number of parts (0: not split, free-form or too small).
/// New labels and the part count of each region.
type SplitOutput<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<i64>>);

#[pyfunction]
pub(crate) fn split_regions<'py>(
    py: Python<'py>,
    mesh: PyRef<'py, CoreMesh>,
    labels: PyReadonlyArray1<'py, i64>,
    regions: PyReadonlyArray1<'py, i64>,
    noise_sigma: f64,
) -> PyResult<SplitOutput<'py>> {
    let core = &*mesh;
    let mut labels = labels.as_slice()?.to_vec();
    let regions = regions.as_slice()?.to_vec();
    if labels.len() != core.mesh.face_count() {
        return Err(to_py_error(Error::InvalidParameter(format!(
            "labels has {} entries for {} faces",
            labels.len(),
            core.mesh.face_count()
        ))));
    }
    let topology = core.topology(py)?;
    let parts: Vec<Vec<Vec<u32>>> = without_gil(py, || {
        let face_normals = normals::face_normals(&core.mesh);
        let ctx = SplitContext {
            mesh: &core.mesh,
            topology,
            face_normals: &face_normals,
            noise_sigma,
            mean_edge: topology.mean_edge_length,
        };
        regions
            .par_iter()
            .map(|&r| {
                let faces: Vec<u32> =
                    (0..labels.len() as u32).filter(|&f| labels[f as usize] == r).collect();
                split_region(&ctx, &faces)
            })
            .collect()
    });
    let mut next = labels.iter().copied().max().unwrap_or(-1) + 1;
    let mut counts = Vec::with_capacity(regions.len());
    for region_parts in &parts {
        counts.push(region_parts.len() as i64);
        for part in region_parts.iter().skip(1) {
            part.iter().for_each(|&f| labels[f as usize] = next);
            next += 1;
        }
    }
    Ok((PyArray1::from_vec(py, labels), PyArray1::from_vec(py, counts)))
}
