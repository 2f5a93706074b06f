//! An MPC solution as the tick applies it: the force plan of the whole horizon, tied to the
//! tick whose state it was computed from, and the rule that picks this tick's forces from it.
//!
//! A solution computed from the state of tick `t0` is applied at tick `t` from the horizon
//! step k = floor((t - t0) dt / mpc.dt) whose time matches the time elapsed since that state.
//! Legs the gait has in swing now get no force. The step is used when its planned stance set
//! equals the gait's current one; otherwise (the plan has run past its horizon, or the gait and
//! the plan disagree about which feet are down) the forces come from a [`Fallback`]:
//! - [`Fallback::LastGood`]: another step of the same plan whose stance set equals the current
//!   one: step k + 1 first (the plan samples the schedule at step starts, so a switch that came
//!   during step k is planned from step k + 1 on), else the latest step j <= min(k, N - 1);
//! - [`Fallback::EqualLoad`]: no such step, or no usable solution at all: m g shared equally by
//!   the stance legs, vertical in the world, clamped into the support-plane friction pyramid
//!   and the normal-force bounds (the MPC's own no-solution fallback).

use nalgebra::{SVector, Vector3};

use crate::mpc::{Fallback, MpcConfig, MpcOutput, MpcStatus, GRAVITY};
use crate::plane::Plane;
use crate::robot::NUM_LEGS;

/// Tolerance of the step index against rounding of elapsed time / mpc.dt (s / s).
const STEP_EPS: f64 = 1e-9;

/// One MPC solution, in buffers preallocated for a horizon of N steps.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Tick whose base state the problem was built from.
    pub built_tick: u64,
    /// Hand-over number of the problem (increasing; identifies it between threads).
    pub seq: u64,
    /// World-frame forces per horizon step and leg, N (`MpcOutput::force_plan`).
    pub force_plan: Vec<[Vector3<f64>; NUM_LEGS]>,
    /// The contact schedule the problem assumed, per horizon step (true = stance).
    pub contact: Vec<[bool; NUM_LEGS]>,
    /// Solver status; a solution that is not [`MpcStatus::is_solution`] is never applied.
    pub status: MpcStatus,
    /// Some CBF row had to be relaxed.
    pub relaxed: bool,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Solved from the predicted active set (`MpcOutput::from_active_set`).
    pub from_active_set: bool,
    /// Wall time of the solve, s.
    pub solve_time_s: f64,
    /// Predicted state x_1 [rpy, p_com, omega, v_com].
    pub x_pred0: SVector<f64, 12>,
}

impl Solution {
    /// An empty (not solved) solution for a horizon of `n` steps.
    pub fn new(n: usize) -> Self {
        Self {
            built_tick: 0,
            seq: 0,
            force_plan: vec![[Vector3::zeros(); NUM_LEGS]; n],
            contact: vec![[true; NUM_LEGS]; n],
            status: MpcStatus::NotSolved,
            relaxed: false,
            iterations: 0,
            from_active_set: false,
            solve_time_s: 0.0,
            x_pred0: SVector::zeros(),
        }
    }

    /// True when the forces come from a solution of this problem.
    pub fn usable(&self) -> bool {
        self.status.is_solution()
    }

    /// Copies the result of a solve of a problem with contact schedule `contact`. No heap
    /// allocation (the buffers keep their length N).
    pub fn fill_from(
        &mut self,
        out: &MpcOutput,
        contact: &[[bool; NUM_LEGS]],
        tick: u64,
        seq: u64,
    ) {
        self.built_tick = tick;
        self.seq = seq;
        self.force_plan.clone_from(&out.force_plan);
        self.contact.clear();
        self.contact.extend_from_slice(contact);
        self.status = out.status;
        self.relaxed = out.relaxed;
        self.iterations = out.iterations;
        self.from_active_set = out.from_active_set;
        self.solve_time_s = out.solve_time_s;
        self.x_pred0 = out.predicted.first().copied().unwrap_or_default();
    }

    /// Marks the solution failed without a solver result (the worker returned an error or
    /// panicked): `solver` names why, the fallback is what the tick will use instead.
    pub fn fill_failed(&mut self, solver: &'static str, has_plan: bool, tick: u64, seq: u64) {
        self.built_tick = tick;
        self.seq = seq;
        let fallback = if has_plan {
            Fallback::LastGood
        } else {
            Fallback::EqualLoad
        };
        self.status = MpcStatus::Failed { solver, fallback };
        self.relaxed = false;
        self.iterations = 0;
        self.from_active_set = false;
        self.solve_time_s = 0.0;
    }

    /// Copies `other` into `self` without allocating.
    pub fn copy_from(&mut self, other: &Solution) {
        self.built_tick = other.built_tick;
        self.seq = other.seq;
        self.force_plan.clone_from(&other.force_plan);
        self.contact.clone_from(&other.contact);
        self.status = other.status;
        self.relaxed = other.relaxed;
        self.iterations = other.iterations;
        self.from_active_set = other.from_active_set;
        self.solve_time_s = other.solve_time_s;
        self.x_pred0 = other.x_pred0;
    }
}

