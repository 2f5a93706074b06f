//! Tick-level tests of the MPC execution modes and of the motor-law torque limit (open loop on
//! standing-robot readings).

use std::time::{Duration, Instant};

use super::*;
use crate::mpc::Fallback;

// The standing-robot readings and the trot command shared with the benchmarks and the
// integration tests (they name the crate `proprio_safe`, see lib.rs).
#[path = "../../../benches/common/standing_robot.rs"]
mod standing_robot;
use standing_robot::{sensors, trot};

fn controller(execution: MpcExecution, latency: Option<u32>) -> Controller {
    let cfg = ControllerConfig {
        mpc_execution: execution,
        mpc_latency_ticks: latency,
        ..ControllerConfig::default()
    };
    let mut c = Controller::new(cfg).unwrap();
    let s0 = sensors(0);
    c.reset(Vector3::new(0.0, 0.0, 0.285), s0.quaternion, &s0.q)
        .unwrap();
    c
}

/// Motor outputs of `ticks` trot ticks.
fn run(c: &mut Controller, ticks: u64) -> Vec<MotorOutput> {
    (0..ticks)
        .map(|k| *c.step(&sensors(k), &trot(), None).unwrap())
        .collect()
}

#[test]
fn sync_without_latency_applies_step_zero_of_the_newest_solve_every_tick() {
    // Today's behaviour: the u_0 of the newest solve is held until the next solve.
    let mut c = controller(MpcExecution::Sync, None);
    for k in 0..1200 {
        c.step(&sensors(k), &trot(), None).unwrap();
        let sol = c.mpc.current();
        assert!(sol.usable(), "tick {k}");
        assert!(k - sol.built_tick < c.cfg.solve_every_ticks, "tick {k}");
        assert_eq!(c.status.mpc_applied_step, Some(0), "tick {k}");
        for (i, &down) in c.gait.contacts().iter().enumerate() {
            if down {
                assert_eq!(c.status.forces[i], sol.force_plan[0][i], "tick {k} leg {i}");
            }
        }
    }
    assert_eq!(c.status.mpc_fallback_count, 0);
    assert_eq!(c.status.mpc_problems, c.status.mpc_solves);
}

#[test]
fn sync_with_latency_zero_equals_sync_without_latency_bit_for_bit() {
    let a = run(&mut controller(MpcExecution::Sync, None), 1500);
    let b = run(&mut controller(MpcExecution::Sync, Some(0)), 1500);
    assert_eq!(a, b);
}

#[test]
fn a_late_solution_is_applied_at_the_horizon_step_of_its_age() {
    // Standing (all feet down, no switches), one solve per MPC step, 30 ticks of latency:
    // every solution is applied 30..46 ticks after its state, i.e. at steps 1 and 2.
    let cfg = ControllerConfig {
        solve_every_ticks: 17,
        mpc_latency_ticks: Some(30),
        ..ControllerConfig::default()
    };
    let mut c = Controller::new(cfg).unwrap();
    let s0 = sensors(0);
    c.reset(Vector3::new(0.0, 0.0, 0.285), s0.quaternion, &s0.q)
        .unwrap();
    let stand = UserCommand {
        gait: crate::gait::GaitKind::Stand,
        ..UserCommand::default()
    };
    let mut seen = [false; 3];
    for k in 0..400u64 {
        c.step(&sensors(k), &stand, None).unwrap();
        if k < 30 {
            assert_eq!(c.status.mpc_fallback, Some(Fallback::EqualLoad), "tick {k}");
            continue;
        }
        let sol = c.mpc.current();
        let age = k - sol.built_tick;
        assert!((30..47).contains(&age), "tick {k}: age {age}");
        let step = plan::horizon_step(age, c.cfg.dt, c.cfg.mpc.dt);
        assert_eq!(c.status.mpc_applied_step, Some(step), "tick {k}");
        assert_eq!(c.status.forces, sol.force_plan[step], "tick {k}");
        let expected_age = age as f64 * c.cfg.dt;
        assert_eq!(c.status.mpc_solution_age_s, Some(expected_age));
        seen[step] = true;
    }
    assert_eq!(seen, [false, true, true]);
    assert_eq!(c.status.mpc_fallback_count, 30);
}

#[test]
fn async_with_latency_is_bit_reproducible_and_equals_sync_with_the_same_latency() {
    let a = run(&mut controller(MpcExecution::Async, Some(3)), 1200);
    let b = run(&mut controller(MpcExecution::Async, Some(3)), 1200);
    let s = run(&mut controller(MpcExecution::Sync, Some(3)), 1200);
    assert!(a == b, "two async runs differ");
    assert!(a == s, "async and sync with the same latency differ");
    // A latency longer than the solve interval (8 ticks) queues solutions: still identical.
    let a = run(&mut controller(MpcExecution::Async, Some(20)), 600);
    let s = run(&mut controller(MpcExecution::Sync, Some(20)), 600);
    assert!(a == s, "latency 20 differs");
}

