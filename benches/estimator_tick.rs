//! Benchmark of the estimation tick: contact + Kalman filter + map update + plane, per map method
//! at 0.05 m (the fusion tick also without the plane's misfit near the feet, side by side); map
//! update cost vs resolution; PCA plane; hazard search (the paper's support-plane measure, the
//! `measured` preset's step-local one with a drop layer, and a drop marking).
//! Prints a table and writes
//! JSON to out/bench/estimator_tick.json (or $ESTIMATOR_BENCH_JSON).
//!
//! Run: cargo bench --bench estimator_tick

use std::fmt::Write as _;
use std::hint::black_box;
use std::time::Instant;

use nalgebra::{Vector2, Vector3};
use proprio_safe::estimator::synthetic::{SyntheticWalk, WalkConfig};
use proprio_safe::estimator::{EstimatorConfig, EstimatorInput, EstimatorMode, StateEstimator};
use proprio_safe::terrain::hazard::HazardPolicy;
use proprio_safe::terrain::{
    find_hazard, find_hazard_with_drops, plane_fit, DropLayer, HazardConfig, MapConfig, MapMethod,
    TerrainConfig, TerrainEstimator, TerrainMap,
};
use proprio_safe::Plane;

const WARM_UP: usize = 1000;
const SAMPLES: usize = 20_000;

struct Stats {
    name: String,
    median_us: f64,
    p99_us: f64,
    mean_us: f64,
    max_us: f64,
    n: usize,
}

fn stats(name: String, mut t: Vec<f64>) -> Stats {
    let n = t.len();
    let mean_us = t.iter().sum::<f64>() / n as f64;
    t.sort_by(f64::total_cmp);
    Stats {
        name,
        median_us: t[n / 2],
        p99_us: t[(n * 99) / 100],
        mean_us,
        max_us: t[n - 1],
        n,
    }
}

fn time_us(f: impl FnOnce()) -> f64 {
    let t0 = Instant::now();
    f();
    t0.elapsed().as_secs_f64() * 1e6
}

fn walk() -> SyntheticWalk {
    let a = 10f64.to_radians();
    SyntheticWalk::new(WalkConfig {
        ground: Plane::through_point(&Vector3::zeros(), &Vector3::new(-a.sin(), 0.0, a.cos()))
            .expect("slope plane"),
        velocity_xy: Vector2::new(0.6, 0.1),
        accel_noise: 0.1,
        foot_noise: 0.002,
        force_noise: 1.0,
        ..WalkConfig::default()
    })
}

fn inputs(walk: &mut SyntheticWalk, n: usize) -> Vec<EstimatorInput> {
    (0..n).map(|_| walk.next_input().0).collect()
}

fn bench_tick(mode: EstimatorMode, method: MapMethod) -> Stats {
    let name = format!("tick {mode:?} {method:?} 0.05 m");
    bench_tick_with(EstimatorConfig::new(mode, method), name)
}

fn bench_tick_with(cfg: EstimatorConfig, name: String) -> Stats {
    let mut w = walk();
    let (p, q, feet) = w.reset_args();
    let data = inputs(&mut w, WARM_UP + SAMPLES);
    let mut est = StateEstimator::new(cfg).expect("config");
    est.reset(p, q, &feet).expect("reset");
    for input in &data[..WARM_UP] {
        est.step(input).expect("step");
    }
    let t = data[WARM_UP..]
        .iter()
        .map(|input| {
            time_us(|| {
                black_box(est.step(black_box(input)).expect("step"));
            })
        })
        .collect();
    stats(name, t)
}

/// Map update alone, fed with the estimator's filtered feet and probabilities of a real run.
fn bench_map_update(method: MapMethod, resolution: f64) -> Stats {
    let mut w = walk();
    let (p, q, feet) = w.reset_args();
    let data = inputs(&mut w, WARM_UP + SAMPLES);
    let mut est = StateEstimator::new(EstimatorConfig::default()).expect("config");
    est.reset(p, q, &feet).expect("reset");
    let feed: Vec<_> = data
        .iter()
        .map(|input| {
            let o = est.step(input).expect("step");
            (o.foot_pos_world, o.contact_prob, o.position)
        })
        .collect();
    let mut te = TerrainEstimator::new(&TerrainConfig {
        method,
        map: MapConfig {
            resolution,
            ..MapConfig::default()
        },
        ..TerrainConfig::default()
    })
    .expect("terrain config");
    for (f, pr, pos) in &feed[..WARM_UP] {
        te.recentre(pos.x, pos.y);
        te.update(f, pr).expect("update");
    }
    let t = feed[WARM_UP..]
        .iter()
        .map(|(f, pr, pos)| {
            time_us(|| {
                te.recentre(pos.x, pos.y);
                te.update(black_box(f), black_box(pr)).expect("update");
            })
        })
        .collect();
    stats(format!("map update {method:?} {resolution} m"), t)
}

