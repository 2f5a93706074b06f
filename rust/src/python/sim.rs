//! Python bindings of the simulator adapter's per-tick kernels (`crate::sim_kernels`):
//! conversion only. The MuJoCo arrays (`qpos`, `qvel`, `ctrl`, `sensordata`, `contact.geom`)
//! are read and written in place, without a copy.

use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyAny;

use super::arrays::{copy_f64, fixed, with_f64, Array1};
use super::{input_err, to_py_err};
use crate::sim_kernels::{
    roll_pitch, ContactClassifier, GeomClass, MotorCommandRows, ReadingModel, NOISY_SIZE,
    NUM_MOTORS, RAW_SIZE, READING_SIZE,
};

/// Servo mode byte of a Go1 motor.
const MODE_SERVO: u8 = 0x0A;

fn indices12(field: &str, v: &[i64]) -> PyResult<[usize; NUM_MOTORS]> {
    if v.len() != NUM_MOTORS {
        return Err(input_err(format!(
            "{field}: got {} indices, expected {NUM_MOTORS}",
            v.len()
        )));
    }
    let mut out = [0; NUM_MOTORS];
    for (o, &i) in out.iter_mut().zip(v) {
        *o = usize::try_from(i)
            .map_err(|_| input_err(format!("{field}: index {i} (expected >= 0)")))?;
    }
    Ok(out)
}

/// Copies a float64 (12,) array into `out`; false for anything else (another dtype or shape).
fn read12(a: &Bound<'_, PyAny>, out: &mut [f64; NUM_MOTORS]) -> bool {
    match copy_f64::<NUM_MOTORS>(a) {
        Some(v) => {
            *out = v;
            true
        }
        None => false,
    }
}

/// Whether `mode` is a uint8 (12,) array with every motor in servo mode.
fn all_servo(mode: &Bound<'_, PyAny>) -> bool {
    let Ok(arr) = mode.cast::<PyArray1<u8>>() else {
        return false;
    };
    // SAFETY: as in `arrays::copy_f64`: read at once with the GIL held, no Rust view kept.
    let Ok(v) = (unsafe { arr.as_slice() }) else {
        return false;
    };
    v.len() == NUM_MOTORS && v.iter().all(|m| *m == MODE_SERVO)
}

/// MuJoCo's `qpos`, `qvel` and `ctrl` (MjData keeps its buffers for its lifetime), bound once so
/// that a substep converts no argument, and the state `mj_forward` last evaluated.
struct BoundState {
    qpos: Py<PyArray1<f64>>,
    qvel: Py<PyArray1<f64>>,
    ctrl: Py<PyArray1<f64>>,
    /// qpos then qvel as `mj_forward` last evaluated them (empty: unknown).
    evaluated: Vec<f64>,
}

/// A bound MuJoCo array as a slice.
fn mj_slice<'a>(field: &str, a: &'a Bound<'_, PyArray1<f64>>) -> PyResult<&'a [f64]> {
    // SAFETY: MuJoCo writes these buffers only inside an mj_* call, which needs the GIL this
    // call holds; the slice lives only within this call and no mutable view of the same array
    // exists meanwhile (`ctrl` is the only one taken mutably, and it is another buffer).
    unsafe { a.as_slice() }
        .map_err(|_| input_err(format!("{field}: not an aligned contiguous float64 array")))
}

/// The value at `i` of a MuJoCo array, naming the array if the model's index lies outside it.
/// The value at `i` of a MuJoCo array, naming the array if the model's index lies outside it.
fn at(field: &str, a: &numpy::ndarray::ArrayView1<'_, f64>, i: usize) -> PyResult<f64> {
    a.get(i).copied().ok_or_else(|| {
        input_err(format!(
            "{field}: index {i} outside the array of {} values",
            a.len()
        ))
    })
}

/// The Go1 motor law of one tick's command, applied at every physics substep.
#[pyclass(name = "MotorLaw", module = "proprio_safe._core")]
pub(crate) struct PyMotorLaw {
    rows: MotorCommandRows,
    limit: [f64; NUM_MOTORS],
    qpos_adr: [usize; NUM_MOTORS],
    dof_adr: [usize; NUM_MOTORS],
    actuator: [usize; NUM_MOTORS],
    bound: Option<BoundState>,
}

