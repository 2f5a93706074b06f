//! Least-squares height plane z = h + a (x - x0) + b (y - y0) through a few points (the feet).
//! Shared by the support-plane fallback and the local-slope baseline.

use nalgebra::{Matrix2, Vector2, Vector3};

use crate::plane::Plane;

/// A plane written as height and slopes around a reference point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeightPlane {
    /// Reference point xy (the centroid of the fitted points), m.
    pub x0: f64,
    pub y0: f64,
    /// Height at (x0, y0), m.
    pub height: f64,
    /// dz/dx and dz/dy.
    pub slope_x: f64,
    pub slope_y: f64,
}

impl HeightPlane {
    /// Height at (x, y), m.
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        self.height + self.slope_x * (x - self.x0) + self.slope_y * (y - self.y0)
    }

    /// As a [`Plane`] with unit upward normal.
    pub fn to_plane(&self) -> Plane {
        let n = Vector3::new(-self.slope_x, -self.slope_y, 1.0).normalize();
        Plane {
            normal: n,
            d: -n.dot(&Vector3::new(self.x0, self.y0, self.height)),
        }
    }

    /// Moves the plane down by `r` along its normal (foot centres -> ground under the feet).
    pub fn lowered_along_normal(&self, r: f64) -> Self {
        let cos = 1.0 / (1.0 + self.slope_x * self.slope_x + self.slope_y * self.slope_y).sqrt();
        Self {
            height: self.height - r / cos,
            ..*self
        }
    }
}

/// Least-squares plane through the points with `mask` set. `None` with fewer than three points or
/// when their xy spread is below `min_spread` m (standard deviation along the narrowest axis).
pub fn fit_height_plane(
    points: &[Vector3<f64>],
    mask: &[bool],
    min_spread: f64,
) -> Option<HeightPlane> {
    let mut n = 0.0;
    let mut sum = Vector3::zeros();
    for (p, _) in points.iter().zip(mask).filter(|(_, &m)| m) {
        n += 1.0;
        sum += p;
    }
    if n < 3.0 {
        return None;
    }
    let mean = sum / n;
    let mut sxx = Matrix2::zeros();
    let mut sxz = Vector2::zeros();
    for (p, _) in points.iter().zip(mask).filter(|(_, &m)| m) {
        let d = p - mean;
        let dxy = Vector2::new(d.x, d.y);
        sxx += dxy * dxy.transpose();
        sxz += dxy * d.z;
    }
    // Smallest eigenvalue of the 2x2 xy scatter / n: the variance along the narrowest direction.
    let cov = sxx / n;
    let tr = cov.trace();
    let det = cov.determinant();
    let lambda_min = 0.5 * (tr - (tr * tr - 4.0 * det).max(0.0).sqrt());
    if lambda_min < min_spread * min_spread {
        return None;
    }
    let ab = sxx.try_inverse()? * sxz;
    Some(HeightPlane {
        x0: mean.x,
        y0: mean.y,
        height: mean.z,
        slope_x: ab.x,
        slope_y: ab.y,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_points_on_a_plane_are_fitted_exactly() {
        let f = |x: f64, y: f64| 0.3 + 0.2 * x - 0.1 * y;
        let pts = [(0.2, -0.1), (0.2, 0.1), (-0.2, -0.1), (-0.2, 0.13)]
            .map(|(x, y)| Vector3::new(x + 5.0, y, f(x + 5.0, y)));
        let hp = fit_height_plane(&pts, &[true; 4], 0.01).unwrap();
        assert!((hp.slope_x - 0.2).abs() < 1e-12 && (hp.slope_y + 0.1).abs() < 1e-12);
        assert!((hp.height_at(7.0, 1.0) - f(7.0, 1.0)).abs() < 1e-12);
        assert!((hp.to_plane().height_at(7.0, 1.0) - f(7.0, 1.0)).abs() < 1e-12);
    }

    #[test]
    fn too_few_or_collinear_points_give_none() {
        let pts = [0.0, 0.1, 0.2, 0.3].map(|x| Vector3::new(x, 0.5 * x, 0.0));
        assert!(fit_height_plane(&pts, &[true; 4], 0.01).is_none());
        let pts = [(0.2, -0.1), (0.2, 0.1), (-0.2, -0.1), (-0.2, 0.1)]
            .map(|(x, y)| Vector3::new(x, y, 0.0));
        assert!(fit_height_plane(&pts, &[true, true, false, false], 0.01).is_none());
        assert!(fit_height_plane(&pts, &[true, true, true, false], 0.01).is_some());
    }

    #[test]
    fn lowering_along_the_normal_keeps_the_slope() {
        let hp = HeightPlane {
            x0: 0.0,
            y0: 0.0,
            height: 0.1,
            slope_x: 0.5,
            slope_y: 0.0,
        };
        let low = hp.lowered_along_normal(0.02);
        let d = hp
            .to_plane()
            .signed_distance(&Vector3::new(0.3, 0.0, low.height_at(0.3, 0.0)));
        assert!((d + 0.02).abs() < 1e-12);
    }
}
