//! The MPC reference: desired xy and yaw integrated from the command, kept within a bounded
//! distance of the actual state, and the horizon of reference states built from it.

use nalgebra::{SVector, Vector2, Vector3};

use crate::plane::Plane;

use super::io::UserCommand;

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut r = a % two_pi;
    if r > std::f64::consts::PI {
        r -= two_pi;
    } else if r <= -std::f64::consts::PI {
        r += two_pi;
    }
    r
}

/// Rate-limits the user's velocity command so that a step command becomes a ramp the body can
/// follow (a 1 m/s step from standstill otherwise asks for an impossible acceleration).
#[derive(Debug, Clone, Copy)]
pub struct CommandRamp {
    /// Largest change of vx, vy per second, m/s^2.
    pub max_accel: f64,
    /// Largest change of the yaw rate per second, rad/s^2.
    pub max_yaw_accel: f64,
    vx: f64,
    vy: f64,
    yaw_rate: f64,
}

impl CommandRamp {
    /// A ramp starting from standstill.
    pub fn new(max_accel: f64, max_yaw_accel: f64) -> Self {
        Self {
            max_accel,
            max_yaw_accel,
            vx: 0.0,
            vy: 0.0,
            yaw_rate: 0.0,
        }
    }

    /// Moves the filtered command towards `cmd` by at most one tick's worth of acceleration and
    /// returns it (other fields pass through unchanged).
    pub fn apply(&mut self, cmd: &UserCommand, dt: f64) -> UserCommand {
        let step = |from: f64, to: f64, rate: f64| from + (to - from).clamp(-rate * dt, rate * dt);
        self.vx = step(self.vx, cmd.vx, self.max_accel);
        self.vy = step(self.vy, cmd.vy, self.max_accel);
        self.yaw_rate = step(self.yaw_rate, cmd.yaw_rate, self.max_yaw_accel);
        UserCommand {
            vx: self.vx,
            vy: self.vy,
            yaw_rate: self.yaw_rate,
            ..*cmd
        }
    }
}

/// Integrates the desired planar pose from the commanded velocities. Integrating (rather than
/// rebuilding the reference from the current pose every tick) removes steady-state velocity
/// deficits; clamping the error keeps the MPC from chasing a far-away reference.
#[derive(Debug, Clone, Copy)]
pub struct ReferenceTracker {
    /// Desired trunk xy, world, m.
    pub xy: Vector2<f64>,
    /// Desired yaw, rad (continuous, near the measured yaw).
    pub yaw: f64,
    /// Largest allowed |desired - actual| per xy axis, m.
    pub xy_clamp: f64,
    /// Largest allowed |desired - actual| yaw, rad.
    pub yaw_clamp: f64,
}

impl ReferenceTracker {
    /// A tracker at the given pose.
    pub fn new(xy: Vector2<f64>, yaw: f64, xy_clamp: f64, yaw_clamp: f64) -> Self {
        Self {
            xy,
            yaw,
            xy_clamp,
            yaw_clamp,
        }
    }

    /// Advances the desired pose by one tick of `dt` seconds and clamps it to the actual pose.
    pub fn advance(&mut self, cmd: &UserCommand, xy: &Vector2<f64>, yaw: f64, dt: f64) {
        self.yaw += cmd.yaw_rate * dt;
        let dyaw = wrap_angle(self.yaw - yaw).clamp(-self.yaw_clamp, self.yaw_clamp);
        self.yaw = yaw + dyaw;
        let (s, c) = self.yaw.sin_cos();
        let v = Vector2::new(c * cmd.vx - s * cmd.vy, s * cmd.vx + c * cmd.vy);
        self.xy += v * dt;
        let e = self.xy - xy;
        self.xy = xy
            + Vector2::new(
                e.x.clamp(-self.xy_clamp, self.xy_clamp),
                e.y.clamp(-self.xy_clamp, self.xy_clamp),
            );
    }

