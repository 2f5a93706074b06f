//! Hazard search along the commanded direction (paper Sec. IV-A; how it is read:
//! docs/paper_reading.md, "Global safety: hazard search and projection").
//!
//! P is the robot's ground point: its base xy and the support plane's height there (not the CoM
//! height, which would bias the threshold by the body height). S is the known map cell centre,
//! inside a corridor of half-width `half_width` around the ray from P along the unit command
//! direction d, with the smallest horizontal distance l = |S_xy - P_xy| such that
//! `l_min <= l <= l_max` and `|P_z - S_z| > h_thr`. Unknown cells and cells outside the window
//! never qualify; no qualifying cell means no hazard (the map only knows where the feet have been).
//! The corridor is scanned cell by cell (map resolution) over its bounding box, so the search is
//! exact on the grid and allocation-free.
//!
//! Default half-width 0.15 m: about half the Go1's foot track width (feet at y = +-0.13 m), i.e.
//! the strip the legs sweep when walking along d; wider would stop the robot for drops beside its
//! path, narrower could miss an edge that only one foot track would cross.
//!
//! The `measured` preset replaces `|P_z - S_z| > h_thr` by a step-local measure
//! ([`HazardMeasure::StepLocal`]): S qualifies when, against a known cell N up to
//! [`STEP_WINDOW_M`] before it on the ray back towards P, the height difference is more than a
//! walkable slope of [`WALKABLE_SLOPE_DEG`] explains by more than the threshold of its
//! direction: `|S_z - N_z| - tan(WALKABLE_SLOPE_DEG) |S_xy - N_xy| > h`, h = [`MEASURED_H_THR_M`]
//! for a step up, [`measured_step_down_thr`] at the commanded speed for a step down (the
//! measured capability, docs/step_capability.md). A ramp of up to 20 deg or stairs of 0.10 m
//! rise never do, whatever the robot's own plane; a ledge does, where it is, whether the robot
//! stands above it, below it or on a slope leading to it. With no known cell in the window (a
//! ledge mapped from below: the top near its edge is unknown until the feet reach it) S is
//! measured against the support plane at S. The edge lies somewhere in the unknown run before
//! S, so the boundary is set back from that run's near end (at least
//! [`HazardPolicy::min_setback`] before it).
//!
//! S' moves S towards the robot onto the support plane by the traversable-slope line of angle
//! theta_thr (side view, drop below the plane; a step up is the mirror image):
//!
//! ```text
//!   P ____________ S' ______  support plane (height z_p(x))
//!                    \  theta_thr
//!                      \       |  dz = |S_z - z_p(S_xy)|
//!                        \     |
//!                          \___S
//!                    |<-s->|      s = dz / tan(theta_thr)
//! ```
//!
//! S'_xy = S_xy - s u with u the horizontal unit vector from P to S, S'_z = z_p(S'_xy). The safe
//! set of the global CBF is then d_xy . (S'_xy - P_xy) >= gamma.

use nalgebra::{Vector2, Vector3};

use super::drops::{DropLayer, DROP_SETBACK_M};
use super::grid::TerrainMap;
use crate::error::{check_finite, Error, Result};
use crate::plane::Plane;

/// Parameters of the hazard search (paper Table I).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HazardConfig {
    /// Height difference that makes a cell hazardous, m.
    pub h_thr: f64,
    /// Nearest horizontal distance searched, m.
    pub l_min: f64,
    /// Farthest horizontal distance searched, m.
    pub l_max: f64,
    /// Steepest traversable slope, rad.
    pub theta_thr: f64,
    /// Corridor half-width around the command ray, m.
    pub half_width: f64,
}

/// Step-up threshold of the `measured` safety preset, m, from this controller's measured step
/// capability (docs/step_capability.md): above the largest step (0.10 m) it climbed at every
/// trot speed from 0.3 to 1.0 m/s, below the lowest it failed at (0.15 m, at every speed).
/// Table I's 0.5 m (the `paper` preset, [`HazardConfig::default`]) is far above it.
pub const MEASURED_H_THR_M: f64 = 0.12;

