//! Foot-force calibration on the stand: the robot's known weight on four still feet.
//!
//! A foot sensor reads r_i = o_i + g_i F_i / s, with F_i the foot's normal force (N), s the
//! contact model's `force_scale` (N per sensor unit), o_i an offset and g_i a relative gain
//! (1 for a nominal sensor). When the robot stands still on four feet the loads are known from
//! statics: with x_i, y_i the horizontal coordinates of foot i relative to the centre of mass
//! (gravity-aligned frame, trunk orientation from the IMU), the vertical loads satisfy
//!
//!   sum_i F_i = m g,   sum_i F_i x_i = 0,   sum_i F_i y_i = 0
//!
//! (force and moment balance about the CoM, m the robot model's mass). Four feet leave one
//! degree of freedom (the diagonal load shift); we take the minimum-norm loads
//! F = A^T (A A^T)^-1 b, A = [1; x; y] (3 x 4), b = (m g, 0, 0), which is also what the MPC's
//! force-norm cost commands on the stand. On a slope of normal n only n_z of the weight is normal
//! to the ground, so F_i is scaled by n_z.
//!
//! The readings and loads are averaged over a still window of `WINDOW_S` (after `SETTLE_S` of
//! stillness); then, per leg (see [`super::force_offset::ForceOffsets::calibrate`]), a leg whose
//! offset was learnt in the air since the last calibration gets its gain from the two points
//! (0, o_i) and (F_i, r_i): g_i = s (r_i - o_i) / F_i; a leg without it keeps its gain and gets
//! its offset, o_i = r_i - g_i F_i / s. "Still": no leg scheduled to swing, every sole within
//! `MAX_GROUND_DISTANCE_M` of the last plane, |gyro| < `MAX_GYRO` and every foot's velocity relative to the trunk below
//! `MAX_FOOT_SPEED` (the feet are planted, so the trunk does not move either).

use nalgebra::{Matrix3, Vector3};

/// Stillness before a window starts averaging, s (the load redistribution after the last
/// touchdown settles within ~0.1 s).
pub const SETTLE_S: f64 = 0.2;
/// Length of the averaging window, s (the reading noise of ~1 unit averages to 0.1).
pub const WINDOW_S: f64 = 0.3;
/// Largest trunk rate for "still", rad/s.
pub const MAX_GYRO: f64 = 0.1;
/// Largest foot speed relative to the trunk for "still", m/s.
pub const MAX_FOOT_SPEED: f64 = 0.05;
/// Largest |distance| of a sole to the last plane for "on the ground", m (the contact decision
/// is not used: it reads the very forces being calibrated).
pub const MAX_GROUND_DISTANCE_M: f64 = 0.015;
/// Smallest minimum-norm load accepted on any foot, as a fraction of the weight: a foot that
/// statics says carries almost nothing gives no usable gain (CoM over a diagonal).
pub const MIN_LOAD_FRACTION: f64 = 0.05;

/// What the stand detector reads in one tick.
#[derive(Debug, Clone, Copy)]
pub struct StandSample<'a> {
    /// Raw foot-force readings, sensor units.
    pub reading: &'a [f64; 4],
    /// Foot centres relative to the trunk origin, body frame, m.
    pub foot_pos_body: &'a [Vector3<f64>; 4],
    /// Foot velocities relative to the trunk, body frame, m/s.
    pub foot_vel_body: &'a [Vector3<f64>; 4],
    /// Gyro rate, body frame, rad/s.
    pub gyro: &'a Vector3<f64>,
    /// Body-to-world rotation.
    pub rotation: &'a Matrix3<f64>,
    /// Normal of the ground under the feet (world, unit).
    pub ground_normal: &'a Vector3<f64>,
    /// Legs the controller swings this tick.
    pub scheduled_swing: &'a [bool; 4],
    /// Distance of each sole to the last plane by the leg kinematics, m.
    pub distance: &'a [f64; 4],
    /// Time since the previous tick, s.
    pub dt: f64,
}

/// A completed still window: mean readings (sensor units) and mean static loads (N) per leg.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StandWindow {
    pub reading: [f64; 4],
    pub load: [f64; 4],
}

/// The minimum-norm static normal loads (N) of a robot of weight `weight` (N) whose feet are at
/// `feet` relative to the CoM in a gravity-aligned frame (m), scaled by the ground normal's
/// vertical component `normal_z`; `None` when the feet give no unique solution (colinear) or a
/// foot would carry less than `MIN_LOAD_FRACTION` of the weight.
pub fn static_loads(feet: &[Vector3<f64>; 4], weight: f64, normal_z: f64) -> Option<[f64; 4]> {
    // A A^T for A = [1; x; y].
    let mut aat = Matrix3::zeros();
    for f in feet {
        let row = Vector3::new(1.0, f.x, f.y);
        aat += row * row.transpose();
    }
    let lambda = aat.try_inverse()? * Vector3::new(weight * normal_z, 0.0, 0.0);
    let loads: [f64; 4] =
        std::array::from_fn(|i| lambda.x + lambda.y * feet[i].x + lambda.z * feet[i].y);
    let min_load = MIN_LOAD_FRACTION * weight * normal_z;
    if loads.iter().all(|l| l.is_finite() && *l >= min_load) {
        Some(loads)
    } else {
        None
    }
}

/// Stand detector and window averager.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StandCalibrator {
    /// Weight of the robot, N.
    weight: f64,
    /// Centre of mass in the body frame, m.
    com_body: Vector3<f64>,
    still_s: f64,
    ticks: u32,
    sum_reading: [f64; 4],
    sum_load: [f64; 4],
}