#[pymethods]
impl PyMotorLaw {
    /// Motor `i` (motor order) reads `qpos[qpos_adr[i]]`, `qvel[dof_adr[i]]` and drives
    /// `ctrl[actuator[i]]`; torques are clamped to `[-torque_limits, torque_limits]` (N m).
    /// The command starts as all zeros in servo mode.
    #[new]
    fn new(
        qpos_adr: Vec<i64>,
        dof_adr: Vec<i64>,
        actuator: Vec<i64>,
        torque_limits: Array1<'_>,
    ) -> PyResult<Self> {
        let limit = fixed::<NUM_MOTORS>("torque_limits", &torque_limits)?;
        if let Some(l) = limit.iter().find(|l| !(l.is_finite() && **l > 0.0)) {
            return Err(input_err(format!(
                "torque_limits: {l} (expected finite limits > 0 N m)"
            )));
        }
        Ok(Self {
            rows: MotorCommandRows::default(),
            limit,
            qpos_adr: indices12("qpos_adr", &qpos_adr)?,
            dof_adr: indices12("dof_adr", &dof_adr)?,
            actuator: indices12("actuator", &actuator)?,
            bound: None,
        })
    }

    /// Binds MuJoCo's `qpos`, `qvel` and `ctrl` (distinct, contiguous float64 arrays that keep
    /// their buffers) for :meth:`apply_bound` and the evaluated-state memory.
    fn bind(
        &mut self,
        qpos: Bound<'_, PyArray1<f64>>,
        qvel: Bound<'_, PyArray1<f64>>,
        ctrl: Bound<'_, PyArray1<f64>>,
    ) -> PyResult<()> {
        let (np, nv) = (
            mj_slice("qpos", &qpos)?.len(),
            mj_slice("qvel", &qvel)?.len(),
        );
        mj_slice("ctrl", &ctrl)?;
        if ctrl.is(&qpos)
            || ctrl.is(&qvel)
            || ctrl.data() == qpos.data()
            || ctrl.data() == qvel.data()
        {
            return Err(input_err(
                "ctrl: the same buffer as qpos or qvel".to_string(),
            ));
        }
        self.bound = Some(BoundState {
            qpos: qpos.unbind(),
            qvel: qvel.unbind(),
            ctrl: ctrl.unbind(),
            evaluated: Vec::with_capacity(np + nv),
        });
        Ok(())
    }

    /// :meth:`apply` on the bound arrays.
    fn apply_bound(&self, py: Python<'_>) -> PyResult<()> {
        let b = self.bound_state()?;
        let (qpos, qvel, ctrl) = (b.qpos.bind(py), b.qvel.bind(py), b.ctrl.bind(py));
        let (qpos, qvel) = (mj_slice("qpos", qpos)?, mj_slice("qvel", qvel)?);
        // SAFETY: as in `mj_slice`; `bind` checked that ctrl is neither qpos's nor qvel's buffer.
        let ctrl = unsafe { ctrl.as_slice_mut() }
            .map_err(|_| input_err("ctrl: not an aligned contiguous float64 array".to_string()))?;
        // Plain views of the slices: no borrow tracking, the same loop as `apply`.
        self.write_torques(qpos.into(), qvel.into(), ctrl.into())
    }

    /// Remembers the bound qpos and qvel as the state `mj_forward` has just evaluated.
    fn remember_state(&mut self, py: Python<'_>) -> PyResult<()> {
        let b = self.bound.as_mut().ok_or_else(not_bound)?;
        let (qpos, qvel) = (b.qpos.bind(py), b.qvel.bind(py));
        b.evaluated.clear();
        b.evaluated.extend_from_slice(mj_slice("qpos", qpos)?);
        b.evaluated.extend_from_slice(mj_slice("qvel", qvel)?);
        Ok(())
    }

    /// Forgets the remembered state (after a reset of a diverged state).
    fn forget_state(&mut self) -> PyResult<()> {
        self.bound.as_mut().ok_or_else(not_bound)?.evaluated.clear();
        Ok(())
    }

