//! Tick-level tests of the safe actions for states outside the model (issue: never throw
//! mid-walk) and of the drop layer the feet fill (open loop on standing-robot readings).

use super::*;

// The same readings as tests.rs (a second copy of the module, by path, keeps tests.rs as it is).
#[allow(clippy::duplicate_mod)]
#[path = "../../../benches/common/standing_robot.rs"]
mod standing_robot;
use standing_robot::{sensors, trot};

fn truth_controller() -> Controller {
    let cfg = ControllerConfig {
        state_source: StateSource::Truth,
        ..ControllerConfig::default()
    };
    let mut c = Controller::new(cfg).unwrap();
    let s0 = sensors(0);
    c.reset(Vector3::new(0.0, 0.0, 0.285), s0.quaternion, &s0.q)
        .unwrap();
    c
}

fn base_at(z: f64, plane: Plane) -> SuppliedBaseState {
    SuppliedBaseState {
        position: Vector3::new(0.0, 0.0, z),
        quaternion: [1.0, 0.0, 0.0, 0.0],
        velocity: Vector3::new(0.3, 0.0, 0.0),
        omega_body: Vector3::zeros(),
        plane,
    }
}

#[test]
fn a_trunk_below_the_support_plane_steps_in_place_and_is_counted_not_raised() {
    let mut c = truth_controller();
    // Trotting on flat ground, then the plane jumps 0.5 m above the trunk (the robot walked off
    // a plateau side the map never held: the plane is still the plateau's).
    for k in 0..300 {
        c.step(
            &sensors(k),
            &trot(),
            Some(&base_at(0.285, Plane::flat(0.0))),
        )
        .unwrap();
    }
    assert_eq!(c.status.trunk_below_plane_ticks, 0);
    assert_eq!(c.status.foothold_fallbacks, 0);
    for k in 300..600 {
        let out = c
            .step(
                &sensors(k),
                &trot(),
                Some(&base_at(0.285, Plane::flat(0.8))),
            )
            .expect("a state outside the model is not an error");
        assert!(out.tau.iter().all(|t| t.is_finite()));
    }
    assert_eq!(c.status.trunk_below_plane_ticks, 300);
    assert!(
        c.status.foothold_fallbacks >= 300,
        "{}",
        c.status.foothold_fallbacks
    );
    // Invalid input is still an error naming the field.
    let bad = SuppliedBaseState {
        position: Vector3::new(f64::NAN, 0.0, 0.0),
        ..base_at(0.285, Plane::flat(0.0))
    };
    let e = c.step(&sensors(600), &trot(), Some(&bad)).unwrap_err();
    assert!(e.to_string().contains("base.position"), "{e}");
}

#[test]
fn a_stance_foot_without_ground_marks_drops_ahead_and_the_hazard_search_finds_them() {
    let mut c = truth_controller();
    let mut s = sensors(0);
    // The trunk 0.1 m lower than its standing height and pitched 0.2 rad nose down: the rear
    // feet carry the robot on the plane, the front feet (FR, FL) read no force ~7 cm below it
    // and below the ground the rear feet stand on.
    s.foot_force = [0.0, 0.0, 32.0, 32.0];
    let pitch = 0.2_f64;
    let rot = Rotation3::from_axis_angle(&Vector3::y_axis(), pitch);
    let mut base = base_at(0.185, Plane::flat(0.0));
    base.quaternion = [(0.5 * pitch).cos(), 0.0, (0.5 * pitch).sin(), 0.0];
    let rear = base.position + rot * crate::robot::foot_position(Leg::RR, &s.leg_q(2));
    base.plane = Plane::flat(rear.z - crate::robot::FOOT_RADIUS);
    let mut recovered = [false; NUM_LEGS];
    let mut probed = false;
    for _ in 0..200 {
        c.step(&s, &trot(), Some(&base)).unwrap();
        for (i, r) in recovered.iter_mut().enumerate() {
            // A missed leg leaves the stance: it swings back onto known ground.
            *r |= c.ground.recovery[i].is_some() && c.gait.contacts()[i] && !c.stance_legs()[i];
        }
        probed |= c.ground.probe.iter().any(Option::is_some);
    }
    // Each front foot probed first, found nothing and swung back.
    assert!(probed);
    assert_eq!(recovered, [true, true, false, false]);
    assert!(c.status.ground_misses > 0);
    assert!(c.drops().marked_count() > 0);
    // Marked ahead of the front feet (x ~ 0.19 m): the global CBF's hazard is the drop.
    let h = c.status.hazard.expect("a hazard from the drop cells");
    assert!(h.s.x > 0.1 && h.s.x < 0.5, "{h:?}");
    assert!(
        (h.s.x - h.s_prime.x - 0.3).abs() < 1e-9 && h.s_prime.y == h.s.y,
        "{h:?}"
    );
}

