//! Python binding of the MPC: conversions only; the configuration crosses as the controller's
//! nested dict through the schema (`python::config`).

use nalgebra::{SVector, Vector2, Vector3};
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLike2, PyArrayLike3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::{shape_error, Array1, Array2};
use super::config::{build_from_py, config_to_py};
use super::to_py_err;
use crate::controller::ControllerConfig;
use crate::mpc::{CscParts, GlobalCbfInput, LocalCbfInput, Mpc};
use crate::Plane;

/// Convex single-rigid-body MPC with global and local CBF rows (see `_core.pyi`).
#[pyclass(name = "Mpc", module = "proprio_safe._core")]
pub struct PyMpc {
    inner: Mpc,
    /// The configuration it was built from (`config()` gives it back in the schema's keys).
    cfg: ControllerConfig,
}

#[pymethods]
impl PyMpc {
    /// `config`: the controller's nested configuration dict (`Controller`'s); the MPC reads
    /// its `mpc` table, the CBF keys of `safety` and the top-level `mass`.
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let (inner, cfg) = build_from_py(config, |c| Ok((Mpc::new(c.mpc.clone())?, c)))?;
        Ok(Self { inner, cfg })
    }

    /// The configuration as the full nested dict (the keys the constructor takes).
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        config_to_py(py, &self.cfg)
    }

    /// Body-frame inertia of the model about the centre of mass (3, 3), kg m^2 (the robot
    /// model's composite at the home pose; not a configuration key).
    #[getter]
    fn inertia<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let i = self.inner.config().inertia;
        PyArray1::from_slice(py, i.transpose().as_slice()).reshape([3, 3])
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
        d.set_item("from_active_set", out.from_active_set)?;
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