    /// Whether the bound qpos and qvel are, bit for bit, the remembered state.
    fn state_unchanged(&self, py: Python<'_>) -> PyResult<bool> {
        let b = self.bound_state()?;
        let (qpos, qvel) = (
            mj_slice("qpos", b.qpos.bind(py))?,
            mj_slice("qvel", b.qvel.bind(py))?,
        );
        let same = |a: &[f64], e: &[f64]| a.iter().zip(e).all(|(x, y)| x.to_bits() == y.to_bits());
        let e = &b.evaluated;
        Ok(e.len() == qpos.len() + qvel.len()
            && same(qpos, &e[..qpos.len()])
            && same(qvel, &e[qpos.len()..]))
    }

    /// Takes a command whose float fields are float64 (12,) arrays, all finite with gains
    /// >= 0, and whose mode is a uint8 (12,) array all in servo mode; returns false (and keeps
    /// the previous command) for anything else, which the caller validates and passes to
    /// :meth:`set`.
    #[allow(clippy::too_many_arguments)]
    fn load(
        &mut self,
        tau: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
        dq: &Bound<'_, PyAny>,
        kp: &Bound<'_, PyAny>,
        kd: &Bound<'_, PyAny>,
        mode: &Bound<'_, PyAny>,
    ) -> bool {
        let mut rows = MotorCommandRows::default();
        let fast = read12(tau, &mut rows.tau)
            && read12(q, &mut rows.q)
            && read12(dq, &mut rows.dq)
            && read12(kp, &mut rows.kp)
            && read12(kd, &mut rows.kd)
            && all_servo(mode)
            && rows.validate().is_ok();
        if fast {
            self.rows = rows;
        }
        fast
    }

    /// Takes a validated command: the float fields and, per motor, whether it is in servo mode
    /// (else damping). Raises InputError naming a non-finite field or a negative gain.
    #[allow(clippy::too_many_arguments)]
    fn set(
        &mut self,
        tau: Array1<'_>,
        q: Array1<'_>,
        dq: Array1<'_>,
        kp: Array1<'_>,
        kd: Array1<'_>,
        servo: Vec<bool>,
    ) -> PyResult<()> {
        let rows = MotorCommandRows {
            tau: fixed("MotorCommand.tau", &tau)?,
            q: fixed("MotorCommand.q", &q)?,
            dq: fixed("MotorCommand.dq", &dq)?,
            kp: fixed("MotorCommand.kp", &kp)?,
            kd: fixed("MotorCommand.kd", &kd)?,
            servo: <[bool; NUM_MOTORS]>::try_from(servo.as_slice()).map_err(|_| {
                input_err(format!(
                    "servo: got {} flags, expected {NUM_MOTORS}",
                    servo.len()
                ))
            })?,
        };
        rows.validate().map_err(to_py_err)?;
        self.rows = rows;
        Ok(())
    }

    /// `ctrl[actuator] = clamp(motor law at qpos[qpos_adr], qvel[dof_adr])`, in place.
    fn apply(
        &self,
        qpos: PyReadonlyArray1<'_, f64>,
        qvel: PyReadonlyArray1<'_, f64>,
        mut ctrl: PyReadwriteArray1<'_, f64>,
    ) -> PyResult<()> {
        self.write_torques(qpos.as_array(), qvel.as_array(), ctrl.as_array_mut())
    }
}

impl PyMotorLaw {
    /// The motor law of every motor from qpos / qvel into ctrl (index-checked).
    fn write_torques(
        &self,
        qpos: numpy::ndarray::ArrayView1<'_, f64>,
        qvel: numpy::ndarray::ArrayView1<'_, f64>,
        mut ctrl: numpy::ndarray::ArrayViewMut1<'_, f64>,
    ) -> PyResult<()> {
        for i in 0..NUM_MOTORS {
            let q = at("qpos", &qpos, self.qpos_adr[i])?;
            let dq = at("qvel", &qvel, self.dof_adr[i])?;
            let n = ctrl.len();
            let out = ctrl.get_mut(self.actuator[i]).ok_or_else(|| {
                input_err(format!(
                    "ctrl: index {} outside the array of {n} values",
                    self.actuator[i]
                ))
            })?;
            *out = self.rows.torque(i, q, dq, self.limit[i]);
        }
        Ok(())
    }