impl StandCalibrator {
    /// A calibrator for a robot of `mass` (kg) with its CoM at `com_body` (body frame, m).
    pub fn new(mass: f64, com_body: Vector3<f64>) -> Self {
        Self {
            weight: mass * crate::robot::GRAVITY,
            com_body,
            still_s: 0.0,
            ticks: 0,
            sum_reading: [0.0; 4],
            sum_load: [0.0; 4],
        }
    }

    /// Restart the stillness timer (a reset, or the robot moved).
    pub fn restart(&mut self) {
        self.still_s = 0.0;
        self.ticks = 0;
        self.sum_reading = [0.0; 4];
        self.sum_load = [0.0; 4];
    }

    fn is_still(s: &StandSample) -> bool {
        s.gyro.norm() < MAX_GYRO
            && (0..4).all(|leg| {
                !s.scheduled_swing[leg]
                    && s.distance[leg].abs() < MAX_GROUND_DISTANCE_M
                    && s.foot_vel_body[leg].norm() < MAX_FOOT_SPEED
            })
    }

    /// One tick; returns the window's means when a still window completes (then starts the
    /// next one, so a long stand recalibrates every `WINDOW_S`).
    pub fn update(&mut self, s: &StandSample) -> Option<StandWindow> {
        if !Self::is_still(s) {
            self.restart();
            return None;
        }
        self.still_s += s.dt;
        if self.still_s < SETTLE_S {
            return None;
        }
        let feet = s.foot_pos_body.map(|p| s.rotation * (p - self.com_body));
        let Some(loads) = static_loads(&feet, self.weight, s.ground_normal.z) else {
            self.restart();
            return None;
        };
        for (leg, load) in loads.iter().enumerate() {
            self.sum_reading[leg] += s.reading[leg];
            self.sum_load[leg] += load;
        }
        self.ticks += 1;
        if self.still_s < SETTLE_S + WINDOW_S {
            return None;
        }
        let n = f64::from(self.ticks);
        let window = StandWindow {
            reading: self.sum_reading.map(|r| r / n),
            load: self.sum_load.map(|l| l / n),
        };
        self.still_s = SETTLE_S;
        self.ticks = 0;
        self.sum_reading = [0.0; 4];
        self.sum_load = [0.0; 4];
        Some(window)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square_feet(x: f64, y: f64, shift: Vector3<f64>) -> [Vector3<f64>; 4] {
        [
            Vector3::new(x, -y, -0.28) - shift,
            Vector3::new(x, y, -0.28) - shift,
            Vector3::new(-x, -y, -0.28) - shift,
            Vector3::new(-x, y, -0.28) - shift,
        ]
    }

    #[test]
    fn static_loads_balance_the_weight_and_the_moments() {
        // CoM 3 cm ahead of the feet's centre: the front feet carry more.
        let feet = square_feet(0.19, 0.13, Vector3::new(0.03, 0.0, 0.0));
        let loads = static_loads(&feet, 120.0, 1.0).unwrap();
        let sum: f64 = loads.iter().sum();
        let mx: f64 = (0..4).map(|i| loads[i] * feet[i].x).sum();
        let my: f64 = (0..4).map(|i| loads[i] * feet[i].y).sum();
        assert!((sum - 120.0).abs() < 1e-9 && mx.abs() < 1e-9 && my.abs() < 1e-9);
        assert!(
            loads[0] > loads[2] && (loads[0] - loads[1]).abs() < 1e-9,
            "{loads:?}"
        );
        let centred = static_loads(&square_feet(0.19, 0.13, Vector3::zeros()), 120.0, 1.0);
        assert_eq!(
            centred.map(|l| l.map(|v| (v * 1e9).round() / 1e9)),
            Some([30.0; 4])
        );
    }

    #[test]
    fn colinear_feet_or_a_foot_without_load_give_no_loads() {
        let line = [
            Vector3::new(0.2, 0.0, -0.28),
            Vector3::new(0.1, 0.0, -0.28),
            Vector3::new(-0.1, 0.0, -0.28),
            Vector3::new(-0.2, 0.0, -0.28),
        ];
        assert_eq!(static_loads(&line, 120.0, 1.0), None);
        // CoM far outside the support: some foot would pull.
        let outside = square_feet(0.19, 0.13, Vector3::new(0.3, 0.0, 0.0));
        assert_eq!(static_loads(&outside, 120.0, 1.0), None);
    }

    #[test]
    fn a_still_stand_completes_a_window_and_motion_restarts_it() {
        let mut cal = StandCalibrator::new(12.0, Vector3::zeros());
        let feet = square_feet(0.19, 0.13, Vector3::zeros());
        let still = [Vector3::zeros(); 4];
        let rot = Matrix3::identity();
        let (gyro, n) = (Vector3::zeros(), Vector3::z());
        let sample = |swing: &'static [bool; 4]| StandSample {
            reading: &[40.0, 41.0, 42.0, 43.0],
            foot_pos_body: &feet,
            foot_vel_body: &still,
            gyro: &gyro,
            rotation: &rot,
            ground_normal: &n,
            scheduled_swing: swing,
            distance: &[0.001; 4],
            dt: 0.002,
        };
        let mut windows = 0;
        for k in 0..480 {
            let swing = if k == 100 {
                &[true, false, false, true]
            } else {
                &[false; 4]
            };
            if let Some(w) = cal.update(&sample(swing)) {
                windows += 1;
                assert_eq!(w.reading, [40.0, 41.0, 42.0, 43.0]);
                assert!(w.load.iter().all(|l| (l - 12.0 * 9.81 / 4.0).abs() < 1e-9));
            }
        }
        // 0.2 s still before tick 100 is not a window; after it 379 ticks = 0.76 s: one window
        // at 0.5 s, the next would need 0.8 s.
        assert_eq!(windows, 1);
    }
}
