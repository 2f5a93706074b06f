//! Gait schedules: which feet are on the ground when, and smooth switching between gaits.
//!
//! Each leg runs on its own clock phase psi in [0, 1): touchdown at psi = 0, stance while
//! psi < duty, lift-off at psi = duty, swing until psi = 1 (the next touchdown). In a steady gait
//! all clocks advance together at 1 / period, so psi_leg = (cycle - offset_leg) mod 1 and
//! `offsets[leg]` is the fraction of the cycle at which that leg touches down.
//!
//! Switching rules (they guarantee that no leg ever jumps in phase, and that a swing only ends
//! at its scheduled touchdown):
//! - **stand -> gait**: the new clock starts at the next `advance`, phased so that the leg that
//!   has been in stance the longest (ties: lowest SDK index) lifts off at that instant; every
//!   other leg stays in stance until its own scheduled lift-off. A leg whose new clock would be
//!   mid-swing is held in stance until its clock passes touchdown. The first swing thus starts
//!   from four-leg stance.
//! - **gait -> stand**: no new swing starts; legs in swing finish their swing at the scheduled
//!   touchdown; then the robot stands.
//! - **gait -> other gait** (or the same gait with other parameters): as gait -> stand, and at the
//!   instant the last swinging foot touches down (all four feet in stance) the new gait starts as
//!   from stand. For a trot with a new period this is seamless: the pair that was due to lift off
//!   lifts off at that instant under the new clock.
//! - Re-requesting the running gait while it winds down cancels the switch: legs resume their
//!   clock (a leg whose clock is in swing stays in stance until that swing's touchdown time).
//!
//! Events closer than [`EVENT_TOLERANCE_S`] to the end of an `advance` step happen in that step,
//! so one step of 0.034 s and seventeen steps of 0.002 s produce the same contact sequence.
//!
//! Everything here is `Copy` and allocation-free; prediction runs on a copy of the scheduler.

use crate::error::{check_finite, Error, Result};
use crate::robot::{Leg, NUM_LEGS};

/// Events within this time of the end of an `advance` step fire in that step, s.
pub const EVENT_TOLERANCE_S: f64 = 1e-9;

/// Bounds accepted for a gait period, s.
pub const PERIOD_RANGE_S: (f64, f64) = (0.05, 5.0);
/// Bounds accepted for a duty factor (fraction of the cycle in stance).
pub const DUTY_RANGE: (f64, f64) = (0.05, 0.95);

/// Phase values reported for a stance or swing lie in [0, PHASE_MAX].
const PHASE_MAX: f64 = 1.0 - 1e-12;

/// The gait families.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GaitKind {
    /// All four feet down; no clock.
    Stand,
    /// Diagonal pairs: FR+RL, then FL+RR.
    Trot,
    /// Crawl: one leg at a time (4-beat), order RL, FL, RR, FR; at least three feet down.
    Walk,
    /// Lateral pairs: FR+RR, then FL+RL.
    Pace,
    /// Front pair, then hind pair.
    Bound,
}

/// Timing of a periodic gait.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitParams {
    /// Cycle period, s, in [`PERIOD_RANGE_S`].
    pub period_s: f64,
    /// Fraction of the cycle each leg spends in stance, in [`DUTY_RANGE`].
    pub duty: f64,
    /// Per leg (SDK order), the fraction of the cycle in [0, 1) at which the leg touches down.
    pub offsets: [f64; NUM_LEGS],
}

