//! Friction pyramid and normal-force bounds of one foot in the support-plane frame (paper eq.
//! MPC: W_i R_i u_i <= 0, f_min <= (R_i u_i)_z <= f_max).

use nalgebra::{Matrix3, Vector3};

use super::cbf::INACTIVE_B;
use super::layout::FRICTION_ROWS;

/// Coefficient rows on the world force f, with (t1, t2, n) = R_plane^T f:
/// t1 - mu n, -t1 - mu n, t2 - mu n, -t2 - mu n (all <= 0), n (<= f_max), -n (<= -f_min).
pub fn rows(plane_rotation: &Matrix3<f64>, mu: f64) -> [Vector3<f64>; FRICTION_ROWS] {
    let t1: Vector3<f64> = plane_rotation.column(0).into();
    let t2: Vector3<f64> = plane_rotation.column(1).into();
    let n: Vector3<f64> = plane_rotation.column(2).into();
    [t1 - n * mu, -t1 - n * mu, t2 - n * mu, -t2 - n * mu, n, -n]
}

/// Bounds of the six rows. A swing foot's force is pinned to zero by its equality rows; its
/// pyramid and lower-bound rows get the slack bound 1 so that they keep a strict interior.
pub fn bounds(stance: bool, f_min: f64, f_max: f64) -> [f64; FRICTION_ROWS] {
    if stance {
        [0.0, 0.0, 0.0, 0.0, f_max, -f_min]
    } else {
        [
            INACTIVE_B, INACTIVE_B, INACTIVE_B, INACTIVE_B, f_max, INACTIVE_B,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plane::Plane;

    #[test]
    fn force_on_the_cone_edge_makes_its_row_tight() {
        let plane = Plane::through_point(&Vector3::zeros(), &Vector3::new(0.2, -0.3, 1.0)).unwrap();
        let r = plane.rotation();
        let mu = 0.5;
        // Plane-frame force (mu n, 0, n) on the +t1 edge.
        let f = r * Vector3::new(mu * 40.0, 0.0, 40.0);
        let rows = rows(&r, mu);
        assert!(rows[0].dot(&f).abs() < 1e-12);
        assert!(rows[1].dot(&f) < 0.0 && rows[2].dot(&f) < 0.0);
        assert!((rows[4].dot(&f) - 40.0).abs() < 1e-12);
    }
}
