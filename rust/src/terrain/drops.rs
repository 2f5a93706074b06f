//! Drops never mapped: proprioceptive detection of missing ground (beyond the paper).
//!
//! The map only knows where the feet have been, so the hazard search of [`super::hazard`] cannot
//! see a sheer edge the robot walks towards on ground it is exploring. A foot that should have
//! landed tells: a leg scheduled in stance for longer than [`MISS_AFTER_S`] whose foot sole is
//! still more than [`MISS_DEPTH_M`] below the ground it expected (the support plane, or the
//! map's lowest known height near the foot, [`lowest_known_near`]: a mapped step down is not a
//! miss) and whose force
//! sensor reads less
//! than half-contact (P_force < 0.5, eq. 6) has found no ground where the plane said it was.
//! A foot that meets ground lower than the plane (a step down) is loaded and is not a miss.
//!
//! On a miss the cells from the foot forward (along the walking direction, [`MARK_AHEAD_M`]) and
//! across it ([`MARK_HALF_WIDTH_M`]) are marked as drops in a [`DropLayer`], a state distinct
//! from the map's known/unknown cells. The hazard search treats a drop cell as a hazard at any
//! distance (it was found under a foot, nearer than `l_min`) and sets the CBF boundary
//! [`DROP_SETBACK_M`] before it, so that the trunk, whose front feet land ~0.2 m ahead of it,
//! stops with its feet on the known side. A firm contact on a marked cell unmarks it.
//!
//! A first sign of missing ground is not yet a drop: the foot may be stepping down onto lower
//! ground the map never held (a blind step down). Its strip is then marked *provisionally*
//! ([`DropLayer::mark_provisional`], owned by the leg): the hazard search treats it as any drop
//! cell, so the global CBF brakes at once, and the controller either confirms it (no ground
//! within the step-down depth: [`DropLayer::confirm`]) or withdraws it (ground found:
//! [`DropLayer::withdraw`]); see `controller::missing_ground`.
//!
//! The layer is a ring of tags over the map window's geometry: slot `(iy mod ny) nx + (ix mod
//! nx)` holds the global index of the cell it marks, so scrolling needs no clearing and lookups
//! are O(1); it is allocated once.

use nalgebra::{Vector2, Vector3};

use super::grid::{CellIndex, IndexRect, TerrainMap};
use crate::robot::NUM_LEGS;

/// Stance time after the scheduled touchdown before a foot without ground counts as a miss, s
/// (a trot swing is 0.17 s; touchdown jitter is a few ms, a late touchdown on a 5 cm lower
/// step ~20 ms).
pub const MISS_AFTER_S: f64 = 0.03;
/// Depth of the foot sole below the expected ground (the support plane, or the map's lowest
/// known height near the foot where that is lower: a mapped step down) from which a foot without
/// force has missed, m (plane errors are a few mm; the swing overshoots by ~1 cm).
pub const MISS_DEPTH_M: f64 = 0.03;
/// Length marked ahead of the missing foot along the walking direction, m.
pub const MARK_AHEAD_M: f64 = 0.3;
/// Half-width marked across the walking direction around the missing foot, m: covers the other
/// front (or hind) foot, 0.26 m across, and 9 cm beyond it, so that its next footholds, at the
/// edge of a drop square to the path, move back too.
pub const MARK_HALF_WIDTH_M: f64 = 0.6;
/// Distance from a drop cell back to the global CBF's boundary point, m: the front feet land
/// up to ~0.22 m ahead of the trunk origin, plus a margin.
pub const DROP_SETBACK_M: f64 = 0.3;

/// Tag of an empty slot (no cell has this index within any reachable window).
const EMPTY: CellIndex = CellIndex {
    ix: i64::MIN,
    iy: i64::MIN,
};