impl GaitParams {
    /// Documented defaults per gait (offsets in SDK order FR, FL, RR, RL):
    /// - Trot: period 0.34 s, duty 0.5, offsets (0, 0.5, 0.5, 0) — the values validated in the
    ///   MuJoCo prototype of docs/mpc_parameters.md, "Gaits" (stance 0.17 s, swing 0.17 s).
    /// - Walk: period 0.6 s, duty 0.75, offsets (0, 0.5, 0.75, 0.25): swings RL, FL, RR, FR,
    ///   0.15 s each (lateral-sequence crawl).
    /// - Pace: period 0.24 s, duty 0.6, offsets (0, 0.5, 0, 0.5): lateral pairs with short
    ///   four-foot overlaps (at 0.34 s / 0.5 the single-side support rolls the body over in
    ///   MuJoCo before the MPC can catch it).
    /// - Bound: period 0.34 s, duty 0.5, offsets (0, 0, 0.5, 0.5) (not validated yet).
    /// - Stand: parameters are ignored; the trot values are returned.
    pub fn default_for(kind: GaitKind) -> GaitParams {
        let (period_s, duty, offsets) = match kind {
            GaitKind::Stand | GaitKind::Trot => (0.34, 0.5, [0.0, 0.5, 0.5, 0.0]),
            GaitKind::Walk => (0.6, 0.75, [0.0, 0.5, 0.75, 0.25]),
            GaitKind::Pace => (0.24, 0.6, [0.0, 0.5, 0.0, 0.5]),
            GaitKind::Bound => (0.34, 0.5, [0.0, 0.0, 0.5, 0.5]),
        };
        GaitParams {
            period_s,
            duty,
            offsets,
        }
    }

    /// Checks the ranges; errors name `gait.period_s`, `gait.duty` or `gait.offsets`.
    pub fn validate(&self) -> Result<()> {
        let in_range = |field: &'static str, v: f64, (lo, hi): (f64, f64), closed_hi: bool| {
            check_finite(field, v)?;
            if v < lo || v > hi || (!closed_hi && v >= hi) {
                return Err(Error::OutOfRange {
                    field,
                    value: v,
                    min: lo,
                    max: hi,
                });
            }
            Ok(())
        };
        in_range("gait.period_s", self.period_s, PERIOD_RANGE_S, true)?;
        in_range("gait.duty", self.duty, DUTY_RANGE, true)?;
        for &o in &self.offsets {
            in_range("gait.offsets", o, (0.0, 1.0), false)?;
        }
        Ok(())
    }

    /// Stance duration, s.
    pub fn stance_duration_s(&self) -> f64 {
        self.duty * self.period_s
    }

    /// Swing duration, s.
    pub fn swing_duration_s(&self) -> f64 {
        (1.0 - self.duty) * self.period_s
    }
}

/// Where one leg is in its gait.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegPhase {
    /// True if the foot is scheduled on the ground.
    pub stance: bool,
    /// Progress through the current stance or swing, in [0, 1). 0 for an open-ended stance.
    pub phase: f64,
    /// Time until the current stance or swing ends, s, exactly as `advance` will do it with the
    /// requests made so far. `f64::INFINITY` for a stance with no scheduled lift-off (standing).
    pub time_left_s: f64,
    /// In stance: length of the current stance, s (`INFINITY` if open-ended). In swing: the
    /// nominal stance length of the running gait (what the Raibert rule needs).
    pub stance_duration_s: f64,
    /// In swing: length of the current swing, s. In stance: length of the next swing, s, or 0 if
    /// none is scheduled.
    pub swing_duration_s: f64,
}

/// How a leg relates to its clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// Contact follows the clock: stance iff psi < duty.
    Follow,
    /// In stance while the clock is in swing (gait start); follows the clock from its touchdown.
    Held,
    /// In stance, no lift-off until a gait (re)starts: standing or winding down.
    Frozen,
}

/// Gait scheduler: advances leg clocks, switches gaits without phase jumps, and predicts the
/// contact sequence for the MPC horizon.
#[derive(Debug, Clone, Copy)]
pub struct GaitScheduler {
    kind: GaitKind,
    params: GaitParams,
    /// Leg clock phases in [0, 1] (may sit within the tolerance above a boundary until it fires).
    psi: [f64; NUM_LEGS],
    contact: [bool; NUM_LEGS],
    mode: [Mode; NUM_LEGS],
    /// Time since each leg's last contact change, s.
    elapsed_s: [f64; NUM_LEGS],
    /// Gait to start once all feet are down (or at the next advance when standing).
    pending: Option<(GaitKind, GaitParams)>,
    /// True while the running gait winds down towards `pending`.
    winding_down: bool,
    /// True if some foot changed contact during the last `advance`.
    switched: bool,
    time_s: f64,
}

