//! The estimator's input and its checks at the boundary (finite, plausible); errors name the field.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

use crate::error::{check_finite, Error, Result};

/// One tick of proprioceptive sensing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorInput {
    /// IMU orientation (w, x, y, z), body to world; normalised here if within tolerance of unit.
    pub quaternion: [f64; 4],
    /// Gyro rate, body frame, rad/s.
    pub gyro: Vector3<f64>,
    /// Accelerometer specific force, body frame, m/s^2 (+9.81 up at rest).
    pub accel: Vector3<f64>,
    /// Foot centres relative to the trunk origin, body frame, m (leg order FR, FL, RR, RL).
    pub foot_pos_body: [Vector3<f64>; 4],
    /// Velocities of the foot material points at the sole relative to the trunk, body frame,
    /// m/s: zero world velocity for a foot that neither slips nor lifts (for a rolling sphere
    /// foot, the centre's velocity minus `foot_roll_velocity` expressed in the body frame).
    pub foot_vel_body: [Vector3<f64>; 4],
    /// Velocity of each foot centre in the world when its foot rolls without slipping
    /// (Omega_calf x r n for a sphere of radius r on a plane with normal n), m/s; zero for point
    /// feet. A stance foot's state moves with it, so rolling is not read as the trunk lagging.
    pub foot_roll_velocity: [Vector3<f64>; 4],
    /// Foot force readings, sensor units (see `ContactConfig::force_scale`).
    pub foot_force: [f64; 4],
    /// Legs the controller is swinging this tick (its gait schedule); all false when unknown
    /// (e.g. a replay without the schedule). A swinging leg gives no leg odometry whatever the
    /// contact estimate says: the foot is being lifted before the force and the distance to the
    /// plane show it. Contact estimation itself (P(c), the decision) does not use it.
    pub scheduled_swing: [bool; 4],
    /// Time since the previous tick, s.
    pub dt: f64,
}

/// Plausibility limits; an input beyond them is rejected with `Error::OutOfRange`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutlierRules {
    /// Accepted tick length, s.
    pub dt_min: f64,
    pub dt_max: f64,
    /// Largest accepted |accel|, m/s^2 (Go1 IMU range is +-16 g ~ 157).
    pub max_accel: f64,
    /// Largest accepted |gyro|, rad/s (+-2000 deg/s ~ 35).
    pub max_gyro: f64,
    /// Accepted | |q| - 1 |; within it the quaternion is normalised.
    pub quaternion_norm_tolerance: f64,
    /// Largest accepted |foot_pos_body|, m (the Go1 foot is < 0.6 m from the trunk origin).
    pub max_foot_distance: f64,
    /// Largest accepted |foot_vel_body|, m/s.
    pub max_foot_speed: f64,
    /// Largest accepted |foot_force|, sensor units.
    pub max_foot_force: f64,
    /// Gate on a contact leg's odometry: if the normalised innovation squared of its velocity
    /// measurement (3 dof) exceeds this, the foot is moving (lift-off, slip) and the leg is treated
    /// as swinging for this tick. 16.3 is the chi-square 99.9 % quantile.
    pub leg_velocity_gate: f64,
}

impl Default for OutlierRules {
    fn default() -> Self {
        Self {
            dt_min: 1e-5,
            dt_max: 0.1,
            max_accel: 160.0,
            max_gyro: 35.0,
            quaternion_norm_tolerance: 0.1,
            max_foot_distance: 0.8,
            max_foot_speed: 50.0,
            max_foot_force: 1e4,
            leg_velocity_gate: 16.3,
        }
    }
}

