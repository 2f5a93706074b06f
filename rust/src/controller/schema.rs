//! The user-facing configuration schema: every key of the configuration tree (the TOML tables
//! `[contact]`, `[safety]`, `[mpc]`, `[gait]`, `[swing]`, `[estimator]` and the top-level keys)
//! declared once, with its kind, bounds, unit, doc string and the place in [`ControllerConfig`]
//! it reads and writes. Defaults are not restated here: a key's default is whatever
//! `ControllerConfig::default()` holds at its place, so every number lives in one `Default` impl.
//!
//! Everything else derives from this table: [`apply`] (the one conversion from a key and a
//! value, unknown keys rejected naming the valid ones), [`check_bounds`] (called by
//! `ControllerConfig::validate`), and the schema export of the Python bindings, from which the
//! Python dataclasses take their defaults. Cross-field rules (k_pos + k_force = 1, f_min <
//! f_max, solve_every_ticks <= ticks per MPC step, ...) stay in the components' `validate`.

use std::fmt;

use crate::error::{Error, Result};
use crate::estimator::{EstimatorConfig, EstimatorMode};
use crate::gait::{DUTY_RANGE, PERIOD_RANGE_S};
use crate::mpc::config::{MAX_HORIZON, MAX_ITER, MAX_MU, MAX_Q_WEIGHT, MAX_SLACK_PENALTY, MAX_TOL};
use crate::mpc::MpcFormulation;
use crate::terrain::MapMethod;

use super::config::{ControllerConfig, MpcExecution, SafetyPreset, StateSource};

/// The kind of a configuration value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    Bool,
    Int,
    Float,
    /// An integer or nothing (None / key left out).
    OptionalInt,
    /// A fixed-length array of numbers.
    Floats(usize),
    /// One of the listed names.
    Choice(&'static [&'static str]),
}

impl Kind {
    /// Lower-case name as exported to Python ("bool", "int", "float", "optional_int",
    /// "floats", "choice").
    pub fn name(self) -> &'static str {
        match self {
            Kind::Bool => "bool",
            Kind::Int => "int",
            Kind::Float => "float",
            Kind::OptionalInt => "optional_int",
            Kind::Floats(_) => "floats",
            Kind::Choice(_) => "choice",
        }
    }

    fn expected(self) -> &'static str {
        match self {
            Kind::Bool => "true or false",
            Kind::Int => "an integer",
            Kind::Float => "a number",
            Kind::OptionalInt => "an integer or None",
            Kind::Floats(_) => "an array of numbers",
            Kind::Choice(_) => "a string",
        }
    }
}

/// An interval; `lo_open` / `hi_open` exclude the end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub lo: f64,
    pub hi: f64,
    pub lo_open: bool,
    pub hi_open: bool,
}

/// [lo, hi].
const fn closed(lo: f64, hi: f64) -> Option<Bounds> {
    Some(Bounds {
        lo,
        hi,
        lo_open: false,
        hi_open: false,
    })
}

/// (lo, hi].
const fn above(lo: f64, hi: f64) -> Option<Bounds> {
    Some(Bounds {
        lo,
        hi,
        lo_open: true,
        hi_open: false,
    })
}

impl Bounds {
    /// Whether `v` is finite and inside.
    pub fn contains(&self, v: f64) -> bool {
        let lo_ok = if self.lo_open {
            v > self.lo
        } else {
            v >= self.lo
        };
        let hi_ok = if self.hi_open {
            v < self.hi
        } else {
            v <= self.hi
        };
        v.is_finite() && lo_ok && hi_ok
    }
}

impl fmt::Display for Bounds {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let l = if self.lo_open { '(' } else { '[' };
        let r = if self.hi_open { ')' } else { ']' };
        write!(f, "{l}{}, {}{r}", self.lo, self.hi)
    }
}

/// A configuration value in transit between a caller (dict, TOML table) and the structs.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Floats(Vec<f64>),
    None,
}

impl Value {
    fn as_f64(&self) -> f64 {
        match self {
            Value::Float(x) => *x,
            Value::Int(i) => *i as f64,
            _ => f64::NAN,
        }
    }
}