/// Measured step-down capability per trot speed (docs/step_capability.md, seeds 0-2 per cell):
/// (speed m/s, largest ledge walked down in every seed m, smallest ledge failed in some seed m).
pub const STEP_DOWN_CAPABILITY: [(f64, f64, f64); 4] = [
    (0.3, 0.125, 0.15),
    (0.4, 0.125, 0.15),
    (0.6, 0.125, 0.15),
    (1.0, 0.10, 0.125),
];

/// Step-down threshold of the `measured` preset at the commanded speed `speed` (m/s), m: midway
/// between the largest ledge walked down and the smallest one failed at that speed
/// ([`STEP_DOWN_CAPABILITY`], linear between its speeds, held beyond them): 0.1375 m up to
/// 0.6 m/s, 0.1125 m at 1.0 m/s. Table I's 0.5 m is far above what a trotting Go1 can step
/// down.
pub fn measured_step_down_thr(speed: f64) -> f64 {
    let mid = |(_, ok, fail): (f64, f64, f64)| 0.5 * (ok + fail);
    let table = &STEP_DOWN_CAPABILITY;
    if speed.is_nan() || speed <= table[0].0 {
        return mid(table[0]);
    }
    for w in table.windows(2) {
        let (a, b) = (w[0], w[1]);
        if speed <= b.0 {
            let t = (speed - a.0) / (b.0 - a.0);
            return mid(a) + t * (mid(b) - mid(a));
        }
    }
    mid(table[table.len() - 1])
}

/// Horizontal window of the step-local measure, m: one cell short of a stair run (0.30 m), so
/// that it spans at most one riser of a stair, and wide enough to bridge a strip of unknown
/// cells along an edge the feet did not reach.
pub const STEP_WINDOW_M: f64 = 0.25;

/// Steepest slope the step-local measure attributes to walkable ground, deg (the ramps the
/// controller climbs and descends, 10-20 deg).
pub const WALKABLE_SLOPE_DEG: f64 = 20.0;

impl HazardConfig {
    /// The `measured` preset: Table I with `h_thr` = [`MEASURED_H_THR_M`].
    pub fn measured() -> Self {
        Self {
            h_thr: MEASURED_H_THR_M,
            ..Self::default()
        }
    }
}

/// How a map cell's height difference is measured against `h_thr`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HazardMeasure {
    /// Paper Sec. IV-A: `|P_z - S_z|` against the robot's support plane.
    SupportPlane,
    /// The height jump across a short horizontal distance at S (see the module doc).
    StepLocal,
}

/// The hazard search in force (`ControllerConfig::hazard_in_force`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HazardPolicy {
    /// Table I's parameters (h_thr possibly replaced by a preset's; with the step-local
    /// measure it is the threshold of a step up).
    pub search: HazardConfig,
    /// Threshold of a step down (S below its reference), m; the paper's h_thr in both ways.
    pub h_down: f64,
    /// Smallest distance from a mapped hazard S back to S', m (0 = the paper's theta_thr line).
    pub min_setback: f64,
    /// What height difference qualifies a cell.
    pub measure: HazardMeasure,
}

impl HazardPolicy {
    /// The paper's search (Table I as `cfg`, support-plane measure, theta_thr setback).
    pub fn paper(cfg: HazardConfig) -> Self {
        Self {
            search: cfg,
            h_down: cfg.h_thr,
            min_setback: 0.0,
            measure: HazardMeasure::SupportPlane,
        }
    }

    /// The `measured` preset's search for a commanded speed `speed` (m/s): `cfg` with
    /// [`MEASURED_H_THR_M`] up and [`measured_step_down_thr`] down on the step-local measure,
    /// S' at least [`DROP_SETBACK_M`] before S.
    pub fn measured(cfg: HazardConfig, speed: f64) -> Self {
        Self {
            search: HazardConfig {
                h_thr: MEASURED_H_THR_M,
                ..cfg
            },
            h_down: measured_step_down_thr(speed),
            min_setback: DROP_SETBACK_M,
            measure: HazardMeasure::StepLocal,
        }
    }
}

impl Default for HazardConfig {
    fn default() -> Self {
        Self {
            h_thr: 0.5,
            l_min: 0.5,
            l_max: 1.2,
            theta_thr: 60f64.to_radians(),
            half_width: 0.15,
        }
    }
}

