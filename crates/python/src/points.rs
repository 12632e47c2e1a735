//! Points in and out: one point as any sequence of three numbers, many as an `(N, 3)` array
//! (anything numpy can make one of), answered as numpy arrays.

use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};

/// One point, or a batch.
pub(crate) enum Points {
    One([f64; 3]),
    Many(Vec<[f64; 3]>),
}

/// `value` as one point (three numbers) or a batch (`(N, 3)`), named `what` in errors.
pub(crate) fn points(value: &Bound<'_, PyAny>, what: &str) -> PyResult<Points> {
    // A list or tuple of three numbers straight in: numpy's conversion costs a microsecond.
    if (value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>())
        && let Ok(p) = value.extract::<[f64; 3]>()
    {
        return if p.iter().all(|v| v.is_finite()) {
            Ok(Points::One(p))
        } else {
            Err(PyValueError::new_err(format!(
                "{what}: values must be finite numbers"
            )))
        };
    }
    let array: PyArrayLikeDyn<'_, f64, AllowTypeChange> = value.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "{what}: expected three numbers or an (N, 3) array of numbers"
        ))
    })?;
    let view = array.as_array();
    match view.shape() {
        [3] => {
            let p = [view[[0]], view[[1]], view[[2]]];
            if p.iter().all(|v| v.is_finite()) {
                Ok(Points::One(p))
            } else {
                Err(PyValueError::new_err(format!(
                    "{what}: values must be finite numbers"
                )))
            }
        }
        [_, 3] => Ok(Points::Many(
            view.outer_iter().map(|r| [r[0], r[1], r[2]]).collect(),
        )),
        shape => Err(PyValueError::new_err(format!(
            "{what}: expected three numbers or an (N, 3) array, got shape {shape:?}"
        ))),
    }
}

/// Three numbers as a numpy array.
pub(crate) fn one<'py>(py: Python<'py>, p: [f64; 3]) -> Bound<'py, PyArray1<f64>> {
    p.to_vec().into_pyarray(py)
}

/// Rows of three as an `(N, 3)` numpy array.
pub(crate) fn rows<'py>(py: Python<'py>, rows: &[[f64; 3]]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    Array2::from_shape_vec((rows.len(), 3), flat)
        .expect("three values a row")
        .into_pyarray(py)
}

/// A row of NaN: the answer for a point with none.
pub(crate) const NAN_ROW: [f64; 3] = [f64::NAN; 3];
