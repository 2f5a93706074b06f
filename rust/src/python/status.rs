//! The controller's status as a typed Python object: a copy of `ControllerStatus` taken once,
//! each attribute converted only when read; `to_dict()` for logs.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::attributes::{attributes, unknown_attribute};
use crate::controller::{ControllerStatus, MpcExecution};
use crate::mpc::{Fallback, MpcStatus};

fn mpc_status_name(s: &MpcStatus) -> String {
    match s {
        MpcStatus::NotSolved => "not_solved".into(),
        MpcStatus::Solved => "solved".into(),
        MpcStatus::AlmostSolved => "almost_solved".into(),
        MpcStatus::Failed { solver, .. } => format!("failed:{solver}"),
    }
}

fn fallback_name(f: Fallback) -> &'static str {
    match f {
        Fallback::LastGood => "last_good",
        Fallback::EqualLoad => "equal_load",
    }
}

/// Diagnostics of the last tick (see `_core.pyi`).
#[pyclass(name = "Status", module = "proprio_safe._core", frozen)]
pub struct PyStatus {
    pub(crate) s: ControllerStatus,
    pub(crate) execution: MpcExecution,
    pub(crate) latency_ticks: Option<u32>,
}

impl PyStatus {
    fn value<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let s = &self.s;
        let v3 = |v: &nalgebra::Vector3<f64>| v.as_slice().to_vec();
        let obj = match name {
            "state_source" => s.state_source.name().into_pyobject(py)?.into_any(),
            "tick" => s.tick.into_pyobject(py)?.into_any(),
            "base_position" => v3(&s.base_position).into_pyobject(py)?,
            "base_velocity" => v3(&s.base_velocity).into_pyobject(py)?,
            "rpy" => v3(&s.rpy).into_pyobject(py)?,
            "plane_normal" => v3(&s.plane.normal).into_pyobject(py)?,
            "plane_d" => s.plane.d.into_pyobject(py)?.into_any(),
            "contacts" => s.contacts.to_vec().into_pyobject(py)?,
            "scheduled_swing" => s.scheduled_swing.to_vec().into_pyobject(py)?,
            "forces" => {
                let f: Vec<Vec<f64>> = s.forces.iter().map(v3).collect();
                f.into_pyobject(py)?
            }
            "mpc_solves" => s.mpc_solves.into_pyobject(py)?.into_any(),
            "qp_relaxed_count" => s.qp_relaxed_count.into_pyobject(py)?.into_any(),
            "mpc_failures" => s.mpc_failures.into_pyobject(py)?.into_any(),
            "mpc_active_set_solves" => s.mpc_active_set_solves.into_pyobject(py)?.into_any(),
            "last_solve_time_s" => s.last_solve_time_s.into_pyobject(py)?.into_any(),
            "last_iterations" => s.last_iterations.into_pyobject(py)?.into_any(),
            "last_mpc_status" => mpc_status_name(&s.last_mpc_status)
                .into_pyobject(py)?
                .into_any(),
            "torque_saturations" => s.torque_saturations.into_pyobject(py)?.into_any(),
            "estimate_position" => v3(&s.estimate_position).into_pyobject(py)?,
            "estimate_velocity" => v3(&s.estimate_velocity).into_pyobject(py)?,
            "estimate_plane_normal" => v3(&s.estimate_plane.normal).into_pyobject(py)?,
            "estimate_plane_d" => s.estimate_plane.d.into_pyobject(py)?.into_any(),
            "contact_prob" => s.contact_prob.to_vec().into_pyobject(py)?,
            "contact_estimate" => s.contact_estimate.to_vec().into_pyobject(py)?,
            "plane_cells" => s.plane_cells.into_pyobject(py)?.into_any(),
            "stale_imu_samples" => s.stale_imu_samples.into_pyobject(py)?.into_any(),
            "plane_misfit_ticks" => s.plane_misfit_ticks.into_pyobject(py)?.into_any(),
            "hazard_solves" => s.hazard_solves.into_pyobject(py)?.into_any(),
            "trunk_below_plane_ticks" => s.trunk_below_plane_ticks.into_pyobject(py)?.into_any(),
            "foothold_fallbacks" => s.foothold_fallbacks.into_pyobject(py)?.into_any(),
            "ground_misses" => s.ground_misses.into_pyobject(py)?.into_any(),
            "ground_probes" => s.ground_probes.into_pyobject(py)?.into_any(),
            "steps_down_found" => s.steps_down_found.into_pyobject(py)?.into_any(),
            "footholds_off_drops" => s.footholds_off_drops.into_pyobject(py)?.into_any(),
            "swing_raises" => s.swing_raises.into_pyobject(py)?.into_any(),
            "swing_clearance_fallbacks" => {
                s.swing_clearance_fallbacks.into_pyobject(py)?.into_any()
            }
            "step_touchdowns" => s.step_touchdowns.into_pyobject(py)?.into_any(),
            "swing_casts" => s.swing_casts.into_pyobject(py)?.into_any(),
            "hazard" => match s.hazard {
                None => py.None().into_bound(py),
                Some(h) => {
                    let d = PyDict::new(py);
                    d.set_item("s", h.s.as_slice().to_vec())?;
                    d.set_item("s_prime", h.s_prime.as_slice().to_vec())?;
                    d.set_item("distance", h.distance)?;
                    d.into_any()
                }
            },
            "disturbance_linear" => v3(&s.disturbance_linear).into_pyobject(py)?,
            "disturbance_angular" => v3(&s.disturbance_angular).into_pyobject(py)?,
            "mpc_x0" => s.mpc_x0.as_slice().to_vec().into_pyobject(py)?,
            "mpc_x_ref0" => s.mpc_x_ref0.as_slice().to_vec().into_pyobject(py)?,
            "mpc_x_pred0" => s.mpc_x_pred0.as_slice().to_vec().into_pyobject(py)?,
            "mpc_execution" => self.execution.name().into_pyobject(py)?.into_any(),
            "mpc_latency_ticks" => self.latency_ticks.into_pyobject(py)?.into_any(),
            "mpc_problems" => s.mpc_problems.into_pyobject(py)?.into_any(),
            "mpc_dropped_problems" => s.mpc_dropped_problems.into_pyobject(py)?.into_any(),
            "mpc_stale_count" => s.mpc_stale_count.into_pyobject(py)?.into_any(),
            "mpc_fallback_count" => s.mpc_fallback_count.into_pyobject(py)?.into_any(),
            "mpc_applied_step" => s.mpc_applied_step.into_pyobject(py)?.into_any(),
            "mpc_fallback" => s
                .mpc_fallback
                .map(fallback_name)
                .into_pyobject(py)?
                .into_any(),
            "mpc_solution_age_s" => s.mpc_solution_age_s.into_pyobject(py)?.into_any(),
            "mpc_wait_time_s" => s.mpc_wait_time_s.into_pyobject(py)?.into_any(),
            "repeated_states" => s.repeated_states.into_pyobject(py)?.into_any(),
            "force_calibrations" => s.force_calibrations.into_pyobject(py)?.into_any(),
            "force_offsets" => s.force_offsets.to_vec().into_pyobject(py)?,
            "force_gains" => s.force_gains.to_vec().into_pyobject(py)?,
            other => return Err(unknown_attribute(other)),
        };
        Ok(obj)
    }

    fn summary(&self) -> String {
        format!(
            "Status(tick={}, state_source={:?}, mpc_solves={})",
            self.s.tick,
            self.s.state_source.name(),
            self.s.mpc_solves
        )
    }
}

