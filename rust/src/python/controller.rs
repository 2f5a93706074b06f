//! Python binding of the controller: config dict -> Rust config, arrays in, arrays out.

use nalgebra::Vector3;
use numpy::{AllowTypeChange, PyArray1, PyArrayLike1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyAny, PyDict};

use super::to_py_err;
use crate::contact::ContactSource;
use crate::controller::legs::leg_kinematics;
use crate::controller::proprioception::Proprioception;
use crate::controller::{
    Controller, ControllerConfig, MpcExecution, SensorInput, StateSource, SuppliedBaseState,
    UserCommand,
};
use crate::estimator::EstimatorMode;
use crate::gait::{GaitKind, GaitParams};
use crate::mpc::{Fallback, MpcStatus};
use crate::robot::NUM_LEGS;
use crate::terrain::MapMethod;
use crate::Plane;

type Array1<'py> = PyArrayLike1<'py, f64, AllowTypeChange>;

/// Copies a 1-D array of exactly N values, naming `field` on a wrong length.
fn fixed<const N: usize>(field: &str, a: &Array1<'_>) -> PyResult<[f64; N]> {
    let view = a.as_array();
    if view.len() != N {
        return Err(PyValueError::new_err(format!(
            "{field}: got {} values, expected {N}",
            view.len()
        )));
    }
    let mut out = [0.0; N];
    for (o, v) in out.iter_mut().zip(view.iter()) {
        *o = *v;
    }
    Ok(out)
}

/// Reads `section.key` from the nested config dict; absent keys keep `default`.
fn get<'py, T>(
    cfg: &Bound<'py, PyDict>,
    section: Option<&str>,
    key: &str,
    default: T,
) -> PyResult<T>
where
    T: for<'a> FromPyObject<'a, 'py>,
    for<'a> <T as FromPyObject<'a, 'py>>::Error: Into<PyErr>,
{
    let table = match section {
        None => cfg.clone(),
        Some(s) => match cfg.get_item(s)? {
            None => return Ok(default),
            Some(t) => t
                .cast_into::<PyDict>()
                .map_err(|_| PyValueError::new_err(format!("{s}: expected a dict")))?,
        },
    };
    match table.get_item(key)? {
        None => Ok(default),
        Some(v) if v.is_none() => Ok(default),
        Some(v) => v.extract::<T>().map_err(|e| {
            let path = section.map_or(key.to_string(), |s| format!("{s}.{key}"));
            let e: PyErr = e.into();
            PyValueError::new_err(format!("{path}: {e}"))
        }),
    }
}

pub(crate) fn gait_from_name(name: &str) -> PyResult<GaitKind> {
    match name {
        "stand" => Ok(GaitKind::Stand),
        "trot" => Ok(GaitKind::Trot),
        "walk" => Ok(GaitKind::Walk),
        "pace" => Ok(GaitKind::Pace),
        "bound" => Ok(GaitKind::Bound),
        other => Err(PyValueError::new_err(format!(
            "command.gait: {other:?} is not one of stand, trot, walk, pace, bound"
        ))),
    }
}

