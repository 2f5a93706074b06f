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
//! - vertical (z): 0 until the leg's normal force first reaches the force at which the leg's
//!   previous stance ended (its release force), then 1 to the end of the stance. A loaded foot
//!   sinks into the ground (the project's MuJoCo Go1: 2-7 mm; menagerie-derived soft feet: up
//!   to 35 mm at impact, 27 mm under a 40 N load) and rises as the load comes off, which happens
//!   after the scheduled lift-off, while the filter no longer trusts the leg. A stance foot
//!   trusted from contact onset to lift-off therefore sinks by s(F_end) - s(F_start) while the
//!   filter holds it fixed, and that sink is read as the trunk rising, every stance: measured at
//!   1 m/s on our model -1.2 mm per stance (+4.4 cm trunk height drift in 6 s) and at 0.5 m/s on
//!   the soft feet -13.4 mm per stance (+26 cm in 6 s). Opening the vertical trust at the force
//!   the window will close at (the release force of a steady gait repeats stance to stance)
//!   makes the trusted sink s(F_release) - s(F_release) ~ 0 whatever the foot's force-sink law,
//!   so no foot compliance has to be known. Before the window opens the foot is free
//!   vertically and follows the kinematics; the other legs and the IMU carry the trunk height.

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

/// Per-leg time in stance and vertical window, the state behind the weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StanceTrust {
    cfg: StanceTrustConfig,
    /// Time since each leg's stance began (including the current tick), s; 0 off stance.
    age: [f64; 4],
    /// Normal force of each leg's last stance tick, N (the force its next vertical window opens at).
    release_force: [f64; 4],
    /// Normal force of the current tick while in stance, N.
    last_force: [f64; 4],
    /// Whether each leg's vertical window is open this stance.
    vertical_open: [bool; 4],
}

impl StanceTrust {
    /// Every leg off stance.
    pub fn new(cfg: StanceTrustConfig) -> Self {
        Self {
            cfg,
            age: [0.0; 4],
            release_force: [0.0; 4],
            last_force: [0.0; 4],
            vertical_open: [false; 4],
        }
    }

    /// Restart with all feet settled on the ground (a reset stands the robot still).
    pub fn reset_settled(&mut self) {
        self.age = [f64::INFINITY; 4];
        self.release_force = [0.0; 4];
        self.vertical_open = [true; 4];
    }

    /// Whether each leg's vertical window is open (after [`weights`](Self::weights)).
    pub fn vertical_open(&self) -> [bool; 4] {
        self.vertical_open
    }

    /// The weights (x, y, z) of this tick of length `dt` (s) from the contact decision, the
    /// controller's swing schedule and the legs' normal forces `force` (N), advancing the ramp
    /// and the vertical windows. Call once per tick.
    pub fn weights(
        &mut self,
        contact: &[bool; 4],
        scheduled_swing: &[bool; 4],
        force: &[f64; 4],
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
                self.vertical_open[leg] |= force[leg] >= self.release_force[leg];
                self.last_force[leg] = force[leg];
                let v = if self.vertical_open[leg] { 1.0 } else { 0.0 };
                w[leg] = Vector3::new(h, h, v);
            } else {
                if self.age[leg] > 0.0 {
                    self.release_force[leg] = self.last_force[leg];
                }
                self.age[leg] = 0.0;
                self.vertical_open[leg] = false;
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
        let w: Vec<Vector3<f64>> = (0..7)
            .map(|_| t.weights(&on, &none, &[0.0; 4], 0.002)[0])
            .collect();
        let expect = [0.2, 0.4, 0.6, 0.8, 1.0, 1.0, 1.0];
        for (a, b) in w.iter().zip(expect) {
            assert!((a.x - b).abs() < 1e-9 && (a.y - b).abs() < 1e-9, "{w:?}");
            assert_eq!(a.z, 1.0, "the vertical weight does not ramp");
        }
        assert_eq!(t.weights(&on, &none, &[0.0; 4], 0.002)[1], Vector3::zeros());
    }

    #[test]
    fn a_scheduled_swing_or_a_lost_contact_restarts_the_ramp() {
        let mut t = StanceTrust::new(StanceTrustConfig {
            touchdown_ramp_s: 0.01,
        });
        let on = [true; 4];
        for _ in 0..10 {
            t.weights(&on, &[false; 4], &[0.0; 4], 0.002);
        }
        let w = t.weights(&on, &[false, true, false, false], &[0.0; 4], 0.002);
        let one = Vector3::repeat(1.0);
        assert_eq!(w, [one, Vector3::zeros(), one, one]);
        let w = t.weights(&[true, true, false, true], &[false; 4], &[0.0; 4], 0.002);
        assert!((w[1].x - 0.2).abs() < 1e-9 && w[2] == Vector3::zeros() && w[0] == one);
    }

    #[test]
    fn after_a_reset_the_standing_feet_are_trusted_at_once() {
        let mut t = StanceTrust::new(StanceTrustConfig::default());
        t.reset_settled();
        assert_eq!(
            t.weights(&[true; 4], &[false; 4], &[0.0; 4], 0.002),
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
