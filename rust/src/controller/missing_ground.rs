//! Missing ground under a stance foot (drops never mapped, beyond the paper): a step down the
//! robot can walk told from a drop it cannot, and the recovery from a drop.
//!
//! A stance foot that shows the first sign of a miss ([`missed_ground`]: no force,
//! [`crate::terrain::drops::MISS_AFTER_S`] past its scheduled touchdown,
//! [`crate::terrain::drops::MISS_DEPTH_M`] below the ground it expected) *probes*:
//!
//! - the strip ahead of it is marked as provisional drop cells at once, so the global CBF
//!   brakes the body;
//! - the legs in swing are put down where they are, or swung back off the provisional cells
//!   when their last foothold lies on them (the safe action of a drop, taken now: the body
//!   keeps three feet on known ground whatever the probe finds);
//! - the foot keeps extending under its stance force (a leg pushing into empty space extends
//!   at about 2 m/s) and is not used by the estimator meanwhile.
//!
//! Then ([`probe_outcome`]):
//!
//! - force-confirmed ground within [`STEP_DOWN_DEPTH_M`] of the expected ground: a step. The
//!   provisional cells are withdrawn and, when the ground is clearly lower
//!   ([`STEP_WRITE_MIN_M`]), written into the map under the foot
//!   ([`crate::swing::touchdown::mark_step_down`]), so that the feet after it expect it;
//! - no ground by [`PROBE_DEPTH_M`] or after [`PROBE_MAX_S`]: a drop. The cells are confirmed
//!   and the foot recovers (below).
//!
//! On a flight: a first sign within [`FLIGHT_RADIUS_M`] of the ground a probe last found (a
//! step down, or any ground on a flight) is on stairs, where the front feet meet one tread
//! after another blind. There the probe does not brake (no provisional cells: the brake put
//! the stance force of the probing foot, which has no ground yet, into the MPC and pitched the
//! trunk over the next tread), decides by [`flight_probe_outcome`] (any loaded foot has found
//! the tread; longer search, [`FLIGHT_PROBE_MAX_S`]) and writes no step (the writes tilted the
//! plane fit beyond the stairs' slope). The legs in swing are still put down. An unmapped drop
//! approached from level ground is probed as before (docs/stairs.md).
//!
//! Recovery (a confirmed drop): the leg leaves the stance and swings back, low
//! ([`RECOVERY_APEX_M`]), to its last lift-off point moved off the drop cells (known ground) for
//! the rest of its scheduled stance; the legs in swing are put down early where they are,
//! except one whose last foothold lies at the marked drop (the other front foot, on the edge),
//! which swings back off it over [`RECOVERY_MIN_S`] instead of being put down on the corner.
//!
//! Measured (docs/step_capability.md, "Drops never mapped"): a 0.10 m step down is found
//! loaded about 50 ms after the first sign, 9-10 cm below the expected ground; over a drop the
//! foot stops about 0.115 m below it after 50-55 ms, its leg fully extended.

use nalgebra::{Vector2, Vector3};

use super::io::SensorInput;
use super::{BaseState, Controller};
use crate::robot::{Leg, NUM_LEGS};
use crate::swing::touchdown::mark_step_down;
use crate::swing::SwingTrajectory;
use crate::terrain::drops::{lowest_known_near, missed_ground, FootEvidence};
use crate::terrain::{DropLayer, TerrainMap};

