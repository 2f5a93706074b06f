//! MPC parameters with documented defaults (paper Table I for the CBFs; the Go1 trot numbers
//! of docs/mpc_parameters.md for the rest; mass and inertia from the robot model).

use nalgebra::Matrix3;

use crate::error::{Error, Result};
use crate::robot::home_composite;

/// Gravitational acceleration used by the model's affine term C_d, m/s^2 (world -z).
pub use crate::robot::GRAVITY;

/// Largest prediction horizon N (the condensed formulation allows [`CONDENSED_MAX_HORIZON`]).
pub const MAX_HORIZON: usize = 200;

/// Largest friction coefficient accepted: above 3 the pyramid no longer limits any force a
/// 150 N foot can push, and no surface the robot walks on comes near it.
pub const MAX_MU: f64 = 3.0;

/// Largest state weight (each element of `q_weights`); the schema's bound too.
pub const MAX_Q_WEIGHT: f64 = 1e8;

/// Largest linear or quadratic CBF slack penalty; the schema's bound too.
pub const MAX_SLACK_PENALTY: f64 = 1e12;

/// Largest solver tolerance; the schema's upper bound too.
pub const MAX_TOL: f64 = 1e-2;

/// Largest solver iteration limit; the schema's bound too.
pub const MAX_ITER: u32 = 10_000;

/// Control-barrier-function rows of the QP (paper Sec. IV-A and IV-B, Table I).
#[derive(Debug, Clone, PartialEq)]
pub struct CbfConfig {
    /// Use the global half-plane row when a hazard is given. Default true.
    pub global_enabled: bool,
    /// Use the local pitch/roll rows when a slope is given. Default true.
    pub local_enabled: bool,
    /// Safety margin gamma of the global safe set d.(S' - P) >= gamma, m. Default 0.15.
    pub gamma: f64,
    /// Class-K gain alpha_glob of the global row, 1/s. Default 1.5.
    pub alpha_global: f64,
    /// Class-K gain alpha_local of the pitch/roll rows, 1/s. Default 0.5.
    pub alpha_local: f64,
    /// Pitch tolerance Delta_phi around the estimated slope pitch, rad. Default 10 deg.
    pub delta_pitch: f64,
    /// Roll tolerance Delta_psi around the estimated slope roll, rad. Default 10 deg.
    pub delta_roll: f64,
}

impl Default for CbfConfig {
    fn default() -> Self {
        Self {
            global_enabled: true,
            local_enabled: true,
            gamma: 0.15,
            alpha_global: 1.5,
            alpha_local: 0.5,
            delta_pitch: 10f64.to_radians(),
            delta_roll: 10f64.to_radians(),
        }
    }
}

/// Which QP the MPC solves; both give the same forces (up to the solver tolerance).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MpcFormulation {
    /// Sparse QP over all states and all twelve force components of every step, with equality
    /// rows pinning the swing forces and zero-coefficient inactive CBF rows: one fixed pattern,
    /// set up once (`mpc::layout`). Kept for comparison and as the rescue of a sparse solve
    /// that does not converge (`mpc::full`).
    Full,
    /// The full formulation's sparse (x, u) QP without the variables and rows of swing legs and
    /// without inactive CBF rows and their slacks (`mpc::sparse`); its pattern depends on the
    /// contact pattern and the active rows, cached like `Condensed`. The default: the same
    /// forces as `Full` with 20-28 % fewer instructions per solve (docs/mpc_qp.md).
    #[default]
    Sparse,
    /// States eliminated (the predicted states are affine in the forces), only the forces of
    /// stance legs and only the active CBF rows with their slacks: a dense Hessian over the
    /// stance forces. The pattern depends on the horizon's contact pattern and on which CBF rows
    /// are active; one solver per pattern is kept in a bounded cache (`mpc::condensed`,
    /// `mpc::pattern`).
    Condensed,
}

impl MpcFormulation {
    /// Lower-case name ("full", "condensed").
    pub fn name(self) -> &'static str {
        match self {
            MpcFormulation::Full => "full",
            MpcFormulation::Sparse => "sparse",
            MpcFormulation::Condensed => "condensed",
        }
    }

    /// Parses [`MpcFormulation::name`].
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "full" => Ok(MpcFormulation::Full),
            "sparse" => Ok(MpcFormulation::Sparse),
            "condensed" => Ok(MpcFormulation::Condensed),
            _ => Err(Error::InvalidConfig {
                field: "mpc.formulation",
                reason: "expected \"full\", \"sparse\" or \"condensed\"",
            }),
        }
    }
}

