//! proprio_safe: terrain-aware safe locomotion for the Unitree Go1 from proprioception.
//!
//! Module map (one concept each):
//! - [`error`]: the error enum every fallible call returns.
//! - [`plane`]: the support plane shared by estimation and control.
//! - [`robot`]: Go1 constants, leg order, leg kinematics (FK, Jacobian, IK) and composite inertia.
//! - [`gait`]: gait schedules (stand, trot, walk, pace, bound), leg phases, contact prediction.
//! - [`swing`]: Raibert footholds on the support plane and swing-foot trajectories.
//! - [`mpc`]: the convex single-rigid-body CBF-MPC over ground reaction forces (clarabel).
//! - [`controller`]: one control tick, LowState fields in, LowCmd motor fields out.
//!
//! The PyO3 bindings live in `python/` behind the `python` feature.

pub mod controller;
pub mod error;
pub mod gait;
pub mod mpc;
pub mod plane;
pub mod robot;
pub mod swing;

#[cfg(feature = "python")]
mod python;

pub use controller::{Controller, ControllerConfig};
pub use error::{Error, Result};
pub use gait::{GaitKind, GaitParams, GaitScheduler, LegPhase};
pub use plane::Plane;
pub use robot::Leg;
pub use swing::{BaseMotion, Foothold, FootholdPlanner, RaibertParams, SwingTrajectory};
