//! Tests of the full estimator on synthetic walks (`synthetic`).

use nalgebra::Vector2;

use super::synthetic::{SyntheticWalk, WalkConfig};
use super::*;

fn slope_plane(deg: f64) -> Plane {
    let a = deg.to_radians();
    Plane::through_point(&Vector3::zeros(), &Vector3::new(-a.sin(), 0.0, a.cos())).unwrap()
}

fn started(cfg: EstimatorConfig, walk: &SyntheticWalk) -> StateEstimator {
    let mut est = StateEstimator::new(cfg).unwrap();
    let (p, q, feet) = walk.reset_args();
    est.reset(p, q, &feet).unwrap();
    est
}

/// Runs `ticks` ticks; returns the mean absolute base-height error over the second half and the
/// final output.
fn run(est: &mut StateEstimator, walk: &mut SyntheticWalk, ticks: usize) -> (f64, EstimatorOutput) {
    let mut err = 0.0;
    for k in 0..ticks {
        let (input, truth) = walk.next_input();
        let out = est.step(&input).unwrap();
        if k >= ticks / 2 {
            err += (out.position.z - truth.position.z).abs();
        }
    }
    (err / (ticks - ticks / 2) as f64, *est.output())
}

#[test]
fn step_before_reset_is_an_error() {
    let mut est = StateEstimator::new(EstimatorConfig::default()).unwrap();
    let mut walk = SyntheticWalk::new(WalkConfig::default());
    let e = est.step(&walk.next_input().0).unwrap_err();
    assert!(e.to_string().contains("reset()"));
}

#[test]
fn non_finite_input_is_rejected_by_field_and_leaves_the_state_untouched() {
    let mut walk = SyntheticWalk::new(WalkConfig::default());
    let mut est = started(EstimatorConfig::default(), &walk);
    run(&mut est, &mut walk, 50);
    let before = *est.output();
    let cov = *est.covariance();
    let known = est.map().known_count();
    let (mut input, _) = walk.next_input();
    input.foot_force[2] = f64::NAN;
    let e = est.step(&input).unwrap_err();
    assert!(e.to_string().starts_with("estimator.foot_force[2]"), "{e}");
    input.foot_force[2] = 10.0;
    input.foot_pos_body[1].y = f64::INFINITY;
    let e = est.step(&input).unwrap_err();
    assert!(
        e.to_string().starts_with("estimator.foot_pos_body[1]"),
        "{e}"
    );
    input.foot_pos_body[1].y = 0.1;
    input.dt = -0.002;
    let e = est.step(&input).unwrap_err();
    assert!(
        matches!(
            e,
            Error::OutOfRange {
                field: "estimator.dt",
                ..
            }
        ),
        "{e}"
    );
    input.dt = 0.002;
    input.quaternion = [2.0, 0.0, 0.0, 0.0];
    let e = est.step(&input).unwrap_err();
    assert!(e.to_string().starts_with("estimator.quaternion"), "{e}");
    let after = *est.output();
    assert_eq!(after.rejected_inputs, before.rejected_inputs + 4);
    assert_eq!(
        EstimatorOutput {
            rejected_inputs: before.rejected_inputs,
            ..after
        },
        before
    );
    assert_eq!(*est.covariance(), cov);
    assert_eq!(est.map().known_count(), known);
}

#[test]
fn reset_rejects_bad_feet_with_the_field() {
    let mut est = StateEstimator::new(EstimatorConfig::default()).unwrap();
    let mut feet = [Vector3::new(0.2, 0.1, -0.3); 4];
    feet[3].x = 5.0;
    let e = est
        .reset(Vector3::zeros(), [1.0, 0.0, 0.0, 0.0], &feet)
        .unwrap_err();
    assert!(
        e.to_string().starts_with("estimator.foot_pos_body[3]"),
        "{e}"
    );
}

#[test]
fn noisy_constant_velocity_walk_converges() {
    let mut walk = SyntheticWalk::new(WalkConfig {
        velocity_xy: Vector2::new(0.5, 0.1),
        yaw: 0.3,
        accel_noise: 0.2,
        gyro_noise: 0.01,
        foot_noise: 0.002,
        foot_vel_noise: 0.05,
        force_noise: 2.0,
        seed: 11,
        ..WalkConfig::default()
    });
    let mut est = started(EstimatorConfig::default(), &walk);
    let ticks = 2500; // 5 s
    let mut vel_err = 0.0;
    let mut truth = walk.truth_at(0);
    for k in 0..ticks {
        let (input, t) = walk.next_input();
        let out = est.step(&input).unwrap();
        if k >= ticks / 2 {
            vel_err += (out.velocity - t.velocity).norm();
        }
        truth = t;
    }
    let vel_err = vel_err / (ticks / 2) as f64;
    let out = est.output();
    let pos_err = (out.position - truth.position).norm();
    assert!(vel_err < 0.05, "mean velocity error {vel_err} m/s");
    assert!(pos_err < 0.05, "position error after 2.5 m: {pos_err} m");
    for leg in 0..4 {
        assert!((out.foot_pos_world[leg] - truth.feet[leg]).norm() < 0.05);
    }
    assert!(out.plane_from_map && out.plane_cells > 20);
    assert!(out.plane.inclination().to_degrees() < 1.0);
}

/// A noisy 0.4 m/s walk up a 12 deg slope.
fn slope_walk() -> WalkConfig {
    WalkConfig {
        ground: slope_plane(12.0),
        velocity_xy: Vector2::new(0.4, 0.0),
        accel_noise: 0.1,
        foot_noise: 0.002,
        foot_vel_noise: 0.03,
        seed: 5,
        ..WalkConfig::default()
    }
}

