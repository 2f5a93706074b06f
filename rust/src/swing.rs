//! Footstep planning (Raibert heuristic) and swing-foot trajectories, all in the world frame.
//!
//! The footstep rule and its defaults are the ones that passed every test of the MuJoCo prototype
//! in docs/mpc_parameters.md, "Footholds" (trot, 0-1 m/s, yaw 1 rad/s, ramps up to 20 deg). Converting a swing sample
//! to joint targets is the controller's job: use [`crate::robot::inverse_kinematics_clamped`] on
//! the sample expressed in the trunk frame so that a command never becomes NaN.
//!
//! Over mapped terrain the apex is raised where the swing would hit the map ([`clearance`]),
//! a foot that touches a step early writes it into the map ([`touchdown`]), and a touchdown is
//! kept off the mapped step edges ([`edges`]).

pub mod clearance;
pub mod cleared;
pub mod edges;
pub mod touchdown;

use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};

use crate::error::{check_all_finite, check_finite, Error, Result};
use crate::plane::Plane;
use crate::robot::{is_reachable, nominal_foot_anchor, Leg, FOOT_RADIUS, GRAVITY};

/// Default swing apex above the higher of lift-off and touchdown, m (0.04-0.12 also worked;
/// docs/mpc_parameters.md, "Swing").
pub const DEFAULT_APEX_HEIGHT_M: f64 = 0.08;

/// Parameters of the Raibert footstep rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RaibertParams {
    /// Gain k on the velocity error in `k (v - v_des)`, s. Default 0.1.
    pub velocity_gain_s: f64,
    /// Gain c of the centrifugal term `c (h / g) (v_y w_z, -v_x w_z)`. Default 0.5.
    pub centrifugal_gain: f64,
    /// Clamp of each component (forward, lateral in the heading frame) of the offset from the hip
    /// point, m. Default 0.2.
    pub max_offset_m: f64,
    /// Gravity, m/s^2. Default [`GRAVITY`].
    pub gravity: f64,
    /// Foot sphere radius, m: targets are foot-centre positions. Default 0.02 (URDF; the
    /// menagerie model uses 0.023).
    pub foot_radius_m: f64,
    /// A touchdown point must be reachable with every joint this far inside its URDF range, rad.
    /// Default 0.05.
    pub reach_margin_rad: f64,
}

impl Default for RaibertParams {
    fn default() -> Self {
        Self {
            velocity_gain_s: 0.1,
            centrifugal_gain: 0.5,
            max_offset_m: 0.2,
            gravity: GRAVITY,
            foot_radius_m: FOOT_RADIUS,
            reach_margin_rad: 0.05,
        }
    }
}

impl RaibertParams {
    /// Checks every field is finite and in a physical range; errors name `raibert.<field>`.
    pub fn validate(&self) -> Result<()> {
        let nonneg = |field: &'static str, v: f64| -> Result<()> {
            check_finite(field, v)?;
            if v < 0.0 {
                return Err(Error::OutOfRange {
                    field,
                    value: v,
                    min: 0.0,
                    max: f64::INFINITY,
                });
            }
            Ok(())
        };
        nonneg("raibert.velocity_gain_s", self.velocity_gain_s)?;
        nonneg("raibert.centrifugal_gain", self.centrifugal_gain)?;
        nonneg("raibert.max_offset_m", self.max_offset_m)?;
        nonneg("raibert.foot_radius_m", self.foot_radius_m)?;
        nonneg("raibert.reach_margin_rad", self.reach_margin_rad)?;
        check_finite("raibert.gravity", self.gravity)?;
        if self.gravity <= 0.0 {
            return Err(Error::OutOfRange {
                field: "raibert.gravity",
                value: self.gravity,
                min: 0.0,
                max: f64::INFINITY,
            });
        }
        Ok(())
    }
}

/// Base motion used to predict the hip at touchdown (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseMotion {
    /// Trunk origin, m.
    pub position: Vector3<f64>,
    /// Orientation, world-from-trunk rotation matrix.
    pub rotation: Matrix3<f64>,
    /// Linear velocity of the trunk origin, m/s.
    pub velocity: Vector3<f64>,
    /// Yaw rate about world z, rad/s (measured or commanded, the caller's choice).
    pub yaw_rate: f64,
}

