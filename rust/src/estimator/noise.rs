//! Noise of the 18-state Kalman filter, with documented defaults.
//!
//! Process noise is given as variance rates (per second) and multiplied by dt, so the filter
//! behaves the same at any tick rate. Measurement noise is a variance per sample. The defaults are
//! of the order of the public 18-state filters (A1 / MIT lineage): position and velocity random
//! walks for IMU errors, a stance foot that may slip ~1 cm/sqrt(s), a swing foot that is free
//! (followed through the kinematics), leg kinematics good to ~1 cm, leg odometry to ~0.1 m/s and
//! foot heights to ~1 cm. Swing legs' velocity and height rows are inflated by
//! (1 + (1 - w) swing_inflation) with w the leg's stance weight, which ignores them in practice.

use crate::error::{check_finite, check_range, Error, Result};

/// Kalman filter noise (variances; SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KfNoise {
    /// Base position process noise, m^2/s.
    pub q_position: f64,
    /// Base velocity process noise (accelerometer error), m^2/s^3.
    pub q_velocity: f64,
    /// Stance foot process noise (slip), m^2/s.
    pub q_foot_stance: f64,
    /// Swing foot process noise, m^2/s.
    pub q_foot_swing: f64,
    /// Relative foot position measurement (kinematics), m^2.
    pub r_foot_position: f64,
    /// Leg-odometry velocity measurement, (m/s)^2.
    pub r_velocity: f64,
    /// Foot height measurement, m^2.
    pub r_foot_height: f64,
    /// Inflation factor of swing legs' velocity and height rows.
    pub swing_inflation: f64,
    /// Factor on `r_velocity` for the vertical leg-odometry row of every leg. A loaded sole
    /// sinks and rises at up to 2 m/s at a soft foot's impact and a few cm/s while the load
    /// shifts, and on a damped contact it sits deeper at the same force while unloading than
    /// while loading (the project's Go1 at 1 m/s: 0.8 mm per stance), which the vertical leg
    /// velocity reads as trunk motion (+7.6 cm in 20 s on flat ground). With 1000 the rows are
    /// ignored in practice and the trunk height comes from the accelerometer, the stance feet's
    /// kinematics and the foot heights on the support plane (docs/foot_sink.md).
    pub vertical_velocity_inflation: f64,
    /// Factor on `q_foot_stance` along the world vertical. A stance foot held too stiffly
    /// carries every error of the moment its vertical window opens into the next stances
    /// (closed loop on paper_slopes with 1: platform height error 1.8 cm); with 10 the held
    /// foot yields to the support plane over a stance (0.7 cm) and its height still does not
    /// follow the trunk's accelerometer-driven motion.
    pub vertical_stance_foot_factor: f64,
    /// How long the support plane's misfit near a foot stays the same error of its foot-height
    /// row, s (the trot's stance, 0.17 s): the misfit's variance counts once per this time and
    /// the row never weakens below reaching its target within it (`plane_misfit`). 0 turns the
    /// misfit off.
    pub plane_misfit_time_s: f64,
    /// The misfit counts only while some foot's RMS misfit (the ground's depth below the plane)
    /// exceeds this, m (2 cm: above the paper's slopes' kinks, below a step the feet straddle;
    /// `plane_misfit`).
    pub plane_misfit_gate_m: f64,
    /// Initial variances after reset: position m^2, velocity (m/s)^2, feet m^2.
    pub p0_position: f64,
    pub p0_velocity: f64,
    pub p0_foot: f64,
    /// Floor on the covariance diagonal (keeps the filter from locking up), same units as the state.
    pub variance_floor: f64,
}

impl Default for KfNoise {
    fn default() -> Self {
        Self {
            q_position: 1e-4,
            q_velocity: 4e-2,
            q_foot_stance: 1e-4,
            q_foot_swing: 10.0,
            r_foot_position: 1e-4,
            r_velocity: 1e-2,
            r_foot_height: 1e-4,
            swing_inflation: 1e3,
            vertical_velocity_inflation: 1000.0,
            vertical_stance_foot_factor: 10.0,
            plane_misfit_time_s: 0.17,
            plane_misfit_gate_m: 0.02,
            p0_position: 1e-6,
            p0_velocity: 1e-2,
            p0_foot: 1e-4,
            variance_floor: 1e-12,
        }
    }
}

impl KfNoise {
    /// Checks that every value is finite and positive; errors name the field.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [
            ("noise.q_position", self.q_position),
            ("noise.q_velocity", self.q_velocity),
            ("noise.q_foot_stance", self.q_foot_stance),
            ("noise.q_foot_swing", self.q_foot_swing),
            ("noise.r_foot_position", self.r_foot_position),
            ("noise.r_velocity", self.r_velocity),
            ("noise.r_foot_height", self.r_foot_height),
            ("noise.swing_inflation", self.swing_inflation),
            (
                "noise.vertical_velocity_inflation",
                self.vertical_velocity_inflation,
            ),
            (
                "noise.vertical_stance_foot_factor",
                self.vertical_stance_foot_factor,
            ),
            ("noise.p0_position", self.p0_position),
            ("noise.p0_velocity", self.p0_velocity),
            ("noise.p0_foot", self.p0_foot),
            ("noise.variance_floor", self.variance_floor),
        ] {
            check_finite(field, v)?;
            if !(v > 0.0 && v <= 1e9) {
                return Err(Error::OutOfRange {
                    field,
                    value: v,
                    min: 0.0,
                    max: 1e9,
                });
            }
        }
        check_range(
            "noise.plane_misfit_time_s",
            self.plane_misfit_time_s,
            0.0,
            5.0,
        )?;
        check_range(
            "noise.plane_misfit_gate_m",
            self.plane_misfit_gate_m,
            0.0,
            1.0,
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_pass_and_a_bad_value_is_rejected_with_its_field() {
        assert!(KfNoise::default().validate().is_ok());
        let off = KfNoise {
            plane_misfit_time_s: 0.0,
            ..KfNoise::default()
        };
        assert!(off.validate().is_ok(), "0 turns the misfit off");
        for (noise, field) in [
            (
                KfNoise {
                    plane_misfit_time_s: -0.1,
                    ..KfNoise::default()
                },
                "noise.plane_misfit_time_s",
            ),
            (
                KfNoise {
                    plane_misfit_gate_m: f64::NAN,
                    ..KfNoise::default()
                },
                "noise.plane_misfit_gate_m",
            ),
            (
                KfNoise {
                    r_foot_height: 0.0,
                    ..KfNoise::default()
                },
                "noise.r_foot_height",
            ),
        ] {
            let e = noise.validate().unwrap_err().to_string();
            assert!(e.contains(field), "{e}");
        }
    }
}
