//! Algorithm 1 (paper Sec. III-A): probabilistic fusion of the feet's support triangles into the map.
//!
//! Phase 1: for each leg, the triangle of its foot and its two neighbours in the foot quadrilateral
//! FR-FL-RL-RR (FR: FL, RR; FL: FR, RL; RR: FR, RL; RL: FL, RR); its plane by the cross product of
//! eq. (1); its confidence = mean contact probability of the three feet.
//! Phase 2: every cell whose centre lies in at least one triangle (xy projection) is updated.
//!
//! Cell update (our design; the paper leaves `Update()` open):
//! - target height t = sum_k c_k h_k / sum_k c_k over the covering triangles k, where h_k is the
//!   triangle's ground plane at the cell centre and c_k its confidence; the sample weight is
//!   w = max_k c_k (overlapping triangles share feet, so their evidence is not independent);
//! - temporal fusion with the stored (h, c): h <- (c h + w t) / (c + w), c <- min(c + w, cap).
//!   Until c reaches the cap this is the running confidence-weighted mean of every sample (so a
//!   static terrain converges to the mean of its observations); after that every new sample keeps
//!   a gain of at least w / (cap + w), so a wrong or changed cell is corrected within about
//!   cap / w updates. At 500 Hz with c ~ 0.8 the default cap of 50 is a ~0.12 s memory.
//!
//! The feet are foot centres; the ground plane is the triangle's plane moved down by the foot
//! radius along its normal (exact for a sphere resting on a plane). A cell centre on a triangle
//! edge counts as inside (inclusive test, unlike grid_map's strict even-odd rule), so the shared
//! diagonals of the quadrilateral leave no unfilled line. Triangles whose xy area is below
//! `min_area` (collinear or near-vertical feet) are skipped.

use nalgebra::Vector3;

use super::grid::TerrainMap;
use crate::error::{check_finite, Error, Result};
use crate::plane::Plane;

/// The two neighbours of each leg in the quadrilateral FR-FL-RL-RR (leg order FR, FL, RR, RL).
pub const NEIGHBOURS: [[usize; 2]; 4] = [[1, 2], [0, 3], [0, 3], [1, 2]];

/// Tuning of the triangle fusion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FusionConfig {
    /// Cap on the stored cell confidence (sum of sample weights), >= 1.
    pub confidence_cap: f64,
    /// Triangles with a smaller xy area are skipped, m^2 (the Go1 support triangles are ~0.05).
    pub min_area: f64,
    /// Triangles with a lower confidence are skipped.
    pub min_confidence: f64,
}

impl Default for FusionConfig {
    fn default() -> Self {
        Self {
            confidence_cap: 50.0,
            min_area: 1e-3,
            min_confidence: 0.05,
        }
    }
}

impl FusionConfig {
    /// Checks the values; errors name the field.
    pub fn validate(&self) -> Result<()> {
        for (field, v, min, max) in [
            ("fusion.confidence_cap", self.confidence_cap, 1.0, 1e9),
            ("fusion.min_area", self.min_area, 1e-9, 1.0),
            ("fusion.min_confidence", self.min_confidence, 0.0, 1.0),
        ] {
            check_finite(field, v)?;
            if !(min..=max).contains(&v) {
                return Err(Error::OutOfRange {
                    field,
                    value: v,
                    min,
                    max,
                });
            }
        }
        Ok(())
    }
}

/// One support triangle projected on xy, with its ground plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupportTriangle {
    /// Vertices' xy, counter-clockwise.
    xy: [[f64; 2]; 3],
    /// Ground plane (the feet's plane lowered by the foot radius).
    pub plane: Plane,
    /// Mean contact probability of the three feet.
    pub confidence: f64,
}

