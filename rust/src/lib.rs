//! proprio_safe: terrain-aware safe locomotion for the Unitree Go1 from proprioception.
//!
//! Module map (one concept each):
//! - [`error`]: the error enum every fallible call returns.
//! - [`plane`]: the support plane shared by estimation and control.
//! - [`mpc`]: the convex single-rigid-body CBF-MPC over ground reaction forces (clarabel).
//!
//! The PyO3 bindings live in `python/` behind the `python` feature.

pub mod error;
pub mod mpc;
pub mod plane;

#[cfg(feature = "python")]
mod python;

pub use error::{Error, Result};
pub use plane::Plane;
