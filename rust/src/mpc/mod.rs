//! Convex single-rigid-body MPC over ground reaction forces with global and local CBF rows
//! (paper Sec. IV, eq. MPC), solved by clarabel. The QP has a fixed sparsity pattern: it is set
//! up once in [`Mpc::new`] and every [`Mpc::solve`] only rewrites values in place.
//!
//! Modules: [`config`] parameters, [`input`] per-solve inputs, [`srb`] model and discretisation,
//! [`layout`] index maps and pattern, [`cbf`] barrier rows, [`friction`] pyramid rows,
//! [`assemble`] value writing, [`qp`] clarabel, [`output`] results.

pub mod assemble;
pub mod cbf;
pub mod config;
pub mod friction;
pub mod input;
pub mod layout;
pub mod output;
pub mod qp;
pub mod srb;

use std::time::Instant;

use nalgebra::{Matrix3, SVector, Vector2, Vector3};

pub use config::{CbfConfig, MpcConfig, GRAVITY};
pub use input::{GlobalCbfInput, LocalCbfInput, MpcInput};
pub use output::{CscParts, Fallback, MpcOutput, MpcStatus, QpData};

use crate::error::{Error, Result};
use layout::{Layout, NX};
use qp::Qp;

/// Slack above which a CBF row counts as relaxed.
pub const RELAXED_THRESHOLD: f64 = 1e-6;

/// The MPC: configuration, the preallocated input and output, and the solver.
pub struct Mpc {
    cfg: MpcConfig,
    inv_inertia_body: Matrix3<f64>,
    layout: Layout,
    qp: Qp,
    input: MpcInput,
    output: MpcOutput,
    last_good: Option<[Vector3<f64>; 4]>,
}

impl Mpc {
    /// Validates `cfg`, builds the pattern and sets clarabel up once on a nominal instance.
    pub fn new(cfg: MpcConfig) -> Result<Self> {
        cfg.validate()?;
        let inv_inertia_body = cfg.inertia.try_inverse().ok_or(Error::InvalidConfig {
            field: "mpc.inertia",
            reason: "inertia must be invertible",
        })?;
        let n = cfg.horizon;
        let layout = Layout::new(n);
        let p = layout.cost_matrix(&cfg.q_weights, cfg.r_weight, cfg.slack_quadratic);
        let mut a = layout.a_pattern.clone();
        let mut q = vec![0.0; layout.n_var()];
        let mut b = vec![0.0; layout.n_rows()];
        let nominal = nominal_input(n);
        assemble::write(
            &layout,
            &cfg,
            &inv_inertia_body,
            &nominal,
            &mut q,
            &mut a.nzval,
            &mut b,
        );
        let qp = Qp::new(&layout, &cfg, p, a, q, b)?;
        let mut output = MpcOutput::new(n);
        let input = MpcInput::new(n);
        output.predicted.fill(input.x0);
        Ok(Self {
            cfg,
            inv_inertia_body,
            layout,
            qp,
            input,
            output,
            last_good: None,
        })
    }

    /// The preallocated input (per-step vectors of length N); overwrite it before `solve()`.
    pub fn input_mut(&mut self) -> &mut MpcInput {
        &mut self.input
    }

    /// The current input.
    pub fn input(&self) -> &MpcInput {
        &self.input
    }

    pub fn config(&self) -> &MpcConfig {
        &self.cfg
    }

    /// The last output.
    pub fn output(&self) -> &MpcOutput {
        &self.output
    }

    /// Validates the input and writes it into the solver without solving. No heap allocation.
    pub fn update(&mut self) -> Result<()> {
        self.input.validate(self.layout.n)?;
        assemble::write(
            &self.layout,
            &self.cfg,
            &self.inv_inertia_body,
            &self.input,
            &mut self.qp.q,
            &mut self.qp.a.nzval,
            &mut self.qp.b,
        );
        self.qp.push_update()
    }

