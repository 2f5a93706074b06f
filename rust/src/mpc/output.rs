//! Results of a solve and the exported QP data.

use std::fmt;

use nalgebra::{SVector, Vector3};

/// What the solver returned, and what the forces are when it failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MpcStatus {
    /// `solve()` has not run yet.
    NotSolved,
    /// Clarabel status Solved.
    Solved,
    /// Clarabel status AlmostSolved (reduced tolerances met); the solution is used.
    AlmostSolved,
    /// Clarabel returned `solver` (its status name, or "NonFiniteSolution"); the forces are the
    /// `fallback`.
    Failed {
        solver: &'static str,
        fallback: Fallback,
    },
}

/// Forces used when a solve fails. Both are finite and have zero force on swing legs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fallback {
    /// u_0 of the last good solution, with the legs that are in swing now set to zero.
    LastGood,
    /// No good solution yet: m g shared equally by the stance legs, vertical in the world,
    /// clamped into the plane-frame pyramid and normal bounds.
    EqualLoad,
}

impl MpcStatus {
    /// True when the forces come from this solve's solution.
    pub fn is_solution(&self) -> bool {
        matches!(self, MpcStatus::Solved | MpcStatus::AlmostSolved)
    }
}

impl fmt::Display for MpcStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MpcStatus::NotSolved => write!(f, "NotSolved"),
            MpcStatus::Solved => write!(f, "Solved"),
            MpcStatus::AlmostSolved => write!(f, "AlmostSolved"),
            MpcStatus::Failed { solver, fallback } => {
                let fb = match fallback {
                    Fallback::LastGood => "last_good",
                    Fallback::EqualLoad => "equal_load",
                };
                write!(f, "Failed({solver}; fallback={fb})")
            }
        }
    }
}

/// Result of one solve; owned by the `Mpc` and overwritten in place.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcOutput {
    /// Ground reaction forces u_0 in the world frame, N, leg order FR, FL, RR, RL. Always finite.
    pub forces: [Vector3<f64>; 4],
    pub status: MpcStatus,
    /// True when some CBF slack exceeds 1e-6 (a barrier row had to be relaxed).
    pub relaxed: bool,
    /// Largest CBF slack (m/s for the global row, rad/s for the local rows). On failure it is
    /// taken from the solver's last iterate, for diagnosis only.
    pub max_slack: f64,
    /// Interior-point iterations (0 when the solve came from the predicted active set).
    pub iterations: u32,
    /// The solution is the predicted active set's, verified optimal ([`crate::mpc::active_set`]).
    pub from_active_set: bool,
    /// Wall time of the data update and the solve, s.
    pub solve_time_s: f64,
    /// Predicted states x_1..x_N of the last good solution (x0 repeated before the first one).
    pub predicted: Vec<SVector<f64, 12>>,
    /// World-frame forces of every leg at every horizon step k = 0..N-1 of the last usable
    /// solve, N (zero for a leg in swing at that step; all zero before the first one). A
    /// failed solve leaves it unchanged; `forces == force_plan[0]` after a usable solve.
    pub force_plan: Vec<[Vector3<f64>; 4]>,
}

impl MpcOutput {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            forces: [Vector3::zeros(); 4],
            status: MpcStatus::NotSolved,
            relaxed: false,
            max_slack: 0.0,
            iterations: 0,
            from_active_set: false,
            solve_time_s: 0.0,
            predicted: vec![SVector::zeros(); n],
            force_plan: vec![[Vector3::zeros(); 4]; n],
        }
    }
}

/// A sparse matrix in CSC form.
#[derive(Debug, Clone, PartialEq)]
pub struct CscParts {
    pub nrows: usize,
    pub ncols: usize,
    pub colptr: Vec<usize>,
    pub rowval: Vec<usize>,
    pub nzval: Vec<f64>,
}

/// The QP of the last `solve()` or `update()` (or the nominal set-up instance before the first):
/// minimise 1/2 z'Pz + q'z subject to A z + s = b, s in {0}^zero_cone x R+^nonneg_cone.
/// The variable and row order is documented in `mpc::layout` (full formulation) and
/// `mpc::condensed` (condensed formulation, no equality rows); yaw and position of the QP's
/// states are relative to those of x0 (`mpc::assemble::origin_shift`).
#[derive(Debug, Clone, PartialEq)]
pub struct QpData {
    /// Upper-triangular cost matrix.
    pub p: CscParts,
    pub q: Vec<f64>,
    pub a: CscParts,
    pub b: Vec<f64>,
    /// Number of leading equality rows.
    pub zero_cone: usize,
    /// Number of trailing inequality rows (A z <= b).
    pub nonneg_cone: usize,
}
