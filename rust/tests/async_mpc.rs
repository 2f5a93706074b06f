//! Asynchronous MPC execution seen from outside the crate: the tick makes no heap allocation
//! after warm-up (clarabel's per-solve allocation happens on the solver thread, and the counter
//! counts the tick's thread only), and the deterministic latency mode is bit-reproducible.

#[path = "../../benches/common/standing_robot.rs"]
mod standing_robot;

use std::time::{Duration, Instant};

use nalgebra::Vector3;
use proprio_safe::controller::{Controller, ControllerConfig, MotorOutput, MpcExecution};

fn controller(execution: MpcExecution, latency: Option<u32>) -> Controller {
    let cfg = ControllerConfig {
        mpc_execution: execution,
        mpc_latency_ticks: latency,
        ..ControllerConfig::default()
    };
    let mut c = Controller::new(cfg).unwrap();
    let s0 = standing_robot::sensors(0);
    c.reset(Vector3::new(0.0, 0.0, 0.285), s0.quaternion, &s0.q)
        .unwrap();
    c
}

/// Warm-up paced at the control period until the worker has returned a few solutions.
fn warm_up(c: &mut Controller, ticks: u64) {
    let cmd = standing_robot::trot();
    let t0 = Instant::now();
    for k in 0..ticks {
        c.step(&standing_robot::sensors(k), &cmd, None).unwrap();
        std::thread::sleep(Duration::from_millis(1));
    }
    while c.status().mpc_solves < 10 {
        assert!(t0.elapsed() < Duration::from_secs(60), "no solutions");
        c.step(&standing_robot::sensors(ticks), &cmd, None).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn assert_no_allocation(c: &mut Controller, from: u64, ticks: u64, pace: bool) {
    let cmd = standing_robot::trot();
    let problems_before = c.status().mpc_problems;
    for k in from..from + ticks {
        let sensors = standing_robot::sensors(k);
        let info = allocation_counter::measure(|| {
            c.step(&sensors, &cmd, None).unwrap();
        });
        assert_eq!(info.count_total, 0, "tick {k} allocated");
        if pace {
            std::thread::sleep(Duration::from_micros(500));
        }
    }
    // Ticks that hand a problem over were among them.
    assert!(c.status().mpc_problems - problems_before > ticks / 10);
}

#[test]
fn async_real_time_tick_makes_no_heap_allocation_after_warm_up() {
    let mut c = controller(MpcExecution::Async, None);
    warm_up(&mut c, 300);
    let solves = c.status().mpc_solves;
    assert_no_allocation(&mut c, 300, 1500, true);
    // Solutions kept arriving and being taken during the measured ticks.
    assert!(c.status().mpc_solves > solves + 5);
}

#[test]
fn async_deterministic_tick_makes_no_heap_allocation_after_warm_up() {
    let mut c = controller(MpcExecution::Async, Some(3));
    warm_up(&mut c, 300);
    assert_no_allocation(&mut c, 300, 1500, false);
}

fn motor_outputs(execution: MpcExecution, latency: Option<u32>, ticks: u64) -> Vec<MotorOutput> {
    let mut c = controller(execution, latency);
    let cmd = standing_robot::trot();
    (0..ticks)
        .map(|k| *c.step(&standing_robot::sensors(k), &cmd, None).unwrap())
        .collect()
}

#[test]
fn async_with_latency_gives_bit_identical_motor_commands_run_twice() {
    let a = motor_outputs(MpcExecution::Async, Some(4), 1500);
    let b = motor_outputs(MpcExecution::Async, Some(4), 1500);
    assert!(a == b);
    // And the same as solving inline with the same latency.
    let s = motor_outputs(MpcExecution::Sync, Some(4), 1500);
    assert!(a == s);
}

#[test]
fn sync_latency_zero_gives_the_motor_commands_of_the_default_sync_mode() {
    let a = motor_outputs(MpcExecution::Sync, None, 1500);
    let b = motor_outputs(MpcExecution::Sync, Some(0), 1500);
    assert!(a == b);
}