/// Cells marked as drops (missing ground found by a foot), aligned with a [`TerrainMap`].
#[derive(Debug, Clone)]
pub struct DropLayer {
    nx: usize,
    ny: usize,
    tags: Vec<CellIndex>,
    /// Height of the lowest foot sole seen at the miss, per slot, m.
    depth: Vec<f64>,
    /// Per slot, the legs whose provisional marks hold it (bit i: leg i); 0: confirmed.
    provisional: Vec<u8>,
    /// Per leg, the cells its provisional marks may hold (the union of their rectangles).
    pending: [Option<IndexRect>; NUM_LEGS],
    marked: usize,
}

impl DropLayer {
    /// A layer for maps of `map`'s shape (allocates once).
    pub fn new(map: &TerrainMap) -> Self {
        let (nx, ny) = map.shape();
        Self {
            nx,
            ny,
            tags: vec![EMPTY; nx * ny],
            depth: vec![0.0; nx * ny],
            provisional: vec![0; nx * ny],
            pending: [None; NUM_LEGS],
            marked: 0,
        }
    }

    fn slot(&self, idx: CellIndex) -> usize {
        let sx = idx.ix.rem_euclid(self.nx as i64) as usize;
        let sy = idx.iy.rem_euclid(self.ny as i64) as usize;
        sy * self.nx + sx
    }

    /// Unmarks every cell.
    pub fn clear(&mut self) {
        self.tags.fill(EMPTY);
        self.provisional.fill(0);
        self.pending = [None; NUM_LEGS];
        self.marked = 0;
    }

    /// The sole height recorded at the miss that marked `idx` (m), or `None` when `idx` is not
    /// a drop cell of `map`'s window.
    pub fn get(&self, map: &TerrainMap, idx: CellIndex) -> Option<f64> {
        if !map.contains(idx) {
            return None;
        }
        let s = self.slot(idx);
        (self.tags[s] == idx).then_some(self.depth[s])
    }

    /// Whether world (x, y) lies in a drop cell of `map`'s window.
    pub fn is_drop_at(&self, map: &TerrainMap, x: f64, y: f64) -> bool {
        map.index_of(x, y)
            .is_some_and(|idx| self.get(map, idx).is_some())
    }

    /// Marks the cells of the rectangle from the foot at `foot_xy` forward along the unit
    /// `direction` by [`MARK_AHEAD_M`] and +-[`MARK_HALF_WIDTH_M`] across it, with the sole
    /// height `sole_z` (m), as confirmed drops. Returns the number of cells newly marked.
    pub fn mark_ahead(
        &mut self,
        map: &TerrainMap,
        foot_xy: Vector2<f64>,
        direction: Vector2<f64>,
        sole_z: f64,
    ) -> usize {
        self.mark(map, foot_xy, direction, sole_z, None)
    }

    /// [`Self::mark_ahead`], provisionally for `leg` (an index below [`NUM_LEGS`]): the cells
    /// are drops for every lookup until [`Self::confirm`] or [`Self::withdraw`] for that leg
    /// decides them. A cell already confirmed stays confirmed.
    pub fn mark_provisional(
        &mut self,
        map: &TerrainMap,
        foot_xy: Vector2<f64>,
        direction: Vector2<f64>,
        sole_z: f64,
        leg: usize,
    ) -> usize {
        self.mark(map, foot_xy, direction, sole_z, Some(leg % NUM_LEGS))
    }

