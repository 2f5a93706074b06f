//! Disturbance observer: the part of the body's measured acceleration that the MPC's
//! single-rigid-body model does not explain (joint friction and damping, leg dynamics, model
//! mass errors), low-passed and fed back to the MPC as a known affine term.
//!
//! Without it, joint friction in the stance legs acts as an unmodelled backward force that
//! grows with speed; below the COM it also pitches the body nose-down, stride after stride.

use nalgebra::{Matrix3, Vector3};

use crate::robot::NUM_LEGS;

/// Observer settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisturbanceConfig {
    /// Turn the observer on.
    pub enabled: bool,
    /// Low-pass time constant, s.
    pub time_constant_s: f64,
    /// Largest linear disturbance acceleration, per axis, m/s^2.
    pub max_linear: f64,
    /// Largest angular disturbance acceleration, per axis, rad/s^2.
    pub max_angular: f64,
}

impl Default for DisturbanceConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            time_constant_s: 0.3,
            max_linear: 3.0,
            max_angular: 15.0,
        }
    }
}

/// The observer's state.
#[derive(Debug, Clone, Copy)]
pub struct DisturbanceObserver {
    cfg: DisturbanceConfig,
    prev: Option<(Vector3<f64>, Vector3<f64>)>,
    /// Estimated unmodelled linear acceleration of the COM, world, m/s^2.
    pub linear: Vector3<f64>,
    /// Estimated unmodelled angular acceleration, world, rad/s^2.
    pub angular: Vector3<f64>,
}

/// What the model predicts for one tick: the forces applied and where, and the body model.
pub struct ModelTick<'a> {
    /// Ground reaction forces applied during the tick (zero for swing legs), world, N.
    pub forces: &'a [Vector3<f64>; NUM_LEGS],
    /// Foot positions minus COM, world, m.
    pub levers: &'a [Vector3<f64>; NUM_LEGS],
    /// Inverse world inertia of the MPC model.
    pub inv_inertia_world: &'a Matrix3<f64>,
    /// Mass of the MPC model, kg.
    pub mass: f64,
    /// Gravity, m/s^2 (positive).
    pub gravity: f64,
}

impl DisturbanceObserver {
    /// A zeroed observer.
    pub fn new(cfg: DisturbanceConfig) -> Self {
        Self {
            cfg,
            prev: None,
            linear: Vector3::zeros(),
            angular: Vector3::zeros(),
        }
    }

    /// Forgets the history and the estimate.
    pub fn reset(&mut self) {
        *self = Self::new(self.cfg);
    }

    /// Updates with the COM velocity and angular velocity measured now (world) after a tick of
    /// `dt` during which `model` was applied.
    pub fn update(
        &mut self,
        v_com: &Vector3<f64>,
        omega: &Vector3<f64>,
        model: &ModelTick<'_>,
        dt: f64,
    ) {
        if !self.cfg.enabled {
            return;
        }
        if let Some((v_prev, w_prev)) = self.prev {
            let force: Vector3<f64> = model.forces.iter().sum();
            let torque: Vector3<f64> = model
                .levers
                .iter()
                .zip(model.forces.iter())
                .map(|(r, f)| r.cross(f))
                .sum();
            let a_model = force / model.mass - Vector3::new(0.0, 0.0, model.gravity);
            let alpha_model = model.inv_inertia_world * torque;
            let a_meas = (v_com - v_prev) / dt;
            let alpha_meas = (omega - w_prev) / dt;
            let k = dt / (self.cfg.time_constant_s + dt);
            self.linear += k * (a_meas - a_model - self.linear);
            self.angular += k * (alpha_meas - alpha_model - self.angular);
            let (ml, ma) = (self.cfg.max_linear, self.cfg.max_angular);
            self.linear = self.linear.map(|v| v.clamp(-ml, ml));
            self.angular = self.angular.map(|v| v.clamp(-ma, ma));
        }
        self.prev = Some((*v_com, *omega));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn observer_converges_to_a_constant_unmodelled_force() {
        let mut obs = DisturbanceObserver::new(DisturbanceConfig::default());
        let forces = [Vector3::new(0.0, 0.0, 32.0); NUM_LEGS];
        let levers = [Vector3::zeros(); NUM_LEGS];
        let inv = Matrix3::identity();
        let model = ModelTick {
            forces: &forces,
            levers: &levers,
            inv_inertia_world: &inv,
            mass: 13.0,
            gravity: crate::robot::GRAVITY,
        };
        // True dynamics: the model plus a -0.5 m/s^2 drag along x.
        let a_true = Vector3::new(-0.5, 0.0, 128.0 / 13.0 - 9.81);
        let mut v = Vector3::zeros();
        for _ in 0..2000 {
            obs.update(&v, &Vector3::zeros(), &model, 0.002);
            v += a_true * 0.002;
        }
        assert!((obs.linear.x + 0.5).abs() < 1e-6, "{}", obs.linear);
        assert!(obs.linear.z.abs() < 1e-6 && obs.angular.norm() < 1e-9);
    }

    #[test]
    fn observer_clamps_its_estimate() {
        let mut obs = DisturbanceObserver::new(DisturbanceConfig::default());
        let forces = [Vector3::zeros(); NUM_LEGS];
        let model = ModelTick {
            forces: &forces,
            levers: &forces,
            inv_inertia_world: &Matrix3::identity(),
            mass: 13.0,
            gravity: 0.0,
        };
        let mut v = Vector3::zeros();
        for _ in 0..5000 {
            obs.update(&v, &Vector3::zeros(), &model, 0.002);
            v.x += 100.0 * 0.002;
        }
        assert_eq!(obs.linear.x, 3.0);
    }
}
