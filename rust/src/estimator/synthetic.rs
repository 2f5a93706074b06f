//! Synthetic sensor streams for tests and benchmarks: a kinematic trot over a plane.
//!
//! Not a physics simulation: the trunk moves at constant velocity at a fixed height above the
//! ground plane with a fixed heading; each foot rests at a foothold during its stance and follows a
//! sine-arc swing to the next one; the force reading is a constant share of the weight in stance.
//! The stream is exactly consistent (what the estimator should reconstruct) plus optional seeded
//! sensor noise and pseudo-contact (the force reading drops during part of the stance).

use nalgebra::{Rotation3, UnitQuaternion, Vector2, Vector3};

use super::input::EstimatorInput;
use super::GRAVITY;
use crate::plane::Plane;

/// Seeded pseudo-random numbers (xorshift64*), so tests need no extra crate.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator from `seed` (any value).
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// Parameters of the synthetic walk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkConfig {
    /// Ground plane.
    pub ground: Plane,
    /// Horizontal trunk velocity, world, m/s.
    pub velocity_xy: Vector2<f64>,
    /// Heading, rad.
    pub yaw: f64,
    /// Trunk height above the ground under it, m.
    pub height: f64,
    /// Gait period, s; trot with duty factor `duty`.
    pub period: f64,
    pub duty: f64,
    /// Swing apex above the straight line between footholds, m.
    pub step_height: f64,
    /// Foot sphere radius, m.
    pub foot_radius: f64,
    /// Tick, s.
    pub dt: f64,
    /// Force reading of a stance foot, sensor units.
    pub stance_force: f64,
    /// Fraction of each stance (centred) during which the force reads `pseudo_force` instead.
    pub pseudo_fraction: f64,
    pub pseudo_force: f64,
    /// Noise standard deviations: accelerometer m/s^2, gyro rad/s, foot kinematics m,
    /// foot velocity m/s, force sensor units.
    pub accel_noise: f64,
    pub gyro_noise: f64,
    pub foot_noise: f64,
    pub foot_vel_noise: f64,
    pub force_noise: f64,
    pub seed: u64,
}

impl Default for WalkConfig {
    /// Go1-like trot at 0.4 m/s on flat ground, no noise.
    fn default() -> Self {
        Self {
            ground: Plane::flat(0.0),
            velocity_xy: Vector2::new(0.4, 0.0),
            yaw: 0.0,
            height: 0.30,
            period: 0.5,
            duty: 0.5,
            step_height: 0.08,
            foot_radius: 0.02,
            dt: 0.002,
            stance_force: 60.0,
            pseudo_fraction: 0.0,
            pseudo_force: 2.0,
            accel_noise: 0.0,
            gyro_noise: 0.0,
            foot_noise: 0.0,
            foot_vel_noise: 0.0,
            force_noise: 0.0,
            seed: 1,
        }
    }
}

/// Nominal foot xy relative to the trunk, body frame (FR, FL, RR, RL).
pub const FOOT_OFFSETS: [[f64; 2]; 4] =
    [[0.19, -0.13], [0.19, 0.13], [-0.19, -0.13], [-0.19, 0.13]];
/// Trot phase offsets (FR + RL, then FL + RR).
const PHASE: [f64; 4] = [0.0, 0.5, 0.5, 0.0];

/// Ground truth at a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub feet: [Vector3<f64>; 4],
    pub in_stance: [bool; 4],
}

/// The walk generator; [`SyntheticWalk::next`] advances one tick.
#[derive(Debug, Clone)]
pub struct SyntheticWalk {
    cfg: WalkConfig,
    rotation: Rotation3<f64>,
    rng: Rng,
    tick: u64,
}