impl BaseMotion {
    fn validate(&self) -> Result<()> {
        check_all_finite("base.position", self.position.as_slice())?;
        check_all_finite("base.rotation", self.rotation.as_slice())?;
        check_all_finite("base.velocity", self.velocity.as_slice())?;
        check_finite("base.yaw_rate", self.yaw_rate)?;
        Ok(())
    }

    /// Heading angle (yaw) of the trunk x axis, rad.
    fn yaw(&self) -> f64 {
        self.rotation[(1, 0)].atan2(self.rotation[(0, 0)])
    }
}

/// A planned touchdown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Foothold {
    /// Foot-centre target at touchdown, world, m: on the support plane plus the foot radius.
    pub position: Vector3<f64>,
    /// True if the Raibert offset hit `max_offset_m`.
    pub offset_clamped: bool,
    /// True if the point was pulled towards the hip to stay within the leg's reach.
    pub reach_clamped: bool,
    /// False if even the point below the hip at touchdown is out of reach (e.g. the body is far
    /// too high above the plane); `position` is then that point and the swing IK will clamp.
    pub reachable: bool,
}

/// Raibert footstep planner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootholdPlanner {
    params: RaibertParams,
}

/// Rotates a horizontal vector by `angle` about z.
fn rot2(angle: f64, v: Vector2<f64>) -> Vector2<f64> {
    let (s, c) = angle.sin_cos();
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

impl FootholdPlanner {
    /// Planner with validated `params`.
    pub fn new(params: RaibertParams) -> Result<Self> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The parameters in use.
    pub fn params(&self) -> &RaibertParams {
        &self.params
    }

    /// Foot-centre point on `plane` that is `foot_radius_m` above the plane along its normal,
    /// at horizontal position `xy`.
    fn on_plane(&self, plane: &Plane, xy: Vector2<f64>) -> Vector3<f64> {
        let z = plane.height_at(xy.x, xy.y) + self.params.foot_radius_m / plane.normal.z;
        Vector3::new(xy.x, xy.y, z)
    }

    /// Touchdown point of `leg` (world frame):
    ///
    /// hip point (+-0.1881, +-0.12675) at touchdown, rotated to the heading
    /// yaw + w_z (t_td + T_st / 2), plus the offset
    /// `v T_st / 2 + k (v - v_des) + c (h / g) (v_y w_z, -v_x w_z)`, each offset component clamped
    /// to `max_offset_m` in the heading frame; z on `plane` plus the foot radius; finally pulled
    /// straight towards the point below the hip at touchdown until the leg reaches it with the
    /// configured joint margin.
    ///
    /// * `desired_velocity`: commanded horizontal velocity v_des, world, m/s.
    /// * `time_to_touchdown_s` (t_td >= 0): for a swinging leg, `LegPhase::time_left_s`; for the
    ///   next touchdown of a stance leg, `time_left_s + swing_duration_s`.
    /// * `stance_duration_s` (T_st >= 0): the stance after touchdown, `LegPhase::stance_duration_s`
    ///   of the swinging leg.
    /// * h is the trunk origin's height above `plane` (vertical). A trunk at or below the plane
    ///   is a state outside the model, not an error: the point below the hip at touchdown is
    ///   returned with `reachable: false` (the caller's safe action applies).
    ///
    /// The base is predicted at touchdown with constant velocity and yaw rate.
    pub fn plan(
        &self,
        leg: Leg,
        base: &BaseMotion,
        desired_velocity: &Vector2<f64>,
        time_to_touchdown_s: f64,
        stance_duration_s: f64,
        plane: &Plane,
    ) -> Result<Foothold> {
        base.validate()?;
        check_all_finite("desired_velocity", desired_velocity.as_slice())?;
        let t_td = nonneg_time("time_to_touchdown_s", time_to_touchdown_s)?;
        let t_st = nonneg_time("stance_duration_s", stance_duration_s)?;
        let h = base.position.z - plane.height_at(base.position.x, base.position.y);
        let p = &self.params;
        let yaw = base.yaw();
        let wz = base.yaw_rate;
        let v = base.velocity.xy();
        let base_td = base.position + base.velocity * t_td;
        let rot_td =
            Rotation3::from_axis_angle(&Vector3::z_axis(), wz * t_td).matrix() * base.rotation;
        let below_hip_xy = (base_td + rot_td * nominal_foot_anchor(leg)).xy();
        // A trunk at or below the plane (walked off a plateau the map does not know, or fallen)
        // is outside the footstep model: no foothold on the plane is reachable.
        if h.is_nan() || h <= 0.0 {
            return Ok(Foothold {
                position: self.on_plane(plane, below_hip_xy),
                offset_clamped: false,
                reach_clamped: true,
                reachable: false,
            });
        }

        // Hip point at touchdown, turned by the yaw expected until mid-stance.
        let anchor = nominal_foot_anchor(leg).xy();
        let hip_xy = base_td.xy() + rot2(yaw + wz * (t_td + 0.5 * t_st), anchor);

        // Raibert offset (docs/mpc_parameters.md, "Footholds"), clamped per axis in the heading frame.
        let offset = v * (0.5 * t_st)
            + (v - desired_velocity) * p.velocity_gain_s
            + Vector2::new(v.y * wz, -v.x * wz) * (p.centrifugal_gain * h / p.gravity);
        let local = rot2(-yaw, offset);
        let clamped_local = local.map(|c| c.clamp(-p.max_offset_m, p.max_offset_m));
        let offset_clamped = clamped_local != local;
        let target = self.on_plane(plane, hip_xy + rot2(yaw, clamped_local));

        // Reach: evaluate in the trunk frame predicted at touchdown.
        let reachable_at = |world: &Vector3<f64>| {
            let in_trunk = rot_td.transpose() * (world - base_td);
            is_reachable(leg, &in_trunk, p.reach_margin_rad)
        };
        if reachable_at(&target) {
            return Ok(Foothold {
                position: target,
                offset_clamped,
                reach_clamped: false,
                reachable: true,
            });
        }
        let below_hip = self.on_plane(plane, below_hip_xy);
        if !reachable_at(&below_hip) {
            return Ok(Foothold {
                position: below_hip,
                offset_clamped,
                reach_clamped: true,
                reachable: false,
            });
        }
        // Bisection on the segment below_hip -> target for the farthest reachable point.
        let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
        let toward = target.xy() - below_hip_xy;
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if reachable_at(&self.on_plane(plane, below_hip_xy + toward * mid)) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(Foothold {
            position: self.on_plane(plane, below_hip_xy + toward * lo),
            offset_clamped,
            reach_clamped: true,
            reachable: true,
        })
    }
}

fn nonneg_time(field: &'static str, t: f64) -> Result<f64> {
    check_finite(field, t)?;
    if t < 0.0 {
        return Err(Error::OutOfRange {
            field,
            value: t,
            min: 0.0,
            max: f64::INFINITY,
        });
    }
    Ok(t)
}

/// Smoothstep b(s) = 3 s^2 - 2 s^3 (the cubic Bezier with control points at the ends) and its
/// first two derivatives with respect to s.
fn smoothstep(s: f64) -> (f64, f64, f64) {
    (s * s * (3.0 - 2.0 * s), 6.0 * s * (1.0 - s), 6.0 - 12.0 * s)
}

/// Swing-foot trajectory from the lift-off point to a (re-plannable) touchdown target, world
/// frame.
///
/// xy follows `start + (target - start) b(s)`; z rises with b over the first half of the swing
/// to the apex `max(start.z, target.z) + apex_height` and descends with b over the second half.
/// Position and velocity are continuous, velocity is zero at lift-off, apex (z) and touchdown;
/// acceleration jumps at those three points. Moving the target shifts the sample by
/// `b(s) * (change of target)`, so per-tick re-planning moves the command by small steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingTrajectory {
    start: Vector3<f64>,
    target: Vector3<f64>,
    apex_height: f64,
}