/// Reads a struct field as a [`Value`].
trait ToValue {
    fn to_value(&self) -> Value;
}

/// Writes a [`Value`] that [`apply`] has checked against the field's kind and bounds.
trait FromValue {
    fn from_value(v: &Value) -> Self;
}

impl ToValue for f64 {
    fn to_value(&self) -> Value {
        Value::Float(*self)
    }
}
impl FromValue for f64 {
    fn from_value(v: &Value) -> Self {
        v.as_f64()
    }
}
impl ToValue for bool {
    fn to_value(&self) -> Value {
        Value::Bool(*self)
    }
}
impl FromValue for bool {
    fn from_value(v: &Value) -> Self {
        matches!(v, Value::Bool(true))
    }
}
macro_rules! unsigned {
    ($($t:ty),*) => {$(
        impl ToValue for $t {
            fn to_value(&self) -> Value {
                Value::Int(*self as i64)
            }
        }
        // Bounds are checked before the write and every integer key has lo >= 1 or 0.
        impl FromValue for $t {
            fn from_value(v: &Value) -> Self {
                match v {
                    Value::Int(i) => <$t>::try_from(*i).unwrap_or(0),
                    _ => 0,
                }
            }
        }
    )*};
}
unsigned!(usize, u32, u64);
impl ToValue for Option<u32> {
    fn to_value(&self) -> Value {
        self.map_or(Value::None, |d| Value::Int(i64::from(d)))
    }
}
impl FromValue for Option<u32> {
    fn from_value(v: &Value) -> Self {
        match v {
            Value::Int(i) => u32::try_from(*i).ok(),
            _ => None,
        }
    }
}
impl<const N: usize> ToValue for [f64; N] {
    fn to_value(&self) -> Value {
        Value::Floats(self.to_vec())
    }
}
impl<const N: usize> FromValue for [f64; N] {
    fn from_value(v: &Value) -> Self {
        let mut out = [f64::NAN; N];
        if let Value::Floats(xs) = v {
            for (o, x) in out.iter_mut().zip(xs) {
                *o = *x;
            }
        }
        out
    }
}

/// One configuration key.
pub struct FieldSpec {
    /// `section.name`, or `name` for a top-level key.
    pub path: &'static str,
    pub kind: Kind,
    /// Allowed values of a number (of each element of an array); None for bools and choices.
    pub bounds: Option<Bounds>,
    /// SI unit ("-" for dimensionless, "" for non-numbers).
    pub unit: &'static str,
    pub doc: &'static str,
    /// Reads the key from a configuration.
    pub get: fn(&ControllerConfig) -> Value,
    /// Writes a value already checked against `kind` and `bounds`.
    pub set: fn(&mut ControllerConfig, &Value),
}

impl FieldSpec {
    /// The table the key lives in ("" for a top-level key).
    pub fn section(&self) -> &'static str {
        self.path.rsplit_once('.').map_or("", |(s, _)| s)
    }

    /// The key within its table.
    pub fn name(&self) -> &'static str {
        self.path.rsplit_once('.').map_or(self.path, |(_, n)| n)
    }

    /// The default value (read from `ControllerConfig::default()`).
    pub fn default_value(&self) -> Value {
        (self.get)(&ControllerConfig::default())
    }

    /// Checks the kind and the bounds of `v`.
    pub fn check(&self, v: &Value) -> Result<()> {
        let wrong = || Error::WrongType {
            field: self.path,
            expected: self.kind.expected(),
            got: format!("{v:?}"),
        };
        let in_bounds = |x: f64| match self.bounds {
            Some(b) if !b.contains(x) => Err(Error::OutOfBounds {
                field: self.path,
                value: x,
                bounds: b.to_string(),
            }),
            _ => Ok(()),
        };
        match (self.kind, v) {
            (Kind::Bool, Value::Bool(_)) => Ok(()),
            (Kind::Int | Kind::OptionalInt, Value::Int(i)) => in_bounds(*i as f64),
            (Kind::OptionalInt, Value::None) => Ok(()),
            (Kind::Float, Value::Float(_) | Value::Int(_)) => in_bounds(v.as_f64()),
            (Kind::Floats(n), Value::Floats(xs)) => {
                if xs.len() != n {
                    return Err(Error::BadLength {
                        field: self.path,
                        got: xs.len(),
                        expected: n,
                    });
                }
                xs.iter().try_for_each(|&x| in_bounds(x))
            }
            (Kind::Choice(names), Value::Str(s)) => {
                if names.contains(&s.as_str()) {
                    Ok(())
                } else {
                    Err(Error::UnknownName {
                        field: self.path,
                        got: s.clone(),
                        expected: names.join(", "),
                    })
                }
            }
            _ => Err(wrong()),
        }
    }
}

