//! Behavioural tests of the assembled MPC (the model, layout and rows have their own tests).

use nalgebra::{SVector, Vector2, Vector3};

use super::*;
use crate::plane::Plane;

const HEIGHT: f64 = 0.3;

fn standing_state() -> SVector<f64, 12> {
    let mut x = SVector::zeros();
    x[5] = HEIGHT;
    x
}

/// Feet under the hips of a Go1-sized body, on the ground at z = 0, COM at `HEIGHT`.
fn levers() -> [Vector3<f64>; 4] {
    [(1.0, -1.0), (1.0, 1.0), (-1.0, -1.0), (-1.0, 1.0)]
        .map(|(sx, sy)| Vector3::new(0.19 * sx, 0.13 * sy, -HEIGHT))
}

fn standing_mpc(cfg: MpcConfig) -> Mpc {
    let mut mpc = Mpc::new(cfg).unwrap();
    let input = mpc.input_mut();
    input.x0 = standing_state();
    input.x_ref.fill(standing_state());
    input.foot_lever.fill(levers());
    input.contact.fill([true; 4]);
    mpc
}

/// Reference moving at `speed` along +x from the current position, one step per dt.
fn moving_reference(mpc: &mut Mpc, speed: f64) {
    let dt = mpc.config().dt;
    let input = mpc.input_mut();
    for (k, x) in input.x_ref.iter_mut().enumerate() {
        *x = standing_state();
        x[3] = speed * dt * (k + 1) as f64;
        x[9] = speed;
    }
}

fn total_force(f: &[Vector3<f64>; 4]) -> Vector3<f64> {
    f.iter().sum()
}

fn total_torque(f: &[Vector3<f64>; 4], r: &[Vector3<f64>; 4]) -> Vector3<f64> {
    f.iter().zip(r).map(|(f, r)| r.cross(f)).sum()
}

#[test]
fn standing_equilibrium_carries_the_weight_with_zero_torque() {
    let mut mpc = standing_mpc(MpcConfig::default());
    let out = mpc.solve().unwrap();
    assert_eq!(out.status, MpcStatus::Solved);
    let m = MpcConfig::default().mass;
    let f = total_force(&out.forces);
    // R = 1e-5 trades a little height for force: the deficit stays below 0.5 % of m g.
    assert!(
        (f.z - m * GRAVITY).abs() < 5e-3 * m * GRAVITY,
        "sum fz {}",
        f.z
    );
    assert!(f.xy().norm() < 1e-4, "tangential {f}");
    let tau = total_torque(&out.forces, &levers());
    assert!(tau.norm() < 1e-4, "torque {tau}");
    assert!(!out.relaxed);
}

#[test]
fn swing_legs_get_zero_force() {
    let mut mpc = standing_mpc(MpcConfig::default());
    moving_reference(&mut mpc, 0.5);
    // Trot pair FR + RL in stance at step 0; the pairs alternate every 5 steps.
    for (k, c) in mpc.input_mut().contact.iter_mut().enumerate() {
        let first = (k / 5) % 2 == 0;
        *c = [first, !first, !first, first];
    }
    let out = mpc.solve().unwrap();
    assert!(out.status.is_solution());
    for leg in [1, 2] {
        assert!(
            out.forces[leg].norm() < 1e-8,
            "leg {leg}: {}",
            out.forces[leg]
        );
    }
    for leg in [0, 3] {
        assert!(
            out.forces[leg].z > 10.0,
            "stance leg {leg}: {}",
            out.forces[leg]
        );
    }
}

#[test]
fn forces_satisfy_the_pyramid_in_the_frame_of_a_20_degree_plane() {
    let a = 20f64.to_radians();
    let plane = Plane::through_point(
        &Vector3::zeros(),
        &Vector3::new(-a.sin() * 0.6, -a.sin() * 0.8, a.cos()),
    )
    .unwrap();
    let cfg = MpcConfig::default();
    let mut mpc = standing_mpc(cfg.clone());
    moving_reference(&mut mpc, 0.8);
    let input = mpc.input_mut();
    input.plane = plane;
    input.x_ref.iter_mut().for_each(|x| x[10] = -0.4);
    let out = mpc.solve().unwrap();
    assert!(out.status.is_solution());
    let r = plane.rotation();
    let mut tight = 0.0f64;
    for f in &out.forces {
        let fp = r.transpose() * f;
        let tol = 1e-5 * cfg.f_max;
        assert!(
            fp.x.abs() <= cfg.mu * fp.z + tol && fp.y.abs() <= cfg.mu * fp.z + tol,
            "{fp}"
        );
        assert!(fp.z >= cfg.f_min - tol && fp.z <= cfg.f_max + tol, "{fp}");
        tight = tight.max(fp.xy().abs().max() / (cfg.mu * fp.z));
    }
    // On this slope the world-vertical load needs tangential plane-frame force near the limit.
    assert!(tight > 0.5, "pyramid use {tight}");
}

#[test]
fn global_cbf_stops_the_prediction_before_the_boundary() {
    let cfg = MpcConfig::default();
    let gamma = cfg.cbf.gamma;
    let mut mpc = standing_mpc(cfg);
    moving_reference(&mut mpc, 1.5);
    mpc.input_mut().x0[9] = 0.3;
    let boundary = 0.4;
    mpc.input_mut().hazard = Some(GlobalCbfInput {
        direction_xy: Vector2::x(),
        boundary_point_xy: Vector2::new(boundary, 0.0),
    });
    let out = mpc.solve().unwrap().clone();
    assert!(out.status.is_solution() && !out.relaxed, "{:?}", out.status);
    for (k, x) in out.predicted.iter().enumerate() {
        assert!(x[3] <= boundary - gamma + 1e-6, "step {k}: x {}", x[3]);
    }
    // Without the hazard the same command goes well past the margin.
    mpc.input_mut().hazard = None;
    let free = mpc.solve().unwrap();
    let end = free.predicted.last().unwrap()[3];
    assert!(end > boundary - gamma + 0.1, "free end {end}");
}

