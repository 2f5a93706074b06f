//! State estimation (paper Sec. III-C): the 18-state linear Kalman filter coupled with contact and
//! terrain estimation.
//!
//! One [`StateEstimator::step`] (docs/tick_dataflow.md, "Estimation steps", steps 2-4):
//! 1. check the input at the boundary (a bad input is an error and leaves the state untouched);
//! 2. contact: P(c) from the force and from the distance of the predicted foot position (prior base
//!    position after dt plus R p_i^B) to the LAST plane: the previous tick's support plane in the
//!    coupled mode, flat ground z = 0 in the decoupled mode;
//! 3. Kalman predict with the IMU acceleration and update with the kinematics, leg odometry and the
//!    foot heights, using P(c) and the same plane;
//! 4. terrain map update with the filtered foot positions and P(c) of the legs whose vertical
//!    stance window is open; then the support plane under the body (PCA over the map, or the
//!    method's own plane).
//!
//! Vertical drift (issue 11). A loaded foot sinks into the ground by an amount that depends on
//! the foot (2-7 mm at impact on the project's Go1 model, ~24 mm on menagerie-derived soft feet),
//! and three things turned that sink into a height drift: the vertical leg velocity read the sink
//! rate as trunk motion (`KfNoise::vertical_velocity_inflation` ignores those rows), stance feet
//! were held from touchdown to the scheduled lift-off though they sink in between (`stance`:
//! vertical window from the release force; `KfNoise::vertical_stance_foot_factor` lets a held
//! foot yield to the support plane), and the map was written by feet at touchdown but pinned
//! them loaded (map gated by the same window). `sole` measures the sink online, so the rolling
//! radius and the ground under a stance foot follow it. The same defaults serve every foot.
//!
//! The stance weight that scales the process and measurement noise of a leg is its contact
//! decision (the paper's "estimated contact"), 0 while the controller swings the leg, ramped in
//! over the first `stance.touchdown_ramp_s` of a stance ([`stance`]), and set to 0 for the tick
//! when the leg's odometry fails the velocity gate (the foot moves: lift-off before the contact
//! decision drops, or a slip). P(c) itself saturates
//! near 0.8 for a loaded foot and is ~0.2 in pseudo-contact, so scaling the A1-style inflation
//! (1 + (1 - P) k) by P(c) directly would discard the legs exactly when the fusion keeps them in
//! contact. P(c) enters the foot-height targets, as in the paper's observation equation.
//!
//! The orientation is the IMU's (not estimated). Nothing allocates after [`StateEstimator::new`].

pub mod force_calibration;
pub mod force_offset;
pub mod input;
pub mod measurement;
pub mod noise;
pub mod plane_misfit;
pub mod process;
pub mod sole;
pub mod stance;
pub mod synthetic;

use nalgebra::{Matrix3, Vector3};

use crate::contact::{ContactConfig, ContactEstimator, ContactSource};
use crate::error::{check_finite, Error, Result};
use crate::plane::Plane;
use crate::terrain::{
    plane_fit, FusionConfig, LocalSlopeConfig, MapConfig, MapMethod, PlaneFitConfig,
    PointUpdateConfig, TerrainConfig, TerrainEstimator, TerrainMap,
};

pub use input::{EstimatorInput, OutlierRules};
pub use noise::KfNoise;
use process::KalmanState;
use stance::StanceTrust;
pub use stance::StanceTrustConfig;

/// Standard gravity, m/s^2 (world z up; the robot model's value).
pub use crate::robot::GRAVITY;

/// Whether terrain information feeds back into contact and state estimation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EstimatorMode {
    /// The paper's framework: the last support plane gives the foot-height targets and the
    /// contact distance.
    Coupled,
    /// Baseline: flat ground z = 0 for the foot heights and the contact distance (the public
    /// 18-state filters). The map and plane are still estimated and reported.
    Decoupled,
}