/// A key whose place is a struct field: reads and writes it through the traits above.
macro_rules! field {
    ($path:literal, $kind:expr, $bounds:expr, $unit:literal, $doc:literal, |$c:ident| $place:expr) => {
        FieldSpec {
            path: $path,
            kind: $kind,
            bounds: $bounds,
            unit: $unit,
            doc: $doc,
            get: |$c: &ControllerConfig| ToValue::to_value(&$place),
            set: |$c: &mut ControllerConfig, v: &Value| $place = FromValue::from_value(v),
        }
    };
}

/// A key naming one of the variants of an enum field (`names[i]` is `variants[i]`).
macro_rules! choice {
    ($path:literal, $names:expr, $variants:expr, $doc:literal, |$c:ident| $place:expr) => {
        FieldSpec {
            path: $path,
            kind: Kind::Choice(&$names),
            bounds: None,
            unit: "",
            doc: $doc,
            get: |$c: &ControllerConfig| {
                let i = $variants.iter().position(|x| *x == $place).unwrap_or(0);
                Value::Str($names[i].to_string())
            },
            set: |$c: &mut ControllerConfig, v: &Value| {
                if let Value::Str(s) = v {
                    if let Some(i) = $names.iter().position(|n| n == s) {
                        $place = $variants[i];
                    }
                }
            },
        }
    };
}

const STATE_SOURCES: [&str; 2] = ["estimate", "truth"];
const EXECUTIONS: [&str; 2] = ["sync", "async"];
const SAFETY_PRESETS: [&str; 2] = ["paper", "measured"];
const MODES: [&str; 2] = ["coupled", "decoupled"];
const MAP_METHODS: [&str; 3] = ["fusion", "point", "local-slope"];
const FORMULATIONS: [&str; 3] = ["full", "sparse", "condensed"];
const DUTY: Option<Bounds> = closed(DUTY_RANGE.0, DUTY_RANGE.1);
const PERIOD: Option<Bounds> = closed(PERIOD_RANGE_S.0, PERIOD_RANGE_S.1);
const HALF_PI: f64 = std::f64::consts::FRAC_PI_2;

fn get_mode(c: &ControllerConfig) -> Value {
    let i = usize::from(c.estimator.mode == EstimatorMode::Decoupled);
    Value::Str(MODES[i].to_string())
}

/// The mode decides the contact source (the decoupled baseline has no terrain information and
/// uses force-only contact), by the rule of `EstimatorConfig::new`.
fn set_mode(c: &mut ControllerConfig, v: &Value) {
    if let Value::Str(s) = v {
        let mode = if s == MODES[1] {
            EstimatorMode::Decoupled
        } else {
            EstimatorMode::Coupled
        };
        c.estimator.mode = mode;
        c.estimator.contact.source = EstimatorConfig::new(mode, c.estimator.map_method)
            .contact
            .source;
    }
}

/// The map window is square: one key sets both sides.
fn set_map_size(c: &mut ControllerConfig, v: &Value) {
    let size = v.as_f64();
    c.estimator.map.length_x = size;
    c.estimator.map.length_y = size;
}

