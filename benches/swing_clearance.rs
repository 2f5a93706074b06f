//! Benchmark: the swing clearance (rust/src/swing/clearance.rs).
//! - one `clear_swing` call (margin 0.03 m, the stairs experiment's) on three maps: flat ground
//!   (nominal swing kept), a 0.10 m step the swing must be raised over (bisection), and a 0.5 m
//!   wall (the safe action);
//! - one `off_edges` call on the 0.10 m step: a touchdown 2 cm past the nose (moved onto the
//!   tread) and one on the middle of the tread (kept);
//! - the controller tick without an MPC solve (standing-robot readings, trot) with the stairs
//!   walks' clearance (0.03 m), with the widest one (0.1 m: the flat map enters every sweep) and
//!   with the check off (the default), run in interleaved blocks so that the machine's load
//!   affects all three alike.
//!
//! Prints a table and writes JSON (default target/bench/swing_clearance.json, or `--json PATH`).
//! Options: `--calls K` (clear_swing calls per map, default 2000), `--ticks K` (counted ticks per
//! configuration, default 6000).

#[path = "common/standing_robot.rs"]
mod standing_robot;
#[path = "common/stats_args.rs"]
mod stats_args;

use stats_args::{arg, percentile};
use std::time::Instant;

use nalgebra::{Vector2, Vector3};
use proprio_safe::controller::{Controller, ControllerConfig};
use proprio_safe::swing::clearance::{clear_swing, ClearanceParams};
use proprio_safe::swing::edges::off_edges;
use proprio_safe::swing::{SwingTrajectory, DEFAULT_APEX_HEIGHT_M};
use proprio_safe::terrain::{CellIndex, MapConfig, TerrainMap};

const R: f64 = 0.02;

/// Known ground over x, y in [-1, 1]: `height(x)` at each cell centre.
fn map_of(height: impl Fn(f64) -> f64) -> TerrainMap {
    let mut m = TerrainMap::new(&MapConfig::default()).expect("map");
    let r = m.resolution();
    for iy in -20..20 {
        for ix in -20..20 {
            m.set(CellIndex { ix, iy }, height((ix as f64 + 0.5) * r), 1.0);
        }
    }
    m
}

struct Row {
    name: &'static str,
    us: Vec<f64>,
    casts: f64,
}

fn json_row(r: &Row) -> String {
    format!(
        "{{\"name\": \"{}\", \"count\": {}, \"median_us\": {:.3}, \"p99_us\": {:.3}, \"max_us\": {:.3}, \"casts_per_call\": {:.2}}}",
        r.name,
        r.us.len(),
        percentile(&r.us, 0.5),
        percentile(&r.us, 0.99),
        r.us.last().copied().unwrap_or(f64::NAN),
        r.casts
    )
}

