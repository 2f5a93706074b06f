//! Controller configuration. Defaults follow a parameter set known to trot a Go1 in MuJoCo
//! and the paper's tables (via the MPC and estimator configs).

use nalgebra::Vector3;

use crate::error::{check_finite, Error, Result};
use crate::estimator::EstimatorConfig;
use crate::gait::{GaitKind, GaitParams};
use crate::mpc::MpcConfig;
use crate::robot::home_composite;
use crate::swing::clearance::ClearanceParams;
use crate::swing::{RaibertParams, DEFAULT_APEX_HEIGHT_M};
use crate::terrain::hazard::HazardPolicy;
use crate::terrain::HazardConfig;

use super::disturbance::DisturbanceConfig;
use super::legs::SwingGains;

/// Where the controller takes its base state from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateSource {
    /// The proprioceptive estimator (no ground truth).
    Estimate,
    /// A base state supplied by the caller every tick (e.g. the simulator's truth).
    Truth,
}

impl StateSource {
    /// "estimate" or "truth".
    pub fn name(self) -> &'static str {
        match self {
            StateSource::Estimate => "estimate",
            StateSource::Truth => "truth",
        }
    }
}

/// Which hazard threshold the safety layer uses (docs/step_capability.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SafetyPreset {
    /// Table I as configured (`hazard.h_thr`, the paper's 0.5 m by default) with the paper's
    /// support-plane measure: reproduces the paper's experiment.
    Paper,
    /// The default: the thresholds of this controller's measured step capability (up:
    /// [`crate::terrain::hazard::MEASURED_H_THR_M`]; down: by the commanded speed,
    /// [`crate::terrain::hazard::measured_step_down_thr`]) on the step-local height measure
    /// ([`crate::terrain::hazard::HazardMeasure::StepLocal`]: slopes and stairs the robot
    /// walks are not hazards) and a boundary at least the feet's reach
    /// ([`crate::terrain::drops::DROP_SETBACK_M`]) before a hazard, so that a low ledge (a
    /// short theta_thr setback) still stops the front feet before its edge.
    #[default]
    Measured,
}

/// Where the MPC is solved (docs/async_mpc.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MpcExecution {
    /// Inline in the tick that builds the problem (the tick takes as long as the solve).
    #[default]
    Sync,
    /// On a solver thread owned by the controller; the tick only hands problems over and
    /// applies the newest solution at the horizon step of its age.
    Async,
}

impl MpcExecution {
    /// "sync" or "async".
    pub fn name(self) -> &'static str {
        match self {
            MpcExecution::Sync => "sync",
            MpcExecution::Async => "async",
        }
    }
}

/// Gait timing per gait family.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitTable {
    pub trot: GaitParams,
    pub walk: GaitParams,
    pub pace: GaitParams,
    pub bound: GaitParams,
}

impl Default for GaitTable {
    fn default() -> Self {
        Self {
            trot: GaitParams::default_for(GaitKind::Trot),
            walk: GaitParams::default_for(GaitKind::Walk),
            pace: GaitParams::default_for(GaitKind::Pace),
            bound: GaitParams::default_for(GaitKind::Bound),
        }
    }
}

impl GaitTable {
    /// The timing of `kind` (Stand returns the trot timing, which the scheduler ignores).
    pub fn params(&self, kind: GaitKind) -> GaitParams {
        match kind {
            GaitKind::Stand | GaitKind::Trot => self.trot,
            GaitKind::Walk => self.walk,
            GaitKind::Pace => self.pace,
            GaitKind::Bound => self.bound,
        }
    }
}

/// Everything the [`Controller`](super::Controller) needs.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerConfig {
    /// Control period, s (the Go1 SDK's 0.002).
    pub dt: f64,
    /// Base-state source.
    pub state_source: StateSource,
    /// The CBF-MPC (mass and inertia default to the Go1's composite values at the home pose).
    pub mpc: MpcConfig,
    /// Control ticks between MPC re-solves (besides the re-solve at every contact switch). The
    /// prediction step stays `mpc.dt`; re-solving faster than it (8 ticks = 62.5 Hz by default)
    /// keeps the held forces from over-correcting the trunk's rotation, whose effective inertia
    /// with force-controlled legs is smaller than the composite one the model uses (at one
    /// solve per 0.034 s the roll/pitch rates oscillated and grew at 1 m/s and in fast turns).
    pub solve_every_ticks: u64,
    /// Inline or threaded MPC solves.
    pub mpc_execution: MpcExecution,
    /// Control ticks between the tick whose state a problem is built from and the first tick
    /// that applies its solution. `Sync`: the solve is inline and its result held back `d`
    /// ticks (None = 0, the solution applies at once). `Async`: tick k + d waits for the
    /// solution of tick k (deterministic, for simulation); None = real time (never wait, apply
    /// the newest finished solution). At most `ticks_per_mpc_step() * mpc.horizon`.
    pub mpc_latency_ticks: Option<u32>,
    /// Whole-robot centre of mass relative to the trunk origin, trunk frame, m.
    pub com_offset: Vector3<f64>,
    /// Gait timing.
    pub gaits: GaitTable,
    /// Footstep planner.
    pub raibert: RaibertParams,
    /// Swing-leg gains.
    pub swing: SwingGains,
    /// Swing apex above max(lift-off, touchdown), m.
    pub apex_height: f64,
    /// Swing clearance over the mapped terrain (rust/src/swing/clearance.rs).
    pub clearance: ClearanceParams,
    /// Largest |desired - actual| xy of the integrated reference, per axis, m.
    pub xy_clamp: f64,
    /// Largest |desired - actual| yaw of the integrated reference, rad.
    pub yaw_clamp: f64,
    /// Largest change of the commanded vx, vy per second, m/s^2.
    pub max_accel: f64,
    /// Largest change of the commanded yaw rate per second, rad/s^2.
    pub max_yaw_accel: f64,
    /// Disturbance observer feeding the MPC.
    pub disturbance: DisturbanceConfig,
    /// State, contact and terrain estimation (paper Sec. III).
    pub estimator: EstimatorConfig,
    /// Hazard search in the estimated map (paper Sec. IV-A, Table I).
    pub hazard: HazardConfig,
    /// Smallest commanded speed for which the hazard search runs, m/s (the global CBF needs a
    /// commanded direction).
    pub hazard_min_speed: f64,
    /// Hazard threshold preset: the paper's Table I or the measured step capability.
    pub safety_preset: SafetyPreset,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            dt: 0.002,
            state_source: StateSource::Estimate,
            mpc: MpcConfig::default(),
            solve_every_ticks: 8,
            mpc_execution: MpcExecution::Sync,
            mpc_latency_ticks: None,
            com_offset: home_composite().com,
            gaits: GaitTable::default(),
            raibert: RaibertParams::default(),
            swing: SwingGains::default(),
            apex_height: DEFAULT_APEX_HEIGHT_M,
            clearance: ClearanceParams::default(),
            xy_clamp: 0.10,
            yaw_clamp: 0.20,
            max_accel: 1.0,
            max_yaw_accel: 2.0,
            disturbance: DisturbanceConfig::default(),
            estimator: EstimatorConfig::default(),
            hazard: HazardConfig::default(),
            hazard_min_speed: 0.05,
            safety_preset: SafetyPreset::Measured,
        }
    }
}