/// Largest horizon of the condensed formulation: its Hessian is dense over up to 12 N forces.
pub const CONDENSED_MAX_HORIZON: usize = 50;

/// Parameters of the single-rigid-body MPC. Fixed after [`crate::mpc::Mpc::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct MpcConfig {
    /// Number of prediction steps N. Default 10.
    pub horizon: usize,
    /// Step length of the prediction, s. Default 0.034 (N dt = one 0.34 s trot period).
    pub dt: f64,
    /// Diagonal of Q for (roll, pitch, yaw, x, y, z, wx, wy, wz, vx, vy, vz), SI units.
    /// Default 50, 50, 50, 50, 50, 200, 1, 1, 10, 10, 20, 10.
    pub q_weights: [f64; 12],
    /// Weight R on every force component (force in N). Default 1e-5.
    pub r_weight: f64,
    /// Total robot mass, kg. Default: the Go1 composite of the robot model
    /// ([`crate::robot::home_composite`]).
    pub mass: f64,
    /// Composite inertia of the whole robot about its COM in the body frame, kg m^2 (full,
    /// symmetric positive definite). Default: the robot model's Go1 at the home pose.
    pub inertia: Matrix3<f64>,
    /// Friction coefficient of the pyramid in the plane frame. Default 0.5.
    pub mu: f64,
    /// Lower bound of the normal force of a stance foot, N. Default 0.
    pub f_min: f64,
    /// Upper bound of the normal force of a stance foot, N. Default 150 (about 1.2 m g).
    pub f_max: f64,
    /// Barrier-function rows.
    pub cbf: CbfConfig,
    /// Linear penalty on each CBF slack (exact-penalty term), per unit of slack. Default 1e5.
    pub slack_linear: f64,
    /// Quadratic penalty on each CBF slack, cost slack_quadratic * s^2. Default 1e6.
    pub slack_quadratic: f64,
    /// Clarabel gap and feasibility tolerance (tol_gap_abs, tol_gap_rel, tol_feas). Default 1e-7.
    pub tol: f64,
    /// Clarabel iteration limit. Default 100 (the value every controller run so far used).
    pub max_iter: u32,
    /// QP formulation. Default [`MpcFormulation::Sparse`]; `Full` is the d103821 formulation
    /// (the same forces, 20-28 % more instructions per solve, docs/mpc_qp.md); `Condensed`
    /// needs horizon <= [`CONDENSED_MAX_HORIZON`].
    pub formulation: MpcFormulation,
    /// Try each solve first from the active set of the pattern's last solution and keep it only
    /// when it satisfies the KKT conditions ([`crate::mpc::active_set`]); else clarabel's
    /// interior-point solve. Default true.
    pub active_set: bool,
}

/// Go1 composite inertia about the whole-robot COM at the home pose, body frame, kg m^2.
pub fn go1_composite_inertia() -> Matrix3<f64> {
    home_composite().inertia
}

impl Default for MpcConfig {
    fn default() -> Self {
        let body = home_composite();
        Self {
            horizon: 10,
            dt: 0.034,
            q_weights: [
                50.0, 50.0, 50.0, 50.0, 50.0, 200.0, 1.0, 1.0, 10.0, 10.0, 20.0, 10.0,
            ],
            r_weight: 1e-5,
            mass: body.mass,
            inertia: body.inertia,
            mu: 0.5,
            f_min: 0.0,
            f_max: 150.0,
            cbf: CbfConfig::default(),
            slack_linear: 1e5,
            slack_quadratic: 1e6,
            tol: 1e-7,
            max_iter: 100,
            formulation: MpcFormulation::default(),
            active_set: true,
        }
    }
}

fn positive(field: &'static str, value: f64, max: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 && value <= max {
        Ok(())
    } else {
        Err(Error::OutOfRange {
            field,
            value,
            min: 0.0,
            max,
        })
    }
}

fn non_negative(field: &'static str, value: f64, max: f64) -> Result<()> {
    if value.is_finite() && (0.0..=max).contains(&value) {
        Ok(())
    } else {
        Err(Error::OutOfRange {
            field,
            value,
            min: 0.0,
            max,
        })
    }
}

