//! Support plane under the body by PCA over the map (paper eq. 2), with a feet-based fallback.
//!
//! Points: centres of the known cells inside the body footprint, a rectangle of
//! `footprint_length x footprint_width` centred on the base xy and turned by the base yaw. Each
//! half-extent is at least one cell so that a coarse map still yields a 2-D patch. Eq. (2): the
//! covariance C = X^T X / (N - 1) of the centred points, the normal is the eigenvector of the
//! smallest eigenvalue (oriented up), D = -n . mean. Coordinates are taken relative to the base xy
//! before summing so that precision does not degrade far from the world origin.
//!
//! Fallback (flagged `from_map = false`) when fewer than `min_cells` known cells are found or they
//! lie on a line: the least-squares plane through the foot centres in contact, lowered by the foot
//! radius; with fewer than three usable feet, flat at their mean height minus the foot radius.

use nalgebra::{Matrix2, Matrix3, SymmetricEigen, Vector3};

use super::grid::TerrainMap;
use super::least_squares::fit_height_plane;
use crate::error::{check_finite, Error, Result};
use crate::plane::Plane;

/// Footprint and acceptance of the PCA plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneFitConfig {
    /// Footprint length along the body x axis, m (Go1 foot polygon ~0.38 + margin).
    pub footprint_length: f64,
    /// Footprint width along the body y axis, m (Go1 foot polygon ~0.26 + margin).
    pub footprint_width: f64,
    /// Minimum number of known cells for a map plane (>= 3).
    pub min_cells: usize,
}

impl Default for PlaneFitConfig {
    fn default() -> Self {
        Self {
            footprint_length: 0.45,
            footprint_width: 0.30,
            min_cells: 4,
        }
    }
}

impl PlaneFitConfig {
    /// Checks the values; errors name the field.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [
            ("plane.footprint_length", self.footprint_length),
            ("plane.footprint_width", self.footprint_width),
        ] {
            check_finite(field, v)?;
            if !(0.01..=5.0).contains(&v) {
                return Err(Error::OutOfRange {
                    field,
                    value: v,
                    min: 0.01,
                    max: 5.0,
                });
            }
        }
        if self.min_cells < 3 {
            return Err(Error::InvalidConfig {
                field: "plane.min_cells",
                reason: "a plane needs at least 3 cells",
            });
        }
        Ok(())
    }
}

/// A support plane and where it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneEstimate {
    pub plane: Plane,
    /// Number of map cells used (0 for the fallback).
    pub cells: usize,
    /// True when the plane is the PCA of map cells, false for a fallback.
    pub from_map: bool,
}

/// Eq. (2) over the known cells in the yawed footprint around (x, y). Returns the plane and the
/// number of cells, or `None` (too few cells, cells on a line, or a vertical normal).
pub fn pca_plane(
    map: &TerrainMap,
    x: f64,
    y: f64,
    yaw: f64,
    cfg: &PlaneFitConfig,
) -> Option<(Plane, usize)> {
    let res = map.resolution();
    let hl = (0.5 * cfg.footprint_length).max(res);
    let hw = (0.5 * cfg.footprint_width).max(res);
    let (s, c) = yaw.sin_cos();
    let ex = c.abs() * hl + s.abs() * hw;
    let ey = s.abs() * hl + c.abs() * hw;
    let rect = map.index_rect(x - ex, y - ey, x + ex, y + ey)?;
    let mut n = 0usize;
    let mut z_ref = 0.0;
    let mut sum = Vector3::zeros();
    let mut sum_sq = Matrix3::zeros();
    for idx in rect.iter() {
        let Some(cell) = map.get(idx).filter(|c| c.known) else {
            continue;
        };
        let (cx, cy) = map.centre_of(idx);
        let (dx, dy) = (cx - x, cy - y);
        if (c * dx + s * dy).abs() > hl + 1e-9 || (-s * dx + c * dy).abs() > hw + 1e-9 {
            continue;
        }
        if n == 0 {
            z_ref = cell.height;
        }
        let p = Vector3::new(dx, dy, cell.height - z_ref);
        sum += p;
        sum_sq += p * p.transpose();
        n += 1;
    }
    if n < cfg.min_cells {
        return None;
    }
    let nf = n as f64;
    let mean = sum / nf;
    let cov = (sum_sq - mean * sum.transpose()) / (nf - 1.0);
    // Cells on a line: the xy covariance has (almost) no extent across it.
    let cxy = Matrix2::new(cov[(0, 0)], cov[(0, 1)], cov[(1, 0)], cov[(1, 1)]);
    let (tr, det) = (cxy.trace(), cxy.determinant());
    let lambda_min = 0.5 * (tr - (tr * tr - 4.0 * det).max(0.0).sqrt());
    if lambda_min < (0.25 * res) * (0.25 * res) {
        return None;
    }
    let eig = SymmetricEigen::new(cov);
    let k = eig.eigenvalues.imin();
    let normal: Vector3<f64> = eig.eigenvectors.column(k).into_owned();
    let centroid = Vector3::new(x + mean.x, y + mean.y, z_ref + mean.z);
    Plane::through_point(&centroid, &normal)
        .ok()
        .map(|p| (p, n))
}