    fn bound_state(&self) -> PyResult<&BoundState> {
        self.bound.as_ref().ok_or_else(not_bound)
    }
}

fn not_bound() -> PyErr {
    input_err("MotorLaw: no arrays bound (call bind(qpos, qvel, ctrl) first)".to_string())
}

/// The sensor model's deterministic part: noise scaling, IMU biases, foot-force scale and
/// offset (the random draw stays with the caller's generator).
#[pyclass(name = "SensorReadings", module = "proprio_safe._core")]
pub(crate) struct PySensorReadings {
    model: ReadingModel,
    raw: [f64; RAW_SIZE],
    tau: [f64; NUM_MOTORS],
    normal: [f64; NOISY_SIZE],
}

#[pymethods]
impl PySensorReadings {
    /// `noise_std`: (46,) standard deviations in the layout gyro (3), accelerometer (3), q, dq,
    /// tau_est (12 each), foot force (4); `foot_force_scale` units/N, `foot_force_offset` units.
    /// The IMU biases start at zero (:meth:`set_imu_bias`).
    #[new]
    fn new(noise_std: Array1<'_>, foot_force_scale: f64, foot_force_offset: f64) -> PyResult<Self> {
        Ok(Self {
            model: ReadingModel {
                noise_std: fixed("noise_std", &noise_std)?,
                imu_bias: [0.0; 6],
                foot_force_scale,
                foot_force_offset,
            },
            raw: [0.0; RAW_SIZE],
            tau: [0.0; NUM_MOTORS],
            normal: [0.0; NOISY_SIZE],
        })
    }

    /// The episode's gyro (rad/s, 3) then accelerometer (m/s^2, 3) biases.
    fn set_imu_bias(&mut self, bias: Array1<'_>) -> PyResult<()> {
        self.model.imu_bias = fixed("imu_bias", &bias)?;
        Ok(())
    }

    /// A fresh (50,) buffer of one tick's readings (layout quaternion, then the 46 noisy ones)
    /// from the exact `raw` (38,), the applied torques (12,) and the 46 standard-normal values
    /// of `normal` from index `offset` on (a block drawn for several ticks at once).
    #[pyo3(signature = (raw, applied_tau, normal, offset = 0))]
    fn fill<'py>(
        &mut self,
        py: Python<'py>,
        raw: &Bound<'py, PyAny>,
        applied_tau: &Bound<'py, PyAny>,
        normal: &Bound<'py, PyAny>,
        offset: usize,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        with_f64(raw, |v| copy_into("raw", v, &mut self.raw))?;
        with_f64(applied_tau, |v| copy_into("applied_tau", v, &mut self.tau))?;
        with_f64(normal, |v| {
            let block = offset
                .checked_add(NOISY_SIZE)
                .and_then(|end| v.get(offset..end))
                .ok_or_else(|| {
                    input_err(format!(
                        "normal: {} values, expected {NOISY_SIZE} from offset {offset}",
                        v.len()
                    ))
                })?;
            copy_into("normal", block, &mut self.normal)
        })?;
        let mut out = [0.0; READING_SIZE];
        self.model
            .fill(&self.raw, &self.tau, &self.normal, &mut out);
        Ok(PyArray1::from_slice(py, &out))
    }
}

fn copy_into(field: &str, v: &[f64], out: &mut [f64]) -> PyResult<()> {
    if v.len() != out.len() {
        return Err(input_err(format!(
            "{field}: got {} values, expected {}",
            v.len(),
            out.len()
        )));
    }
    out.copy_from_slice(v);
    Ok(())
}

/// The robot's contacts with the terrain: the fall check's test and the feet's contact truth.
#[pyclass(name = "ContactClassifier", module = "proprio_safe._core")]
pub(crate) struct PyContactClassifier {
    inner: ContactClassifier,
    base_qpos_adr: usize,
}

fn pairs<'a>(
    geom: &'a numpy::ndarray::ArrayView2<'a, i32>,
) -> impl Iterator<Item = (i64, i64)> + 'a {
    geom.rows()
        .into_iter()
        .map(|r| (i64::from(r[0]), i64::from(r[1])))
}

