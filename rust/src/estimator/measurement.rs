//! Measurement model of the 18-state filter (paper Sec. III-C, observation equation) and the update.
//!
//! Per leg i, with R the body-to-world rotation, p_i^B and pdot_i^B the foot position and velocity
//! relative to the trunk in the body frame, omega^B the gyro rate:
//! - relative position (3 rows): p_base - p_i = -R p_i^B, noise r_foot_position;
//! - leg odometry (3 rows): v_base = -R (omega^B x p_i^B + pdot_i^B), target blended with the prior
//!   by the stance weight w_i,a of the row's world axis a, (1 - w) v^- + w v_leg, noise
//!   r_velocity (1 + (1 - w) k);
//! - foot height (1 row): z_i = (1 - P(c)_i) p_i,z^- + P(c)_i z_est,i with z_est,i the height of a
//!   foot centre resting on the plane at the foot's xy, plane.height_at(x, y) + r_foot / n_z
//!   (docs/paper_reading.md, "Plane height at a point": the sign of D corrected), noise
//!   r_foot_height (1 + (1 - w_i,z) k) + m_i, m_i the extra variance where the ground near the
//!   foot lies below the plane (`plane_misfit`).
//!   The coupled filter passes the last support plane, the decoupled one flat ground z = 0.
//!
//! All 28 rows have diagonal noise and 1-2 non-zero entries in H, so they are applied as 28
//! sequential scalar updates (exactly the batch update for a linear model with diagonal R), each
//! O(n^2) and allocation-free. All targets are computed from the prior first.

use nalgebra::{Matrix3, Vector3};

use super::noise::KfNoise;
use super::process::{foot, pos, vel, KalmanState, StateVector};
use crate::plane::Plane;

/// The per-tick quantities the measurement model needs.
#[derive(Debug, Clone, Copy)]
pub struct MeasurementInput<'a> {
    /// Body-to-world rotation.
    pub rotation: &'a Matrix3<f64>,
    /// Gyro rate, body frame, rad/s.
    pub omega_body: &'a Vector3<f64>,
    /// Foot centres relative to the trunk origin, body frame, m.
    pub foot_pos_body: &'a [Vector3<f64>; 4],
    /// Their velocities relative to the trunk, body frame, m/s.
    pub foot_vel_body: &'a [Vector3<f64>; 4],
    /// Contact probability P(c)_i (foot-height blend).
    pub prob: &'a [f64; 4],
    /// Stance weight w_i in [0, 1] per world axis (noise scaling; see `stance`).
    pub stance: &'a [Vector3<f64>; 4],
    /// Plane giving the foot-height targets.
    pub plane: &'a Plane,
    /// Foot sphere radius, m.
    pub foot_radius: f64,
    /// Extra variance of each foot-height target, m^2: the depth of the ground near the foot
    /// below the plane (`plane_misfit`); zeros where the plane is the ground.
    pub height_variance: &'a [f64; 4],
}

/// Trunk velocity implied by a foot at rest: -R (omega^B x p^B + pdot^B), world, m/s.
pub fn leg_velocity(
    rotation: &Matrix3<f64>,
    omega_body: &Vector3<f64>,
    foot_pos_body: &Vector3<f64>,
    foot_vel_body: &Vector3<f64>,
) -> Vector3<f64> {
    -(rotation * (omega_body.cross(foot_pos_body) + foot_vel_body))
}

/// Stance weights after the leg-odometry gate: a leg in contact whose leg velocity disagrees with
/// the predicted trunk velocity by more than `gate` (normalised innovation squared with the
/// predicted velocity covariance + r_velocity) gets weight 0 for this tick. If every leg in
/// contact fails, the prediction is what is wrong (e.g. after a reset at rest while moving) and
/// all of them are kept.
pub fn gated_stance(
    s: &KalmanState,
    m: &MeasurementInput,
    velocity_pred: &Vector3<f64>,
    dt: f64,
    noise: &KfNoise,
    gate: f64,
) -> [Vector3<f64>; 4] {
    let cov = s.p.fixed_view::<3, 3>(vel(0), vel(0)).into_owned()
        + Matrix3::identity() * (noise.q_velocity * dt + noise.r_velocity);
    let Some(inv) = cov.try_inverse() else {
        return *m.stance;
    };
    let mut out = *m.stance;
    let mut passed = 0;
    for (leg, w) in out.iter_mut().enumerate() {
        if w.max() <= 0.0 {
            continue;
        }
        let innov = leg_velocity(
            m.rotation,
            m.omega_body,
            &m.foot_pos_body[leg],
            &m.foot_vel_body[leg],
        ) - velocity_pred;
        if innov.dot(&(inv * innov)) > gate {
            *w = Vector3::zeros();
        } else {
            passed += 1;
        }
    }
    if passed == 0 {
        *m.stance
    } else {
        out
    }
}

