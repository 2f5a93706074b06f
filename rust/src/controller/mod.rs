//! One control tick (docs/tick_dataflow.md): sensors -> base state -> gait -> reference ->
//! CBF-MPC problem (every MPC step and at every contact switch), solved inline or on the
//! controller's solver thread ([`MpcExecution`], docs/async_mpc.md) -> the newest solution's
//! force plan at the step of its age -> stance and swing leg commands.
//!
//! The tick makes no heap allocation after construction: every buffer (MPC input, solutions,
//! contact plan) is sized in [`Controller::new`].

pub mod config;
pub mod disturbance;
mod execution;
pub mod io;
pub mod legs;
mod missing_ground;
mod mpc_worker;
pub mod plan;
pub mod proprioception;
pub mod reference;
pub mod schema;
mod status;

use nalgebra::{Matrix3, Rotation3, SVector, Vector2, Vector3};

use crate::error::{Error, Result};
use crate::estimator::StateEstimator;
use crate::gait::{GaitKind, GaitScheduler};
use crate::mpc::{GlobalCbfInput, LocalCbfInput, Mpc, MpcInput};
use crate::plane::Plane;
use crate::robot::{leg_gravity_compensation, Leg, NUM_LEGS, TORQUE_LIMITS};
use crate::swing::cleared::ClearedSwings;
use crate::swing::touchdown::{early_step, mark_step, TouchEvidence};
use crate::swing::{BaseMotion, FootholdPlanner, SwingTrajectory};
use crate::terrain::{find_hazard_with_drops, DropLayer};

pub use config::{ControllerConfig, GaitTable, MpcExecution, StateSource};
pub use io::{MotorOutput, SensorInput, SuppliedBaseState, UserCommand};
pub use legs::SwingGains;
pub use status::ControllerStatus;

use disturbance::{DisturbanceObserver, ModelTick};
use execution::MpcExecutor;
use legs::{leg_kinematics, stance_torque, swing_command, BaseKinematics, LegKinematics};
use missing_ground::MissingGround;
use plan::{Applied, PlanRules};
use proprioception::Proprioception;
use reference::{CommandRamp, ReferenceTracker};

/// The base state used by one tick, world frame.
#[derive(Debug, Clone, Copy)]
struct BaseState {
    position: Vector3<f64>,
    velocity: Vector3<f64>,
    rotation: Matrix3<f64>,
    omega: Vector3<f64>,
    rpy: Vector3<f64>,
    plane: Plane,
}

/// The Go1 locomotion controller.
pub struct Controller {
    cfg: ControllerConfig,
    gait: GaitScheduler,
    requested_gait: GaitKind,
    /// The MPC, inline or on its thread, and the solution being applied.
    mpc: MpcExecutor,
    /// The problem of the tick being built (copied to the solver).
    problem: MpcInput,
    rules: PlanRules,
    proprio: Proprioception,
    planner: FootholdPlanner,
    observer: DisturbanceObserver,
    inv_inertia_body: Matrix3<f64>,
    reference: ReferenceTracker,
    ramp: CommandRamp,
    swing: [Option<SwingTrajectory>; NUM_LEGS],
    /// Swing clearance over the map ([`crate::swing::clearance`]).
    cleared: ClearedSwings,
    /// Whether the leg's current swing already wrote a step it touched early.
    stepped: [bool; NUM_LEGS],
    legs: [LegKinematics; NUM_LEGS],
    forces: [Vector3<f64>; NUM_LEGS],
    /// Ground forces the last motor command realises on stance feet (after torque saturation).
    applied_forces: [Vector3<f64>; NUM_LEGS],
    contact_plan: Vec<[bool; NUM_LEGS]>,
    ticks_per_mpc: u64,
    tick: u64,
    last_solve_tick: Option<u64>,
    output: MotorOutput,
    status: ControllerStatus,
    /// Missing ground under the stance feet: probes, drops and recoveries
    /// ([`missing_ground`]).
    ground: MissingGround,
}