impl Default for GaitScheduler {
    fn default() -> Self {
        Self::new()
    }
}

impl GaitScheduler {
    /// A scheduler standing on four feet at time 0.
    pub fn new() -> Self {
        Self {
            kind: GaitKind::Stand,
            params: GaitParams::default_for(GaitKind::Stand),
            psi: [0.0; NUM_LEGS],
            contact: [true; NUM_LEGS],
            mode: [Mode::Frozen; NUM_LEGS],
            elapsed_s: [0.0; NUM_LEGS],
            pending: None,
            winding_down: false,
            switched: false,
            time_s: 0.0,
        }
    }

    /// Requests a gait; the switch follows the rules in the module docs. `params` are validated
    /// (ignored for `Stand`). The latest request wins; re-requesting the running gait cancels a
    /// pending switch.
    pub fn request(&mut self, kind: GaitKind, params: GaitParams) -> Result<()> {
        let params = if kind == GaitKind::Stand {
            GaitParams::default_for(GaitKind::Stand)
        } else {
            params.validate()?;
            params
        };
        let target = (kind, params);
        let running = (self.kind, self.params);
        if self.kind == GaitKind::Stand {
            self.pending = (target != running).then_some(target);
            return Ok(());
        }
        if target == running {
            if self.winding_down {
                self.cancel_wind_down();
            }
            return Ok(());
        }
        self.pending = Some(target);
        if !self.winding_down {
            self.winding_down = true;
            for i in 0..NUM_LEGS {
                if self.contact[i] {
                    self.mode[i] = Mode::Frozen;
                }
            }
        }
        Ok(())
    }

    /// Advances time by `dt` s (finite, >= 0), firing every touchdown, lift-off and gait switch
    /// inside the step in time order.
    pub fn advance(&mut self, dt: f64) -> Result<()> {
        check_dt(dt)?;
        self.switched = false;
        let mut remaining = dt;
        loop {
            self.settle();
            let next = self.time_to_next_clock_event();
            if next <= remaining + EVENT_TOLERANCE_S {
                self.pass_time(next);
                remaining = (remaining - next).max(0.0);
                self.fire_due_events();
            } else {
                self.pass_time(remaining);
                return Ok(());
            }
        }
    }

    /// Fills `out[k]` with the contact flags (SDK leg order) at time `now + k * dt`, as repeated
    /// `advance` calls would produce them with no further requests (pending switches included).
    /// `out[0]` is the current state. To sample interval midpoints instead, advance a copy of the
    /// scheduler by `dt / 2` first.
    pub fn predict_contacts(&self, dt: f64, out: &mut [[bool; NUM_LEGS]]) -> Result<()> {
        check_dt(dt)?;
        let mut sim = *self;
        for (k, slot) in out.iter_mut().enumerate() {
            if k > 0 {
                sim.advance(dt)?;
            }
            *slot = sim.contact;
        }
        Ok(())
    }

    /// True if any foot changed between stance and swing during the last `advance` (the MPC
    /// re-solves at every contact switch).
    pub fn contact_switch_since_last_advance(&self) -> bool {
        self.switched
    }

    /// Scheduled contact of every leg (SDK order), true = stance.
    pub fn contacts(&self) -> [bool; NUM_LEGS] {
        self.contact
    }

    /// The gait currently driving the clocks (`Stand` when standing).
    pub fn active_gait(&self) -> GaitKind {
        self.kind
    }

    /// Parameters of the active gait.
    pub fn active_params(&self) -> GaitParams {
        self.params
    }

    /// The requested gait not yet started, if any.
    pub fn pending_gait(&self) -> Option<GaitKind> {
        self.pending.map(|(k, _)| k)
    }

