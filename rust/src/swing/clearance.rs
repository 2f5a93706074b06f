//! Swing clearance over the mapped terrain: the swing path is swept by the foot ball against the
//! map, and the apex is raised where the sweep would hit it (stairs, kerbs, a step a foot has
//! touched).
//!
//! Surface. The map's cells become a triangulated heightfield ([`MapSurface`]): one vertex per
//! known cell, at its centre and height; two triangles per square of four neighbouring cells,
//! only where all four are known (unknown ground is never an obstacle: the map only holds where
//! the feet have been). A riser is then a slope across one cell, which puts the nose up to half
//! a cell (2.5 cm at the default 0.05 m) behind where it is; the margin covers it. No buffer is
//! kept: triangles are read from the map on demand, so the surface always is the current map and
//! costs no memory.
//!
//! Why not parry's `HeightField`: in parry3d-f64 0.25 a `HeightField` owns its heights (a
//! `DMatrix` built in `HeightField::new`, which also allocates the cell-status matrix) and gives
//! no mutable access to them, so following the map would mean rebuilding it, an allocation per
//! update. The cast itself is parry's: [`parry3d_f64::query::cast_shapes`] of a
//! [`parry3d_f64::shape::Ball`] against each [`parry3d_f64::shape::Triangle`] under the path
//! (GJK on two support maps, fixed-size, allocation-free).
//!
//! Sweep. The foot is a ball of radius `foot_radius + margin`, moved along
//! [`PATH_SEGMENTS`] straight pieces of the swing between the phases where the nominal swing
//! is `margin` above its lift-off and above its touchdown (outside that window the foot is
//! leaving or reaching the ground, which is no collision). Every point of the swing rises with
//! the apex (z = z0 + (apex - z0) b before mid-swing, apex + (z1 - apex) b after), so the apexes
//! whose sweep touches the map form an interval starting at the nominal one: a touching nominal
//! swing gets the end of that interval, found by [`BISECTION_STEPS`] bisections between the
//! nominal apex and [`MAX_APEX_ABOVE_M`].
//!
//! Safe action. A cast that parry cannot compute (`Unsupported`, counted as a touch) or a sweep
//! that still touches at [`MAX_APEX_ABOVE_M`] gives the apex [`MAX_APEX_ABOVE_M`] above the
//! higher end of the swing: the highest swing this controller uses, reported as
//! [`ClearanceOutcome::Fallback`].

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d_f64::query::{cast_shapes, ShapeCastOptions};
use parry3d_f64::shape::{Ball, Triangle};

use crate::error::{check_finite, Error, Result};
use crate::terrain::{CellIndex, TerrainMap};

use super::SwingTrajectory;

/// Straight pieces of the swing path swept by the foot ball.
pub const PATH_SEGMENTS: usize = 8;
/// Bisection steps on the apex between the nominal and the highest one ((0.14 - 0.08) m / 2^5:
/// the raised apex is at most 2 mm above the lowest that clears).
pub const BISECTION_STEPS: usize = 5;
/// Highest apex above the higher end of the swing, m: the cap of a raise and the safe action.
/// 0.14 m: with 0.20 m one of five 0.10 m stair climbs fell (docs/stairs.md).
pub const MAX_APEX_ABOVE_M: f64 = 0.14;
/// The sweep starts and ends where the nominal swing is this much above the margin, so that
/// the ground at lift-off and touchdown is never touched by the sweep itself, m.
const WINDOW_SLACK_M: f64 = 0.002;

/// Swing clearance parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClearanceParams {
    /// Distance kept between the swing foot and the mapped terrain, m; 0 turns the terrain
    /// check off (the paper's swing). Default 0 (off); the stairs experiment uses 0.03 (the sole
    /// of a foot that grazes a mapped nose by less than this still clears it).
    pub margin_m: f64,
}