/// An apex height must be finite and >= 0 (m).
fn check_apex_height(apex_height: f64) -> Result<()> {
    check_finite("swing.apex_height", apex_height)?;
    if apex_height < 0.0 {
        return Err(Error::OutOfRange {
            field: "swing.apex_height",
            value: apex_height,
            min: 0.0,
            max: f64::INFINITY,
        });
    }
    Ok(())
}

impl SwingTrajectory {
    /// Trajectory from `start` (lift-off foot position) to `target` with `apex_height` (m, >= 0).
    pub fn new(start: Vector3<f64>, target: Vector3<f64>, apex_height: f64) -> Result<Self> {
        check_all_finite("swing.start", start.as_slice())?;
        check_all_finite("swing.target", target.as_slice())?;
        check_apex_height(apex_height)?;
        Ok(Self {
            start,
            target,
            apex_height,
        })
    }

    /// Replaces the touchdown target (call every tick with the latest foothold).
    pub fn set_target(&mut self, target: Vector3<f64>) -> Result<()> {
        check_all_finite("swing.target", target.as_slice())?;
        self.target = target;
        Ok(())
    }

    /// Lift-off position, m.
    pub fn start(&self) -> Vector3<f64> {
        self.start
    }

    /// Current touchdown target, m.
    pub fn target(&self) -> Vector3<f64> {
        self.target
    }