    /// Time advanced since construction, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Phase information of `leg`; see [`LegPhase`]. Stance timings are computed by running a
    /// copy of the scheduler forward, so they include pending switches.
    pub fn leg_phase(&self, leg: Leg) -> LegPhase {
        let i = leg.index();
        if !self.contact[i] {
            let p = &self.params;
            let swing = p.swing_duration_s();
            let phase = ((self.psi[i] - p.duty) / (1.0 - p.duty)).clamp(0.0, PHASE_MAX);
            return LegPhase {
                stance: false,
                phase,
                time_left_s: ((1.0 - self.psi[i]) * p.period_s).max(0.0),
                stance_duration_s: p.stance_duration_s(),
                swing_duration_s: swing,
            };
        }
        let (time_left_s, next_swing_s) = self.time_to_lift_off(i);
        let elapsed = self.elapsed_s[i];
        let stance_duration_s = elapsed + time_left_s;
        let phase = if stance_duration_s.is_finite() && stance_duration_s > 0.0 {
            (elapsed / stance_duration_s).clamp(0.0, PHASE_MAX)
        } else {
            0.0
        };
        LegPhase {
            stance: true,
            phase,
            time_left_s,
            stance_duration_s,
            swing_duration_s: next_swing_s,
        }
    }

    // ----- internals -----------------------------------------------------------------------

    /// Time until stance leg `i` lifts off and the duration of that swing, by simulating a copy;
    /// (INFINITY, 0) if it never lifts off.
    fn time_to_lift_off(&self, i: usize) -> (f64, f64) {
        let mut sim = *self;
        let mut t = 0.0;
        // Each iteration consumes at least one event; a lift-off is at most a few events away
        // (finish swings, start the gait, wait for the leg's slot), so this bound is never hit
        // unless the leg never lifts off.
        for _ in 0..64 {
            sim.settle();
            if !sim.contact[i] {
                return (t, sim.params.swing_duration_s());
            }
            let next = sim.time_to_next_clock_event();
            if !next.is_finite() {
                break;
            }
            sim.pass_time(next);
            t += next;
            sim.fire_due_events();
            if !sim.contact[i] {
                return (t, sim.params.swing_duration_s());
            }
        }
        (f64::INFINITY, 0.0)
    }

    /// Applies the instantaneous switches at the current time: start a pending gait from stand,
    /// or finish a wind-down once all feet are down.
    fn settle(&mut self) {
        let all_down = self.contact.iter().all(|&c| c);
        let ready = self.kind == GaitKind::Stand || (self.winding_down && all_down);
        if !ready {
            return;
        }
        match self.pending.take() {
            Some((GaitKind::Stand, _)) => self.enter_stand(),
            Some((kind, params)) => self.start_gait(kind, params),
            None => {
                if self.winding_down {
                    self.enter_stand();
                }
            }
        }
    }

    fn enter_stand(&mut self) {
        self.kind = GaitKind::Stand;
        self.params = GaitParams::default_for(GaitKind::Stand);
        self.mode = [Mode::Frozen; NUM_LEGS];
        self.winding_down = false;
    }

    /// Starts `kind` with all feet down: the longest-standing leg lifts off now.
    fn start_gait(&mut self, kind: GaitKind, params: GaitParams) {
        let mut first = 0;
        for i in 1..NUM_LEGS {
            if self.elapsed_s[i] > self.elapsed_s[first] {
                first = i;
            }
        }
        self.kind = kind;
        self.params = params;
        self.winding_down = false;
        let phase_tol = EVENT_TOLERANCE_S / params.period_s;
        for i in 0..NUM_LEGS {
            let psi = (params.offsets[first] - params.offsets[i] + params.duty).rem_euclid(1.0);
            if (psi - params.duty).abs() <= phase_tol {
                self.psi[i] = params.duty;
                self.mode[i] = Mode::Follow;
                self.set_contact(i, false);
            } else if psi < params.duty {
                self.psi[i] = psi;
                self.mode[i] = Mode::Follow;
            } else {
                self.psi[i] = psi;
                self.mode[i] = Mode::Held;
            }
        }
    }

    fn cancel_wind_down(&mut self) {
        self.winding_down = false;
        self.pending = None;
        for i in 0..NUM_LEGS {
            if self.mode[i] == Mode::Frozen {
                self.mode[i] = if self.psi[i] < self.params.duty {
                    Mode::Follow
                } else {
                    Mode::Held
                };
            }
        }
    }