/// Shortest and longest swing back onto known ground after a drop, s.
pub const RECOVERY_MIN_S: f64 = 0.1;
pub const RECOVERY_MAX_S: f64 = 0.2;
/// Apex of the swing back onto known ground above the higher of its ends, m: low, for the foot
/// returns to the level it left (a probing foot from below, a swinging foot from above) and the
/// corner of the body has no support until it lands (with the swing's 0.08 m the other front
/// foot rose to 0.15 m above the plateau before coming down, and the robot fell).
pub const RECOVERY_APEX_M: f64 = 0.02;
/// Deepest loaded ground below the expected ground that is a step, m: the controller's
/// measured step-down capability (docs/step_capability.md).
pub const STEP_DOWN_DEPTH_M: f64 = 0.125;
/// Depth below the expected ground from which a probing foot without force is over a drop, m:
/// at the trot's trunk height the Go1's fully extended leg reaches about 0.115 m below the
/// ground (measured over the unmapped 0.3 m drop), so a foot past this depth has nearly
/// nothing left to search with; a 0.10 m step is touched 9-10 cm down.
pub const PROBE_DEPTH_M: f64 = 0.105;
/// Longest probe, s: a 0.10 m step is found loaded about 50 ms after the first sign; each ms
/// more leaves a corner of the body without support over a drop (with 0.1 s every unmapped
/// 0.3 m drop fell).
pub const PROBE_MAX_S: f64 = 0.06;
/// Smallest depth of found ground below the expected ground that is written into the map, m:
/// shallower finds are the height estimate's error (a few cm on flights and crests), which
/// the map must not learn.
pub const STEP_WRITE_MIN_M: f64 = 0.05;
/// A first sign within this distance of the ground a probe last found a step down (or found
/// on a flight) is on a flight of stairs, m. Between probes the feet walk treads the map or
/// the other feet already hold: on the 0.10 m stairs 0.9 m passed between two probes; with
/// 1.2 and 1.5 m one of the five descents still took a tread for a drop and fell.
pub const FLIGHT_RADIUS_M: f64 = 2.0;
/// Longest probe on a flight, s: the foot reached the next tread from a pitched trunk up to
/// 134 ms after the first sign (with 0.1 s all five descents fell; 0.2 s
/// walked the same four as 0.15 s).
pub const FLIGHT_PROBE_MAX_S: f64 = 0.15;

/// Per-leg state of the missing-ground detection, and the drop layer it fills.
#[derive(Debug, Clone)]
pub(super) struct MissingGround {
    /// Missing ground found by the feet ([`crate::terrain::drops`]).
    pub drops: DropLayer,
    /// Ticks each leg has been scheduled in stance (0 in swing).
    pub stance_ticks: [u64; NUM_LEGS],
    /// Whether the leg's current stance already confirmed a drop.
    pub missed: [bool; NUM_LEGS],
    /// Time since the leg's probe started, s (`None`: not probing).
    pub probe: [Option<f64>; NUM_LEGS],
    /// A leg over a drop swings back to its last lift-off point (known ground) for the rest of
    /// its scheduled stance: (time since the drop was confirmed, duration), s.
    pub recovery: [Option<(f64, f64)>; NUM_LEGS],
    /// Where each leg last lifted off (its last firm foothold), world, m.
    pub liftoff: [Vector3<f64>; NUM_LEGS],
    /// Legs put down early (stance before their scheduled touchdown) because another leg is
    /// over a drop: the robot must not stand on one foot while that leg recovers.
    pub forced_down: [bool; NUM_LEGS],
    /// Where a probe last found ground a step down or on a flight (foot, world, m).
    pub last_found: Option<Vector3<f64>>,
}

impl MissingGround {
    /// The state of a standing robot, with a drop layer for maps of `map`'s shape.
    pub fn new(map: &TerrainMap) -> Self {
        Self {
            drops: DropLayer::new(map),
            stance_ticks: [0; NUM_LEGS],
            missed: [false; NUM_LEGS],
            probe: [None; NUM_LEGS],
            recovery: [None; NUM_LEGS],
            liftoff: [Vector3::zeros(); NUM_LEGS],
            forced_down: [false; NUM_LEGS],
            last_found: None,
        }
    }

    /// Forgets every leg's state and unmarks every drop.
    pub fn reset(&mut self) {
        self.drops.clear();
        self.stance_ticks = [0; NUM_LEGS];
        self.missed = [false; NUM_LEGS];
        self.probe = [None; NUM_LEGS];
        self.recovery = [None; NUM_LEGS];
        self.liftoff = [Vector3::zeros(); NUM_LEGS];
        self.forced_down = [false; NUM_LEGS];
        self.last_found = None;
    }