impl HazardConfig {
    /// Checks the values; errors name the field.
    pub fn validate(&self) -> Result<()> {
        for (field, v, min, max) in [
            ("hazard.h_thr", self.h_thr, 0.0, 100.0),
            ("hazard.l_min", self.l_min, 0.0, 100.0),
            ("hazard.l_max", self.l_max, 0.0, 100.0),
            (
                "hazard.theta_thr",
                self.theta_thr,
                1e-3,
                std::f64::consts::FRAC_PI_2 - 1e-3,
            ),
            ("hazard.half_width", self.half_width, 0.0, 10.0),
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
        if self.l_max < self.l_min {
            return Err(Error::InvalidConfig {
                field: "hazard.l_max",
                reason: "must be >= hazard.l_min",
            });
        }
        Ok(())
    }
}

/// A hazard found ahead of the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hazard {
    /// The hazardous map point (cell centre, cell height), world, m.
    pub s: Vector3<f64>,
    /// S projected onto the support plane along the theta_thr slope line, world, m.
    pub s_prime: Vector3<f64>,
    /// Horizontal distance from P to S, m.
    pub distance: f64,
}

/// Searches `map` for the hazard ahead of the robot at `base_xy` along `direction` (any non-zero
/// xy vector; normalised here), with the support plane `plane`, over distances
/// [`HazardConfig::l_min`], [`HazardConfig::l_max`]. Allocation-free.
pub fn find_hazard(
    map: &TerrainMap,
    base_xy: Vector2<f64>,
    direction: Vector2<f64>,
    plane: &Plane,
    cfg: &HazardConfig,
) -> Result<Option<Hazard>> {
    find_hazard_within(map, base_xy, direction, plane, cfg, cfg.l_min)
}

/// [`find_hazard`] with the nearest searched distance `l_near` (m, 0..=l_max) in place of
/// `l_min`. A robot the global CBF has stopped stands d . (S' - P) = gamma from S', i.e.
/// gamma + dz / tan(theta_thr) from S: for a drop dz below (l_min - gamma) tan(theta_thr)
/// (0.61 m with Table I) that is nearer than l_min, so a search from l_min would lose the hazard
/// it stopped for and let the robot walk on. The controller therefore searches from 0 while it
/// holds a hazard (a hysteresis); cells at the robot's own height never qualify.
pub fn find_hazard_within(
    map: &TerrainMap,
    base_xy: Vector2<f64>,
    direction: Vector2<f64>,
    plane: &Plane,
    cfg: &HazardConfig,
    l_near: f64,
) -> Result<Option<Hazard>> {
    let policy = HazardPolicy::paper(*cfg);
    find_hazard_with_drops(map, None, base_xy, direction, plane, &policy, l_near)
}

