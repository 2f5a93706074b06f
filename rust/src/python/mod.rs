//! PyO3 bindings: conversion only, no logic. Each concept has its own file with a `register` fn.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::Error;

mod controller;
mod estimation;
mod kinematics;
mod mpc;

/// Converts a core error into a Python `ValueError` carrying the same message.
pub(crate) fn to_py_err(e: Error) -> PyErr {
    PyValueError::new_err(e.to_string())
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let info = crate::build_info::BUILD_INFO;
    m.add("__version__", info.version)?;
    let build = pyo3::types::PyDict::new(m.py());
    build.set_item("version", info.version)?;
    build.set_item("target", info.target)?;
    build.set_item("profile", info.profile)?;
    build.set_item("features", info.features)?;
    m.add("__build__", build)?;
    controller::register(m)?;
    kinematics::register(m)?;
    mpc::register(m)?;
    estimation::register(m)?;
    Ok(())
}
