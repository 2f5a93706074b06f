//! Bindings of terrain, contact and state estimation: `Estimator`, `TerrainMap`, `find_hazard`.
//! Conversion only: the configuration as the controller's nested dict through the schema
//! (`python::config`), arrays in, dicts of arrays out.

use nalgebra::{Vector2, Vector3};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::{bools4, feet4, fixed, Array1, Array2};
use super::config::build_from_py;
use super::estimate::PyEstimate;
use super::{config_err, input_err, to_py_err};
use crate::estimator::{EstimatorInput, StateEstimator};
use crate::terrain::{find_hazard as core_find_hazard, HazardConfig, TerrainEstimator, TerrainMap};
use crate::Plane;

pub(crate) fn map_dict<'py>(py: Python<'py>, map: &TerrainMap) -> PyResult<Bound<'py, PyDict>> {
    let (nx, ny) = map.shape();
    let mut h = vec![0.0; nx * ny];
    let mut c = vec![0.0; nx * ny];
    let mut k = vec![false; nx * ny];
    map.export(&mut h, &mut c, &mut k).map_err(to_py_err)?;
    let d = PyDict::new(py);
    d.set_item("heights", PyArray1::from_vec(py, h).reshape([ny, nx])?)?;
    d.set_item("confidence", PyArray1::from_vec(py, c).reshape([ny, nx])?)?;
    d.set_item("known", PyArray1::from_vec(py, k).reshape([ny, nx])?)?;
    let (x0, y0) = map.origin();
    d.set_item("x0", x0)?;
    d.set_item("y0", y0)?;
    d.set_item("resolution", map.resolution())?;
    Ok(d)
}

fn hazard_dict<'py>(
    py: Python<'py>,
    map: &TerrainMap,
    position: [f64; 2],
    direction: [f64; 2],
    plane: &Plane,
    cfg: &HazardConfig,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let h = core_find_hazard(
        map,
        Vector2::from(position),
        Vector2::from(direction),
        plane,
        cfg,
    )
    .map_err(to_py_err)?;
    h.map(|h| {
        let d = PyDict::new(py);
        d.set_item("s", PyArray1::from_slice(py, h.s.as_slice()))?;
        d.set_item("s_prime", PyArray1::from_slice(py, h.s_prime.as_slice()))?;
        d.set_item("distance", h.distance)?;
        Ok(d)
    })
    .transpose()
}

/// The hazard search's parameters: each argument left at None keeps the core's default.
fn hazard_config(
    h_thr: Option<f64>,
    l_min: Option<f64>,
    l_max: Option<f64>,
    theta_thr: Option<f64>,
    half_width: Option<f64>,
) -> PyResult<HazardConfig> {
    let d = HazardConfig::default();
    let cfg = HazardConfig {
        h_thr: h_thr.unwrap_or(d.h_thr),
        l_min: l_min.unwrap_or(d.l_min),
        l_max: l_max.unwrap_or(d.l_max),
        theta_thr: theta_thr.unwrap_or(d.theta_thr),
        half_width: half_width.unwrap_or(d.half_width),
    };
    cfg.validate().map_err(config_err)?;
    Ok(cfg)
}

/// State estimator: contact + 18-state Kalman filter + terrain map (see the stub for arguments).
#[pyclass(name = "Estimator", module = "proprio_safe._core")]
pub struct PyEstimator {
    inner: StateEstimator,
}