#[pymethods]
impl PyContactClassifier {
    /// Per geom of the model: whether it is terrain, whether its touching the terrain is a fall;
    /// `foot_geom` the geom of each leg's foot (FR, FL, RR, RL); `base_qpos_adr` where the
    /// trunk's free joint starts in qpos.
    #[new]
    fn new(
        is_terrain: Vec<bool>,
        falls: Vec<bool>,
        foot_geom: Vec<i64>,
        base_qpos_adr: i64,
    ) -> PyResult<Self> {
        if falls.len() != is_terrain.len() {
            return Err(input_err(format!(
                "falls: got {} flags, expected one per geom ({})",
                falls.len(),
                is_terrain.len()
            )));
        }
        let mut classes: Vec<GeomClass> = is_terrain
            .iter()
            .zip(&falls)
            .map(|(&t, &f)| match (t, f) {
                (true, _) => GeomClass::Terrain,
                (false, true) => GeomClass::Falls,
                _ => GeomClass::Other,
            })
            .collect();
        if foot_geom.len() != 4 {
            return Err(input_err(format!(
                "foot_geom: got {} geoms, expected 4 (FR, FL, RR, RL)",
                foot_geom.len()
            )));
        }
        for (leg, &g) in foot_geom.iter().enumerate() {
            let slot = usize::try_from(g).ok().and_then(|g| classes.get_mut(g));
            match slot {
                Some(c) => *c = GeomClass::Foot(leg),
                None => {
                    return Err(input_err(format!(
                        "foot_geom[{leg}]: {g} is not a geom of the model"
                    )))
                }
            }
        }
        let base_qpos_adr = usize::try_from(base_qpos_adr)
            .map_err(|_| input_err(format!("base_qpos_adr: {base_qpos_adr} (expected >= 0)")))?;
        Ok(Self {
            inner: ContactClassifier::new(classes),
            base_qpos_adr,
        })
    }

    /// Whether a fall geom touches the terrain in `contact_geom` ((ncon, 2) geom ids), or the
    /// trunk's roll or pitch (from the quaternion in `qpos`) exceeds `tilt_limit` rad.
    fn contact_or_tilt_fall(
        &self,
        contact_geom: Bound<'_, PyArray2<i32>>,
        qpos: &Bound<'_, PyAny>,
        tilt_limit: f64,
    ) -> PyResult<bool> {
        // SAFETY: MuJoCo's contact array (a strided view into its contact structs) is written
        // only inside mj_* calls, which need the GIL this call holds; the view is dropped
        // before returning, and this crate never holds a mutable view of it.
        let geom = unsafe { contact_geom.as_array() };
        if geom.ncols() != 2 && geom.nrows() > 0 {
            return Err(input_err(format!(
                "contact_geom: shape {:?}, expected (ncon, 2)",
                geom.shape()
            )));
        }
        if self.inner.any_fall_contact(pairs(&geom)) {
            return Ok(true);
        }
        let b = self.base_qpos_adr + 3;
        let quat = with_f64(qpos, |q| {
            q.get(b..b + 4)
                .map(|v| [v[0], v[1], v[2], v[3]])
                .ok_or_else(|| {
                    input_err(format!(
                        "qpos: index {} outside the array of {} values",
                        b + 3,
                        q.len()
                    ))
                })
        })?;
        let (roll, pitch) = roll_pitch(quat);
        Ok(roll.abs() > tilt_limit || pitch.abs() > tilt_limit)
    }

    /// (4,) bool: whether each foot touches the terrain in `contact_geom` ((ncon, 2) geom ids).
    fn foot_contact<'py>(
        &self,
        py: Python<'py>,
        contact_geom: PyReadonlyArray2<'py, i32>,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let geom = contact_geom.as_array();
        if geom.ncols() != 2 && geom.nrows() > 0 {
            return Err(input_err(format!(
                "contact_geom: shape {:?}, expected (ncon, 2)",
                contact_geom.shape()
            )));
        }
        Ok(PyArray1::from_slice(
            py,
            &self.inner.foot_contacts(pairs(&geom)),
        ))
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMotorLaw>()?;
    m.add_class::<PySensorReadings>()?;
    m.add_class::<PyContactClassifier>()?;
    Ok(())
}