/// The whole schema, in the order of the TOML tables.
pub static FIELDS: &[FieldSpec] = &[
    choice!("state_source", STATE_SOURCES, [StateSource::Estimate, StateSource::Truth],
        "where the base state comes from: \"estimate\" (the estimator, no ground truth) or \"truth\" (a base state supplied by the caller each tick, e.g. the simulator's ground truth)",
        |c| c.state_source),
    field!("mass", Kind::Float, closed(1.0, 100.0), "kg",
        "whole-robot mass used by the MPC (default: the Go1 composite of the robot model)",
        |c| c.mpc.mass),
    // contact: paper eq. 3-6, Table II
    field!("contact.k_pos", Kind::Float, closed(0.0, 1.0), "-",
        "weight of the distance term of P(c) = k_pos P_pos + k_force P_force (paper eq. 3); k_pos + k_force = 1",
        |c| c.estimator.contact.k_pos),
    field!("contact.k_force", Kind::Float, closed(0.0, 1.0), "-",
        "weight of the force term",
        |c| c.estimator.contact.k_force),
    field!("contact.sigma_pos", Kind::Float, above(0.0, 1e6), "1/cm",
        "slope of the distance sigmoid; the distance is the signed distance of the bottom of the foot sphere to the support plane in cm (with metres, Table II's 1.28 would make P_pos flat over any realistic foot height)",
        |c| c.estimator.contact.sigma_pos),
    field!("contact.p_mid", Kind::Float, closed(-100.0, 100.0), "cm",
        "midpoint of the distance sigmoid",
        |c| c.estimator.contact.p_mid),
    field!("contact.sigma_force", Kind::Float, above(0.0, 1e6), "1/sensor unit",
        "slope of the force sigmoid (after force_scale)",
        |c| c.estimator.contact.sigma_force),
    field!("contact.f_mid", Kind::Float, closed(-1e4, 1e4), "sensor unit",
        "midpoint of the force sigmoid (N with the default scale)",
        |c| c.estimator.contact.f_mid),
    field!("contact.force_scale", Kind::Float, above(0.0, 1e6), "-",
        "multiplies the raw foot-force reading before the sigmoid",
        |c| c.estimator.contact.force_scale),
    field!("contact.on_threshold", Kind::Float, above(0.0, 1.0), "-",
        "P(c) at or above which a contact begins; needs force",
        |c| c.estimator.contact.on_threshold),
    field!("contact.off_threshold", Kind::Float, closed(0.0, 1.0), "-",
        "P(c) below which a contact ends (at most on_threshold); a foot on the plane whose force reading drops (pseudo-contact) stays in contact",
        |c| c.estimator.contact.off_threshold),
    // safety: paper Sec. IV, Table I
    field!("safety.global_cbf", Kind::Bool, None, "",
        "enable the global (hazard) CBF rows",
        |c| c.mpc.cbf.global_enabled),
    field!("safety.local_cbf", Kind::Bool, None, "",
        "enable the local (pitch/roll) CBF rows",
        |c| c.mpc.cbf.local_enabled),
    field!("safety.h_thr", Kind::Float, above(0.0, 10.0), "m",
        "height difference that marks a hazard",
        |c| c.hazard.h_thr),
    field!("safety.l_min", Kind::Float, closed(0.0, 10.0), "m",
        "minimum horizontal hazard search distance",
        |c| c.hazard.l_min),
    field!("safety.l_max", Kind::Float, above(0.0, 20.0), "m",
        "maximum horizontal hazard search distance (at least l_min)",
        |c| c.hazard.l_max),
    field!("safety.theta_thr", Kind::Float, above(0.0, HALF_PI), "rad",
        "maximum traversable slope (Table I: 60 deg)",
        |c| c.hazard.theta_thr),
    field!("safety.gamma", Kind::Float, closed(0.0, 5.0), "m",
        "safety margin of the global safe set",
        |c| c.mpc.cbf.gamma),
    field!("safety.delta_pitch", Kind::Float, above(0.0, HALF_PI), "rad",
        "pitch tolerance around the slope (paper Delta phi, 10 deg)",
        |c| c.mpc.cbf.delta_pitch),
    field!("safety.delta_roll", Kind::Float, above(0.0, HALF_PI), "rad",
        "roll tolerance around the slope (paper Delta psi, 10 deg)",
        |c| c.mpc.cbf.delta_roll),
    field!("safety.alpha_global", Kind::Float, above(0.0, 1e3), "1/s",
        "class-K gain of the global CBF",
        |c| c.mpc.cbf.alpha_global),
    field!("safety.alpha_local", Kind::Float, above(0.0, 1e3), "1/s",
        "class-K gain of the local CBFs",
        |c| c.mpc.cbf.alpha_local),
    field!("safety.corridor_half_width", Kind::Float, closed(0.0, 2.0), "m",
        "half-width of the hazard search corridor around the commanded direction",
        |c| c.hazard.half_width),
    choice!("safety.preset", SAFETY_PRESETS, [SafetyPreset::Paper, SafetyPreset::Measured],
        "\"measured\" (default): thresholds from this controller's measured step capability (step down by the commanded speed, step up) on a step-local height measure (walkable slopes and stairs are not hazards) and a CBF boundary at least the feet's reach before a hazard, h_thr unused; \"paper\": the hazard threshold is h_thr against the support plane (Table I; reproduces the paper's experiment) (docs/step_capability.md)",
        |c| c.safety_preset),
    // mpc: convex single-rigid-body MPC over ground reaction forces
    field!("mpc.horizon", Kind::Int, closed(1.0, MAX_HORIZON as f64), "-",
        "number of prediction steps N",
        |c| c.mpc.horizon),
    field!("mpc.dt", Kind::Float, closed(0.002, 0.2), "s",
        "MPC step; horizon * dt should be about one gait period",
        |c| c.mpc.dt),
    field!("mpc.q_weights", Kind::Floats(12), closed(0.0, MAX_Q_WEIGHT), "SI^-2",
        "state weights (roll, pitch, yaw, x, y, z, wx, wy, wz, vx, vy, vz)",
        |c| c.mpc.q_weights),
    field!("mpc.r_weight", Kind::Float, above(0.0, 1e3), "1/N^2",
        "force weight (> 0 keeps the QP strictly convex in the forces)",
        |c| c.mpc.r_weight),
    field!("mpc.mu", Kind::Float, above(0.0, MAX_MU), "-",
        "friction coefficient of the pyramid, in the support-plane frame",
        |c| c.mpc.mu),
    field!("mpc.f_min", Kind::Float, closed(0.0, 1e4), "N",
        "minimum normal force of a stance foot",
        |c| c.mpc.f_min),
    field!("mpc.f_max", Kind::Float, above(0.0, 1e4), "N",
        "maximum normal force of a stance foot (above f_min; about 1.2 m g)",
        |c| c.mpc.f_max),
    field!("mpc.slack_linear", Kind::Float, closed(0.0, MAX_SLACK_PENALTY), "-",
        "linear penalty of CBF slack (relaxation), per unit slack",
        |c| c.mpc.slack_linear),
    field!("mpc.slack_quadratic", Kind::Float, above(0.0, MAX_SLACK_PENALTY), "-",
        "quadratic penalty of CBF slack",
        |c| c.mpc.slack_quadratic),
    field!("mpc.tol", Kind::Float, closed(1e-12, MAX_TOL), "-",
        "solver tolerance (gap and feasibility)",
        |c| c.mpc.tol),
    field!("mpc.max_iter", Kind::Int, closed(1.0, MAX_ITER as f64), "-",
        "solver iteration limit",
        |c| c.mpc.max_iter),
    field!("mpc.solve_every_ticks", Kind::Int, closed(1.0, f64::INFINITY), "-",
        "control ticks (0.002 s) between re-solves, besides the re-solve at every contact switch; at most dt / 0.002",
        |c| c.solve_every_ticks),
    choice!("mpc.execution", EXECUTIONS, [MpcExecution::Sync, MpcExecution::Async],
        "\"sync\" (solve inline in the tick) or \"async\" (solve on a solver thread owned by the controller; the tick hands problems over and applies the newest solution's force plan at the horizon step of its age)",
        |c| c.mpc_execution),
    field!("mpc.latency_ticks", Kind::OptionalInt, closed(0.0, f64::INFINITY), "-",
        "control ticks d from the tick a problem is built at to the first tick applying its solution, or None; sync: the inline solution is held back d ticks (None = 0); async: tick k + d waits for the solution of tick k (bit-reproducible), None = real time; at most round(dt / 0.002) * horizon",
        |c| c.mpc_latency_ticks),
    choice!("mpc.formulation", FORMULATIONS,
        [MpcFormulation::Full, MpcFormulation::Sparse, MpcFormulation::Condensed],
        "QP the MPC solves, the same forces up to the tolerance: \"full\" (all states and forces, one fixed pattern), \"sparse\" (without swing forces and inactive CBF rows) or \"condensed\" (states eliminated, horizon at most 50)",
        |c| c.mpc.formulation),
    field!("mpc.active_set", Kind::Bool, None, "",
        "solve first from the active set of the pattern's last solution, kept only when it satisfies the KKT conditions (the QP's optimum), else clarabel's interior-point solve",
        |c| c.mpc.active_set),
    // gait timing
    field!("gait.trot_period", Kind::Float, PERIOD, "s", "trot cycle", |c| c.gaits.trot.period_s),
    field!("gait.trot_duty", Kind::Float, DUTY, "-", "stance fraction of the trot", |c| c.gaits.trot.duty),
    field!("gait.walk_period", Kind::Float, PERIOD, "s", "crawl (4-beat walk) cycle", |c| c.gaits.walk.period_s),
    field!("gait.walk_duty", Kind::Float, DUTY, "-", "stance fraction of the crawl", |c| c.gaits.walk.duty),
    field!("gait.pace_period", Kind::Float, PERIOD, "s",
        "pace cycle (at 0.34 s / 0.5 the one-side support rolls the body over before the MPC catches it)",
        |c| c.gaits.pace.period_s),
    field!("gait.pace_duty", Kind::Float, DUTY, "-", "stance fraction of the pace", |c| c.gaits.pace.duty),
    field!("gait.bound_period", Kind::Float, PERIOD, "s", "bound cycle", |c| c.gaits.bound.period_s),
    field!("gait.bound_duty", Kind::Float, DUTY, "-", "stance fraction of the bound", |c| c.gaits.bound.duty),
    // footsteps and swing legs
    field!("swing.apex_height", Kind::Float, above(0.0, 0.25), "m",
        "swing apex above max(lift-off, touchdown) height",
        |c| c.apex_height),
    field!("swing.clearance", Kind::Float, closed(0.0, 0.1), "m",
        "distance kept between the swing foot and the mapped terrain (the apex is raised where the swing would come closer); 0 = the paper's swing, no terrain check",
        |c| c.clearance.margin_m),
    field!("swing.raibert_gain", Kind::Float, closed(0.0, 2.0), "s",
        "velocity feedback gain k of the Raibert foothold k (v - v_des)",
        |c| c.raibert.velocity_gain_s),
    field!("swing.foothold_clamp", Kind::Float, closed(0.0, 0.4), "m",
        "maximum foothold offset from the hip's nominal point, per axis of the heading frame",
        |c| c.raibert.max_offset_m),
    field!("swing.kp", Kind::Float, above(0.0, 1e5), "N/m", "Cartesian swing stiffness", |c| c.swing.kp),
    field!("swing.kd", Kind::Float, above(0.0, 1e4), "N s/m", "Cartesian swing damping", |c| c.swing.kd),
    field!("swing.joint_kd", Kind::Float, closed(0.0, 20.0), "N m s/rad",
        "joint damping toward the swing joint velocity",
        |c| c.swing.joint_kd),
    // state and terrain estimation, paper Sec. III
    FieldSpec {
        path: "estimator.mode",
        kind: Kind::Choice(&MODES),
        bounds: None,
        unit: "",
        doc: "\"coupled\" (foot heights from the support plane, the paper) or \"decoupled\" (flat-ground foot heights, force-only contact)",
        get: get_mode,
        set: set_mode,
    },
    choice!("estimator.map_method", MAP_METHODS,
        [MapMethod::Fusion, MapMethod::PointUpdate, MapMethod::LocalSlope],
        "\"fusion\" (paper Algorithm 1), \"point\" (point updating baseline) or \"local-slope\" (local slope approximation baseline)",
        |c| c.estimator.map_method),
    field!("estimator.resolution", Kind::Float, closed(0.01, 0.5), "m", "map cell size",
        |c| c.estimator.map.resolution),
    FieldSpec {
        path: "estimator.map_size",
        kind: Kind::Float,
        bounds: closed(3.0, 50.0),
        unit: "m",
        doc: "side of the square map window that follows the robot (sets both map.length_x and map.length_y)",
        get: |c| Value::Float(c.estimator.map.length_x),
        set: set_map_size,
    },
    field!("estimator.foot_radius", Kind::Float, closed(0.0, 0.1), "m",
        "foot sphere radius (map heights are foot centre minus this)",
        |c| c.estimator.foot_radius),
    field!("estimator.foot_compliance", Kind::Float, closed(0.0, 1e-2), "m/N",
        "compression of a loaded foot per newton of normal force; the estimator measures the leg to the undeformed foot (0: rigid; the project's MuJoCo Go1 measures 2.4e-5, menagerie's softened feet 1.0e-4; 2.4e-5 cuts the height drift at 1 m/s on flat ground from 8.3 to 0.7 cm in 6 s but raises the platform error on paper_slopes from 0.7 to 1.8 cm)",
        |c| c.estimator.foot_compliance),
    field!("estimator.touchdown_ramp_s", Kind::Float, closed(0.0, 1.0), "s",
        "time over which a new stance's horizontal leg odometry is ramped in (a landing foot slides for ~30 ms before it sticks); 0 trusts it at once",
        |c| c.estimator.stance.touchdown_ramp_s),
];