#[pymethods]
impl PyEstimator {
    /// `config`: the controller's nested configuration dict; the estimator reads its `contact`
    /// and `estimator` tables.
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(Self {
            inner: build_from_py(config, |c| StateEstimator::new(c.estimator))?,
        })
    }

    /// Restart at `position` with `quaternion` (w, x, y, z) and feet `foot_pos_body` (4, 3).
    fn reset(
        &mut self,
        position: Array1<'_>,
        quaternion: Array1<'_>,
        foot_pos_body: Array2<'_>,
    ) -> PyResult<()> {
        let p = fixed::<3>("position", &position)?;
        let q = fixed::<4>("quaternion", &quaternion)?;
        let feet = feet4("foot_pos_body", &foot_pos_body)?;
        self.inner
            .reset(Vector3::from(p), q, &feet)
            .map_err(to_py_err)
    }

    /// One tick; `scheduled_swing` (4 bools, default none) are the legs the controller swings,
    /// `foot_roll_velocity` (4 x 3, world, m/s, default zeros) the feet's rolling velocities.
    /// Returns the estimate.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (quaternion, gyro, accel, foot_pos_body, foot_vel_body, foot_force, dt, scheduled_swing=None, foot_roll_velocity=None))]
    fn step(
        &mut self,
        quaternion: Array1<'_>,
        gyro: Array1<'_>,
        accel: Array1<'_>,
        foot_pos_body: Array2<'_>,
        foot_vel_body: Array2<'_>,
        foot_force: Array1<'_>,
        dt: f64,
        scheduled_swing: Option<[bool; 4]>,
        foot_roll_velocity: Option<Array2<'_>>,
    ) -> PyResult<PyEstimate> {
        let foot_roll_velocity = match foot_roll_velocity {
            Some(a) => feet4("foot_roll_velocity", &a)?,
            None => [Vector3::zeros(); 4],
        };
        let input = EstimatorInput {
            quaternion: fixed::<4>("quaternion", &quaternion)?,
            gyro: Vector3::from(fixed::<3>("gyro", &gyro)?),
            accel: Vector3::from(fixed::<3>("accel", &accel)?),
            foot_pos_body: feet4("foot_pos_body", &foot_pos_body)?,
            foot_vel_body: feet4("foot_vel_body", &foot_vel_body)?,
            foot_roll_velocity,
            foot_force: fixed::<4>("foot_force", &foot_force)?,
            scheduled_swing: scheduled_swing.unwrap_or([false; 4]),
            dt,
        };
        self.inner.step(&input).map_err(to_py_err)?;
        Ok(self.output())
    }

    /// The last estimate (the same object `step` returns).
    fn output(&self) -> PyEstimate {
        PyEstimate {
            o: *self.inner.output(),
        }
    }

    /// The map of the active method as arrays.
    fn map_arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        map_dict(py, self.inner.map())
    }

    /// Height of the known map cell at (x, y), or None.
    fn map_height_at(&self, x: f64, y: f64) -> Option<f64> {
        self.inner.map().height_at(x, y)
    }

    /// Hazard ahead of the current position along `direction` (xy), on the current plane.
    #[pyo3(signature = (direction, h_thr = None, l_min = None, l_max = None, theta_thr = None, half_width = None))]
    #[allow(clippy::too_many_arguments)]
    fn find_hazard<'py>(
        &self,
        py: Python<'py>,
        direction: Array1<'_>,
        h_thr: Option<f64>,
        l_min: Option<f64>,
        l_max: Option<f64>,
        theta_thr: Option<f64>,
        half_width: Option<f64>,
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        let cfg = hazard_config(h_thr, l_min, l_max, theta_thr, half_width)?;
        let o = self.inner.output();
        hazard_dict(
            py,
            self.inner.map(),
            [o.position.x, o.position.y],
            fixed::<2>("direction", &direction)?,
            &o.plane,
            &cfg,
        )
    }
}

/// Standalone terrain estimator (map method + footholds + support plane), for tests and tools.
#[pyclass(name = "TerrainMap", module = "proprio_safe._core")]
pub struct PyTerrainMap {
    inner: TerrainEstimator,
}

