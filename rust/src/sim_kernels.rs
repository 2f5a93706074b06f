//! Per-tick numerics of the MuJoCo simulator adapter (`proprio_safe.sim.go1sim`), which runs
//! them at the physics rate: the Go1 motor law, the sensor model's readings and the contact
//! tests of the fall check and of the foot-contact truth.
//!
//! Each kernel performs the same IEEE operations, in the same order, as the numpy formulation
//! it replaces (`lowlevel.motor_law`, `SensorModel.observe`), so a simulated walk is the same
//! bit for bit. Nothing here fuses a multiply and an add (Rust never contracts `a * b + c`), and
//! the clamps keep numpy's NaN propagation (`np.maximum` / `np.minimum` return a NaN operand).

use crate::error::{check_all_finite, Error, Result};

/// Motors of a Go1, order FR, FL, RR, RL x (hip, thigh, calf).
pub const NUM_MOTORS: usize = 12;

/// Readings per tick that carry white noise: gyro (3), accelerometer (3), q, dq, tau_est (12
/// each), foot force (4): the layout of the sensor model's standard-normal draw.
pub const NOISY_SIZE: usize = 46;
/// Raw readings of one tick from the simulator: quaternion (4), gyro (3), accelerometer (3),
/// q (12), dq (12), foot normal force (4, N).
pub const RAW_SIZE: usize = 38;
/// One LowState's buffer: quaternion (4), then the noisy readings in the order of the draw.
pub const READING_SIZE: usize = 4 + NOISY_SIZE;

/// `np.maximum(a, b)`: the larger, or a NaN operand.
#[inline]
fn np_maximum(a: f64, b: f64) -> f64 {
    if a.is_nan() || a >= b {
        a
    } else {
        b
    }
}

/// `np.minimum(a, b)`: the smaller, or a NaN operand.
#[inline]
fn np_minimum(a: f64, b: f64) -> f64 {
    if a.is_nan() || a <= b {
        a
    } else {
        b
    }
}

/// One tick's validated motor command (the float fields of a Go1 `LowCmd`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorCommandRows {
    /// Feed-forward torque, N m.
    pub tau: [f64; NUM_MOTORS],
    /// Desired position, rad.
    pub q: [f64; NUM_MOTORS],
    /// Desired velocity, rad/s.
    pub dq: [f64; NUM_MOTORS],
    /// Position gain, N m/rad, >= 0.
    pub kp: [f64; NUM_MOTORS],
    /// Velocity gain, N m s/rad, >= 0.
    pub kd: [f64; NUM_MOTORS],
    /// Servo mode (0x0A) per motor; otherwise damping (0x00).
    pub servo: [bool; NUM_MOTORS],
}

impl Default for MotorCommandRows {
    /// No torque: every field zero, all servo.
    fn default() -> Self {
        let z = [0.0; NUM_MOTORS];
        Self {
            tau: z,
            q: z,
            dq: z,
            kp: z,
            kd: z,
            servo: [true; NUM_MOTORS],
        }
    }
}

impl MotorCommandRows {
    /// Checks what `MotorCommand.validate` checks of the float fields: all finite, gains >= 0.
    pub fn validate(&self) -> Result<()> {
        check_all_finite("MotorCommand.tau", &self.tau)?;
        check_all_finite("MotorCommand.q", &self.q)?;
        check_all_finite("MotorCommand.dq", &self.dq)?;
        check_all_finite("MotorCommand.kp", &self.kp)?;
        check_all_finite("MotorCommand.kd", &self.kd)?;
        for (field, gains) in [("MotorCommand.kp", &self.kp), ("MotorCommand.kd", &self.kd)] {
            if let Some(&g) = gains.iter().find(|g| **g < 0.0) {
                return Err(Error::OutOfRange {
                    field,
                    value: g,
                    min: 0.0,
                    max: f64::INFINITY,
                });
            }
        }
        Ok(())
    }

    /// The torque of motor `i` at joint position `q` (rad) and velocity `dq` (rad/s), clamped to
    /// `[-limit, limit]` (N m): `tau + kp (q_des - q) + kd (dq_des - dq)` in servo mode, `-kd dq`
    /// in damping mode, as `lowlevel.motor_law` evaluates it.
    #[inline]
    pub fn torque(&self, i: usize, q: f64, dq: f64, limit: f64) -> f64 {
        let raw = if self.servo[i] {
            let a = self.tau[i] + self.kp[i] * (self.q[i] - q);
            a + self.kd[i] * (self.dq[i] - dq)
        } else {
            -self.kd[i] * dq
        };
        np_minimum(np_maximum(raw, -limit), limit)
    }
}