    /// Validates the input, updates the QP in place and solves it. A solver failure is not an
    /// error: the output is flagged in `status` and carries finite fallback forces.
    pub fn solve(&mut self) -> Result<&MpcOutput> {
        let start = Instant::now();
        self.update()?;
        let (status, iterations) = self.qp.solve();
        let solver_name = qp::status_name(status);
        let usable = matches!(
            status,
            clarabel::solver::SolverStatus::Solved | clarabel::solver::SolverStatus::AlmostSolved
        );
        let x = self.qp.x();
        let finite = x.iter().all(|v| v.is_finite());
        let slack = &x[self.layout.first_slack()..];
        let max_slack = slack.iter().copied().fold(0.0, f64::max);
        let out = &mut self.output;
        out.iterations = iterations;
        out.max_slack = max_slack;
        out.relaxed = max_slack > RELAXED_THRESHOLD;
        if usable && finite {
            for (k, step) in out.force_plan.iter_mut().enumerate() {
                let stance = self.input.contact[k];
                for (leg, f) in step.iter_mut().enumerate() {
                    let i = self.layout.var_u(k, leg, 0);
                    // The QP holds swing forces at zero only to its tolerance: make it exact.
                    *f = if stance[leg] {
                        Vector3::new(x[i], x[i + 1], x[i + 2])
                    } else {
                        Vector3::zeros()
                    };
                }
            }
            out.forces = out.force_plan[0];
            let shift = assemble::origin_shift(&self.input);
            for (k, pred) in out.predicted.iter_mut().enumerate() {
                let i = self.layout.var_x(k + 1, 0);
                *pred = SVector::<f64, NX>::from_column_slice(&x[i..i + NX]) + shift;
            }
            out.status = if status == clarabel::solver::SolverStatus::Solved {
                MpcStatus::Solved
            } else {
                MpcStatus::AlmostSolved
            };
            self.last_good = Some(out.forces);
        } else {
            let solver = if usable {
                "NonFiniteSolution"
            } else {
                solver_name
            };
            let fallback = self.apply_fallback();
            self.output.status = MpcStatus::Failed { solver, fallback };
        }
        self.output.solve_time_s = start.elapsed().as_secs_f64();
        Ok(&self.output)
    }

    /// Writes fallback forces into the output (see [`Fallback`]).
    fn apply_fallback(&mut self) -> Fallback {
        let stance = self.input.contact[0];
        let out = &mut self.output;
        if let Some(last) = self.last_good {
            for ((f, last), &on) in out.forces.iter_mut().zip(last).zip(&stance) {
                *f = if on { last } else { Vector3::zeros() };
            }
            return Fallback::LastGood;
        }
        let n_stance = stance.iter().filter(|&&s| s).count();
        let r = self.input.plane.rotation();
        for (f, &on) in out.forces.iter_mut().zip(&stance) {
            *f = if on {
                let weight = Vector3::new(0.0, 0.0, self.cfg.mass * GRAVITY / n_stance as f64);
                let fp = r.transpose() * weight;
                let fn_ = fp.z.clamp(self.cfg.f_min, self.cfg.f_max);
                let lim = self.cfg.mu * fn_;
                r * Vector3::new(fp.x.clamp(-lim, lim), fp.y.clamp(-lim, lim), fn_)
            } else {
                Vector3::zeros()
            };
        }
        Fallback::EqualLoad
    }

    /// The QP of the last solve (P upper-triangular CSC, q, A, b and the cone sizes), for
    /// comparison with a reference implementation. Allocates.
    pub fn qp_data(&self) -> QpData {
        let parts = |m: &clarabel::algebra::CscMatrix<f64>| CscParts {
            nrows: m.m,
            ncols: m.n,
            colptr: m.colptr.clone(),
            rowval: m.rowval.clone(),
            nzval: m.nzval.clone(),
        };
        QpData {
            p: parts(&self.qp.p),
            q: self.qp.q.clone(),
            a: parts(&self.qp.a),
            b: self.qp.b.clone(),
            zero_cone: self.layout.n_eq(),
            nonneg_cone: self.layout.n_ineq(),
        }
    }
}

/// Instance with every updatable entry at a typical non-zero magnitude (all legs in swing so the
/// swing coefficients are 1, nominal Go1 lever arms, hazard and slope active, yaw 45 deg so both
/// omega components appear in the local rows). Used only for clarabel's one-time equilibration.
fn nominal_input(n: usize) -> MpcInput {
    let mut input = MpcInput::new(n);
    let yaw = std::f64::consts::FRAC_PI_4;
    let mut x = SVector::<f64, NX>::zeros();
    x[2] = yaw;
    x[5] = 0.3;
    input.x0 = x;
    input.x_ref.fill(x);
    let levers = [(1.0, -1.0), (1.0, 1.0), (-1.0, -1.0), (-1.0, 1.0)]
        .map(|(sx, sy)| Vector3::new(0.19 * sx, 0.13 * sy, -0.28));
    input.foot_lever.fill(levers);
    input.contact.fill([false; 4]);
    let d = Vector2::new(1.0, 1.0).normalize();
    input.hazard = Some(GlobalCbfInput {
        direction_xy: d,
        boundary_point_xy: d,
    });
    input.slope = Some(LocalCbfInput {
        pitch: 0.1,
        roll: 0.1,
    });
    input
}

#[cfg(test)]
mod tests;
