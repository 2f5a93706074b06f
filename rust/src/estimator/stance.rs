//! Stance weights of the Kalman filter: how much each leg's odometry and foot-height rows, and
//! its stance-foot process noise, are trusted this tick.
//!
//! A leg counts as a fixed point of the world only when the contact estimate says so (the
//! paper's estimated contact) and the controller is not swinging it. Weights are per world axis:
//!
//! - horizontal (x, y): ramp from 0 to 1 over `touchdown_ramp_s` after the stance begins. A foot
//!   lands with the swing's residual velocity and slides for a few tens of milliseconds before it
//!   sticks, which a stationary-foot odometry would read as the trunk slowing down, for good (in
//!   MuJoCo at a 0.5 m/s trot the sole moves at ~0.5 m/s at impact and below 0.02 m/s after
//!   30 ms). This is the phase-based trust of the public 18-state filters, driven by the
//!   estimated stance instead of the schedule.
//! - vertical (z): 1 for the whole stance. The sole sinks into the ground as the load comes on
//!   and rises as it goes off, a motion that cancels over a stance; ramping only its start would
//!   keep the rise and read it as the trunk sinking (-1.5 cm/s measured).

use nalgebra::Vector3;

use crate::error::{check_finite, Error, Result};

/// Stance-weight parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StanceTrustConfig {
    /// Time over which a new stance's weight ramps from 0 to 1, s (0: no ramp).
    pub touchdown_ramp_s: f64,
}

impl Default for StanceTrustConfig {
    fn default() -> Self {
        Self {
            touchdown_ramp_s: 0.03,
        }
    }
}

impl StanceTrustConfig {
    /// Checks the values; errors name the field.
    pub fn validate(&self) -> Result<()> {
        check_finite("stance.touchdown_ramp_s", self.touchdown_ramp_s)?;
        if !(0.0..=1.0).contains(&self.touchdown_ramp_s) {
            return Err(Error::OutOfRange {
                field: "stance.touchdown_ramp_s",
                value: self.touchdown_ramp_s,
                min: 0.0,
                max: 1.0,
            });
        }
        Ok(())
    }
}

/// Per-leg time in stance, the state behind the ramp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StanceTrust {
    cfg: StanceTrustConfig,
    /// Time since each leg's stance began (including the current tick), s; 0 off stance.
    age: [f64; 4],
}

impl StanceTrust {
    /// Every leg off stance.
    pub fn new(cfg: StanceTrustConfig) -> Self {
        Self { cfg, age: [0.0; 4] }
    }

    /// Restart with all feet settled on the ground (a reset stands the robot still).
    pub fn reset_settled(&mut self) {
        self.age = [f64::INFINITY; 4];
    }

    /// The weights (x, y, z) of this tick of length `dt` (s) from the contact decision and the
    /// controller's swing schedule, advancing the ramp. Call once per tick.
    pub fn weights(
        &mut self,
        contact: &[bool; 4],
        scheduled_swing: &[bool; 4],
        dt: f64,
    ) -> [Vector3<f64>; 4] {
        let mut w = [Vector3::zeros(); 4];
        for leg in 0..4 {
            if contact[leg] && !scheduled_swing[leg] {
                self.age[leg] += dt;
                let h = if self.cfg.touchdown_ramp_s > 0.0 {
                    (self.age[leg] / self.cfg.touchdown_ramp_s).min(1.0)
                } else {
                    1.0
                };
                w[leg] = Vector3::new(h, h, 1.0);
            } else {
                self.age[leg] = 0.0;
            }
        }
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weight_ramps_over_the_touchdown_time_then_stays_at_one() {
        let mut t = StanceTrust::new(StanceTrustConfig {
            touchdown_ramp_s: 0.01,
        });
        let on = [true, false, false, false];
        let none = [false; 4];
        let w: Vec<Vector3<f64>> = (0..7).map(|_| t.weights(&on, &none, 0.002)[0]).collect();
        let expect = [0.2, 0.4, 0.6, 0.8, 1.0, 1.0, 1.0];
        for (a, b) in w.iter().zip(expect) {
            assert!((a.x - b).abs() < 1e-9 && (a.y - b).abs() < 1e-9, "{w:?}");
            assert_eq!(a.z, 1.0, "the vertical weight does not ramp");
        }
        assert_eq!(t.weights(&on, &none, 0.002)[1], Vector3::zeros());
    }

    #[test]
    fn a_scheduled_swing_or_a_lost_contact_restarts_the_ramp() {
        let mut t = StanceTrust::new(StanceTrustConfig {
            touchdown_ramp_s: 0.01,
        });
        let on = [true; 4];
        for _ in 0..10 {
            t.weights(&on, &[false; 4], 0.002);
        }
        let w = t.weights(&on, &[false, true, false, false], 0.002);
        let one = Vector3::repeat(1.0);
        assert_eq!(w, [one, Vector3::zeros(), one, one]);
        let w = t.weights(&[true, true, false, true], &[false; 4], 0.002);
        assert!((w[1].x - 0.2).abs() < 1e-9 && w[2] == Vector3::zeros() && w[0] == one);
    }

    #[test]
    fn after_a_reset_the_standing_feet_are_trusted_at_once() {
        let mut t = StanceTrust::new(StanceTrustConfig::default());
        t.reset_settled();
        assert_eq!(
            t.weights(&[true; 4], &[false; 4], 0.002),
            [Vector3::repeat(1.0); 4]
        );
    }

    #[test]
    fn bad_ramp_time_is_rejected_with_its_field() {
        for v in [-0.1, f64::NAN, 2.0] {
            let e = StanceTrustConfig {
                touchdown_ramp_s: v,
            }
            .validate()
            .unwrap_err();
            assert!(e.to_string().contains("stance.touchdown_ramp_s"), "{e}");
        }
    }
}