    /// Whether the leg is off the ground for the MPC: swinging back from a drop. (A probing
    /// leg stays in the MPC's stance: its stance force is what extends it.)
    pub fn off_the_ground(&self, leg: usize) -> bool {
        self.recovery[leg].is_some()
    }

    /// Whether the leg's foot is not known to be on the ground (recovering or probing): the
    /// estimator must not take it for a stance foot.
    pub fn off_the_ground_or_probing(&self, leg: usize) -> bool {
        self.recovery[leg].is_some() || self.probe[leg].is_some()
    }

    /// A leg lifting off from `foot` (world, m) at the start of its swing: no probe or recovery
    /// carries over, and a probe left undecided (the stance ended first) is withdrawn.
    pub fn lift_off(&mut self, leg: usize, foot: Vector3<f64>) {
        self.liftoff[leg] = foot;
        self.recovery[leg] = None;
        if self.probe[leg].take().is_some() {
            self.drops.withdraw(leg);
        }
    }
}

/// What a probing foot found this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProbeOutcome {
    /// Still no ground, within depth and time: keep extending.
    Searching,
    /// Force-confirmed ground within [`STEP_DOWN_DEPTH_M`]: a step.
    Ground,
    /// No ground by [`PROBE_DEPTH_M`] or by [`PROBE_MAX_S`]: a drop.
    Drop,
}

/// The rule of a probe (see the module doc): `depth_m` is how far the sole is below the
/// expected ground (m, positive below), `loaded` whether the foot has force-confirmed contact,
/// `elapsed_s` the probe's age (s). Non-finite depth or age is a drop (the safe side).
pub fn probe_outcome(depth_m: f64, loaded: bool, elapsed_s: f64) -> ProbeOutcome {
    if !(depth_m.is_finite() && elapsed_s.is_finite()) {
        return ProbeOutcome::Drop;
    }
    if loaded && depth_m <= STEP_DOWN_DEPTH_M {
        ProbeOutcome::Ground
    } else if depth_m > PROBE_DEPTH_M || elapsed_s >= PROBE_MAX_S {
        ProbeOutcome::Drop
    } else {
        ProbeOutcome::Searching
    }
}

/// The rule of a probe on a flight of stairs (see the module doc): a loaded foot has found the
/// next tread whatever its depth below the expected ground (on a flight the plane runs across
/// the risers and lags at the bottom: treads were found loaded 0.128 m below it); a foot without
/// force is over a drop past [`STEP_DOWN_DEPTH_M`] or after [`FLIGHT_PROBE_MAX_S`]. Non-finite
/// depth or age is a drop.
pub fn flight_probe_outcome(depth_m: f64, loaded: bool, elapsed_s: f64) -> ProbeOutcome {
    if !(depth_m.is_finite() && elapsed_s.is_finite()) {
        return ProbeOutcome::Drop;
    }
    if loaded {
        ProbeOutcome::Ground
    } else if depth_m > STEP_DOWN_DEPTH_M || elapsed_s >= FLIGHT_PROBE_MAX_S {
        ProbeOutcome::Drop
    } else {
        ProbeOutcome::Searching
    }
}

