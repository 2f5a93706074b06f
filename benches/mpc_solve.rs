//! Benchmark: MPC update + solve (N = 10) of the full (the d103821 formulation), sparse and
//! condensed formulations, with and without the predicted active set (`mpc.active_set`), side by
//! side on the same seeded instances (each instance is solved by every case in turn, so machine
//! load hits all alike), for four instance sets: hazard and slope given, slope only (the
//! controller always gives the slope), neither, and a receding-horizon sequence (a trot re-solved
//! every 16 ms, solved in order as the controller does, where the active set of the last solve is
//! a good guess; on the unrelated random instances it rarely is). Prints tables and writes JSON
//! (default target/bench/mpc_solve.json, or `--json PATH`).
//!
//! Options: `--instances K` (default 2000). `--callgrind FORMULATION` ("full", "sparse" or
//! "condensed") with `--cbf both|slope|none|receding` (default both) and `--active-set on|off`
//! (default off): solve K instances once to build every pattern, then K more through
//! `measured_solve` only (for `benches/callgrind_mpc.sh`, which counts the instructions of that
//! function).

#[path = "common/mpc_instances.rs"]
mod mpc_instances;

use std::time::Instant;

use proprio_safe::mpc::{Mpc, MpcConfig, MpcFormulation};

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

/// The one solve callgrind counts (not inlined, so that its name survives).
#[inline(never)]
fn measured_solve(mpc: &mut Mpc) -> u32 {
    mpc.solve().expect("valid instance").iterations
}

/// Percentiles of one timing series, ms.
struct Timing {
    median: f64,
    p90: f64,
    p99: f64,
    max: f64,
}

impl Timing {
    fn of(mut samples: Vec<f64>) -> Self {
        samples.sort_by(f64::total_cmp);
        let at = |p: f64| samples[((samples.len() - 1) as f64 * p).round() as usize];
        Timing {
            median: at(0.5),
            p90: at(0.9),
            p99: at(0.99),
            max: at(1.0),
        }
    }
    fn json(&self) -> String {
        format!(
            "{{\"median_ms\": {:.6}, \"p90_ms\": {:.6}, \"p99_ms\": {:.6}, \"max_ms\": {:.6}}}",
            self.median, self.p90, self.p99, self.max
        )
    }
}

/// One benchmarked configuration.
struct Case {
    label: &'static str,
    cfg: MpcConfig,
    mpc: Mpc,
    wall: Vec<f64>,
    cpu: Vec<f64>,
    iterations: Vec<u32>,
    vars: Vec<usize>,
    rows: Vec<usize>,
    failed: usize,
    relaxed: usize,
    /// Measured solves of a reduced formulation handed to the full one (`CacheStats::rescues`).
    rescued: u64,
    /// Wall time of solves that built a pattern's solver (condensed only), ms.
    setup: Vec<f64>,
    /// Largest force difference to the first case, normalised by max(|f|, 1 N).
    max_force_diff: f64,
}

impl Case {
    fn new(label: &'static str, cfg: MpcConfig) -> Self {
        Self {
            label,
            mpc: Mpc::new(cfg.clone()).expect("valid config"),
            cfg,
            wall: Vec::new(),
            cpu: Vec::new(),
            iterations: Vec::new(),
            vars: Vec::new(),
            rows: Vec::new(),
            failed: 0,
            relaxed: 0,
            rescued: 0,
            setup: Vec::new(),
            max_force_diff: 0.0,
        }
    }

    fn builds(&self) -> u64 {
        self.mpc.cache_stats().map_or(0, |s| s.builds)
    }

    fn rescues(&self) -> u64 {
        self.mpc.cache_stats().map_or(0, |s| s.rescues)
    }

    /// Solves the instance in `input`; the first solve of a new pattern is timed as setup.
    fn solve(&mut self, seed: u64, rows: CbfRows, record: bool) {
        let dt = self.cfg.dt;
        rows.fill(seed, self.mpc.input_mut(), dt);
        if rows != CbfRows::Both {
            self.mpc.input_mut().hazard = None;
        }
        if rows == CbfRows::None {
            self.mpc.input_mut().slope = None;
        }
        let (builds, rescues) = (self.builds(), self.rescues());
        let (t0, c0) = (Instant::now(), thread_cpu_time());
        let out = self.mpc.solve().expect("valid instance");
        let (cpu, wall) = (
            (thread_cpu_time() - c0) * 1e3,
            t0.elapsed().as_secs_f64() * 1e3,
        );
        let (iterations, failed, relaxed) =
            (out.iterations, !out.status.is_solution(), out.relaxed);
        if self.builds() > builds {
            self.setup.push(wall);
            return;
        }
        if record {
            self.rescued += self.rescues() - rescues;
            self.wall.push(wall);
            self.cpu.push(cpu);
            self.iterations.push(iterations);
            self.failed += usize::from(failed);
            self.relaxed += usize::from(relaxed);
            let qp = self.mpc.qp_data();
            self.vars.push(qp.p.ncols);
            self.rows.push(qp.a.nrows);
        }
    }
}

