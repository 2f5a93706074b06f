//! Footholds kept off the mapped step edges: a foot that lands on a nose slides off it (up or
//! down the riser), and one that lands just before a riser stubs its toe on the next swing.
//!
//! Along the swing's horizontal direction u, a touchdown point p is *level* when the known cells
//! at p - u m and p + u m (m = [`EDGE_MARGIN_M`]) are within [`EDGE_RISE_M`] of the cell at p
//! (unknown cells count as level: the map only holds where the feet have been). A target that
//! is not level is moved along u, forward or back, to the nearest level point within
//! [`MAX_EDGE_SHIFT_M`], forward first on a tie; when none is found it stays (the swing
//! clearance still lifts the foot over the edge). Its height is then the swing clearance's
//! ([`super::clearance::target_on_map`]).
//!
//! The edge is where the map puts it: with the step write's half disc
//! ([`super::touchdown::mark_step`]) at the boundary of the first cell raised, so within a cell
//! (5 cm at the default resolution) of the nose.

use nalgebra::{Vector2, Vector3};

use crate::terrain::TerrainMap;

/// Distance a foothold keeps from a mapped edge, m (the foot ball's radius plus a cell's
/// half-width of map uncertainty).
pub const EDGE_MARGIN_M: f64 = 0.05;
/// Height difference between neighbouring cells that is an edge, m (the early touchdown's step
/// threshold, [`super::touchdown::STEP_MIN_RISE_M`]).
pub const EDGE_RISE_M: f64 = super::touchdown::STEP_MIN_RISE_M;
/// Largest move of a foothold off an edge, m.
pub const MAX_EDGE_SHIFT_M: f64 = 0.08;
/// Increment of the search for a level point, m.
const SHIFT_STEP_M: f64 = 0.01;

/// Whether `p` (xy) is level along `u` in `map` (see the module doc).
fn level(map: &TerrainMap, p: Vector2<f64>, u: Vector2<f64>) -> bool {
    let Some(here) = map.height_at(p.x, p.y) else {
        // Unknown ground under the foot: no edge is mapped there.
        return true;
    };
    [-EDGE_MARGIN_M, EDGE_MARGIN_M].iter().all(|&d| {
        let q = p + u * d;
        map.height_at(q.x, q.y)
            .is_none_or(|h| (h - here).abs() < EDGE_RISE_M)
    })
}

/// `target` (a touchdown foot-ball centre, world, m) moved along `ahead` (the swing's horizontal
/// direction, world) to the nearest point at least [`EDGE_MARGIN_M`] from a mapped edge (see the
/// module doc); unchanged when it is level, when `ahead` is zero or when no level point lies
/// within [`MAX_EDGE_SHIFT_M`]. Allocation-free.
pub fn off_edges(map: &TerrainMap, target: Vector3<f64>, ahead: &Vector2<f64>) -> Vector3<f64> {
    let Some(u) = ahead.try_normalize(1e-9) else {
        return target;
    };
    let p = target.xy();
    if level(map, p, u) {
        return target;
    }
    let steps = (MAX_EDGE_SHIFT_M / SHIFT_STEP_M).round() as i32;
    for k in 1..=steps {
        for sign in [1.0, -1.0] {
            let q = p + u * (sign * k as f64 * SHIFT_STEP_M);
            if level(map, q, u) {
                return Vector3::new(q.x, q.y, target.z);
            }
        }
    }
    target
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::{CellIndex, MapConfig};

    /// Flat map at 0 up to x = 0.6, a tread at `rise` from 0.6 to 0.9 (known cells only
    /// where `known_to` (x) allows).
    fn stair_map(rise: f64, known_to: f64) -> TerrainMap {
        let mut m = TerrainMap::new(&MapConfig::default()).unwrap();
        let r = m.resolution();
        let mut x = 0.0;
        while x < known_to {
            for y in [-0.1, -0.05, 0.0, 0.05, 0.1] {
                let idx: CellIndex = m.index_of(x + 0.5 * r, y).unwrap();
                let (cx, _) = m.centre_of(idx);
                let h = if cx > 0.6 { rise } else { 0.0 };
                m.set(idx, h, 50.0);
            }
            x += r;
        }
        m
    }

    #[test]
    fn a_foothold_on_a_nose_moves_onto_the_tread() {
        let m = stair_map(0.1, 0.9);
        let t = off_edges(&m, Vector3::new(0.62, 0.0, 0.12), &Vector2::x());
        // The cell behind the target (0.57) is the floor: forward until 0.05 m behind is level.
        assert!(t.x >= 0.65 - 1e-9 && t.x <= 0.70, "{t:?}");
        assert_eq!(t.z, 0.12);
    }

    #[test]
    fn a_foothold_before_a_riser_moves_off_it_and_a_level_one_stays() {
        let m = stair_map(0.1, 0.9);
        let t = off_edges(&m, Vector3::new(0.58, 0.0, 0.02), &Vector2::x());
        assert!((t - Vector3::new(0.58, 0.0, 0.02)).norm() > 0.01, "{t:?}");
        assert!(
            (m.height_at(t.x - 0.05, 0.0).unwrap() - m.height_at(t.x + 0.05, 0.0).unwrap()).abs()
                < EDGE_RISE_M
        );
        let level_target = Vector3::new(0.3, 0.0, 0.02);
        assert_eq!(off_edges(&m, level_target, &Vector2::x()), level_target);
        // Going down the same edge (u = -x) is as much an edge.
        let t = off_edges(&m, Vector3::new(0.62, 0.0, 0.12), &-Vector2::x());
        assert!((t.x - 0.62).abs() > 0.01);
        // No direction, no move; unknown ground is level.
        assert_eq!(
            off_edges(&m, Vector3::new(0.62, 0.0, 0.12), &Vector2::zeros()).x,
            0.62
        );
        let blank = TerrainMap::new(&MapConfig::default()).unwrap();
        let t = Vector3::new(0.62, 0.0, 0.12);
        assert_eq!(off_edges(&blank, t, &Vector2::x()), t);
    }

    #[test]
    fn moving_off_edges_does_not_allocate() {
        let m = stair_map(0.1, 0.9);
        let info = allocation_counter::measure(|| {
            for k in 0..50 {
                let x = 0.5 + 0.005 * k as f64;
                std::hint::black_box(off_edges(&m, Vector3::new(x, 0.0, 0.1), &Vector2::x()));
            }
        });
        assert_eq!(info.count_total, 0);
    }
}
