//! proprio_safe: terrain-aware safe locomotion for the Unitree Go1 from proprioception.
//!
//! Module map (one concept each):
//! - [`build_info`]: version, target, profile and features of this build.
//! - [`error`]: the error enum every fallible call returns.
//! - [`plane`]: the support plane shared by estimation and control.
//! - [`robot`]: Go1 constants, leg order, leg kinematics (FK, Jacobian, IK) and composite inertia.
//! - [`terrain`]: 2.5-D map, support-triangle fusion (Algorithm 1), baselines, PCA plane, hazard search.
//! - [`contact`]: contact probability from foot force and foot-plane distance (eq. 3-6).
//! - [`estimator`]: the 18-state Kalman filter coupled with contact and terrain estimation.
//! - [`gait`]: gait schedules (stand, trot, walk, pace, bound), leg phases, contact prediction.
//! - [`swing`]: Raibert footholds on the support plane and swing-foot trajectories.
//! - [`mpc`]: the convex single-rigid-body CBF-MPC over ground reaction forces (clarabel).
//! - [`controller`]: one control tick, LowState fields in, LowCmd motor fields out.
//! - [`sim_kernels`]: the simulator adapter's per-tick numerics (motor law, sensor readings,
//!   contact tests), bit for bit those of its numpy formulation.
//!
//! The PyO3 bindings live in `python/` behind the `python` feature.

// Lets the unit tests include helpers shared with benches and integration tests, which refer
// to the crate by its name.
#[cfg(test)]
extern crate self as proprio_safe;

pub mod build_info;
pub mod contact;
pub mod controller;
pub mod error;
pub mod estimator;
pub mod gait;
pub mod mpc;
pub mod plane;
pub mod robot;
pub mod sim_kernels;
pub mod swing;
pub mod terrain;

#[cfg(feature = "python")]
mod python;

pub use controller::{Controller, ControllerConfig};
pub use error::{Error, Result};
pub use gait::{GaitKind, GaitParams, GaitScheduler, LegPhase};
pub use plane::Plane;
pub use robot::Leg;
pub use swing::{BaseMotion, Foothold, FootholdPlanner, RaibertParams, SwingTrajectory};