fn config_from_dict(d: &Bound<'_, PyDict>) -> PyResult<ControllerConfig> {
    let state_source = match get(d, None, "state_source", "estimate".to_string())?.as_str() {
        "estimate" => StateSource::Estimate,
        "truth" => StateSource::Truth,
        other => {
            return Err(PyValueError::new_err(format!(
                "state_source: {other:?} is not one of 'estimate', 'truth'"
            )))
        }
    };
    let mut cfg = ControllerConfig {
        state_source,
        ..ControllerConfig::default()
    };
    cfg.mpc.mass = get(d, None, "mass", cfg.mpc.mass)?;
    let m = Some("mpc");
    cfg.mpc.horizon = get(d, m, "horizon", cfg.mpc.horizon)?;
    cfg.mpc.dt = get(d, m, "dt", cfg.mpc.dt)?;
    let qw: Vec<f64> = get(d, m, "q_weights", cfg.mpc.q_weights.to_vec())?;
    cfg.mpc.q_weights = qw.as_slice().try_into().map_err(|_| {
        PyValueError::new_err(format!(
            "mpc.q_weights: got {} values, expected 12",
            qw.len()
        ))
    })?;
    cfg.mpc.r_weight = get(d, m, "r_weight", cfg.mpc.r_weight)?;
    cfg.mpc.mu = get(d, m, "mu", cfg.mpc.mu)?;
    cfg.mpc.f_min = get(d, m, "f_min", cfg.mpc.f_min)?;
    cfg.mpc.f_max = get(d, m, "f_max", cfg.mpc.f_max)?;
    cfg.mpc.slack_linear = get(d, m, "slack_linear", cfg.mpc.slack_linear)?;
    cfg.mpc.slack_quadratic = get(d, m, "slack_quadratic", cfg.mpc.slack_quadratic)?;
    cfg.mpc.tol = get(d, m, "tol", cfg.mpc.tol)?;
    cfg.mpc.max_iter = get(d, m, "max_iter", cfg.mpc.max_iter)?;
    cfg.solve_every_ticks = get(d, m, "solve_every_ticks", cfg.solve_every_ticks)?;
    cfg.mpc_execution = match get(d, m, "execution", "sync".to_string())?.as_str() {
        "sync" => MpcExecution::Sync,
        "async" => MpcExecution::Async,
        other => {
            return Err(PyValueError::new_err(format!(
                "mpc.execution: {other:?} is not one of 'sync', 'async'"
            )))
        }
    };
    cfg.mpc_latency_ticks = get(d, m, "latency_ticks", cfg.mpc_latency_ticks)?;
    let s = Some("safety");
    let cbf = &mut cfg.mpc.cbf;
    cbf.global_enabled = get(d, s, "global_cbf", cbf.global_enabled)?;
    cbf.local_enabled = get(d, s, "local_cbf", cbf.local_enabled)?;
    cbf.gamma = get(d, s, "gamma", cbf.gamma)?;
    cbf.alpha_global = get(d, s, "alpha_global", cbf.alpha_global)?;
    cbf.alpha_local = get(d, s, "alpha_local", cbf.alpha_local)?;
    cbf.delta_pitch = get(d, s, "delta_pitch", cbf.delta_pitch)?;
    cbf.delta_roll = get(d, s, "delta_roll", cbf.delta_roll)?;
    let g = Some("gait");
    let with = |p: GaitParams, period: f64, duty: f64| GaitParams {
        period_s: period,
        duty,
        ..p
    };
    let t = cfg.gaits;
    cfg.gaits.trot = with(
        t.trot,
        get(d, g, "trot_period", t.trot.period_s)?,
        get(d, g, "trot_duty", t.trot.duty)?,
    );
    cfg.gaits.walk = with(
        t.walk,
        get(d, g, "walk_period", t.walk.period_s)?,
        get(d, g, "walk_duty", t.walk.duty)?,
    );
    cfg.gaits.pace = with(
        t.pace,
        get(d, g, "pace_period", t.pace.period_s)?,
        get(d, g, "pace_duty", t.pace.duty)?,
    );
    cfg.gaits.bound = with(
        t.bound,
        get(d, g, "bound_period", t.bound.period_s)?,
        get(d, g, "bound_duty", t.bound.duty)?,
    );
    let w = Some("swing");
    cfg.apex_height = get(d, w, "apex_height", cfg.apex_height)?;
    cfg.raibert.velocity_gain_s = get(d, w, "raibert_gain", cfg.raibert.velocity_gain_s)?;
    cfg.raibert.max_offset_m = get(d, w, "foothold_clamp", cfg.raibert.max_offset_m)?;
    cfg.swing.kp = get(d, w, "kp", cfg.swing.kp)?;
    cfg.swing.kd = get(d, w, "kd", cfg.swing.kd)?;
    cfg.swing.joint_kd = get(d, w, "joint_kd", cfg.swing.joint_kd)?;
    let e = Some("estimator");
    cfg.estimator.mode = match get(d, e, "mode", "coupled".to_string())?.as_str() {
        "coupled" => EstimatorMode::Coupled,
        "decoupled" => EstimatorMode::Decoupled,
        other => {
            return Err(PyValueError::new_err(format!(
                "estimator.mode: {other:?} is not one of 'coupled', 'decoupled'"
            )))
        }
    };
    cfg.estimator.map_method = match get(d, e, "map_method", "fusion".to_string())?.as_str() {
        "fusion" => MapMethod::Fusion,
        "point" => MapMethod::PointUpdate,
        "local-slope" => MapMethod::LocalSlope,
        other => {
            return Err(PyValueError::new_err(format!(
                "estimator.map_method: {other:?} is not one of 'fusion', 'point', 'local-slope'"
            )))
        }
    };
    // The decoupled baseline has no terrain information: force-only contact (as the anchors).
    if cfg.estimator.mode == EstimatorMode::Decoupled {
        cfg.estimator.contact.source = ContactSource::ForceOnly;
    }
    cfg.estimator.map.resolution = get(d, e, "resolution", cfg.estimator.map.resolution)?;
    let size = get(d, e, "map_size", cfg.estimator.map.length_x)?;
    cfg.estimator.map.length_x = size;
    cfg.estimator.map.length_y = size;
    cfg.estimator.foot_radius = get(d, e, "foot_radius", cfg.estimator.foot_radius)?;
    cfg.estimator.foot_compliance = get(d, e, "foot_compliance", cfg.estimator.foot_compliance)?;
    cfg.estimator.stance.touchdown_ramp_s = get(
        d,
        e,
        "touchdown_ramp_s",
        cfg.estimator.stance.touchdown_ramp_s,
    )?;
    let c = Some("contact");
    let ct = &mut cfg.estimator.contact;
    ct.k_pos = get(d, c, "k_pos", ct.k_pos)?;
    ct.k_force = get(d, c, "k_force", ct.k_force)?;
    ct.sigma_pos = get(d, c, "sigma_pos", ct.sigma_pos)?;
    ct.p_mid = get(d, c, "p_mid", ct.p_mid)?;
    ct.sigma_force = get(d, c, "sigma_force", ct.sigma_force)?;
    ct.f_mid = get(d, c, "f_mid", ct.f_mid)?;
    ct.force_scale = get(d, c, "force_scale", ct.force_scale)?;
    ct.on_threshold = get(d, c, "on_threshold", ct.on_threshold)?;
    ct.off_threshold = get(d, c, "off_threshold", ct.off_threshold)?;
    let hz = &mut cfg.hazard;
    hz.h_thr = get(d, s, "h_thr", hz.h_thr)?;
    hz.l_min = get(d, s, "l_min", hz.l_min)?;
    hz.l_max = get(d, s, "l_max", hz.l_max)?;
    hz.theta_thr = get(d, s, "theta_thr", hz.theta_thr)?;
    hz.half_width = get(d, s, "corridor_half_width", hz.half_width)?;
    cfg.validate().map_err(to_py_err)?;
    Ok(cfg)
}