    fn mark(
        &mut self,
        map: &TerrainMap,
        foot_xy: Vector2<f64>,
        direction: Vector2<f64>,
        sole_z: f64,
        leg: Option<usize>,
    ) -> usize {
        let d = direction;
        let lateral = Vector2::new(-d.y, d.x);
        let half = 0.5 * map.resolution();
        let mut lo = Vector2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        // From half a cell behind the foot: the cell under it is marked too.
        for a in [-half, MARK_AHEAD_M] {
            for w in [-MARK_HALF_WIDTH_M, MARK_HALF_WIDTH_M] {
                let c = foot_xy + d * a + lateral * w;
                lo = lo.inf(&c);
                hi = hi.sup(&c);
            }
        }
        let Some(rect) = map.index_rect(lo.x, lo.y, hi.x, hi.y) else {
            return 0;
        };
        let bit = leg.map_or(0, |l| 1u8 << l);
        if let Some(l) = leg {
            self.pending[l] = Some(match self.pending[l] {
                Some(p) => IndexRect {
                    ix0: p.ix0.min(rect.ix0),
                    ix1: p.ix1.max(rect.ix1),
                    iy0: p.iy0.min(rect.iy0),
                    iy1: p.iy1.max(rect.iy1),
                },
                None => rect,
            });
        }
        let mut added = 0;
        for idx in rect.iter() {
            let (cx, cy) = map.centre_of(idx);
            let rel = Vector2::new(cx, cy) - foot_xy;
            let along = rel.dot(&d);
            if along < -half || along > MARK_AHEAD_M || rel.dot(&lateral).abs() > MARK_HALF_WIDTH_M
            {
                continue;
            }
            let s = self.slot(idx);
            if self.tags[s] != idx {
                self.tags[s] = idx;
                self.depth[s] = sole_z;
                self.provisional[s] = bit;
                added += 1;
            } else {
                self.depth[s] = self.depth[s].min(sole_z);
                // Confirmed stays confirmed; a provisional cell gains the owner (or becomes
                // confirmed by a confirmed mark).
                if self.provisional[s] != 0 {
                    self.provisional[s] = if bit == 0 {
                        0
                    } else {
                        self.provisional[s] | bit
                    };
                }
            }
        }
        self.marked += added;
        added
    }

    /// Visits the slots `leg`'s provisional marks hold, then forgets its pending rectangle.
    fn settle(&mut self, leg: usize, mut f: impl FnMut(&mut CellIndex, &mut u8)) {
        let leg = leg % NUM_LEGS;
        let Some(rect) = self.pending[leg].take() else {
            return;
        };
        let bit = 1u8 << leg;
        for idx in rect.iter() {
            let s = self.slot(idx);
            if self.tags[s] == idx && self.provisional[s] & bit != 0 {
                f(&mut self.tags[s], &mut self.provisional[s]);
            }
        }
    }

    /// The drop is real (no ground within reach): `leg`'s provisional cells become confirmed.
    pub fn confirm(&mut self, leg: usize) {
        self.settle(leg, |_, owners| *owners = 0);
    }

    /// Ground was found under `leg`: its provisional cells are unmarked, except those another
    /// leg's provisional marks still hold.
    pub fn withdraw(&mut self, leg: usize) {
        let bit = 1u8 << (leg % NUM_LEGS);
        self.settle(leg, |tag, owners| {
            *owners &= !bit;
            if *owners == 0 {
                *tag = EMPTY;
            }
        });
    }

    /// Whether `leg` holds provisional marks not yet confirmed or withdrawn.
    pub fn is_pending(&self, leg: usize) -> bool {
        self.pending[leg % NUM_LEGS].is_some()
    }

    /// Unmarks the cell under a foot in firm contact at `foot` (world, m): ground was found.
    pub fn unmark_at(&mut self, map: &TerrainMap, foot: &Vector3<f64>) {
        if let Some(idx) = map.index_of(foot.x, foot.y) {
            if self.get(map, idx).is_some() {
                let s = self.slot(idx);
                self.tags[s] = EMPTY;
            }
        }
    }

    /// Cells marked since the last clear (a diagnostic; cells unmarked or scrolled out stay
    /// counted).
    pub fn marked_count(&self) -> usize {
        self.marked
    }

