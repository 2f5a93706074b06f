//! Clarabel setup (once), in-place data updates and the solve call.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use super::active_set::ActiveSet;
use super::config::MpcConfig;
use crate::error::{Error, Result};

/// Static KKT regularisation. Clarabel's default 1e-8 is of the order of the force curvature 2R
/// after its cost scaling (about 1.6e-8 with R = 1e-5 and the slack penalties), so it needed
/// iterative refinement to undo; 1e-10 keeps the factorisation close to the true KKT matrix.
/// Measured on seeded instances against a tight reference: equal or better force accuracy
/// without refinement, about 35 % less time per solve, no failed solve.
pub const STATIC_REGULARIZATION: f64 = 1e-10;

/// Solver settings: no printing (it allocates), no presolve (it would forbid data updates),
/// equilibration on (computed once at setup from a nominal instance), direct QDLDL, small static
/// regularisation and no iterative refinement (see [`STATIC_REGULARIZATION`]).
pub fn settings(cfg: &MpcConfig) -> Result<DefaultSettings<f64>> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .equilibrate_enable(true)
        .input_sparse_dropzeros(false)
        .direct_solve_method("qdldl".to_string())
        .max_iter(cfg.max_iter)
        .tol_gap_abs(cfg.tol)
        .tol_gap_rel(cfg.tol)
        .tol_feas(cfg.tol)
        .static_regularization_constant(STATIC_REGULARIZATION)
        .iterative_refinement_enable(false)
        .build()
        .map_err(|e| Error::Solver {
            stage: "settings",
            detail: e.to_string(),
        })
}

/// The QP data buffers and the solver built on their fixed pattern.
pub struct Qp {
    pub p: CscMatrix<f64>,
    pub a: CscMatrix<f64>,
    pub q: Vec<f64>,
    pub b: Vec<f64>,
    solver: DefaultSolver<f64>,
    /// The predicted-active-set solve tried before clarabel's (`mpc.active_set`).
    active_set: Option<ActiveSet>,
    /// The last solution is the active-set solve's.
    accepted: bool,
}

impl Qp {
    /// Sets the solver up once on the pattern of `p` and `a`, whose rows are `n_eq` equalities
    /// followed by `n_ineq` inequalities. The values given are those the equilibration is
    /// computed from (once: later updates reuse it), so they should be typical of later instances.
    pub fn new(
        cfg: &MpcConfig,
        p: CscMatrix<f64>,
        a: CscMatrix<f64>,
        q: Vec<f64>,
        b: Vec<f64>,
        n_eq: usize,
        n_ineq: usize,
    ) -> Result<Self> {
        let mut cones = Vec::with_capacity(2);
        if n_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(n_eq));
        }
        if n_ineq > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(n_ineq));
        }
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings(cfg)?).map_err(|e| {
            Error::Solver {
                stage: "setup",
                detail: e.to_string(),
            }
        })?;
        if !solver.is_data_update_allowed() {
            return Err(Error::Solver {
                stage: "setup",
                detail: "clarabel does not allow in-place data updates for this problem".into(),
            });
        }
        let active_set = if cfg.active_set {
            Some(ActiveSet::new(&solver.data, n_eq, cfg.tol)?)
        } else {
            None
        };
        Ok(Self {
            p,
            a,
            q,
            b,
            solver,
            active_set,
            accepted: false,
        })
    }

    /// Copies q, A and b (same pattern) into the solver, and P too when `with_p`.
    pub fn push_update(&mut self, with_p: bool) -> Result<()> {
        let err = |e: clarabel::solver::DataUpdateError| Error::Solver {
            stage: "update",
            detail: e.to_string(),
        };
        if with_p {
            self.solver.update_P(&self.p.nzval).map_err(err)?;
        }
        self.solver.update_q(&self.q).map_err(err)?;
        self.solver.update_A(&self.a.nzval).map_err(err)?;
        self.solver.update_b(&self.b).map_err(err)?;
        Ok(())
    }

    /// Solves the current data: from the predicted active set when that gives the optimum
    /// (0 iterations, [`super::active_set`]), else by the interior-point method, whose solution
    /// then predicts the next active set.
    pub fn solve(&mut self) -> (SolverStatus, u32) {
        let data = &self.solver.data;
        if let Some(a) = &mut self.active_set {
            if a.try_solve(data, &data.equilibration.d) {
                self.accepted = true;
                return (SolverStatus::Solved, 0);
            }
        }
        self.accepted = false;
        self.solver.solve();
        let solution = &self.solver.solution;
        if let Some(a) = &mut self.active_set {
            if solution.status == SolverStatus::Solved {
                a.learn(&self.solver.variables);
            } else {
                a.forget();
            }
        }
        (solution.status, solution.iterations)
    }

    /// Primal solution of the last solve.
    pub fn x(&self) -> &[f64] {
        match &self.active_set {
            Some(a) if self.accepted => a.x(),
            _ => &self.solver.solution.x,
        }
    }

    /// Drops the predicted active set: the next solve is clarabel's.
    pub fn forget_active_set(&mut self) {
        if let Some(a) = &mut self.active_set {
            a.forget();
        }
    }

    /// The last solution is the predicted active set's.
    pub fn accepted(&self) -> bool {
        self.accepted
    }

    /// (accepted, rejected) active-set solves; (0, 0) when `mpc.active_set` is off.
    pub fn active_set_counts(&self) -> (u64, u64) {
        self.active_set.as_ref().map_or((0, 0), ActiveSet::counts)
    }
}

/// Short name of a clarabel status for reports.
pub fn status_name(s: SolverStatus) -> &'static str {
    match s {
        SolverStatus::Unsolved => "Unsolved",
        SolverStatus::Solved => "Solved",
        SolverStatus::PrimalInfeasible => "PrimalInfeasible",
        SolverStatus::DualInfeasible => "DualInfeasible",
        SolverStatus::AlmostSolved => "AlmostSolved",
        SolverStatus::AlmostPrimalInfeasible => "AlmostPrimalInfeasible",
        SolverStatus::AlmostDualInfeasible => "AlmostDualInfeasible",
        SolverStatus::MaxIterations => "MaxIterations",
        SolverStatus::MaxTime => "MaxTime",
        SolverStatus::NumericalError => "NumericalError",
        SolverStatus::InsufficientProgress => "InsufficientProgress",
        SolverStatus::CallbackTerminated => "CallbackTerminated",
    }
}

#[cfg(test)]
impl Qp {
    /// Replaces the settings of the built solver by those of `cfg` (to provoke failures in
    /// tests).
    pub fn set_settings_for_test(&mut self, cfg: &MpcConfig) {
        self.solver.update_settings(settings(cfg).unwrap()).unwrap();
    }
}