impl Controller {
    /// Builds the controller (and its MPC solver) once.
    pub fn new(cfg: ControllerConfig) -> Result<Self> {
        cfg.validate()?;
        let mpc = MpcExecutor::new(
            Mpc::new(cfg.mpc.clone())?,
            cfg.mpc_execution,
            cfg.mpc_latency_ticks,
        )?;
        let proprio = Proprioception::new(cfg.estimator, cfg.dt)?;
        let planner = FootholdPlanner::new(cfg.raibert)?;
        let n = cfg.mpc.horizon;
        let leg0 = LegKinematics {
            p_body: Vector3::zeros(),
            v_body: Vector3::zeros(),
            jacobian: Matrix3::identity(),
        };
        let status = ControllerStatus::new(cfg.state_source);
        let observer = DisturbanceObserver::new(cfg.disturbance);
        let inv_inertia_body = cfg.mpc.inertia.try_inverse().ok_or(Error::InvalidConfig {
            field: "mpc.inertia",
            reason: "is singular (expected a positive-definite inertia)",
        })?;
        let rules = PlanRules::new(cfg.dt, &cfg.mpc);
        let ground = MissingGround::new(proprio.estimator().map());
        let cleared = ClearedSwings::new(cfg.clearance, cfg.apex_height, cfg.raibert.foot_radius_m);
        Ok(Self {
            ticks_per_mpc: cfg.solve_every_ticks,
            reference: ReferenceTracker::new(Vector2::zeros(), 0.0, cfg.xy_clamp, cfg.yaw_clamp),
            ramp: CommandRamp::new(cfg.max_accel, cfg.max_yaw_accel),
            cfg,
            gait: GaitScheduler::new(),
            requested_gait: GaitKind::Stand,
            mpc,
            problem: MpcInput::new(n),
            rules,
            proprio,
            planner,
            observer,
            inv_inertia_body,
            swing: [None; NUM_LEGS],
            cleared,
            stepped: [false; NUM_LEGS],
            legs: [leg0; NUM_LEGS],
            forces: [Vector3::zeros(); NUM_LEGS],
            applied_forces: [Vector3::zeros(); NUM_LEGS],
            contact_plan: vec![[true; NUM_LEGS]; n],
            tick: 0,
            last_solve_tick: None,
            output: MotorOutput::default(),
            status,
            ground,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }

    /// Diagnostics of the last tick.
    pub fn status(&self) -> &ControllerStatus {
        &self.status
    }

    /// The last motor commands.
    pub fn output(&self) -> &MotorOutput {
        &self.output
    }

    /// Resets gait (standing), reference, MPC schedule, counters and the estimator at the given
    /// pose: trunk `position` (world, m), IMU `quaternion` (w, x, y, z) and joint angles `q`
    /// (the robot is assumed to stand on its four feet).
    pub fn reset(
        &mut self,
        position: Vector3<f64>,
        quaternion: [f64; 4],
        q: &[f64; 12],
    ) -> Result<()> {
        crate::error::check_all_finite("reset.position", position.as_slice())?;
        let sensors = SensorInput {
            quaternion,
            q: *q,
            ..SensorInput::default()
        };
        self.proprio.reset(position, &sensors)?;
        let yaw = rpy_of(sensors.orientation().to_rotation_matrix().matrix()).z;
        self.gait = GaitScheduler::new();
        self.requested_gait = GaitKind::Stand;
        self.reference =
            ReferenceTracker::new(position.xy(), yaw, self.cfg.xy_clamp, self.cfg.yaw_clamp);
        self.swing = [None; NUM_LEGS];
        self.cleared = ClearedSwings::new(
            self.cfg.clearance,
            self.cfg.apex_height,
            self.cfg.raibert.foot_radius_m,
        );
        self.stepped = [false; NUM_LEGS];
        self.forces = [Vector3::zeros(); NUM_LEGS];
        self.applied_forces = [Vector3::zeros(); NUM_LEGS];
        self.observer.reset();
        self.ramp = CommandRamp::new(self.cfg.max_accel, self.cfg.max_yaw_accel);
        self.tick = 0;
        self.last_solve_tick = None;
        self.mpc.reset();
        self.status = ControllerStatus::new(self.cfg.state_source);
        self.ground.reset();
        Ok(())
    }

    /// Cells marked as drops by feet that found no ground, aligned with the estimator's map.
    pub fn drops(&self) -> &DropLayer {
        &self.ground.drops
    }

    /// The estimator (its map, plane and state), for inspection.
    pub fn estimator(&self) -> &StateEstimator {
        self.proprio.estimator()
    }

    /// One control tick. `supplied` is the base state when the state source is
    /// [`StateSource::Truth`] (ignored otherwise).
    pub fn step(
        &mut self,
        sensors: &SensorInput,
        cmd: &UserCommand,
        supplied: Option<&SuppliedBaseState>,
    ) -> Result<&MotorOutput> {
        sensors.validate()?;
        cmd.validate()?;
        let cmd = &self.ramp.apply(cmd, self.cfg.dt);
        self.update_leg_kinematics(sensors);
        let base = self.base_state(sensors, supplied)?;
        let h = base.position.z - base.plane.height_at(base.position.x, base.position.y);
        if h.is_nan() || h <= 0.0 {
            self.status.trunk_below_plane_ticks += 1;
        }

        if cmd.gait != self.requested_gait {
            self.gait
                .request(cmd.gait, self.cfg.gaits.params(cmd.gait))?;
            self.requested_gait = cmd.gait;
        }
        let was_stance = self.gait.contacts();
        self.gait.advance(self.cfg.dt)?;
        let switched = self.gait.contact_switch_since_last_advance();
        self.reference
            .advance(cmd, &base.position.xy(), base.rpy.z, self.cfg.dt);

        let base_motion = BaseMotion {
            position: base.position,
            rotation: base.rotation,
            velocity: base.velocity,
            yaw_rate: cmd.yaw_rate,
        };
        let (s, c) = self.reference.yaw.sin_cos();
        let v_des = Vector2::new(c * cmd.vx - s * cmd.vy, s * cmd.vx + c * cmd.vy);
        // The drop layer feeds the global CBF: without it the controller is the paper's.
        let regrounded =
            self.cfg.mpc.cbf.global_enabled && self.detect_missing_ground(sensors, &base, &v_des);
        let mut footholds = [Vector3::zeros(); NUM_LEGS];
        for leg in Leg::ALL {
            let i = leg.index();
            let phase = self.gait.leg_phase(leg);
            let foot_world = base.position + base.rotation * self.legs[i].p_body;
            let t_td = if phase.stance {
                phase.time_left_s + phase.swing_duration_s
            } else {
                phase.time_left_s
            };
            // A leg with no scheduled lift-off (standing) keeps its foot where it is. So does a
            // leg whose foothold is unusable (trunk at or below the support plane, no reachable
            // point, a non-finite plane): the state is outside the footstep model, and stepping
            // in place is the safe action; it is counted in the status.
            footholds[i] = if t_td.is_finite() {
                let f = self.planner.plan(
                    leg,
                    &base_motion,
                    &v_des,
                    t_td,
                    phase.stance_duration_s,
                    &base.plane,
                )?;
                if f.reachable && f.position.iter().all(|v| v.is_finite()) {
                    self.off_drops(f.position, &base)
                } else {
                    self.status.foothold_fallbacks += 1;
                    foot_world
                }
            } else {
                foot_world
            };
            if !phase.stance && (was_stance[i] || self.swing[i].is_none()) {
                self.swing[i] = Some(SwingTrajectory::new(
                    foot_world,
                    footholds[i],
                    self.cfg.apex_height,
                )?);
                self.ground.lift_off(i, foot_world);
                self.cleared.start(i);
                self.stepped[i] = false;
            } else if phase.stance && self.ground.recovery[i].is_none() {
                self.swing[i] = None;
            }
        }

        self.observe_disturbance(&base);
        self.find_steps(sensors, &base);

        let due = match self.last_solve_tick {
            None => true,
            Some(t) => self.tick - t >= self.ticks_per_mpc,
        };
        if due || switched || regrounded {
            let hazard = self.hazard_input(&base, &v_des)?;
            self.build_mpc_problem(cmd, &base, &footholds, hazard)?;
            self.mpc
                .submit(&self.problem, self.tick, &mut self.status)?;
            self.last_solve_tick = Some(self.tick);
        }
        self.mpc.collect(self.tick, &mut self.status)?;
        self.apply_mpc_forces(&base);

        self.command_legs(sensors, &base, &footholds)?;
        self.output.check_finite()?;
        self.status.tick = self.tick;
        self.status.base_position = base.position;
        self.status.base_velocity = base.velocity;
        self.status.rpy = base.rpy;
        self.status.plane = base.plane;
        self.status.contacts = self.gait.contacts();
        self.status.forces = self.forces;
        self.tick += 1;
        Ok(&self.output)
    }

    /// A swing foot that touched firm ground early, clearly above its planned touchdown, found a
    /// step: it is written into the map and every swing is swept again
    /// ([`crate::swing::touchdown`]). Only with the clearance on and a fusion map.
    fn find_steps(&mut self, sensors: &SensorInput, base: &BaseState) {
        if !self.cleared.enabled() {
            return;
        }
        let contacts = self.gait.contacts();
        let r = self.cfg.raibert.foot_radius_m;
        let cap = self.cfg.estimator.fusion.confidence_cap;
        for leg in Leg::ALL {
            let i = leg.index();
            let Some(traj) = self.swing[i].as_ref() else {
                continue;
            };
            if contacts[i] || self.ground.recovery[i].is_some() || self.stepped[i] {
                continue;
            }
            let p_force = self
                .cfg
                .estimator
                .contact
                .force_probability(sensors.foot_force[i]);
            let evidence = TouchEvidence {
                phase: self.gait.leg_phase(leg).phase,
                contact: self.status.contact_estimate[i] && p_force >= 0.5,
                foot: base.position + base.rotation * self.legs[i].p_body,
                target: traj.target(),
            };
            let Some(sole) = early_step(&evidence, r) else {
                continue;
            };
            let ahead = (traj.target() - traj.start()).xy();
            if let Some(map) = self.proprio.estimator_mut().map_mut() {
                if mark_step(map, &evidence.foot, &ahead, sole, cap) > 0 {
                    self.status.step_touchdowns += 1;
                    self.stepped[i] = true;
                    self.cleared.recheck_all();
                }
            }
        }
    }

    /// The scheduled stance legs and those put down early, without those recovering from a
    /// drop or probing for missing ground.
    fn stance_legs(&self) -> [bool; NUM_LEGS] {
        let mut c = self.gait.contacts();
        for (i, ci) in c.iter_mut().enumerate() {
            *ci = (*ci || self.ground.forced_down[i]) && !self.ground.off_the_ground(i);
        }
        c
    }

    /// Compares the body's measured acceleration with what the applied forces explain.
    fn observe_disturbance(&mut self, base: &BaseState) {
        let com_lever = base.rotation * self.cfg.com_offset;
        let v_com = base.velocity + base.omega.cross(&com_lever);
        let com = base.position + com_lever;
        let mut levers = [Vector3::zeros(); NUM_LEGS];
        let mut forces = [Vector3::zeros(); NUM_LEGS];
        for i in 0..NUM_LEGS {
            levers[i] = base.position + base.rotation * self.legs[i].p_body - com;
            forces[i] = self.applied_forces[i];
        }
        let (s, c) = base.rpy.z.sin_cos();
        let rz = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
        let inv_inertia_world = rz * self.inv_inertia_body * rz.transpose();
        let model = ModelTick {
            forces: &forces,
            levers: &levers,
            inv_inertia_world: &inv_inertia_world,
            mass: self.cfg.mpc.mass,
            gravity: crate::mpc::GRAVITY,
        };
        self.observer
            .update(&v_com, &base.omega, &model, self.cfg.dt);
        self.status.disturbance_linear = self.observer.linear;
        self.status.disturbance_angular = self.observer.angular;
    }

    fn update_leg_kinematics(&mut self, sensors: &SensorInput) {
        self.legs = leg_kinematics(sensors);
    }

    /// Runs the estimator (always: its map feeds the hazard search and its estimates are
    /// reported) and returns the base state of the configured source.
    fn base_state(
        &mut self,
        sensors: &SensorInput,
        supplied: Option<&SuppliedBaseState>,
    ) -> Result<BaseState> {
        // The legs execute the previous tick's schedule: those it swings give no odometry.
        // So do the legs probing for missing ground or swinging back from a drop: their feet are
        // not on the ground the estimator would take them for.
        let contacts = self.gait.contacts();
        let swinging: [bool; NUM_LEGS] =
            core::array::from_fn(|i| !contacts[i] || self.ground.off_the_ground_or_probing(i));
        let est = *self.proprio.step(sensors, &self.legs, &swinging)?;
        self.status.scheduled_swing = swinging;
        self.status.estimate_position = est.position;
        self.status.estimate_velocity = est.velocity;
        self.status.estimate_plane = est.plane;
        self.status.contact_prob = est.contact_prob;
        self.status.contact_estimate = est.contact;
        self.status.plane_cells = est.plane_cells;
        self.status.stale_imu_samples = est.stale_imu_samples;
        self.status.plane_misfit_ticks = est.plane_misfit_ticks;
        self.status.repeated_states = self.proprio.repeated_states();
        let force = self.proprio.estimator().force_sensors();
        self.status.force_calibrations = force.calibrations();
        self.status.force_offsets = *force.offsets();
        self.status.force_gains = *force.gains();
        match self.cfg.state_source {
            StateSource::Truth => {
                let b = supplied.ok_or(Error::InvalidConfig {
                    field: "base",
                    reason: "the state source is 'truth' but no base state was supplied",
                })?;
                b.validate()?;
                let [w, x, y, z] = b.quaternion;
                let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    w, x, y, z,
                ));
                let rot = q.to_rotation_matrix();
                let (roll, pitch, yaw) = rot.euler_angles();
                Ok(BaseState {
                    position: b.position,
                    velocity: b.velocity,
                    rotation: *rot.matrix(),
                    omega: rot * b.omega_body,
                    rpy: Vector3::new(roll, pitch, yaw),
                    plane: b.plane,
                })
            }
            StateSource::Estimate => Ok(BaseState {
                position: est.position,
                velocity: est.velocity,
                rotation: est.rotation,
                omega: est.omega_world,
                rpy: rpy_of(&est.rotation),
                plane: est.plane,
            }),
        }
    }

