//! Diagnostics of the controller, refreshed every tick (copied out by the bindings).

use nalgebra::{SVector, Vector3};

use crate::mpc::{Fallback, MpcStatus};
use crate::plane::Plane;
use crate::robot::NUM_LEGS;
use crate::terrain::Hazard;

use super::config::StateSource;

/// What the last tick did, and counters since reset.
#[derive(Debug, Clone, Copy)]
pub struct ControllerStatus {
    /// Where the base state came from.
    pub state_source: StateSource,
    /// Ticks since reset.
    pub tick: u64,
    /// Base position used by the tick (trunk origin, world), m.
    pub base_position: Vector3<f64>,
    /// Base velocity used by the tick, world, m/s.
    pub base_velocity: Vector3<f64>,
    /// Roll, pitch, yaw used by the tick, rad.
    pub rpy: Vector3<f64>,
    /// Support plane used by the tick.
    pub plane: Plane,
    /// Scheduled contacts after the tick.
    pub contacts: [bool; NUM_LEGS],
    /// Legs the estimator was told the controller swings in this tick (the previous tick's
    /// schedule); a replay of the LowState stream needs them to reproduce the estimates.
    pub scheduled_swing: [bool; NUM_LEGS],
    /// Ground reaction forces the tick applied (from the MPC's force plan or a fallback),
    /// world, N.
    pub forces: [Vector3<f64>; NUM_LEGS],
    /// MPC solves since reset.
    pub mpc_solves: u64,
    /// Solves whose CBF rows had to be relaxed.
    pub qp_relaxed_count: u64,
    /// Solves that returned no solution (forces from the documented fallback).
    pub mpc_failures: u64,
    /// Solves answered from the predicted active set without the interior-point method.
    pub mpc_active_set_solves: u64,
    /// Wall time of the last solve, s.
    pub last_solve_time_s: f64,
    /// Interior-point iterations of the last solve.
    pub last_iterations: u32,
    /// Solver status of the last solve.
    pub last_mpc_status: MpcStatus,
    /// MPC initial state of the last solve [rpy, p_com, omega, v_com].
    pub mpc_x0: SVector<f64, 12>,
    /// MPC reference of the first horizon step of the last solve.
    pub mpc_x_ref0: SVector<f64, 12>,
    /// MPC prediction of the first horizon step of the last solve.
    pub mpc_x_pred0: SVector<f64, 12>,
    /// Disturbance observer: unmodelled linear acceleration, world, m/s^2.
    pub disturbance_linear: Vector3<f64>,
    /// Disturbance observer: unmodelled angular acceleration, world, rad/s^2.
    pub disturbance_angular: Vector3<f64>,
    /// Estimator: trunk position, world, m (reported whatever the state source).
    pub estimate_position: Vector3<f64>,
    /// Estimator: trunk velocity, world, m/s.
    pub estimate_velocity: Vector3<f64>,
    /// Estimator: support plane.
    pub estimate_plane: Plane,
    /// Estimator: contact probability per leg.
    pub contact_prob: [f64; NUM_LEGS],
    /// Estimator: contact decision per leg.
    pub contact_estimate: [bool; NUM_LEGS],
    /// Estimator: map cells used by the support-plane fit.
    pub plane_cells: usize,
    /// Estimator: stale (repeated) IMU samples since construction.
    pub stale_imu_samples: u64,
    /// Estimator: ticks on which the ground near some foot lay below the support plane past the
    /// gate (foot-height rows weakened; `estimator::plane_misfit`), since construction.
    pub plane_misfit_ticks: u64,
    /// LowStates identical to the previous tick's (a lost packet handed on again), since
    /// construction.
    pub repeated_states: u64,
    /// Foot-force calibrations on the stand (known weight, four still feet) since construction.
    pub force_calibrations: u64,
    /// Current foot-force offsets per leg, sensor units (learnt in the air and on the stand).
    pub force_offsets: [f64; NUM_LEGS],
    /// Current relative foot-force gains per leg (1: nominal), from the stand.
    pub force_gains: [f64; NUM_LEGS],
    /// Hazard found by the last search (None: none found or search off).
    pub hazard: Option<Hazard>,
    /// MPC solves with an active hazard (global CBF rows on).
    pub hazard_solves: u64,
    /// Motor torques that exceeded the motor limit and were saturated to it, count.
    pub torque_saturations: u64,
    /// MPC problems built (solved inline, or handed to the solver thread).
    pub mpc_problems: u64,
    /// Problems whose solution was never applied because a newer one superseded it first
    /// (replaced before the solver thread started it, or its result overwritten before a tick
    /// took it). Real-time asynchronous mode only.
    pub mpc_dropped_problems: u64,
    /// Ticks whose newest solution was older than its horizon (k >= N).
    pub mpc_stale_count: u64,
    /// Ticks whose forces came from a fallback instead of the newest solution's step k.
    pub mpc_fallback_count: u64,
    /// Horizon step k the tick applied (None: a fallback).
    pub mpc_applied_step: Option<usize>,
    /// The fallback the tick used (None: step k of the newest solution).
    pub mpc_fallback: Option<Fallback>,
    /// Age of the applied solution: time since the state it was computed from, s (None: no
    /// solution applied, the equal-load fallback).
    pub mpc_solution_age_s: Option<f64>,
    /// Time the tick waited for the solver thread (deterministic latency mode), s.
    pub mpc_wait_time_s: f64,
    /// Ticks whose trunk was at or below the support plane (a state outside the model, e.g.
    /// walked off a plateau side the map never held): counted, never an error.
    pub trunk_below_plane_ticks: u64,
    /// Leg-ticks whose planned foothold was unusable (trunk at or below the plane, no
    /// reachable point, non-finite): the leg kept its foot where it was (steps in place).
    pub foothold_fallbacks: u64,
    /// Stances whose foot found no ground where the plane said it was, nor within the step-down
    /// depth below it (a drop never mapped): the cells ahead were marked as drops for the
    /// hazard search and the leg recovered onto known ground.
    pub ground_misses: u64,
    /// Stance feet that showed the first sign of missing ground and probed down (the cells
    /// ahead provisionally drops): each ends as a step found, a drop (`ground_misses`) or at
    /// lift-off.
    pub ground_probes: u64,
    /// Probes that found ground clearly below the expected one (a step down the map never
    /// held) and wrote it into the map.
    pub steps_down_found: u64,
    /// Leg-ticks whose planned foothold lay on a drop cell and was moved back onto the known
    /// side.
    pub footholds_off_drops: u64,
    /// Swings whose apex the clearance raised over the mapped terrain.
    pub swing_raises: u64,
    /// Swings that took the clearance's safe action (the highest apex): the map could not be
    /// cleared within it.
    pub swing_clearance_fallbacks: u64,
    /// Swing feet that touched a step early and wrote it into the map.
    pub step_touchdowns: u64,
    /// Ball-triangle casts of the swing clearance since reset (its cost).
    pub swing_casts: u64,
}

