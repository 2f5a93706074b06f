//! A support plane K1 x + K2 y + K3 z + D = 0 in the world frame, shared by terrain
//! estimation (producer), contact/state estimation and the MPC (consumers).

use nalgebra::{Matrix3, Vector3};

use crate::error::{check_finite, Error, Result};

/// Plane with unit normal `normal` (n_z > 0, pointing up) and offset `d`: n . p + d = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    pub normal: Vector3<f64>,
    pub d: f64,
}

impl Default for Plane {
    /// The flat world ground z = 0.
    fn default() -> Self {
        Self::flat(0.0)
    }
}

impl Plane {
    /// Horizontal plane at height `z`.
    pub fn flat(z: f64) -> Self {
        Self {
            normal: Vector3::z(),
            d: -z,
        }
    }

    /// From the paper's coefficients (K1, K2, K3, D); normalised and oriented so that n_z > 0.
    /// Fails on non-finite values or a (near-)vertical plane (|n_z| < 1e-6 after normalising).
    pub fn from_coefficients(k: Vector3<f64>, d: f64) -> Result<Self> {
        for (field, v) in [
            ("plane.K1", k.x),
            ("plane.K2", k.y),
            ("plane.K3", k.z),
            ("plane.D", d),
        ] {
            check_finite(field, v)?;
        }
        let norm = k.norm();
        if norm < 1e-12 || (k.z / norm).abs() < 1e-6 {
            return Err(Error::InvalidConfig {
                field: "plane.normal",
                reason: "normal is zero or horizontal (expected a plane that is not vertical)",
            });
        }
        let s = k.z.signum() / norm;
        Ok(Self {
            normal: k * s,
            d: d * s,
        })
    }

    /// Plane through `point` with normal `normal` (any length, any sign).
    pub fn through_point(point: &Vector3<f64>, normal: &Vector3<f64>) -> Result<Self> {
        Self::from_coefficients(*normal, -normal.dot(point))
    }

    /// Height of the plane above (x, y): z = -(K1 x + K2 y + D) / K3 (the paper's printed "+D"
    /// is a sign error: docs/paper_reading.md, "Plane height at a point").
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        -(self.normal.x * x + self.normal.y * y + self.d) / self.normal.z
    }

    /// Signed distance of `p` to the plane, positive above: (K . p + D) / |K|.
    pub fn signed_distance(&self, p: &Vector3<f64>) -> f64 {
        self.normal.dot(p) + self.d
    }

    /// Angle between the plane normal and world z, rad.
    pub fn inclination(&self) -> f64 {
        self.normal.z.clamp(-1.0, 1.0).acos()
    }

    /// Rotation whose columns are the plane frame axes in world coordinates: x and y tangent
    /// (x is the world x axis projected onto the plane), z the normal. A force f_plane in the
    /// plane frame is R * f_plane in the world.
    pub fn rotation(&self) -> Matrix3<f64> {
        let n = self.normal;
        let x_raw = Vector3::x() - n * n.x;
        let x = if x_raw.norm() > 1e-9 {
            x_raw.normalize()
        } else {
            (Vector3::y() - n * n.y).normalize()
        };
        let y = n.cross(&x);
        Matrix3::from_columns(&[x, y, n])
    }

    /// Slope angles of the plane seen from a body with heading `yaw`: (pitch, roll) in rad, using
    /// the body's sign conventions (positive pitch = nose down, as a rotation about +y; positive
    /// roll = rotation about +x). A body resting on the plane with this heading has this pitch and roll.
    pub fn pitch_roll_at_yaw(&self, yaw: f64) -> (f64, f64) {
        let (s, c) = yaw.sin_cos();
        // Normal in the yaw-aligned frame.
        let nx = c * self.normal.x + s * self.normal.y;
        let ny = -s * self.normal.x + c * self.normal.y;
        let nz = self.normal.z;
        // Body z axis = Ry(pitch) Rx(roll) e_z = (cos r sin p, -sin r, cos r cos p).
        let roll = (-ny).clamp(-1.0, 1.0).asin();
        let pitch = nx.atan2(nz);
        (pitch, roll)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn height_at_uses_corrected_sign_of_d() {
        // z = 0.1 x + 0.5  <=>  -0.1 x + z - 0.5 = 0
        let p = Plane::from_coefficients(Vector3::new(-0.1, 0.0, 1.0), -0.5).unwrap();
        assert!((p.height_at(2.0, 7.0) - 0.7).abs() < 1e-12);
    }

    #[test]
    fn coefficients_with_downward_normal_are_flipped_up() {
        let p = Plane::from_coefficients(Vector3::new(0.0, 0.0, -2.0), 1.0).unwrap();
        assert!(p.normal.z > 0.0);
        assert!((p.height_at(0.0, 0.0) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn vertical_plane_is_rejected_with_field_name() {
        let e = Plane::from_coefficients(Vector3::new(1.0, 0.0, 0.0), 0.0).unwrap_err();
        assert!(e.to_string().contains("plane.normal"));
    }

    #[test]
    fn rotation_is_orthonormal_with_normal_as_z() {
        let p = Plane::through_point(&Vector3::zeros(), &Vector3::new(0.3, -0.2, 1.0)).unwrap();
        let r = p.rotation();
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
        assert!((r.column(2) - p.normal).norm() < 1e-12);
    }

    #[test]
    fn pitch_roll_match_a_body_resting_on_the_slope() {
        // 15 deg incline rising along +x: the normal tilts towards -x; a body facing +x pitches nose up,
        // which is a negative rotation about +y.
        let a = 15f64.to_radians();
        let p =
            Plane::through_point(&Vector3::zeros(), &Vector3::new(-a.sin(), 0.0, a.cos())).unwrap();
        let (pitch, roll) = p.pitch_roll_at_yaw(0.0);
        assert!((pitch + a).abs() < 1e-12 && roll.abs() < 1e-12);
        // Facing +y on the same slope, the slope is seen as a roll.
        let (pitch, roll) = p.pitch_roll_at_yaw(std::f64::consts::FRAC_PI_2);
        assert!(pitch.abs() < 1e-12 && (roll.abs() - a).abs() < 1e-12);
    }
}
