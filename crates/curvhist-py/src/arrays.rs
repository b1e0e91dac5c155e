//! numpy arrays to slices and back, without copies where the layout allows; a wrong shape or
//! layout is a core [`Error`], raised through the one conversion like any other.

use curvhist_core::{Error, Vec3};
use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

/// View an (n, 3) C-contiguous array as rows without copying.
pub(crate) fn rows3<'a, T: numpy::Element + bytemuck::Pod>(
    array: &'a PyReadonlyArray2<'_, T>,
    what: &'static str,
) -> Result<&'a [[T; 3]], Error> {
    let shape = array.shape();
    if shape[1] != 3 {
        return Err(Error::ArrayShape { what, expected: "(n, 3)", found: shape.to_vec() });
    }
    let flat = array.as_slice().map_err(|_| Error::NotContiguous { what })?;
    Ok(bytemuck::cast_slice(flat))
}

/// View a contiguous 1-D array as a slice.
pub(crate) fn slice<'a, T: numpy::Element>(
    array: &'a PyReadonlyArray1<'_, T>,
    what: &'static str,
) -> Result<&'a [T], Error> {
    array.as_slice().map_err(|_| Error::NotContiguous { what })
}

/// Rows as an (n, 3) float64 array.
pub(crate) fn array_n3<'py>(
    py: Python<'py>,
    rows: Vec<Vec3>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = rows.len();
    PyArray1::from_vec(py, rows.into_flattened()).reshape([n, 3])
}

/// Triangles as an (n, 3) int64 array (numpy's index type).
pub(crate) fn faces_array<'py>(
    py: Python<'py>,
    faces: &[[u32; 3]],
) -> PyResult<Bound<'py, PyArray2<i64>>> {
    let flat: Vec<i64> = faces.iter().flat_map(|f| f.map(i64::from)).collect();
    PyArray1::from_vec(py, flat).reshape([faces.len(), 3])
}