impl SupportTriangle {
    /// Builds the triangle of three foot centres (eq. 1); `None` if its xy area is below `min_area`.
    pub fn new(
        p: [&Vector3<f64>; 3],
        confidence: f64,
        foot_radius: f64,
        min_area: f64,
    ) -> Option<Self> {
        let (a, b, c) = (p[0], p[1], p[2]);
        // Eq. (1): K = (p2 - p1) x (p3 - p1), D = -K . p1. K3 is twice the signed xy area.
        let k = (b - a).cross(&(c - a));
        if 0.5 * k.z.abs() < min_area {
            return None;
        }
        let plane = Plane::from_coefficients(k, -k.dot(a)).ok()?;
        let ground = Plane {
            normal: plane.normal,
            d: plane.d + foot_radius,
        };
        let mut xy = [[a.x, a.y], [b.x, b.y], [c.x, c.y]];
        if k.z < 0.0 {
            xy.swap(1, 2);
        }
        Some(Self {
            xy,
            plane: ground,
            confidence,
        })
    }

    /// Inclusive point-in-triangle test in xy (edge functions of a counter-clockwise triangle).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        const EPS: f64 = 1e-12;
        (0..3).all(|i| {
            let [ax, ay] = self.xy[i];
            let [bx, by] = self.xy[(i + 1) % 3];
            (bx - ax) * (y - ay) - (by - ay) * (x - ax) >= -EPS
        })
    }

    /// xy bounding box (xmin, ymin, xmax, ymax).
    pub fn bounds(&self) -> (f64, f64, f64, f64) {
        let mut b = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        for [x, y] in self.xy {
            b = (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y));
        }
        b
    }
}

/// The (up to) four support triangles of Algorithm 1 phase 1; `None` where skipped.
pub fn support_triangles(
    feet: &[Vector3<f64>; 4],
    prob: &[f64; 4],
    valid: &[bool; 4],
    foot_radius: f64,
    cfg: &FusionConfig,
) -> [Option<SupportTriangle>; 4] {
    let mut out = [None; 4];
    for (leg, slot) in out.iter_mut().enumerate() {
        let [n1, n2] = NEIGHBOURS[leg];
        if !(valid[leg] && valid[n1] && valid[n2]) {
            continue;
        }
        let confidence = (prob[leg] + prob[n1] + prob[n2]) / 3.0;
        if confidence < cfg.min_confidence {
            continue;
        }
        *slot = SupportTriangle::new(
            [&feet[leg], &feet[n1], &feet[n2]],
            confidence,
            foot_radius,
            cfg.min_area,
        );
    }
    out
}

/// Result of one fusion pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FusionStats {
    pub triangles: usize,
    pub cells_updated: usize,
}

