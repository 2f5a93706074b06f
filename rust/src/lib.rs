//! proprio_safe: terrain-aware safe locomotion for the Unitree Go1 from proprioception.
//!
//! Module map (one concept each):
//! - [`error`]: the error enum every fallible call returns.
//! - [`robot`]: Go1 constants, leg order, leg kinematics.
//!
//! The PyO3 bindings live in `python/` behind the `python` feature.

pub mod error;

#[cfg(feature = "python")]
mod python;

pub use error::{Error, Result};