impl Default for ClearanceParams {
    fn default() -> Self {
        // Off by default: at 0.03 m the terrain experiment's platform plane error is 1.09 cm
        // (bound 1 cm; 0.70 cm off), though a mapped 0.1 m ledge is then turned on and walked
        // along astride more reliably (docs/step_capability.md); the stairs experiment turns it on.
        Self { margin_m: 0.0 }
    }
}

impl ClearanceParams {
    /// Checks the margin is finite and in [0, 0.1] m; errors name `swing.clearance`.
    pub fn validate(&self) -> Result<()> {
        check_finite("swing.clearance", self.margin_m)?;
        if !(0.0..=0.1).contains(&self.margin_m) {
            return Err(Error::OutOfRange {
                field: "swing.clearance",
                value: self.margin_m,
                min: 0.0,
                max: 0.1,
            });
        }
        Ok(())
    }
}

/// What the clearance check did to a swing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ClearanceOutcome {
    /// The nominal swing clears the map (or the check is off): the apex is unchanged.
    Clear,
    /// The apex was raised to clear the map.
    Raised,
    /// The documented safe action: apex [`MAX_APEX_ABOVE_M`] above the higher end.
    Fallback,
}

/// The map's known cells as a triangulated surface (see the module doc).
#[derive(Debug, Clone, Copy)]
pub struct MapSurface<'a> {
    map: &'a TerrainMap,
}

impl<'a> MapSurface<'a> {
    /// The surface of `map`.
    pub fn new(map: &'a TerrainMap) -> Self {
        Self { map }
    }

    /// The vertex of cell (ix, iy): its centre at its height, `None` if unknown.
    pub fn vertex(&self, ix: i64, iy: i64) -> Option<Point3<f64>> {
        let idx = CellIndex { ix, iy };
        let cell = self.map.get(idx).filter(|c| c.known)?;
        let (x, y) = self.map.centre_of(idx);
        Some(Point3::new(x, y, cell.height))
    }

    /// The two triangles between the centres of cells (ix, iy) and (ix + 1, iy + 1), split
    /// along that diagonal; `None` unless all four cells are known.
    pub fn triangles(&self, ix: i64, iy: i64) -> Option<[Triangle; 2]> {
        let corner = |i: i64, j: i64| self.vertex(i, j);
        let a = corner(ix, iy)?;
        let b = corner(ix + 1, iy)?;
        let c = corner(ix + 1, iy + 1)?;
        let d = corner(ix, iy + 1)?;
        Some([Triangle::new(a, b, c), Triangle::new(a, c, d)])
    }
}

/// The result of [`clear_swing`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// Apex above the higher end of the swing to use, m.
    pub apex_height: f64,
    /// What was done.
    pub outcome: ClearanceOutcome,
    /// Ball-triangle casts computed (the cost of the check).
    pub casts: u32,
}

/// The smoothstep weight of the apex in the swing height at `phase` (dz / d apex_z): the
/// trajectory's z is `z0 + (apex - z0) b(2 s)` before mid-swing and
/// `apex + (z1 - apex) b(2 s - 1)` after (the window's bounds solve for it).
fn apex_weight(phase: f64) -> f64 {
    let b = |s: f64| s * s * (3.0 - 2.0 * s);
    if phase < 0.5 {
        b(2.0 * phase)
    } else {
        1.0 - b(2.0 * phase - 1.0)
    }
}