/// The configuration of a binding: the nested dict, or the defaults.
fn config_or_default(config: Option<&Bound<'_, PyDict>>) -> PyResult<ControllerConfig> {
    match config {
        None => Ok(ControllerConfig::default()),
        Some(d) => config_from_dict(d),
    }
}

/// LowState fields (quaternion, gyroscope, accelerometer, q, dq, foot_force) from arrays.
fn sensors_from_arrays(a: [&Array1<'_>; 6]) -> PyResult<SensorInput> {
    Ok(SensorInput {
        quaternion: fixed::<4>("low_state.quaternion", a[0])?,
        gyroscope: fixed::<3>("low_state.gyroscope", a[1])?,
        accelerometer: fixed::<3>("low_state.accelerometer", a[2])?,
        q: fixed::<12>("low_state.q", a[3])?,
        dq: fixed::<12>("low_state.dq", a[4])?,
        foot_force: fixed::<4>("low_state.foot_force", a[5])?,
    })
}

fn status_name(s: &MpcStatus) -> String {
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

/// The locomotion controller (see `_core.pyi`).
#[pyclass(name = "Controller", module = "proprio_safe._core")]
pub struct PyController {
    inner: Controller,
}

type CommandTuple = (f64, f64, f64, f64, String, f64, f64);

#[pymethods]
impl PyController {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(Self {
            inner: Controller::new(config_or_default(config)?).map_err(to_py_err)?,
        })
    }

    /// Resets at `position` (world, m) with the yaw of `quaternion` (w, x, y, z).
    #[pyo3(signature = (quaternion, q, position))]
    fn reset(
        &mut self,
        quaternion: Array1<'_>,
        q: Array1<'_>,
        position: Array1<'_>,
    ) -> PyResult<()> {
        let quat = fixed::<4>("quaternion", &quaternion)?;
        let q = fixed::<12>("q", &q)?;
        let p = fixed::<3>("position", &position)?;
        self.inner
            .reset(Vector3::from(p), quat, &q)
            .map_err(to_py_err)
    }

    /// One tick; returns (tau, q, dq, kp, kd), each a (12,) array.
    #[pyo3(signature = (quaternion, gyroscope, accelerometer, q, dq, foot_force, command, base=None))]
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        quaternion: Array1<'py>,
        gyroscope: Array1<'py>,
        accelerometer: Array1<'py>,
        q: Array1<'py>,
        dq: Array1<'py>,
        foot_force: Array1<'py>,
        command: CommandTuple,
        base: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        let sensors = sensors_from_arrays([
            &quaternion,
            &gyroscope,
            &accelerometer,
            &q,
            &dq,
            &foot_force,
        ])?;
        let (vx, vy, yaw_rate, body_height, gait, pitch, roll) = command;
        let cmd = UserCommand {
            vx,
            vy,
            yaw_rate,
            body_height,
            gait: gait_from_name(&gait)?,
            pitch,
            roll,
        };
        let supplied = match base {
            None => None,
            Some(b) => {
                let (p, qt, v, w, n, d): (
                    Array1<'_>,
                    Array1<'_>,
                    Array1<'_>,
                    Array1<'_>,
                    Array1<'_>,
                    f64,
                ) = b.extract()?;
                let n = Vector3::from(fixed::<3>("base.plane_normal", &n)?);
                Some(SuppliedBaseState {
                    position: Vector3::from(fixed::<3>("base.position", &p)?),
                    quaternion: fixed::<4>("base.quaternion", &qt)?,
                    velocity: Vector3::from(fixed::<3>("base.velocity", &v)?),
                    omega_body: Vector3::from(fixed::<3>("base.omega_body", &w)?),
                    plane: Plane::from_coefficients(n, d).map_err(to_py_err)?,
                })
            }
        };
        let inner = &mut self.inner;
        let out = py
            .detach(|| inner.step(&sensors, &cmd, supplied.as_ref()).copied())
            .map_err(to_py_err)?;
        let arrays = [
            PyArray1::from_slice(py, &out.tau),
            PyArray1::from_slice(py, &out.q),
            PyArray1::from_slice(py, &out.dq),
            PyArray1::from_slice(py, &out.kp),
            PyArray1::from_slice(py, &out.kd),
        ];
        pyo3::types::PyTuple::new(py, arrays)
    }

    /// The estimator's terrain map as arrays (see `Estimator.map_arrays` in `_core.pyi`).
    fn map_arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        super::estimation::map_dict(py, self.inner.estimator().map())
    }

    /// MPC counters: solves, last_solve_time_s, last_iterations, qp_relaxed_count.
    fn mpc_stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.status();
        let d = PyDict::new(py);
        d.set_item("solves", s.mpc_solves)?;
        d.set_item("last_solve_time_s", s.last_solve_time_s)?;
        d.set_item("last_iterations", s.last_iterations)?;
        d.set_item("qp_relaxed_count", s.qp_relaxed_count)?;
        Ok(d)
    }

    /// Legs the estimator was told the controller swung in the last tick (replays need them).
    fn scheduled_swing(&self) -> [bool; NUM_LEGS] {
        self.inner.status().scheduled_swing
    }

    /// Diagnostics of the last tick (see `_core.pyi`).
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.status();
        let d = PyDict::new(py);
        d.set_item("state_source", s.state_source.name())?;
        d.set_item("tick", s.tick)?;
        d.set_item("base_position", s.base_position.as_slice().to_vec())?;
        d.set_item("base_velocity", s.base_velocity.as_slice().to_vec())?;
        d.set_item("rpy", s.rpy.as_slice().to_vec())?;
        d.set_item("plane_normal", s.plane.normal.as_slice().to_vec())?;
        d.set_item("plane_d", s.plane.d)?;
        d.set_item("contacts", s.contacts.to_vec())?;
        d.set_item("scheduled_swing", s.scheduled_swing.to_vec())?;
        let forces: Vec<Vec<f64>> = s.forces.iter().map(|f| f.as_slice().to_vec()).collect();
        d.set_item("forces", forces)?;
        d.set_item("mpc_solves", s.mpc_solves)?;
        d.set_item("qp_relaxed_count", s.qp_relaxed_count)?;
        d.set_item("mpc_failures", s.mpc_failures)?;
        d.set_item("last_solve_time_s", s.last_solve_time_s)?;
        d.set_item("last_mpc_status", status_name(&s.last_mpc_status))?;
        d.set_item("torque_saturations", s.torque_saturations)?;
        d.set_item("estimate_position", s.estimate_position.as_slice().to_vec())?;
        d.set_item("estimate_velocity", s.estimate_velocity.as_slice().to_vec())?;
        d.set_item(
            "estimate_plane_normal",
            s.estimate_plane.normal.as_slice().to_vec(),
        )?;
        d.set_item("estimate_plane_d", s.estimate_plane.d)?;
        d.set_item("contact_prob", s.contact_prob.to_vec())?;
        d.set_item("contact_estimate", s.contact_estimate.to_vec())?;
        d.set_item("plane_cells", s.plane_cells)?;
        d.set_item("stale_imu_samples", s.stale_imu_samples)?;
        d.set_item("hazard_solves", s.hazard_solves)?;
        match s.hazard {
            None => d.set_item("hazard", py.None())?,
            Some(h) => {
                let hd = PyDict::new(py);
                hd.set_item("s", h.s.as_slice().to_vec())?;
                hd.set_item("s_prime", h.s_prime.as_slice().to_vec())?;
                hd.set_item("distance", h.distance)?;
                d.set_item("hazard", hd)?;
            }
        }
        d.set_item(
            "disturbance_linear",
            s.disturbance_linear.as_slice().to_vec(),
        )?;
        d.set_item(
            "disturbance_angular",
            s.disturbance_angular.as_slice().to_vec(),
        )?;
        d.set_item("mpc_x0", s.mpc_x0.as_slice().to_vec())?;
        d.set_item("mpc_x_ref0", s.mpc_x_ref0.as_slice().to_vec())?;
        d.set_item("mpc_x_pred0", s.mpc_x_pred0.as_slice().to_vec())?;
        let cfg = self.inner.config();
        d.set_item("mpc_execution", cfg.mpc_execution.name())?;
        d.set_item("mpc_latency_ticks", cfg.mpc_latency_ticks)?;
        d.set_item("mpc_problems", s.mpc_problems)?;
        d.set_item("mpc_dropped_problems", s.mpc_dropped_problems)?;
        d.set_item("mpc_stale_count", s.mpc_stale_count)?;
        d.set_item("mpc_fallback_count", s.mpc_fallback_count)?;
        d.set_item("mpc_applied_step", s.mpc_applied_step)?;
        d.set_item("mpc_fallback", s.mpc_fallback.map(fallback_name))?;
        d.set_item("mpc_solution_age_s", s.mpc_solution_age_s)?;
        d.set_item("mpc_wait_time_s", s.mpc_wait_time_s)?;
        Ok(d)
    }
}

