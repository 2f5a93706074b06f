//! Python binding of the controller: config dict -> Rust config (`python::config`), arrays and
//! the command in, arrays and a typed status (`python::status`) out.

use nalgebra::Vector3;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyAny, PyDict, PyTuple};

use super::arrays::{fixed, fixed_any, Array1};
use super::config::{build_from_py, config_to_py};
use super::estimate::PyEstimate;
use super::status::PyStatus;
use super::{input_err, to_py_err};
use crate::controller::legs::leg_kinematics;
use crate::controller::proprioception::Proprioception;
use crate::controller::{Controller, SensorInput, SuppliedBaseState, UserCommand};
use crate::gait::GaitKind;
use crate::robot::NUM_LEGS;
use crate::Plane;

/// Gait names of the command, in the order of [`GaitKind`]'s variants.
const GAITS: [(&str, GaitKind); 5] = [
    ("stand", GaitKind::Stand),
    ("trot", GaitKind::Trot),
    ("walk", GaitKind::Walk),
    ("pace", GaitKind::Pace),
    ("bound", GaitKind::Bound),
];

pub(crate) fn gait_from_name(name: &str) -> PyResult<GaitKind> {
    GAITS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, g)| *g)
        .ok_or_else(|| {
            input_err(format!(
                "command.gait: {name:?} is not one of stand, trot, walk, pace, bound"
            ))
        })
}

fn gait_name(g: GaitKind) -> &'static str {
    GAITS
        .iter()
        .find(|(_, k)| *k == g)
        .map_or("stand", |(n, _)| n)
}

/// The user command, read by attribute from any object with the fields of
/// `proprio_safe.Command` (one conversion per tick, no tuple).
#[derive(FromPyObject)]
struct CommandArg {
    vx: f64,
    vy: f64,
    yaw_rate: f64,
    body_height: f64,
    gait: String,
    pitch: f64,
    roll: f64,
}

impl CommandArg {
    fn to_core(&self) -> PyResult<UserCommand> {
        Ok(UserCommand {
            vx: self.vx,
            vy: self.vy,
            yaw_rate: self.yaw_rate,
            body_height: self.body_height,
            gait: gait_from_name(&self.gait)?,
            pitch: self.pitch,
            roll: self.roll,
        })
    }
}

/// Checks a command (finite, in the documented ranges, a known gait); raises `InputError`.
#[pyfunction]
fn check_command(command: CommandArg) -> PyResult<()> {
    command.to_core()?.validate().map_err(to_py_err)
}

/// The default command as a dict of the `Command` fields.
#[pyfunction]
fn command_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let c = UserCommand::default();
    let d = PyDict::new(py);
    d.set_item("vx", c.vx)?;
    d.set_item("vy", c.vy)?;
    d.set_item("yaw_rate", c.yaw_rate)?;
    d.set_item("body_height", c.body_height)?;
    d.set_item("gait", gait_name(c.gait))?;
    d.set_item("pitch", c.pitch)?;
    d.set_item("roll", c.roll)?;
    Ok(d)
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

/// The LowState fields the controller reads, by attribute from any object with the fields of
/// `proprio_safe.LowState` (the wrapper then converts nothing per tick).
#[derive(FromPyObject)]
struct LowStateArg<'py> {
    quaternion: Bound<'py, PyAny>,
    gyroscope: Bound<'py, PyAny>,
    accelerometer: Bound<'py, PyAny>,
    q: Bound<'py, PyAny>,
    dq: Bound<'py, PyAny>,
    foot_force: Bound<'py, PyAny>,
}

impl LowStateArg<'_> {
    fn to_core(&self) -> PyResult<SensorInput> {
        Ok(SensorInput {
            quaternion: fixed_any::<4>("low_state.quaternion", &self.quaternion)?,
            gyroscope: fixed_any::<3>("low_state.gyroscope", &self.gyroscope)?,
            accelerometer: fixed_any::<3>("low_state.accelerometer", &self.accelerometer)?,
            q: fixed_any::<12>("low_state.q", &self.q)?,
            dq: fixed_any::<12>("low_state.dq", &self.dq)?,
            foot_force: fixed_any::<4>("low_state.foot_force", &self.foot_force)?,
        })
    }
}

/// A supplied base state, by attribute from any object with the fields of
/// `proprio_safe.BaseState`.
#[derive(FromPyObject)]
struct BaseStateArg<'py> {
    position: Array1<'py>,
    quaternion: Array1<'py>,
    velocity_world: Array1<'py>,
    omega_body: Array1<'py>,
    plane_normal: Array1<'py>,
    plane_d: f64,
}