    /// Writes 1 for drop cells and 0 elsewhere into `out` in the map's export layout ((ny, nx),
    /// row j = y, column i = x, from the window's lower-left cell).
    pub fn export(&self, map: &TerrainMap, out: &mut [bool]) {
        let (nx, ny) = map.shape();
        let o = map.origin_index();
        for j in 0..ny {
            for i in 0..nx {
                let idx = CellIndex {
                    ix: o.ix + i as i64,
                    iy: o.iy + j as i64,
                };
                if let Some(v) = out.get_mut(j * nx + i) {
                    *v = self.get(map, idx).is_some();
                }
            }
        }
    }
}

/// Radius around a stance foot within which a lower known cell makes lower ground expected, m:
/// a ledge mapped from below is known only where the collection's feet trod, 0.15-0.45 m past
/// its edge, so a foot stepping down just past the edge lands on unknown cells (taking it for a
/// miss there marked drops on a walkable 0.1 m ledge and the recovery fell). Less than a stride
/// (0.2 m at 0.6 m/s): lower ground known only farther away does not excuse a miss.
pub const LOWER_GROUND_RADIUS_M: f64 = 0.2;

/// The lowest known map height within [`LOWER_GROUND_RADIUS_M`] of (x, y) (m, world), `None`
/// when no cell there is known. Allocation-free.
pub fn lowest_known_near(map: &TerrainMap, x: f64, y: f64) -> Option<f64> {
    let r = LOWER_GROUND_RADIUS_M;
    let rect = map.index_rect(x - r, y - r, x + r, y + r)?;
    let mut lowest: Option<f64> = None;
    for idx in rect.iter() {
        let (cx, cy) = map.centre_of(idx);
        if (cx - x).hypot(cy - y) > r {
            continue;
        }
        if let Some(c) = map.get(idx).filter(|c| c.known) {
            lowest = Some(lowest.map_or(c.height, |z| z.min(c.height)));
        }
    }
    lowest
}

/// One leg's evidence for [`missed_ground`].
#[derive(Debug, Clone, Copy)]
pub struct FootEvidence {
    /// Time since the scheduled touchdown, s (negative or NaN: not in stance).
    pub stance_time_s: f64,
    /// Signed distance of the foot sole below (negative) or above the expected ground, m.
    pub sole_distance_m: f64,
    /// P_force of the foot (eq. 6).
    pub force_probability: f64,
}

