//! The per-leg state of the swing clearance in the control loop: when to sweep a swing again,
//! and how fast its apex may follow the result.
//!
//! A swing is swept at lift-off, every [`RECHECK_TICKS`] ticks after (its target moves a little
//! every tick), and at once when the map gains a step ([`ClearedSwings::recheck_all`]). Between
//! sweeps the apex moves towards the last result by at most [`APEX_RATE_M_PER_TICK`], so a
//! raise mid-swing moves the swing command by small steps. The cost per tick is therefore at
//! most one sweep per swinging leg, and one in ten ticks on average.

use nalgebra::Vector3;

use crate::error::Result;
use crate::robot::NUM_LEGS;
use crate::terrain::TerrainMap;

use super::clearance::{clear_swing, target_on_map, ClearanceOutcome, ClearanceParams};
use super::edges::off_edges;
use super::SwingTrajectory;

/// Ticks between two sweeps of the same swing.
pub const RECHECK_TICKS: u32 = 10;
/// Largest change of a swing's apex per tick, m (2.5 m/s at 500 Hz).
pub const APEX_RATE_M_PER_TICK: f64 = 0.005;

/// What one tick's clearance did for one leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ClearedTick {
    /// This swing's apex was raised for the first time.
    pub first_raise: bool,
    /// This swing took the safe action (highest apex) for the first time.
    pub first_fallback: bool,
    /// Ball-triangle casts computed this tick.
    pub casts: u32,
}

/// Clearance state of the four legs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClearedSwings {
    params: ClearanceParams,
    nominal_apex: f64,
    foot_radius: f64,
    wanted: [f64; NUM_LEGS],
    age: [u32; NUM_LEGS],
    raised: [bool; NUM_LEGS],
    fell_back: [bool; NUM_LEGS],
}

impl ClearedSwings {
    /// State for swings of `nominal_apex` (m) with a foot ball of `foot_radius` (m).
    pub fn new(params: ClearanceParams, nominal_apex: f64, foot_radius: f64) -> Self {
        Self {
            params,
            nominal_apex,
            foot_radius,
            wanted: [nominal_apex; NUM_LEGS],
            age: [RECHECK_TICKS; NUM_LEGS],
            raised: [false; NUM_LEGS],
            fell_back: [false; NUM_LEGS],
        }
    }

    /// Whether the terrain check runs (a margin above 0).
    pub fn enabled(&self) -> bool {
        self.params.margin_m > 0.0
    }

    /// A new swing of leg `i` starts: it is swept on its first tick.
    pub fn start(&mut self, i: usize) {
        self.wanted[i] = self.nominal_apex;
        self.age[i] = RECHECK_TICKS;
        self.raised[i] = false;
        self.fell_back[i] = false;
    }

    /// The map changed under the swings: every leg is swept on its next tick.
    pub fn recheck_all(&mut self) {
        self.age = [RECHECK_TICKS; NUM_LEGS];
    }

    /// One tick of leg `i`'s swing `traj` towards the planned `target` (world, m): the target
    /// moved off the mapped step edges ([`off_edges`]) and lifted onto the mapped ground, a
    /// sweep when due, and the apex moved towards its result.
    /// With the check off the target is set unchanged and the apex stays nominal.
    pub fn update(
        &mut self,
        i: usize,
        traj: &mut SwingTrajectory,
        map: &TerrainMap,
        target: Vector3<f64>,
    ) -> Result<ClearedTick> {
        let mut out = ClearedTick::default();
        if !self.enabled() {
            traj.set_target(target)?;
            return Ok(out);
        }
        let ahead = (target - traj.start()).xy();
        let target = off_edges(map, target, &ahead);
        traj.set_target(target_on_map(map, target, self.foot_radius))?;
        if self.age[i] >= RECHECK_TICKS {
            self.age[i] = 0;
            let c = clear_swing(map, traj, self.nominal_apex, self.foot_radius, &self.params);
            out.casts = c.casts;
            self.wanted[i] = c.apex_height;
            match c.outcome {
                ClearanceOutcome::Raised if !self.raised[i] => {
                    self.raised[i] = true;
                    out.first_raise = true;
                }
                ClearanceOutcome::Fallback if !self.fell_back[i] => {
                    self.fell_back[i] = true;
                    out.first_fallback = true;
                }
                _ => {}
            }
        }
        self.age[i] += 1;
        let now = traj.apex_height();
        let step = (self.wanted[i] - now).clamp(-APEX_RATE_M_PER_TICK, APEX_RATE_M_PER_TICK);
        traj.set_apex_height(now + step)?;
        Ok(out)
    }
}