/// The tables, in order.
pub const SECTIONS: [&str; 6] = ["contact", "safety", "mpc", "gait", "swing", "estimator"];

/// The key `path` ("mpc.mu", or "mass" at the top level).
pub fn spec(path: &str) -> Option<&'static FieldSpec> {
    FIELDS.iter().find(|f| f.path == path)
}

/// The valid keys of `section` ("" for the top level: its keys and the table names).
pub fn keys_of(section: &str) -> Vec<&'static str> {
    let mut keys: Vec<&'static str> = FIELDS
        .iter()
        .filter(|f| f.section() == section)
        .map(|f| f.name())
        .collect();
    if section.is_empty() {
        keys.extend(SECTIONS);
    }
    keys
}

/// The error for an unknown `key` of `section`, naming the valid ones.
pub fn unknown_key(section: &str, key: &str) -> Error {
    let path = if section.is_empty() {
        key.to_string()
    } else {
        format!("{section}.{key}")
    };
    Error::UnknownKey {
        path,
        expected: keys_of(section).join(", "),
    }
}

/// Writes `value` to `section.key` of `cfg` after checking its kind and bounds. None keeps a
/// non-optional key at its current value (TOML has no None; a dict may carry one).
pub fn apply(cfg: &mut ControllerConfig, section: &str, key: &str, value: &Value) -> Result<()> {
    let f = FIELDS
        .iter()
        .find(|f| f.section() == section && f.name() == key)
        .ok_or_else(|| unknown_key(section, key))?;
    if *value == Value::None && f.kind != Kind::OptionalInt {
        return Ok(());
    }
    f.check(value)?;
    (f.set)(cfg, value);
    Ok(())
}