impl OutlierRules {
    /// Checks the limits themselves.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [
            ("outliers.dt_min", self.dt_min),
            ("outliers.dt_max", self.dt_max),
            ("outliers.max_accel", self.max_accel),
            ("outliers.max_gyro", self.max_gyro),
            (
                "outliers.quaternion_norm_tolerance",
                self.quaternion_norm_tolerance,
            ),
            ("outliers.max_foot_distance", self.max_foot_distance),
            ("outliers.max_foot_speed", self.max_foot_speed),
            ("outliers.max_foot_force", self.max_foot_force),
            ("outliers.leg_velocity_gate", self.leg_velocity_gate),
        ] {
            check_finite(field, v)?;
            if v <= 0.0 {
                return Err(Error::OutOfRange {
                    field,
                    value: v,
                    min: 0.0,
                    max: f64::INFINITY,
                });
            }
        }
        if self.dt_max < self.dt_min {
            return Err(Error::InvalidConfig {
                field: "outliers.dt_max",
                reason: "must be >= outliers.dt_min",
            });
        }
        if self.quaternion_norm_tolerance >= 1.0 {
            return Err(Error::OutOfRange {
                field: "outliers.quaternion_norm_tolerance",
                value: self.quaternion_norm_tolerance,
                min: 0.0,
                max: 1.0,
            });
        }
        Ok(())
    }
}

const QUAT: [&str; 4] = [
    "estimator.quaternion[0]",
    "estimator.quaternion[1]",
    "estimator.quaternion[2]",
    "estimator.quaternion[3]",
];
const FOOT_POS: [&str; 4] = [
    "estimator.foot_pos_body[0]",
    "estimator.foot_pos_body[1]",
    "estimator.foot_pos_body[2]",
    "estimator.foot_pos_body[3]",
];
const FOOT_VEL: [&str; 4] = [
    "estimator.foot_vel_body[0]",
    "estimator.foot_vel_body[1]",
    "estimator.foot_vel_body[2]",
    "estimator.foot_vel_body[3]",
];
const FOOT_ROLL: [&str; 4] = [
    "estimator.foot_roll_velocity[0]",
    "estimator.foot_roll_velocity[1]",
    "estimator.foot_roll_velocity[2]",
    "estimator.foot_roll_velocity[3]",
];
const FOOT_FORCE: [&str; 4] = [
    "estimator.foot_force[0]",
    "estimator.foot_force[1]",
    "estimator.foot_force[2]",
    "estimator.foot_force[3]",
];

fn check_vec(field: &'static str, v: &Vector3<f64>) -> Result<()> {
    for &x in v.iter() {
        check_finite(field, x)?;
    }
    Ok(())
}

fn check_norm(field: &'static str, value: f64, max: f64) -> Result<()> {
    if value > max {
        return Err(Error::OutOfRange {
            field,
            value,
            min: 0.0,
            max,
        });
    }
    Ok(())
}

/// Checks `q` (w, x, y, z) and returns the body-to-world rotation matrix.
pub fn rotation_from_quaternion(q: &[f64; 4], tolerance: f64) -> Result<Matrix3<f64>> {
    for (field, &v) in QUAT.iter().zip(q) {
        check_finite(field, v)?;
    }
    let quat = Quaternion::new(q[0], q[1], q[2], q[3]);
    let norm = quat.norm();
    if (norm - 1.0).abs() > tolerance {
        return Err(Error::OutOfRange {
            field: "estimator.quaternion",
            value: norm,
            min: 1.0 - tolerance,
            max: 1.0 + tolerance,
        });
    }
    Ok(UnitQuaternion::from_quaternion(quat)
        .to_rotation_matrix()
        .into_inner())
}

/// Checks foot positions relative to the trunk.
pub fn check_foot_positions(feet: &[Vector3<f64>; 4], rules: &OutlierRules) -> Result<()> {
    for (field, f) in FOOT_POS.iter().zip(feet) {
        check_vec(field, f)?;
        check_norm(field, f.norm(), rules.max_foot_distance)?;
    }
    Ok(())
}