    /// Fills `x_ref[k]` (k = 0..N: the states x_1..x_N, `mpc_dt` apart) in the MPC's state
    /// order [rpy, p_com, omega_world, v_com]. Height and attitude follow `plane`; the COM sits
    /// `com_offset` (trunk frame, rotated by the reference yaw only) from the trunk origin.
    pub fn fill_horizon(
        &self,
        cmd: &UserCommand,
        plane: &Plane,
        com_offset: &Vector3<f64>,
        mpc_dt: f64,
        x_ref: &mut [SVector<f64, 12>],
    ) {
        let (s0, c0) = self.yaw.sin_cos();
        let v_world = Vector2::new(c0 * cmd.vx - s0 * cmd.vy, s0 * cmd.vx + c0 * cmd.vy);
        // Vertical velocity that keeps the body on a constant height over the plane.
        let vz = -(plane.normal.x * v_world.x + plane.normal.y * v_world.y) / plane.normal.z;
        for (k, x) in x_ref.iter_mut().enumerate() {
            let t = (k + 1) as f64 * mpc_dt;
            let yaw = self.yaw + cmd.yaw_rate * t;
            let xy = self.xy + v_world * t;
            let (pitch_slope, roll_slope) = plane.pitch_roll_at_yaw(yaw);
            let (s, c) = yaw.sin_cos();
            let off = Vector2::new(
                c * com_offset.x - s * com_offset.y,
                s * com_offset.x + c * com_offset.y,
            );
            let z = plane.height_at(xy.x, xy.y) + cmd.body_height + com_offset.z;
            x.fill(0.0);
            x[0] = roll_slope + cmd.roll;
            x[1] = pitch_slope + cmd.pitch;
            x[2] = yaw;
            x[3] = xy.x + off.x;
            x[4] = xy.y + off.y;
            x[5] = z;
            x[8] = cmd.yaw_rate;
            x[9] = v_world.x;
            x[10] = v_world.y;
            x[11] = vz;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_maps_into_half_open_interval() {
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn command_ramp_limits_the_acceleration_and_reaches_the_target() {
        let mut ramp = CommandRamp::new(1.0, 2.0);
        let cmd = UserCommand {
            vx: 1.0,
            yaw_rate: -1.0,
            ..UserCommand::default()
        };
        let first = ramp.apply(&cmd, 0.002);
        assert!((first.vx - 0.002).abs() < 1e-12 && (first.yaw_rate + 0.004).abs() < 1e-12);
        for _ in 0..600 {
            ramp.apply(&cmd, 0.002);
        }
        let last = ramp.apply(&cmd, 0.002);
        assert_eq!((last.vx, last.yaw_rate), (1.0, -1.0));
    }

    #[test]
    fn desired_pose_is_clamped_to_the_actual_pose() {
        let mut r = ReferenceTracker::new(Vector2::zeros(), 0.0, 0.1, 0.2);
        let cmd = UserCommand {
            vx: 1.0,
            yaw_rate: 1.0,
            ..UserCommand::default()
        };
        for _ in 0..1000 {
            r.advance(&cmd, &Vector2::zeros(), 0.0, 0.002);
        }
        assert!((r.xy.x - 0.1).abs() < 1e-12 && r.xy.y.abs() <= 0.1 + 1e-12);
        assert!((r.yaw - 0.2).abs() < 1e-12);
    }

    #[test]
    fn horizon_follows_plane_height_and_slope_pitch() {
        let a = 15f64.to_radians();
        let plane =
            Plane::through_point(&Vector3::zeros(), &Vector3::new(-a.sin(), 0.0, a.cos())).unwrap();
        let r = ReferenceTracker::new(Vector2::zeros(), 0.0, 0.1, 0.2);
        let cmd = UserCommand {
            vx: 0.5,
            ..UserCommand::default()
        };
        let mut x = [SVector::<f64, 12>::zeros(); 10];
        r.fill_horizon(&cmd, &plane, &Vector3::zeros(), 0.03, &mut x);
        let last = x[9];
        assert!((last[3] - 0.15).abs() < 1e-12);
        assert!((last[5] - (0.15 * a.tan() + 0.28)).abs() < 1e-9);
        assert!((last[1] + a).abs() < 1e-12);
        assert!((last[11] - 0.5 * a.tan()).abs() < 1e-9);
    }
}
