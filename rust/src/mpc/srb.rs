//! Single-rigid-body model of the paper's eq. (MPC): state x = [rpy, p_com, omega, v_com] (12,
//! world frame except the Euler angles), input u = the four ground reaction forces in the world
//! (12), gravity as the affine term. Yaw-only linearisation: Rz(yaw) maps omega to Euler rates
//! and rotates the body inertia into the world.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::config::GRAVITY;

/// 12 x 12 block of the model.
pub type Mat12 = SMatrix<f64, 12, 12>;
/// State or input vector.
pub type Vec12 = SVector<f64, 12>;

/// Offsets of the state blocks in x.
pub const RPY: usize = 0;
pub const POS: usize = 3;
pub const OMEGA: usize = 6;
pub const VEL: usize = 9;

/// Continuous model x_dot = A x + B u + c.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Continuous {
    pub a: Mat12,
    pub b: Mat12,
    pub c: Vec12,
}

/// Discrete model x_{k+1} = A_d x_k + B_d u_k + C_d (exact zero-order hold).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Discrete {
    pub a: Mat12,
    pub b: Mat12,
    pub c: Vec12,
}

/// Rotation about world z by `yaw`.
pub fn rot_z(yaw: f64) -> Matrix3<f64> {
    let (s, c) = yaw.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Skew-symmetric matrix with skew(r) f = r x f.
pub fn skew(r: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -r.z, r.y, r.z, 0.0, -r.x, -r.y, r.x, 0.0)
}

/// Continuous model at heading `yaw` with lever arms `levers` (foot - COM, world) and the inverse
/// body inertia `inv_inertia_body`.
pub fn continuous(
    yaw: f64,
    levers: &[Vector3<f64>; 4],
    inv_inertia_body: &Matrix3<f64>,
    mass: f64,
) -> Continuous {
    let rz = rot_z(yaw);
    let inv_inertia_world = rz * inv_inertia_body * rz.transpose();
    let mut a = Mat12::zeros();
    // Euler rates = Rz^T omega (small roll and pitch).
    a.fixed_view_mut::<3, 3>(RPY, OMEGA)
        .copy_from(&rz.transpose());
    a.fixed_view_mut::<3, 3>(POS, VEL)
        .copy_from(&Matrix3::identity());
    let mut b = Mat12::zeros();
    for (leg, r) in levers.iter().enumerate() {
        b.fixed_view_mut::<3, 3>(OMEGA, 3 * leg)
            .copy_from(&(inv_inertia_world * skew(r)));
        b.fixed_view_mut::<3, 3>(VEL, 3 * leg)
            .copy_from(&(Matrix3::identity() / mass));
    }
    let mut c = Vec12::zeros();
    c[VEL + 2] = -GRAVITY;
    Continuous { a, b, c }
}

/// Exact zero-order-hold discretisation. A is nilpotent (A^2 = 0: only omega and v feed other
/// states, and nothing feeds them), so e^{A dt} = I + A dt and the input integral is
/// (I dt + A dt^2 / 2); the same integral applies to the gravity term.
pub fn discretise(m: &Continuous, dt: f64) -> Discrete {
    let integral = Mat12::identity() * dt + m.a * (0.5 * dt * dt);
    Discrete {
        a: Mat12::identity() + m.a * dt,
        b: integral * m.b,
        c: integral * m.c,
    }
}

/// Entries of A_d that can be non-zero: the diagonal, rpy <- omega (3 x 3) and p <- v (diagonal).
pub fn a_d_structural(row: usize, col: usize) -> bool {
    row == col
        || ((RPY..RPY + 3).contains(&row) && (OMEGA..OMEGA + 3).contains(&col))
        || ((POS..POS + 3).contains(&row) && col == row - POS + VEL)
}

/// Entries of B_d that can be non-zero: rpy and omega rows are dense over the 12 force
/// components; p and v rows only see the same component of each foot force.
pub fn b_d_structural(row: usize, col: usize) -> bool {
    match row {
        r if (RPY..RPY + 3).contains(&r) || (OMEGA..OMEGA + 3).contains(&r) => true,
        r if (POS..POS + 3).contains(&r) => col % 3 == r - POS,
        r => col % 3 == r - VEL,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_levers() -> [Vector3<f64>; 4] {
        [
            Vector3::new(0.19, -0.13, -0.27),
            Vector3::new(0.17, 0.14, -0.29),
            Vector3::new(-0.2, -0.12, -0.28),
            Vector3::new(-0.18, 0.13, -0.26),
        ]
    }

    fn model() -> Continuous {
        let inv = super::super::config::go1_composite_inertia()
            .try_inverse()
            .unwrap();
        continuous(0.7, &sample_levers(), &inv, 12.743)
    }

    #[test]
    fn a_is_nilpotent() {
        let m = model();
        assert!((m.a * m.a).amax() == 0.0);
    }

    #[test]
    fn discretisation_matches_fine_step_euler_integration() {
        let m = model();
        let dt = 0.034;
        let d = discretise(&m, dt);
        let x0 = Vec12::from_fn(|i, _| 0.1 * (i as f64 + 1.0).sin());
        let u = Vec12::from_fn(|i, _| if i % 3 == 2 { 30.0 } else { 3.0 - i as f64 });
        let steps = 100_000;
        let h = dt / steps as f64;
        let mut x = x0;
        for _ in 0..steps {
            x += (m.a * x + m.b * u + m.c) * h;
        }
        let exact = d.a * x0 + d.b * u + d.c;
        // Forward Euler has an O(h) error on the dt^2/2 terms: bound it with a margin.
        assert!((x - exact).amax() < 1e-6, "error {}", (x - exact).amax());
    }

    #[test]
    fn structural_masks_cover_every_possible_non_zero() {
        let d = discretise(&model(), 0.034);
        for r in 0..12 {
            for c in 0..12 {
                if d.a[(r, c)] != 0.0 {
                    assert!(a_d_structural(r, c), "A_d ({r},{c})");
                }
                if d.b[(r, c)] != 0.0 {
                    assert!(b_d_structural(r, c), "B_d ({r},{c})");
                }
            }
        }
    }
}