    fn set_contact(&mut self, i: usize, stance: bool) {
        if self.contact[i] != stance {
            self.contact[i] = stance;
            self.elapsed_s[i] = 0.0;
            self.switched = true;
        }
    }

    /// Clock distance (in cycles) to the next boundary of leg `i`, or None if it has no event.
    fn phase_to_event(&self, i: usize) -> Option<f64> {
        match self.mode[i] {
            Mode::Frozen => None,
            Mode::Follow if self.contact[i] => Some(self.params.duty - self.psi[i]),
            Mode::Follow | Mode::Held => Some(1.0 - self.psi[i]),
        }
    }

    /// Time to the next clock event of any leg, s (INFINITY if none).
    fn time_to_next_clock_event(&self) -> f64 {
        if self.kind == GaitKind::Stand {
            return f64::INFINITY;
        }
        (0..NUM_LEGS)
            .filter_map(|i| self.phase_to_event(i))
            .map(|d| d.max(0.0) * self.params.period_s)
            .fold(f64::INFINITY, f64::min)
    }

    fn pass_time(&mut self, t: f64) {
        if t <= 0.0 {
            return;
        }
        self.time_s += t;
        for e in &mut self.elapsed_s {
            *e += t;
        }
        if self.kind == GaitKind::Stand {
            return;
        }
        let dpsi = t / self.params.period_s;
        for i in 0..NUM_LEGS {
            self.psi[i] += dpsi;
            if self.mode[i] == Mode::Frozen {
                self.psi[i] = self.psi[i].rem_euclid(1.0);
            }
        }
    }

    /// Fires the events of every leg that is at (within tolerance of) its boundary.
    fn fire_due_events(&mut self) {
        let phase_tol = EVENT_TOLERANCE_S / self.params.period_s;
        for i in 0..NUM_LEGS {
            match self.phase_to_event(i) {
                Some(d) if d <= phase_tol => {}
                _ => continue,
            }
            match self.mode[i] {
                Mode::Follow if self.contact[i] => {
                    self.psi[i] = self.params.duty;
                    self.set_contact(i, false);
                }
                Mode::Follow => {
                    self.psi[i] = 0.0;
                    self.set_contact(i, true);
                    if self.winding_down {
                        self.mode[i] = Mode::Frozen;
                    }
                }
                Mode::Held => {
                    self.psi[i] = 0.0;
                    self.mode[i] = if self.winding_down {
                        Mode::Frozen
                    } else {
                        Mode::Follow
                    };
                }
                Mode::Frozen => {}
            }
        }
    }
}