/// Component field names (as the components' own `validate` reports them) -> schema keys.
const COMPONENT_NAMES: [(&str, &str); 15] = [
    ("hazard.h_thr", "safety.h_thr"),
    ("hazard.l_min", "safety.l_min"),
    ("hazard.l_max", "safety.l_max"),
    ("hazard.theta_thr", "safety.theta_thr"),
    ("hazard.half_width", "safety.corridor_half_width"),
    ("mpc.cbf.gamma", "safety.gamma"),
    ("mpc.cbf.alpha_global", "safety.alpha_global"),
    ("mpc.cbf.alpha_local", "safety.alpha_local"),
    ("mpc.cbf.delta_pitch", "safety.delta_pitch"),
    ("mpc.cbf.delta_roll", "safety.delta_roll"),
    ("raibert.velocity_gain_s", "swing.raibert_gain"),
    ("raibert.max_offset_m", "swing.foothold_clamp"),
    ("map.length_x", "estimator.map_size"),
    ("map.resolution", "estimator.resolution"),
    ("stance.touchdown_ramp_s", "estimator.touchdown_ramp_s"),
];

/// `e` with a component's field name replaced by the schema key a user wrote.
pub fn user_error(e: Error) -> Error {
    let user = |field: &'static str| {
        COMPONENT_NAMES
            .iter()
            .find(|(c, _)| *c == field)
            .map_or(field, |(_, u)| u)
    };
    match e {
        Error::InvalidConfig { field, reason } => Error::InvalidConfig {
            field: user(field),
            reason,
        },
        Error::OutOfRange {
            field,
            value,
            min,
            max,
        } => Error::OutOfRange {
            field: user(field),
            value,
            min,
            max,
        },
        Error::NonFinite { field, value } => Error::NonFinite {
            field: user(field),
            value,
        },
        other => other,
    }
}

