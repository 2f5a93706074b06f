//! The one set of array conversions of the bindings: numpy (or any sequence) in, fixed-size
//! values out, an `InputError` naming the field on a wrong shape.

use nalgebra::Vector3;
use numpy::{AllowTypeChange, PyArray1, PyArrayLike1, PyArrayLike2, PyArrayMethods};
use pyo3::prelude::*;

use super::input_err;

/// A 1-D float array argument (ints and lists converted).
pub(crate) type Array1<'py> = PyArrayLike1<'py, f64, AllowTypeChange>;
/// A 2-D float array argument.
pub(crate) type Array2<'py> = PyArrayLike2<'py, f64, AllowTypeChange>;

/// Copies a 1-D array of exactly N values, naming `field` on a wrong length.
pub(crate) fn fixed<const N: usize>(field: &str, a: &Array1<'_>) -> PyResult<[f64; N]> {
    let v = a.as_array();
    if v.len() != N {
        return Err(input_err(format!(
            "{field}: got {} values, expected {N}",
            v.len()
        )));
    }
    Ok(std::array::from_fn(|i| v[i]))
}

/// Copies an aligned, contiguous float64 (N,) numpy array, the per-tick case, without
/// rust-numpy's borrow tracking (a process-wide hash map updated on every borrow and release);
/// `None` for anything else (another type, dtype or length, a strided or unaligned view).
pub(crate) fn copy_f64<const N: usize>(obj: &Bound<'_, PyAny>) -> Option<[f64; N]> {
    let arr = obj.cast::<PyArray1<f64>>().ok()?;
    // SAFETY: the values are copied at once with the GIL held, and no code of this crate keeps
    // a Rust view of an array a caller passes in beyond the call that received it, so no
    // mutable Rust view of this array exists during the copy.
    let s = unsafe { arr.as_slice() }.ok()?;
    <[f64; N]>::try_from(s).ok()
}

/// Runs `f` on the values of `obj`: in place for an aligned, contiguous float64 1-D numpy array
/// (no copy, no borrow tracking), else on the general conversion (ints, lists, other dtypes).
pub(crate) fn with_f64<R>(
    obj: &Bound<'_, PyAny>,
    f: impl FnOnce(&[f64]) -> PyResult<R>,
) -> PyResult<R> {
    if let Ok(arr) = obj.cast::<PyArray1<f64>>() {
        // SAFETY: as in `copy_f64`; `f` only reads the values, with the GIL held, and runs no
        // Python code that could write the array meanwhile.
        if let Ok(s) = unsafe { arr.as_slice() } {
            return f(s);
        }
    }
    let a: Array1<'_> = obj.extract()?;
    let v = a.as_array();
    match v.as_slice() {
        Some(s) => f(s),
        None => f(&v.to_vec()),
    }
}

/// [`fixed`] of any object: the fast copy of a float64 array, else the general conversion
/// (ints, lists, other dtypes), naming `field` on a wrong length.
pub(crate) fn fixed_any<const N: usize>(field: &str, obj: &Bound<'_, PyAny>) -> PyResult<[f64; N]> {
    match copy_f64::<N>(obj) {
        Some(v) => Ok(v),
        None => fixed::<N>(field, &obj.extract::<Array1<'_>>()?),
    }
}

/// A (4, 3) array as one vector per leg (FR, FL, RR, RL).
pub(crate) fn feet4(field: &str, a: &Array2<'_>) -> PyResult<[Vector3<f64>; 4]> {
    let v = a.as_array();
    if v.shape() != [4, 3] {
        return Err(input_err(format!(
            "{field}: shape {:?}, expected (4, 3) (legs FR, FL, RR, RL x xyz)",
            v.shape()
        )));
    }
    Ok(std::array::from_fn(|i| {
        Vector3::new(v[[i, 0]], v[[i, 1]], v[[i, 2]])
    }))
}

/// Four flags, one per leg.
pub(crate) fn bools4(field: &str, v: &[bool]) -> PyResult<[bool; 4]> {
    <[bool; 4]>::try_from(v)
        .map_err(|_| input_err(format!("{field}: got {} values, expected 4", v.len())))
}

/// The error of an array of the wrong shape.
pub(crate) fn shape_error(field: &str, got: &[usize], expected: &str) -> PyErr {
    input_err(format!("{field}: got shape {got:?}, expected {expected}"))
}
