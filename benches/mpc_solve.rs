//! Benchmark: MPC update + solve (N = 10, all CBF rows active) over varied seeded instances.
//! Prints a table and writes JSON (default target/bench/mpc_solve.json, or `--json PATH`).
//! Options: `--instances K` (default 2000). Settings: the default config, tol 1e-6, max_iter 25.

#[path = "common/mpc_instances.rs"]
mod mpc_instances;

use std::time::Instant;

/// `struct timespec` of Linux x86-64 / aarch64.
#[repr(C)]
struct Timespec {
    tv_sec: i64,
    tv_nsec: i64,
}

extern "C" {
    fn clock_gettime(clock: i32, ts: *mut Timespec) -> i32;
}

/// CPU time of this thread, s. Unlike wall time it excludes the time other processes on the
/// shared machine hold the core, so its percentiles are stable from run to run.
fn thread_cpu_time() -> f64 {
    const CLOCK_THREAD_CPUTIME_ID: i32 = 3;
    let mut ts = Timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec into the valid pointer we pass.
    let rc = unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime failed");
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

use proprio_safe::mpc::{Mpc, MpcConfig};

/// Percentiles of one timing series, ms.
struct Timing {
    median: f64,
    p99: f64,
    max: f64,
}

impl Timing {
    fn of(mut samples: Vec<f64>) -> Self {
        samples.sort_by(f64::total_cmp);
        let at = |p: f64| samples[((samples.len() - 1) as f64 * p).round() as usize];
        Timing {
            median: at(0.5),
            p99: at(0.99),
            max: at(1.0),
        }
    }
    fn json(&self) -> String {
        format!(
            "{{\"median_ms\": {:.6}, \"p99_ms\": {:.6}, \"max_ms\": {:.6}}}",
            self.median, self.p99, self.max
        )
    }
}

struct Stats {
    label: String,
    cfg: MpcConfig,
    instances: usize,
    wall: Timing,
    cpu: Timing,
    mean_iterations: f64,
    max_iterations: u32,
    failed: usize,
    relaxed: usize,
}

fn run(label: &str, cfg: MpcConfig, instances: usize) -> Stats {
    let mut mpc = Mpc::new(cfg.clone()).expect("valid config");
    let dt = mpc.config().dt;
    let (mut wall, mut cpu) = (Vec::with_capacity(instances), Vec::with_capacity(instances));
    let (mut iters, mut max_iter, mut failed, mut relaxed) = (0u64, 0u32, 0usize, 0usize);
    // Warm-up (page faults, timer tree creation) outside the measurement.
    for seed in 0..20 {
        mpc_instances::fill_instance(1_000_000 + seed, mpc.input_mut(), dt);
        mpc.solve().expect("valid instance");
    }
    for seed in 0..instances as u64 {
        mpc_instances::fill_instance(seed, mpc.input_mut(), dt);
        let (t0, c0) = (Instant::now(), thread_cpu_time());
        let out = mpc.solve().expect("valid instance");
        cpu.push((thread_cpu_time() - c0) * 1e3);
        wall.push(t0.elapsed().as_secs_f64() * 1e3);
        iters += u64::from(out.iterations);
        max_iter = max_iter.max(out.iterations);
        failed += usize::from(!out.status.is_solution());
        relaxed += usize::from(out.relaxed);
    }
    Stats {
        label: label.to_string(),
        cfg,
        instances,
        wall: Timing::of(wall),
        cpu: Timing::of(cpu),
        mean_iterations: iters as f64 / instances as f64,
        max_iterations: max_iter,
        failed,
        relaxed,
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let json_path = arg("--json").unwrap_or_else(|| "target/bench/mpc_solve.json".to_string());
    let instances: usize = arg("--instances").map_or(2000, |s| s.parse().expect("--instances"));
    let base = MpcConfig::default();
    let settings = [
        ("default", base.clone()),
        (
            "tol 1e-6",
            MpcConfig {
                tol: 1e-6,
                ..base.clone()
            },
        ),
        (
            "max_iter 25",
            MpcConfig {
                max_iter: 25,
                ..base.clone()
            },
        ),
    ];
    let results: Vec<Stats> = settings
        .into_iter()
        .map(|(label, cfg)| run(label, cfg, instances))
        .collect();

    println!("MPC update + solve, N = 10, 290 variables, 580 rows, all CBF rows active");
    println!("(wall and thread-CPU time per solve, ms; {instances} seeded instances)");
    println!(
        "{:<12} {:>7} {:>9} {:>8} {:>8} {:>9} {:>8} {:>8} {:>9} {:>8} {:>7} {:>8}",
        "setting",
        "tol",
        "wall med",
        "wall p99",
        "wall max",
        "cpu med",
        "cpu p99",
        "cpu max",
        "mean iter",
        "max iter",
        "failed",
        "relaxed"
    );
    for s in &results {
        println!(
            "{:<12} {:>7.0e} {:>9.3} {:>8.3} {:>8.3} {:>9.3} {:>8.3} {:>8.3} {:>9.2} {:>8} {:>7} {:>8}",
            s.label,
            s.cfg.tol,
            s.wall.median,
            s.wall.p99,
            s.wall.max,
            s.cpu.median,
            s.cpu.p99,
            s.cpu.max,
            s.mean_iterations,
            s.max_iterations,
            s.failed,
            s.relaxed
        );
    }
    let rows: Vec<String> = results
        .iter()
        .map(|s| {
            format!(
                "    {{\"setting\": \"{}\", \"tol\": {:e}, \"max_iter\": {}, \"instances\": {}, \
                 \"wall\": {}, \"cpu\": {}, \"mean_iterations\": {:.3}, \
                 \"max_iterations\": {}, \"failed\": {}, \"relaxed\": {}}}",
                s.label,
                s.cfg.tol,
                s.cfg.max_iter,
                s.instances,
                s.wall.json(),
                s.cpu.json(),
                s.mean_iterations,
                s.max_iterations,
                s.failed,
                s.relaxed
            )
        })
        .collect();
    let json = format!(
        "{{\n  \"benchmark\": \"mpc_solve\",\n  \"horizon\": 10,\n  \"results\": [\n{}\n  ]\n}}\n",
        rows.join(",\n")
    );
    if let Some(dir) = std::path::Path::new(&json_path).parent() {
        std::fs::create_dir_all(dir).expect("create JSON directory");
    }
    std::fs::write(&json_path, json).expect("write JSON");
    println!("wrote {json_path}");
}
