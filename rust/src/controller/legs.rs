//! Leg control: stance legs realise the MPC's ground reaction force through the Jacobian
//! transpose; swing legs track their trajectory with a Cartesian PD plus feed-forward.

use nalgebra::{Matrix3, Vector3};

use crate::robot::{foot_jacobian, foot_position, Leg, NUM_LEGS};

use super::io::SensorInput;

/// Swing-leg gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingGains {
    /// Cartesian stiffness, N/m.
    pub kp: f64,
    /// Cartesian damping, N s/m.
    pub kd: f64,
    /// Joint damping toward the desired joint velocity, N m s/rad.
    pub joint_kd: f64,
}

impl Default for SwingGains {
    fn default() -> Self {
        Self {
            kp: 1500.0,
            kd: 30.0,
            joint_kd: 1.0,
        }
    }
}

/// Joint torques of a stance leg that push the ground with `f_world` (the force the ground
/// exerts on the foot): tau = -J^T R^T f, with J the foot Jacobian in the body frame and R the
/// body-to-world rotation.
pub fn stance_torque(
    jacobian: &Matrix3<f64>,
    r_wb: &Matrix3<f64>,
    f_world: &Vector3<f64>,
) -> Vector3<f64> {
    -(jacobian.transpose() * (r_wb.transpose() * f_world))
}

/// One leg's kinematic state, all relative to the trunk.
#[derive(Debug, Clone, Copy)]
pub struct LegKinematics {
    /// Foot position relative to the trunk origin, body frame, m.
    pub p_body: Vector3<f64>,
    /// Foot velocity relative to the trunk, body frame, m/s (J dq).
    pub v_body: Vector3<f64>,
    /// Foot Jacobian, body frame.
    pub jacobian: Matrix3<f64>,
}

/// Foot positions, velocities and Jacobians of all legs from the joint readings.
pub fn leg_kinematics(sensors: &SensorInput) -> [LegKinematics; NUM_LEGS] {
    Leg::ALL.map(|leg| {
        let i = leg.index();
        let q = sensors.leg_q(i);
        let j = foot_jacobian(leg, &q);
        LegKinematics {
            p_body: foot_position(leg, &q),
            v_body: j * sensors.leg_dq(i),
            jacobian: j,
        }
    })
}

/// The base state the swing controller needs, world frame.
#[derive(Debug, Clone, Copy)]
pub struct BaseKinematics {
    /// Trunk origin, m.
    pub position: Vector3<f64>,
    /// Trunk origin velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Body-to-world rotation.
    pub rotation: Matrix3<f64>,
    /// Angular velocity, world frame, rad/s.
    pub omega: Vector3<f64>,
}

/// Swing-leg command: feed-forward torque from the Cartesian PD (through J^T) and a desired
/// joint velocity for the motor's own damping term.
#[derive(Debug, Clone, Copy)]
pub struct SwingCommand {
    /// Feed-forward torque, N m.
    pub tau: Vector3<f64>,
    /// Desired joint velocity, rad/s.
    pub dq: Vector3<f64>,
}

/// Cartesian PD toward (`p_des`, `v_des`) in the world, mapped through J^T; the desired joint
/// velocity is J^-1 of the desired foot velocity relative to the moving trunk.
pub fn swing_command(
    leg: &LegKinematics,
    base: &BaseKinematics,
    p_des: &Vector3<f64>,
    v_des: &Vector3<f64>,
    gains: &SwingGains,
) -> SwingCommand {
    let r = &base.rotation;
    let lever = r * leg.p_body;
    let p_foot = base.position + lever;
    let v_foot = base.velocity + base.omega.cross(&lever) + r * leg.v_body;
    let f = gains.kp * (p_des - p_foot) + gains.kd * (v_des - v_foot);
    let tau = leg.jacobian.transpose() * (r.transpose() * f);
    let v_rel_des = r.transpose() * (v_des - base.velocity - base.omega.cross(&lever));
    let dq = leg
        .jacobian
        .try_inverse()
        .map(|ji| ji * v_rel_des)
        .filter(|dq| dq.iter().all(|v| v.is_finite()))
        .unwrap_or_else(Vector3::zeros);
    SwingCommand { tau, dq }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stance_torque_balances_the_ground_force_through_the_jacobian() {
        let j = Matrix3::new(0.0, -0.2, -0.1, 0.25, 0.0, 0.0, 0.05, 0.1, 0.2);
        let r = *nalgebra::Rotation3::from_euler_angles(0.1, -0.2, 0.7).matrix();
        let f = Vector3::new(3.0, -2.0, 40.0);
        let tau = stance_torque(&j, &r, &f);
        // Virtual work: tau . dq = -(R^T f) . (J dq) for any dq.
        let dq = Vector3::new(0.3, -0.1, 0.2);
        assert!((tau.dot(&dq) + (r.transpose() * f).dot(&(j * dq))).abs() < 1e-12);
    }

    #[test]
    fn swing_command_is_zero_on_target_with_matching_velocity() {
        let j = Matrix3::new(0.0, -0.2, -0.1, 0.25, 0.0, 0.0, 0.05, 0.1, 0.2);
        let leg = LegKinematics {
            p_body: Vector3::new(0.2, -0.13, -0.28),
            v_body: Vector3::zeros(),
            jacobian: j,
        };
        let base = BaseKinematics {
            position: Vector3::new(1.0, 2.0, 0.3),
            velocity: Vector3::new(0.5, 0.0, 0.0),
            rotation: Matrix3::identity(),
            omega: Vector3::zeros(),
        };
        let p = base.position + leg.p_body;
        let cmd = swing_command(&leg, &base, &p, &base.velocity, &SwingGains::default());
        assert!(cmd.tau.norm() < 1e-12 && cmd.dq.norm() < 1e-12);
    }
}