attributes!(
    PyStatus;
    state_source,
    tick,
    base_position,
    base_velocity,
    rpy,
    plane_normal,
    plane_d,
    contacts,
    scheduled_swing,
    forces,
    mpc_solves,
    qp_relaxed_count,
    mpc_failures,
    mpc_active_set_solves,
    last_solve_time_s,
    last_iterations,
    last_mpc_status,
    torque_saturations,
    estimate_position,
    estimate_velocity,
    estimate_plane_normal,
    estimate_plane_d,
    contact_prob,
    contact_estimate,
    plane_cells,
    stale_imu_samples,
    plane_misfit_ticks,
    hazard_solves,
    trunk_below_plane_ticks,
    foothold_fallbacks,
    ground_misses,
    ground_probes,
    steps_down_found,
    footholds_off_drops,
    swing_raises,
    swing_clearance_fallbacks,
    step_touchdowns,
    swing_casts,
    hazard,
    disturbance_linear,
    disturbance_angular,
    mpc_x0,
    mpc_x_ref0,
    mpc_x_pred0,
    mpc_execution,
    mpc_latency_ticks,
    mpc_problems,
    mpc_dropped_problems,
    mpc_stale_count,
    mpc_fallback_count,
    mpc_applied_step,
    mpc_fallback,
    mpc_solution_age_s,
    mpc_wait_time_s,
    repeated_states,
    force_calibrations,
    force_offsets,
    force_gains,
);
