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

    /// One tick from validated `sensors` and their leg kinematics.
    pub fn step(
        &mut self,
        sensors: &SensorInput,
        legs: &[LegKinematics; NUM_LEGS],
    ) -> Result<&EstimatorOutput> {
        let input = EstimatorInput {
            quaternion: sensors.quaternion,
            gyro: Vector3::from(sensors.gyroscope),
            accel: Vector3::from(sensors.accelerometer),
            foot_pos_body: legs.map(|l| l.p_body),
            foot_vel_body: self.rolling_corrected_foot_velocities(sensors, legs),
            foot_force: sensors.foot_force,
            dt: self.dt,
        };
        self.estimator.step(&input)
    }

    /// The estimator (map, plane, state).
    pub fn estimator(&self) -> &StateEstimator {
        &self.estimator
    }

    /// Foot-centre velocities relative to the trunk (body frame) with the rolling of the foot
    /// sphere removed. A stance foot rolls with its calf: its centre moves by Omega x (r n) in
    /// the world (Omega the calf's angular velocity, n the ground normal), which a
    /// stationary-foot leg odometry would otherwise read as trunk motion (5-10 % of the walking
    /// speed for a 2 cm foot).
    fn rolling_corrected_foot_velocities(
        &self,
        sensors: &SensorInput,
        legs: &[LegKinematics; NUM_LEGS],
    ) -> [Vector3<f64>; NUM_LEGS] {
        let rot = *sensors.orientation().to_rotation_matrix().matrix();
        let omega_world = rot * Vector3::from(sensors.gyroscope);
        let rn = self.estimator.output().plane.normal * self.estimator.config().foot_radius;
        let mut out = [Vector3::zeros(); NUM_LEGS];
        for (i, o) in out.iter_mut().enumerate() {
            let calf =
                omega_world + rot * calf_angular_velocity(&sensors.leg_q(i), &sensors.leg_dq(i));
            *o = legs[i].v_body - rot.transpose() * calf.cross(&rn);
        }
        out
    }
}
