//! Python binding of the MPC: conversions only.

use nalgebra::{Matrix3, SVector, Vector2, Vector3};
use numpy::{AllowTypeChange, PyArray1, PyArrayLike2, PyArrayLike3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::{shape_error, Array1, Array2};
use super::to_py_err;
use crate::mpc::{
    CbfConfig, CscParts, GlobalCbfInput, LocalCbfInput, Mpc, MpcConfig, MpcFormulation,
};
use crate::Plane;

/// Convex single-rigid-body MPC with global and local CBF rows (see `_core.pyi`).
#[pyclass(name = "Mpc", module = "proprio_safe._core")]
pub struct PyMpc {
    inner: Mpc,
}

#[pymethods]
impl PyMpc {
    #[new]
    #[pyo3(signature = (
        horizon=None, dt=None, q_weights=None, r_weight=None, mass=None, inertia=None, mu=None,
        f_min=None, f_max=None, gamma=None, alpha_global=None, alpha_local=None,
        delta_pitch=None, delta_roll=None, global_cbf=None, local_cbf=None, slack_linear=None,
        slack_quadratic=None, tol=None, max_iter=None, formulation=None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        horizon: Option<usize>,
        dt: Option<f64>,
        q_weights: Option<[f64; 12]>,
        r_weight: Option<f64>,
        mass: Option<f64>,
        inertia: Option<Array2<'_>>,
        mu: Option<f64>,
        f_min: Option<f64>,
        f_max: Option<f64>,
        gamma: Option<f64>,
        alpha_global: Option<f64>,
        alpha_local: Option<f64>,
        delta_pitch: Option<f64>,
        delta_roll: Option<f64>,
        global_cbf: Option<bool>,
        local_cbf: Option<bool>,
        slack_linear: Option<f64>,
        slack_quadratic: Option<f64>,
        tol: Option<f64>,
        max_iter: Option<u32>,
        formulation: Option<&str>,
    ) -> PyResult<Self> {
        let formulation = match formulation {
            None => MpcConfig::default().formulation,
            Some(name) => MpcFormulation::from_name(name).map_err(to_py_err)?,
        };
        let d = MpcConfig::default();
        let dc = CbfConfig::default();
        let inertia = match inertia {
            None => d.inertia,
            Some(a) => {
                let a = a.as_array();
                if a.shape() != [3, 3] {
                    return Err(shape_error("inertia", a.shape(), "(3, 3)"));
                }
                Matrix3::from_fn(|r, c| a[[r, c]])
            }
        };
        let cfg = MpcConfig {
            horizon: horizon.unwrap_or(d.horizon),
            dt: dt.unwrap_or(d.dt),
            q_weights: q_weights.unwrap_or(d.q_weights),
            r_weight: r_weight.unwrap_or(d.r_weight),
            mass: mass.unwrap_or(d.mass),
            inertia,
            mu: mu.unwrap_or(d.mu),
            f_min: f_min.unwrap_or(d.f_min),
            f_max: f_max.unwrap_or(d.f_max),
            cbf: CbfConfig {
                global_enabled: global_cbf.unwrap_or(dc.global_enabled),
                local_enabled: local_cbf.unwrap_or(dc.local_enabled),
                gamma: gamma.unwrap_or(dc.gamma),
                alpha_global: alpha_global.unwrap_or(dc.alpha_global),
                alpha_local: alpha_local.unwrap_or(dc.alpha_local),
                delta_pitch: delta_pitch.unwrap_or(dc.delta_pitch),
                delta_roll: delta_roll.unwrap_or(dc.delta_roll),
            },
            slack_linear: slack_linear.unwrap_or(d.slack_linear),
            slack_quadratic: slack_quadratic.unwrap_or(d.slack_quadratic),
            tol: tol.unwrap_or(d.tol),
            max_iter: max_iter.unwrap_or(d.max_iter),
            formulation,
        };
        Ok(Self {
            inner: Mpc::new(cfg).map_err(to_py_err)?,
        })
    }

    /// The effective configuration as a dict (same keys as the constructor).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.inner.config();
        let d = PyDict::new(py);
        d.set_item("horizon", c.horizon)?;
        d.set_item("dt", c.dt)?;
        d.set_item("q_weights", PyArray1::from_slice(py, &c.q_weights))?;
        d.set_item("r_weight", c.r_weight)?;
        d.set_item("mass", c.mass)?;
        let inertia = PyArray1::from_slice(py, c.inertia.transpose().as_slice()).reshape([3, 3])?;
        d.set_item("inertia", inertia)?;
        d.set_item("mu", c.mu)?;
        d.set_item("f_min", c.f_min)?;
        d.set_item("f_max", c.f_max)?;
        d.set_item("gamma", c.cbf.gamma)?;
        d.set_item("alpha_global", c.cbf.alpha_global)?;
        d.set_item("alpha_local", c.cbf.alpha_local)?;
        d.set_item("delta_pitch", c.cbf.delta_pitch)?;
        d.set_item("delta_roll", c.cbf.delta_roll)?;
        d.set_item("global_cbf", c.cbf.global_enabled)?;
        d.set_item("local_cbf", c.cbf.local_enabled)?;
        d.set_item("slack_linear", c.slack_linear)?;
        d.set_item("slack_quadratic", c.slack_quadratic)?;
        d.set_item("tol", c.tol)?;
        d.set_item("max_iter", c.max_iter)?;
        d.set_item("formulation", c.formulation.name())?;
        Ok(d)
    }

    #[pyo3(signature = (x0, x_ref, foot_lever, contact, plane_normal, plane_d, hazard=None, slope=None))]
    #[allow(clippy::too_many_arguments)]
    fn solve<'py>(
        &mut self,
        py: Python<'py>,
        x0: Array1<'py>,
        x_ref: Array2<'py>,
        foot_lever: PyArrayLike3<'py, f64, AllowTypeChange>,
        contact: PyArrayLike2<'py, bool, AllowTypeChange>,
        plane_normal: [f64; 3],
        plane_d: f64,
        hazard: Option<([f64; 2], [f64; 2])>,
        slope: Option<(f64, f64)>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.inner.config().horizon;
        let (x0, x_ref) = (x0.as_array(), x_ref.as_array());
        let (foot_lever, contact) = (foot_lever.as_array(), contact.as_array());
        if x0.shape() != [12] {
            return Err(shape_error("x0", x0.shape(), "(12,)"));
        }
        if x_ref.shape() != [n, 12] {
            return Err(shape_error("x_ref", x_ref.shape(), &format!("({n}, 12)")));
        }
        if foot_lever.shape() != [n, 4, 3] {
            let expected = format!("({n}, 4, 3)");
            return Err(shape_error("foot_lever", foot_lever.shape(), &expected));
        }
        if contact.shape() != [n, 4] {
            return Err(shape_error(
                "contact",
                contact.shape(),
                &format!("({n}, 4)"),
            ));
        }
        let plane =
            Plane::from_coefficients(Vector3::from(plane_normal), plane_d).map_err(to_py_err)?;
        let input = self.inner.input_mut();
        input.x0 = SVector::from_fn(|j, _| x0[j]);
        for k in 0..n {
            input.x_ref[k] = SVector::from_fn(|j, _| x_ref[[k, j]]);
            for leg in 0..4 {
                input.foot_lever[k][leg] = Vector3::from_fn(|j, _| foot_lever[[k, leg, j]]);
                input.contact[k][leg] = contact[[k, leg]];
            }
        }
        input.plane = plane;
        input.hazard = hazard.map(|(d, s)| GlobalCbfInput {
            direction_xy: Vector2::from(d),
            boundary_point_xy: Vector2::from(s),
        });
        input.slope = slope.map(|(pitch, roll)| LocalCbfInput { pitch, roll });
        let mpc = &mut self.inner;
        py.detach(|| mpc.solve().map(|_| ())).map_err(to_py_err)?;
        let out = self.inner.output();
        let d = PyDict::new(py);
        let forces: Vec<f64> = out.forces.iter().flat_map(|f| f.iter().copied()).collect();
        d.set_item("forces", PyArray1::from_vec(py, forces).reshape([4, 3])?)?;
        let plan: Vec<f64> = out
            .force_plan
            .iter()
            .flat_map(|p| p.iter().flat_map(|f| f.iter().copied()))
            .collect();
        d.set_item(
            "force_plan",
            PyArray1::from_vec(py, plan).reshape([n, 4, 3])?,
        )?;
        d.set_item("status", out.status.to_string())?;
        d.set_item("relaxed", out.relaxed)?;
        d.set_item("max_slack", out.max_slack)?;
        d.set_item("iterations", out.iterations)?;
        d.set_item("solve_time_s", out.solve_time_s)?;
        let predicted: Vec<f64> = out
            .predicted
            .iter()
            .flat_map(|x| x.iter().copied())
            .collect();
        d.set_item(
            "predicted",
            PyArray1::from_vec(py, predicted).reshape([n, 12])?,
        )?;
        Ok(d)
    }

    /// The QP of the last solve: {"P", "A": {"data", "indices", "indptr", "shape"}, "q", "b",
    /// "zero_cone", "nonneg_cone"}.
    fn qp_data<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let qp = self.inner.qp_data();
        let csc = |m: &CscParts| -> PyResult<Bound<'py, PyDict>> {
            let d = PyDict::new(py);
            d.set_item("data", PyArray1::from_slice(py, &m.nzval))?;
            let to_i64 = |v: &[usize]| v.iter().map(|&i| i as i64).collect::<Vec<i64>>();
            d.set_item("indices", PyArray1::from_vec(py, to_i64(&m.rowval)))?;
            d.set_item("indptr", PyArray1::from_vec(py, to_i64(&m.colptr)))?;
            d.set_item("shape", (m.nrows, m.ncols))?;
            Ok(d)
        };
        let d = PyDict::new(py);
        d.set_item("P", csc(&qp.p)?)?;
        d.set_item("q", PyArray1::from_slice(py, &qp.q))?;
        d.set_item("A", csc(&qp.a)?)?;
        d.set_item("b", PyArray1::from_slice(py, &qp.b))?;
        d.set_item("zero_cone", qp.zero_cone)?;
        d.set_item("nonneg_cone", qp.nonneg_cone)?;
        Ok(d)
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMpc>()
}