/// [`find_hazard_within`] that also treats the cells of `drops` (missing ground found by a
/// foot, [`super::drops`]) as hazards at any distance in the corridor (up to `l_max`): S is the
/// drop cell at the recorded sole height and S' lies [`DROP_SETBACK_M`] before it towards the
/// robot (the depth of an unseen drop is unknown, so the theta_thr setback does not apply).
/// Mapped cells qualify by `policy.measure`; the setback of a mapped hazard is at least
/// `policy.min_setback`.
pub fn find_hazard_with_drops(
    map: &TerrainMap,
    drops: Option<&DropLayer>,
    base_xy: Vector2<f64>,
    direction: Vector2<f64>,
    plane: &Plane,
    policy: &HazardPolicy,
    l_near: f64,
) -> Result<Option<Hazard>> {
    let cfg = &policy.search;
    let min_setback = policy.min_setback;
    check_finite("hazard.l_near", l_near)?;
    check_finite("hazard.h_down", policy.h_down)?;
    check_finite("hazard.min_setback", min_setback)?;
    if !(0.0..=cfg.l_max).contains(&l_near) {
        return Err(Error::OutOfRange {
            field: "hazard.l_near",
            value: l_near,
            min: 0.0,
            max: cfg.l_max,
        });
    }
    check_finite("hazard.base_xy.x", base_xy.x)?;
    check_finite("hazard.base_xy.y", base_xy.y)?;
    check_finite("hazard.direction.x", direction.x)?;
    check_finite("hazard.direction.y", direction.y)?;
    let norm = direction.norm();
    if norm < 1e-9 {
        return Err(Error::OutOfRange {
            field: "hazard.direction",
            value: norm,
            min: 1e-9,
            max: f64::INFINITY,
        });
    }
    let d = direction / norm;
    let pz = plane.height_at(base_xy.x, base_xy.y);
    // Bounding box of the corridor segment [l_min, l_max] x [-w, w] (plus the far end's rounding).
    let lateral = Vector2::new(-d.y, d.x);
    let mut lo = Vector2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = -lo;
    for a in [0.0, cfg.l_max] {
        for w in [-cfg.half_width, cfg.half_width] {
            let c = base_xy + d * a + lateral * w;
            lo = lo.inf(&c);
            hi = hi.sup(&c);
        }
    }
    let Some(rect) = map.index_rect(lo.x, lo.y, hi.x, hi.y) else {
        return Ok(None);
    };
    // (distance, S, is a drop cell, unknown run before S)
    let mut best: Option<(f64, Vector3<f64>, bool, f64)> = None;
    for idx in rect.iter() {
        let drop = drops.and_then(|dl| dl.get(map, idx));
        let Some(height) = drop.or_else(|| map.get(idx).filter(|c| c.known).map(|c| c.height))
        else {
            continue;
        };
        let (cx, cy) = map.centre_of(idx);
        let rel = Vector2::new(cx, cy) - base_xy;
        let along = rel.dot(&d);
        if along < 0.0 || rel.dot(&lateral).abs() > cfg.half_width {
            continue;
        }
        let l = rel.norm();
        if best.is_some_and(|(bl, ..)| l >= bl) {
            continue;
        }
        // (qualifies, unknown run before S)
        let (qualifies, gap) = match drop {
            Some(_) => (l <= cfg.l_max, 0.0),
            None if l < l_near || l > cfg.l_max => (false, 0.0),
            None => match policy.measure {
                HazardMeasure::SupportPlane => {
                    (excess(height - pz, cfg.h_thr, policy.h_down) > 0.0, 0.0)
                }
                // Without a known cell in the window (a ledge mapped from below: the top near
                // its edge is unknown until the feet get there) the jump is taken against the
                // support plane at S, and the edge may lie anywhere in the window.
                HazardMeasure::StepLocal => {
                    let back = -rel / l.max(1e-9);
                    match step_jump(map, cx, cy, height, back, cfg.h_thr, policy.h_down) {
                        Some(j) => (j.excess > 0.0, j.gap),
                        None => (
                            excess(height - plane.height_at(cx, cy), cfg.h_thr, policy.h_down)
                                > 0.0,
                            STEP_WINDOW_M,
                        ),
                    }
                }
            },
        };
        if qualifies {
            best = Some((l, Vector3::new(cx, cy, height), drop.is_some(), gap));
        }
    }
    Ok(best.map(|(l, s, drop, gap)| {
        // A drop cell may lie beside the robot's own feet: its boundary is set back along the
        // command direction, not along the (then ill-defined) ray from P.
        let (u, setback) = if drop {
            (d, DROP_SETBACK_M)
        } else {
            // The edge lies somewhere in the unknown run before S (a ledge mapped from below is
            // known from where the feet trod, 0.15-0.45 m past its edge): the setback is
            // counted from the run's near end.
            let dz = (s.z - plane.height_at(s.x, s.y)).abs();
            (
                (s.xy() - base_xy) / l,
                (dz / cfg.theta_thr.tan()).max(min_setback + gap),
            )
        };
        let sp = s.xy() - u * setback;
        Hazard {
            s,
            s_prime: Vector3::new(sp.x, sp.y, plane.height_at(sp.x, sp.y)),
            distance: l,
        }
    }))
}

/// How far a height difference `dz` = S_z - reference (m) exceeds its threshold: `up` for a
/// step up (dz >= 0), `down` for a step down, m.
fn excess(dz: f64, up: f64, down: f64) -> f64 {
    dz.abs() - if dz >= 0.0 { up } else { down }
}

/// A step-local jump at S ([`step_jump`]).
#[derive(Debug, Clone, Copy)]
struct StepJump {
    /// The largest jump over the window less its threshold, m (> 0: a hazard).
    excess: f64,
    /// Horizontal distance from S back to the nearest known cell before it, less a cell: the
    /// unknown run in which the edge may lie, m.
    gap: f64,
}

