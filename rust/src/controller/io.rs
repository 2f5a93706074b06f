//! The controller's boundary: Go1 `LowState` fields and a user command in, `LowCmd` motor
//! fields out. Every input is checked here, once, with errors that name the field.

use nalgebra::{UnitQuaternion, Vector3};

use crate::error::{check_all_finite, check_finite, Error, Result};
use crate::gait::GaitKind;
use crate::plane::Plane;
use crate::robot::NUM_JOINTS;

/// The LowState fields the controller reads (SI units, Go1 motor order FR, FL, RR, RL x hip,
/// thigh, calf).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorInput {
    /// IMU orientation (w, x, y, z), body to world.
    pub quaternion: [f64; 4],
    /// IMU angular velocity, body frame, rad/s.
    pub gyroscope: [f64; 3],
    /// IMU specific force, body frame, m/s^2.
    pub accelerometer: [f64; 3],
    /// Motor positions, rad.
    pub q: [f64; NUM_JOINTS],
    /// Motor velocities, rad/s.
    pub dq: [f64; NUM_JOINTS],
    /// Foot force sensor readings, sensor units.
    pub foot_force: [f64; 4],
}

impl Default for SensorInput {
    fn default() -> Self {
        Self {
            quaternion: [1.0, 0.0, 0.0, 0.0],
            gyroscope: [0.0; 3],
            accelerometer: [0.0, 0.0, crate::robot::GRAVITY],
            q: [0.0; NUM_JOINTS],
            dq: [0.0; NUM_JOINTS],
            foot_force: [0.0; 4],
        }
    }
}

impl SensorInput {
    /// Checks that every field is finite and the quaternion has unit norm (within 10 %).
    pub fn validate(&self) -> Result<()> {
        check_all_finite("low_state.quaternion", &self.quaternion)?;
        check_all_finite("low_state.gyroscope", &self.gyroscope)?;
        check_all_finite("low_state.accelerometer", &self.accelerometer)?;
        check_all_finite("low_state.q", &self.q)?;
        check_all_finite("low_state.dq", &self.dq)?;
        check_all_finite("low_state.foot_force", &self.foot_force)?;
        let n = self.quaternion.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(0.9..=1.1).contains(&n) {
            return Err(Error::OutOfRange {
                field: "low_state.quaternion (norm)",
                value: n,
                min: 0.9,
                max: 1.1,
            });
        }
        Ok(())
    }

    /// The orientation as a normalised unit quaternion.
    pub fn orientation(&self) -> UnitQuaternion<f64> {
        let [w, x, y, z] = self.quaternion;
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z))
    }

    /// Joint angles of one leg.
    pub fn leg_q(&self, leg: usize) -> Vector3<f64> {
        Vector3::new(self.q[3 * leg], self.q[3 * leg + 1], self.q[3 * leg + 2])
    }

    /// Joint velocities of one leg.
    pub fn leg_dq(&self, leg: usize) -> Vector3<f64> {
        Vector3::new(self.dq[3 * leg], self.dq[3 * leg + 1], self.dq[3 * leg + 2])
    }
}

/// What the user asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UserCommand {
    /// Forward velocity in the heading frame, m/s.
    pub vx: f64,
    /// Lateral velocity, m/s (left positive).
    pub vy: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
    /// Trunk origin height above the support plane, m.
    pub body_height: f64,
    /// Gait to walk with.
    pub gait: GaitKind,
    /// Body pitch offset from the slope-aligned attitude, rad (positive nose down).
    pub pitch: f64,
    /// Body roll offset from the slope-aligned attitude, rad.
    pub roll: f64,
}

impl Default for UserCommand {
    /// Zero velocity at 0.28 m in a trot (trotting in place): the default every Python
    /// `Command` has carried into the controller, so walks that leave `gait` out trot.
    fn default() -> Self {
        Self {
            vx: 0.0,
            vy: 0.0,
            yaw_rate: 0.0,
            body_height: 0.28,
            gait: GaitKind::Trot,
            pitch: 0.0,
            roll: 0.0,
        }
    }
}

fn check_range(field: &'static str, value: f64, min: f64, max: f64) -> Result<()> {
    check_finite(field, value)?;
    if value < min || value > max {
        return Err(Error::OutOfRange {
            field,
            value,
            min,
            max,
        });
    }
    Ok(())
}

impl UserCommand {
    /// Checks finiteness and the documented ranges.
    pub fn validate(&self) -> Result<()> {
        check_range("command.vx", self.vx, -2.0, 2.0)?;
        check_range("command.vy", self.vy, -1.0, 1.0)?;
        check_range("command.yaw_rate", self.yaw_rate, -3.0, 3.0)?;
        check_range("command.body_height", self.body_height, 0.15, 0.40)?;
        check_range("command.pitch", self.pitch, -0.6, 0.6)?;
        check_range("command.roll", self.roll, -0.6, 0.6)?;
        Ok(())
    }
}

/// A base state supplied by the caller (state source "truth"), world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SuppliedBaseState {
    /// Trunk origin, m.
    pub position: Vector3<f64>,
    /// Orientation (w, x, y, z), body to world.
    pub quaternion: [f64; 4],
    /// Trunk origin velocity, world frame, m/s.
    pub velocity: Vector3<f64>,
    /// Angular velocity, body frame, rad/s.
    pub omega_body: Vector3<f64>,
    /// Support plane under the robot.
    pub plane: Plane,
}

impl SuppliedBaseState {
    /// Checks that every value is finite.
    pub fn validate(&self) -> Result<()> {
        check_all_finite("base.position", self.position.as_slice())?;
        check_all_finite("base.quaternion", &self.quaternion)?;
        check_all_finite("base.velocity", self.velocity.as_slice())?;
        check_all_finite("base.omega_body", self.omega_body.as_slice())?;
        check_all_finite("base.plane_normal", self.plane.normal.as_slice())?;
        check_finite("base.plane_d", self.plane.d)?;
        Ok(())
    }
}

/// The per-motor fields of a Go1 `LowCmd`, applied by the motor as
/// tau = tau_ff + kp (q_des - q) + kd (dq_des - dq).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorOutput {
    /// Feed-forward torque, N m.
    pub tau: [f64; NUM_JOINTS],
    /// Desired position, rad.
    pub q: [f64; NUM_JOINTS],
    /// Desired velocity, rad/s.
    pub dq: [f64; NUM_JOINTS],
    /// Position gain, N m/rad.
    pub kp: [f64; NUM_JOINTS],
    /// Velocity gain, N m s/rad.
    pub kd: [f64; NUM_JOINTS],
}

impl Default for MotorOutput {
    fn default() -> Self {
        Self {
            tau: [0.0; NUM_JOINTS],
            q: [0.0; NUM_JOINTS],
            dq: [0.0; NUM_JOINTS],
            kp: [0.0; NUM_JOINTS],
            kd: [0.0; NUM_JOINTS],
        }
    }
}

impl MotorOutput {
    /// Fails if any field is not finite: the last line of defence before a motor.
    pub fn check_finite(&self) -> Result<()> {
        check_all_finite("motor_output.tau", &self.tau)?;
        check_all_finite("motor_output.q", &self.q)?;
        check_all_finite("motor_output.dq", &self.dq)?;
        check_all_finite("motor_output.kp", &self.kp)?;
        check_all_finite("motor_output.kd", &self.kd)?;
        Ok(())
    }
}