#[test]
fn local_cbf_bounds_pitch_around_the_slope() {
    let cfg = MpcConfig::default();
    let delta = cfg.cbf.delta_pitch;
    let mut mpc = standing_mpc(cfg);
    let slope_pitch = 0.05;
    mpc.input_mut().x_ref.iter_mut().for_each(|x| x[1] = 0.6);
    mpc.input_mut().slope = Some(LocalCbfInput {
        pitch: slope_pitch,
        roll: 0.0,
    });
    let out = mpc.solve().unwrap().clone();
    assert!(out.status.is_solution() && !out.relaxed);
    for x in &out.predicted {
        assert!(x[1] <= slope_pitch + delta + 1e-6, "pitch {}", x[1]);
    }
    mpc.input_mut().slope = None;
    let free = mpc.solve().unwrap();
    assert!(free.predicted.last().unwrap()[1] > slope_pitch + delta + 0.02);
}

#[test]
fn infeasible_barrier_is_relaxed_and_reported_with_finite_forces() {
    let mut mpc = standing_mpc(MpcConfig::default());
    moving_reference(&mut mpc, 1.0);
    let input = mpc.input_mut();
    input.x0[3] = 1.0;
    input.x0[9] = 2.0;
    input.hazard = Some(GlobalCbfInput {
        direction_xy: Vector2::x(),
        boundary_point_xy: Vector2::new(0.5, 0.0),
    });
    let out = mpc.solve().unwrap();
    assert!(out.status.is_solution(), "{:?}", out.status);
    assert!(
        out.relaxed && out.max_slack > 1e-3,
        "slack {}",
        out.max_slack
    );
    assert!(out.forces.iter().all(|f| f.iter().all(|v| v.is_finite())));
}

#[test]
fn bad_input_errors_name_the_field() {
    let mut mpc = standing_mpc(MpcConfig::default());
    mpc.input_mut().x_ref[3][5] = f64::NAN;
    let e = mpc.solve().unwrap_err().to_string();
    assert!(e.starts_with("mpc.x_ref[3][5]"), "{e}");
    mpc.input_mut().x_ref[3][5] = HEIGHT;
    mpc.input_mut().foot_lever.truncate(2);
    let e = mpc.solve().unwrap_err().to_string();
    assert!(e.starts_with("mpc.foot_lever: got 2"), "{e}");
}

#[test]
fn iteration_limit_falls_back_to_equal_load_then_to_last_good() {
    let cfg = MpcConfig {
        max_iter: 1,
        ..MpcConfig::default()
    };
    let mut mpc = standing_mpc(cfg);
    mpc.input_mut().contact[0] = [true, true, false, true];
    let out = mpc.solve().unwrap().clone();
    assert_eq!(
        out.status,
        MpcStatus::Failed {
            solver: "MaxIterations",
            fallback: Fallback::EqualLoad
        }
    );
    let weight = MpcConfig::default().mass * GRAVITY;
    assert!((total_force(&out.forces).z - weight).abs() < 1e-9);
    assert_eq!(out.forces[2], Vector3::zeros());

    // A good solve, then a failing one: the last good forces are reused, swing legs zeroed.
    let mut good = standing_mpc(MpcConfig::default());
    let forces = good.solve().unwrap().forces;
    let cfg = good.config().clone();
    good.qp.set_max_iter_for_test(&cfg, 1);
    good.input_mut().contact[0] = [false, true, true, true];
    let out = good.solve().unwrap();
    assert_eq!(
        out.status,
        MpcStatus::Failed {
            solver: "MaxIterations",
            fallback: Fallback::LastGood
        }
    );
    assert_eq!(out.forces[0], Vector3::zeros());
    assert_eq!(out.forces[1..], forces[1..]);
}

#[test]
fn in_place_updates_match_a_freshly_built_solver() {
    let mut reused = standing_mpc(MpcConfig::default());
    moving_reference(&mut reused, 0.7);
    reused.input_mut().contact[2] = [true, false, false, true];
    reused.input_mut().hazard = Some(GlobalCbfInput {
        direction_xy: Vector2::x(),
        boundary_point_xy: Vector2::new(0.6, 0.0),
    });
    reused.solve().unwrap();
    // Second instance: different contacts, plane, slope, no hazard.
    let second = |mpc: &mut Mpc| {
        let input = mpc.input_mut();
        input.contact.fill([true; 4]);
        input.contact[0] = [false, true, true, false];
        input.hazard = None;
        input.slope = Some(LocalCbfInput {
            pitch: -0.1,
            roll: 0.05,
        });
        input.plane =
            Plane::through_point(&Vector3::zeros(), &Vector3::new(0.1, 0.05, 1.0)).unwrap();
        input.x0[8] = 0.3;
    };
    second(&mut reused);
    let a = reused.solve().unwrap().forces;
    let mut fresh = standing_mpc(MpcConfig::default());
    moving_reference(&mut fresh, 0.7);
    second(&mut fresh);
    let b = fresh.solve().unwrap().forces;
    for leg in 0..4 {
        assert!(
            (a[leg] - b[leg]).norm() < 1e-6,
            "leg {leg}: {} vs {}",
            a[leg],
            b[leg]
        );
    }
    assert_eq!(reused.qp_data(), fresh.qp_data());
}