/// Open-loop readings of a trunk pitched nose down with the front feet `drop_m` below the rear
/// ones' plane, the front feet reading `front_force` (N).
fn front_feet_low(drop_m: f64, front_force: f64) -> (SensorInput, SuppliedBaseState) {
    let mut s = sensors(0);
    s.foot_force = [front_force, front_force, 32.0, 32.0];
    let rear_body = crate::robot::foot_position(Leg::RR, &s.leg_q(2));
    let front_body = crate::robot::foot_position(Leg::FR, &s.leg_q(0));
    // Pitch that puts the front feet drop_m below the rear ones.
    let pitch = (drop_m / (front_body.x - rear_body.x)).asin();
    let rot = Rotation3::from_axis_angle(&Vector3::y_axis(), pitch);
    let mut base = base_at(0.25, Plane::flat(0.0));
    base.quaternion = [(0.5 * pitch).cos(), 0.0, (0.5 * pitch).sin(), 0.0];
    let rear = base.position + rot * rear_body;
    base.plane = Plane::flat(rear.z - crate::robot::FOOT_RADIUS);
    (s, base)
}

#[test]
fn a_probing_foot_that_finds_loaded_ground_within_the_step_down_depth_is_a_step_not_a_drop() {
    let mut c = truth_controller();
    for k in 0..300 {
        c.step(
            &sensors(k),
            &trot(),
            Some(&base_at(0.285, Plane::flat(0.0))),
        )
        .unwrap();
    }
    // The front feet 8 cm below the plane: no force at first (a blind step down), then loaded.
    let (airborne, base) = front_feet_low(0.08, 0.0);
    let (loaded, _) = front_feet_low(0.08, 40.0);
    let mut held = false;
    for k in 0..400 {
        let s = if k % 200 < 12 { &airborne } else { &loaded };
        c.step(s, &trot(), Some(&base)).unwrap();
        held |= c.status.hazard.is_some();
    }
    assert!(c.status.ground_probes > 0, "{:?}", c.status.ground_probes);
    assert_eq!(c.status.ground_misses, 0, "no drop is called");
    assert!(c.ground.recovery.iter().all(Option::is_none));
    // The provisional strip braked while the feet searched, and was withdrawn.
    assert!(held);
    let front = c.status.base_position + nalgebra::Vector3::new(0.2, 0.0, 0.0);
    assert!(!c
        .drops()
        .is_drop_at(c.estimator().map(), front.x + 0.05, 0.0));
}

#[test]
fn a_probing_foot_without_ground_past_the_probe_depth_confirms_a_drop() {
    let mut c = truth_controller();
    for k in 0..300 {
        c.step(
            &sensors(k),
            &trot(),
            Some(&base_at(0.285, Plane::flat(0.0))),
        )
        .unwrap();
    }
    let (s, base) = front_feet_low(0.16, 0.0);
    for _ in 0..200 {
        c.step(&s, &trot(), Some(&base)).unwrap();
    }
    assert!(c.status.ground_probes > 0 && c.status.ground_misses > 0);
    assert_eq!(c.status.steps_down_found, 0);
    assert!(c.drops().marked_count() > 0);
}

#[test]
fn the_missing_ground_detection_makes_no_allocation_while_probing_and_recovering() {
    let mut c = truth_controller();
    for k in 0..300 {
        c.step(
            &sensors(k),
            &trot(),
            Some(&base_at(0.285, Plane::flat(0.0))),
        )
        .unwrap();
    }
    let (s, supplied) = front_feet_low(0.16, 0.0);
    c.step(&s, &trot(), Some(&supplied)).unwrap();
    let base = c.base_state(&s, Some(&supplied)).unwrap();
    let v = Vector2::new(0.3, 0.0);
    let info = allocation_counter::measure(|| {
        for _ in 0..400 {
            std::hint::black_box(c.detect_missing_ground(&s, &base, &v));
            c.gait.advance(c.cfg.dt).unwrap();
        }
    });
    assert_eq!(info.count_total, 0, "{info:?}");
    assert!(c.status.ground_probes > 2 && c.status.ground_misses > 2);
}