#[test]
fn a_stalled_solver_falls_back_counts_stale_ticks_and_drops_superseded_problems() {
    let mut c = controller(MpcExecution::Async, None);
    // Real time: let a few solutions arrive (ticks paced at 2 ms).
    let t0 = Instant::now();
    let mut k = 0;
    while c.status.mpc_solves < 3 {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "no solution arrived"
        );
        c.step(&sensors(k), &trot(), None).unwrap();
        k += 1;
        std::thread::sleep(Duration::from_millis(2));
    }
    let solves = c.status.mpc_solves;
    let fallbacks = c.status.mpc_fallback_count;
    c.mpc.set_worker_stall(Duration::from_secs(60));
    // Let the worker take its next problem and stall on it, then tick on without it.
    let n_steps = c.cfg.mpc.horizon as u64 * c.cfg.ticks_per_mpc_step();
    for _ in 0..n_steps + 120 {
        let out = *c.step(&sensors(k), &trot(), None).unwrap();
        out.check_finite().unwrap();
        k += 1;
    }
    let st = c.status;
    assert!(
        st.mpc_solves <= solves + 1,
        "{} -> {}",
        solves,
        st.mpc_solves
    );
    assert!(st.mpc_stale_count >= 50, "stale {}", st.mpc_stale_count);
    assert!(st.mpc_fallback_count >= fallbacks + 50);
    assert!(st.mpc_fallback.is_some());
    assert!(
        st.mpc_dropped_problems > 10,
        "dropped {}",
        st.mpc_dropped_problems
    );
    assert!(st.mpc_solution_age_s.unwrap() > c.cfg.mpc.dt * c.cfg.mpc.horizon as f64);
    // Fallback forces are finite and carry the weight on the stance feet.
    let fz: f64 = st.forces.iter().map(|f| f.z).sum();
    assert!(fz > 0.5 * c.cfg.mpc.mass * crate::mpc::GRAVITY, "{fz}");
}

#[test]
fn dropping_an_async_controller_joins_its_solver_thread() {
    let mut c = controller(MpcExecution::Async, None);
    run(&mut c, 50);
    let probe = c.mpc.exit_probe().unwrap();
    assert!(!probe.thread_exited());
    // Stall the worker inside a solve, so that it is still running when the drop begins.
    c.mpc.set_worker_stall(Duration::from_secs(60));
    run(&mut c, 20);
    std::thread::sleep(Duration::from_millis(20));
    let t0 = Instant::now();
    drop(c);
    assert!(
        t0.elapsed() < Duration::from_secs(30),
        "the stall was not interrupted"
    );
    assert!(
        probe.thread_exited(),
        "the drop returned before the thread ended"
    );
}

#[test]
fn reset_forgets_solutions_in_flight() {
    let mut c = controller(MpcExecution::Async, Some(5));
    run(&mut c, 300);
    let s0 = sensors(0);
    c.reset(Vector3::new(0.0, 0.0, 0.285), s0.quaternion, &s0.q)
        .unwrap();
    assert!(!c.mpc.current().usable());
    let again = run(&mut c, 300);
    let fresh = run(&mut controller(MpcExecution::Async, Some(5)), 300);
    assert!(again == fresh);
}

#[test]
fn a_latency_beyond_the_horizon_is_rejected_naming_the_field() {
    let cfg = ControllerConfig {
        mpc_latency_ticks: Some(171),
        ..ControllerConfig::default()
    };
    let e = Controller::new(cfg).err().unwrap().to_string();
    assert!(e.starts_with("mpc.latency_ticks"), "{e}");
    let ok = ControllerConfig {
        mpc_latency_ticks: Some(170),
        ..ControllerConfig::default()
    };
    assert!(ok.validate().is_ok());
}

#[test]
fn a_fast_swing_joint_keeps_the_motor_law_torque_within_the_limit_at_the_measured_state() {
    // A swing thigh measured at 60 rad/s (a stumble, a kick): the velocity error times the swing
    // kd exceeds twice the thigh limit, the case in which a clamp of the feed-forward torque
    // alone left tau_ff + kd (dq_des - dq) past the limit (the runner's guard then damped the
    // robot mid-walk).
    let mut c = controller(MpcExecution::Sync, None);
    let mut checked = 0;
    for k in 0..400 {
        let mut s = sensors(k);
        let swinging = c.gait.contacts().map(|down| !down);
        for (leg, &swing) in swinging.iter().enumerate() {
            if swing {
                s.dq[3 * leg + 1] = 60.0;
            }
        }
        let out = *c.step(&s, &trot(), None).unwrap();
        for m in 0..12 {
            let law =
                out.tau[m] + out.kp[m] * (out.q[m] - s.q[m]) + out.kd[m] * (out.dq[m] - s.dq[m]);
            let limit = TORQUE_LIMITS[m % 3];
            assert!(
                law.abs() <= limit * (1.0 + 1e-12),
                "tick {k} motor {m}: motor-law torque {law} beyond {limit}"
            );
        }
        checked += swinging.iter().filter(|&&s| s).count();
    }
    assert!(checked > 100, "only {checked} swing-leg ticks checked");
}