/// Every parameter of the estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorConfig {
    pub mode: EstimatorMode,
    pub map_method: MapMethod,
    pub contact: ContactConfig,
    pub map: MapConfig,
    pub plane: PlaneFitConfig,
    pub fusion: FusionConfig,
    pub point_update: PointUpdateConfig,
    pub local_slope: LocalSlopeConfig,
    pub noise: KfNoise,
    pub outliers: OutlierRules,
    /// Foot sphere radius, m (Go1 URDF 0.02; MuJoCo menagerie 0.023).
    pub foot_radius: f64,
    /// Compression of a loaded foot (and of the ground under it) per newton of normal force,
    /// m/N; the leg kinematics are moved by it to the undeformed foot (see
    /// `controller::proprioception`). Default 0 (rigid). The project's MuJoCo Go1 measures
    /// 2.4e-5 (about 3 mm over 0-130 N, least squares), menagerie's softened feet 1.0e-4. With
    /// 2.4e-5 the estimate's height drift on flat ground at 1 m/s falls from 8.3 to 0.7 cm in
    /// 6 s, but on `paper_slopes` the world-frame platform error grows from 0.7 to 1.8 cm, so it
    /// is not the default.
    pub foot_compliance: f64,
    /// Contact probability from which a foot position is a foothold for the map.
    pub foothold_min_prob: f64,
    /// Stance weights of the filter (touchdown ramp).
    pub stance: StanceTrustConfig,
}

impl Default for EstimatorConfig {
    /// Coupled, fusion map at 0.05 m, Table II contact model.
    fn default() -> Self {
        Self::new(EstimatorMode::Coupled, MapMethod::Fusion)
    }
}

impl EstimatorConfig {
    /// Defaults for a mode and map method. The decoupled mode uses force-only contact (it has no
    /// terrain information); the coupled mode the fused contact model. Override freely.
    pub fn new(mode: EstimatorMode, map_method: MapMethod) -> Self {
        let terrain = TerrainConfig::default();
        Self {
            mode,
            map_method,
            contact: ContactConfig {
                source: match mode {
                    EstimatorMode::Coupled => ContactSource::Fused,
                    EstimatorMode::Decoupled => ContactSource::ForceOnly,
                },
                ..ContactConfig::default()
            },
            map: terrain.map,
            plane: terrain.plane,
            fusion: terrain.fusion,
            point_update: terrain.point_update,
            local_slope: terrain.local_slope,
            noise: KfNoise::default(),
            outliers: OutlierRules::default(),
            foot_radius: terrain.foot_radius,
            foot_compliance: 0.0,
            foothold_min_prob: terrain.foothold_min_prob,
            stance: StanceTrustConfig::default(),
        }
    }

    /// The terrain part of the configuration.
    pub fn terrain(&self) -> TerrainConfig {
        TerrainConfig {
            method: self.map_method,
            map: self.map,
            fusion: self.fusion,
            point_update: self.point_update,
            local_slope: self.local_slope,
            plane: self.plane,
            foot_radius: self.foot_radius,
            foothold_min_prob: self.foothold_min_prob,
        }
    }

    /// Checks every part; errors name the field.
    pub fn validate(&self) -> Result<()> {
        self.contact.validate()?;
        self.terrain().validate()?;
        self.noise.validate()?;
        self.stance.validate()?;
        check_finite("foot_compliance", self.foot_compliance)?;
        if !(0.0..=1e-2).contains(&self.foot_compliance) {
            return Err(Error::OutOfRange {
                field: "foot_compliance",
                value: self.foot_compliance,
                min: 0.0,
                max: 1e-2,
            });
        }
        self.outliers.validate()
    }
}

/// The estimate after a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorOutput {
    /// Trunk origin, world, m.
    pub position: Vector3<f64>,
    /// Trunk velocity, world, m/s.
    pub velocity: Vector3<f64>,
    /// Body-to-world rotation (from the IMU).
    pub rotation: Matrix3<f64>,
    /// Angular velocity, world frame, rad/s.
    pub omega_world: Vector3<f64>,
    /// Filtered foot centres, world, m.
    pub foot_pos_world: [Vector3<f64>; 4],
    /// Contact probability P(c) per leg.
    pub contact_prob: [f64; 4],
    /// Contact decision per leg.
    pub contact: [bool; 4],
    /// Support plane under the body (ground, not foot centres).
    pub plane: Plane,
    /// Map cells behind the plane (0 when not from the map).
    pub plane_cells: usize,
    /// Whether the plane is the PCA of map cells.
    pub plane_from_map: bool,
    /// Inputs rejected since construction (non-finite or beyond the outlier rules).
    pub rejected_inputs: u64,
    /// Ticks since construction whose IMU sample (quaternion, gyro, accelerometer) repeated the
    /// previous tick's bit for bit: a stale sample, predicted without the IMU acceleration.
    pub stale_imu_samples: u64,
    /// Ticks since construction on which the mapped ground near some foot lay below the support
    /// plane past the gate, so that the foot-height rows were weakened ([`plane_misfit`]): the
    /// ground under the body was not one plane (a step, stairs).
    pub plane_misfit_ticks: u64,
    /// Estimated sole sink under load, m (the foot centre is foot_radius minus this above its
    /// ground; see [`sole`]).
    pub sole_sink: f64,
}

