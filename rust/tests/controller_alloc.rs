//! The controller tick makes no heap allocation after warm-up, except clarabel's fixed
//! per-solve allocation on ticks that re-solve the MPC (counted with a counting allocator).

#[path = "../../benches/common/standing_robot.rs"]
mod standing_robot;

use nalgebra::Vector3;
use proprio_safe::controller::{Controller, ControllerConfig, MpcExecution};

/// Allocations clarabel 0.11.1 makes per solve() (its timer tree).
const CLARABEL_ALLOCATIONS_PER_SOLVE: u64 = 1;

#[test]
fn controller_tick_allocates_only_clarabels_fixed_amount_per_solve() {
    check_allocations(ControllerConfig::default());
}

#[test]
fn sync_tick_with_latency_allocates_only_clarabels_fixed_amount_per_solve() {
    // Solutions held back 20 ticks wait in the preallocated ring (two or three at a time).
    check_allocations(ControllerConfig {
        mpc_execution: MpcExecution::Sync,
        mpc_latency_ticks: Some(20),
        ..ControllerConfig::default()
    });
}

fn check_allocations(cfg: ControllerConfig) {
    let mut c = Controller::new(cfg).unwrap();
    let s0 = standing_robot::sensors(0);
    c.reset(Vector3::new(0.0, 0.0, 0.285), s0.quaternion, &s0.q)
        .unwrap();
    let cmd = standing_robot::trot();
    // Warm-up: gait start, first solves, clarabel's timer tree.
    for k in 0..500 {
        c.step(&standing_robot::sensors(k), &cmd, None).unwrap();
    }
    let (mut solve_ticks, mut other_ticks) = (0, 0);
    for k in 500..2500 {
        let sensors = standing_robot::sensors(k);
        let solves_before = c.status().mpc_solves;
        let info = allocation_counter::measure(|| {
            c.step(&sensors, &cmd, None).unwrap();
        });
        let solved = c.status().mpc_solves - solves_before;
        assert_eq!(
            info.count_total,
            solved * CLARABEL_ALLOCATIONS_PER_SOLVE,
            "tick {k}: {solved} solves"
        );
        assert_eq!(info.count_current, 0, "tick {k} leaked");
        if solved > 0 {
            solve_ticks += 1;
        } else {
            other_ticks += 1;
        }
    }
    // Both kinds of tick were exercised.
    assert!(
        solve_ticks > 100 && other_ticks > 1000,
        "{solve_ticks} / {other_ticks}"
    );
}