/// Which CBF inputs the instances give.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum CbfRows {
    /// Hazard and slope (global and local rows).
    Both,
    /// Slope only: the controller's usual case away from a hazard (it always gives the slope).
    SlopeOnly,
    /// Neither.
    None,
    /// A receding-horizon sequence (slope rows): the problems of a trot re-solved every 16 ms
    /// ([`mpc_instances::fill_receding`]), in order, so that each solve can start from the
    /// previous one's active set as in the closed loop.
    Receding,
}

impl CbfRows {
    fn name(self) -> &'static str {
        match self {
            CbfRows::Both => "cbf",
            CbfRows::SlopeOnly => "slope_only",
            CbfRows::None => "no_cbf",
            CbfRows::Receding => "receding",
        }
    }

    /// Writes instance `seed` of this set (the receding set's hazard is already absent).
    fn fill(self, seed: u64, input: &mut proprio_safe::mpc::MpcInput, dt: f64) {
        match self {
            CbfRows::Receding => mpc_instances::fill_receding(seed, input, dt),
            _ => mpc_instances::fill_instance(seed, input, dt),
        }
    }
}

fn mean(v: &[usize]) -> f64 {
    v.iter().sum::<usize>() as f64 / v.len().max(1) as f64
}

fn force_diff(a: &Mpc, b: &Mpc) -> f64 {
    let (fa, fb) = (&a.output().forces, &b.output().forces);
    let d: f64 = fa.iter().zip(fb).map(|(x, y)| (x - y).norm_squared()).sum();
    let n: f64 = fa.iter().map(|x| x.norm_squared()).sum();
    d.sqrt() / n.sqrt().max(1.0)
}

/// Runs every case on the same instances (alternating) and returns them.
fn run(cases: Vec<Case>, instances: usize, rows: CbfRows) -> Vec<Case> {
    let mut cases = cases;
    // Warm-up (page faults, timer trees) outside the measurement; for the condensed cases this
    // also builds the solvers of the patterns the instances use.
    for seed in 0..instances.min(200) as u64 {
        for c in &mut cases {
            c.solve(1_000_000 + seed, rows, false);
        }
    }
    for seed in 0..instances as u64 {
        for i in 0..cases.len() {
            cases[i].solve(seed, rows, true);
            if i > 0 {
                let d = force_diff(&cases[0].mpc, &cases[i].mpc);
                cases[i].max_force_diff = cases[i].max_force_diff.max(d);
            }
        }
    }
    cases
}

fn callgrind(formulation: MpcFormulation, active_set: bool, rows: CbfRows, instances: usize) {
    let mut mpc = Mpc::new(MpcConfig {
        formulation,
        active_set,
        ..MpcConfig::default()
    })
    .expect("valid config");
    let dt = mpc.config().dt;
    let fill = |mpc: &mut Mpc, seed: u64| {
        rows.fill(seed, mpc.input_mut(), dt);
        if rows != CbfRows::Both {
            mpc.input_mut().hazard = None;
        }
        if rows == CbfRows::None {
            mpc.input_mut().slope = None;
        }
    };
    // Warm-up: every pattern's solver is built (for the receding set, over the sequence's first
    // steps; the measured steps continue the sequence).
    for seed in 0..instances as u64 {
        fill(&mut mpc, seed);
        mpc.solve().expect("valid instance");
    }
    let mut iterations = 0;
    let mut from_active_set = 0;
    for seed in 0..instances as u64 {
        let step = if rows == CbfRows::Receding {
            instances as u64 + seed
        } else {
            seed
        };
        fill(&mut mpc, step);
        iterations += measured_solve(&mut mpc);
        from_active_set += usize::from(mpc.output().from_active_set);
    }
    println!(
        "{}: {instances} measured solves, {from_active_set} from the active set, {iterations} iterations",
        formulation.name()
    );
}

fn print_table(title: &str, cases: &[Case]) {
    println!("{title}");
    println!(
        "{:<22} {:>10} {:>8} {:>8} {:>8} {:>8} {:>8} {:>6} {:>6} {:>7} {:>7} {:>7} {:>9} {:>6} {:>6}",
        "case",
        "vars x rows",
        "cpu med",
        "cpu p90",
        "cpu p99",
        "wall med",
        "wall p99",
        "iter",
        "max it",
        "speedup",
        "failed",
        "rescued",
        "max |df|",
        "builds",
        "setup"
    );
    let base = Timing::of(cases[0].cpu.clone()).median;
    for c in cases {
        let (cpu, wall) = (Timing::of(c.cpu.clone()), Timing::of(c.wall.clone()));
        let it: Vec<usize> = c.iterations.iter().map(|&i| i as usize).collect();
        let setup = if c.setup.is_empty() {
            "-".to_string()
        } else {
            format!("{:.2}", Timing::of(c.setup.clone()).median)
        };
        println!(
            "{:<22} {:>4.0} x {:<4.0} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>6.2} {:>6} {:>7.2} {:>7} {:>7} {:>9.1e} {:>6} {:>6}",
            c.label,
            mean(&c.vars),
            mean(&c.rows),
            cpu.median,
            cpu.p90,
            cpu.p99,
            wall.median,
            wall.p99,
            mean(&it),
            it.iter().max().unwrap_or(&0),
            base / cpu.median,
            c.failed,
            c.rescued,
            c.max_force_diff,
            c.builds(),
            setup
        );
    }
}