/// The deterministic part of the sensor model (`SensorModel.observe` without its random draw):
/// per-reading noise standard deviations, the episode's IMU biases and the foot-force sensor's
/// scale and offset.
#[derive(Clone, Debug, PartialEq)]
pub struct ReadingModel {
    /// Standard deviation of each noisy reading, layout of [`NOISY_SIZE`].
    pub noise_std: [f64; NOISY_SIZE],
    /// Gyro (rad/s) then accelerometer (m/s^2) bias of this episode.
    pub imu_bias: [f64; 6],
    /// Foot-force sensor units per newton.
    pub foot_force_scale: f64,
    /// Constant added to every foot-force reading, units.
    pub foot_force_offset: f64,
}

impl ReadingModel {
    /// `out` = the readings of one tick from the exact `raw` ones (layout [`RAW_SIZE`]), the
    /// applied torques (N m) and a standard-normal draw `normal`: the quaternion as read; gyro
    /// and accelerometer `(exact + bias) + noise`; q, dq `exact + noise`; tau_est
    /// `applied + noise`; foot `(normal force * scale + offset) + noise`, with
    /// `noise = normal * std` (the order of operations of the numpy formulation).
    pub fn fill(
        &self,
        raw: &[f64; RAW_SIZE],
        applied_tau: &[f64; NUM_MOTORS],
        normal: &[f64; NOISY_SIZE],
        out: &mut [f64; READING_SIZE],
    ) {
        out[..4].copy_from_slice(&raw[..4]);
        let noise = |k: usize| normal[k] * self.noise_std[k];
        for k in 0..6 {
            out[4 + k] = (raw[4 + k] + self.imu_bias[k]) + noise(k);
        }
        for k in 6..30 {
            out[4 + k] = raw[4 + k] + noise(k);
        }
        for (k, tau) in (30..42).zip(applied_tau) {
            out[4 + k] = *tau + noise(k);
        }
        for k in 42..NOISY_SIZE {
            let reading = raw[k - 8] * self.foot_force_scale + self.foot_force_offset;
            out[4 + k] = reading + noise(k);
        }
    }
}

/// What a geom is, for the contact tests.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GeomClass {
    /// Neither terrain nor a geom whose touch is a fall nor a foot.
    Other,
    /// Part of the terrain.
    Terrain,
    /// A trunk, hip or thigh geom: its touching the terrain is a fall.
    Falls,
    /// The foot of leg 0..3 (FR, FL, RR, RL).
    Foot(usize),
}

/// Classifies MuJoCo contacts (pairs of geom ids) of the robot with the terrain.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ContactClassifier {
    classes: Vec<GeomClass>,
}

impl ContactClassifier {
    /// `classes[g]` is the class of geom `g`.
    pub fn new(classes: Vec<GeomClass>) -> Self {
        Self { classes }
    }

    fn class(&self, geom: i64) -> GeomClass {
        usize::try_from(geom)
            .ok()
            .and_then(|g| self.classes.get(g).copied())
            .unwrap_or(GeomClass::Other) // not a geom of this model: touches nothing of ours
    }

    /// Whether a fall geom touches a terrain geom in any of `pairs`.
    pub fn any_fall_contact(&self, pairs: impl IntoIterator<Item = (i64, i64)>) -> bool {
        pairs.into_iter().any(|(a, b)| {
            matches!(
                (self.class(a), self.class(b)),
                (GeomClass::Falls, GeomClass::Terrain) | (GeomClass::Terrain, GeomClass::Falls)
            )
        })
    }

    /// Per leg, whether its foot touches a terrain geom in any of `pairs`.
    pub fn foot_contacts(&self, pairs: impl IntoIterator<Item = (i64, i64)>) -> [bool; 4] {
        let mut contact = [false; 4];
        for (a, b) in pairs {
            match (self.class(a), self.class(b)) {
                (GeomClass::Foot(leg), GeomClass::Terrain)
                | (GeomClass::Terrain, GeomClass::Foot(leg)) => {
                    if let Some(c) = contact.get_mut(leg) {
                        *c = true;
                    }
                }
                _ => {}
            }
        }
        contact
    }
}

