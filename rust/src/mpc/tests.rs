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

    good.set_max_iter_for_test(1);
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

// ---- condensed formulation against the full one ----

/// SplitMix64 for seeded instances.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        lo + (hi - lo) * (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Gait {
    Trot,
    Walk,
    Pace,
    Bound,
    Stand,
}

/// Contacts of `gait` at step k with phase offset `phase` (FR, FL, RR, RL).
fn gait_contact(gait: Gait, k: usize, phase: usize) -> [bool; 4] {
    let first = ((k + phase) / 5) % 2 == 0;
    match gait {
        Gait::Trot => [first, !first, !first, first],
        Gait::Pace => [first, !first, first, !first],
        Gait::Bound => [first, first, !first, !first],
        // One leg in swing at a time, 2-3 steps each: RL, FR, RR, FL.
        Gait::Walk => {
            let swing = [3, 0, 2, 1][((k + phase) / 3) % 4];
            let mut c = [true; 4];
            c[swing] = false;
            c
        }
        Gait::Stand => [true; 4],
    }
}

/// A varied instance on a plane tilted up to 20 deg; `hazard_ahead` is the distance of the hazard
/// (None: no hazard), `slope`: whether the slope rows are given.
fn random_instance(
    seed: u64,
    gait: Gait,
    hazard_ahead: Option<f64>,
    slope: bool,
    input: &mut MpcInput,
) {
    let mut rng = Rng(seed);
    let dt = MpcConfig::default().dt;
    let tilt = rng.uniform(0.0, 20f64.to_radians());
    let az = rng.uniform(-3.1, 3.1);
    let normal = Vector3::new(tilt.sin() * az.cos(), tilt.sin() * az.sin(), tilt.cos());
    input.plane = Plane::through_point(&Vector3::zeros(), &normal).unwrap();
    let yaw = rng.uniform(-3.1, 3.1);
    let (pitch, roll) = input.plane.pitch_roll_at_yaw(yaw);
    let (px, py) = (rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
    let cmd = Vector2::new(yaw.cos(), yaw.sin()) * rng.uniform(0.1, 1.0);
    let yaw_rate = rng.uniform(-0.8, 0.8);
    let x0 = &mut input.x0;
    *x0 = SVector::zeros();
    x0[0] = roll + rng.uniform(-0.05, 0.05);
    x0[1] = pitch + rng.uniform(-0.05, 0.05);
    x0[2] = yaw;
    x0[3] = px;
    x0[4] = py;
    x0[5] = input.plane.height_at(px, py) + 0.29;
    for j in 6..9 {
        x0[j] = rng.uniform(-0.3, 0.3);
    }
    x0[9] = cmd.x + rng.uniform(-0.2, 0.2);
    x0[10] = cmd.y + rng.uniform(-0.2, 0.2);
    let phase = rng.uniform(0.0, 10.0) as usize;
    for k in 0..input.x_ref.len() {
        let t = dt * (k + 1) as f64;
        let p = Vector2::new(px, py) + cmd * t;
        let x = &mut input.x_ref[k];
        *x = SVector::zeros();
        x[0] = roll;
        x[1] = pitch;
        x[2] = yaw + yaw_rate * t;
        x[3] = p.x;
        x[4] = p.y;
        x[5] = input.plane.height_at(p.x, p.y) + 0.29;
        x[8] = yaw_rate;
        x[9] = cmd.x;
        x[10] = cmd.y;
        let (s, c) = (yaw + yaw_rate * dt * k as f64).sin_cos();
        for (leg, l) in levers().iter().enumerate() {
            let (bx, by) = (
                l.x + rng.uniform(-0.04, 0.04),
                l.y + rng.uniform(-0.03, 0.03),
            );
            input.foot_lever[k][leg] = Vector3::new(c * bx - s * by, s * bx + c * by, -0.29);
        }
        input.contact[k] = gait_contact(gait, k, phase);
    }
    input.hazard = hazard_ahead.map(|ahead| {
        let d = cmd.normalize();
        GlobalCbfInput {
            direction_xy: d,
            boundary_point_xy: Vector2::new(px, py) + d * ahead,
        }
    });
    input.slope = slope.then_some(LocalCbfInput { pitch, roll });
}

fn condensed() -> MpcConfig {
    MpcConfig {
        formulation: MpcFormulation::Condensed,
        ..MpcConfig::default()
    }
}

fn tight(formulation: MpcFormulation) -> MpcConfig {
    MpcConfig {
        tol: 1e-10,
        max_iter: 200,
        formulation,
        ..MpcConfig::default()
    }
}

/// Relative force difference normalised by max(|f|, 1 N) over the whole plan.
fn plan_diff(a: &[[Vector3<f64>; 4]], b: &[[Vector3<f64>; 4]]) -> f64 {
    let (mut d, mut n) = (0.0f64, 0.0f64);
    for (pa, pb) in a.iter().zip(b) {
        for (fa, fb) in pa.iter().zip(pb) {
            d += (fa - fb).norm_squared();
            n += fb.norm_squared();
        }
    }
    d.sqrt() / n.sqrt().max(1.0)
}

#[test]
fn reduced_formulations_give_the_full_formulations_forces_on_random_instances() {
    let mut full = Mpc::new(tight(MpcFormulation::Full)).unwrap();
    let mut reduced =
        [MpcFormulation::Sparse, MpcFormulation::Condensed].map(|f| Mpc::new(tight(f)).unwrap());
    let gaits = [Gait::Trot, Gait::Walk, Gait::Pace, Gait::Bound, Gait::Stand];
    let (mut worst, mut worst_x, mut count, mut relaxed) = ([0.0f64; 2], [0.0f64; 2], 0, 0);
    for seed in 0..60u64 {
        let gait = gaits[seed as usize % gaits.len()];
        // Hazard near (often active or relaxed), far, or absent; slope rows on or off.
        let hazard = match seed % 3 {
            0 => Some(0.2 + 0.1 * (seed % 5) as f64),
            1 => Some(1.5),
            _ => None,
        };
        let slope = seed % 4 != 3;
        random_instance(seed, gait, hazard, slope, full.input_mut());
        let a = full.solve().unwrap().clone();
        assert!(a.status.is_solution(), "seed {seed}: {}", a.status);
        for (m, mpc) in reduced.iter_mut().enumerate() {
            *mpc.input_mut() = full.input().clone();
            let name = mpc.config().formulation.name();
            let b = mpc.solve().unwrap();
            assert!(b.status.is_solution(), "{name} seed {seed}: {}", b.status);
            let d = plan_diff(&b.force_plan, &a.force_plan);
            // Measured at tol 1e-10 with the robot model's composite mass and inertia (the
            // default model): sparse <= 7.9e-5, condensed <= 6.6e-5 (4.3e-6 with the former
            // 12.743 kg model); the internal-force directions are nearly free: R = 1e-5.
            let bound = [2e-4, 2e-4][m];
            assert!(
                d < bound,
                "{name} seed {seed} ({gait:?}): plan differs by {d:.2e}"
            );
            let ds = (b.max_slack - a.max_slack).abs();
            assert!(
                ds < 1e-6 * a.max_slack.max(1.0),
                "{name} seed {seed}: slack"
            );
            assert_eq!(a.relaxed, b.relaxed, "{name} seed {seed}");
            for (xa, xb) in a.predicted.iter().zip(&b.predicted) {
                let e = (xa - xb).amax();
                worst_x[m] = worst_x[m].max(e);
                // Measured <= 1.12e-4 (sparse, seed 6) with the composite model.
                assert!(e < 2e-4, "{name} seed {seed}: predicted differs by {e:.2e}");
            }
            worst[m] = worst[m].max(d);
        }
        count += 1;
        relaxed += usize::from(a.relaxed);
    }
    println!(
        "sparse, condensed vs full: {count} instances ({relaxed} relaxed), max plan difference \
         {:.2e}, {:.2e}, max predicted-state difference {:.2e}, {:.2e}",
        worst[0], worst[1], worst_x[0], worst_x[1]
    );
    assert!(relaxed > 0, "the set must include relaxed barrier rows");
}

#[test]
fn condensed_qp_has_only_stance_forces_and_active_rows() {
    let mut mpc = Mpc::new(condensed()).unwrap();
    random_instance(3, Gait::Pace, Some(1.0), true, mpc.input_mut());
    mpc.solve().unwrap();
    let qp = mpc.qp_data();
    let n = mpc.config().horizon;
    let stance: usize = mpc.input().contact.iter().flatten().filter(|&&s| s).count();
    // Pace: every support is one side, so only the pitch rows stay (2 per step) + 1 global.
    let cbf_rows = n * (1 + 2);
    assert_eq!(qp.p.ncols, 3 * stance + cbf_rows);
    assert_eq!(qp.zero_cone, 0);
    assert_eq!(qp.nonneg_cone, 6 * stance + 2 * cbf_rows);
    // Without hazard and slope, only the forces and their friction rows remain.
    mpc.input_mut().hazard = None;
    mpc.input_mut().slope = None;
    mpc.solve().unwrap();
    let qp = mpc.qp_data();
    assert_eq!((qp.p.ncols, qp.nonneg_cone), (3 * stance, 6 * stance));
}

#[test]
fn second_solve_of_a_pattern_reuses_its_solver() {
    let mut mpc = Mpc::new(condensed()).unwrap();
    let built = mpc.cache_stats().unwrap().builds;
    assert_eq!(built, 1, "Mpc::new sets up the nominal pattern");
    random_instance(1, Gait::Trot, Some(1.0), true, mpc.input_mut());
    mpc.solve().unwrap();
    assert_eq!(mpc.cache_stats().unwrap().builds, 2);
    // Same contact pattern and rows, other values: no build.
    let contact = mpc.input().contact.clone();
    random_instance(2, Gait::Trot, Some(0.6), true, mpc.input_mut());
    mpc.input_mut().contact.clone_from(&contact);
    let out = mpc.solve().unwrap();
    assert!(out.status.is_solution());
    let stats = mpc.cache_stats().unwrap();
    assert_eq!((stats.builds, stats.evictions), (2, 0));
    assert!(stats.hits >= 1);
    assert!(Mpc::new(tight(MpcFormulation::Full))
        .unwrap()
        .cache_stats()
        .is_none());
}

#[test]
fn force_plan_is_filled_and_zero_for_swing_legs() {
    for formulation in [
        MpcFormulation::Full,
        MpcFormulation::Sparse,
        MpcFormulation::Condensed,
    ] {
        let mut mpc = Mpc::new(MpcConfig {
            formulation,
            ..MpcConfig::default()
        })
        .unwrap();
        random_instance(5, Gait::Walk, None, true, mpc.input_mut());
        let contact = mpc.input().contact.clone();
        let out = mpc.solve().unwrap();
        assert!(out.status.is_solution());
        assert_eq!(out.force_plan.len(), contact.len());
        assert_eq!(out.forces, out.force_plan[0]);
        for (k, plan) in out.force_plan.iter().enumerate() {
            let fz: f64 = plan.iter().map(|f| f.z).sum();
            assert!(fz > 50.0, "{formulation:?} step {k}: total fz {fz}");
            for leg in 0..4 {
                if !contact[k][leg] {
                    assert_eq!(
                        plan[leg],
                        Vector3::zeros(),
                        "{formulation:?} step {k} leg {leg}"
                    );
                }
            }
        }
    }
}

#[test]
fn flight_phase_without_rows_solves_trivially() {
    let mut mpc = standing_mpc(condensed());
    mpc.input_mut().contact.fill([false; 4]);
    let out = mpc.solve().unwrap();
    assert_eq!(out.status, MpcStatus::Solved);
    assert_eq!(out.iterations, 0);
    assert!(out
        .force_plan
        .iter()
        .flatten()
        .all(|f| *f == Vector3::zeros()));
    // Ballistic prediction: falling under gravity.
    let last = out.predicted.last().unwrap();
    assert!(last[11] < -0.3, "vz {}", last[11]);
}

#[test]
fn mpc_is_send() {
    fn assert_send<T: Send>() {}
    assert_send::<Mpc>();
}

#[test]
fn sparse_qp_has_no_force_in_attitude_or_position_rows_one_slack_per_axis_and_no_fmin_row() {
    let mut mpc = Mpc::new(MpcConfig {
        formulation: MpcFormulation::Sparse,
        ..MpcConfig::default()
    })
    .unwrap();
    random_instance(3, Gait::Pace, Some(1.0), true, mpc.input_mut());
    assert!(mpc.solve().unwrap().status.is_solution());
    let qp = mpc.qp_data();
    let n = mpc.config().horizon;
    let stance: usize = mpc.input().contact.iter().flatten().filter(|&&s| s).count();
    // Pace: only the pitch axis is held, so one slack per step for its two local rows, plus the
    // global row's; f_min = 0, so five friction rows per stance foot.
    let (slacks, cbf_rows) = (2 * n, 3 * n);
    assert_eq!(qp.zero_cone, NX * n);
    assert_eq!(qp.p.ncols, NX * n + 3 * stance + slacks);
    assert_eq!(qp.nonneg_cone, 5 * stance + cbf_rows + slacks);
    // Force columns touch only the omega and v rows of the dynamics (trapezoidal form).
    for col in NX * n..NX * n + 3 * stance {
        for &row in &qp.a.rowval[qp.a.colptr[col]..qp.a.colptr[col + 1]] {
            assert!(
                row >= NX * n || row % NX >= 6,
                "force column {col} in row {row}"
            );
        }
    }
}

#[test]
fn a_failed_reduced_solve_is_solved_again_by_the_full_formulation() {
    let mut full = Mpc::new(MpcConfig {
        formulation: MpcFormulation::Full,
        ..MpcConfig::default()
    })
    .unwrap();
    // Without the predicted active set: the repeated instance would otherwise be answered from
    // it and never reach the starved interior-point solver.
    let mut sparse = Mpc::new(MpcConfig {
        formulation: MpcFormulation::Sparse,
        active_set: false,
        ..MpcConfig::default()
    })
    .unwrap();
    random_instance(11, Gait::Trot, Some(0.6), true, full.input_mut());
    *sparse.input_mut() = full.input().clone();
    let expected = full.solve().unwrap().clone();
    assert_eq!(expected.status, MpcStatus::Solved);
    sparse.solve().unwrap();
    // Starve only the pattern solvers (not the rescue) so that the next solve fails.
    let Backend::Pattern(c) = &mut sparse.backend else {
        panic!("sparse has a pattern backend");
    };
    let starved = MpcConfig {
        max_iter: 2,
        ..MpcConfig::default()
    };
    for q in c.cache.values_mut() {
        q.qp_mut().unwrap().set_settings_for_test(&starved);
    }
    let rescues = sparse.cache_stats().unwrap().rescues;
    let out = sparse.solve().unwrap();
    assert_eq!(out.status, MpcStatus::Solved);
    assert_eq!(out.forces, expected.forces);
    assert_eq!(out.force_plan, expected.force_plan);
    assert_eq!(sparse.cache_stats().unwrap().rescues, rescues + 1);
}

// ---- the predicted active set (super::active_set) ----

fn with_active_set(formulation: MpcFormulation, active_set: bool, tol: f64) -> MpcConfig {
    MpcConfig {
        formulation,
        active_set,
        tol,
        max_iter: 200,
        ..MpcConfig::default()
    }
}

/// The same instance solved twice: the second solve comes from the first one's active set, with
/// 0 iterations, and its plan is as close to the QP's optimum (a tight, 1e-10 interior-point
/// solve) as clarabel's own answer at the default tolerance is.
#[test]
fn a_repeated_instance_is_answered_from_its_active_set_with_the_optimal_forces() {
    let gaits = [Gait::Trot, Gait::Walk, Gait::Pace, Gait::Bound, Gait::Stand];
    for formulation in [MpcFormulation::Sparse, MpcFormulation::Full] {
        let mut mpc = Mpc::new(with_active_set(formulation, true, 1e-7)).unwrap();
        let mut plain = Mpc::new(with_active_set(formulation, false, 1e-7)).unwrap();
        let mut tight = Mpc::new(with_active_set(formulation, false, 1e-10)).unwrap();
        let (mut hits, mut worst, mut worst_plain) = (0, 0.0f64, 0.0f64);
        for seed in 0..40u64 {
            let hazard = (seed % 3 == 0).then_some(0.2 + 0.1 * (seed % 5) as f64);
            let gait = gaits[seed as usize % gaits.len()];
            random_instance(seed, gait, hazard, seed % 4 != 3, mpc.input_mut());
            mpc.solve().unwrap();
            let again = mpc.solve().unwrap().clone();
            *plain.input_mut() = mpc.input().clone();
            *tight.input_mut() = mpc.input().clone();
            let p = plain.solve().unwrap().clone();
            let t = tight.solve().unwrap();
            assert!(
                t.status.is_solution() && p.status.is_solution(),
                "seed {seed}"
            );
            if again.from_active_set {
                hits += 1;
                assert_eq!(again.iterations, 0);
                assert_eq!(again.status, MpcStatus::Solved);
                let d = plan_diff(&again.force_plan, &t.force_plan);
                let d_plain = plan_diff(&p.force_plan, &t.force_plan);
                (worst, worst_plain) = (worst.max(d), worst_plain.max(d_plain));
                // Nearly free internal-force directions (R = 1e-5) make both answers differ from
                // the tight one by up to a few 1e-2 on some instances; never more than clarabel's.
                assert!(
                    d <= 2.0 * d_plain + 2e-4,
                    "{formulation:?} seed {seed}: plan differs by {d:.2e} (clarabel {d_plain:.2e})"
                );
                assert_eq!(again.relaxed, t.relaxed, "seed {seed}");
            }
        }
        println!(
            "{formulation:?}: {hits} of 40 from the active set, max plan difference to a tight \
             solve {worst:.2e} (clarabel at the default tolerance {worst_plain:.2e})"
        );
        assert!(hits >= 32, "{formulation:?}: only {hits} of 40");
    }
}

/// A guess that no longer holds (a hazard moved close, so the global CBF row becomes active) is
/// rejected, and the solve is clarabel's: bit for bit the solve of an MPC without the active set
/// that saw the same instances.
#[test]
fn a_guess_that_no_longer_holds_is_rejected_and_clarabel_solves() {
    let mut mpc = Mpc::new(with_active_set(MpcFormulation::Sparse, true, 1e-7)).unwrap();
    let mut plain = Mpc::new(with_active_set(MpcFormulation::Sparse, false, 1e-7)).unwrap();
    for (step, ahead) in [(0, 3.0), (1, 3.0), (2, 0.15)] {
        random_instance(7, Gait::Trot, Some(ahead), true, mpc.input_mut());
        *plain.input_mut() = mpc.input().clone();
        let a = mpc.solve().unwrap().clone();
        let b = plain.solve().unwrap();
        match step {
            0 => assert!(!a.from_active_set, "no guess before the first solve"),
            1 => assert!(a.from_active_set, "the same instance again"),
            _ => {
                assert!(!a.from_active_set, "the barrier row is active now");
                assert!(a.relaxed || a.max_slack >= 0.0);
                assert_eq!(a.force_plan, b.force_plan);
                assert_eq!(a.iterations, b.iterations);
            }
        }
        assert!(b.iterations > 0);
    }
}