/// Fallback plane from the foot centres: least squares through the feet in contact (lowered by
/// the foot radius), else flat at their mean height minus the radius (all feet if none in contact).
pub fn feet_plane(feet: &[Vector3<f64>; 4], contact: &[bool; 4], foot_radius: f64) -> Plane {
    if let Some(hp) = fit_height_plane(feet, contact, 0.02) {
        return hp.lowered_along_normal(foot_radius).to_plane();
    }
    let any = contact.iter().any(|&c| c);
    let (mut sum, mut n) = (0.0, 0.0);
    for (f, &c) in feet.iter().zip(contact) {
        if c || !any {
            sum += f.z;
            n += 1.0;
        }
    }
    Plane::flat(sum / n - foot_radius)
}

/// The support plane: PCA over the map when possible, else [`feet_plane`].
pub fn support_plane(
    map: &TerrainMap,
    base: (f64, f64),
    yaw: f64,
    feet: &[Vector3<f64>; 4],
    contact: &[bool; 4],
    foot_radius: f64,
    cfg: &PlaneFitConfig,
) -> PlaneEstimate {
    match pca_plane(map, base.0, base.1, yaw, cfg) {
        Some((plane, cells)) => PlaneEstimate {
            plane,
            cells,
            from_map: true,
        },
        None => PlaneEstimate {
            plane: feet_plane(feet, contact, foot_radius),
            cells: 0,
            from_map: false,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::grid::MapConfig;

    fn map_of(res: f64, f: impl Fn(f64, f64) -> f64, half: f64) -> TerrainMap {
        let mut m = TerrainMap::new(&MapConfig {
            resolution: res,
            ..MapConfig::default()
        })
        .unwrap();
        m.recentre(50.0, -20.0);
        if let Some(rect) = m.index_rect(50.0 - half, -20.0 - half, 50.0 + half, -20.0 + half) {
            for idx in rect.iter() {
                let (x, y) = m.centre_of(idx);
                m.set(idx, f(x, y), 1.0);
            }
        }
        m
    }

    fn angle_between(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        a.normalize().dot(&b.normalize()).clamp(-1.0, 1.0).acos()
    }

    #[test]
    fn pca_recovers_a_15_degree_plane_far_from_the_origin() {
        let t = 15f64.to_radians().tan();
        for res in [0.2, 0.1, 0.05] {
            let m = map_of(res, |x, y| 3.0 + t * (0.6 * x + 0.8 * y), 1.0);
            let cfg = PlaneFitConfig::default();
            let (p, n) = pca_plane(&m, 50.0, -20.0, 0.7, &cfg).unwrap();
            let truth = Vector3::new(-0.6 * t, -0.8 * t, 1.0);
            assert!(
                angle_between(&p.normal, &truth).to_degrees() < 1e-6,
                "res {res}"
            );
            assert!((p.height_at(50.0, -20.0) - (3.0 + t * (30.0 - 16.0))).abs() < 1e-9);
            assert!(n >= cfg.min_cells);
        }
    }

    #[test]
    fn footprint_is_a_yawed_rectangle() {
        let m = map_of(0.05, |_, _| 0.0, 1.0);
        let cfg = PlaneFitConfig::default();
        // Off-grid base so that no cell centre lies on the footprint boundary.
        let (_, n0) = pca_plane(&m, 50.01, -20.01, 0.0, &cfg).unwrap();
        let (_, n1) = pca_plane(&m, 50.01, -20.01, std::f64::consts::FRAC_PI_2, &cfg).unwrap();
        // 0.45 x 0.30 at 0.05 m: 9 x 6 cell centres either way round.
        assert_eq!(n0, 54);
        assert_eq!(n1, 54);
    }

    #[test]
    fn too_few_cells_fall_back_to_the_feet_in_contact() {
        let m = map_of(0.05, |_, _| 0.0, 0.02); // no cell centre within 2 cm of the base
        let feet = [(0.19, -0.13), (0.19, 0.13), (-0.19, -0.13), (-0.19, 0.13)]
            .map(|(x, y)| Vector3::new(50.0 + x, -20.0 + y, 0.1 * x + 0.02));
        let est = support_plane(
            &m,
            (50.0, -20.0),
            0.0,
            &feet,
            &[true; 4],
            0.02,
            &PlaneFitConfig::default(),
        );
        assert!(!est.from_map);
        assert_eq!(est.cells, 0);
        assert!(
            (est.plane.height_at(50.0, -20.0) - (0.02 - 0.02 * (1.0f64 + 0.01).sqrt())).abs()
                < 1e-9
        );
        // Two feet in contact: flat at their mean height minus the radius.
        let est = support_plane(
            &m,
            (50.0, -20.0),
            0.0,
            &feet,
            &[true, true, false, false],
            0.02,
            &PlaneFitConfig::default(),
        );
        assert!(!est.from_map);
        assert_eq!(est.plane.normal, Vector3::z());
        assert!((est.plane.height_at(0.0, 0.0) - (0.019 + 0.02 - 0.02)).abs() < 1e-12);
    }

    #[test]
    fn a_line_of_cells_is_not_a_plane() {
        let mut m = TerrainMap::new(&MapConfig::default()).unwrap();
        for k in -4..=4 {
            let idx = m.index_of(0.05 * k as f64 + 0.01, 0.01).unwrap();
            m.set(idx, 0.0, 1.0);
        }
        assert!(pca_plane(&m, 0.0, 0.0, 0.0, &PlaneFitConfig::default()).is_none());
    }
}
