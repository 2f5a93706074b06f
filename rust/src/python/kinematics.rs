//! Python bindings of the Go1 leg kinematics and mass properties (conversion only).

use nalgebra::{Matrix3, Vector3};
use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLike1};
use pyo3::prelude::*;

use crate::error::{check_all_finite, check_len, Error};
use crate::python::to_py_err;
use crate::robot::{self, Leg, NUM_LEGS};

type ArrayIn<'py> = PyArrayLike1<'py, f64, AllowTypeChange>;
/// (mass, com(3), inertia(3, 3)) as returned to Python.
type MassProperties<'py> = (f64, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>);

fn leg_from(index: i64) -> PyResult<Leg> {
    let bad = || {
        to_py_err(Error::OutOfRange {
            field: "leg",
            value: index as f64,
            min: 0.0,
            max: (NUM_LEGS - 1) as f64,
        })
    };
    let i = usize::try_from(index).map_err(|_| bad())?;
    Leg::from_index(i).map_err(to_py_err)
}

/// Copies a 1-D input of `n` finite values into `out`.
fn read_finite(field: &'static str, a: &ArrayIn<'_>, out: &mut [f64]) -> PyResult<()> {
    let view = a.as_array();
    check_len(field, view.len(), out.len()).map_err(to_py_err)?;
    for (o, v) in out.iter_mut().zip(view.iter()) {
        *o = *v;
    }
    check_all_finite(field, out).map_err(to_py_err)
}

fn vec3(field: &'static str, a: &ArrayIn<'_>) -> PyResult<Vector3<f64>> {
    let mut v = [0.0; 3];
    read_finite(field, a, &mut v)?;
    Ok(Vector3::from(v))
}

fn matrix_out<'py>(py: Python<'py>, m: &Matrix3<f64>) -> Bound<'py, PyArray2<f64>> {
    PyArray2::from_owned_array(py, Array2::from_shape_fn((3, 3), |(r, c)| m[(r, c)]))
}

/// Foot centre of `leg` (0..3 = FR, FL, RR, RL) in the trunk frame for joint angles `q`.
#[pyfunction]
fn foot_position<'py>(
    py: Python<'py>,
    leg: i64,
    q: ArrayIn<'py>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let p = robot::foot_position(leg_from(leg)?, &vec3("q", &q)?);
    Ok(PyArray1::from_slice(py, p.as_slice()))
}

/// Foot Jacobian d(foot position)/dq of `leg` at `q`, trunk frame.
#[pyfunction]
fn foot_jacobian<'py>(
    py: Python<'py>,
    leg: i64,
    q: ArrayIn<'py>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let j = robot::foot_jacobian(leg_from(leg)?, &vec3("q", &q)?);
    Ok(matrix_out(py, &j))
}

/// Analytic inverse kinematics of `leg` for the foot centre `p` (trunk frame).
#[pyfunction]
fn inverse_kinematics<'py>(
    py: Python<'py>,
    leg: i64,
    p: ArrayIn<'py>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = robot::inverse_kinematics(leg_from(leg)?, &vec3("p", &p)?).map_err(to_py_err)?;
    Ok(PyArray1::from_slice(py, q.as_slice()))
}

/// Whole-robot mass, CoM (trunk frame) and inertia about the CoM for the 12 joint angles `q`.
#[pyfunction]
fn composite_inertia<'py>(py: Python<'py>, q: ArrayIn<'py>) -> PyResult<MassProperties<'py>> {
    let mut flat = [0.0; robot::NUM_JOINTS];
    read_finite("q", &q, &mut flat)?;
    let per_leg: [Vector3<f64>; NUM_LEGS] =
        std::array::from_fn(|i| Vector3::new(flat[3 * i], flat[3 * i + 1], flat[3 * i + 2]));
    let c = robot::composite_inertia(&per_leg);
    Ok((
        c.mass,
        PyArray1::from_slice(py, c.com.as_slice()),
        matrix_out(py, &c.inertia),
    ))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(foot_position, m)?)?;
    m.add_function(wrap_pyfunction!(foot_jacobian, m)?)?;
    m.add_function(wrap_pyfunction!(inverse_kinematics, m)?)?;
    m.add_function(wrap_pyfunction!(composite_inertia, m)?)?;
    Ok(())
}