fn positive(field: &'static str, value: f64, max: f64) -> Result<()> {
    check_finite(field, value)?;
    if value <= 0.0 || value > max {
        return Err(Error::OutOfRange {
            field,
            value,
            min: 0.0,
            max,
        });
    }
    Ok(())
}

impl ControllerConfig {
    /// The hazard search in force at the commanded speed `speed` (m/s): Table I as configured
    /// with the paper's support-plane measure and theta_thr setback alone (`Paper`), or the
    /// measured capability's thresholds on the step-local measure with at least the feet's reach
    /// as setback (`Measured`, docs/step_capability.md).
    pub fn hazard_in_force(&self, speed: f64) -> HazardPolicy {
        match self.safety_preset {
            SafetyPreset::Paper => HazardPolicy::paper(self.hazard),
            SafetyPreset::Measured => HazardPolicy::measured(self.hazard, speed),
        }
    }

    /// Checks every value; errors name the field.
    /// The schema's bounds first (`controller::schema`), then the components' own checks and
    /// the cross-field rules; errors name the schema key where there is one.
    pub fn validate(&self) -> Result<()> {
        super::schema::check_bounds(self)?;
        self.validate_components()
            .map_err(super::schema::user_error)
    }

    fn validate_components(&self) -> Result<()> {
        positive("controller.dt", self.dt, 0.02)?;
        self.mpc.validate()?;
        if self.mpc.dt < self.dt {
            return Err(Error::InvalidConfig {
                field: "mpc.dt",
                reason: "must be at least the control period controller.dt",
            });
        }
        for (i, v) in self.com_offset.iter().enumerate() {
            if !v.is_finite() || v.abs() > 0.2 {
                return Err(Error::OutOfRange {
                    field: ["com_offset.x", "com_offset.y", "com_offset.z"][i],
                    value: *v,
                    min: -0.2,
                    max: 0.2,
                });
            }
        }
        for kind in [
            GaitKind::Trot,
            GaitKind::Walk,
            GaitKind::Pace,
            GaitKind::Bound,
        ] {
            self.gaits.params(kind).validate()?;
        }
        self.raibert.validate()?;
        positive("swing.kp", self.swing.kp, 1e5)?;
        positive("swing.kd", self.swing.kd, 1e4)?;
        check_finite("swing.joint_kd", self.swing.joint_kd)?;
        positive("swing.apex_height", self.apex_height, 0.25)?;
        self.clearance.validate()?;
        positive("controller.xy_clamp", self.xy_clamp, 2.0)?;
        positive("controller.yaw_clamp", self.yaw_clamp, 3.2)?;
        if self.solve_every_ticks == 0 || self.solve_every_ticks > self.ticks_per_mpc_step() {
            return Err(Error::OutOfRange {
                field: "mpc.solve_every_ticks",
                value: self.solve_every_ticks as f64,
                min: 1.0,
                max: self.ticks_per_mpc_step() as f64,
            });
        }
        let max_latency = self.ticks_per_mpc_step() * self.mpc.horizon as u64;
        if let Some(d) = self.mpc_latency_ticks {
            if u64::from(d) > max_latency {
                return Err(Error::OutOfRange {
                    field: "mpc.latency_ticks",
                    value: f64::from(d),
                    min: 0.0,
                    max: max_latency as f64,
                });
            }
        }
        self.estimator.validate()?;
        self.hazard.validate()?;
        positive("controller.hazard_min_speed", self.hazard_min_speed, 2.0)?;
        positive("controller.max_accel", self.max_accel, 20.0)?;
        positive("controller.max_yaw_accel", self.max_yaw_accel, 50.0)?;
        Ok(())
    }

    /// Control ticks per MPC prediction step (rounded; at least 1).
    pub fn ticks_per_mpc_step(&self) -> u64 {
        ((self.mpc.dt / self.dt).round() as u64).max(1)
    }
}