impl Controller {
    /// Probes, confirms and withdraws missing ground under the stance feet (module doc), starts
    /// the recovery of the legs over a confirmed drop, and unmarks the cell under a loaded foot.
    /// Returns whether a probe started or ended (the drop cells, and so the hazard, or the legs
    /// in stance changed): the MPC is then solved at once. Allocation-free.
    pub(super) fn detect_missing_ground(
        &mut self,
        sensors: &SensorInput,
        base: &BaseState,
        v_des: &Vector2<f64>,
    ) -> bool {
        let contacts = self.gait.contacts();
        let r = self.cfg.raibert.foot_radius_m;
        let dt = self.cfg.dt;
        let heading = Vector2::new(base.rotation[(0, 0)], base.rotation[(1, 0)]);
        let direction = if v_des.norm() > 1e-3 {
            v_des.normalize()
        } else if heading.norm() > 1e-9 {
            heading.normalize()
        } else {
            Vector2::new(1.0, 0.0)
        };
        let feet: [Vector3<f64>; NUM_LEGS] =
            core::array::from_fn(|i| base.position + base.rotation * self.legs[i].p_body);
        let p_force: [f64; NUM_LEGS] = core::array::from_fn(|i| {
            self.cfg
                .estimator
                .contact
                .force_probability(sensors.foot_force[i])
        });
        let loaded: [bool; NUM_LEGS] =
            core::array::from_fn(|i| p_force[i] >= 0.5 && self.status.contact_estimate[i]);
        // Lowest sole of the other legs in scheduled, estimated and force-confirmed contact,
        // per leg (m; +inf: none).
        let soles: [f64; NUM_LEGS] = core::array::from_fn(|j| {
            if contacts[j] && loaded[j] {
                feet[j].z - r
            } else {
                f64::INFINITY
            }
        });
        let standing: [f64; NUM_LEGS] = core::array::from_fn(|i| {
            (0..NUM_LEGS)
                .filter(|&j| j != i)
                .map(|j| soles[j])
                .fold(f64::INFINITY, f64::min)
        });
        // Legs over a confirmed drop this tick: (foot, recovery duration).
        let mut new_drop: [Option<(Vector3<f64>, f64)>; NUM_LEGS] = [None; NUM_LEGS];
        // Steps found this tick: (foot, sole).
        let mut found: [Option<(Vector3<f64>, f64)>; NUM_LEGS] = [None; NUM_LEGS];
        let mut started = false;
        let mut ended = false;
        let g = &mut self.ground;
        let map = self.proprio.estimator().map();
        for (i, &down) in contacts.iter().enumerate() {
            // A recovery ends on known ground: the leg then supports the body, in its
            // scheduled stance or put down early.
            if let Some((t, d)) = g.recovery[i] {
                let t = (t + dt).min(d);
                if t < d {
                    g.recovery[i] = Some((t, d));
                } else {
                    g.recovery[i] = None;
                    g.forced_down[i] = !down;
                }
                continue;
            }
            if down {
                g.forced_down[i] = false;
            } else {
                g.stance_ticks[i] = 0;
                g.missed[i] = false;
                continue;
            }
            g.stance_ticks[i] += 1;
            let foot = feet[i];
            // Expected ground: the plane, or the map's lowest known height near the foot where
            // that is lower (a step down mapped from below, or one a foot found), or the lowest
            // sole of the other feet standing firmly where that is lower: on stairs the plane
            // runs across the risers, up to half a rise above the front of a tread, and a foot
            // no lower than one the robot stands on has not missed the ground (docs/stairs.md).
            // On a plateau the standing feet are on the plane, so a drop is found as before.
            let plane_z = base.plane.height_at(foot.x, foot.y);
            let lower = lowest_known_near(map, foot.x, foot.y)
                .map_or(0.0, |z| (plane_z - z).max(0.0))
                .max(plane_z - standing[i]);
            let distance = base.plane.signed_distance(&foot) - r + lower * base.plane.normal.z;
            let flight = g
                .last_found
                .is_some_and(|p| (foot.xy() - p.xy()).norm() < FLIGHT_RADIUS_M);
            if let Some(elapsed) = g.probe[i] {
                let outcome = if flight {
                    flight_probe_outcome(-distance, loaded[i], elapsed)
                } else {
                    probe_outcome(-distance, loaded[i], elapsed)
                };
                match outcome {
                    ProbeOutcome::Searching => g.probe[i] = Some(elapsed + dt),
                    ProbeOutcome::Ground => {
                        g.probe[i] = None;
                        ended = true;
                        g.drops.withdraw(i);
                        g.drops.unmark_at(map, &foot);
                        let step = -distance >= STEP_WRITE_MIN_M;
                        // On a flight the tread is not written: the writes ahead of the feet
                        // tilted the plane fit to 0.42-0.74 rad on the 0.32 rad stairs, and the
                        // trunk ran down nose first.
                        if step && !flight {
                            found[i] = Some((foot, foot.z - r));
                        }
                        if step || flight {
                            g.last_found = Some(foot);
                        }
                    }
                    ProbeOutcome::Drop => {
                        g.probe[i] = None;
                        ended = true;
                        g.drops.confirm(i);
                        g.drops.mark_ahead(map, foot.xy(), direction, foot.z - r);
                        g.missed[i] = true;
                        self.status.ground_misses += 1;
                        let left = self.gait.leg_phase(Leg::ALL[i]).time_left_s;
                        let duration = if left.is_finite() {
                            left.clamp(RECOVERY_MIN_S, RECOVERY_MAX_S)
                        } else {
                            RECOVERY_MAX_S
                        };
                        new_drop[i] = Some((foot, duration));
                    }
                }
                continue;
            }
            let evidence = FootEvidence {
                stance_time_s: g.stance_ticks[i] as f64 * dt,
                sole_distance_m: distance,
                force_probability: p_force[i],
            };
            if g.missed[i] {
                // Over a confirmed drop for the rest of this stance: keep the strip marked.
                if missed_ground(&evidence) {
                    g.drops.mark_ahead(map, foot.xy(), direction, foot.z - r);
                }
            } else if missed_ground(&evidence) {
                // The first sign: brake at once, decide once the foot has searched. Not on a
                // flight: the brake lands on the probing foot, which has no ground yet, and
                // pitched the trunk over the next tread.
                if !flight {
                    g.drops
                        .mark_provisional(map, foot.xy(), direction, foot.z - r, i);
                }
                g.probe[i] = Some(0.0);
                started = true;
                self.status.ground_probes += 1;
            } else if loaded[i] {
                g.drops.unmark_at(map, &foot);
            }
        }
        // While a foot probes, the legs in swing are put down where they are (just lifted, near
        // their last foothold), or swung back off the provisional drop cells when that foothold
        // lies on them: the body keeps three feet on known ground whatever the probe finds.
        if started {
            self.recover(&[None; NUM_LEGS], &contacts, base);
        }
        self.write_steps_down(&found, &feet);
        if new_drop.iter().any(Option::is_some) {
            self.recover(&new_drop, &contacts, base);
        }
        started || ended
    }