fn bench_calls(calls: usize) -> Vec<Row> {
    // The key's default (0) turns the check off: measure the margin the stairs walks use.
    let params = ClearanceParams { margin_m: 0.03 };
    let cases: [(&'static str, TerrainMap, f64, f64); 3] = [
        ("clear_swing: flat (kept)", map_of(|_| 0.0), 0.0, 0.25),
        (
            "clear_swing: 0.10 m step (raised)",
            map_of(|x| if x < 0.1 { 0.0 } else { 0.10 }),
            0.035,
            0.30,
        ),
        (
            "clear_swing: 0.5 m wall (safe action)",
            map_of(|x| if (0.1..0.2).contains(&x) { 0.5 } else { 0.0 }),
            0.0,
            0.30,
        ),
    ];
    let mut rows = Vec::new();
    for (name, map, x0, x1) in cases {
        let z1 = map.height_at(x1, 0.1).unwrap_or(0.0) + R;
        let tr = SwingTrajectory::new(
            Vector3::new(x0, 0.1, R),
            Vector3::new(x1, 0.1, z1),
            DEFAULT_APEX_HEIGHT_M,
        )
        .expect("trajectory");
        let mut us = Vec::with_capacity(calls);
        let mut casts = 0u64;
        for _ in 0..calls {
            let t0 = Instant::now();
            let c = clear_swing(&map, &tr, DEFAULT_APEX_HEIGHT_M, R, &params);
            us.push(t0.elapsed().as_secs_f64() * 1e6);
            casts += u64::from(std::hint::black_box(c).casts);
        }
        us.sort_by(f64::total_cmp);
        rows.push(Row {
            name,
            us,
            casts: casts as f64 / calls as f64,
        });
    }
    let step = map_of(|x| if x < 0.1 { 0.0 } else { 0.10 });
    for (name, x) in [
        ("off_edges: on the nose (moved)", 0.12),
        ("off_edges: mid-tread (kept)", 0.3),
    ] {
        let target = Vector3::new(x, 0.1, 0.12);
        let mut us = Vec::with_capacity(calls);
        for _ in 0..calls {
            let t0 = Instant::now();
            std::hint::black_box(off_edges(&step, target, &Vector2::x()));
            us.push(t0.elapsed().as_secs_f64() * 1e6);
        }
        us.sort_by(f64::total_cmp);
        rows.push(Row {
            name,
            us,
            casts: 0.0,
        });
    }
    rows
}

fn bench_ticks(ticks: u64) -> Vec<Row> {
    let names = [
        "tick: clearance 0.03 m (stairs)",
        "tick: clearance 0.1 m (widest)",
        "tick: clearance off",
    ];
    let margins = [0.03, 0.1, 0.0];
    let mut controllers: Vec<Controller> = margins
        .iter()
        .map(|&m| {
            let mut cfg = ControllerConfig::default();
            cfg.clearance.margin_m = m;
            let mut c = Controller::new(cfg).expect("controller");
            let s0 = standing_robot::sensors(0);
            c.reset(Vector3::new(0.0, 0.0, 0.285), s0.quaternion, &s0.q)
                .expect("reset");
            c
        })
        .collect();
    let cmd = standing_robot::trot();
    let mut us: Vec<Vec<f64>> = vec![Vec::new(); 3];
    let mut casts_at_start = [0u64; 3];
    let block = 500;
    let mut k = 0u64;
    while k < 1000 + ticks {
        for (i, c) in controllers.iter_mut().enumerate() {
            if k == 1000 {
                casts_at_start[i] = c.status().swing_casts;
            }
            for j in k..k + block {
                let sensors = standing_robot::sensors(j);
                let before = c.status().mpc_problems;
                let t0 = Instant::now();
                std::hint::black_box(c.step(&sensors, &cmd, None).expect("tick"));
                let t = t0.elapsed().as_secs_f64() * 1e6;
                if j >= 1000 && c.status().mpc_problems == before {
                    us[i].push(t);
                }
            }
        }
        k += block;
    }
    let mut rows = Vec::new();
    for (i, (name, mut v)) in names.into_iter().zip(us).enumerate() {
        v.sort_by(f64::total_cmp);
        let casts = (controllers[i].status().swing_casts - casts_at_start[i]) as f64 / ticks as f64;
        rows.push(Row { name, us: v, casts });
    }
    rows
}

fn main() {
    let calls: usize = arg("--calls").and_then(|v| v.parse().ok()).unwrap_or(2000);
    let ticks: u64 = arg("--ticks").and_then(|v| v.parse().ok()).unwrap_or(6000);
    let json_path =
        arg("--json").unwrap_or_else(|| "target/bench/swing_clearance.json".to_string());
    let mut rows = bench_calls(calls);
    rows.extend(bench_ticks(ticks));
    println!("swing clearance (casts: per call, or per tick for the tick rows)");
    println!(
        "{:<40} {:>8} {:>10} {:>10} {:>10} {:>8}",
        "case", "count", "median us", "p99 us", "max us", "casts"
    );
    for r in &rows {
        println!(
            "{:<40} {:>8} {:>10.2} {:>10.2} {:>10.2} {:>8.2}",
            r.name,
            r.us.len(),
            percentile(&r.us, 0.5),
            percentile(&r.us, 0.99),
            r.us.last().copied().unwrap_or(f64::NAN),
            r.casts
        );
    }
    let body: Vec<String> = rows.iter().map(json_row).collect();
    let json = format!("{{\"rows\": [\n  {}\n]}}\n", body.join(",\n  "));
    if let Some(dir) = std::path::Path::new(&json_path).parent() {
        let _ = std::fs::create_dir_all(dir);
    }
    match std::fs::write(&json_path, json) {
        Ok(()) => println!("wrote {json_path}"),
        Err(e) => eprintln!("could not write {json_path}: {e}"),
    }
}