impl EstimatorOutput {
    fn initial() -> Self {
        Self {
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            rotation: Matrix3::identity(),
            omega_world: Vector3::zeros(),
            foot_pos_world: [Vector3::zeros(); 4],
            contact_prob: [0.0; 4],
            contact: [false; 4],
            plane: Plane::flat(0.0),
            plane_cells: 0,
            plane_from_map: false,
            rejected_inputs: 0,
            stale_imu_samples: 0,
            plane_misfit_ticks: 0,
            sole_sink: 0.0,
        }
    }
}

/// Contact + Kalman filter + terrain, run tick by tick.
#[derive(Debug, Clone)]
pub struct StateEstimator {
    cfg: EstimatorConfig,
    kf: KalmanState,
    contact: ContactEstimator,
    terrain: TerrainEstimator,
    out: EstimatorOutput,
    initialised: bool,
    stance: StanceTrust,
    /// The last accepted IMU sample (quaternion, gyro, accelerometer), for stale detection.
    last_imu: Option<ImuSample>,
    /// Foot-force sensor offsets learnt in the air.
    force_offsets: force_offset::ForceOffsets,
    /// Sole sink under load (effective foot radius r - s).
    sole: sole::SoleSink,
}

/// One IMU sample as the estimator received it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ImuSample {
    quaternion: [f64; 4],
    gyro: Vector3<f64>,
    accel: Vector3<f64>,
}