/// Where this tick's forces came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Applied {
    /// Step k of the newest usable solution, the one matching the elapsed time.
    Step(usize),
    /// A fallback; `stale` when the solution had run past its horizon (k >= N).
    Fallback { fallback: Fallback, stale: bool },
}

/// What the standing-force fallback needs.
#[derive(Debug, Clone, Copy)]
pub struct StandingLoad {
    pub mass: f64,
    pub mu: f64,
    pub f_min: f64,
    pub f_max: f64,
}

impl StandingLoad {
    pub fn of(cfg: &MpcConfig) -> Self {
        Self {
            mass: cfg.mass,
            mu: cfg.mu,
            f_min: cfg.f_min,
            f_max: cfg.f_max,
        }
    }

    /// m g shared by the stance legs, vertical in the world, clamped into the plane-frame
    /// friction pyramid and normal bounds; zero on swing legs.
    pub fn forces(&self, stance: &[bool; NUM_LEGS], plane: &Plane) -> [Vector3<f64>; NUM_LEGS] {
        let n_stance = stance.iter().filter(|&&s| s).count().max(1);
        let r = plane.rotation();
        let weight = Vector3::new(0.0, 0.0, self.mass * GRAVITY / n_stance as f64);
        let fp = r.transpose() * weight;
        let fn_ = fp.z.clamp(self.f_min, self.f_max);
        let lim = self.mu * fn_;
        let f = r * Vector3::new(fp.x.clamp(-lim, lim), fp.y.clamp(-lim, lim), fn_);
        stance.map(|on| if on { f } else { Vector3::zeros() })
    }
}

/// The horizon step matching `ticks` control periods of `dt` s since the solution's state.
pub fn horizon_step(ticks: u64, dt: f64, mpc_dt: f64) -> usize {
    ((ticks as f64 * dt / mpc_dt) + STEP_EPS).floor() as usize
}

/// The timing and fallback parameters of [`PlanRules::select`].
#[derive(Debug, Clone, Copy)]
pub struct PlanRules {
    /// Control period, s.
    pub dt: f64,
    /// MPC step, s.
    pub mpc_dt: f64,
    pub load: StandingLoad,
}

impl PlanRules {
    /// Rules for a control period `dt` (s) and the MPC `cfg`.
    pub fn new(dt: f64, cfg: &MpcConfig) -> Self {
        Self {
            dt,
            mpc_dt: cfg.dt,
            load: StandingLoad::of(cfg),
        }
    }

    /// This tick's forces from `solution` (None or not usable: no solution yet) given the
    /// gait's current `stance` (see the module doc for the rule). `tick` is the current tick.
    pub fn select(
        &self,
        solution: Option<&Solution>,
        tick: u64,
        stance: &[bool; NUM_LEGS],
        plane: &Plane,
        forces: &mut [Vector3<f64>; NUM_LEGS],
    ) -> Applied {
        select_forces(self, solution, tick, stance, plane, forces)
    }
}