impl SyntheticWalk {
    /// Starts at t = 0 with the trunk above the world origin.
    pub fn new(cfg: WalkConfig) -> Self {
        Self {
            rotation: Rotation3::from_axis_angle(&Vector3::z_axis(), cfg.yaw),
            rng: Rng::new(cfg.seed),
            tick: 0,
            cfg,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &WalkConfig {
        &self.cfg
    }

    /// Orientation as (w, x, y, z).
    pub fn quaternion(&self) -> [f64; 4] {
        let q = UnitQuaternion::from_rotation_matrix(&self.rotation);
        [q.w, q.i, q.j, q.k]
    }

    fn ground_z(&self, xy: Vector2<f64>) -> f64 {
        self.cfg.ground.height_at(xy.x, xy.y)
    }

    fn base_xy(&self, t: f64) -> Vector2<f64> {
        self.cfg.velocity_xy * t
    }

    /// Foot centre resting on the ground at `xy`.
    fn rest(&self, xy: Vector2<f64>) -> Vector3<f64> {
        let n = self.cfg.ground.normal;
        let g = Vector3::new(xy.x, xy.y, self.ground_z(xy));
        g + n * self.cfg.foot_radius
    }

    fn foothold(&self, leg: usize, t_stance_start: f64) -> Vector3<f64> {
        let t_mid = t_stance_start + 0.5 * self.cfg.duty * self.cfg.period;
        let off = self.rotation * Vector3::new(FOOT_OFFSETS[leg][0], FOOT_OFFSETS[leg][1], 0.0);
        self.rest(self.base_xy(t_mid) + off.xy())
    }

    /// Foot position, velocity and stance flag of `leg` at time `t`.
    fn foot(&self, leg: usize, t: f64) -> (Vector3<f64>, Vector3<f64>, bool) {
        let (period, duty) = (self.cfg.period, self.cfg.duty);
        let phase = (t / period + PHASE[leg]).rem_euclid(1.0);
        let t_start = t - phase * period;
        if phase < duty {
            return (self.foothold(leg, t_start), Vector3::zeros(), true);
        }
        let a = self.foothold(leg, t_start);
        let b = self.foothold(leg, t_start + period);
        let ts = (1.0 - duty) * period;
        let s = (phase - duty) / (1.0 - duty);
        let arc = self.cfg.step_height * (std::f64::consts::PI * s).sin();
        let darc =
            self.cfg.step_height * std::f64::consts::PI * (std::f64::consts::PI * s).cos() / ts;
        let p = a + (b - a) * s + Vector3::new(0.0, 0.0, arc);
        let v = (b - a) / ts + Vector3::new(0.0, 0.0, darc);
        (p, v, false)
    }

    /// Ground truth at tick `tick`.
    pub fn truth_at(&self, tick: u64) -> Truth {
        let t = tick as f64 * self.cfg.dt;
        let xy = self.base_xy(t);
        let n = self.cfg.ground.normal;
        let grad = Vector2::new(-n.x / n.z, -n.y / n.z);
        let position = Vector3::new(xy.x, xy.y, self.ground_z(xy) + self.cfg.height);
        let v = self.cfg.velocity_xy;
        let velocity = Vector3::new(v.x, v.y, grad.dot(&v));
        let mut feet = [Vector3::zeros(); 4];
        let mut in_stance = [false; 4];
        for leg in 0..4 {
            let (p, _, s) = self.foot(leg, t);
            feet[leg] = p;
            in_stance[leg] = s;
        }
        Truth {
            position,
            velocity,
            feet,
            in_stance,
        }
    }

    /// Arguments for `StateEstimator::reset` at t = 0 (position, quaternion, feet in the body).
    pub fn reset_args(&self) -> (Vector3<f64>, [f64; 4], [Vector3<f64>; 4]) {
        let truth = self.truth_at(0);
        let inv = self.rotation.inverse();
        let feet = truth.feet.map(|f| inv * (f - truth.position));
        (truth.position, self.quaternion(), feet)
    }

    /// The sensor input of the next tick and its ground truth.
    pub fn next_input(&mut self) -> (EstimatorInput, Truth) {
        self.tick += 1;
        let cfg = self.cfg;
        let t = self.tick as f64 * cfg.dt;
        let truth = self.truth_at(self.tick);
        let inv = self.rotation.inverse();
        let mut foot_pos_body = [Vector3::zeros(); 4];
        let mut foot_vel_body = [Vector3::zeros(); 4];
        let mut foot_force = [0.0; 4];
        for leg in 0..4 {
            let (p, v, stance) = self.foot(leg, t);
            foot_pos_body[leg] = inv * (p - truth.position) + self.noise3(cfg.foot_noise);
            foot_vel_body[leg] = inv * (v - truth.velocity) + self.noise3(cfg.foot_vel_noise);
            let phase = (t / cfg.period + PHASE[leg]).rem_euclid(1.0) / cfg.duty;
            let pseudo = stance && (phase - 0.5).abs() < 0.5 * cfg.pseudo_fraction;
            let f = match (stance, pseudo) {
                (true, false) => cfg.stance_force,
                (true, true) => cfg.pseudo_force,
                _ => 0.0,
            };
            foot_force[leg] = f + cfg.force_noise * self.rng.normal();
        }
        let accel = inv * Vector3::new(0.0, 0.0, GRAVITY) + self.noise3(cfg.accel_noise);
        let gyro = self.noise3(cfg.gyro_noise);
        let input = EstimatorInput {
            quaternion: self.quaternion(),
            gyro,
            accel,
            foot_pos_body,
            foot_vel_body,
            foot_roll_velocity: [Vector3::zeros(); 4],
            foot_force,
            // The walker's own schedule, as a controller would give it.
            scheduled_swing: truth.in_stance.map(|s| !s),
            dt: cfg.dt,
        };
        (input, truth)
    }

    fn noise3(&mut self, sigma: f64) -> Vector3<f64> {
        if sigma == 0.0 {
            return Vector3::zeros();
        }
        Vector3::new(self.rng.normal(), self.rng.normal(), self.rng.normal()) * sigma
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stance_feet_rest_on_the_ground_and_velocities_match_finite_differences() {
        let a = 10f64.to_radians();
        let walk = SyntheticWalk::new(WalkConfig {
            ground: Plane::through_point(&Vector3::zeros(), &Vector3::new(-a.sin(), 0.0, a.cos()))
                .unwrap(),
            yaw: 0.4,
            ..WalkConfig::default()
        });
        let r = walk.config().foot_radius;
        let dt = 1e-6;
        for k in [3u64, 100, 137, 260, 499] {
            let t = k as f64 * walk.config().dt;
            let truth = walk.truth_at(k);
            for leg in 0..4 {
                let (p, v, stance) = walk.foot(leg, t);
                assert_eq!(stance, truth.in_stance[leg]);
                let d = walk.config().ground.signed_distance(&p);
                if stance {
                    assert!((d - r).abs() < 1e-12 && v.norm() == 0.0);
                } else {
                    assert!(d > r - 1e-9);
                    let fd = (walk.foot(leg, t + dt).0 - walk.foot(leg, t - dt).0) / (2.0 * dt);
                    assert!((fd - v).norm() < 1e-5, "leg {leg} tick {k}");
                }
            }
        }
    }
}