impl StateEstimator {
    /// Validates `cfg` and allocates the map; call [`reset`](Self::reset) before the first step.
    pub fn new(cfg: EstimatorConfig) -> Result<Self> {
        cfg.validate()?;
        Ok(Self {
            kf: KalmanState::new(&Vector3::zeros(), &[Vector3::zeros(); 4], &cfg.noise),
            contact: ContactEstimator::new(&cfg.contact)?,
            terrain: TerrainEstimator::new(&cfg.terrain())?,
            out: EstimatorOutput::initial(),
            initialised: false,
            stance: StanceTrust::new(cfg.stance),
            last_imu: None,
            force_offsets: force_offset::ForceOffsets::default(),
            sole: sole::SoleSink::default(),
            cfg,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &EstimatorConfig {
        &self.cfg
    }

    /// Restarts at trunk `position` (world, m) with orientation `quaternion` (w, x, y, z) and the
    /// feet at `foot_pos_body` (body frame), at rest, with an empty map. The robot is assumed to
    /// stand on its feet: they are the first footholds (confidence `foothold_min_prob`, so real
    /// contacts soon outweigh them) and the first plane is the plane through them.
    pub fn reset(
        &mut self,
        position: Vector3<f64>,
        quaternion: [f64; 4],
        foot_pos_body: &[Vector3<f64>; 4],
    ) -> Result<()> {
        for (field, v) in [
            ("estimator.reset.position.x", position.x),
            ("estimator.reset.position.y", position.y),
            ("estimator.reset.position.z", position.z),
        ] {
            check_finite(field, v)?;
        }
        let rules = &self.cfg.outliers;
        let rotation =
            input::rotation_from_quaternion(&quaternion, rules.quaternion_norm_tolerance)?;
        input::check_foot_positions(foot_pos_body, rules)?;
        let feet = foot_pos_body.map(|f| position + rotation * f);
        self.kf = KalmanState::new(&position, &feet, &self.cfg.noise);
        self.contact.reset();
        self.stance.reset_settled();
        self.terrain.recentre(position.x, position.y);
        self.terrain.clear_standing_on(&feet)?;
        let rejected = self.out.rejected_inputs;
        let stale = self.out.stale_imu_samples;
        let misfit = self.out.plane_misfit_ticks;
        self.last_imu = None;
        self.force_offsets.reset();
        self.sole.reset();
        self.out = EstimatorOutput {
            position,
            rotation,
            foot_pos_world: feet,
            plane: plane_fit::feet_plane(&feet, &[true; 4], self.effective_foot_radius()),
            rejected_inputs: rejected,
            stale_imu_samples: stale,
            plane_misfit_ticks: misfit,
            sole_sink: self.sole.sink(),
            ..EstimatorOutput::initial()
        };
        self.initialised = true;
        Ok(())
    }

    /// One tick (module doc). On error the estimate is unchanged and `rejected_inputs` counts it.
    pub fn step(&mut self, input: &EstimatorInput) -> Result<&EstimatorOutput> {
        if !self.initialised {
            return Err(Error::InvalidConfig {
                field: "estimator",
                reason: "call reset() before the first step()",
            });
        }
        let rotation = match input::validate(input, &self.cfg.outliers) {
            Ok(r) => r,
            Err(e) => {
                self.out.rejected_inputs += 1;
                return Err(e);
            }
        };
        let dt = input.dt;
        // A real Go1's IMU repeats its last sample for up to ~10 ticks now and then. Noise makes
        // two genuine consecutive samples differ in some bit, so a bit-identical repeat is stale:
        // its acceleration is not this tick's, and the prediction runs at constant velocity.
        let imu = ImuSample {
            quaternion: input.quaternion,
            gyro: input.gyro,
            accel: input.accel,
        };
        let stale = self.last_imu == Some(imu);
        let accel_world = if stale {
            Vector3::zeros()
        } else {
            rotation * input.accel - Vector3::new(0.0, 0.0, GRAVITY)
        };
        let kf_plane = match self.cfg.mode {
            EstimatorMode::Coupled => self.out.plane,
            EstimatorMode::Decoupled => Plane::flat(0.0),
        };

        // Contact from force and the predicted feet's distance to the last plane.
        let radius = self.effective_foot_radius();
        let base_pred = self.kf.predicted_position(&accel_world, dt);
        let mut distance = [0.0; 4];
        for (d, pb) in distance.iter_mut().zip(&input.foot_pos_body) {
            *d = kf_plane.signed_distance(&(base_pred + rotation * pb)) - radius;
        }
        let mut offsets = self.force_offsets;
        offsets.update(&input.foot_force, &distance, &input.scheduled_swing, dt);
        // Standing still on four feet: offsets and gains from the known weight.
        offsets.update_stand(
            &force_calibration::StandSample {
                reading: &input.foot_force,
                foot_pos_body: &input.foot_pos_body,
                foot_vel_body: &input.foot_vel_body,
                gyro: &input.gyro,
                rotation: &rotation,
                ground_normal: &kf_plane.normal,
                scheduled_swing: &input.scheduled_swing,
                distance: &distance,
                dt,
            },
            self.cfg.contact.force_scale,
        );
        let foot_force = offsets.corrected(&input.foot_force);
        let mut contact = self.contact.clone();
        let c = contact.update(&distance, &foot_force);
        let mut stance_trust = self.stance;
        let normal_force = foot_force.map(|f| (f * self.cfg.contact.force_scale).max(0.0));
        let contact_weight =
            stance_trust.weights(&c.contact, &input.scheduled_swing, &normal_force, dt);

        // The plane's misfit near each foot weakens that foot's height row (`plane_misfit`);
        // the decoupled filter keeps the paper's flat-ground rows.
        let height_variance = match self.cfg.mode {
            EstimatorMode::Coupled => plane_misfit::foot_height_variance(
                self.terrain.map(),
                &kf_plane,
                &std::array::from_fn(|leg| self.kf.foot(leg)),
                &self.cfg.noise,
                dt,
            ),
            EstimatorMode::Decoupled => [0.0; 4],
        };
        // Kalman filter; contact legs whose odometry says the foot moves are treated as swinging.
        let mut meas = measurement::MeasurementInput {
            rotation: &rotation,
            omega_body: &input.gyro,
            foot_pos_body: &input.foot_pos_body,
            foot_vel_body: &input.foot_vel_body,
            prob: &c.prob,
            stance: &contact_weight,
            plane: &kf_plane,
            foot_radius: radius,
            height_variance: &height_variance,
        };
        let noise = self.cfg.noise;
        let v_pred = self.kf.velocity() + accel_world * dt;
        let stance = measurement::gated_stance(
            &self.kf,
            &meas,
            &v_pred,
            dt,
            &noise,
            self.cfg.outliers.leg_velocity_gate,
        );
        meas.stance = &stance;
        let mut kf = self.kf.clone();
        kf.predict(&accel_world, dt, &stance, &input.foot_roll_velocity, &noise);
        measurement::update(&mut kf, &meas, &noise);
        kf.guard(self.cfg.noise.variance_floor);
        if !kf.is_finite() {
            self.out.rejected_inputs += 1;
            return Err(Error::NonFinite {
                field: "estimator.state",
                value: f64::NAN,
            });
        }
        let position = kf.position();
        let feet: [Vector3<f64>; 4] = std::array::from_fn(|leg| kf.foot(leg));

        // Terrain: map update with the filtered feet, then the plane under the body.
        self.terrain.recentre(position.x, position.y);
        // Only feet whose vertical window is open write the map: they are loaded as they will be
        // when the foot-height rows pin them to it (see `stance`). A foot mapped at touchdown,
        // before it sinks, and pinned loaded would lift map and trunk by its sink every step
        // (measured: +1.6 cm/s on soft feet at 1 m/s).
        let map_prob: [f64; 4] = std::array::from_fn(|leg| {
            if stance[leg].z > 0.0 && stance_trust.vertical_open()[leg] {
                c.prob[leg]
            } else {
                0.0
            }
        });
        let mut sole = self.sole;
        sole.update(
            &std::array::from_fn(|leg| c.contact[leg] && !input.scheduled_swing[leg]),
            &stance_trust.vertical_open(),
            &input.scheduled_swing,
            &std::array::from_fn(|leg| (position + rotation * input.foot_pos_body[leg]).z),
            self.cfg.foot_radius,
        );
        // The terrain takes the ground r below a foot centre; a sunk foot's ground is r - s below.
        let ground_feet = feet.map(|f| f + kf_plane.normal * sole.sink());
        self.terrain.update(&ground_feet, &map_prob)?;
        let yaw = rotation[(1, 0)].atan2(rotation[(0, 0)]);
        // Where the map is too sparse for PCA the plane is fitted through the feet in contact.
        // A foot the controller swings is left out even while its contact decision holds: the
        // plane through it tilts towards it, its distance to the plane stays small, P(c) stays
        // above the off threshold and the decision holds on (measured: a lifted foot kept in
        // contact for 0.2 s tilted the plane 50 deg on flat ground, own model, 1 m/s, realistic
        // sensors with stale IMU runs, and the robot fell).
        let planted: [bool; 4] =
            std::array::from_fn(|leg| c.contact[leg] && !input.scheduled_swing[leg]);
        let plane =
            self.terrain
                .support_plane((position.x, position.y), yaw, &ground_feet, &planted);

        self.kf = kf;
        self.contact = contact;
        self.stance = stance_trust;
        self.last_imu = Some(imu);
        self.force_offsets = offsets;
        self.sole = sole;
        self.out = EstimatorOutput {
            position,
            velocity: self.kf.velocity(),
            rotation,
            omega_world: rotation * input.gyro,
            foot_pos_world: feet,
            contact_prob: c.prob,
            contact: c.contact,
            plane: plane.plane,
            plane_cells: plane.cells,
            plane_from_map: plane.from_map,
            rejected_inputs: self.out.rejected_inputs,
            stale_imu_samples: self.out.stale_imu_samples + stale as u64,
            plane_misfit_ticks: self.out.plane_misfit_ticks
                + height_variance.iter().any(|&v| v > 0.0) as u64,
            sole_sink: self.sole.sink(),
        };
        Ok(&self.out)
    }

    /// The last estimate.
    pub fn output(&self) -> &EstimatorOutput {
        &self.out
    }

    /// Foot radius less the estimated sole sink under load, m: the rolling radius and the height
    /// of a stance foot's centre above its ground ([`sole`]).
    pub fn effective_foot_radius(&self) -> f64 {
        self.cfg.foot_radius - self.sole.sink()
    }

    /// Estimated sole sink under load (m) and the stances behind it.
    pub fn sole_sink(&self) -> (f64, u64) {
        (self.sole.sink(), self.sole.samples())
    }

    /// Foot-force offsets learnt in the air (sensor units per leg) and the air ticks behind them.
    pub fn force_offsets(&self) -> (&[f64; 4], u64) {
        (self.force_offsets.offsets(), self.force_offsets.updates())
    }

    /// The foot-force sensor model: offsets, gains and stand calibrations
    /// ([`force_offset`], [`force_calibration`]).
    pub fn force_sensors(&self) -> &force_offset::ForceOffsets {
        &self.force_offsets
    }

    /// The active terrain method's map (all unknown for local slope).
    pub fn map(&self) -> &TerrainMap {
        self.terrain.map()
    }

    /// The map for a direct write (a step found by an early touchdown); `None` unless the
    /// terrain method is the fusion ([`TerrainEstimator::map_mut`]).
    pub fn map_mut(&mut self) -> Option<&mut TerrainMap> {
        self.terrain.map_mut()
    }

    /// The terrain estimator (footholds, method).
    pub fn terrain(&self) -> &TerrainEstimator {
        &self.terrain
    }

    /// The filter's state covariance (18 x 18, order p, v, feet).
    pub fn covariance(&self) -> &process::StateCovariance {
        &self.kf.p
    }
}

#[cfg(test)]
mod tests;