    /// Apex above the higher of lift-off and touchdown, m.
    pub fn apex_height(&self) -> f64 {
        self.apex_height
    }

    /// Replaces the apex height (m, >= 0; e.g. raised by [`clearance::clear_swing`]). The
    /// sample moves by at most the change of the apex.
    pub fn set_apex_height(&mut self, apex_height: f64) -> Result<()> {
        check_apex_height(apex_height)?;
        self.apex_height = apex_height;
        Ok(())
    }

    /// Height of the apex, world z, m.
    pub fn apex_z(&self) -> f64 {
        self.start.z.max(self.target.z) + self.apex_height
    }

    /// Position (m), velocity (m/s) and acceleration (m/s^2) at swing `phase` in [0, 1] for a
    /// swing lasting `swing_duration_s` (> 0).
    pub fn sample(
        &self,
        phase: f64,
        swing_duration_s: f64,
    ) -> Result<(Vector3<f64>, Vector3<f64>, Vector3<f64>)> {
        check_finite("swing.phase", phase)?;
        if !(0.0..=1.0).contains(&phase) {
            return Err(Error::OutOfRange {
                field: "swing.phase",
                value: phase,
                min: 0.0,
                max: 1.0,
            });
        }
        check_finite("swing.swing_duration_s", swing_duration_s)?;
        if swing_duration_s <= 0.0 {
            return Err(Error::OutOfRange {
                field: "swing.swing_duration_s",
                value: swing_duration_s,
                min: 0.0,
                max: f64::INFINITY,
            });
        }
        let t = swing_duration_s;
        let (b, db, ddb) = smoothstep(phase);
        let delta = self.target - self.start;
        let mut pos = self.start + delta * b;
        let mut vel = delta * (db / t);
        let mut acc = delta * (ddb / (t * t));

        // z: two smoothstep segments, each over half the swing (d/dt of u = 2 s is 2 / T).
        let apex = self.apex_z();
        let (z0, z1, u) = if phase < 0.5 {
            (self.start.z, apex, 2.0 * phase)
        } else {
            (apex, self.target.z, 2.0 * phase - 1.0)
        };
        let (bz, dbz, ddbz) = smoothstep(u);
        pos.z = z0 + (z1 - z0) * bz;
        vel.z = (z1 - z0) * dbz * 2.0 / t;
        acc.z = (z1 - z0) * ddbz * 4.0 / (t * t);
        Ok((pos, vel, acc))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{foot_position, inverse_kinematics, URDF_JOINT_LIMITS};

    const T_ST: f64 = 0.17;

    fn level_base(height: f64, velocity: Vector3<f64>, yaw_rate: f64) -> BaseMotion {
        BaseMotion {
            position: Vector3::new(1.0, -2.0, height),
            rotation: Matrix3::identity(),
            velocity,
            yaw_rate,
        }
    }

    fn planner() -> FootholdPlanner {
        FootholdPlanner::new(RaibertParams::default()).unwrap()
    }

    #[test]
    fn at_rest_the_foot_lands_below_the_hip_point_on_the_plane() {
        let base = level_base(0.28, Vector3::zeros(), 0.0);
        for leg in Leg::ALL {
            let f = planner()
                .plan(leg, &base, &Vector2::zeros(), 0.1, T_ST, &Plane::flat(0.0))
                .unwrap();
            let expected = base.position + nominal_foot_anchor(leg);
            assert!((f.position.xy() - expected.xy()).norm() < 1e-12, "{leg:?}");
            assert!((f.position.z - FOOT_RADIUS).abs() < 1e-12);
            assert!(f.reachable && !f.offset_clamped && !f.reach_clamped);
        }
    }

    #[test]
    fn offset_follows_the_raibert_terms() {
        let (vx, vy, wz, h) = (0.5, 0.1, 0.0, 0.28);
        let base = level_base(h, Vector3::new(vx, vy, 0.0), wz);
        let v_des = Vector2::new(0.3, 0.1);
        let t_td = 0.05;
        let f = planner()
            .plan(Leg::FR, &base, &v_des, t_td, T_ST, &Plane::flat(0.0))
            .unwrap();
        let hip =
            base.position.xy() + base.velocity.xy() * t_td + nominal_foot_anchor(Leg::FR).xy();
        let expected = hip + Vector2::new(vx, vy) * (T_ST / 2.0) + Vector2::new(0.2, 0.0) * 0.1;
        assert!((f.position.xy() - expected).norm() < 1e-12);

        // Centrifugal term while turning left at 1 rad/s: foot placed outwards (-y).
        let turning = level_base(h, Vector3::new(vx, 0.0, 0.0), 1.0);
        let v_des = Vector2::new(vx, 0.0);
        let f = planner()
            .plan(Leg::FL, &turning, &v_des, 0.0, T_ST, &Plane::flat(0.0))
            .unwrap();
        let angle = 1.0 * (T_ST / 2.0);
        let hip = turning.position.xy() + rot2(angle, nominal_foot_anchor(Leg::FL).xy());
        let expected = hip + Vector2::new(vx * T_ST / 2.0, -0.5 * h / GRAVITY * vx * 1.0);
        assert!((f.position.xy() - expected).norm() < 1e-12);
    }

    #[test]
    fn offset_clamp_is_respected_in_the_heading_frame() {
        let yaw = 0.7;
        let mut base = level_base(0.28, Vector3::new(3.0, -2.0, 0.0), 0.0);
        base.rotation = *Rotation3::from_axis_angle(&Vector3::z_axis(), yaw).matrix();
        let f = planner()
            .plan(
                Leg::RL,
                &base,
                &Vector2::zeros(),
                0.0,
                T_ST,
                &Plane::flat(0.0),
            )
            .unwrap();
        assert!(f.offset_clamped);
        let hip = base.position.xy() + rot2(yaw, nominal_foot_anchor(Leg::RL).xy());
        let local = rot2(-yaw, f.position.xy() - hip);
        assert!(
            local.x.abs() <= 0.2 + 1e-12 && local.y.abs() <= 0.2 + 1e-12,
            "{local:?}"
        );
    }

    #[test]
    fn reach_clamp_keeps_the_target_reachable_and_on_the_plane() {
        // High body and a large offset: the raw target is beyond the leg's reach.
        let base = level_base(0.36, Vector3::new(1.5, 0.0, 0.0), 0.0);
        let plane = Plane::flat(0.0);
        let f = planner()
            .plan(Leg::FL, &base, &Vector2::new(0.0, 0.0), 0.0, T_ST, &plane)
            .unwrap();
        assert!(f.reach_clamped && f.reachable);
        let in_trunk = f.position - base.position;
        let q = inverse_kinematics(Leg::FL, &in_trunk).unwrap();
        assert!(URDF_JOINT_LIMITS.contains(Leg::FL, &q, 0.05 - 1e-6));
        assert!((plane.signed_distance(&f.position) - FOOT_RADIUS).abs() < 1e-12);
        // It is the farthest reachable point: slightly farther along the pull line is not.
        let anchor = (base.position + nominal_foot_anchor(Leg::FL)).xy();
        let dir = (f.position.xy() - anchor).normalize();
        let beyond = f.position.xy() + dir * 1e-4;
        let beyond = Vector3::new(beyond.x, beyond.y, FOOT_RADIUS);
        let q = inverse_kinematics(Leg::FL, &(beyond - base.position));
        assert!(q.map_or(true, |q| !URDF_JOINT_LIMITS.contains(Leg::FL, &q, 0.05)));
        // Far too high: not even the point below the hip is reachable.
        let base = level_base(0.6, Vector3::zeros(), 0.0);
        let f = planner()
            .plan(Leg::FL, &base, &Vector2::zeros(), 0.0, T_ST, &plane)
            .unwrap();
        assert!(!f.reachable && f.reach_clamped);
    }

    #[test]
    fn touchdown_height_comes_from_the_support_plane() {
        let a = 15f64.to_radians();
        let plane = Plane::through_point(
            &Vector3::new(0.0, 0.0, 0.1),
            &Vector3::new(-a.sin(), 0.0, a.cos()),
        )
        .unwrap();
        let pos = Vector3::new(0.5, 0.0, plane.height_at(0.5, 0.0) + 0.28);
        let base = BaseMotion {
            position: pos,
            rotation: *Rotation3::from_axis_angle(&Vector3::y_axis(), -a).matrix(),
            velocity: Vector3::zeros(),
            yaw_rate: 0.0,
        };
        for leg in Leg::ALL {
            let f = planner()
                .plan(leg, &base, &Vector2::zeros(), 0.0, T_ST, &plane)
                .unwrap();
            assert!((plane.signed_distance(&f.position) - FOOT_RADIUS).abs() < 1e-12);
            assert!(f.reachable);
        }
        // A base below the plane is outside the model: no error, an unreachable foothold.
        let sunk = BaseMotion {
            position: Vector3::new(0.5, 0.0, -1.0),
            ..base
        };
        let f = planner()
            .plan(Leg::FR, &sunk, &Vector2::zeros(), 0.0, T_ST, &plane)
            .unwrap();
        assert!(!f.reachable && f.reach_clamped);
        assert!((plane.signed_distance(&f.position) - FOOT_RADIUS).abs() < 1e-12);
    }

    #[test]
    fn bad_inputs_are_rejected_with_field_names() {
        let mut base = level_base(0.28, Vector3::zeros(), 0.0);
        base.velocity.y = f64::NAN;
        let e = planner()
            .plan(
                Leg::FR,
                &base,
                &Vector2::zeros(),
                0.0,
                T_ST,
                &Plane::flat(0.0),
            )
            .unwrap_err();
        assert!(e.to_string().starts_with("base.velocity"));
        let base = level_base(0.28, Vector3::zeros(), 0.0);
        let e = planner()
            .plan(
                Leg::FR,
                &base,
                &Vector2::zeros(),
                -0.1,
                T_ST,
                &Plane::flat(0.0),
            )
            .unwrap_err();
        assert!(e.to_string().starts_with("time_to_touchdown_s"));
        let bad = RaibertParams {
            max_offset_m: -0.1,
            ..RaibertParams::default()
        };
        assert!(FootholdPlanner::new(bad).is_err());
    }

    fn trajectory() -> SwingTrajectory {
        SwingTrajectory::new(
            Vector3::new(0.1, 0.2, 0.02),
            Vector3::new(0.3, 0.15, 0.07),
            DEFAULT_APEX_HEIGHT_M,
        )
        .unwrap()
    }

    #[test]
    fn swing_starts_and_ends_at_rest_on_the_endpoints() {
        let tr = trajectory();
        let (p0, v0, _) = tr.sample(0.0, 0.17).unwrap();
        let (p1, v1, _) = tr.sample(1.0, 0.17).unwrap();
        assert!((p0 - tr.start()).norm() < 1e-15 && (p1 - tr.target()).norm() < 1e-15);
        assert!(v0.norm() < 1e-15 && v1.norm() < 1e-15);
    }

    #[test]
    fn swing_reaches_the_apex_at_mid_swing() {
        let tr = trajectory();
        let (p, v, _) = tr.sample(0.5, 0.17).unwrap();
        assert!((p.z - (0.07 + 0.08)).abs() < 1e-15 && v.z.abs() < 1e-15);
        let max_z = (0..=1000)
            .map(|k| tr.sample(k as f64 / 1000.0, 0.17).unwrap().0.z)
            .fold(f64::MIN, f64::max);
        assert!((max_z - tr.apex_z()).abs() < 1e-15);
    }

    #[test]
    fn swing_is_continuous_and_derivatives_match_finite_differences() {
        let tr = trajectory();
        let t = 0.17;
        let n = 2000;
        let h = 1.0 / n as f64;
        for k in 0..n {
            let s = k as f64 * h;
            let (p, v, _) = tr.sample(s, t).unwrap();
            let (pn, vn, _) = tr.sample(s + h, t).unwrap();
            // Continuity: bounded steps (speeds below 5 m/s, accelerations below 500 m/s^2).
            assert!((pn - p).norm() < 5.0 * h * t && (vn - v).norm() < 500.0 * h * t);
        }
        // Velocity and acceleration are the time derivatives, away from the knots.
        for &s in &[0.1, 0.3, 0.45, 0.55, 0.8, 0.95] {
            let e = 1e-6;
            let (pm, vm, _) = tr.sample(s - e, t).unwrap();
            let (pp, vp, _) = tr.sample(s + e, t).unwrap();
            let (_, v, a) = tr.sample(s, t).unwrap();
            assert!(((pp - pm) / (2.0 * e * t) - v).norm() < 1e-6);
            assert!(((vp - vm) / (2.0 * e * t) - a).norm() < 1e-4);
        }
        // Left and right of the apex knot agree in position and velocity.
        let (pl, vl, _) = tr.sample(0.5 - 1e-12, t).unwrap();
        let (pr, vr, _) = tr.sample(0.5, t).unwrap();
        assert!((pl - pr).norm() < 1e-9 && (vl - vr).norm() < 1e-9);
    }

    #[test]
    fn moving_the_target_shifts_the_sample_by_the_blend() {
        let mut tr = trajectory();
        let (before, _, _) = tr.sample(0.3, 0.17).unwrap();
        let shift = Vector3::new(0.01, -0.02, 0.0);
        tr.set_target(tr.target() + shift).unwrap();
        let (after, _, _) = tr.sample(0.3, 0.17).unwrap();
        let (b, _, _) = smoothstep(0.3);
        assert!(((after - before).xy() - shift.xy() * b).norm() < 1e-15);
    }

    #[test]
    fn swing_rejects_bad_phase_duration_and_apex() {
        let tr = trajectory();
        assert!(tr
            .sample(1.2, 0.17)
            .unwrap_err()
            .to_string()
            .starts_with("swing.phase"));
        assert!(tr.sample(0.2, 0.0).is_err());
        assert!(SwingTrajectory::new(Vector3::zeros(), Vector3::zeros(), -0.01).is_err());
        assert!(
            SwingTrajectory::new(Vector3::zeros(), Vector3::new(f64::NAN, 0.0, 0.0), 0.08).is_err()
        );
    }

    #[test]
    fn swing_samples_convert_to_finite_joint_targets() {
        // A whole swing of the FL foot expressed in the trunk frame: the clamped IK returns finite
        // angles whose FK reproduces every reachable sample.
        let base = level_base(0.28, Vector3::zeros(), 0.0);
        let start = base.position + foot_position(Leg::FL, &Vector3::new(0.0, 1.1, -1.9));
        let f = planner()
            .plan(
                Leg::FL,
                &base,
                &Vector2::zeros(),
                0.1,
                T_ST,
                &Plane::flat(0.0),
            )
            .unwrap();
        let tr = SwingTrajectory::new(start, f.position, DEFAULT_APEX_HEIGHT_M).unwrap();
        for k in 0..=100 {
            let (p, _, _) = tr.sample(k as f64 / 100.0, 0.17).unwrap();
            let (q, clamped) =
                crate::robot::inverse_kinematics_clamped(Leg::FL, &(p - base.position)).unwrap();
            assert!(!clamped);
            assert!((foot_position(Leg::FL, &q) + base.position - p).norm() < 1e-9);
        }
    }

    #[test]
    fn planning_and_sampling_do_not_allocate() {
        let base = level_base(0.28, Vector3::new(0.4, 0.1, 0.0), 0.5);
        let plane = Plane::flat(0.0);
        let p = planner();
        let mut tr = trajectory();
        let info = allocation_counter::measure(|| {
            for k in 0..100 {
                let f = p
                    .plan(Leg::RR, &base, &Vector2::new(1.5, 0.0), 0.05, T_ST, &plane)
                    .unwrap();
                tr.set_target(f.position).unwrap();
                std::hint::black_box(tr.sample(k as f64 / 100.0, 0.17).unwrap());
            }
        });
        assert_eq!(info.count_total, 0);
    }
}