/// Checks every key of `cfg` against its schema bounds (the errors name the key, the value and
/// the interval).
pub fn check_bounds(cfg: &ControllerConfig) -> Result<()> {
    FIELDS.iter().try_for_each(|f| f.check(&(f.get)(cfg)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_key_is_unique_and_its_default_is_inside_its_bounds() {
        for (i, f) in FIELDS.iter().enumerate() {
            assert!(FIELDS[..i].iter().all(|g| g.path != f.path), "{}", f.path);
            assert!(
                f.section().is_empty() || SECTIONS.contains(&f.section()),
                "{}",
                f.path
            );
            f.check(&f.default_value()).unwrap();
        }
    }

    #[test]
    fn every_key_round_trips_through_apply() {
        let d = ControllerConfig::default();
        for f in FIELDS {
            let mut c = ControllerConfig::default();
            apply(&mut c, f.section(), f.name(), &f.default_value()).unwrap();
            assert_eq!((f.get)(&c), (f.get)(&d), "{}", f.path);
        }
        let mut c = ControllerConfig::default();
        apply(&mut c, "mpc", "mu", &Value::Float(0.7)).unwrap();
        assert_eq!(c.mpc.mu, 0.7);
    }

    #[test]
    fn unknown_key_names_the_key_and_the_valid_ones() {
        let mut c = ControllerConfig::default();
        let e = apply(&mut c, "mpc", "horizn", &Value::Int(3))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("mpc.horizn: unknown key (expected one of horizon, dt,"),
            "{e}"
        );
        let e = apply(&mut c, "", "mpc_x", &Value::Int(3)).unwrap_err();
        assert!(e.to_string().contains("state_source, mass, contact"), "{e}");
    }

    #[test]
    fn out_of_bounds_and_wrong_kind_name_the_key_value_and_interval() {
        let mut c = ControllerConfig::default();
        let e = apply(&mut c, "mpc", "mu", &Value::Float(0.0)).unwrap_err();
        assert_eq!(e.to_string(), "mpc.mu: value 0 is outside (0, 3]");
        let e = apply(&mut c, "mpc", "horizon", &Value::Float(3.0)).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("mpc.horizon: expected an integer"),
            "{e}"
        );
        let e = apply(&mut c, "mpc", "execution", &Value::Str("fast".into())).unwrap_err();
        assert_eq!(
            e.to_string(),
            "mpc.execution: \"fast\" is not one of sync, async"
        );
    }

    #[test]
    fn decoupled_mode_uses_force_only_contact() {
        let mut c = ControllerConfig::default();
        apply(&mut c, "estimator", "mode", &Value::Str("decoupled".into())).unwrap();
        assert_eq!(
            c.estimator.contact.source,
            crate::contact::ContactSource::ForceOnly
        );
    }
}