/// Phase window [s0, s1] in which the nominal swing is at least `margin` above both its ends,
/// an end counting at `lift` (start, target) above the trajectory's (bisection on the monotone
/// halves of the apex weight).
fn sweep_window(traj: &SwingTrajectory, margin: f64, lift: (f64, f64)) -> Option<(f64, f64)> {
    let apex = traj.apex_z();
    let rise = apex - traj.start().z;
    let fall = apex - traj.target().z;
    let need = (
        margin + WINDOW_SLACK_M + lift.0,
        margin + WINDOW_SLACK_M + lift.1,
    );
    if rise <= need.0 || fall <= need.1 {
        return None;
    }
    let solve = |frac: f64, rising: bool| {
        let (mut lo, mut hi) = if rising { (0.0, 0.5) } else { (0.5, 1.0) };
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            let below = apex_weight(mid) < frac;
            if below == rising {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    Some((solve(need.0 / rise, true), solve(need.1 / fall, false)))
}

/// How far the mapped ground under `end` (the known cell there) lies above the bottom of a foot
/// ball of `foot_radius` centred at `end`, m, at most `foot_radius` (the deepest sink the
/// estimator models; a cell holding the step above a foot next to a riser must not shorten the
/// window by a rise), 0 where the cell is unknown or below. A loaded
/// soft sole sinks: the map holds the ground ~2 cm above the sunk foot's sole (the estimator
/// raises the feet by their sink when it maps them), so a window measured from the foot's own
/// height at lift-off started with the ball 2 cm into the mapped ground it stood on, and every
/// swing of the soft-foot model was raised (measured: 56 raises in 10 s on flat ground, height
/// error 2.36 against 1.38 cm).
fn ground_lift(map: &TerrainMap, end: &Vector3<f64>, foot_radius: f64) -> f64 {
    map.cell_at(end.x, end.y)
        .filter(|c| c.known)
        .map_or(0.0, |c| {
            (c.height - (end.z - foot_radius)).clamp(0.0, foot_radius)
        })
}

/// Whether `ball`, swept along the swing between the `window` phases, touches `surface`.
fn sweep(
    surface: &MapSurface<'_>,
    traj: &SwingTrajectory,
    ball: &Ball,
    window: (f64, f64),
    casts: &mut u32,
) -> Result<bool> {
    let r = surface.map.resolution();
    let rho = ball.radius;
    let (s0, s1) = window;
    let point = |s: f64| traj.sample(s, 1.0).map(|(p, _, _)| p);
    let mut a = point(s0)?;
    for k in 1..=PATH_SEGMENTS {
        let b = point(s0 + (s1 - s0) * k as f64 / PATH_SEGMENTS as f64)?;
        let lo = a.inf(&b) - Vector3::repeat(rho);
        let hi = a.sup(&b) + Vector3::repeat(rho);
        // Squares of cell centres overlapping the swept box.
        let square = |v: f64| (v / r - 0.5).floor() as i64;
        let pos = Isometry3::translation(a.x, a.y, a.z);
        let vel = b - a;
        for iy in square(lo.y)..=square(hi.y) {
            for ix in square(lo.x)..=square(hi.x) {
                let Some(tris) = surface.triangles(ix, iy) else {
                    continue;
                };
                for tri in &tris {
                    // Below the swept box: cannot be touched.
                    if tri.a.z.max(tri.b.z).max(tri.c.z) < lo.z {
                        continue;
                    }
                    *casts += 1;
                    let hit = cast_shapes(
                        &pos,
                        &vel,
                        ball,
                        &Isometry3::identity(),
                        &Vector3::zeros(),
                        tri,
                        // No contact geometry on a penetration at the start of a piece: it
                        // would run EPA, which allocates; only the touch matters here.
                        ShapeCastOptions {
                            max_time_of_impact: 1.0,
                            target_distance: 0.0,
                            stop_at_penetration: true,
                            compute_impact_geometry_on_penetration: false,
                        },
                    )
                    .map_err(|_| Error::InvalidConfig {
                        field: "swing.clearance",
                        reason: "parry cannot cast a ball against a triangle",
                    })?;
                    if hit.is_some() {
                        return Ok(true);
                    }
                }
            }
        }
        a = b;
    }
    Ok(false)
}

/// The apex height (above the higher end of the swing) that keeps `traj`, swung with
/// `nominal_apex`, `params.margin_m` clear of the terrain in `map`, for a foot ball of
/// `foot_radius` (see the module doc for the sweep and the safe action). `traj`'s own apex is
/// ignored. Allocation-free; at most [`BISECTION_STEPS`] + 2 sweeps.
pub fn clear_swing(
    map: &TerrainMap,
    traj: &SwingTrajectory,
    nominal_apex: f64,
    foot_radius: f64,
    params: &ClearanceParams,
) -> Clearance {
    let mut out = Clearance {
        apex_height: nominal_apex,
        outcome: ClearanceOutcome::Clear,
        casts: 0,
    };
    if params.margin_m <= 0.0 {
        return out;
    }
    let highest = MAX_APEX_ABOVE_M.max(nominal_apex);
    let Ok(nominal) = SwingTrajectory::new(traj.start(), traj.target(), nominal_apex) else {
        out.apex_height = highest;
        out.outcome = ClearanceOutcome::Fallback;
        return out;
    };
    let lift = (
        ground_lift(map, &traj.start(), foot_radius),
        ground_lift(map, &traj.target(), foot_radius),
    );
    let Some(window) = sweep_window(&nominal, params.margin_m, lift) else {
        // An apex below the margin: nothing to sweep between the ends.
        return out;
    };
    let surface = MapSurface::new(map);
    let ball = Ball::new(foot_radius + params.margin_m);
    // Whether the swing with `apex` touches the map; a cast parry cannot do counts as a touch.
    let hits = |apex: f64, casts: &mut u32| match SwingTrajectory::new(
        traj.start(),
        traj.target(),
        apex,
    ) {
        Ok(t) => !matches!(sweep(&surface, &t, &ball, window, casts), Ok(false)),
        Err(_) => true,
    };
    if !hits(nominal_apex, &mut out.casts) {
        return out;
    }
    // Every point of the swing rises with the apex, so the touching apexes form an interval
    // from the nominal one: bisect for its end.
    if hits(highest, &mut out.casts) {
        out.apex_height = highest;
        out.outcome = ClearanceOutcome::Fallback;
        return out;
    }
    let (mut lo, mut hi) = (nominal_apex, highest);
    for _ in 0..BISECTION_STEPS {
        let mid = 0.5 * (lo + hi);
        if hits(mid, &mut out.casts) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    out.apex_height = hi;
    out.outcome = ClearanceOutcome::Raised;
    out
}

/// The touchdown target raised onto the mapped ground: a target whose foot ball would sit
/// below the known cell under it (the plane's estimate below a tread the map holds) is moved
/// up to `cell height + foot_radius`; unknown ground leaves it as it is.
pub fn target_on_map(map: &TerrainMap, target: Vector3<f64>, foot_radius: f64) -> Vector3<f64> {
    match map.height_at(target.x, target.y) {
        Some(h) if h + foot_radius > target.z => Vector3::new(target.x, target.y, h + foot_radius),
        _ => target,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The margin the stairs experiment uses (the key's default, 0, turns the check off).
    const ON: ClearanceParams = ClearanceParams { margin_m: 0.03 };
    use crate::swing::DEFAULT_APEX_HEIGHT_M;
    use crate::terrain::MapConfig;

    const R: f64 = 0.02;

    fn map() -> TerrainMap {
        TerrainMap::new(&MapConfig::default()).unwrap()
    }

    /// Known ground: z = 0 for x < `edge`, `rise` beyond, over x, y in [-1, 1].
    fn step_map(edge: f64, rise: f64) -> TerrainMap {
        let mut m = map();
        let r = m.resolution();
        let n = (1.0 / r) as i64;
        for iy in -n..n {
            for ix in -n..n {
                let x = (ix as f64 + 0.5) * r;
                let z = if x < edge { 0.0 } else { rise };
                m.set(CellIndex { ix, iy }, z, 1.0);
            }
        }
        m
    }

    fn swing(from_x: f64, to_x: f64, to_z: f64) -> SwingTrajectory {
        SwingTrajectory::new(
            Vector3::new(from_x, 0.1, R),
            Vector3::new(to_x, 0.1, to_z + R),
            DEFAULT_APEX_HEIGHT_M,
        )
        .unwrap()
    }

    /// Smallest distance between the foot ball and the step (floor z = 0 for x < `edge`, a
    /// block of height `rise` beyond) over the phases [s0, s1].
    fn min_gap(tr: &SwingTrajectory, edge: f64, rise: f64, s0: f64, s1: f64) -> f64 {
        (0..=400)
            .map(|k| {
                let s = s0 + (s1 - s0) * k as f64 / 400.0;
                let p = tr.sample(s, 1.0).unwrap().0;
                let to_block = (edge - p.x).max(0.0).hypot((p.z - rise).max(0.0));
                to_block.min(p.z) - R
            })
            .fold(f64::MAX, f64::min)
    }

    #[test]
    fn flat_ground_leaves_the_nominal_swing_unchanged() {
        let m = step_map(10.0, 0.0);
        let tr = swing(0.0, 0.25, 0.0);
        let c = clear_swing(&m, &tr, DEFAULT_APEX_HEIGHT_M, R, &ON);
        assert_eq!(c.outcome, ClearanceOutcome::Clear);
        assert_eq!(c.apex_height, DEFAULT_APEX_HEIGHT_M);
    }

    #[test]
    fn the_window_of_a_sunk_sole_is_measured_from_the_mapped_ground_it_stands_on() {
        // A loaded soft sole 2 cm below the mapped ground: the window opens and closes 2 cm
        // further from its ends (measured in closed loop on the soft-foot model: 66 raises in
        // 10 s on flat ground before, 18 after); unknown ground lifts nothing, and a cell
        // holding the step above a foot next to a riser at most the radius.
        let flat = step_map(10.0, 0.0);
        let sunk = Vector3::new(0.0, 0.1, R - 0.02);
        assert!((ground_lift(&flat, &sunk, R) - 0.02).abs() < 1e-12);
        assert_eq!(ground_lift(&map(), &sunk, R), 0.0);
        let step = step_map(-0.02, 0.10);
        assert_eq!(ground_lift(&step, &Vector3::new(0.0, 0.1, R), R), R);
        let tr = swing(0.0, 0.25, 0.0);
        let (s0, s1) = sweep_window(&tr, 0.03, (0.0, 0.0)).unwrap();
        let (t0, t1) = sweep_window(&tr, 0.03, (0.02, 0.02)).unwrap();
        assert!(t0 > s0 + 0.01 && t1 < s1 - 0.01, "{s0} {s1} {t0} {t1}");
        let rise = |s: f64| tr.sample(s, 1.0).unwrap().0.z - tr.start().z;
        assert!((rise(t0) - (0.03 + WINDOW_SLACK_M + 0.02)).abs() < 1e-6);
    }

    #[test]
    fn a_swing_over_a_tenth_of_a_metre_step_is_raised_above_it() {
        // Lift-off 0.05 m before a 0.10 m riser, touchdown on the tread: with the nominal 0.08 m
        // apex over the touchdown the toe grazes the nose.
        let edge = 0.1;
        let m = step_map(edge, 0.10);
        let tr = swing(0.05, 0.30, 0.10);
        let (s0, s1) = sweep_window(&tr, 0.03, (0.0, 0.0)).unwrap();
        let nominal_gap = min_gap(&tr, edge, 0.10, s0, s1);
        assert!(nominal_gap < 0.0, "nominal gap {nominal_gap}");
        let c = clear_swing(&m, &tr, DEFAULT_APEX_HEIGHT_M, R, &ON);
        // So close to the riser the needed apex may exceed the highest one: either way raised.
        assert_ne!(c.outcome, ClearanceOutcome::Clear);
        assert!(c.apex_height > DEFAULT_APEX_HEIGHT_M && c.apex_height <= MAX_APEX_ABOVE_M);
        let raised = SwingTrajectory::new(tr.start(), tr.target(), c.apex_height).unwrap();
        let gap = min_gap(&raised, edge, 0.10, s0, s1);
        assert!(
            gap > nominal_gap + 0.005 && gap >= 0.0,
            "apex {}: gap {gap} over the step (nominal {nominal_gap})",
            c.apex_height
        );
    }

    #[test]
    fn a_step_mid_swing_raises_the_apex_and_unknown_ground_does_not() {
        // Lift-off 0.065 m before a 0.10 m step the map holds, touchdown on its tread.
        let m = step_map(0.1, 0.10);
        let tr = swing(0.035, 0.30, 0.10);
        let c = clear_swing(&m, &tr, DEFAULT_APEX_HEIGHT_M, R, &ON);
        assert_eq!(c.outcome, ClearanceOutcome::Raised);
        assert!(c.apex_height > DEFAULT_APEX_HEIGHT_M && c.apex_height < MAX_APEX_ABOVE_M);
        // The same step never mapped: nothing to clear.
        let mut blind = map();
        for ix in -20..4 {
            for iy in -20..20 {
                blind.set(CellIndex { ix, iy }, 0.0, 1.0);
            }
        }
        let c = clear_swing(&blind, &tr, DEFAULT_APEX_HEIGHT_M, R, &ON);
        assert_eq!(c.outcome, ClearanceOutcome::Clear);
    }

    #[test]
    fn an_unclearable_wall_degrades_to_the_highest_apex() {
        // A 0.5 m wall between lift-off and touchdown needs more than the highest apex.
        let mut m = step_map(10.0, 0.0);
        for iy in -20..20 {
            for ix in 2..4 {
                m.set(CellIndex { ix, iy }, 0.5, 1.0);
            }
        }
        let tr = swing(0.0, 0.3, 0.0);
        let c = clear_swing(&m, &tr, DEFAULT_APEX_HEIGHT_M, R, &ON);
        assert_eq!(c.outcome, ClearanceOutcome::Fallback);
        assert_eq!(c.apex_height, MAX_APEX_ABOVE_M);
    }

    #[test]
    fn a_zero_margin_turns_the_check_off_and_bad_margins_are_rejected() {
        let m = step_map(0.1, 0.10);
        let tr = swing(0.05, 0.30, 0.10);
        let off = ClearanceParams { margin_m: 0.0 };
        let c = clear_swing(&m, &tr, DEFAULT_APEX_HEIGHT_M, R, &off);
        assert_eq!((c.outcome, c.casts), (ClearanceOutcome::Clear, 0));
        for bad in [-0.01, 0.2, f64::NAN] {
            let e = ClearanceParams { margin_m: bad }.validate().unwrap_err();
            assert!(e.to_string().contains("swing.clearance"), "{e}");
        }
    }

    #[test]
    fn the_target_is_lifted_onto_a_known_tread_only() {
        let m = step_map(0.1, 0.10);
        let low = Vector3::new(0.3, 0.1, R);
        assert!((target_on_map(&m, low, R).z - (0.10 + R)).abs() < 1e-12);
        let above = Vector3::new(0.3, 0.1, 0.2);
        assert_eq!(target_on_map(&m, above, R), above);
        let outside = Vector3::new(3.0, 0.1, R);
        assert_eq!(target_on_map(&m, outside, R), outside);
    }

    #[test]
    fn the_clearance_check_does_not_allocate() {
        let m = step_map(0.1, 0.10);
        let tr = swing(0.05, 0.30, 0.10);
        let p = ON;
        let info = allocation_counter::measure(|| {
            for _ in 0..20 {
                std::hint::black_box(clear_swing(&m, &tr, DEFAULT_APEX_HEIGHT_M, R, &p));
            }
        });
        assert_eq!(info.count_total, 0);
    }
}