fn json_rows(set: &str, cases: &[Case]) -> Vec<String> {
    let base = Timing::of(cases[0].cpu.clone()).median;
    cases
        .iter()
        .map(|c| {
            let cpu = Timing::of(c.cpu.clone());
            let it: Vec<usize> = c.iterations.iter().map(|&i| i as usize).collect();
            let setup = if c.setup.is_empty() {
                "null".to_string()
            } else {
                Timing::of(c.setup.clone()).json()
            };
            format!(
                "    {{\"instances\": \"{set}\", \"case\": \"{}\", \"formulation\": \"{}\", \
                 \"tol\": {:e}, \"max_iter\": {}, \"solves\": {}, \"mean_vars\": {:.1}, \
                 \"mean_rows\": {:.1}, \"wall\": {}, \"cpu\": {}, \"mean_iterations\": {:.3}, \
                 \"max_iterations\": {}, \"speedup_cpu_median\": {:.3}, \"failed\": {}, \
                 \"rescued\": {}, \"relaxed\": {}, \"max_force_diff_to_first\": {:e}, \"pattern_builds\": {}, \
                 \"setup_solve\": {}}}",
                c.label,
                c.cfg.formulation.name(),
                c.cfg.tol,
                c.cfg.max_iter,
                c.cpu.len(),
                mean(&c.vars),
                mean(&c.rows),
                Timing::of(c.wall.clone()).json(),
                cpu.json(),
                mean(&it),
                it.iter().max().unwrap_or(&0),
                base / cpu.median,
                c.failed,
                c.rescued,
                c.relaxed,
                c.max_force_diff,
                c.builds(),
                setup
            )
        })
        .collect()
}

/// The cases: the interior-point formulations (the first is d103821's: full, no active set),
/// then the default (sparse with the predicted active set) and full with it.
fn cases() -> Vec<Case> {
    let with = |formulation: MpcFormulation, tol: f64, active_set: bool| MpcConfig {
        formulation,
        tol,
        active_set,
        ..MpcConfig::default()
    };
    vec![
        Case::new("full (d103821)", with(MpcFormulation::Full, 1e-7, false)),
        Case::new("full tol 1e-6", with(MpcFormulation::Full, 1e-6, false)),
        Case::new("sparse", with(MpcFormulation::Sparse, 1e-7, false)),
        Case::new("sparse tol 1e-6", with(MpcFormulation::Sparse, 1e-6, false)),
        Case::new("condensed", with(MpcFormulation::Condensed, 1e-7, false)),
        Case::new(
            "sparse + active set (default)",
            with(MpcFormulation::Sparse, 1e-7, true),
        ),
        Case::new("full + active set", with(MpcFormulation::Full, 1e-7, true)),
    ]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let instances: usize = arg("--instances").map_or(2000, |s| s.parse().expect("--instances"));
    if let Some(f) = arg("--callgrind") {
        let formulation = MpcFormulation::from_name(&f).expect("--callgrind full|sparse|condensed");
        let rows = match arg("--cbf").as_deref() {
            None | Some("both") => CbfRows::Both,
            Some("slope") => CbfRows::SlopeOnly,
            Some("none") => CbfRows::None,
            Some("receding") => CbfRows::Receding,
            Some(other) => panic!("--cbf both|slope|none|receding, not {other}"),
        };
        let active_set = match arg("--active-set").as_deref() {
            None | Some("off") => false,
            Some("on") => true,
            Some(other) => panic!("--active-set on|off, not {other}"),
        };
        callgrind(formulation, active_set, rows, instances);
        return;
    }
    let json_path = arg("--json").unwrap_or_else(|| "target/bench/mpc_solve.json".to_string());
    let sets = [
        (CbfRows::Both, instances, "hazard and slope rows given"),
        (
            CbfRows::SlopeOnly,
            instances / 2,
            "slope rows only (no hazard)",
        ),
        (CbfRows::None, instances / 2, "no hazard and no slope"),
        (
            CbfRows::Receding,
            instances / 2,
            "a receding-horizon sequence (trot re-solved every 16 ms, slope rows), in order",
        ),
    ];
    println!(
        "MPC update + solve, N = 10, the formulations side by side on the same seeded instances"
    );
    println!(
        "(thread-CPU and wall time per solve, ms; speedup = full cpu median / case cpu median;"
    );
    println!(
        " max |df| = largest force difference to \"full (d103821)\"; setup = median wall time of"
    );
    println!(" a solve that built a pattern's solver, ms)");
    let mut rows = Vec::new();
    for (set, count, title) in sets {
        let cases = run(cases(), count, set);
        print_table(
            &format!("\n{count} instances, trot 80 % / stand 20 %, {title}:"),
            &cases,
        );
        rows.extend(json_rows(set.name(), &cases));
    }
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