/// The controller's estimation pipeline alone, for offline replay (see `_core.pyi`).
#[pyclass(name = "Proprioception", module = "proprio_safe._core")]
pub struct PyProprioception {
    inner: Proprioception,
}

#[pymethods]
impl PyProprioception {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let cfg = config_or_default(config)?;
        Ok(Self {
            inner: Proprioception::new(cfg.estimator, cfg.dt).map_err(to_py_err)?,
        })
    }

    /// Restarts at `position` (world, m), standing on four feet.
    fn reset(
        &mut self,
        quaternion: Array1<'_>,
        q: Array1<'_>,
        position: Array1<'_>,
    ) -> PyResult<()> {
        let sensors = SensorInput {
            quaternion: fixed::<4>("quaternion", &quaternion)?,
            q: fixed::<12>("q", &q)?,
            ..SensorInput::default()
        };
        let p = Vector3::from(fixed::<3>("position", &position)?);
        self.inner.reset(p, &sensors).map_err(to_py_err)
    }

    /// One tick from LowState fields and the legs the controller swung (4 bools, default none);
    /// returns the estimate as a dict.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (quaternion, gyroscope, accelerometer, q, dq, foot_force, scheduled_swing=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        quaternion: Array1<'py>,
        gyroscope: Array1<'py>,
        accelerometer: Array1<'py>,
        q: Array1<'py>,
        dq: Array1<'py>,
        foot_force: Array1<'py>,
        scheduled_swing: Option<[bool; NUM_LEGS]>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let sensors = sensors_from_arrays([
            &quaternion,
            &gyroscope,
            &accelerometer,
            &q,
            &dq,
            &foot_force,
        ])?;
        sensors.validate().map_err(to_py_err)?;
        let legs = leg_kinematics(&sensors);
        let swing = scheduled_swing.unwrap_or([false; NUM_LEGS]);
        let o = *self
            .inner
            .step(&sensors, &legs, &swing)
            .map_err(to_py_err)?;
        let d = PyDict::new(py);
        d.set_item("position", o.position.as_slice().to_vec())?;
        d.set_item("velocity", o.velocity.as_slice().to_vec())?;
        let feet: Vec<Vec<f64>> = o
            .foot_pos_world
            .iter()
            .map(|f| f.as_slice().to_vec())
            .collect();
        d.set_item("foot_pos_world", feet)?;
        d.set_item("contact_prob", o.contact_prob.to_vec())?;
        d.set_item("contact", o.contact.to_vec())?;
        d.set_item("plane_normal", o.plane.normal.as_slice().to_vec())?;
        d.set_item("plane_d", o.plane.d)?;
        d.set_item("plane_cells", o.plane_cells)?;
        d.set_item("plane_from_map", o.plane_from_map)?;
        d.set_item("sole_sink", o.sole_sink)?;
        Ok(d)
    }

    /// The terrain map window as arrays (see `Estimator.map_arrays`).
    fn map_arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        super::estimation::map_dict(py, self.inner.estimator().map())
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyController>()?;
    m.add_class::<PyProprioception>()?;
    Ok(())
}
