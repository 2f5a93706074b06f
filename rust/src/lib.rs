//! proprio_safe: terrain-aware safe locomotion for the Unitree Go1 from proprioception.
//!
//! Module map (one concept each):
//! - [`error`]: the error enum every fallible call returns.
//! - [`plane`]: the support plane shared by estimation and control.
//! - [`terrain`]: 2.5-D map, support-triangle fusion (Algorithm 1), baselines, PCA plane, hazard search.
//! - [`contact`]: contact probability from foot force and foot-plane distance (eq. 3-6).
//! - [`estimator`]: the 18-state Kalman filter coupled with contact and terrain estimation.
//!
//! The PyO3 bindings live in `python/` behind the `python` feature.

pub mod contact;
pub mod error;
pub mod estimator;
pub mod plane;
pub mod terrain;

#[cfg(feature = "python")]
mod python;

pub use error::{Error, Result};
pub use plane::Plane;
