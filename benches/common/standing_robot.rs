//! Sensor readings of a Go1 standing still on flat ground at the home pose, for tick-level
//! tests and benchmarks of the controller (open loop: the same readings every tick, with a
//! small deterministic wobble so that no two ticks are identical).

use proprio_safe::controller::{SensorInput, UserCommand};
use proprio_safe::robot::HOME_POSE;
use proprio_safe::GaitKind;

/// Readings at tick `k`.
pub fn sensors(k: u64) -> SensorInput {
    let wobble = 1e-3 * ((k as f64) * 0.37).sin();
    let mut q = [0.0; 12];
    for leg in 0..4 {
        for j in 0..3 {
            q[3 * leg + j] = HOME_POSE[j] + wobble;
        }
    }
    SensorInput {
        quaternion: [1.0, 0.0, 0.0, 0.0],
        gyroscope: [wobble, -wobble, 0.0],
        accelerometer: [0.0, 0.0, 9.81 + wobble],
        q,
        dq: [wobble; 12],
        foot_force: [32.0; 4],
    }
}

/// A trot command.
pub fn trot() -> UserCommand {
    UserCommand {
        vx: 0.3,
        gait: GaitKind::Trot,
        ..UserCommand::default()
    }
}
