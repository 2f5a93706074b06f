//! Seeded, varied MPC instances for the benchmark and the allocation test: trotting or standing
//! Go1-sized body, tilted planes up to 25 deg, hazard and slope rows active. Written into the
//! preallocated `MpcInput` without allocating.

use nalgebra::{Vector2, Vector3};
use proprio_safe::mpc::{GlobalCbfInput, LocalCbfInput, MpcInput};
use proprio_safe::Plane;

/// SplitMix64: a tiny deterministic generator (no external crate).
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Hip-corner signs (x, y) of the legs FR, FL, RR, RL.
const HIP_SIGNS: [(f64, f64); 4] = [(1.0, -1.0), (1.0, 1.0), (-1.0, -1.0), (-1.0, 1.0)];

/// Fills `input` with instance `seed` for a step length `dt`.
pub fn fill_instance(seed: u64, input: &mut MpcInput, dt: f64) {
    let mut rng = Rng::new(seed);
    let tilt = rng.uniform(0.0, 25f64.to_radians());
    let azimuth = rng.uniform(-std::f64::consts::PI, std::f64::consts::PI);
    let normal = Vector3::new(
        tilt.sin() * azimuth.cos(),
        tilt.sin() * azimuth.sin(),
        tilt.cos(),
    );
    input.plane = Plane {
        normal,
        d: rng.uniform(-0.2, 0.2),
    };
    let yaw = rng.uniform(-std::f64::consts::PI, std::f64::consts::PI);
    let (slope_pitch, slope_roll) = input.plane.pitch_roll_at_yaw(yaw);
    let px = rng.uniform(-1.0, 1.0);
    let py = rng.uniform(-1.0, 1.0);
    let height = rng.uniform(0.26, 0.31);
    let ground = input.plane.height_at(px, py);
    let x0 = &mut input.x0;
    x0[0] = slope_roll + rng.uniform(-0.05, 0.05);
    x0[1] = slope_pitch + rng.uniform(-0.05, 0.05);
    x0[2] = yaw;
    x0[3] = px;
    x0[4] = py;
    x0[5] = ground + height;
    for j in 6..9 {
        x0[j] = rng.uniform(-0.3, 0.3);
    }
    let cmd_body = Vector2::new(rng.uniform(-1.0, 1.0), rng.uniform(-0.3, 0.3));
    let yaw_rate = rng.uniform(-1.0, 1.0);
    let cmd_world = Vector2::new(
        yaw.cos() * cmd_body.x - yaw.sin() * cmd_body.y,
        yaw.sin() * cmd_body.x + yaw.cos() * cmd_body.y,
    );
    for j in 0..3 {
        input.x0[9 + j] = if j < 2 { cmd_world[j] } else { 0.0 } + rng.uniform(-0.2, 0.2);
    }
    let trotting = rng.uniform(0.0, 1.0) < 0.8;
    let phase = (rng.uniform(0.0, 10.0)) as usize;
    let n = input.x_ref.len();
    for k in 0..n {
        let t = dt * (k + 1) as f64;
        let yaw_k = yaw + yaw_rate * t;
        let p = Vector2::new(px, py) + cmd_world * t;
        let x = &mut input.x_ref[k];
        x.fill(0.0);
        x[0] = slope_roll;
        x[1] = slope_pitch;
        x[2] = yaw_k;
        x[3] = p.x;
        x[4] = p.y;
        x[5] = input.plane.height_at(p.x, p.y) + 0.29;
        x[8] = yaw_rate;
        x[9] = cmd_world.x;
        x[10] = cmd_world.y;
        let yaw_lever = yaw + yaw_rate * dt * k as f64;
        let (s, c) = yaw_lever.sin_cos();
        for (leg, (sx, sy)) in HIP_SIGNS.into_iter().enumerate() {
            let bx = 0.19 * sx + rng.uniform(-0.05, 0.05);
            let by = 0.13 * sy + rng.uniform(-0.03, 0.03);
            input.foot_lever[k][leg] = Vector3::new(c * bx - s * by, s * bx + c * by, -height);
        }
        input.contact[k] = if trotting {
            let first = ((k + phase) / 5) % 2 == 0;
            [first, !first, !first, first]
        } else {
            [true; 4]
        };
    }
    let d = if cmd_world.norm() > 1e-3 {
        cmd_world.normalize()
    } else {
        Vector2::x()
    };
    input.hazard = Some(GlobalCbfInput {
        direction_xy: d,
        boundary_point_xy: Vector2::new(px, py) + d * rng.uniform(0.3, 1.2),
    });
    input.slope = Some(LocalCbfInput {
        pitch: slope_pitch,
        roll: slope_roll,
    });
}

