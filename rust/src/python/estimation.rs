//! Bindings of terrain, contact and state estimation: `Estimator`, `TerrainMap`, `find_hazard`.
//! Conversion only: arrays in, the core's structs, dicts of arrays out.

use nalgebra::{Vector2, Vector3};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::{bools4, feet4, fixed, Array1, Array2};
use super::{config_err_msg, input_err, to_py_err};
use crate::contact::ContactSource;
use crate::estimator::{EstimatorConfig, EstimatorInput, EstimatorMode, StateEstimator};
use crate::terrain::{
    find_hazard as core_find_hazard, HazardConfig, MapMethod, TerrainConfig, TerrainEstimator,
    TerrainMap,
};
use crate::Plane;

fn parse_method(s: &str) -> PyResult<MapMethod> {
    match s {
        "fusion" => Ok(MapMethod::Fusion),
        "point" => Ok(MapMethod::PointUpdate),
        "local-slope" => Ok(MapMethod::LocalSlope),
        _ => Err(config_err_msg(format!(
            "map_method: {s:?}, expected \"fusion\", \"point\" or \"local-slope\""
        ))),
    }
}

/// Writes the terrain keyword arguments into `cfg`; returns false for a name it does not know.
fn set_terrain(cfg: &mut TerrainConfig, key: &str, v: f64) -> PyResult<bool> {
    let field = match key {
        "map_length" => {
            cfg.map.length_x = v;
            cfg.map.length_y = v;
            return Ok(true);
        }
        "min_plane_cells" => {
            if !(v.fract() == 0.0 && (0.0..=1e6).contains(&v)) {
                return Err(config_err_msg(format!(
                    "min_plane_cells: {v}, expected a whole number >= 3"
                )));
            }
            cfg.plane.min_cells = v as usize;
            return Ok(true);
        }
        "recentre_distance" => &mut cfg.map.recentre_distance,
        "foot_radius" => &mut cfg.foot_radius,
        "foothold_min_prob" => &mut cfg.foothold_min_prob,
        "confidence_cap" => &mut cfg.fusion.confidence_cap,
        "min_triangle_area" => &mut cfg.fusion.min_area,
        "min_triangle_confidence" => &mut cfg.fusion.min_confidence,
        "inpaint_radius" => &mut cfg.point_update.inpaint_radius,
        "mean_radius" => &mut cfg.point_update.mean_radius,
        "slope_alpha" => &mut cfg.local_slope.alpha,
        "footprint_length" => &mut cfg.plane.footprint_length,
        "footprint_width" => &mut cfg.plane.footprint_width,
        _ => return Ok(false),
    };
    *field = v;
    Ok(true)
}

/// Writes the contact / noise / outlier keyword arguments into `cfg`; false for an unknown name.
fn set_estimator(cfg: &mut EstimatorConfig, key: &str, v: f64) -> bool {
    let c = &mut cfg.contact;
    let n = &mut cfg.noise;
    let o = &mut cfg.outliers;
    let field = match key {
        "k_pos" => &mut c.k_pos,
        "k_force" => &mut c.k_force,
        "sigma_pos" => &mut c.sigma_pos,
        "p_mid" => &mut c.p_mid,
        "sigma_force" => &mut c.sigma_force,
        "f_mid" => &mut c.f_mid,
        "force_scale" => &mut c.force_scale,
        "on_threshold" => &mut c.on_threshold,
        "off_threshold" => &mut c.off_threshold,
        "force_only_threshold" => &mut c.force_only_threshold,
        "q_position" => &mut n.q_position,
        "q_velocity" => &mut n.q_velocity,
        "q_foot_stance" => &mut n.q_foot_stance,
        "q_foot_swing" => &mut n.q_foot_swing,
        "r_foot_position" => &mut n.r_foot_position,
        "r_velocity" => &mut n.r_velocity,
        "r_foot_height" => &mut n.r_foot_height,
        "swing_inflation" => &mut n.swing_inflation,
        "leg_velocity_gate" => &mut o.leg_velocity_gate,
        "touchdown_ramp_s" => &mut cfg.stance.touchdown_ramp_s,
        "max_accel" => &mut o.max_accel,
        "max_gyro" => &mut o.max_gyro,
        "max_foot_force" => &mut o.max_foot_force,
        "dt_max" => &mut o.dt_max,
        _ => return false,
    };
    *field = v;
    true
}

fn unknown_key(key: &str) -> PyErr {
    config_err_msg(format!(
        "unknown keyword argument {key:?} (see the _core.pyi stub)"
    ))
}

fn plane_tuple<'py>(py: Python<'py>, p: &Plane) -> (Bound<'py, PyArray1<f64>>, f64) {
    (PyArray1::from_slice(py, p.normal.as_slice()), p.d)
}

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
    cfg.validate().map_err(super::config_err)?;
    Ok(cfg)
}

