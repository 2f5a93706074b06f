//! The proprioceptive estimation pipeline of one tick (DESIGN.md section 3, steps 1-4): leg
//! kinematics in, contact + Kalman filter + terrain map + support plane out. The controller and
//! the offline replay of a recorded LowState stream run this same code, so replayed estimates
//! equal the online ones.

use nalgebra::Vector3;

use crate::error::Result;
use crate::estimator::{EstimatorConfig, EstimatorInput, EstimatorOutput, StateEstimator};
use crate::robot::{calf_angular_velocity, NUM_LEGS};

use super::io::SensorInput;
use super::legs::{leg_kinematics, LegKinematics};

/// Estimation from LowState fields alone.
pub struct Proprioception {
    estimator: StateEstimator,
    dt: f64,
}

impl Proprioception {
    /// Builds the estimator for a control period `dt` (s).
    pub fn new(cfg: EstimatorConfig, dt: f64) -> Result<Self> {
        Ok(Self {
            estimator: StateEstimator::new(cfg)?,
            dt,
        })
    }

    /// Restarts at trunk `position` (world, m) with the robot standing on its four feet.
    pub fn reset(&mut self, position: Vector3<f64>, sensors: &SensorInput) -> Result<()> {
        sensors.validate()?;
        let legs = leg_kinematics(sensors);
        self.estimator
            .reset(position, sensors.quaternion, &legs.map(|l| l.p_body))
    }

    /// One tick from validated `sensors`, their leg kinematics and the legs the controller is
    /// swinging (all false when unknown).
    pub fn step(
        &mut self,
        sensors: &SensorInput,
        legs: &[LegKinematics; NUM_LEGS],
        scheduled_swing: &[bool; NUM_LEGS],
    ) -> Result<&EstimatorOutput> {
        let roll = self.foot_roll_velocities(sensors);
        let rot = *sensors.orientation().to_rotation_matrix().matrix();
        let input = EstimatorInput {
            quaternion: sensors.quaternion,
            gyro: Vector3::from(sensors.gyroscope),
            accel: Vector3::from(sensors.accelerometer),
            foot_pos_body: legs.map(|l| l.p_body),
            foot_vel_body: std::array::from_fn(|i| legs[i].v_body - rot.transpose() * roll[i]),
            foot_roll_velocity: roll,
            foot_force: sensors.foot_force,
            scheduled_swing: *scheduled_swing,
            dt: self.dt,
        };
        self.estimator.step(&input)
    }

    /// The estimator (map, plane, state).
    pub fn estimator(&self) -> &StateEstimator {
        &self.estimator
    }

    /// Velocity of each foot centre in the world if its foot rolls without slipping on the
    /// last support plane: Omega x (r n), Omega the calf's angular velocity, n the plane normal.
    /// A stance foot rolls with its calf, so its centre moves by this while its sole point stays;
    /// a stationary-foot odometry that ignored it would read 5-10 % of the walking speed as trunk
    /// lag (2 cm foot).
    fn foot_roll_velocities(&self, sensors: &SensorInput) -> [Vector3<f64>; NUM_LEGS] {
        let rot = *sensors.orientation().to_rotation_matrix().matrix();
        let omega_world = rot * Vector3::from(sensors.gyroscope);
        let rn = self.estimator.output().plane.normal * self.estimator.config().foot_radius;
        std::array::from_fn(|i| {
            let calf =
                omega_world + rot * calf_angular_velocity(&sensors.leg_q(i), &sensors.leg_dq(i));
            calf.cross(&rn)
        })
    }
}