impl ControllerStatus {
    /// Zeroed counters.
    pub fn new(state_source: StateSource) -> Self {
        Self {
            state_source,
            tick: 0,
            base_position: Vector3::zeros(),
            base_velocity: Vector3::zeros(),
            rpy: Vector3::zeros(),
            plane: Plane::default(),
            contacts: [true; NUM_LEGS],
            scheduled_swing: [false; NUM_LEGS],
            forces: [Vector3::zeros(); NUM_LEGS],
            mpc_solves: 0,
            qp_relaxed_count: 0,
            mpc_failures: 0,
            mpc_active_set_solves: 0,
            last_solve_time_s: 0.0,
            last_iterations: 0,
            last_mpc_status: MpcStatus::NotSolved,
            mpc_x0: SVector::zeros(),
            mpc_x_ref0: SVector::zeros(),
            mpc_x_pred0: SVector::zeros(),
            disturbance_linear: Vector3::zeros(),
            disturbance_angular: Vector3::zeros(),
            estimate_position: Vector3::zeros(),
            estimate_velocity: Vector3::zeros(),
            estimate_plane: Plane::default(),
            contact_prob: [0.0; NUM_LEGS],
            contact_estimate: [true; NUM_LEGS],
            plane_cells: 0,
            stale_imu_samples: 0,
            plane_misfit_ticks: 0,
            repeated_states: 0,
            force_calibrations: 0,
            force_offsets: [0.0; NUM_LEGS],
            force_gains: [1.0; NUM_LEGS],
            hazard: None,
            hazard_solves: 0,
            torque_saturations: 0,
            mpc_problems: 0,
            mpc_dropped_problems: 0,
            mpc_stale_count: 0,
            mpc_fallback_count: 0,
            mpc_applied_step: None,
            mpc_fallback: None,
            mpc_solution_age_s: None,
            mpc_wait_time_s: 0.0,
            trunk_below_plane_ticks: 0,
            foothold_fallbacks: 0,
            ground_misses: 0,
            ground_probes: 0,
            steps_down_found: 0,
            footholds_off_drops: 0,
            swing_raises: 0,
            swing_clearance_fallbacks: 0,
            step_touchdowns: 0,
            swing_casts: 0,
        }
    }
}
