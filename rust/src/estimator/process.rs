//! Process model of the 18-state filter (paper Sec. III-C, eq. of the state dynamics).
//!
//! State x = [p_base (3), v_base (3), p_foot_1..4 (4 x 3)] in the world frame. With the IMU
//! acceleration a = R acc_body + g as input: p <- p + v dt + a dt^2 / 2, v <- v + a dt, feet
//! unchanged (a stance foot is fixed; a swing foot's motion is left to the process noise and the
//! kinematic measurement). A = I + dt on the (p, v) block, so P <- A P A^T is applied as two
//! row/column operations instead of an 18x18 product.

use nalgebra::{SMatrix, SVector, Vector3};

use super::noise::KfNoise;

/// State dimension.
pub const N: usize = 18;
/// State vector.
pub type StateVector = SVector<f64, N>;
/// State covariance.
pub type StateCovariance = SMatrix<f64, N, N>;

/// Index of base position axis `axis`.
pub const fn pos(axis: usize) -> usize {
    axis
}
/// Index of base velocity axis `axis`.
pub const fn vel(axis: usize) -> usize {
    3 + axis
}
/// Index of foot `leg`'s axis `axis`.
pub const fn foot(leg: usize, axis: usize) -> usize {
    6 + 3 * leg + axis
}

/// Mean and covariance of the filter.
#[derive(Debug, Clone, PartialEq)]
pub struct KalmanState {
    pub x: StateVector,
    pub p: StateCovariance,
}

impl KalmanState {
    /// State at `position` at rest with the feet at `feet` (world), initial variances from `noise`.
    pub fn new(position: &Vector3<f64>, feet: &[Vector3<f64>; 4], noise: &KfNoise) -> Self {
        let mut x = StateVector::zeros();
        let mut p = StateCovariance::zeros();
        for axis in 0..3 {
            x[pos(axis)] = position[axis];
            p[(pos(axis), pos(axis))] = noise.p0_position;
            p[(vel(axis), vel(axis))] = noise.p0_velocity;
            for (leg, f) in feet.iter().enumerate() {
                x[foot(leg, axis)] = f[axis];
                p[(foot(leg, axis), foot(leg, axis))] = noise.p0_foot;
            }
        }
        Self { x, p }
    }

    /// Base position.
    pub fn position(&self) -> Vector3<f64> {
        self.x.fixed_rows::<3>(0).into_owned()
    }

    /// Base velocity.
    pub fn velocity(&self) -> Vector3<f64> {
        self.x.fixed_rows::<3>(3).into_owned()
    }

    /// Foot `leg`'s position.
    pub fn foot(&self, leg: usize) -> Vector3<f64> {
        self.x.fixed_rows::<3>(foot(leg, 0)).into_owned()
    }

    /// Base position after `dt` without changing the state (used for the contact distance).
    pub fn predicted_position(&self, accel_world: &Vector3<f64>, dt: f64) -> Vector3<f64> {
        self.position() + self.velocity() * dt + accel_world * (0.5 * dt * dt)
    }

    /// Prediction step. `stance[leg][axis]` in [0, 1] is the leg's stance weight along a world
    /// axis: the foot's process noise there is q_stance w + q_swing (1 - w) (q_stance times
    /// `vertical_stance_foot_factor` along z), so a stance foot
    /// stays put and a swing foot is free. A stance foot centre moves by w `roll[leg]` dt (its
    /// rolling velocity, world, m/s).
    pub fn predict(
        &mut self,
        accel_world: &Vector3<f64>,
        dt: f64,
        stance: &[Vector3<f64>; 4],
        roll: &[Vector3<f64>; 4],
        noise: &KfNoise,
    ) {
        for axis in 0..3 {
            self.x[pos(axis)] += self.x[vel(axis)] * dt + 0.5 * accel_world[axis] * dt * dt;
            self.x[vel(axis)] += accel_world[axis] * dt;
        }
        // P <- A P A^T with A = I + dt E, E[pos(a), vel(a)] = 1: rows first, then columns.
        for axis in 0..3 {
            let (pi, vi) = (pos(axis), vel(axis));
            for j in 0..N {
                self.p[(pi, j)] += dt * self.p[(vi, j)];
            }
        }
        for axis in 0..3 {
            let (pi, vi) = (pos(axis), vel(axis));
            for i in 0..N {
                self.p[(i, pi)] += dt * self.p[(i, vi)];
            }
        }
        for axis in 0..3 {
            self.p[(pos(axis), pos(axis))] += noise.q_position * dt;
            self.p[(vel(axis), vel(axis))] += noise.q_velocity * dt;
        }
        for (leg, w) in stance.iter().enumerate() {
            for axis in 0..3 {
                let q_stance = if axis == 2 {
                    noise.q_foot_stance * noise.vertical_stance_foot_factor
                } else {
                    noise.q_foot_stance
                };
                let q = (q_stance * w[axis] + noise.q_foot_swing * (1.0 - w[axis])) * dt;
                self.x[foot(leg, axis)] += w[axis] * roll[leg][axis] * dt;
                self.p[(foot(leg, axis), foot(leg, axis))] += q;
            }
        }
    }