    /// Writes the lower ground a probing foot found into the map under it (half disc ahead of
    /// its last swing, [`mark_step_down`]), with the fusion's confidence cap; counted in the
    /// status. Only with a fusion map (the others are rebuilt from their points).
    fn write_steps_down(
        &mut self,
        found: &[Option<(Vector3<f64>, f64)>; NUM_LEGS],
        feet: &[Vector3<f64>; NUM_LEGS],
    ) {
        let cap = self.cfg.estimator.fusion.confidence_cap;
        for (i, f) in found.iter().enumerate() {
            let Some((foot, sole)) = f else {
                continue;
            };
            let ahead = (feet[i] - self.ground.liftoff[i]).xy();
            if let Some(map) = self.proprio.estimator_mut().map_mut() {
                if mark_step_down(map, foot, &ahead, *sole, cap) > 0 {
                    self.status.steps_down_found += 1;
                    self.cleared.recheck_all();
                }
            }
        }
    }

    /// The safe action of a confirmed drop (module doc) for the legs of `new_drop`.
    fn recover(
        &mut self,
        new_drop: &[Option<(Vector3<f64>, f64)>; NUM_LEGS],
        contacts: &[bool; NUM_LEGS],
        base: &BaseState,
    ) {
        for i in 0..NUM_LEGS {
            let (from, duration) = match new_drop[i] {
                Some(m) => m,
                None if !contacts[i] && self.ground.recovery[i].is_none() => {
                    let last = self.ground.liftoff[i];
                    if self.off_drops(last, base) == last {
                        self.ground.forced_down[i] = true;
                        continue;
                    }
                    (
                        base.position + base.rotation * self.legs[i].p_body,
                        RECOVERY_MIN_S,
                    )
                }
                None => continue,
            };
            let target = self.off_drops(self.ground.liftoff[i], base);
            if let Ok(traj) = SwingTrajectory::new(from, target, RECOVERY_APEX_M) {
                self.swing[i] = Some(traj);
                self.ground.recovery[i] = Some((0.0, duration));
                self.ground.liftoff[i] = target;
            }
        }
    }