/// State estimator: contact + 18-state Kalman filter + terrain map (see the stub for arguments).
#[pyclass(name = "Estimator", module = "proprio_safe._core")]
pub struct PyEstimator {
    inner: StateEstimator,
}

#[pymethods]
impl PyEstimator {
    #[new]
    #[pyo3(signature = (mode = "coupled", map_method = "fusion", resolution = 0.05, contact_source = None, **kwargs))]
    fn new(
        mode: &str,
        map_method: &str,
        resolution: f64,
        contact_source: Option<&str>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let mode = match mode {
            "coupled" => EstimatorMode::Coupled,
            "decoupled" => EstimatorMode::Decoupled,
            _ => {
                return Err(config_err_msg(format!(
                    "mode: {mode:?}, expected \"coupled\" or \"decoupled\""
                )))
            }
        };
        let mut cfg = EstimatorConfig::new(mode, parse_method(map_method)?);
        cfg.map.resolution = resolution;
        match contact_source {
            None => {}
            Some("fused") => cfg.contact.source = ContactSource::Fused,
            Some("force-only") => cfg.contact.source = ContactSource::ForceOnly,
            Some(s) => {
                return Err(config_err_msg(format!(
                    "contact_source: {s:?}, expected \"fused\" or \"force-only\""
                )))
            }
        }
        if let Some(kw) = kwargs {
            let mut terrain = cfg.terrain();
            for (k, v) in kw.iter() {
                let key: String = k.extract()?;
                let v: f64 = v.extract()?;
                if !(set_terrain(&mut terrain, &key, v)? || set_estimator(&mut cfg, &key, v)) {
                    return Err(unknown_key(&key));
                }
            }
            cfg.map = terrain.map;
            cfg.fusion = terrain.fusion;
            cfg.point_update = terrain.point_update;
            cfg.local_slope = terrain.local_slope;
            cfg.plane = terrain.plane;
            cfg.foot_radius = terrain.foot_radius;
            cfg.foothold_min_prob = terrain.foothold_min_prob;
        }
        Ok(Self {
            inner: StateEstimator::new(cfg).map_err(to_py_err)?,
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
    /// Returns the estimate as a dict.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (quaternion, gyro, accel, foot_pos_body, foot_vel_body, foot_force, dt, scheduled_swing=None, foot_roll_velocity=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        quaternion: Array1<'_>,
        gyro: Array1<'_>,
        accel: Array1<'_>,
        foot_pos_body: Array2<'_>,
        foot_vel_body: Array2<'_>,
        foot_force: Array1<'_>,
        dt: f64,
        scheduled_swing: Option<[bool; 4]>,
        foot_roll_velocity: Option<Array2<'_>>,
    ) -> PyResult<Bound<'py, PyDict>> {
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
        self.output(py)
    }

    /// The last estimate as a dict (same keys as `step`).
    fn output<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let o = self.inner.output();
        let d = PyDict::new(py);
        d.set_item("position", PyArray1::from_slice(py, o.position.as_slice()))?;
        d.set_item("velocity", PyArray1::from_slice(py, o.velocity.as_slice()))?;
        let r: Vec<f64> = (0..9).map(|k| o.rotation[(k / 3, k % 3)]).collect();
        d.set_item("rotation", PyArray1::from_vec(py, r).reshape([3, 3])?)?;
        d.set_item(
            "omega_world",
            PyArray1::from_slice(py, o.omega_world.as_slice()),
        )?;
        let f: Vec<f64> = o
            .foot_pos_world
            .iter()
            .flat_map(|v| v.iter().copied())
            .collect();
        d.set_item("foot_pos_world", PyArray1::from_vec(py, f).reshape([4, 3])?)?;
        d.set_item("contact_prob", PyArray1::from_slice(py, &o.contact_prob))?;
        d.set_item("contact", PyArray1::from_slice(py, &o.contact))?;
        d.set_item("plane", plane_tuple(py, &o.plane))?;
        d.set_item("plane_cells", o.plane_cells)?;
        d.set_item("plane_from_map", o.plane_from_map)?;
        d.set_item("rejected_inputs", o.rejected_inputs)?;
        d.set_item("stale_imu_samples", o.stale_imu_samples)?;
        d.set_item("sole_sink", o.sole_sink)?;
        Ok(d)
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
    #[new]
    #[pyo3(signature = (method = "fusion", resolution = 0.05, **kwargs))]
    fn new(method: &str, resolution: f64, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut cfg = TerrainConfig {
            method: parse_method(method)?,
            ..TerrainConfig::default()
        };
        cfg.map.resolution = resolution;
        if let Some(kw) = kwargs {
            for (k, v) in kw.iter() {
                let key: String = k.extract()?;
                if !set_terrain(&mut cfg, &key, v.extract()?)? {
                    return Err(unknown_key(&key));
                }
            }
        }
        Ok(Self {
            inner: TerrainEstimator::new(&cfg).map_err(to_py_err)?,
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