    /// Symmetrises P and floors its diagonal: keeps P a valid covariance under rounding.
    pub fn guard(&mut self, floor: f64) {
        for i in 0..N {
            for j in 0..i {
                let m = 0.5 * (self.p[(i, j)] + self.p[(j, i)]);
                self.p[(i, j)] = m;
                self.p[(j, i)] = m;
            }
            // NaN fails the comparison and is floored too.
            if self.p[(i, i)].is_nan() || self.p[(i, i)] < floor {
                self.p[(i, i)] = floor;
            }
        }
    }

    /// Whether mean and covariance are all finite.
    pub fn is_finite(&self) -> bool {
        self.x.iter().all(|v| v.is_finite()) && self.p.iter().all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn structured_covariance_propagation_equals_a_p_a_transpose() {
        let noise = KfNoise::default();
        let mut s = KalmanState::new(&Vector3::new(1.0, 2.0, 0.3), &[Vector3::zeros(); 4], &noise);
        // A dense symmetric positive covariance.
        let m = StateCovariance::from_fn(|i, j| ((i * 7 + j * 3) % 11) as f64 * 0.01);
        s.p = m * m.transpose() + StateCovariance::identity();
        let dt = 0.002;
        let mut a = StateCovariance::identity();
        for axis in 0..3 {
            a[(pos(axis), vel(axis))] = dt;
        }
        let mut expect = a * s.p * a.transpose();
        for axis in 0..3 {
            expect[(pos(axis), pos(axis))] += noise.q_position * dt;
            expect[(vel(axis), vel(axis))] += noise.q_velocity * dt;
            for leg in 0..4 {
                let w = [1.0, 0.0, 0.5, 1.0][leg];
                let qs = noise.q_foot_stance
                    * if axis == 2 {
                        noise.vertical_stance_foot_factor
                    } else {
                        1.0
                    };
                expect[(foot(leg, axis), foot(leg, axis))] +=
                    (qs * w + noise.q_foot_swing * (1.0 - w)) * dt;
            }
        }
        let acc = Vector3::new(0.1, -0.2, 0.3);
        let w = [1.0, 0.0, 0.5, 1.0].map(Vector3::repeat);
        s.predict(&acc, dt, &w, &[Vector3::zeros(); 4], &noise);
        assert!((s.p - expect).norm() < 1e-12);
        assert!((s.position() - Vector3::new(1.0, 2.0, 0.3) - acc * 0.5 * dt * dt).norm() < 1e-15);
        assert!((s.velocity() - acc * dt).norm() < 1e-15);
    }

    #[test]
    fn guard_symmetrises_and_floors_the_diagonal() {
        let mut s = KalmanState::new(
            &Vector3::zeros(),
            &[Vector3::zeros(); 4],
            &KfNoise::default(),
        );
        s.p[(0, 1)] = 1.0;
        s.p[(2, 2)] = -1.0;
        s.guard(1e-9);
        assert_eq!(s.p[(0, 1)], 0.5);
        assert_eq!(s.p[(1, 0)], 0.5);
        assert_eq!(s.p[(2, 2)], 1e-9);
    }
}