/// Algorithm 1 phases 1-2: fuses the support triangles of `feet` (foot centres, world) into `map`.
/// Only the cells in the triangles' bounding box are visited. Allocation-free.
pub fn fuse_support_triangles(
    map: &mut TerrainMap,
    feet: &[Vector3<f64>; 4],
    prob: &[f64; 4],
    valid: &[bool; 4],
    foot_radius: f64,
    cfg: &FusionConfig,
) -> FusionStats {
    let tris = support_triangles(feet, prob, valid, foot_radius, cfg);
    let mut stats = FusionStats::default();
    let mut bb = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    let mut bounds = [(0.0, 0.0, 0.0, 0.0); 4];
    for (t, b) in tris.iter().zip(bounds.iter_mut()) {
        if let Some(t) = t {
            *b = t.bounds();
            bb = (bb.0.min(b.0), bb.1.min(b.1), bb.2.max(b.2), bb.3.max(b.3));
            stats.triangles += 1;
        }
    }
    if stats.triangles == 0 {
        return stats;
    }
    let Some(rect) = map.index_rect(bb.0, bb.1, bb.2, bb.3) else {
        return stats;
    };
    for idx in rect.iter() {
        let (x, y) = map.centre_of(idx);
        let (mut sum_ch, mut sum_c, mut w) = (0.0, 0.0, 0.0f64);
        for (t, b) in tris.iter().zip(bounds.iter()) {
            let Some(t) = t else { continue };
            if x < b.0 || x > b.2 || y < b.1 || y > b.3 || !t.contains(x, y) {
                continue;
            }
            sum_ch += t.confidence * t.plane.height_at(x, y);
            sum_c += t.confidence;
            w = w.max(t.confidence);
        }
        if sum_c <= 0.0 {
            continue;
        }
        let target = sum_ch / sum_c;
        if let Some(cell) = map.get_mut(idx) {
            if cell.known {
                cell.height = (cell.confidence * cell.height + w * target) / (cell.confidence + w);
                cell.confidence = (cell.confidence + w).min(cfg.confidence_cap);
            } else {
                cell.height = target;
                cell.confidence = w.min(cfg.confidence_cap);
                cell.known = true;
            }
            stats.cells_updated += 1;
        }
    }
    stats
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::grid::MapConfig;

    fn map(res: f64) -> TerrainMap {
        TerrainMap::new(&MapConfig {
            resolution: res,
            ..MapConfig::default()
        })
        .unwrap()
    }

    /// Foot centres of a Go1-sized stance on z = a x + b y + c, radius r above the ground.
    fn feet_on_plane(cx: f64, a: f64, b: f64, c: f64, r: f64) -> [Vector3<f64>; 4] {
        let n = Vector3::new(-a, -b, 1.0).normalize();
        [(0.19, -0.13), (0.19, 0.13), (-0.19, -0.13), (-0.19, 0.13)].map(|(x, y)| {
            let g = Vector3::new(cx + x, y, a * (cx + x) + b * y + c);
            g + r * n
        })
    }

    #[test]
    fn neighbour_table_is_the_quadrilateral_fr_fl_rl_rr() {
        // Each leg's two neighbours are adjacent in the cycle FR(0) - FL(1) - RL(3) - RR(2).
        let cycle = [0usize, 1, 3, 2];
        for (k, &leg) in cycle.iter().enumerate() {
            let prev = cycle[(k + 3) % 4];
            let next = cycle[(k + 1) % 4];
            let mut n = NEIGHBOURS[leg];
            n.sort();
            let mut e = [prev, next];
            e.sort();
            assert_eq!(n, e, "leg {leg}");
        }
    }

    #[test]
    fn triangle_plane_is_eq_1_lowered_by_the_foot_radius() {
        let a = Vector3::new(0.0, 0.0, 0.02);
        let b = Vector3::new(1.0, 0.0, 0.12);
        let c = Vector3::new(0.0, 1.0, 0.02);
        let t = SupportTriangle::new([&a, &b, &c], 1.0, 0.0, 1e-3).unwrap();
        assert!((t.plane.height_at(0.5, 0.5) - 0.07).abs() < 1e-12);
        let t = SupportTriangle::new([&a, &c, &b], 1.0, 0.02, 1e-3).unwrap();
        let n = t.plane.normal;
        assert!((t.plane.signed_distance(&a) - 0.02).abs() < 1e-12);
        assert!(n.z > 0.0);
    }

    #[test]
    fn point_in_triangle_is_inclusive_and_orientation_free() {
        let a = Vector3::new(0.0, 0.0, 0.0);
        let b = Vector3::new(1.0, 0.0, 0.0);
        let c = Vector3::new(0.0, 1.0, 0.0);
        for t in [
            SupportTriangle::new([&a, &b, &c], 1.0, 0.0, 1e-3).unwrap(),
            SupportTriangle::new([&a, &c, &b], 1.0, 0.0, 1e-3).unwrap(),
        ] {
            assert!(t.contains(0.2, 0.2));
            assert!(t.contains(0.5, 0.5)); // on the hypotenuse
            assert!(t.contains(0.0, 0.3)); // on an edge
            assert!(!t.contains(0.6, 0.6));
            assert!(!t.contains(-0.01, 0.5));
        }
    }

    #[test]
    fn collinear_feet_are_skipped() {
        let a = Vector3::new(0.0, 0.0, 0.0);
        let b = Vector3::new(0.2, 0.0, 0.0);
        let c = Vector3::new(0.4, 0.0001, 0.1);
        assert!(SupportTriangle::new([&a, &b, &c], 1.0, 0.0, 1e-3).is_none());
        let mut m = map(0.05);
        let feet = [a, b, c, Vector3::new(0.6, 0.0, 0.0)];
        let s = fuse_support_triangles(
            &mut m,
            &feet,
            &[1.0; 4],
            &[true; 4],
            0.0,
            &FusionConfig::default(),
        );
        assert_eq!(s.triangles, 0);
        assert_eq!(m.known_count(), 0);
    }

    #[test]
    fn one_stance_fills_the_foot_quadrilateral_with_the_true_slope() {
        let (a, b, c, r) = (0.2679, 0.05, 0.3, 0.02);
        let feet = feet_on_plane(1.0, a, b, c, r);
        let mut m = map(0.05);
        let s = fuse_support_triangles(
            &mut m,
            &feet,
            &[0.8; 4],
            &[true; 4],
            r,
            &FusionConfig::default(),
        );
        assert_eq!(s.triangles, 4);
        // The 0.38 x 0.26 rectangle holds 8 x 5 cell centres at 0.05 m (plus boundary ones).
        assert!(s.cells_updated >= 40, "{}", s.cells_updated);
        let rect = m.index_rect(0.0, -1.0, 2.0, 1.0).unwrap();
        let mut n = 0;
        for idx in rect.iter() {
            let cell = m.get(idx).unwrap();
            if cell.known {
                let (x, y) = m.centre_of(idx);
                assert!((cell.height - (a * x + b * y + c)).abs() < 1e-9);
                assert!((x - 1.0).abs() <= 0.19 + 1e-9 && y.abs() <= 0.13 + 1e-9);
                n += 1;
            }
        }
        assert_eq!(n, s.cells_updated);
    }

    #[test]
    fn repeated_samples_converge_and_the_cap_keeps_the_cell_correctable() {
        let cfg = FusionConfig {
            confidence_cap: 10.0,
            ..FusionConfig::default()
        };
        let mut m = map(0.1);
        let low = feet_on_plane(0.0, 0.0, 0.0, 0.0, 0.0);
        for _ in 0..100 {
            fuse_support_triangles(&mut m, &low, &[1.0; 4], &[true; 4], 0.0, &cfg);
        }
        let cell = *m.get(m.index_of(0.01, 0.01).unwrap()).unwrap();
        assert_eq!(cell.confidence, 10.0);
        assert!(cell.height.abs() < 1e-12);
        // The terrain changes: the cell follows with gain >= 1/11 per sample.
        let high = feet_on_plane(0.0, 0.0, 0.0, 0.1, 0.0);
        for _ in 0..60 {
            fuse_support_triangles(&mut m, &high, &[1.0; 4], &[true; 4], 0.0, &cfg);
        }
        let h = m.height_at(0.01, 0.01).unwrap();
        assert!(
            (h - 0.1).abs() < 0.1 * (10.0f64 / 11.0).powi(60) + 1e-9,
            "{h}"
        );
    }

    #[test]
    fn overlapping_triangles_give_the_confidence_weighted_mean() {
        // Non-planar feet: FR raised. Cells covered by two triangles take their weighted mean.
        let mut feet = feet_on_plane(0.0, 0.0, 0.0, 0.0, 0.0);
        feet[0].z = 0.04;
        let prob = [1.0, 0.5, 0.5, 0.5];
        let mut m = map(0.05);
        let cfg = FusionConfig::default();
        fuse_support_triangles(&mut m, &feet, &prob, &[true; 4], 0.0, &cfg);
        let tris = support_triangles(&feet, &prob, &[true; 4], 0.0, &cfg);
        let (x, y) = m.centre_of(m.index_of(0.06, -0.01).unwrap());
        let (mut num, mut den) = (0.0, 0.0);
        for t in tris.iter().flatten() {
            if t.contains(x, y) {
                num += t.confidence * t.plane.height_at(x, y);
                den += t.confidence;
            }
        }
        assert!(den > 0.0);
        assert!((m.height_at(x, y).unwrap() - num / den).abs() < 1e-12);
    }
}