/// The step-local jump at the cell centre (x, y) of height `z`, against its threshold: the
/// largest `|z - N_z| - tan(WALKABLE_SLOPE_DEG) dist - thr` (thr = `up` where S is above N,
/// `down` where below) over the known cells N at one to [`STEP_WINDOW_M`] / resolution cells
/// from it along the unit vector `back` (towards the robot), m; `None` with no such cell.
fn step_jump(
    map: &TerrainMap,
    x: f64,
    y: f64,
    z: f64,
    back: Vector2<f64>,
    up: f64,
    down: f64,
) -> Option<StepJump> {
    let res = map.resolution();
    let slope = WALKABLE_SLOPE_DEG.to_radians().tan();
    let steps = (STEP_WINDOW_M / res).round().max(1.0) as usize;
    let mut worst: Option<StepJump> = None;
    let mut last = None;
    // Unknown cells passed so far: a slope is credited over known ground only (within the
    // window a 20 deg ramp rises 0.09 m, under both thresholds, however much of it is
    // unknown), so an unknown strip along an edge does not hide the edge's height.
    let mut unknown = 0.0;
    for k in 1..=steps {
        let dist = k as f64 * res;
        let (nx, ny) = (x + back.x * dist, y + back.y * dist);
        let Some(idx) = map.index_of(nx, ny) else {
            break;
        };
        // A diagonal ray visits some cells twice.
        if last == Some(idx) {
            continue;
        }
        last = Some(idx);
        let Some(c) = map.get(idx).filter(|c| c.known) else {
            unknown += res;
            continue;
        };
        let (cx, cy) = map.centre_of(idx);
        let run = (cx - x).hypot(cy - y);
        let jump = excess(z - c.height, up, down) - slope * (run - unknown).max(0.0);
        worst = Some(match worst {
            None => StepJump {
                excess: jump,
                gap: (run - res).max(0.0),
            },
            Some(w) => StepJump {
                excess: w.excess.max(jump),
                ..w
            },
        });
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::grid::MapConfig;

    /// Flat known ground at 0 for x < edge, a drop to `depth` beyond, along y in [-w, w].
    fn cliff_map(res: f64, edge: f64, depth: f64, w: f64) -> TerrainMap {
        let mut m = TerrainMap::new(&MapConfig {
            resolution: res,
            ..MapConfig::default()
        })
        .unwrap();
        for idx in m.index_rect(-2.0, -w, 2.5, w).unwrap().iter() {
            let (x, _) = m.centre_of(idx);
            m.set(idx, if x < edge { 0.0 } else { -depth }, 1.0);
        }
        m
    }

    fn search(m: &TerrainMap, base: (f64, f64), dir: (f64, f64)) -> Option<Hazard> {
        find_hazard(
            m,
            Vector2::new(base.0, base.1),
            Vector2::new(dir.0, dir.1),
            &Plane::flat(0.0),
            &HazardConfig::default(),
        )
        .unwrap()
    }

    #[test]
    fn finds_a_cliff_at_the_right_distance_and_projects_s_prime() {
        let m = cliff_map(0.05, 0.8, 0.7, 1.0);
        let h = search(&m, (0.0, 0.0), (1.0, 0.0)).unwrap();
        // First cell beyond the edge, on the ray (cell centres at y = +-0.025).
        assert!((h.s.x - 0.825).abs() < 1e-9 && (h.s.y.abs() - 0.025).abs() < 1e-9);
        assert!((h.distance - (0.825f64.powi(2) + 0.025f64.powi(2)).sqrt()).abs() < 1e-9);
        assert!((h.s.z + 0.7).abs() < 1e-12);
        let setback = 0.7 / 60f64.to_radians().tan();
        assert!((h.s.xy().norm() - h.s_prime.xy().norm() - setback).abs() < 1e-9);
        assert_eq!(h.s_prime.z, 0.0);
        // Direction need not be unit length; the result is the same.
        assert_eq!(search(&m, (0.0, 0.0), (3.0, 0.0)), Some(h));
    }

    #[test]
    fn small_drops_are_ignored() {
        let m = cliff_map(0.05, 0.8, 0.4, 1.0);
        assert!(search(&m, (0.0, 0.0), (1.0, 0.0)).is_none());
    }

    #[test]
    fn drops_outside_l_min_l_max_are_ignored() {
        let far = cliff_map(0.05, 1.3, 1.0, 1.0);
        assert!(search(&far, (0.0, 0.0), (1.0, 0.0)).is_none());
        // Robot already 0.2 m from the edge: cells at l < 0.5 are too close, but the drop keeps
        // going, so the first qualifying cell is at l >= l_min.
        let near = cliff_map(0.05, 0.2, 1.0, 1.0);
        let h = search(&near, (0.0, 0.0), (1.0, 0.0)).unwrap();
        assert!(h.distance >= 0.5 && h.distance < 0.55);
        // A narrow trench that is entirely closer than l_min is not a hazard.
        let mut m = cliff_map(0.05, 10.0, 0.0, 1.0);
        for idx in m.index_rect(0.2, -1.0, 0.4, 1.0).unwrap().iter() {
            m.set(idx, -1.0, 1.0);
        }
        assert!(search(&m, (0.0, 0.0), (1.0, 0.0)).is_none());
    }

    #[test]
    fn a_held_hazard_nearer_than_l_min_is_still_found() {
        // 0.55 m drop at x = 1.0; the robot stands 0.45 m from it (inside l_min = 0.5).
        let m = cliff_map(0.05, 1.0, 0.55, 0.5);
        let (plane, cfg) = (Plane::flat(0.0), HazardConfig::default());
        let base = Vector2::new(0.55, 0.0);
        let dir = Vector2::new(1.0, 0.0);
        // From l_min the search skips the edge cell and returns one of the lower ground behind
        // it, a point that moves on with the robot (it would creep towards the edge).
        let far = find_hazard(&m, base, dir, &plane, &cfg)
            .unwrap()
            .expect("lower ground");
        assert!(far.s.x > 1.04, "{far:?}");
        let h = find_hazard_within(&m, base, dir, &plane, &cfg, 0.0)
            .unwrap()
            .expect("held hazard");
        assert!((h.s.x - 1.025).abs() < 1e-9, "{h:?}");
        // Flat ground around the robot never qualifies, however near.
        let flat = cliff_map(0.05, 5.0, 0.55, 0.5);
        assert!(find_hazard_within(&flat, base, dir, &plane, &cfg, 0.0)
            .unwrap()
            .is_none());
        for bad in [-0.1, 2.0, f64::NAN] {
            let e = find_hazard_within(&m, base, dir, &plane, &cfg, bad).unwrap_err();
            assert!(e.to_string().contains("hazard.l_near"), "{e}");
        }
    }

    #[test]
    fn unknown_cells_and_map_edges_are_not_hazards() {
        // Known ground only up to 0.6 m; beyond it unknown.
        let mut m = TerrainMap::new(&MapConfig::default()).unwrap();
        for idx in m.index_rect(-1.0, -0.5, 0.6, 0.5).unwrap().iter() {
            m.set(idx, 0.0, 1.0);
        }
        assert!(search(&m, (0.0, 0.0), (1.0, 0.0)).is_none());
        // Robot at the window edge, looking out of it.
        let m = cliff_map(0.05, 0.8, 0.7, 1.0);
        assert!(search(&m, (3.9, 0.0), (1.0, 0.0)).is_none());
        assert!(search(&m, (50.0, 50.0), (1.0, 0.0)).is_none());
    }

    #[test]
    fn off_corridor_cells_are_ignored() {
        // A pit beside the path (y in [0.3, 0.6]) is outside the 0.15 m corridor.
        let mut m = cliff_map(0.05, 10.0, 0.0, 1.0);
        for idx in m.index_rect(0.6, 0.3, 1.0, 0.6).unwrap().iter() {
            m.set(idx, -1.0, 1.0);
        }
        assert!(search(&m, (0.0, 0.0), (1.0, 0.0)).is_none());
        // Walking towards it diagonally finds it.
        assert!(search(&m, (0.0, 0.0), (1.0, 0.6)).is_some());
        // Behind the robot is not ahead.
        assert!(search(&m, (1.6, 0.45), (1.0, 0.0)).is_none());
    }

    #[test]
    fn step_up_is_a_hazard_and_p_uses_the_plane_height() {
        let m = cliff_map(0.05, 0.8, -0.6, 1.0); // wall 0.6 m high
        let h = search(&m, (0.0, 0.0), (1.0, 0.0)).unwrap();
        assert!((h.s.z - 0.6).abs() < 1e-12);
        // Same map seen from a plane 0.2 m higher: the wall is only 0.4 m: not a hazard.
        let h = find_hazard(
            &m,
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 0.0),
            &Plane::flat(0.2),
            &HazardConfig::default(),
        )
        .unwrap();
        assert!(h.is_none());
    }

    fn step_local(m: &TerrainMap, base: (f64, f64), plane: &Plane) -> Option<Hazard> {
        step_local_at(m, base, plane, 0.4)
    }

    fn step_local_at(
        m: &TerrainMap,
        base: (f64, f64),
        plane: &Plane,
        speed: f64,
    ) -> Option<Hazard> {
        let policy = HazardPolicy::measured(HazardConfig::default(), speed);
        find_hazard_with_drops(
            m,
            None,
            Vector2::new(base.0, base.1),
            Vector2::new(1.0, 0.0),
            plane,
            &policy,
            policy.search.l_min,
        )
        .unwrap()
    }

    /// Known ground z = f(x) over x in [-1, 2.5], |y| <= 0.5.
    fn profile_map(f: impl Fn(f64) -> f64) -> TerrainMap {
        let mut m = TerrainMap::new(&MapConfig::default()).unwrap();
        for idx in m.index_rect(-1.0, -0.5, 2.5, 0.5).unwrap().iter() {
            let (x, _) = m.centre_of(idx);
            m.set(idx, f(x), 1.0);
        }
        m
    }

    #[test]
    fn step_local_measure_passes_walkable_ramps_and_stairs() {
        for deg in [10.0f64, 15.0, 20.0] {
            let t = deg.to_radians().tan();
            let ramp = profile_map(|x| t * x.max(0.0));
            // From the flat foot of the ramp (the support-plane measure flags the ramp's top
            // 0.12 m above the plane from ~0.35-0.7 m on) and from on it.
            assert!(
                step_local(&ramp, (-0.3, 0.0), &Plane::flat(0.0)).is_none(),
                "{deg}"
            );
            let plane_measure = HazardPolicy {
                search: HazardConfig::measured(),
                ..HazardPolicy::paper(HazardConfig::measured())
            };
            let flagged = find_hazard_with_drops(
                &ramp,
                None,
                Vector2::new(-0.3, 0.0),
                Vector2::new(1.0, 0.0),
                &Plane::flat(0.0),
                &plane_measure,
                0.5,
            )
            .unwrap();
            assert!(flagged.is_some(), "{deg}");
            let n = Vector3::new(-t, 0.0, 1.0).normalize();
            let on = Plane::through_point(&Vector3::new(0.5, 0.0, 0.5 * t), &n).unwrap();
            assert!(step_local(&ramp, (0.5, 0.0), &on).is_none(), "{deg}");
        }
        // 0.10 m rise, 0.30 m run, from 0.3 m before the first step, with +-1 cm map noise
        // alternating cell by cell (h_thr leaves 2 cm above a 0.10 m riser).
        let stairs = profile_map(|x| {
            let steps = (x / 0.3).floor().clamp(0.0, 8.0);
            0.1 * steps
                + if (x / 0.05).floor() as i64 % 2 == 0 {
                    0.01
                } else {
                    -0.01
                }
        });
        assert!(step_local(&stairs, (-0.3, 0.0), &Plane::flat(0.0)).is_none());
        // ... and down them from their top (plane at 0.8 m).
        let down = profile_map(|x| 0.8 - 0.1 * (x / 0.3).floor().clamp(0.0, 8.0));
        assert!(step_local(&down, (-0.3, 0.0), &Plane::flat(0.8)).is_none());
    }

    #[test]
    fn step_local_measure_flags_a_ledge_from_above_below_and_across_a_gap() {
        // 0.2 m drop at x = 0.8: flagged at the first lower cell.
        let m = cliff_map(0.05, 0.8, 0.2, 1.0);
        let h = step_local(&m, (0.0, 0.0), &Plane::flat(0.0)).expect("ledge down");
        assert!((h.s.x - 0.825).abs() < 1e-9, "{h:?}");
        // The mapped setback is at least the drop setback.
        assert!((h.s.xy() - h.s_prime.xy()).norm() >= DROP_SETBACK_M - 1e-9);
        // 0.2 m up from below.
        let up = cliff_map(0.05, 0.8, -0.2, 1.0);
        assert!(step_local(&up, (0.0, 0.0), &Plane::flat(0.0)).is_some());
        // Unknown strip of 0.15 m along the edge (the feet did not reach it): still flagged.
        let mut gap = cliff_map(0.05, 0.8, 0.2, 1.0);
        for idx in gap.index_rect(0.66, -1.0, 0.8, 1.0).unwrap().iter() {
            gap.get_mut(idx).unwrap().known = false;
        }
        assert!(step_local(&gap, (0.0, 0.0), &Plane::flat(0.0)).is_some());
        // The top unknown for 0.5 m before the edge (mapped from below): against the plane.
        let mut below = cliff_map(0.05, 0.8, 0.2, 1.0);
        for idx in below.index_rect(0.3, -1.0, 0.8, 1.0).unwrap().iter() {
            below.get_mut(idx).unwrap().known = false;
        }
        let h = step_local(&below, (0.0, 0.0), &Plane::flat(0.0)).expect("ledge from below");
        // The edge may lie anywhere in the unknown window before S: S' is set back from its
        // near end.
        let setback = (h.s.xy() - h.s_prime.xy()).norm();
        assert!(
            (setback - DROP_SETBACK_M - STEP_WINDOW_M).abs() < 1e-9,
            "{h:?}"
        );
        // A known cell next to S (the edge mapped from both sides): the drop setback alone.
        let h = step_local(&m, (0.0, 0.0), &Plane::flat(0.0)).unwrap();
        assert!(((h.s.xy() - h.s_prime.xy()).norm() - DROP_SETBACK_M).abs() < 1e-9);
        // A 0.10 m ledge is walked down: not a hazard.
        let low = cliff_map(0.05, 0.8, 0.1, 1.0);
        assert!(step_local(&low, (0.0, 0.0), &Plane::flat(0.0)).is_none());
    }

    #[test]
    fn step_down_threshold_follows_the_measured_capability_by_speed() {
        assert!((measured_step_down_thr(0.1) - 0.1375).abs() < 1e-12);
        assert!((measured_step_down_thr(0.4) - 0.1375).abs() < 1e-12);
        assert!((measured_step_down_thr(0.8) - 0.125).abs() < 1e-12);
        assert!((measured_step_down_thr(1.0) - 0.1125).abs() < 1e-12);
        assert!((measured_step_down_thr(2.0) - 0.1125).abs() < 1e-12);
        assert!((measured_step_down_thr(f64::NAN) - 0.1375).abs() < 1e-12);
    }

    #[test]
    fn step_local_thresholds_depend_on_the_direction_and_the_speed() {
        // 0.14 m (0.122 m less the slope credit over the 5 cm to the last upper cell): walked
        // down at 0.4 m/s (threshold 0.1375 m), not at 1.0 m/s (0.1125 m) ...
        let down = cliff_map(0.05, 0.8, 0.14, 1.0);
        assert!(step_local_at(&down, (0.0, 0.0), &Plane::flat(0.0), 0.4).is_none());
        assert!(step_local_at(&down, (0.0, 0.0), &Plane::flat(0.0), 1.0).is_some());
        // ... and above the step-up capability (0.10 m) at any speed.
        let up = cliff_map(0.05, 0.8, -0.14, 1.0);
        assert!(step_local_at(&up, (0.0, 0.0), &Plane::flat(0.0), 0.4).is_some());
        // The top unknown before the edge (mapped from below): 0.13 m against the plane (no
        // slope credit), the same.
        let mut below = cliff_map(0.05, 0.8, 0.13, 1.0);
        for idx in below.index_rect(0.3, -1.0, 0.8, 1.0).unwrap().iter() {
            below.get_mut(idx).unwrap().known = false;
        }
        assert!(step_local_at(&below, (0.0, 0.0), &Plane::flat(0.0), 0.4).is_none());
        assert!(step_local_at(&below, (0.0, 0.0), &Plane::flat(0.0), 1.0).is_some());
    }

    #[test]
    fn zero_direction_is_an_error_naming_the_field() {
        let m = cliff_map(0.05, 0.8, 0.7, 1.0);
        let e = find_hazard(
            &m,
            Vector2::zeros(),
            Vector2::zeros(),
            &Plane::flat(0.0),
            &HazardConfig::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("hazard.direction"));
    }
}
