//! Benchmark: the per-tick cost of the missing-ground detection (controller::missing_ground),
//! open loop on standing-robot readings, trotting, state from a supplied base:
//! - global CBF off: the detection does not run (the reference);
//! - detection on, every stance foot loaded on the plane (the usual tick);
//! - detection on, the front feet reading no force below the plane (probes, drops confirmed,
//!   recoveries: the worst case).
//!
//! The three controllers are stepped in interleaved blocks of 100 ticks, so the loaded machine
//! affects them alike; only ticks without an MPC problem are timed (a solve dwarfs the rest).
//! Prints a table and writes JSON (default target/bench/missing_ground.json, or `--json PATH`).
//! Option: `--ticks K` (timed ticks per case, default 20000).

#[path = "common/standing_robot.rs"]
mod standing_robot;
#[path = "common/stats_args.rs"]
mod stats_args;

use stats_args::{arg, percentile};
use std::time::Instant;

use nalgebra::{Rotation3, Vector3};
use proprio_safe::controller::{
    Controller, ControllerConfig, SensorInput, StateSource, SuppliedBaseState,
};
use proprio_safe::plane::Plane;
use proprio_safe::robot::{foot_position, Leg, FOOT_RADIUS};

struct Case {
    name: &'static str,
    controller: Controller,
    sensors: SensorInput,
    base: SuppliedBaseState,
    times: Vec<f64>,
}

fn controller(global_cbf: bool) -> Controller {
    let mut cfg = ControllerConfig {
        state_source: StateSource::Truth,
        ..ControllerConfig::default()
    };
    cfg.mpc.cbf.global_enabled = global_cbf;
    let mut c = Controller::new(cfg).expect("controller");
    let s0 = standing_robot::sensors(0);
    c.reset(Vector3::new(0.0, 0.0, 0.285), s0.quaternion, &s0.q)
        .expect("reset");
    c
}

fn main() {
    let ticks: usize = arg("--ticks").and_then(|v| v.parse().ok()).unwrap_or(20000);
    let json_path = arg("--json").unwrap_or_else(|| "target/bench/missing_ground.json".to_string());
    let flat = SuppliedBaseState {
        position: Vector3::new(0.0, 0.0, 0.285),
        quaternion: [1.0, 0.0, 0.0, 0.0],
        velocity: Vector3::new(0.3, 0.0, 0.0),
        omega_body: Vector3::zeros(),
        plane: Plane::flat(0.0),
    };
    // Pitched nose down 0.2 rad with the rear feet on the plane: the front feet ~7 cm below.
    let pitch = 0.2_f64;
    let mut low = standing_robot::sensors(0);
    low.foot_force = [0.0, 0.0, 32.0, 32.0];
    let mut over = SuppliedBaseState {
        position: Vector3::new(0.0, 0.0, 0.185),
        quaternion: [(0.5 * pitch).cos(), 0.0, (0.5 * pitch).sin(), 0.0],
        ..flat
    };
    let rot = Rotation3::from_axis_angle(&Vector3::y_axis(), pitch);
    let rear = over.position + rot * foot_position(Leg::RR, &low.leg_q(2));
    over.plane = Plane::flat(rear.z - FOOT_RADIUS);
    let standing = standing_robot::sensors(0);
    let mut cases = [
        Case {
            name: "global CBF off (no detection)",
            controller: controller(false),
            sensors: standing,
            base: flat,
            times: Vec::new(),
        },
        Case {
            name: "detection, feet loaded",
            controller: controller(true),
            sensors: standing,
            base: flat,
            times: Vec::new(),
        },
        Case {
            name: "detection, front feet without force",
            controller: controller(true),
            sensors: low,
            base: over,
            times: Vec::new(),
        },
    ];
    let cmd = standing_robot::trot();
    for case in cases.iter_mut() {
        for k in 0..500 {
            let s = standing_robot::sensors(k);
            case.controller
                .step(&s, &cmd, Some(&flat))
                .expect("warm-up");
        }
    }
    while cases.iter().any(|c| c.times.len() < ticks) {
        for case in cases.iter_mut() {
            for _ in 0..100 {
                let before = case.controller.status().mpc_problems;
                let t0 = Instant::now();
                let out = case
                    .controller
                    .step(&case.sensors, &cmd, Some(&case.base))
                    .expect("tick");
                std::hint::black_box(out);
                let us = t0.elapsed().as_secs_f64() * 1e6;
                if case.controller.status().mpc_problems == before {
                    case.times.push(us);
                }
            }
        }
    }
    println!("controller tick without MPC problem (truth state source, trot): missing ground");
    println!(
        "{:<38} {:>8} {:>10} {:>10} {:>8} {:>8}",
        "case", "count", "median us", "p99 us", "probes", "drops"
    );
    let mut rows = Vec::new();
    for case in cases.iter_mut() {
        case.times.sort_by(f64::total_cmp);
        let (m, p) = (percentile(&case.times, 0.5), percentile(&case.times, 0.99));
        let st = case.controller.status();
        println!(
            "{:<38} {:>8} {m:>10.2} {p:>10.2} {:>8} {:>8}",
            case.name,
            case.times.len(),
            st.ground_probes,
            st.ground_misses
        );
        rows.push(format!(
            "{{\"case\": \"{}\", \"count\": {}, \"median_us\": {m:.3}, \"p99_us\": {p:.3}, \
             \"ground_probes\": {}, \"ground_misses\": {}}}",
            case.name,
            case.times.len(),
            st.ground_probes,
            st.ground_misses
        ));
    }
    let json = format!(
        "{{\"bench\": \"missing_ground\", \"ticks\": {ticks}, \"rows\": [{}]}}\n",
        rows.join(", ")
    );
    if let Some(dir) = std::path::Path::new(&json_path).parent() {
        std::fs::create_dir_all(dir).expect("create JSON directory");
    }
    std::fs::write(&json_path, json).expect("write JSON");
    println!("wrote {json_path}");
}
