//! Points in and out: one point as any sequence of three numbers, many as an `(N, 3)` array
//! (anything numpy can make one of, in any memory layout), answered as numpy arrays; and the
//! batches run over them.
//!
//! The rule every batch keeps (`fk`, `ik`, `jacobian`): bad input — a number that is not
//! finite, a wrong shape — raises `ValueError`, for one point and for a batch alike; an input
//! that has no answer (a target out of reach, angles outside the limits) raises its exception
//! for one point, and is a row of NaN in a batch. A batch larger than the memory free raises
//! `MemoryError`; one under way answers Ctrl-C within a few milliseconds of its chunk.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn};
use pyo3::exceptions::{PyMemoryError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};
use rayon::prelude::*;

/// One point, or a batch.
pub(crate) enum Points {
    One([f64; 3]),
    Many(Vec<[f64; 3]>),
}

fn not_finite(what: &str, row: Option<usize>) -> PyErr {
    PyValueError::new_err(match row {
        Some(k) => format!("{what}: values must be finite numbers (row {k} is not)"),
        None => format!("{what}: values must be finite numbers"),
    })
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
            Err(not_finite(what, None))
        };
    }
    let array: PyArrayLikeDyn<'_, f64, AllowTypeChange> = value.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "{what}: expected three numbers or an (N, 3) array of numbers"
        ))
    })?;
    // A view: any strides (Fortran order, reversed, a broadcast) read in logical order.
    let view = array.as_array();
    match view.shape() {
        [3] => {
            let p = [view[[0]], view[[1]], view[[2]]];
            if p.iter().all(|v| v.is_finite()) {
                Ok(Points::One(p))
            } else {
                Err(not_finite(what, None))
            }
        }
        [n, 3] => {
            // The input rows and the answer's, at least, must fit in memory.
            let mut rows = reserve::<[f64; 3]>(*n, 2)?;
            for (k, r) in view.outer_iter().enumerate() {
                let p = [r[0], r[1], r[2]];
                if !p.iter().all(|v| v.is_finite()) {
                    return Err(not_finite(what, Some(k)));
                }
                rows.push(p);
            }
            Ok(Points::Many(rows))
        }
        shape => Err(PyValueError::new_err(format!(
            "{what}: expected three numbers or an (N, 3) array, got shape {shape:?}"
        ))),
    }
}

/// The memory the system has free for a new allocation (bytes), when it says.
fn available_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// An empty vector with room for `n` items, refused with `MemoryError` (never an abort of the
/// interpreter) when `n` of them, `copies` times over, would not fit in the memory free.
pub(crate) fn reserve<T>(n: usize, copies: usize) -> PyResult<Vec<T>> {
    let too_large = || {
        PyMemoryError::new_err(format!(
            "a batch of {n} is too large for the memory free: give it in smaller batches"
        ))
    };
    let bytes = (n as u128) * (std::mem::size_of::<T>() as u128) * (copies.max(1) as u128);
    if available_memory().is_some_and(|free| bytes > u128::from(free)) {
        return Err(too_large());
    }
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| too_large())?;
    Ok(v)
}

/// Items a chunk of a batch holds: between two chunks a Ctrl-C is heard.
const CHUNK: usize = 4096;

/// `f` of every item, in parallel and without the GIL, in chunks; this thread meanwhile
/// watches for Ctrl-C (`KeyboardInterrupt` raised once the chunk under way ends).
pub(crate) fn batch<T: Sync, U: Send>(
    py: Python<'_>,
    items: &[T],
    f: impl Fn(&T) -> U + Sync,
) -> PyResult<Vec<U>> {
    let mut out = reserve::<U>(items.len(), 1)?;
    let cancel = AtomicBool::new(false);
    let (f, cancel_ref) = (&f, &cancel);
    std::thread::scope(|s| {
        let worker = s.spawn(move || {
            for chunk in items.chunks(CHUNK) {
                if cancel_ref.load(Ordering::SeqCst) {
                    break;
                }
                out.par_extend(chunk.par_iter().map(f));
            }
            out
        });
        loop {
            if worker.is_finished() {
                return worker
                    .join()
                    .map_err(|_| pyo3::exceptions::PyRuntimeError::new_err("a batch's worker panicked"));
            }
            if let Err(interrupt) = py.check_signals() {
                cancel.store(true, Ordering::SeqCst);
                let _ = worker.join();
                return Err(interrupt);
            }
            py.detach(|| std::thread::sleep(Duration::from_millis(2)));
        }
    })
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