#[test]
fn coupled_base_height_beats_decoupled_on_a_slope() {
    let walk_cfg = slope_walk();
    let mut errs = [0.0; 2];
    for (k, mode) in [EstimatorMode::Coupled, EstimatorMode::Decoupled]
        .into_iter()
        .enumerate()
    {
        let mut walk = SyntheticWalk::new(walk_cfg);
        let mut est = started(EstimatorConfig::new(mode, MapMethod::Fusion), &walk);
        errs[k] = run(&mut est, &mut walk, 2500).0;
    }
    assert!(
        errs[0] < 0.5 * errs[1],
        "coupled {} vs decoupled {}",
        errs[0],
        errs[1]
    );
    assert!(errs[0] < 0.02, "coupled height error {}", errs[0]);
}

#[test]
fn on_a_uniform_slope_the_plane_misfit_gate_never_opens() {
    let mut walk = SyntheticWalk::new(slope_walk());
    let mut est = started(EstimatorConfig::default(), &walk);
    let (_, out) = run(&mut est, &mut walk, 2500);
    assert!(out.plane_cells > 0);
    assert_eq!(out.plane_misfit_ticks, 0);
}

#[test]
fn pseudo_contact_keeps_the_fused_contact_over_90_percent_of_stance() {
    for mode in [EstimatorMode::Coupled, EstimatorMode::Decoupled] {
        let mut walk = SyntheticWalk::new(WalkConfig {
            pseudo_fraction: 0.4,
            force_noise: 1.0,
            foot_noise: 0.002,
            seed: 3,
            ..WalkConfig::default()
        });
        let mut est = started(EstimatorConfig::new(mode, MapMethod::Fusion), &walk);
        let (mut stance, mut hit, mut swing, mut false_pos) = (0, 0, 0, 0);
        for _ in 0..2500 {
            let (input, truth) = walk.next_input();
            let out = est.step(&input).unwrap();
            for leg in 0..4 {
                if truth.in_stance[leg] {
                    stance += 1;
                    hit += out.contact[leg] as usize;
                } else {
                    swing += 1;
                    false_pos += out.contact[leg] as usize;
                }
            }
        }
        let rate = hit as f64 / stance as f64;
        match mode {
            EstimatorMode::Coupled => {
                assert!(rate >= 0.9, "coupled contact covers {rate} of stance");
                assert!((false_pos as f64) < 0.1 * swing as f64);
            }
            // Force-only contact misses the pseudo-contact part of the stance.
            EstimatorMode::Decoupled => assert!(rate < 0.7, "force-only covers {rate}"),
        }
    }
}

#[test]
fn fused_map_of_a_slope_walk_is_accurate() {
    let ground = slope_plane(10.0);
    let mut walk = SyntheticWalk::new(WalkConfig {
        ground,
        foot_noise: 0.001,
        seed: 8,
        ..WalkConfig::default()
    });
    let mut est = started(EstimatorConfig::default(), &walk);
    run(&mut est, &mut walk, 2000);
    let map = est.map();
    let (mut se, mut n) = (0.0, 0usize);
    let rect = map.index_rect(-10.0, -10.0, 10.0, 10.0).unwrap();
    for idx in rect.iter() {
        if let Some(c) = map.get(idx).filter(|c| c.known) {
            let (x, y) = map.centre_of(idx);
            se += (c.height - ground.height_at(x, y)).powi(2);
            n += 1;
        }
    }
    let rmse = (se / n as f64).sqrt();
    // The foot quadrilateral (0.38 x 0.26 m) swept over 1.6 m: ~40 x 5 cells.
    assert!(n > 150, "{n} known cells");
    assert!(rmse < 0.01, "map RMSE {rmse} m");
}

#[test]
fn every_map_method_runs_and_local_slope_exports_an_empty_map() {
    for method in [
        MapMethod::Fusion,
        MapMethod::PointUpdate,
        MapMethod::LocalSlope,
    ] {
        let mut walk = SyntheticWalk::new(WalkConfig {
            ground: slope_plane(8.0),
            ..WalkConfig::default()
        });
        let mut est = started(EstimatorConfig::new(EstimatorMode::Coupled, method), &walk);
        let (err, out) = run(&mut est, &mut walk, 1500);
        assert!(err < 0.03, "{method:?}: height error {err}");
        let slope = (-out.plane.normal.x / out.plane.normal.z)
            .atan()
            .to_degrees();
        // Point updating's mean filter averages only the known cells behind the front edge of
        // the map, which lowers the front of the footprint and flattens its plane on a slope.
        let tol = if method == MapMethod::PointUpdate {
            3.0
        } else {
            0.5
        };
        assert!(
            (slope - 8.0).abs() < tol,
            "{method:?}: plane slope {slope} deg"
        );
        assert_eq!(
            est.map().known_count() == 0,
            method == MapMethod::LocalSlope
        );
        assert_eq!(out.plane_from_map, method != MapMethod::LocalSlope);
    }
}

#[test]
fn long_walk_scrolls_the_map_without_growth() {
    let mut walk = SyntheticWalk::new(WalkConfig {
        velocity_xy: Vector2::new(1.0, 0.0),
        ..WalkConfig::default()
    });
    let mut cfg = EstimatorConfig::default();
    cfg.map.resolution = 0.1;
    let mut est = started(cfg, &walk);
    run(&mut est, &mut walk, 50_000); // 100 s at 1 m/s
    let out = est.output();
    assert!(out.position.x > 90.0);
    let (x0, _) = est.map().origin();
    assert!(out.position.x - x0 > 2.0 && out.position.x - x0 < 6.0);
    assert!(est.map().height_at(out.position.x, 0.0).is_some());
    assert!(est.map().height_at(10.0, 0.0).is_none());
}