    /// Hazard along the commanded direction in the estimated map (paper Sec. IV-A), as the
    /// global CBF input; `None` when the CBF is off, the command is too slow, or nothing is found.
    fn hazard_input(
        &mut self,
        base: &BaseState,
        v_des: &Vector2<f64>,
    ) -> Result<Option<GlobalCbfInput>> {
        if !self.cfg.mpc.cbf.global_enabled || v_des.norm() < self.cfg.hazard_min_speed {
            self.status.hazard = None;
            return Ok(None);
        }
        let direction = v_des.normalize();
        // Hysteresis: while a hazard is held the search starts at the robot (see
        // `find_hazard_within`), so stopping short of a low drop does not forget it.
        let l_near = if self.status.hazard.is_some() {
            0.0
        } else {
            self.cfg.hazard.l_min
        };
        let policy = self.cfg.hazard_in_force(v_des.norm());
        let found = find_hazard_with_drops(
            self.proprio.estimator().map(),
            Some(&self.ground.drops),
            base.position.xy(),
            direction,
            &base.plane,
            &policy,
            l_near,
        )?;
        self.status.hazard = found;
        if found.is_some() {
            self.status.hazard_solves += 1;
        }
        Ok(found.map(|h| GlobalCbfInput {
            direction_xy: direction,
            boundary_point_xy: h.s_prime.xy(),
        }))
    }

