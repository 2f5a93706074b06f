//! Benchmark: one controller tick (estimator + gait + footholds + swing + leg torques), open
//! loop on standing-robot readings, trotting.
//! - sync (the default): ticks without an MPC solve and ticks with one (the solve is inline);
//! - async real time (`mpc.execution = async`, no latency), ticks paced at the 2 ms control
//!   period: ticks that hand a problem to the solver thread and the others; neither includes
//!   the solve. Also the age of the applied solution and the fallback / drop counters.
//!
//! Prints a table and writes JSON (default target/bench/controller_tick.json, or `--json PATH`).
//! Options: `--ticks K` (sync ticks, default 20000), `--async-ticks K` (default 5000, paced:
//! 2 ms each).

#[path = "common/standing_robot.rs"]
mod standing_robot;
#[path = "common/stats_args.rs"]
mod stats_args;

use stats_args::{arg, percentile};
use std::time::{Duration, Instant};

use nalgebra::Vector3;
use proprio_safe::controller::{Controller, ControllerConfig, MpcExecution};

/// Tick times (us) of ticks that built an MPC problem and of the others, plus the ages (ms) of
/// the applied solutions. `pace`: start a tick every 2 ms (real time) instead of back to back.
struct Run {
    other: Vec<f64>,
    problem: Vec<f64>,
    age_ms: Vec<f64>,
    controller: Controller,
}

fn measure(cfg: ControllerConfig, ticks: u64, pace: bool) -> Run {
    let dt = Duration::from_secs_f64(cfg.dt);
    let mut c = Controller::new(cfg).expect("controller");
    let s0 = standing_robot::sensors(0);
    c.reset(Vector3::new(0.0, 0.0, 0.285), s0.quaternion, &s0.q)
        .expect("reset");
    let cmd = standing_robot::trot();
    let (mut other, mut problem, mut age_ms) = (Vec::new(), Vec::new(), Vec::new());
    let mut next = Instant::now();
    for k in 0..1000 + ticks {
        if pace {
            while Instant::now() < next {
                std::thread::sleep(Duration::from_micros(50));
            }
            next += dt;
        }
        let sensors = standing_robot::sensors(k);
        let before = c.status().mpc_problems;
        let t0 = Instant::now();
        let out = c.step(&sensors, &cmd, None).expect("tick");
        std::hint::black_box(out);
        let us = t0.elapsed().as_secs_f64() * 1e6;
        if k < 1000 {
            continue;
        }
        if c.status().mpc_problems > before {
            problem.push(us);
        } else {
            other.push(us);
        }
        if let Some(a) = c.status().mpc_solution_age_s {
            age_ms.push(a * 1e3);
        }
    }
    for v in [&mut other, &mut problem, &mut age_ms] {
        v.sort_by(f64::total_cmp);
    }
    Run {
        other,
        problem,
        age_ms,
        controller: c,
    }
}

fn main() {
    let ticks: u64 = arg("--ticks").and_then(|v| v.parse().ok()).unwrap_or(20000);
    let async_ticks: u64 = arg("--async-ticks")
        .and_then(|v| v.parse().ok())
        .unwrap_or(5000);
    let json_path =
        arg("--json").unwrap_or_else(|| "target/bench/controller_tick.json".to_string());
    let sync = measure(ControllerConfig::default(), ticks, false);
    let async_cfg = ControllerConfig {
        mpc_execution: MpcExecution::Async,
        mpc_latency_ticks: None,
        ..ControllerConfig::default()
    };
    let asy = measure(async_cfg, async_ticks, true);

    println!("controller tick (estimate state source, trot)");
    println!(
        "{:<34} {:>8} {:>10} {:>10} {:>10}",
        "tick kind", "count", "median us", "p99 us", "max us"
    );
    let mut rows = Vec::new();
    for (name, v) in [
        ("without MPC solve", &sync.other),
        ("with MPC solve", &sync.problem),
        ("async: no hand-over", &asy.other),
        ("async: hands a problem over", &asy.problem),
    ] {
        let (m, p, x) = (
            percentile(v, 0.5),
            percentile(v, 0.99),
            v.last().copied().unwrap_or(f64::NAN),
        );
        println!("{name:<34} {:>8} {m:>10.2} {p:>10.2} {x:>10.2}", v.len());
        rows.push(format!(
            "{{\"kind\": \"{name}\", \"count\": {}, \"median_us\": {m:.3}, \"p99_us\": {p:.3}, \"max_us\": {x:.3}}}",
            v.len()
        ));
    }
    let st = asy.controller.status();
    let (age50, age99) = (percentile(&asy.age_ms, 0.5), percentile(&asy.age_ms, 0.99));
    println!(
        "async real time ({async_ticks} ticks paced at 2 ms): applied solution age median {age50:.1} ms, \
         p99 {age99:.1} ms; problems {}, solves {}, dropped {}, fallback ticks {}, stale ticks {}",
        st.mpc_problems,
        st.mpc_solves,
        st.mpc_dropped_problems,
        st.mpc_fallback_count,
        st.mpc_stale_count
    );
    println!("target: tick without MPC solve <= 20 us median");
    let json = format!(
        "{{\"bench\": \"controller_tick\", \"ticks\": {ticks}, \"async_ticks\": {async_ticks}, \
         \"rows\": [{}], \"async\": {{\"age_median_ms\": {age50:.3}, \"age_p99_ms\": {age99:.3}, \
         \"problems\": {}, \"solves\": {}, \"dropped\": {}, \"fallback_ticks\": {}, \"stale_ticks\": {}}}}}\n",
        rows.join(", "),
        st.mpc_problems,
        st.mpc_solves,
        st.mpc_dropped_problems,
        st.mpc_fallback_count,
        st.mpc_stale_count
    );
    if let Some(dir) = std::path::Path::new(&json_path).parent() {
        std::fs::create_dir_all(dir).expect("create JSON directory");
    }
    std::fs::write(&json_path, json).expect("write JSON");
    println!("wrote {json_path}");
}
