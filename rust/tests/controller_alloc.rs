//! The controller tick makes no heap allocation after warm-up, except clarabel's fixed
//! per-solve allocation on ticks that re-solve the MPC (counted with a counting allocator).

#[path = "../../benches/common/standing_robot.rs"]
mod standing_robot;

use nalgebra::{Vector2, Vector3};
use proprio_safe::controller::{Controller, ControllerConfig, MpcExecution};
use proprio_safe::swing::clearance::ClearanceParams;
use proprio_safe::swing::cleared::ClearedSwings;
use proprio_safe::swing::touchdown::mark_step;
use proprio_safe::swing::{SwingTrajectory, DEFAULT_APEX_HEIGHT_M};
use proprio_safe::terrain::{CellIndex, MapConfig, TerrainMap};

/// Allocations clarabel 0.11.1 makes per solve() (its timer tree).
const CLARABEL_ALLOCATIONS_PER_SOLVE: u64 = 1;

#[test]
fn controller_tick_allocates_only_clarabels_fixed_amount_per_solve() {
    check_allocations(ControllerConfig::default());
}

#[test]
fn sync_tick_with_latency_allocates_only_clarabels_fixed_amount_per_solve() {
    // Solutions held back 20 ticks wait in the preallocated ring (two or three at a time).
    check_allocations(ControllerConfig {
        mpc_execution: MpcExecution::Sync,
        mpc_latency_ticks: Some(20),
        ..ControllerConfig::default()
    });
}

fn check_allocations(cfg: ControllerConfig) {
    let mut c = Controller::new(cfg).unwrap();
    let s0 = standing_robot::sensors(0);
    c.reset(Vector3::new(0.0, 0.0, 0.285), s0.quaternion, &s0.q)
        .unwrap();
    let cmd = standing_robot::trot();
    // Warm-up: gait start, first solves, clarabel's timer tree.
    for k in 0..500 {
        c.step(&standing_robot::sensors(k), &cmd, None).unwrap();
    }
    let (mut solve_ticks, mut other_ticks) = (0, 0);
    for k in 500..2500 {
        let sensors = standing_robot::sensors(k);
        let (solves_before, warm_before) =
            (c.status().mpc_solves, c.status().mpc_active_set_solves);
        let info = allocation_counter::measure(|| {
            c.step(&sensors, &cmd, None).unwrap();
        });
        let solved = c.status().mpc_solves - solves_before;
        // A solve answered from the predicted active set allocates nothing.
        let interior_point = solved - (c.status().mpc_active_set_solves - warm_before);
        assert_eq!(
            info.count_total,
            interior_point * CLARABEL_ALLOCATIONS_PER_SOLVE,
            "tick {k}: {solved} solves, {interior_point} by clarabel"
        );
        assert_eq!(info.count_current, 0, "tick {k} leaked");
        if solved > 0 {
            solve_ticks += 1;
        } else {
            other_ticks += 1;
        }
    }
    // Both kinds of tick were exercised.
    assert!(
        solve_ticks > 100 && other_ticks > 1000,
        "{solve_ticks} / {other_ticks}"
    );
}