fn bench_plane_and_hazard() -> [Stats; 4] {
    let mut w = walk();
    let (p, q, feet) = w.reset_args();
    let data = inputs(&mut w, 4000);
    let mut est = StateEstimator::new(EstimatorConfig::default()).expect("config");
    est.reset(p, q, &feet).expect("reset");
    for input in &data {
        est.step(input).expect("step");
    }
    let out = *est.output();
    let cfg = est.config().plane;
    let yaw = out.rotation[(1, 0)].atan2(out.rotation[(0, 0)]);
    let plane_t = (0..SAMPLES)
        .map(|_| {
            time_us(|| {
                black_box(plane_fit::pca_plane(
                    est.map(),
                    black_box(out.position.x),
                    out.position.y,
                    yaw,
                    &cfg,
                ));
            })
        })
        .collect();
    // Look back over the explored slope with a threshold the slope exceeds, so the corridor is
    // full of known, qualifying cells (the worst case for the scan).
    let hcfg = HazardConfig {
        h_thr: 0.05,
        ..HazardConfig::default()
    };
    let base = Vector2::new(out.position.x, out.position.y);
    let dir = Vector2::new(-1.0, -0.15);
    let hazard_t = (0..SAMPLES)
        .map(|_| {
            time_us(|| {
                black_box(
                    find_hazard(est.map(), black_box(base), dir, &out.plane, &hcfg)
                        .expect("hazard"),
                );
            })
        })
        .collect();
    // The measured preset's search: step-local measure (every known corridor cell looks back
    // over its window) and a drop layer holding one miss's strip beside the path, which the
    // scan reads for every cell.
    let policy = HazardPolicy::measured(hcfg, 0.4);
    let mut drops = DropLayer::new(est.map());
    let side = base + Vector2::new(0.0, 0.6);
    drops.mark_ahead(
        est.map(),
        side,
        Vector2::new(-1.0, 0.0),
        out.position.z - 0.4,
    );
    let local_t = (0..SAMPLES)
        .map(|_| {
            time_us(|| {
                black_box(
                    find_hazard_with_drops(
                        est.map(),
                        Some(&drops),
                        black_box(base),
                        dir,
                        &out.plane,
                        &policy,
                        policy.search.l_min,
                    )
                    .expect("hazard"),
                );
            })
        })
        .collect();
    // One miss: the strip ahead of a foot is marked (a tick with a miss does this once).
    let mark_t = (0..SAMPLES)
        .map(|k| {
            let foot = base + Vector2::new(0.05 * (k % 40) as f64, 0.0);
            time_us(|| {
                black_box(drops.mark_ahead(
                    est.map(),
                    black_box(foot),
                    Vector2::new(1.0, 0.0),
                    0.0,
                ));
            })
        })
        .collect();
    [
        stats("PCA plane 0.05 m".into(), plane_t),
        stats("hazard search 0.05 m".into(), hazard_t),
        stats("hazard search step-local + drops 0.05 m".into(), local_t),
        stats("drop marking (one miss) 0.05 m".into(), mark_t),
    ]
}

/// Worst-case scroll of a tick: the window moves by the recentre distance (1 m) in x and y.
fn bench_recentre() -> Stats {
    let mut map = TerrainMap::new(&MapConfig::default()).expect("map");
    let t = (0..2000)
        .map(|k| {
            let x = 1.05 * (k + 1) as f64;
            time_us(|| {
                black_box(map.recentre(black_box(x), x));
            })
        })
        .collect();
    stats("map recentre by 1 m in x and y, 0.05 m".into(), t)
}

fn main() {
    let mut rows = Vec::new();
    for method in [
        MapMethod::Fusion,
        MapMethod::PointUpdate,
        MapMethod::LocalSlope,
    ] {
        rows.push(bench_tick(EstimatorMode::Coupled, method));
    }
    // The same tick without the plane's misfit near the feet (estimator::plane_misfit), for
    // its cost side by side.
    let mut no_misfit = EstimatorConfig::default();
    no_misfit.noise.plane_misfit_time_s = 0.0;
    rows.push(bench_tick_with(
        no_misfit,
        "tick Coupled Fusion 0.05 m no misfit".into(),
    ));
    rows.push(bench_tick(EstimatorMode::Decoupled, MapMethod::Fusion));
    for method in [MapMethod::Fusion, MapMethod::PointUpdate] {
        for res in [0.2, 0.1, 0.05] {
            rows.push(bench_map_update(method, res));
        }
    }
    rows.extend(bench_plane_and_hazard());
    rows.push(bench_recentre());

    println!(
        "{:<40} {:>10} {:>10} {:>10} {:>10} {:>8}",
        "case", "median us", "p99 us", "mean us", "max us", "n"
    );
    for r in &rows {
        println!(
            "{:<40} {:>10.2} {:>10.2} {:>10.2} {:>10.2} {:>8}",
            r.name, r.median_us, r.p99_us, r.mean_us, r.max_us, r.n
        );
    }
    let mut json =
        String::from("{\n  \"bench\": \"estimator_tick\",\n  \"unit\": \"us\",\n  \"rows\": [\n");
    for (k, r) in rows.iter().enumerate() {
        let _ = writeln!(
            json,
            "    {{\"case\": \"{}\", \"median\": {:.3}, \"p99\": {:.3}, \"mean\": {:.3}, \"max\": {:.3}, \"n\": {}}}{}",
            r.name,
            r.median_us,
            r.p99_us,
            r.mean_us,
            r.max_us,
            r.n,
            if k + 1 < rows.len() { "," } else { "" }
        );
    }
    json.push_str("  ]\n}\n");
    let path = std::env::var("ESTIMATOR_BENCH_JSON").unwrap_or_else(|_| {
        format!(
            "{}/out/bench/estimator_tick.json",
            env!("CARGO_MANIFEST_DIR")
        )
    });
    if let Some(dir) = std::path::Path::new(&path).parent() {
        std::fs::create_dir_all(dir).expect("create the JSON directory");
    }
    std::fs::write(&path, json).expect("write the JSON");
    println!("wrote {path}");
}
