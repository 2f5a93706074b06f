//! The per-tick calls of estimation make no heap allocation after construction and warm-up
//! (counting allocator: allocation-counter). Map resolution 0.05 m, every terrain method.

use nalgebra::{Vector2, Vector3};
use proprio_safe::estimator::synthetic::{SyntheticWalk, WalkConfig};
use proprio_safe::estimator::{EstimatorConfig, EstimatorInput, EstimatorMode, StateEstimator};
use proprio_safe::terrain::{find_hazard, HazardConfig, MapMethod};
use proprio_safe::Plane;

fn slope() -> Plane {
    let a = 10f64.to_radians();
    Plane::through_point(&Vector3::zeros(), &Vector3::new(-a.sin(), 0.0, a.cos())).unwrap()
}

fn inputs(n: usize) -> (SyntheticWalk, Vec<EstimatorInput>) {
    let mut walk = SyntheticWalk::new(WalkConfig {
        ground: slope(),
        velocity_xy: Vector2::new(0.8, 0.2),
        accel_noise: 0.1,
        foot_noise: 0.002,
        force_noise: 1.0,
        pseudo_fraction: 0.3,
        ..WalkConfig::default()
    });
    let start = walk.clone();
    let v = (0..n).map(|_| walk.next_input().0).collect();
    (start, v)
}

#[test]
fn the_counter_sees_allocations() {
    let info = allocation_counter::measure(|| {
        std::hint::black_box(Box::new(1u64));
    });
    assert_eq!(info.count_total, 1);
}

#[test]
fn estimator_step_makes_no_allocation_after_warm_up() {
    for method in [
        MapMethod::Fusion,
        MapMethod::PointUpdate,
        MapMethod::LocalSlope,
    ] {
        for mode in [EstimatorMode::Coupled, EstimatorMode::Decoupled] {
            let (walk, inputs) = inputs(3000);
            let mut est = StateEstimator::new(EstimatorConfig::new(mode, method)).unwrap();
            let (p, q, feet) = walk.reset_args();
            est.reset(p, q, &feet).unwrap();
            for input in &inputs[..500] {
                est.step(input).unwrap();
            }
            let info = allocation_counter::measure(|| {
                for input in &inputs[500..] {
                    est.step(input).unwrap();
                }
            });
            assert_eq!(info.count_total, 0, "{method:?} {mode:?}: {info:?}");
            // The walk went far enough to scroll the 8 m window (recentre distance 1 m).
            assert!(est.output().position.x > 2.0);
        }
    }
}

#[test]
fn hazard_search_makes_no_allocation() {
    let (walk, inputs) = inputs(3000);
    let mut est = StateEstimator::new(EstimatorConfig::default()).unwrap();
    let (p, q, feet) = walk.reset_args();
    est.reset(p, q, &feet).unwrap();
    for input in &inputs {
        est.step(input).unwrap();
    }
    let out = *est.output();
    let cfg = HazardConfig {
        h_thr: 0.05, // small enough that the slope itself qualifies, so the search does real work
        ..HazardConfig::default()
    };
    let base = Vector2::new(out.position.x - 1.0, out.position.y);
    let mut found = 0;
    let info = allocation_counter::measure(|| {
        for k in 0..100 {
            let dir = Vector2::new(1.0, 0.01 * k as f64);
            if find_hazard(est.map(), base, dir, &out.plane, &cfg)
                .unwrap()
                .is_some()
            {
                found += 1;
            }
        }
    });
    assert_eq!(info.count_total, 0, "{info:?}");
    assert!(found > 0);
}

#[test]
fn measured_step_local_search_and_the_lower_ground_lookup_make_no_allocation() {
    use proprio_safe::terrain::drops::lowest_known_near;
    use proprio_safe::terrain::hazard::HazardPolicy;
    use proprio_safe::terrain::{find_hazard_with_drops, DropLayer};

    let (walk, inputs) = inputs(3000);
    let mut est = StateEstimator::new(EstimatorConfig::default()).unwrap();
    let (p, q, feet) = walk.reset_args();
    est.reset(p, q, &feet).unwrap();
    for input in &inputs {
        est.step(input).unwrap();
    }
    let out = *est.output();
    // Thresholds low enough that the 10 deg slope's cells qualify: the scan does real work.
    let mut policy = HazardPolicy::measured(HazardConfig::default(), 0.4);
    policy.search.h_thr = 0.0;
    policy.h_down = 0.0;
    let drops = DropLayer::new(est.map());
    let base = Vector2::new(out.position.x - 1.0, out.position.y);
    let (mut found, mut lower) = (0, 0);
    let info = allocation_counter::measure(|| {
        for k in 0..100 {
            let dir = Vector2::new(1.0, 0.01 * k as f64);
            let h = find_hazard_with_drops(
                est.map(),
                Some(&drops),
                base,
                dir,
                &out.plane,
                &policy,
                0.0,
            );
            found += usize::from(h.unwrap().is_some());
            let x = out.position.x - 0.01 * k as f64;
            lower += usize::from(lowest_known_near(est.map(), x, out.position.y).is_some());
        }
    });
    assert_eq!(info.count_total, 0, "{info:?}");
    assert!(found > 0 && lower > 0, "{found} {lower}");
}