/// Control ticks between two re-solves of the controller (`mpc.solve_every_ticks`) and the tick
/// length, s: the receding sequence advances by this much per instance.
const RESOLVE_S: f64 = 8.0 * 0.002;

/// Trot period of the receding sequence, s (the controller's default gait).
const TROT_PERIOD_S: f64 = 0.34;

/// Instance `step` of a receding-horizon sequence: the problems a trotting Go1 re-solves every
/// 16 ms while it walks at 0.5 m/s up a 10 deg plane, turning at 0.2 rad/s, with the trunk
/// rocking at the gait frequency (roll and pitch +-0.03 rad, velocity +-0.05 m/s) and the feet
/// placed from the gait phase. Consecutive instances differ as the closed loop's do: the state and
/// the references move a little, and the contact schedule over the horizon shifts by one re-solve
/// interval. Slope rows given, no hazard (the controller's usual case).
pub fn fill_receding(step: u64, input: &mut MpcInput, dt: f64) {
    let t0 = step as f64 * RESOLVE_S;
    let tilt = 10f64.to_radians();
    let normal = Vector3::new(-tilt.sin(), 0.0, tilt.cos());
    input.plane = Plane { normal, d: 0.0 };
    let (speed, yaw_rate, height) = (0.5, 0.2, 0.28);
    let wobble = |t: f64| (2.0 * std::f64::consts::PI * t / TROT_PERIOD_S).sin();
    // Position along the turning path from t = 0 (closed form of the arc).
    let pose = |t: f64| {
        let yaw = yaw_rate * t;
        let r = speed / yaw_rate;
        let p = Vector2::new(r * yaw.sin(), r * (1.0 - yaw.cos()));
        (yaw, p, Vector2::new(speed * yaw.cos(), speed * yaw.sin()))
    };
    let (yaw, p, v) = pose(t0);
    let (slope_pitch, slope_roll) = input.plane.pitch_roll_at_yaw(yaw);
    let w = wobble(t0);
    let x0 = &mut input.x0;
    x0.fill(0.0);
    x0[0] = slope_roll + 0.03 * w;
    x0[1] = slope_pitch - 0.03 * w;
    x0[2] = yaw;
    x0[3] = p.x;
    x0[4] = p.y;
    x0[5] = input.plane.height_at(p.x, p.y) + height + 0.005 * w;
    x0[6] = 0.1 * w;
    x0[7] = -0.1 * w;
    x0[8] = yaw_rate;
    x0[9] = v.x + 0.05 * w;
    x0[10] = v.y;
    for k in 0..input.x_ref.len() {
        let t = t0 + dt * (k + 1) as f64;
        let (yaw_k, p_k, v_k) = pose(t);
        let x = &mut input.x_ref[k];
        x.fill(0.0);
        x[0] = slope_roll;
        x[1] = slope_pitch;
        x[2] = yaw_k;
        x[3] = p_k.x;
        x[4] = p_k.y;
        x[5] = input.plane.height_at(p_k.x, p_k.y) + height;
        x[8] = yaw_rate;
        x[9] = v_k.x;
        x[10] = v_k.y;
        // Gait phase at the start of step k: the first pair (FR, RL) stands in the first half.
        let ts = t0 + dt * k as f64;
        let phase = (ts / TROT_PERIOD_S).fract();
        let first = phase < 0.5;
        input.contact[k] = [first, !first, !first, first];
        // A stance foot stays where it landed: its lever shifts back as the trunk moves on.
        let into_stance = (phase % 0.5) * TROT_PERIOD_S;
        let (s, c) = pose(ts).0.sin_cos();
        for (leg, (sx, sy)) in HIP_SIGNS.into_iter().enumerate() {
            let bx = 0.19 * sx + 0.04 - speed * into_stance;
            let by = 0.13 * sy;
            input.foot_lever[k][leg] = Vector3::new(c * bx - s * by, s * bx + c * by, -height);
        }
    }
    input.hazard = None;
    input.slope = Some(LocalCbfInput {
        pitch: slope_pitch,
        roll: slope_roll,
    });
}