    /// `target` (a planned foothold, world) or, when it lies on or just before a drop cell, the
    /// nearest point back towards the trunk that does not, on the support plane: the leg
    /// re-plans onto known ground. Counted in the status.
    pub(super) fn off_drops(&mut self, target: Vector3<f64>, base: &BaseState) -> Vector3<f64> {
        let map = self.proprio.estimator().map();
        let drops = &self.ground.drops;
        let step = map.resolution();
        let back = base.position.xy() - target.xy();
        let len = back.norm();
        if len < 1e-9 {
            return target;
        }
        let u = back / len;
        let clear = |p: Vector2<f64>| {
            !drops.is_drop_at(map, p.x, p.y)
                && !drops.is_drop_at(map, p.x - u.x * step, p.y - u.y * step)
        };
        if clear(target.xy()) {
            return target;
        }
        self.status.footholds_off_drops += 1;
        let r = self.cfg.raibert.foot_radius_m;
        let mut k = 1.0;
        while k * step <= len + 0.2 {
            let p = target.xy() + u * (k * step);
            if clear(p) {
                let z = base.plane.height_at(p.x, p.y) + r / base.plane.normal.z;
                return Vector3::new(p.x, p.y, z);
            }
            k += 1.0;
        }
        target
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loaded_foot_within_the_step_down_depth_has_found_a_step() {
        assert_eq!(probe_outcome(0.10, true, 0.04), ProbeOutcome::Ground);
        assert_eq!(probe_outcome(0.035, true, 0.01), ProbeOutcome::Ground);
    }

    #[test]
    fn a_foot_searching_within_depth_and_time_keeps_extending() {
        assert_eq!(probe_outcome(0.08, false, 0.05), ProbeOutcome::Searching);
    }

    #[test]
    fn no_ground_by_the_step_down_depth_or_the_probe_time_is_a_drop() {
        assert_eq!(probe_outcome(0.13, false, 0.02), ProbeOutcome::Drop);
        assert_eq!(probe_outcome(0.13, true, 0.02), ProbeOutcome::Drop);
        assert_eq!(probe_outcome(0.06, false, PROBE_MAX_S), ProbeOutcome::Drop);
        assert_eq!(probe_outcome(f64::NAN, true, 0.02), ProbeOutcome::Drop);
        assert_eq!(probe_outcome(0.05, true, f64::INFINITY), ProbeOutcome::Drop);
    }

    #[test]
    fn on_a_flight_a_loaded_foot_has_found_the_next_tread_at_any_depth() {
        assert_eq!(
            flight_probe_outcome(0.128, true, 0.084),
            ProbeOutcome::Ground
        );
        assert_eq!(flight_probe_outcome(0.04, true, 0.01), ProbeOutcome::Ground);
    }

    #[test]
    fn on_a_flight_a_probe_searches_longer_than_on_level_ground() {
        // Past the level probe's time limit, within the flight's: still searching.
        assert_eq!(probe_outcome(0.07, false, 0.1), ProbeOutcome::Drop);
        assert_eq!(
            flight_probe_outcome(0.07, false, 0.1),
            ProbeOutcome::Searching
        );
    }

    #[test]
    fn on_a_flight_no_force_past_the_step_down_depth_or_the_flight_time_is_a_drop() {
        assert_eq!(flight_probe_outcome(0.13, false, 0.02), ProbeOutcome::Drop);
        assert_eq!(
            flight_probe_outcome(0.06, false, FLIGHT_PROBE_MAX_S),
            ProbeOutcome::Drop
        );
        assert_eq!(
            flight_probe_outcome(f64::NAN, true, 0.02),
            ProbeOutcome::Drop
        );
        assert_eq!(
            flight_probe_outcome(0.05, true, f64::INFINITY),
            ProbeOutcome::Drop
        );
    }
}