impl BaseStateArg<'_> {
    fn to_core(&self) -> PyResult<SuppliedBaseState> {
        let n = Vector3::from(fixed::<3>("base.plane_normal", &self.plane_normal)?);
        Ok(SuppliedBaseState {
            position: Vector3::from(fixed::<3>("base.position", &self.position)?),
            quaternion: fixed::<4>("base.quaternion", &self.quaternion)?,
            velocity: Vector3::from(fixed::<3>("base.velocity_world", &self.velocity_world)?),
            omega_body: Vector3::from(fixed::<3>("base.omega_body", &self.omega_body)?),
            plane: Plane::from_coefficients(n, self.plane_d).map_err(to_py_err)?,
        })
    }
}

/// The locomotion controller (see `_core.pyi`).
#[pyclass(name = "Controller", module = "proprio_safe._core")]
pub struct PyController {
    inner: Controller,
    /// `mpc_solves` when `step` last reported a solve time (0 after a reset, as the status).
    reported_solves: u64,
}

#[pymethods]
impl PyController {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(Self {
            inner: build_from_py(config, Controller::new)?,
            reported_solves: 0,
        })
    }

    /// The configuration the controller runs, as the full nested dict.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        config_to_py(py, self.inner.config())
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
            .map_err(to_py_err)?;
        self.reported_solves = 0;
        Ok(())
    }

    /// One tick from a LowState-like `state` and a Command-like `command` (both read by
    /// attribute) and, on truth, a BaseState-like `base`; returns (tau, q, dq, kp, kd), each a
    /// (12,) array, and the wall time (s) of the newest MPC solve finished since the previous
    /// call, or None.
    #[pyo3(signature = (state, command, base=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        state: LowStateArg<'py>,
        command: CommandArg,
        base: Option<BaseStateArg<'py>>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let sensors = state.to_core()?;
        let cmd = command.to_core()?;
        let supplied = base.as_ref().map(BaseStateArg::to_core).transpose()?;
        let inner = &mut self.inner;
        let out = py
            .detach(|| inner.step(&sensors, &cmd, supplied.as_ref()).copied())
            .map_err(to_py_err)?;
        let s = self.inner.status();
        let solve = if s.mpc_solves != self.reported_solves {
            self.reported_solves = s.mpc_solves;
            s.last_solve_time_s.into_pyobject(py)?.into_any()
        } else {
            py.None().into_bound(py)
        };
        (
            PyArray1::from_slice(py, &out.tau),
            PyArray1::from_slice(py, &out.q),
            PyArray1::from_slice(py, &out.dq),
            PyArray1::from_slice(py, &out.kp),
            PyArray1::from_slice(py, &out.kd),
            solve,
        )
            .into_pyobject(py)
    }

    /// The estimator's terrain map as arrays (see `Estimator.map_arrays` in `_core.pyi`), plus
    /// `drop`: cells marked as drops by feet that found no ground (bool, same layout).
    fn map_arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let map = self.inner.estimator().map();
        let d = super::estimation::map_dict(py, map)?;
        let (nx, ny) = map.shape();
        let mut drop = vec![false; nx * ny];
        self.inner.drops().export(map, &mut drop);
        d.set_item("drop", PyArray1::from_vec(py, drop).reshape([ny, nx])?)?;
        Ok(d)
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

    /// Diagnostics of the last tick (see `_core.pyi`): a copy, read by attribute.
    fn status(&self) -> PyStatus {
        let cfg = self.inner.config();
        PyStatus {
            s: *self.inner.status(),
            execution: cfg.mpc_execution,
            latency_ticks: cfg.mpc_latency_ticks,
        }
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
        Ok(Self {
            inner: build_from_py(config, |c| Proprioception::new(c.estimator, c.dt))?,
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
    /// returns the estimate.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (quaternion, gyroscope, accelerometer, q, dq, foot_force, scheduled_swing=None))]
    fn step(
        &mut self,
        quaternion: Array1<'_>,
        gyroscope: Array1<'_>,
        accelerometer: Array1<'_>,
        q: Array1<'_>,
        dq: Array1<'_>,
        foot_force: Array1<'_>,
        scheduled_swing: Option<[bool; NUM_LEGS]>,
    ) -> PyResult<PyEstimate> {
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
        Ok(PyEstimate { o })
    }

    /// The terrain map window as arrays (see `Estimator.map_arrays`).
    fn map_arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        super::estimation::map_dict(py, self.inner.estimator().map())
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(check_command, m)?)?;
    m.add_function(wrap_pyfunction!(command_defaults, m)?)?;
    m.add_class::<PyStatus>()?;
    m.add_class::<PyEstimate>()?;
    m.add_class::<PyController>()?;
    m.add_class::<PyProprioception>()?;
    Ok(())
}
