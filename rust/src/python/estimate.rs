//! The estimator's output as a typed Python object: a copy of `EstimatorOutput` taken once per
//! tick, each attribute converted only when read; `to_dict()` for logs. Returned by
//! `Estimator.step` / `Estimator.output` and `Proprioception.step`.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;

use super::attributes::{attributes, unknown_attribute};
use crate::estimator::EstimatorOutput;

/// One tick's estimate (see `_core.pyi`).
#[pyclass(name = "Estimate", module = "proprio_safe._core", frozen)]
pub struct PyEstimate {
    pub(crate) o: EstimatorOutput,
}

impl PyEstimate {
    fn value<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let o = &self.o;
        let feet = || -> Vec<f64> {
            o.foot_pos_world
                .iter()
                .flat_map(|v| v.iter().copied())
                .collect()
        };
        let obj = match name {
            "position" => PyArray1::from_slice(py, o.position.as_slice()).into_any(),
            "velocity" => PyArray1::from_slice(py, o.velocity.as_slice()).into_any(),
            "rotation" => {
                let r: Vec<f64> = (0..9).map(|k| o.rotation[(k / 3, k % 3)]).collect();
                PyArray1::from_vec(py, r).reshape([3, 3])?.into_any()
            }
            "omega_world" => PyArray1::from_slice(py, o.omega_world.as_slice()).into_any(),
            "foot_pos_world" => PyArray1::from_vec(py, feet()).reshape([4, 3])?.into_any(),
            "contact_prob" => PyArray1::from_slice(py, &o.contact_prob).into_any(),
            "contact" => PyArray1::from_slice(py, &o.contact).into_any(),
            "plane_normal" => PyArray1::from_slice(py, o.plane.normal.as_slice()).into_any(),
            "plane_d" => o.plane.d.into_pyobject(py)?.into_any(),
            "plane_cells" => o.plane_cells.into_pyobject(py)?.into_any(),
            "plane_from_map" => pyo3::types::PyBool::new(py, o.plane_from_map)
                .to_owned()
                .into_any(),
            "rejected_inputs" => o.rejected_inputs.into_pyobject(py)?.into_any(),
            "stale_imu_samples" => o.stale_imu_samples.into_pyobject(py)?.into_any(),
            "plane_misfit_ticks" => o.plane_misfit_ticks.into_pyobject(py)?.into_any(),
            "sole_sink" => o.sole_sink.into_pyobject(py)?.into_any(),
            other => return Err(unknown_attribute(other)),
        };
        Ok(obj)
    }

    fn summary(&self) -> String {
        let p = &self.o.position;
        format!(
            "Estimate(position=[{:.4}, {:.4}, {:.4}], contact={:?})",
            p.x, p.y, p.z, self.o.contact
        )
    }
}

attributes!(
    PyEstimate;
    position,
    velocity,
    rotation,
    omega_world,
    foot_pos_world,
    contact_prob,
    contact,
    plane_normal,
    plane_d,
    plane_cells,
    plane_from_map,
    rejected_inputs,
    stale_imu_samples,
    plane_misfit_ticks,
    sole_sink,
);
