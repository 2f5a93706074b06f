//! PyO3 bindings: conversion only, no logic. Each concept has its own file with a `register` fn.

use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

use crate::error::ErrorKind;
use crate::Error;

mod arrays;
mod attributes;
mod config;
mod controller;
mod estimate;
mod estimation;
mod kinematics;
mod mpc;
mod sim;
mod status;

pyo3::create_exception!(
    proprio_safe._core,
    ProprioSafeError,
    PyException,
    "Base class of every error raised by proprio_safe."
);

/// ConfigError, InputError (both also ValueError) and SolverError, made once at import.
static CLASSES: PyOnceLock<[Py<PyType>; 3]> = PyOnceLock::new();

const CLASS_DOCS: [(&str, &str, bool); 3] = [
    (
        "ConfigError",
        "A configuration value was unknown, of the wrong kind, out of range or inconsistent.",
        true,
    ),
    (
        "InputError",
        "A per-tick input (sensor reading, command, base state) was missing, mis-shaped or bad.",
        true,
    ),
    (
        "SolverError",
        "The QP solver failed to set up or to return a usable solution.",
        false,
    ),
];

fn make_classes(py: Python<'_>) -> PyResult<[Py<PyType>; 3]> {
    let base = py.get_type::<ProprioSafeError>();
    let value_error = py.get_type::<PyValueError>();
    let make = |(name, doc, is_value_error): (&str, &str, bool)| -> PyResult<Py<PyType>> {
        let bases = if is_value_error {
            PyTuple::new(py, [base.clone(), value_error.clone()])?
        } else {
            PyTuple::new(py, [base.clone()])?
        };
        let ns = PyDict::new(py);
        ns.set_item("__doc__", doc)?;
        ns.set_item("__module__", "proprio_safe._core")?;
        let t = py
            .get_type::<PyType>()
            .call1((name, bases, ns))?
            .cast_into::<PyType>()?;
        Ok(t.unbind())
    };
    Ok([
        make(CLASS_DOCS[0])?,
        make(CLASS_DOCS[1])?,
        make(CLASS_DOCS[2])?,
    ])
}

fn raise(kind: ErrorKind, message: String) -> PyErr {
    Python::attach(|py| {
        let i = match kind {
            ErrorKind::Config => 0,
            ErrorKind::Input => 1,
            ErrorKind::Solver => 2,
        };
        match CLASSES.get_or_try_init(py, || make_classes(py)) {
            Ok(classes) => PyErr::from_type(classes[i].bind(py).clone(), message),
            Err(e) => e,
        }
    })
}

/// A core error as the Python class of its kind (`Error::kind`), with the same message.
pub(crate) fn to_py_err(e: Error) -> PyErr {
    raise(e.kind(), e.to_string())
}

/// A core error met while converting or validating a configuration: always a `ConfigError`
/// (a NaN or an out-of-range number in a configuration is a configuration error).
pub(crate) fn config_err(e: Error) -> PyErr {
    match e.kind() {
        ErrorKind::Solver => to_py_err(e),
        _ => raise(ErrorKind::Config, e.to_string()),
    }
}

/// An input error that the core's enum has no variant for (e.g. a wrong Python type).
pub(crate) fn input_err(message: String) -> PyErr {
    raise(ErrorKind::Input, message)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let info = crate::build_info::BUILD_INFO;
    m.add("__version__", info.version)?;
    let build = PyDict::new(py);
    build.set_item("version", info.version)?;
    build.set_item("target", info.target)?;
    build.set_item("profile", info.profile)?;
    build.set_item("features", info.features)?;
    m.add("__build__", build)?;
    m.add("GRAVITY", crate::robot::GRAVITY)?;
    m.add("ProprioSafeError", py.get_type::<ProprioSafeError>())?;
    let classes = CLASSES.get_or_try_init(py, || make_classes(py))?;
    for ((name, _, _), class) in CLASS_DOCS.iter().zip(classes) {
        m.add(*name, class.bind(py))?;
    }
    config::register(m)?;
    controller::register(m)?;
    kinematics::register(m)?;
    mpc::register(m)?;
    estimation::register(m)?;
    sim::register(m)?;
    Ok(())
}
