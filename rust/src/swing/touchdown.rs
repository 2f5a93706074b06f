//! A step found by an early touchdown: a swing foot that meets firm ground before its scheduled
//! touchdown, clearly higher than the touchdown the plane predicted, stands on a step the map
//! does not hold yet (the front feet on stairs climbed blind). The ground under it is written
//! into the map at once, so the swing clearance ([`super::clearance`]) of this foot and of the
//! feet behind it sees the step.
//!
//! The write only raises cells (the touch proves ground at least this high there) within
//! [`STEP_MARK_RADIUS_M`] of the foot and not behind it along the swing (the half disc ahead),
//! with the fusion's confidence cap, so the support-triangle fusion (paper Algorithm 1) blends
//! the cells again once the foot becomes a vertex of its triangles. A toe that meets a nose
//! touches it with the front of the ball: the cells behind the foot are the lower tread. Raising
//! them (a full disc) moved the mapped edge up to a cell towards the robot; a foot that then
//! slid off the nose stood 3-4 cm below the map and the ground-miss detection took the riser
//! for a drop (docs/stairs.md, "With the CBFs on: why the climbs fall and the descents stop").

use nalgebra::{Vector2, Vector3};

use crate::terrain::{CellIndex, TerrainMap};

/// Smallest height of the touched ground above the planned touchdown ground that counts as a
/// step, m (below it the foot merely landed a little early on the expected ground).
pub const STEP_MIN_RISE_M: f64 = 0.03;
/// Earliest swing phase at which a touch counts (before it the foot is still leaving the
/// ground it lifted off from).
pub const EARLIEST_PHASE: f64 = 0.2;
/// Cells whose centre lies within this distance of the foot are written, m.
pub const STEP_MARK_RADIUS_M: f64 = 0.06;

/// One swing foot's evidence this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TouchEvidence {
    /// Swing phase in [0, 1].
    pub phase: f64,
    /// Whether the contact estimator reports firm contact (force-confirmed).
    pub contact: bool,
    /// Foot-ball centre, world, m.
    pub foot: Vector3<f64>,
    /// Planned touchdown foot-ball centre, world, m.
    pub target: Vector3<f64>,
}

/// The sole height of a step under the foot, or `None` when this is not an early touchdown on
/// a step (no contact, too early in the swing, not higher than planned by
/// [`STEP_MIN_RISE_M`], non-finite input).
pub fn early_step(e: &TouchEvidence, foot_radius: f64) -> Option<f64> {
    if !e.contact || !(EARLIEST_PHASE..1.0).contains(&e.phase) {
        return None;
    }
    let sole = e.foot.z - foot_radius;
    let rise = e.foot.z - e.target.z;
    (sole.is_finite() && rise.is_finite() && rise >= STEP_MIN_RISE_M).then_some(sole)
}

/// Raises the cells within [`STEP_MARK_RADIUS_M`] of `foot` (xy) whose centre is not behind it
/// along `ahead` (the swing's horizontal direction, world; a zero vector writes the whole disc)
/// to at least `sole` (m), known, with `confidence`. Returns the cells written. Allocation-free.
pub fn mark_step(
    map: &mut TerrainMap,
    foot: &Vector3<f64>,
    ahead: &Vector2<f64>,
    sole: f64,
    confidence: f64,
) -> usize {
    write_disc(map, foot, ahead, sole, confidence, 0.0, |h| h < sole)
}

/// A step down found by a probing stance foot (controller::missing_ground): lowers the cells
/// within [`STEP_MARK_RADIUS_M`] of `foot` (xy) that are unknown or higher than `sole` (m) to
/// it, known, with `confidence`, from the foot's own cell forward along `ahead` (the foot is past
/// the edge; the cells behind it are the upper level). Returns the cells written.
/// Allocation-free.
pub fn mark_step_down(
    map: &mut TerrainMap,
    foot: &Vector3<f64>,
    ahead: &Vector2<f64>,
    sole: f64,
    confidence: f64,
) -> usize {
    let behind = 0.5 * map.resolution();
    write_disc(map, foot, ahead, sole, confidence, behind, |h| h > sole)
}

