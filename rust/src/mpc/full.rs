//! The full formulation's QP (one fixed pattern, [`super::layout`]) with its solver: the default
//! of d103821, and the rescue of the reduced formulations when one of their solves fails.

use nalgebra::{Matrix3, SVector, Vector3};

use clarabel::solver::SolverStatus;

use super::assemble;
use super::config::MpcConfig;
use super::input::MpcInput;
use super::layout::{Layout, LEGS, NX};
use super::qp::Qp;
use super::srb::Vec12;
use crate::error::Result;

/// Layout and solver of the full formulation.
pub struct FullQp {
    pub layout: Layout,
    pub qp: Box<Qp>,
}

impl FullQp {
    /// Builds the pattern for `cfg.horizon` and sets the solver up on `nominal` (the instance
    /// the equilibration is computed from). Allocates.
    pub fn new(
        cfg: &MpcConfig,
        inv_inertia_body: &Matrix3<f64>,
        nominal: &MpcInput,
    ) -> Result<Self> {
        let layout = Layout::new(cfg.horizon);
        let p = layout.cost_matrix(&cfg.q_weights, cfg.r_weight, cfg.slack_quadratic);
        let mut a = layout.a_pattern.clone();
        let mut q = vec![0.0; layout.n_var()];
        let mut b = vec![0.0; layout.n_rows()];
        assemble::write(
            &layout,
            cfg,
            inv_inertia_body,
            nominal,
            &mut q,
            &mut a.nzval,
            &mut b,
        );
        let qp = Qp::new(cfg, p, a, q, b, layout.n_eq(), layout.n_ineq())?;
        Ok(Self {
            layout,
            qp: Box::new(qp),
        })
    }

    /// Writes `input` (validated) into the solver. No allocation.
    pub fn update(
        &mut self,
        cfg: &MpcConfig,
        inv_inertia_body: &Matrix3<f64>,
        input: &MpcInput,
    ) -> Result<()> {
        let qp = &mut self.qp;
        assemble::write(
            &self.layout,
            cfg,
            inv_inertia_body,
            input,
            &mut qp.q,
            &mut qp.a.nzval,
            &mut qp.b,
        );
        qp.push_update(false)
    }

    pub fn solve(&mut self) -> (SolverStatus, u32) {
        self.qp.solve()
    }

    /// Writes the force plan (exact zeros for swing legs) and the predicted states (shifted
    /// back) of the last solve and returns its largest slack; `None` (nothing written) if the
    /// solution is not finite.
    pub fn read_solution(
        &self,
        input: &MpcInput,
        plan: &mut [[Vector3<f64>; 4]],
        predicted: &mut [Vec12],
    ) -> Option<f64> {
        let (layout, x) = (&self.layout, self.qp.x());
        if !x.iter().all(|v| v.is_finite()) {
            return None;
        }
        for (k, p) in plan.iter_mut().enumerate() {
            for (leg, f) in p.iter_mut().enumerate().take(LEGS) {
                let i = layout.var_u(k, leg, 0);
                // Swing forces are pinned to zero by equality rows; report exact zeros.
                *f = if input.contact[k][leg] {
                    Vector3::new(x[i], x[i + 1], x[i + 2])
                } else {
                    Vector3::zeros()
                };
            }
        }
        let shift = assemble::origin_shift(input);
        for (k, pred) in predicted.iter_mut().enumerate() {
            let i = layout.var_x(k + 1, 0);
            *pred = SVector::<f64, NX>::from_column_slice(&x[i..i + NX]) + shift;
        }
        Some(self.last_max_slack())
    }

    /// Largest slack of the last iterate.
    pub fn last_max_slack(&self) -> f64 {
        self.qp.x()[self.layout.first_slack()..]
            .iter()
            .copied()
            .fold(0.0, f64::max)
    }
}