/// Checks every field of `input` (finite first, then the plausibility limits) and returns the
/// body-to-world rotation.
pub fn validate(input: &EstimatorInput, rules: &OutlierRules) -> Result<Matrix3<f64>> {
    let rotation = rotation_from_quaternion(&input.quaternion, rules.quaternion_norm_tolerance)?;
    check_vec("estimator.gyro", &input.gyro)?;
    check_vec("estimator.accel", &input.accel)?;
    for (field, v) in FOOT_POS.iter().zip(&input.foot_pos_body) {
        check_vec(field, v)?;
    }
    for (field, v) in FOOT_VEL.iter().zip(&input.foot_vel_body) {
        check_vec(field, v)?;
    }
    for (field, v) in FOOT_ROLL.iter().zip(&input.foot_roll_velocity) {
        check_vec(field, v)?;
    }
    for (field, &f) in FOOT_FORCE.iter().zip(&input.foot_force) {
        check_finite(field, f)?;
    }
    check_finite("estimator.dt", input.dt)?;
    for (field, &f) in FOOT_FORCE.iter().zip(&input.foot_force) {
        check_norm(field, f.abs(), rules.max_foot_force)?;
    }
    if !(rules.dt_min..=rules.dt_max).contains(&input.dt) {
        return Err(Error::OutOfRange {
            field: "estimator.dt",
            value: input.dt,
            min: rules.dt_min,
            max: rules.dt_max,
        });
    }
    check_norm("estimator.gyro", input.gyro.norm(), rules.max_gyro)?;
    check_norm("estimator.accel", input.accel.norm(), rules.max_accel)?;
    check_foot_positions(&input.foot_pos_body, rules)?;
    for (field, v) in FOOT_VEL.iter().zip(&input.foot_vel_body) {
        check_norm(field, v.norm(), rules.max_foot_speed)?;
    }
    for (field, v) in FOOT_ROLL.iter().zip(&input.foot_roll_velocity) {
        check_norm(field, v.norm(), rules.max_foot_speed)?;
    }
    Ok(rotation)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input() -> EstimatorInput {
        EstimatorInput {
            quaternion: [1.02, 0.0, 0.0, 0.0],
            gyro: Vector3::zeros(),
            accel: Vector3::new(0.0, 0.0, 9.81),
            foot_pos_body: [Vector3::new(0.2, 0.1, -0.3); 4],
            foot_vel_body: [Vector3::zeros(); 4],
            foot_roll_velocity: [Vector3::zeros(); 4],
            foot_force: [10.0; 4],
            scheduled_swing: [false; 4],
            dt: 0.002,
        }
    }

    #[test]
    fn a_near_unit_quaternion_is_normalised() {
        let r = validate(&input(), &OutlierRules::default()).unwrap();
        assert!((r - Matrix3::identity()).norm() < 1e-12);
    }

    #[test]
    fn non_finite_values_are_reported_before_range_violations() {
        let mut i = input();
        i.gyro.x = 100.0; // out of range
        i.foot_vel_body[3].z = f64::NAN;
        let e = validate(&i, &OutlierRules::default()).unwrap_err();
        assert!(
            matches!(
                e,
                Error::NonFinite {
                    field: "estimator.foot_vel_body[3]",
                    ..
                }
            ),
            "{e}"
        );
        i.foot_vel_body[3].z = 0.0;
        let e = validate(&i, &OutlierRules::default()).unwrap_err();
        assert!(
            matches!(
                e,
                Error::OutOfRange {
                    field: "estimator.gyro",
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn implausible_values_name_their_field() {
        let rules = OutlierRules::default();
        let mut i = input();
        i.foot_force[1] = 2e4;
        assert!(validate(&i, &rules)
            .unwrap_err()
            .to_string()
            .starts_with("estimator.foot_force[1]"));
        let mut i = input();
        i.foot_pos_body[0].x = 1.0;
        assert!(validate(&i, &rules)
            .unwrap_err()
            .to_string()
            .starts_with("estimator.foot_pos_body[0]"));
        let mut i = input();
        i.accel.z = 200.0;
        assert!(validate(&i, &rules)
            .unwrap_err()
            .to_string()
            .starts_with("estimator.accel"));
    }
}