    /// This tick's ground forces from the newest due solution (see [`plan`]), and counters.
    fn apply_mpc_forces(&mut self, base: &BaseState) {
        let current = self.mpc.current();
        let stance = self.stance_legs();
        let applied = self.rules.select(
            Some(current),
            self.tick,
            &stance,
            &base.plane,
            &mut self.forces,
        );
        let st = &mut self.status;
        st.mpc_solution_age_s = current
            .usable()
            .then(|| self.tick.saturating_sub(current.built_tick) as f64 * self.cfg.dt);
        match applied {
            Applied::Step(k) => {
                st.mpc_applied_step = Some(k);
                st.mpc_fallback = None;
            }
            Applied::Fallback { fallback, stale } => {
                st.mpc_applied_step = None;
                st.mpc_fallback = Some(fallback);
                st.mpc_fallback_count += 1;
                if stale {
                    st.mpc_stale_count += 1;
                }
            }
        }
    }

    /// Writes the MPC problem of this tick into `self.problem`.
    fn build_mpc_problem(
        &mut self,
        cmd: &UserCommand,
        base: &BaseState,
        footholds: &[Vector3<f64>; NUM_LEGS],
        hazard: Option<GlobalCbfInput>,
    ) -> Result<()> {
        let n = self.cfg.mpc.horizon;
        let dt = self.cfg.mpc.dt;
        self.gait.predict_contacts(dt, &mut self.contact_plan)?;
        // A recovering or probing leg is off the ground until its scheduled lift-off; a leg
        // put down early is on it from now to its scheduled stance.
        for i in 0..NUM_LEGS {
            if self.ground.off_the_ground(i) {
                for k in 0..n {
                    if !self.contact_plan[k][i] {
                        break;
                    }
                    self.contact_plan[k][i] = false;
                }
            }
            if self.ground.forced_down[i] {
                for k in 0..n {
                    if self.contact_plan[k][i] {
                        break;
                    }
                    self.contact_plan[k][i] = true;
                }
            }
        }
        let com_world = base.position + base.rotation * self.cfg.com_offset;
        let v_com = base.velocity + base.omega.cross(&(base.rotation * self.cfg.com_offset));
        let current = self.stance_legs();
        let slope = if self.cfg.mpc.cbf.local_enabled {
            let (pitch, roll) = base.plane.pitch_roll_at_yaw(base.rpy.z);
            Some(LocalCbfInput { pitch, roll })
        } else {
            None
        };
        let input = &mut self.problem;
        input.x0 = SVector::<f64, 12>::from_column_slice(&[
            base.rpy.x,
            base.rpy.y,
            base.rpy.z,
            com_world.x,
            com_world.y,
            com_world.z,
            base.omega.x,
            base.omega.y,
            base.omega.z,
            v_com.x,
            v_com.y,
            v_com.z,
        ]);
        self.reference
            .fill_horizon(cmd, &base.plane, &self.cfg.com_offset, dt, &mut input.x_ref);
        // Lever arms: the current foot while the leg stays down, the planned foothold after a
        // swing; measured from the COM predicted by moving the actual COM with the reference
        // velocity (not from the reference itself, which may lead the body by up to xy_clamp:
        // that would bias every lever arm and hence the pitch torque).
        let mut lifted = [false; NUM_LEGS];
        for k in 0..n {
            let com_k =
                com_world + input.x_ref[0].fixed_rows::<3>(9).into_owned() * (k as f64 * dt);
            for leg in Leg::ALL {
                let i = leg.index();
                let planned = self.contact_plan[k][i];
                if !planned {
                    lifted[i] = true;
                }
                let foot = if current[i] && !lifted[i] {
                    base.position + base.rotation * self.legs[i].p_body
                } else {
                    footholds[i]
                };
                input.foot_lever[k][i] = foot - com_k;
            }
            input.contact[k] = self.contact_plan[k];
        }
        input.plane = base.plane;
        input.disturbance.fill(0.0);
        input
            .disturbance
            .fixed_rows_mut::<3>(6)
            .copy_from(&self.observer.angular);
        input
            .disturbance
            .fixed_rows_mut::<3>(9)
            .copy_from(&self.observer.linear);
        input.hazard = hazard;
        input.slope = slope;
        self.status.mpc_x0 = input.x0;
        self.status.mpc_x_ref0 = input.x_ref[0];
        Ok(())
    }