impl MpcConfig {
    /// Checks every parameter; the error names the field (e.g. `mpc.mu`).
    pub fn validate(&self) -> Result<()> {
        if !(1..=MAX_HORIZON).contains(&self.horizon) {
            return Err(Error::OutOfRange {
                field: "mpc.horizon",
                value: self.horizon as f64,
                min: 1.0,
                max: MAX_HORIZON as f64,
            });
        }
        if self.formulation == MpcFormulation::Condensed && self.horizon > CONDENSED_MAX_HORIZON {
            return Err(Error::OutOfRange {
                field: "mpc.horizon",
                value: self.horizon as f64,
                min: 1.0,
                max: CONDENSED_MAX_HORIZON as f64,
            });
        }
        positive("mpc.dt", self.dt, 1.0)?;
        for &w in &self.q_weights {
            non_negative("mpc.q_weights", w, MAX_Q_WEIGHT)?;
        }
        // R > 0 makes the QP strictly convex in the forces, so its solution is unique.
        positive("mpc.r_weight", self.r_weight, 1e8)?;
        positive("mpc.mass", self.mass, 1e4)?;
        self.validate_inertia()?;
        positive("mpc.mu", self.mu, MAX_MU)?;
        non_negative("mpc.f_min", self.f_min, 1e5)?;
        positive("mpc.f_max", self.f_max, 1e5)?;
        if self.f_min >= self.f_max {
            return Err(Error::InvalidConfig {
                field: "mpc.f_min",
                reason: "f_min must be smaller than f_max",
            });
        }
        non_negative("mpc.cbf.gamma", self.cbf.gamma, 100.0)?;
        positive("mpc.cbf.alpha_global", self.cbf.alpha_global, 1e3)?;
        positive("mpc.cbf.alpha_local", self.cbf.alpha_local, 1e3)?;
        positive("mpc.cbf.delta_pitch", self.cbf.delta_pitch, 1.5)?;
        positive("mpc.cbf.delta_roll", self.cbf.delta_roll, 1.5)?;
        non_negative("mpc.slack_linear", self.slack_linear, MAX_SLACK_PENALTY)?;
        positive(
            "mpc.slack_quadratic",
            self.slack_quadratic,
            MAX_SLACK_PENALTY,
        )?;
        positive("mpc.tol", self.tol, MAX_TOL)?;
        if !(1..=MAX_ITER).contains(&self.max_iter) {
            return Err(Error::OutOfRange {
                field: "mpc.max_iter",
                value: f64::from(self.max_iter),
                min: 1.0,
                max: f64::from(MAX_ITER),
            });
        }
        Ok(())
    }

    fn validate_inertia(&self) -> Result<()> {
        let i = &self.inertia;
        crate::error::check_all_finite("mpc.inertia", i.as_slice())?;
        if (i - i.transpose()).amax() > 1e-9 * i.amax().max(1e-12) {
            return Err(Error::InvalidConfig {
                field: "mpc.inertia",
                reason: "inertia must be symmetric",
            });
        }
        if i.cholesky().is_none() {
            return Err(Error::InvalidConfig {
                field: "mpc.inertia",
                reason: "inertia must be positive definite",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_config_is_valid_and_matches_table_one() {
        let c = MpcConfig::default();
        c.validate().unwrap();
        assert_eq!(c.cbf.gamma, 0.15);
        assert_eq!(c.cbf.alpha_global, 1.5);
        assert_eq!(c.cbf.alpha_local, 0.5);
        assert!((c.cbf.delta_pitch.to_degrees() - 10.0).abs() < 1e-12);
    }

    #[test]
    fn f_min_above_f_max_is_rejected_naming_the_field() {
        let c = MpcConfig {
            f_min: 200.0,
            ..MpcConfig::default()
        };
        assert!(c
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("mpc.f_min"));
    }

    #[test]
    fn condensed_formulation_limits_the_horizon() {
        let long = MpcConfig {
            horizon: 80,
            formulation: MpcFormulation::Condensed,
            ..MpcConfig::default()
        };
        let e = long.validate().unwrap_err().to_string();
        assert!(e.starts_with("mpc.horizon"), "{e}");
        let full = MpcConfig {
            formulation: MpcFormulation::Full,
            ..long
        };
        full.validate().unwrap();
        assert_eq!(
            MpcFormulation::from_name("full").unwrap(),
            MpcFormulation::Full
        );
        assert!(MpcFormulation::from_name("dense")
            .unwrap_err()
            .to_string()
            .starts_with("mpc.formulation"));
    }

    #[test]
    fn indefinite_inertia_is_rejected() {
        let mut c = MpcConfig::default();
        c.inertia[(2, 2)] = -1.0;
        assert!(c
            .validate()
            .unwrap_err()
            .to_string()
            .contains("mpc.inertia"));
    }
}