fn select_forces(
    rules: &PlanRules,
    solution: Option<&Solution>,
    tick: u64,
    stance: &[bool; NUM_LEGS],
    plane: &Plane,
    forces: &mut [Vector3<f64>; NUM_LEGS],
) -> Applied {
    let load = &rules.load;
    let equal_load = |forces: &mut [Vector3<f64>; NUM_LEGS], stale| {
        *forces = load.forces(stance, plane);
        Applied::Fallback {
            fallback: Fallback::EqualLoad,
            stale,
        }
    };
    let Some(sol) = solution.filter(|s| s.usable() && !s.force_plan.is_empty()) else {
        return equal_load(forces, false);
    };
    let n = sol.force_plan.len().min(sol.contact.len());
    let k = horizon_step(tick.saturating_sub(sol.built_tick), rules.dt, rules.mpc_dt);
    let stale = k >= n;
    let take = |forces: &mut [Vector3<f64>; NUM_LEGS], j: usize| {
        for (i, f) in forces.iter_mut().enumerate() {
            *f = if stance[i] {
                sol.force_plan[j][i]
            } else {
                Vector3::zeros()
            };
        }
    };
    if !stale && sol.contact[k] == *stance {
        take(forces, k);
        return Applied::Step(k);
    }
    let next = Some(k + 1).filter(|&j| j < n);
    let earlier = (0..=k.min(n - 1)).rev();
    match next
        .into_iter()
        .chain(earlier)
        .find(|&j| sol.contact[j] == *stance)
    {
        Some(j) => {
            take(forces, j);
            Applied::Fallback {
                fallback: Fallback::LastGood,
                stale,
            }
        }
        None => equal_load(forces, stale),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.002;
    const MPC_DT: f64 = 0.034;

    /// A trot-like plan of 10 steps built at tick 100: FR+RL in stance for steps 0-4, FL+RR
    /// for 5-9; force of leg i at step k = (k, i, 30 + k).
    fn known_plan() -> Solution {
        let mut s = Solution::new(10);
        s.built_tick = 100;
        s.status = MpcStatus::Solved;
        for k in 0..10 {
            let a = k < 5;
            s.contact[k] = [a, !a, !a, a];
            for i in 0..NUM_LEGS {
                s.force_plan[k][i] = if s.contact[k][i] {
                    Vector3::new(k as f64, i as f64, 30.0 + k as f64)
                } else {
                    Vector3::zeros()
                };
            }
        }
        s
    }

    fn rules() -> PlanRules {
        PlanRules {
            dt: DT,
            mpc_dt: MPC_DT,
            load: StandingLoad {
                mass: 12.0,
                mu: 0.5,
                f_min: 0.0,
                f_max: 150.0,
            },
        }
    }

    #[test]
    fn a_late_solution_is_applied_at_the_step_of_the_elapsed_time() {
        let plan = known_plan();
        let plane = Plane::default();
        let mut f = [Vector3::zeros(); NUM_LEGS];
        // 17 ticks of 2 ms = one 34 ms step: ticks 100..117 -> k = 0, 117..134 -> k = 1, ...
        for (tick, k) in [(100, 0), (116, 0), (117, 1), (150, 2), (151, 3), (184, 4)] {
            let stance = plan.contact[k];
            let applied = rules().select(Some(&plan), tick, &stance, &plane, &mut f);
            assert_eq!(applied, Applied::Step(k), "tick {tick}");
            assert_eq!(f, plan.force_plan[k], "tick {tick}");
        }
        // Step 5 (elapsed exactly 5 steps, 85 ticks) is the other diagonal pair.
        let stance = plan.contact[5];
        let applied = rules().select(Some(&plan), 185, &stance, &plane, &mut f);
        assert_eq!(applied, Applied::Step(5));
        assert_eq!(f, plan.force_plan[5]);
    }

    #[test]
    fn a_leg_the_gait_swings_gets_no_force_and_a_mismatch_uses_the_latest_matching_step() {
        let plan = known_plan();
        let plane = Plane::default();
        let mut f = [Vector3::zeros(); NUM_LEGS];
        // At k = 6 the plan has FL+RR down but the gait still FR+RL: latest matching step 4.
        let stance = [true, false, false, true];
        let applied = rules().select(Some(&plan), 100 + 6 * 17, &stance, &plane, &mut f);
        assert_eq!(
            applied,
            Applied::Fallback {
                fallback: Fallback::LastGood,
                stale: false
            }
        );
        assert_eq!(f, plan.force_plan[4]);
        // Only FR down now (RL lifted early): FR keeps no planned force -> equal load on FR.
        let stance = [true, false, false, false];
        let applied = rules().select(Some(&plan), 100, &stance, &plane, &mut f);
        assert_eq!(
            applied,
            Applied::Fallback {
                fallback: Fallback::EqualLoad,
                stale: false
            }
        );
        assert!((f[0].z - 12.0 * GRAVITY).abs() < 1e-9);
        assert_eq!(f[3], Vector3::zeros());
    }

    #[test]
    fn a_switch_during_step_k_uses_the_plans_next_step() {
        let plan = known_plan();
        let plane = Plane::default();
        let mut f = [Vector3::zeros(); NUM_LEGS];
        // k = 4 (FR+RL planned) but the gait already switched to FL+RR: step 5.
        let stance = plan.contact[5];
        let applied = rules().select(Some(&plan), 100 + 4 * 17 + 5, &stance, &plane, &mut f);
        assert_eq!(
            applied,
            Applied::Fallback {
                fallback: Fallback::LastGood,
                stale: false
            }
        );
        assert_eq!(f, plan.force_plan[5]);
    }

    #[test]
    fn a_solution_older_than_its_horizon_falls_back_to_its_last_matching_step() {
        let plan = known_plan();
        let plane = Plane::default();
        let mut f = [Vector3::zeros(); NUM_LEGS];
        let stance = plan.contact[9];
        let applied = rules().select(Some(&plan), 100 + 10 * 17, &stance, &plane, &mut f);
        assert_eq!(
            applied,
            Applied::Fallback {
                fallback: Fallback::LastGood,
                stale: true
            }
        );
        assert_eq!(f, plan.force_plan[9]);
    }

    #[test]
    fn no_usable_solution_shares_the_weight_on_the_support_plane() {
        let mut plan = known_plan();
        plan.status = MpcStatus::Failed {
            solver: "MaxIterations",
            fallback: Fallback::EqualLoad,
        };
        let a = 0.2f64;
        let plane =
            Plane::through_point(&Vector3::zeros(), &Vector3::new(-a.sin(), 0.0, a.cos())).unwrap();
        let mut f = [Vector3::zeros(); NUM_LEGS];
        let stance = [true; NUM_LEGS];
        let applied = rules().select(Some(&plan), 100, &stance, &plane, &mut f);
        assert!(matches!(
            applied,
            Applied::Fallback {
                fallback: Fallback::EqualLoad,
                ..
            }
        ));
        let total: Vector3<f64> = f.iter().sum();
        assert!((total - Vector3::new(0.0, 0.0, 12.0 * GRAVITY)).norm() < 1e-9);
    }
}