    fn command_legs(
        &mut self,
        sensors: &SensorInput,
        base: &BaseState,
        footholds: &[Vector3<f64>; NUM_LEGS],
    ) -> Result<()> {
        let base_kin = BaseKinematics {
            position: base.position,
            velocity: base.velocity,
            rotation: base.rotation,
            omega: base.omega,
        };
        let contacts = self.stance_legs();
        let gravity_body = base.rotation.transpose() * Vector3::new(0.0, 0.0, -crate::mpc::GRAVITY);
        for leg in Leg::ALL {
            let i = leg.index();
            let lk = &self.legs[i];
            // Holding the leg's own links against gravity makes the realised ground force equal
            // the MPC's force (whose model carries the legs in the whole-body mass).
            let hold = leg_gravity_compensation(leg, &sensors.leg_q(i), &gravity_body);
            let (tau, dq_des, kd) = match (contacts[i], self.swing[i].as_mut()) {
                (false, Some(traj)) => {
                    let (phase, duration) = match self.ground.recovery[i] {
                        Some((t, d)) => (t / d, d),
                        None => {
                            let map = self.proprio.estimator().map();
                            let c = self.cleared.update(i, traj, map, footholds[i])?;
                            self.status.swing_raises += u64::from(c.first_raise);
                            self.status.swing_clearance_fallbacks += u64::from(c.first_fallback);
                            self.status.swing_casts += u64::from(c.casts);
                            let phase = self.gait.leg_phase(leg);
                            (phase.phase, phase.swing_duration_s)
                        }
                    };
                    let (p, v, _a) = traj.sample(phase, duration)?;
                    let sc = swing_command(lk, &base_kin, &p, &v, &self.cfg.swing);
                    (sc.tau, sc.dq, self.cfg.swing.joint_kd)
                }
                _ => (
                    stance_torque(&lk.jacobian, &base.rotation, &self.forces[i]),
                    Vector3::zeros(),
                    0.0,
                ),
            };
            let mut tau_out = Vector3::zeros();
            for j in 0..3 {
                let m = 3 * i + j;
                let limit = TORQUE_LIMITS[j];
                // Keep the whole motor-law torque at the measured state within the limit, not
                // only the feed-forward part: tau_ff + kd (dq_des - dq). With T = clamp(total)
                // and tau_ff = clamp(T - damping), the motor law tau_ff + damping stays within
                // the limit only while |damping| <= limit (else the outer clamp pins tau_ff and
                // tau_ff + damping leaves it: a fast swing joint, |dq_des - dq| > 2 limit / kd).
                // So the velocity target is first brought within limit / kd of the measured
                // velocity; the runner's torque guard then never sees a command over the limit.
                let dq_cmd = if kd > 0.0 {
                    let reach = limit / kd;
                    sensors.dq[m] + (dq_des[j] - sensors.dq[m]).clamp(-reach, reach)
                } else {
                    dq_des[j]
                };
                let damping = kd * (dq_cmd - sensors.dq[m]);
                let total = tau[j] + hold[j] + damping;
                if total.abs() > limit {
                    self.status.torque_saturations += 1;
                }
                tau_out[j] = (total.clamp(-limit, limit) - damping).clamp(-limit, limit);
                self.output.tau[m] = tau_out[j];
                self.output.q[m] = sensors.q[m];
                self.output.dq[m] = dq_cmd;
                self.output.kp[m] = 0.0;
                self.output.kd[m] = kd;
            }
            // The force a stance foot really receives: tau = -J^T R^T f + hold, inverted, so that a
            // saturated torque is not mistaken by the disturbance observer for a disturbance.
            self.applied_forces[i] = if contacts[i] {
                lk.jacobian
                    .transpose()
                    .try_inverse()
                    .map(|jt_inv| -(base.rotation * (jt_inv * (tau_out - hold))))
                    .filter(|f| f.iter().all(|v| v.is_finite()))
                    .unwrap_or(self.forces[i])
            } else {
                Vector3::zeros()
            };
        }
        Ok(())
    }
}

/// Roll, pitch, yaw (ZYX) of a rotation matrix.
pub fn rpy_of(r: &Matrix3<f64>) -> Vector3<f64> {
    let (roll, pitch, yaw) = Rotation3::from_matrix_unchecked(*r).euler_angles();
    Vector3::new(roll, pitch, yaw)
}

#[cfg(test)]
mod safety_tests;
#[cfg(test)]
mod tests;