fn check_dt(dt: f64) -> Result<()> {
    check_finite("gait.dt", dt)?;
    if dt < 0.0 {
        return Err(Error::OutOfRange {
            field: "gait.dt",
            value: dt,
            min: 0.0,
            max: f64::INFINITY,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.002;

    fn trot() -> GaitParams {
        GaitParams::default_for(GaitKind::Trot)
    }
    fn walk() -> GaitParams {
        GaitParams::default_for(GaitKind::Walk)
    }

    /// Runs `n` ticks and records the contact flags after each.
    fn run(s: &mut GaitScheduler, n: usize, log: &mut Vec<[bool; 4]>) {
        for _ in 0..n {
            s.advance(DT).unwrap();
            log.push(s.contacts());
        }
    }

    /// Lengths (in ticks) of complete stance and swing segments of leg `i` in `log`.
    fn segments(log: &[[bool; 4]], i: usize) -> (Vec<usize>, Vec<usize>) {
        let (mut stance, mut swing) = (Vec::new(), Vec::new());
        let mut start = None;
        for k in 1..log.len() {
            if log[k][i] != log[k - 1][i] {
                if let Some(s0) = start {
                    let len = k - s0;
                    if log[k - 1][i] {
                        stance.push(len)
                    } else {
                        swing.push(len)
                    }
                }
                start = Some(k);
            }
        }
        (stance, swing)
    }

    #[test]
    fn defaults_validate_and_bad_params_name_the_field() {
        for kind in [
            GaitKind::Trot,
            GaitKind::Walk,
            GaitKind::Pace,
            GaitKind::Bound,
        ] {
            GaitParams::default_for(kind).validate().unwrap();
        }
        let mut p = trot();
        p.duty = 1.0;
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("gait.duty"));
        p = trot();
        p.period_s = 340.0;
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("gait.period_s"));
        p = trot();
        p.offsets[2] = 1.0;
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("gait.offsets"));
        let mut s = GaitScheduler::new();
        assert!(s.request(GaitKind::Trot, p).is_err());
        assert!(s.advance(f64::NAN).is_err() && s.advance(-1e-3).is_err());
    }

    #[test]
    fn stand_keeps_all_feet_down_with_open_ended_stance() {
        let mut s = GaitScheduler::new();
        let mut log = Vec::new();
        run(&mut s, 500, &mut log);
        assert!(log.iter().all(|c| c.iter().all(|&x| x)));
        let lp = s.leg_phase(Leg::RL);
        assert!(lp.stance && lp.time_left_s.is_infinite() && lp.phase == 0.0);
        assert!(!s.contact_switch_since_last_advance());
    }

    #[test]
    fn trot_respects_period_duty_and_pairs() {
        let mut s = GaitScheduler::new();
        s.request(GaitKind::Trot, trot()).unwrap();
        let mut log = Vec::new();
        run(&mut s, 3000, &mut log);
        // 0.17 s = 85 ticks of stance and of swing, for every leg.
        for i in 0..4 {
            let (stance, swing) = segments(&log, i);
            assert!(stance.len() > 10 && swing.len() > 10);
            assert!(stance.iter().all(|&n| n == 85), "leg {i} stance {stance:?}");
            assert!(swing.iter().all(|&n| n == 85), "leg {i} swing {swing:?}");
        }
        for c in &log {
            assert_eq!(c[0], c[3], "FR and RL in phase");
            assert_eq!(c[1], c[2], "FL and RR in phase");
        }
        // After the start, the diagonal pairs alternate.
        for c in &log[1..] {
            assert_ne!(c[0], c[1]);
        }
    }

    #[test]
    fn custom_period_and_duty_are_respected() {
        let mut s = GaitScheduler::new();
        let p = GaitParams {
            period_s: 0.5,
            duty: 0.6,
            ..trot()
        };
        s.request(GaitKind::Trot, p).unwrap();
        let mut log = Vec::new();
        run(&mut s, 3000, &mut log);
        for i in 0..4 {
            let (stance, swing) = segments(&log, i);
            assert!(stance.iter().all(|&n| n == 150), "{stance:?}");
            assert!(swing.iter().all(|&n| n == 100), "{swing:?}");
        }
    }

    #[test]
    fn stand_to_trot_first_swing_starts_from_four_leg_stance() {
        let mut s = GaitScheduler::new();
        let mut log = Vec::new();
        run(&mut s, 10, &mut log);
        s.request(GaitKind::Trot, trot()).unwrap();
        assert!(
            s.contacts().iter().all(|&c| c),
            "request alone changes nothing"
        );
        s.advance(DT).unwrap();
        assert!(s.contact_switch_since_last_advance());
        // FR (longest in stance, lowest index) and its diagonal partner RL lift off first.
        assert_eq!(s.contacts(), [false, true, true, false]);
    }

    #[test]
    fn walk_keeps_at_least_three_feet_down_and_swings_in_order() {
        let mut s = GaitScheduler::new();
        s.request(GaitKind::Walk, walk()).unwrap();
        // Start the log with the four-leg stance before the first advance.
        let mut log = vec![s.contacts()];
        run(&mut s, 4000, &mut log);
        s.request(GaitKind::Stand, walk()).unwrap();
        run(&mut s, 500, &mut log);
        for c in &log {
            assert!(c.iter().filter(|&&x| x).count() >= 3, "{c:?}");
        }
        // The first swing starts at the beginning of the first step (the gait starts when
        // `advance` is called), so it shows one sample fewer; measure from log[1] on.
        for i in 0..4 {
            let (stance, swing) = segments(&log[1..4000], i);
            assert!(swing.iter().all(|&n| n == 75), "swing 0.15 s: {swing:?}");
            assert!(
                stance.iter().all(|&n| n == 225),
                "stance 0.45 s: {stance:?}"
            );
        }
        // Swing order RL, FL, RR, FR: record which leg starts each swing.
        let mut order = Vec::new();
        for pair in log[..4000].windows(2) {
            order.extend((0..4).filter(|&i| pair[0][i] && !pair[1][i]));
        }
        let expected = [Leg::FR, Leg::RL, Leg::FL, Leg::RR].map(|l| l.index());
        for (n, &leg) in order.iter().enumerate() {
            assert_eq!(leg, expected[n % 4], "swing #{n}");
        }
        assert!(log.last().unwrap().iter().all(|&c| c));
    }

    /// Phase continuity check over one tick: `before` is the leg phase right before `advance`
    /// (after any request), `after` right after it.
    fn assert_no_phase_jump(leg: Leg, before: &LegPhase, after: &LegPhase, t: f64) {
        let tol = 1e-9;
        if before.stance == after.stance {
            if before.time_left_s.is_finite() && after.time_left_s.is_finite() {
                assert!(
                    (before.time_left_s - DT - after.time_left_s).abs() < tol,
                    "{leg:?} at {t}: time left {} -> {}",
                    before.time_left_s,
                    after.time_left_s
                );
            }
            if !before.stance {
                let expected = before.phase + DT / before.swing_duration_s;
                assert!(
                    (after.phase - expected).abs() < 1e-9,
                    "{leg:?} swing phase jump at {t}"
                );
            }
        } else {
            // A switch happens only where it was scheduled: at the end of the segment.
            assert!(
                before.time_left_s <= DT + tol,
                "{leg:?} at {t}: switched with {} s left (stance {})",
                before.time_left_s,
                before.stance
            );
        }
    }

    #[test]
    fn switching_stand_trot_walk_stand_never_jumps_phase() {
        let mut s = GaitScheduler::new();
        // Requests at awkward moments, including mid-swing and back-to-back.
        let script: [(usize, GaitKind); 7] = [
            (50, GaitKind::Trot),
            (437, GaitKind::Walk),
            (1301, GaitKind::Trot),
            (1340, GaitKind::Walk),
            (2777, GaitKind::Stand),
            (3100, GaitKind::Trot),
            (3555, GaitKind::Stand),
        ];
        let mut swings_completed = [0; 4];
        for tick in 0..4500 {
            for &(at, kind) in &script {
                if at == tick {
                    s.request(kind, GaitParams::default_for(kind)).unwrap();
                }
            }
            let before = Leg::ALL.map(|l| s.leg_phase(l));
            s.advance(DT).unwrap();
            let after = Leg::ALL.map(|l| s.leg_phase(l));
            for leg in Leg::ALL {
                let i = leg.index();
                assert_no_phase_jump(leg, &before[i], &after[i], s.time_s());
                if !before[i].stance && after[i].stance {
                    swings_completed[i] += 1;
                }
            }
            // Never fewer than two feet down in these gaits.
            assert!(s.contacts().iter().filter(|&&c| c).count() >= 2);
        }
        assert!(
            swings_completed.iter().all(|&n| n > 10),
            "{swings_completed:?}"
        );
        assert_eq!(s.active_gait(), GaitKind::Stand);
        assert!(s.contacts().iter().all(|&c| c));
    }

    #[test]
    fn period_change_within_trot_is_seamless() {
        let mut s = GaitScheduler::new();
        s.request(GaitKind::Trot, trot()).unwrap();
        let mut log = Vec::new();
        run(&mut s, 300, &mut log);
        let faster = GaitParams {
            period_s: 0.3,
            ..trot()
        };
        s.request(GaitKind::Trot, faster).unwrap();
        run(&mut s, 2000, &mut log);
        // Never four feet down for more than the switching instant: pairs keep alternating.
        for c in &log[1..] {
            assert_ne!(c[0], c[1]);
        }
        let (_, swing) = segments(&log[600..], 0);
        assert!(swing.iter().all(|&n| n == 75), "{swing:?}");
    }

    #[test]
    fn rerequesting_running_gait_cancels_the_wind_down() {
        let mut s = GaitScheduler::new();
        s.request(GaitKind::Trot, trot()).unwrap();
        let mut log = Vec::new();
        run(&mut s, 120, &mut log);
        s.request(GaitKind::Stand, trot()).unwrap();
        assert_eq!(s.pending_gait(), Some(GaitKind::Stand));
        run(&mut s, 10, &mut log);
        s.request(GaitKind::Trot, trot()).unwrap();
        assert_eq!(s.pending_gait(), None);
        run(&mut s, 1000, &mut log);
        assert_eq!(s.active_gait(), GaitKind::Trot);
        let (_, swing) = segments(&log[300..], 0);
        assert!(!swing.is_empty() && swing.iter().all(|&n| n == 85));
    }

    #[test]
    fn predicted_contacts_equal_realised_ones_including_pending_switches() {
        let dt_mpc = 17.0 * DT;
        let mut s = GaitScheduler::new();
        let script: [(usize, GaitKind); 4] = [
            (20, GaitKind::Trot),
            (700, GaitKind::Walk),
            (2100, GaitKind::Pace),
            (2900, GaitKind::Stand),
        ];
        let mut horizon = [[false; 4]; 12];
        let mut compared = 0;
        for tick in 0..3600 {
            for &(at, kind) in &script {
                if at == tick {
                    s.request(kind, GaitParams::default_for(kind)).unwrap();
                }
            }
            if tick % 13 == 0 {
                s.predict_contacts(dt_mpc, &mut horizon).unwrap();
                let mut sim = s;
                for (k, predicted) in horizon.iter().enumerate() {
                    assert_eq!(*predicted, sim.contacts(), "tick {tick} step {k}");
                    for _ in 0..17 {
                        sim.advance(DT).unwrap();
                    }
                    compared += 1;
                }
            }
            s.advance(DT).unwrap();
        }
        assert!(compared > 3000);
    }

    #[test]
    fn switch_flag_marks_exactly_the_ticks_with_contact_changes() {
        let mut s = GaitScheduler::new();
        s.request(GaitKind::Walk, walk()).unwrap();
        let mut prev = s.contacts();
        let mut flagged = 0;
        for _ in 0..2000 {
            s.advance(DT).unwrap();
            let changed = s.contacts() != prev;
            assert_eq!(changed, s.contact_switch_since_last_advance());
            flagged += changed as usize;
            prev = s.contacts();
        }
        assert!(flagged > 20);
    }

    #[test]
    fn leg_phase_reports_progress_and_durations() {
        let mut s = GaitScheduler::new();
        s.request(GaitKind::Trot, trot()).unwrap();
        for _ in 0..(85 * 4 + 20) {
            s.advance(DT).unwrap();
        }
        for leg in Leg::ALL {
            let lp = s.leg_phase(leg);
            assert!((0.0..1.0).contains(&lp.phase));
            assert!((lp.stance_duration_s - 0.17).abs() < 1e-9, "{leg:?} {lp:?}");
            assert!((lp.swing_duration_s - 0.17).abs() < 1e-9);
            let segment = if lp.stance {
                lp.stance_duration_s
            } else {
                lp.swing_duration_s
            };
            assert!((lp.phase * segment + lp.time_left_s - segment).abs() < 1e-9);
            assert!((lp.phase - 20.0 / 85.0).abs() < 1e-9);
        }
    }

    #[test]
    fn per_tick_calls_do_not_allocate() {
        let mut s = GaitScheduler::new();
        s.request(GaitKind::Trot, trot()).unwrap();
        let mut horizon = [[false; 4]; 10];
        let info = allocation_counter::measure(|| {
            for k in 0..2000 {
                if k == 900 {
                    s.request(GaitKind::Walk, walk()).unwrap();
                }
                s.advance(DT).unwrap();
                for leg in Leg::ALL {
                    std::hint::black_box(s.leg_phase(leg));
                }
                s.predict_contacts(0.034, &mut horizon).unwrap();
                std::hint::black_box(s.contact_switch_since_last_advance());
            }
        });
        assert_eq!(info.count_total, 0);
    }
}
