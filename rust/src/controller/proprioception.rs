//! The proprioceptive estimation pipeline of one tick (docs/tick_dataflow.md, "Estimation steps"):
//! leg kinematics in, contact + Kalman filter + terrain map + support plane out. The controller and
//! the offline replay of a recorded LowState stream run this same code, so replayed estimates
//! equal the online ones.

use nalgebra::{Matrix3, Vector3};

use crate::error::Result;
use crate::estimator::{EstimatorConfig, EstimatorInput, EstimatorOutput, StateEstimator};
use crate::robot::{calf_angular_velocity, NUM_LEGS};

use super::io::SensorInput;
use super::legs::{leg_kinematics, LegKinematics};

/// Estimation from LowState fields alone.
pub struct Proprioception {
    estimator: StateEstimator,
    dt: f64,
    /// Foot normal forces of the previous tick, N (None right after a reset).
    last_force: Option<[f64; NUM_LEGS]>,
    /// The previous tick's LowState fields, to detect a repeated state.
    last_sensors: Option<SensorInput>,
    /// Ticks whose LowState fields repeated the previous tick's bit for bit, since construction.
    repeated_states: u64,
}

impl Proprioception {
    /// Builds the estimator for a control period `dt` (s).
    pub fn new(cfg: EstimatorConfig, dt: f64) -> Result<Self> {
        Ok(Self {
            estimator: StateEstimator::new(cfg)?,
            dt,
            last_force: None,
            last_sensors: None,
            repeated_states: 0,
        })
    }

    /// Restarts at trunk `position` (world, m) with the robot standing on its four feet.
    pub fn reset(&mut self, position: Vector3<f64>, sensors: &SensorInput) -> Result<()> {
        sensors.validate()?;
        let legs = leg_kinematics(sensors);
        self.last_force = None;
        self.last_sensors = None;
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
        // A LowState lost on the link is handed on again by the driver: the sensor noise makes
        // two genuine states differ in some bit, so an identical one is a repeat (its IMU part
        // is also counted as stale by the estimator).
        if self.last_sensors.as_ref() == Some(sensors) {
            self.repeated_states += 1;
        }
        self.last_sensors = Some(*sensors);
        let rot = *sensors.orientation().to_rotation_matrix().matrix();
        let roll = self.foot_roll_velocities(sensors, &rot);
        let (shift, shift_rate) = self.compression(sensors, &rot);
        let input = EstimatorInput {
            quaternion: sensors.quaternion,
            gyro: Vector3::from(sensors.gyroscope),
            accel: Vector3::from(sensors.accelerometer),
            foot_pos_body: std::array::from_fn(|i| legs[i].p_body + shift[i]),
            foot_vel_body: std::array::from_fn(|i| {
                legs[i].v_body - rot.transpose() * roll[i] + shift_rate[i]
            }),
            foot_roll_velocity: roll,
            foot_force: sensors.foot_force,
            scheduled_swing: *scheduled_swing,
            dt: self.dt,
        };
        self.estimator.step(&input)
    }

    /// LowStates that repeated the previous tick's bit for bit (lost packets handed on by the
    /// driver), since construction.
    pub fn repeated_states(&self) -> u64 {
        self.repeated_states
    }

    /// The estimator (map, plane, state).
    pub fn estimator(&self) -> &StateEstimator {
        &self.estimator
    }

    /// Mutable estimator, for a direct map write (a step found by an early touchdown).
    pub fn estimator_mut(&mut self) -> &mut StateEstimator {
        &mut self.estimator
    }

    /// Offsets (body frame, m) from each foot centre to where the centre of the undeformed foot
    /// would be, c F n with c `foot_compliance`, F the normal force (force_scale x the reading
    /// corrected by the learnt offset and gain, >= 0)
    /// and n the last plane normal, and their rates (m/s, from the previous tick's force).
    /// A loaded foot sinks (MuJoCo: ~1.7 mm at touchdown to ~3.4 mm at 130 N) and rises again as
    /// the load comes off; the filter trusts the vertical odometry from contact onset to the
    /// scheduled lift-off, when the foot is still loaded, so without this the net sink of every
    /// stance reads as the trunk rising (measured on flat ground: 0.2 cm/s at 0.5 m/s, 1.4 cm/s
    /// at 1 m/s). Zero offsets when `foot_compliance` is 0 (the default).
    fn compression(
        &mut self,
        sensors: &SensorInput,
        rot: &Matrix3<f64>,
    ) -> ([Vector3<f64>; NUM_LEGS], [Vector3<f64>; NUM_LEGS]) {
        let cfg = self.estimator.config();
        let corrected = self
            .estimator
            .force_sensors()
            .corrected(&sensors.foot_force);
        let n_body = rot.transpose() * self.estimator.output().plane.normal;
        let force: [f64; NUM_LEGS] =
            std::array::from_fn(|i| (corrected[i] * cfg.contact.force_scale).max(0.0));
        let last = self.last_force.unwrap_or(force);
        self.last_force = Some(force);
        let c = cfg.foot_compliance;
        (
            std::array::from_fn(|i| n_body * (c * force[i])),
            std::array::from_fn(|i| n_body * (c * (force[i] - last[i]) / self.dt)),
        )
    }

    /// Velocity of each foot centre in the world if its foot rolls without slipping on the
    /// last support plane: Omega x (r n), Omega the calf's angular velocity, n the plane normal,
    /// r the foot radius less the estimated sole sink (the sunk sphere rolls on r - s).
    /// A stance foot rolls with its calf, so its centre moves by this while its sole point stays;
    /// a stationary-foot odometry that ignored it would read 5-10 % of the walking speed as trunk
    /// lag (2 cm foot).
    /// `rot` is the body-to-world rotation of `sensors`.
    fn foot_roll_velocities(
        &self,
        sensors: &SensorInput,
        rot: &Matrix3<f64>,
    ) -> [Vector3<f64>; NUM_LEGS] {
        let omega_world = rot * Vector3::from(sensors.gyroscope);
        let rn = self.estimator.output().plane.normal * self.estimator.effective_foot_radius();
        std::array::from_fn(|i| {
            let calf =
                omega_world + rot * calf_angular_velocity(&sensors.leg_q(i), &sensors.leg_dq(i));
            calf.cross(&rn)
        })
    }
}