/// Whether a stance foot has found no ground where the plane says it is (see the module doc).
pub fn missed_ground(e: &FootEvidence) -> bool {
    e.stance_time_s >= MISS_AFTER_S
        && e.sole_distance_m < -MISS_DEPTH_M
        && e.force_probability < 0.5
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::grid::MapConfig;

    #[test]
    fn marking_covers_the_strip_ahead_and_unmarking_clears_a_cell() {
        let map = TerrainMap::new(&MapConfig::default()).unwrap();
        let mut drops = DropLayer::new(&map);
        let n = drops.mark_ahead(&map, Vector2::new(1.0, 0.0), Vector2::new(1.0, 0.0), -0.1);
        assert!(n > 40, "{n}");
        assert!(drops.is_drop_at(&map, 1.02, 0.0));
        assert!(drops.is_drop_at(&map, 1.28, 0.18));
        assert!(!drops.is_drop_at(&map, 0.9, 0.0)); // behind the foot
        assert!(drops.is_drop_at(&map, 1.1, -0.3)); // the other foot of a front pair
        assert!(drops.is_drop_at(&map, 1.1, 0.55)); // and the edge beside it
                                                    // The cell under a foot past its centre is marked.
        let mut under = DropLayer::new(&map);
        under.mark_ahead(&map, Vector2::new(1.04, 0.0), Vector2::new(1.0, 0.0), -0.1);
        assert!(under.is_drop_at(&map, 1.01, 0.0));
        assert!(!drops.is_drop_at(&map, 1.1, 0.7)); // beside the strip
        drops.unmark_at(&map, &Vector3::new(1.02, 0.02, 0.0));
        assert!(!drops.is_drop_at(&map, 1.02, 0.02));
        let mut out = vec![false; map.shape().0 * map.shape().1];
        drops.export(&map, &mut out);
        assert_eq!(out.iter().filter(|&&v| v).count(), n - 1);
        drops.clear();
        assert!(!drops.is_drop_at(&map, 1.2, 0.0));
    }

    #[test]
    fn a_provisional_strip_is_a_drop_until_its_leg_withdraws_or_confirms_it() {
        let map = TerrainMap::new(&MapConfig::default()).unwrap();
        let mut drops = DropLayer::new(&map);
        let x = Vector2::new(1.0, 0.0);
        // Leg 0 probes at x = 1.0, leg 1 at x = 1.2 (overlapping strips).
        drops.mark_provisional(&map, Vector2::new(1.0, 0.0), x, -0.05, 0);
        drops.mark_provisional(&map, Vector2::new(1.2, 0.0), x, -0.05, 1);
        assert!(drops.is_pending(0) && drops.is_drop_at(&map, 1.1, 0.0));
        // Ground found under leg 0: its cells go, those leg 1 still holds stay.
        drops.withdraw(0);
        assert!(!drops.is_pending(0));
        assert!(!drops.is_drop_at(&map, 1.1, 0.0));
        assert!(drops.is_drop_at(&map, 1.25, 0.0));
        // Leg 1 over a drop: confirmed cells survive a later withdraw.
        drops.confirm(1);
        drops.withdraw(1);
        assert!(drops.is_drop_at(&map, 1.25, 0.0));
        // A confirmed cell stays confirmed under a provisional mark withdrawn later.
        drops.mark_provisional(&map, Vector2::new(1.2, 0.0), x, -0.05, 2);
        drops.withdraw(2);
        assert!(drops.is_drop_at(&map, 1.25, 0.0));
        let info = allocation_counter::measure(|| {
            drops.mark_provisional(&map, Vector2::new(0.5, 0.0), x, -0.05, 3);
            drops.withdraw(3);
            drops.mark_provisional(&map, Vector2::new(0.5, 0.0), x, -0.05, 3);
            drops.confirm(3);
        });
        assert_eq!(info.count_total, 0);
    }

    #[test]
    fn lower_ground_is_expected_from_known_cells_near_the_foot_only() {
        let mut map = TerrainMap::new(&MapConfig::default()).unwrap();
        assert_eq!(lowest_known_near(&map, 1.0, 0.0), None);
        // Plateau at 0.1 up to x = 1.0, lower ground known from 1.15 m on (mapped from below).
        for idx in map.index_rect(0.0, -0.5, 1.0, 0.5).unwrap().iter() {
            map.set(idx, 0.1, 1.0);
        }
        for idx in map.index_rect(1.15, -0.5, 1.6, 0.5).unwrap().iter() {
            map.set(idx, 0.0, 1.0);
        }
        // A foot just past the edge, over unknown cells, sees the lower ground.
        assert_eq!(lowest_known_near(&map, 1.05, 0.0), Some(0.0));
        // Farther back on the plateau it does not.
        assert_eq!(lowest_known_near(&map, 0.8, 0.0), Some(0.1));
    }

    #[test]
    fn a_miss_needs_time_depth_and_no_force() {
        let miss = FootEvidence {
            stance_time_s: 0.05,
            sole_distance_m: -0.06,
            force_probability: 0.01,
        };
        assert!(missed_ground(&miss));
        // A loaded foot on lower ground (a step down) is no miss.
        assert!(!missed_ground(&FootEvidence {
            force_probability: 0.9,
            ..miss
        }));
        assert!(!missed_ground(&FootEvidence {
            stance_time_s: 0.01,
            ..miss
        }));
        assert!(!missed_ground(&FootEvidence {
            sole_distance_m: -0.01,
            ..miss
        }));
        assert!(!missed_ground(&FootEvidence {
            stance_time_s: f64::NAN,
            ..miss
        }));
    }
}