#[pymethods]
impl PyTerrainMap {
    /// `config`: the controller's nested configuration dict; the map reads the terrain keys
    /// of its `estimator` table (`map_method`, `resolution`, `map_size`, `foot_radius`).
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(Self {
            inner: build_from_py(config, |c| TerrainEstimator::new(&c.estimator.terrain()))?,
        })
    }

    /// Scroll the window so that it keeps (x, y) well inside.
    fn recentre(&mut self, x: f64, y: f64) {
        self.inner.recentre(x, y);
    }

    /// One update from foot centres `feet` (4, 3), world, and contact probabilities `prob` (4).
    fn update(&mut self, feet: Array2<'_>, prob: Array1<'_>) -> PyResult<()> {
        let f = feet4("feet", &feet)?;
        let p = fixed::<4>("prob", &prob)?;
        self.inner.update(&f, &p).map_err(to_py_err)
    }

    /// Support plane under a body at `base_xy` with heading `yaw`; `feet`/`contact` are the fallback.
    #[pyo3(signature = (base_xy, yaw = 0.0, feet = None, contact = None))]
    fn fit_plane<'py>(
        &self,
        py: Python<'py>,
        base_xy: Array1<'_>,
        yaw: f64,
        feet: Option<Array2<'_>>,
        contact: Option<Vec<bool>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let b = fixed::<2>("base_xy", &base_xy)?;
        let f = match feet {
            Some(a) => feet4("feet", &a)?,
            None => self.inner.footholds().position,
        };
        let c = match contact {
            Some(v) => bools4("contact", &v)?,
            None => self.inner.footholds().valid,
        };
        let est = self.inner.support_plane((b[0], b[1]), yaw, &f, &c);
        let d = PyDict::new(py);
        d.set_item(
            "normal",
            PyArray1::from_slice(py, est.plane.normal.as_slice()),
        )?;
        d.set_item("d", est.plane.d)?;
        d.set_item("cells", est.cells)?;
        d.set_item("from_map", est.from_map)?;
        Ok(d)
    }

    /// The map as arrays.
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        map_dict(py, self.inner.map())
    }

    /// Height of the known cell at (x, y), or None.
    fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        self.inner.map().height_at(x, y)
    }

    /// Number of known cells.
    #[getter]
    fn known_count(&self) -> usize {
        self.inner.map().known_count()
    }

    /// Cell side, m.
    #[getter]
    fn resolution(&self) -> f64 {
        self.inner.map().resolution()
    }
}

/// Hazard search in a `TerrainMap` or an `Estimator`'s map (see the stub).
#[pyfunction]
#[pyo3(signature = (terrain_map, position, direction, plane_normal, plane_d, h_thr = None, l_min = None, l_max = None, theta_thr = None, half_width = None))]
#[allow(clippy::too_many_arguments)]
fn find_hazard<'py>(
    py: Python<'py>,
    terrain_map: &Bound<'py, PyAny>,
    position: Array1<'_>,
    direction: Array1<'_>,
    plane_normal: Array1<'_>,
    plane_d: f64,
    h_thr: Option<f64>,
    l_min: Option<f64>,
    l_max: Option<f64>,
    theta_thr: Option<f64>,
    half_width: Option<f64>,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let cfg = hazard_config(h_thr, l_min, l_max, theta_thr, half_width)?;
    let plane = Plane::from_coefficients(
        Vector3::from(fixed::<3>("plane_normal", &plane_normal)?),
        plane_d,
    )
    .map_err(to_py_err)?;
    let position = fixed::<2>("position", &position)?;
    let direction = fixed::<2>("direction", &direction)?;
    if let Ok(t) = terrain_map.cast::<PyTerrainMap>() {
        let t = t.borrow();
        return hazard_dict(py, t.inner.map(), position, direction, &plane, &cfg);
    }
    if let Ok(e) = terrain_map.cast::<PyEstimator>() {
        let e = e.borrow();
        return hazard_dict(py, e.inner.map(), position, direction, &plane, &cfg);
    }
    Err(input_err(
        "terrain_map: expected a TerrainMap or an Estimator".into(),
    ))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyEstimator>()?;
    m.add_class::<PyTerrainMap>()?;
    m.add_function(wrap_pyfunction!(find_hazard, m)?)?;
    Ok(())
}