/// Writes `sole` into the known cells within [`STEP_MARK_RADIUS_M`] of `foot` no more than
/// `behind` (m) behind it along `ahead`, where unknown or where `replace(height)` holds.
fn write_disc(
    map: &mut TerrainMap,
    foot: &Vector3<f64>,
    ahead: &Vector2<f64>,
    sole: f64,
    confidence: f64,
    behind: f64,
    replace: impl Fn(f64) -> bool,
) -> usize {
    let u = ahead.try_normalize(1e-9).unwrap_or_else(Vector2::zeros);
    let Some(centre) = map.index_of(foot.x, foot.y) else {
        return 0;
    };
    if !sole.is_finite() {
        return 0;
    }
    let r = map.resolution();
    let reach = (STEP_MARK_RADIUS_M / r).ceil() as i64;
    let mut written = 0;
    for iy in centre.iy - reach..=centre.iy + reach {
        for ix in centre.ix - reach..=centre.ix + reach {
            let idx = CellIndex { ix, iy };
            let (cx, cy) = map.centre_of(idx);
            let (dx, dy) = (cx - foot.x, cy - foot.y);
            if dx.hypot(dy) > STEP_MARK_RADIUS_M || dx * u.x + dy * u.y < -behind {
                continue;
            }
            let write = map
                .get(idx)
                .map(|c| !c.known || replace(c.height))
                .unwrap_or(false);
            if write && map.set(idx, sole, confidence) {
                written += 1;
            }
        }
    }
    written
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::MapConfig;

    fn evidence(phase: f64, contact: bool, foot_z: f64) -> TouchEvidence {
        TouchEvidence {
            phase,
            contact,
            foot: Vector3::new(0.6, 0.1, foot_z),
            target: Vector3::new(0.65, 0.1, 0.02),
        }
    }

    #[test]
    fn a_firm_touch_well_above_the_plan_is_a_step() {
        let sole = early_step(&evidence(0.6, true, 0.12), 0.02).unwrap();
        assert!((sole - 0.10).abs() < 1e-12);
        // Landing a little early on the expected ground, no contact, or still lifting off.
        assert_eq!(early_step(&evidence(0.9, true, 0.03), 0.02), None);
        assert_eq!(early_step(&evidence(0.6, false, 0.12), 0.02), None);
        assert_eq!(early_step(&evidence(0.1, true, 0.12), 0.02), None);
        assert_eq!(early_step(&evidence(f64::NAN, true, 0.12), 0.02), None);
    }

    #[test]
    fn marking_raises_the_cells_around_the_foot_only() {
        let mut m = TerrainMap::new(&MapConfig::default()).unwrap();
        let foot = Vector3::new(0.61, 0.12, 0.12);
        let under = m.index_of(foot.x, foot.y).unwrap();
        let higher = CellIndex {
            ix: under.ix + 1,
            iy: under.iy,
        };
        m.set(higher, 0.3, 1.0);
        let n = mark_step(&mut m, &foot, &Vector2::zeros(), 0.10, 50.0);
        assert!((4..=13).contains(&n), "{n} cells");
        assert_eq!(m.height_at(foot.x, foot.y), Some(0.10));
        assert_eq!(m.get(higher).unwrap().height, 0.3, "never lowered");
        assert_eq!(m.height_at(foot.x + 0.2, foot.y), None, "beyond the radius");
        let info = allocation_counter::measure(|| {
            std::hint::black_box(mark_step(&mut m, &foot, &Vector2::x(), 0.11, 50.0));
        });
        assert_eq!(info.count_total, 0);
    }

    #[test]
    fn a_step_down_lowers_the_cells_under_and_ahead_of_the_foot_not_the_level_behind() {
        let mut m = TerrainMap::new(&MapConfig::default()).unwrap();
        // The upper level (0.1 m) known behind the foot and under it (fused between the feet).
        for idx in m.index_rect(0.3, -0.2, 0.64, 0.2).unwrap().iter() {
            m.set(idx, 0.1, 50.0);
        }
        let foot = Vector3::new(0.63, 0.0, 0.02);
        let n = mark_step_down(&mut m, &foot, &Vector2::x(), 0.0, 50.0);
        assert!(n > 0);
        assert_eq!(m.height_at(0.63, 0.0), Some(0.0), "under the foot");
        assert_eq!(m.height_at(0.67, 0.0), Some(0.0), "ahead");
        assert_eq!(m.height_at(0.58, 0.0), Some(0.1), "the level behind stays");
        // Never raised.
        let before = m.height_at(0.67, 0.0);
        mark_step_down(&mut m, &foot, &Vector2::x(), 0.05, 50.0);
        assert_eq!(m.height_at(0.67, 0.0), before);
        let info = allocation_counter::measure(|| {
            std::hint::black_box(mark_step_down(&mut m, &foot, &Vector2::x(), -0.01, 50.0));
        });
        assert_eq!(info.count_total, 0);
    }

    #[test]
    fn a_toe_on_a_nose_raises_the_tread_ahead_not_the_ground_behind() {
        // Nose at x = 0.60 (a cell boundary), the ball touching it from the lower tread.
        let mut m = TerrainMap::new(&MapConfig::default()).unwrap();
        let foot = Vector3::new(0.586, 0.0, 0.088);
        let n = mark_step(&mut m, &foot, &Vector2::x(), 0.068, 50.0);
        assert!(n > 0);
        assert_eq!(m.height_at(0.61, 0.0), Some(0.068));
        assert_eq!(
            m.height_at(0.58, 0.0),
            None,
            "the lower tread stays as it was"
        );
    }
}
