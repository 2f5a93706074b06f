//! Benchmark: one controller tick (estimator + gait + footholds + swing + leg torques), split
//! into ticks without an MPC solve and ticks with one. Open loop on standing-robot readings.
//! Prints a table and writes JSON (default target/bench/controller_tick.json, or `--json PATH`).
//! Option: `--ticks K` (default 20000).

#[path = "common/standing_robot.rs"]
mod standing_robot;

use std::time::Instant;

use nalgebra::Vector3;
use proprio_safe::controller::{Controller, ControllerConfig};

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

fn arg(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn main() {
    let ticks: u64 = arg("--ticks").and_then(|v| v.parse().ok()).unwrap_or(20000);
    let json_path =
        arg("--json").unwrap_or_else(|| "target/bench/controller_tick.json".to_string());
    let mut c = Controller::new(ControllerConfig::default()).expect("controller");
    let s0 = standing_robot::sensors(0);
    c.reset(Vector3::new(0.0, 0.0, 0.285), s0.quaternion, &s0.q)
        .expect("reset");
    let cmd = standing_robot::trot();
    for k in 0..1000 {
        c.step(&standing_robot::sensors(k), &cmd, None)
            .expect("warm-up tick");
    }
    let (mut plain, mut solving) = (Vec::new(), Vec::new());
    for k in 1000..1000 + ticks {
        let sensors = standing_robot::sensors(k);
        let before = c.status().mpc_solves;
        let t0 = Instant::now();
        let out = c.step(&sensors, &cmd, None).expect("tick");
        std::hint::black_box(out);
        let us = t0.elapsed().as_secs_f64() * 1e6;
        if c.status().mpc_solves > before {
            solving.push(us);
        } else {
            plain.push(us);
        }
    }
    plain.sort_by(f64::total_cmp);
    solving.sort_by(f64::total_cmp);
    println!("controller tick (estimate state source, trot), {ticks} ticks");
    println!(
        "{:<24} {:>8} {:>10} {:>10} {:>10}",
        "tick kind", "count", "median us", "p99 us", "max us"
    );
    let mut rows = Vec::new();
    for (name, v) in [("without MPC solve", &plain), ("with MPC solve", &solving)] {
        let (m, p, x) = (
            percentile(v, 0.5),
            percentile(v, 0.99),
            v.last().copied().unwrap_or(f64::NAN),
        );
        println!("{name:<24} {:>8} {m:>10.2} {p:>10.2} {x:>10.2}", v.len());
        rows.push(format!(
            "{{\"kind\": \"{name}\", \"count\": {}, \"median_us\": {m:.3}, \"p99_us\": {p:.3}, \"max_us\": {x:.3}}}",
            v.len()
        ));
    }
    println!("target: tick without MPC solve <= 20 us median");
    let json = format!(
        "{{\"bench\": \"controller_tick\", \"ticks\": {ticks}, \"rows\": [{}]}}\n",
        rows.join(", ")
    );
    if let Some(dir) = std::path::Path::new(&json_path).parent() {
        std::fs::create_dir_all(dir).expect("create JSON directory");
    }
    std::fs::write(&json_path, json).expect("write JSON");
    println!("wrote {json_path}");
}
