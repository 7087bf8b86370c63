//! numpy in and out: every array argument is checked for its shape (and converted from a list
//! or a float array of another dtype only through numpy's own `asarray`), every result is a new
//! float64 array. A wrong shape raises `ShapeError` naming the argument and both shapes.

use crate::errors::ShapeError;
use nalgebra::{DMatrix, SMatrix, SVector};
use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// `obj` as a float64 array of any shape: a float64 numpy array as is, anything else through
/// `numpy.asarray(obj, dtype=float64)` (lists, tuples, other dtypes).
fn as_f64_array<'py>(name: &str, obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        return Ok(a.clone());
    }
    let py = obj.py();
    let np = py.import("numpy")?;
    let converted = np
        .call_method1("asarray", (obj, np.getattr("float64")?))
        .map_err(|e| ShapeError::new_err(format!("{name}: not an array of numbers ({e})")))?;
    converted
        .cast_into::<PyArrayDyn<f64>>()
        .map_err(|_| ShapeError::new_err(format!("{name}: not an array of numbers")))
}

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        s => format!(
            "({})",
            s.iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A vector argument of exactly `n` entries (shape `(n,)`).
pub fn vector_dyn(name: &str, obj: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<f64>> {
    let a = as_f64_array(name, obj)?;
    let shape = a.shape().to_vec();
    if shape != [n] {
        return Err(ShapeError::new_err(format!(
            "{name}: expected shape ({n},), got {}",
            shape_text(&shape)
        )));
    }
    let ro = a.readonly();
    Ok(match ro.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => ro.as_array().iter().copied().collect(),
    })
}

/// A vector argument of exactly `N` entries.
pub fn vector<const N: usize>(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<SVector<f64, N>> {
    Ok(SVector::from_column_slice(&vector_dyn(name, obj, N)?))
}

/// A 1-D float64 array of `v`.
pub fn out_vector<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// `v` written into `out` (a float64 array of shape `(n,)`, C-contiguous): the allocation-free
/// path of a control loop.
pub fn write_into(name: &str, out: &Bound<'_, PyAny>, v: &[f64]) -> PyResult<()> {
    let a = out.cast::<PyArray1<f64>>().map_err(|_| {
        ShapeError::new_err(format!(
            "{name}: must be a float64 numpy array of shape ({},)",
            v.len()
        ))
    })?;
    let mut rw = a
        .try_readwrite()
        .map_err(|e| ShapeError::new_err(format!("{name}: {e}")))?;
    let s = rw
        .as_slice_mut()
        .map_err(|_| ShapeError::new_err(format!("{name}: must be C-contiguous")))?;
    if s.len() != v.len() {
        return Err(ShapeError::new_err(format!(
            "{name}: expected shape ({},), got ({},)",
            v.len(),
            s.len()
        )));
    }
    s.copy_from_slice(v);
    Ok(())
}

/// A 2-D float64 array (row-major, as numpy prints it) of a column-major nalgebra matrix.
pub fn out_matrix<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &SMatrix<f64, R, C>,
) -> Bound<'py, PyArray2<f64>> {
    out_rows(py, R, C, |i, j| m[(i, j)])
}

pub fn out_dmatrix<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    out_rows(py, m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

/// A `rows x cols` float64 array of `at(i, j)`.
pub fn out_rows<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    at: impl Fn(usize, usize) -> f64,
) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = (0..rows)
        .flat_map(|i| (0..cols).map(move |j| (i, j)))
        .map(|(i, j)| at(i, j))
        .collect();
    PyArray1::from_vec(py, flat)
        .reshape([rows, cols])
        .expect("a flat array of rows * cols entries reshapes to (rows, cols)")
}