#[test]
fn swing_clearance_over_a_step_and_its_map_write_do_not_allocate() {
    // The controller's clearance path (ClearedSwings::update: target onto the map, sweeps with
    // parry casts, apex rate limit) and the early-touchdown write, over a 0.10 m step the map
    // holds: on the flat map of the standing robot no triangle reaches the swept boxes.
    let mut map = TerrainMap::new(&MapConfig::default()).unwrap();
    for iy in -20..20 {
        for ix in -20..20 {
            let z = if ix < 2 { 0.0 } else { 0.10 };
            map.set(CellIndex { ix, iy }, z, 1.0);
        }
    }
    // The stairs experiment's margin (the key is off by default).
    let on = ClearanceParams { margin_m: 0.03 };
    let mut cleared = ClearedSwings::new(on, DEFAULT_APEX_HEIGHT_M, 0.02);
    let target = Vector3::new(0.30, 0.1, 0.12);
    let mut traj = SwingTrajectory::new(
        Vector3::new(0.035, 0.1, 0.02),
        target,
        DEFAULT_APEX_HEIGHT_M,
    )
    .unwrap();
    cleared.start(0);
    let mut casts = 0;
    let info = allocation_counter::measure(|| {
        for k in 0..100 {
            let c = cleared.update(0, &mut traj, &map, target).unwrap();
            casts += c.casts;
            std::hint::black_box(traj.sample(k as f64 / 100.0, 0.2).unwrap());
        }
        let foot = Vector3::new(0.5, 0.1, 0.14);
        std::hint::black_box(mark_step(&mut map, &foot, &Vector2::x(), 0.12, 50.0));
    });
    assert_eq!(info.count_total, 0);
    assert!(casts > 50, "only {casts} casts");
    assert!(
        traj.apex_height() > DEFAULT_APEX_HEIGHT_M,
        "the swing was raised"
    );
}

#[test]
fn probing_for_missing_ground_and_recovering_from_a_drop_do_not_allocate() {
    use nalgebra::Rotation3;
    use proprio_safe::controller::{StateSource, SuppliedBaseState};
    use proprio_safe::plane::Plane;
    use proprio_safe::robot::{foot_position, Leg, FOOT_RADIUS};

    let cfg = ControllerConfig {
        state_source: StateSource::Truth,
        ..ControllerConfig::default()
    };
    let mut c = Controller::new(cfg).unwrap();
    let s0 = standing_robot::sensors(0);
    c.reset(Vector3::new(0.0, 0.0, 0.285), s0.quaternion, &s0.q)
        .unwrap();
    let cmd = standing_robot::trot();
    let flat = SuppliedBaseState {
        position: Vector3::new(0.0, 0.0, 0.285),
        quaternion: [1.0, 0.0, 0.0, 0.0],
        velocity: Vector3::new(0.3, 0.0, 0.0),
        omega_body: Vector3::zeros(),
        plane: Plane::flat(0.0),
    };
    for k in 0..500 {
        c.step(&standing_robot::sensors(k), &cmd, Some(&flat))
            .unwrap();
    }
    // The trunk pitched nose down over a drop: the rear feet carry it on the plane, the front
    // feet read no force well below it (as in the controller's safety tests).
    let pitch = 0.2_f64;
    let rot = Rotation3::from_axis_angle(&Vector3::y_axis(), pitch);
    let mut s = standing_robot::sensors(0);
    s.foot_force = [0.0, 0.0, 32.0, 32.0];
    let mut base = SuppliedBaseState {
        position: Vector3::new(0.0, 0.0, 0.185),
        quaternion: [(0.5 * pitch).cos(), 0.0, (0.5 * pitch).sin(), 0.0],
        ..flat
    };
    let rear = base.position + rot * foot_position(Leg::RR, &s.leg_q(2));
    base.plane = Plane::flat(rear.z - FOOT_RADIUS);
    for _ in 0..50 {
        c.step(&s, &cmd, Some(&base)).unwrap();
    }
    // Ticks without an MPC solve: the probes, the drops confirmed and the recoveries run in
    // them and allocate nothing. (A solve of the relaxed barrier problem a drop under a front
    // foot poses is clarabel's; it allocated several hundred times in this run.)
    let mut quiet = 0;
    for k in 0..400 {
        let solves_before = c.status().mpc_solves;
        let info = allocation_counter::measure(|| {
            c.step(&s, &cmd, Some(&base)).unwrap();
        });
        if c.status().mpc_solves == solves_before {
            assert_eq!(info.count_total, 0, "tick {k}");
            quiet += 1;
        }
    }
    assert!(quiet > 300, "{quiet}");
    let st = c.status();
    assert!(st.ground_probes > 2 && st.ground_misses > 2, "{st:?}");
}