/// Roll and pitch (rad) of a unit quaternion (w, x, y, z), body to world, as the fall check
/// computes them: pitch's sine clamped to [-1, 1] as Python's `max(-1, min(1, s))` does, which
/// turns a NaN into 1 (a fall).
pub fn roll_pitch(quat: [f64; 4]) -> (f64, f64) {
    let [w, x, y, z] = quat;
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let s = 2.0 * (w * y - z * x);
    let s = if s < 1.0 { s } else { 1.0 };
    let s = if s > -1.0 { s } else { -1.0 };
    (roll, s.asin())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn command() -> MotorCommandRows {
        let mut c = MotorCommandRows::default();
        for i in 0..NUM_MOTORS {
            let f = i as f64;
            c.tau[i] = 0.3 * f - 1.0;
            c.q[i] = 0.1 * f;
            c.dq[i] = -0.2 * f;
            c.kp[i] = 20.0 + f;
            c.kd[i] = 0.5 + 0.1 * f;
        }
        c
    }

    #[test]
    fn motor_law_is_the_servo_formula_then_the_clamp() {
        let c = command();
        let (q, dq) = (0.05, 1.5);
        let want = c.tau[3] + c.kp[3] * (c.q[3] - q) + c.kd[3] * (c.dq[3] - dq);
        assert_eq!(c.torque(3, q, dq, 100.0), want);
        assert_eq!(c.torque(3, q, dq, 0.5), want.clamp(-0.5, 0.5));
        assert_eq!(c.torque(3, -50.0, dq, 23.7), 23.7);
        assert_eq!(c.torque(3, 50.0, dq, 23.7), -23.7);
    }

    #[test]
    fn damping_mode_applies_only_damping() {
        let mut c = command();
        c.servo[5] = false;
        assert_eq!(c.torque(5, 0.7, 2.0, 100.0), -c.kd[5] * 2.0);
    }

    #[test]
    fn motor_law_propagates_a_nan_state_as_numpy_does() {
        assert!(command().torque(0, f64::NAN, 0.0, 23.7).is_nan());
        assert!(command().torque(0, 0.0, f64::NAN, 23.7).is_nan());
    }

    #[test]
    fn validate_names_a_non_finite_field_and_a_negative_gain() {
        let mut c = command();
        assert!(c.validate().is_ok());
        c.dq[2] = f64::NAN;
        assert!(c
            .validate()
            .unwrap_err()
            .to_string()
            .contains("MotorCommand.dq"));
        let mut c = command();
        c.kd[7] = -1.0;
        assert!(c
            .validate()
            .unwrap_err()
            .to_string()
            .contains("MotorCommand.kd"));
    }

    #[test]
    fn readings_add_bias_scale_offset_and_noise_in_place() {
        let mut noise_std = [0.0; NOISY_SIZE];
        noise_std[0] = 0.5; // gyro x
        noise_std[42] = 2.0; // foot FR
        let model = ReadingModel {
            noise_std,
            imu_bias: [0.1, 0.0, 0.0, 0.0, 0.0, 0.2],
            foot_force_scale: 3.0,
            foot_force_offset: 1.0,
        };
        let mut raw = [0.0; RAW_SIZE];
        raw[0] = 1.0;
        raw[4] = 1.0;
        raw[9] = 9.81;
        raw[10] = 0.3;
        raw[34] = 10.0;
        let tau = [4.0; NUM_MOTORS];
        let normal = [1.0; NOISY_SIZE];
        let mut out = [f64::NAN; READING_SIZE];
        model.fill(&raw, &tau, &normal, &mut out);
        assert_eq!(out[0], 1.0);
        assert_eq!(out[4], (1.0 + 0.1) + 0.5);
        assert_eq!(out[9], 9.81 + 0.2);
        assert_eq!(out[10], 0.3);
        assert_eq!(out[38], 4.0);
        assert_eq!(out[46], (10.0 * 3.0 + 1.0) + 2.0);
        assert_eq!(out[49], 1.0);
        assert!(out.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn contacts_are_classified_in_either_geom_order() {
        use GeomClass::*;
        let c = ContactClassifier::new(vec![Terrain, Falls, Foot(0), Foot(3), Other]);
        assert!(!c.any_fall_contact([(0, 2), (3, 0), (1, 4)]));
        assert!(c.any_fall_contact([(0, 2), (0, 1)]));
        assert!(c.any_fall_contact([(1, 0)]));
        assert_eq!(
            c.foot_contacts([(3, 0), (2, 4)]),
            [false, false, false, true]
        );
        assert_eq!(c.foot_contacts([(0, 2)]), [true, false, false, false]);
        assert_eq!(c.foot_contacts([(-1, 9)]), [false; 4]);
    }

    #[test]
    fn roll_pitch_of_a_rotation_about_x_and_about_y() {
        let h = 0.3_f64;
        let (r, p) = roll_pitch([h.cos(), h.sin(), 0.0, 0.0]);
        assert!((r - 2.0 * h).abs() < 1e-12 && p.abs() < 1e-12);
        let (r, p) = roll_pitch([h.cos(), 0.0, h.sin(), 0.0]);
        assert!(r.abs() < 1e-12 && (p - 2.0 * h).abs() < 1e-12);
    }
}