/// One scalar update with measurement y = sum_k c_k x[j_k] + noise(r). Returns false (and leaves
/// the state alone) if the innovation variance is not positive and finite.
fn scalar_update(s: &mut KalmanState, h: &[(usize, f64)], y: f64, r: f64) -> bool {
    let mut ph = StateVector::zeros();
    for &(j, c) in h {
        ph.axpy(c, &s.p.column(j), 1.0);
    }
    let (mut hph, mut hx) = (r, 0.0);
    for &(j, c) in h {
        hph += c * ph[j];
        hx += c * s.x[j];
    }
    if !(hph.is_finite() && hph > 0.0) {
        return false;
    }
    s.x.axpy((y - hx) / hph, &ph, 1.0);
    s.p.ger(-1.0 / hph, &ph, &ph, 1.0);
    true
}

/// Applies the 28 measurement rows. Returns how many rows were rejected (non-positive variance).
pub fn update(s: &mut KalmanState, m: &MeasurementInput, noise: &KfNoise) -> usize {
    let v_prior = s.velocity();
    let mut rel = [Vector3::zeros(); 4];
    let mut v_target = [Vector3::zeros(); 4];
    let mut z_target = [0.0; 4];
    for leg in 0..4 {
        let pb = &m.foot_pos_body[leg];
        rel[leg] = -(m.rotation * pb);
        let v_leg = leg_velocity(m.rotation, m.omega_body, pb, &m.foot_vel_body[leg]);
        let w = &m.stance[leg];
        v_target[leg] = v_prior.zip_zip_map(&v_leg, w, |p, l, w| p * (1.0 - w) + l * w);
        let f = s.foot(leg);
        let z_est = m.plane.height_at(f.x, f.y) + m.foot_radius / m.plane.normal.z;
        z_target[leg] = (1.0 - m.prob[leg]) * f.z + m.prob[leg] * z_est;
    }
    let mut rejected = 0;
    for (leg, r) in rel.iter().enumerate() {
        for axis in 0..3 {
            let h = [(pos(axis), 1.0), (foot(leg, axis), -1.0)];
            rejected += !scalar_update(s, &h, r[axis], noise.r_foot_position) as usize;
        }
    }
    for (leg, v) in v_target.iter().enumerate() {
        for axis in 0..3 {
            let w = m.stance[leg][axis];
            let mut r = noise.r_velocity * (1.0 + (1.0 - w) * noise.swing_inflation);
            if axis == 2 {
                r *= noise.vertical_velocity_inflation;
            }
            rejected += !scalar_update(s, &[(vel(axis), 1.0)], v[axis], r) as usize;
        }
    }
    for (leg, &z) in z_target.iter().enumerate() {
        let r = noise.r_foot_height * (1.0 + (1.0 - m.stance[leg].z) * noise.swing_inflation)
            + m.height_variance[leg];
        rejected += !scalar_update(s, &[(foot(leg, 2), 1.0)], z, r) as usize;
    }
    rejected
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::process::{StateCovariance, N};
    use nalgebra::{SMatrix, SVector};

    /// The batch Kalman update for the same rows, with dense matrices, as a reference.
    fn batch(s: &KalmanState, m: &MeasurementInput, noise: &KfNoise) -> KalmanState {
        let mut h = SMatrix::<f64, 28, N>::zeros();
        let mut y = SVector::<f64, 28>::zeros();
        let mut r = SVector::<f64, 28>::zeros();
        let v_prior = s.velocity();
        for leg in 0..4 {
            let pb = &m.foot_pos_body[leg];
            let rel = -(m.rotation * pb);
            let v_leg = -(m.rotation * (m.omega_body.cross(pb) + m.foot_vel_body[leg]));
            let w = m.stance[leg];
            let vt = v_prior.zip_zip_map(&v_leg, &w, |p, l, w| p * (1.0 - w) + l * w);
            for axis in 0..3 {
                let i = 3 * leg + axis;
                h[(i, pos(axis))] = 1.0;
                h[(i, foot(leg, axis))] = -1.0;
                y[i] = rel[axis];
                r[i] = noise.r_foot_position;
                let j = 12 + 3 * leg + axis;
                h[(j, vel(axis))] = 1.0;
                y[j] = vt[axis];
                r[j] = noise.r_velocity * (1.0 + (1.0 - w[axis]) * noise.swing_inflation);
                if axis == 2 {
                    r[j] *= noise.vertical_velocity_inflation;
                }
            }
            let f = s.foot(leg);
            let z_est = m.plane.height_at(f.x, f.y) + m.foot_radius / m.plane.normal.z;
            h[(24 + leg, foot(leg, 2))] = 1.0;
            y[24 + leg] = (1.0 - m.prob[leg]) * f.z + m.prob[leg] * z_est;
            r[24 + leg] = noise.r_foot_height * (1.0 + (1.0 - w.z) * noise.swing_inflation)
                + m.height_variance[leg];
        }
        let sm = h * s.p * h.transpose() + SMatrix::<f64, 28, 28>::from_diagonal(&r);
        let k = s.p * h.transpose() * sm.try_inverse().unwrap();
        KalmanState {
            x: s.x + k * (y - h * s.x),
            p: (StateCovariance::identity() - k * h) * s.p,
        }
    }

    #[test]
    fn sequential_scalar_updates_equal_the_batch_update() {
        let noise = KfNoise::default();
        let feet = [
            Vector3::new(0.2, -0.13, 0.03),
            Vector3::new(0.2, 0.13, 0.01),
            Vector3::new(-0.2, -0.13, 0.02),
            Vector3::new(-0.2, 0.13, 0.05),
        ];
        let mut s = KalmanState::new(&Vector3::new(0.0, 0.0, 0.3), &feet, &noise);
        let m0 = StateCovariance::from_fn(|i, j| ((i * 5 + j * 11) % 7) as f64 * 1e-3);
        s.p += m0 * m0.transpose();
        s.x[vel(0)] = 0.4;
        let rot = *nalgebra::Rotation3::from_euler_angles(0.05, -0.1, 0.7).matrix();
        let fb = [
            Vector3::new(0.19, -0.12, -0.28),
            Vector3::new(0.18, 0.13, -0.27),
            Vector3::new(-0.2, -0.14, -0.29),
            Vector3::new(-0.19, 0.12, -0.25),
        ];
        let fv = [Vector3::new(-0.4, 0.0, 0.01); 4];
        let plane = Plane::through_point(
            &Vector3::new(0.0, 0.0, 0.01),
            &Vector3::new(-0.1, 0.05, 1.0),
        )
        .unwrap();
        let omega = Vector3::new(0.1, -0.3, 0.2);
        let m = MeasurementInput {
            rotation: &rot,
            omega_body: &omega,
            foot_pos_body: &fb,
            foot_vel_body: &fv,
            prob: &[0.8, 0.1, 0.2, 0.75],
            stance: &[
                Vector3::repeat(1.0),
                Vector3::zeros(),
                Vector3::new(0.3, 0.3, 0.0),
                Vector3::new(1.0, 1.0, 0.6),
            ],
            plane: &plane,
            foot_radius: 0.02,
            height_variance: &[0.0, 2e-3, 0.0, 5e-4],
        };
        let expect = batch(&s, &m, &noise);
        let rejected = update(&mut s, &m, &noise);
        assert_eq!(rejected, 0);
        assert!(
            (s.x - expect.x).norm() < 1e-9,
            "{}",
            (s.x - expect.x).norm()
        );
        assert!((s.p - expect.p).norm() < 1e-9);
    }

    #[test]
    fn stance_foot_height_is_pulled_to_the_plane_by_its_probability() {
        let noise = KfNoise::default();
        let feet = [Vector3::new(0.0, 0.0, 0.1); 4];
        let mut s = KalmanState::new(&Vector3::new(0.0, 0.0, 0.4), &feet, &noise);
        s.p[(pos(2), pos(2))] = 1.0; // base height unknown
        let plane = Plane::flat(0.0);
        let fb = [Vector3::new(0.0, 0.0, -0.3); 4];
        let zero = Vector3::zeros();
        let m = MeasurementInput {
            rotation: &Matrix3::identity(),
            omega_body: &zero,
            foot_pos_body: &fb,
            foot_vel_body: &[zero; 4],
            prob: &[1.0; 4],
            stance: &[Vector3::repeat(1.0); 4],
            plane: &plane,
            foot_radius: 0.02,
            height_variance: &[0.0; 4],
        };
        for _ in 0..200 {
            update(&mut s, &m, &noise);
        }
        // Feet end on the plane at the sphere radius, the base 0.3 above them.
        assert!((s.foot(0).z - 0.02).abs() < 1e-3, "{}", s.foot(0).z);
        assert!((s.position().z - 0.32).abs() < 1e-3);
    }
}
