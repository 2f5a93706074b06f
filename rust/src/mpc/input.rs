//! Per-solve inputs of the MPC and their validation at the boundary.

use std::collections::HashSet;
use std::sync::{Mutex, OnceLock};

use nalgebra::{SVector, Vector2, Vector3};

use crate::error::{check_finite, check_len, Error, Result};
use crate::plane::Plane;

/// Hazard boundary of the global CBF (paper Sec. IV-A): safe set d.(S' - P) >= gamma on xy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GlobalCbfInput {
    /// Unit commanded walking direction d in the world xy plane.
    pub direction_xy: Vector2<f64>,
    /// Projected hazard point S' in the world xy plane, m.
    pub boundary_point_xy: Vector2<f64>,
}

/// Estimated slope of the local CBF (paper Sec. IV-B): the body pitch and roll a body resting on
/// the support plane with the current heading would have (see [`Plane::pitch_roll_at_yaw`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalCbfInput {
    /// Slope pitch theta_pitch, rad (positive = rotation about +y, nose down).
    pub pitch: f64,
    /// Slope roll theta_roll, rad (positive = rotation about +x).
    pub roll: f64,
}

/// Inputs of one solve. Preallocated by [`crate::mpc::Mpc::new`] with length N per-step vectors;
/// the caller overwrites the values in place.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcInput {
    /// Current state [rpy, p_com, omega, v_com] (rad, m, rad/s world, m/s world).
    pub x0: SVector<f64, 12>,
    /// References of the predicted states x_1..x_N (N entries). Yaw is not wrapped: give the
    /// reference yaw continuous with x0's yaw (the cost penalises the plain difference).
    pub x_ref: Vec<SVector<f64, 12>>,
    /// Lever arms foot_i - p_com in the world at steps 0..N-1, m, leg order FR, FL, RR, RL.
    pub foot_lever: Vec<[Vector3<f64>; 4]>,
    /// Contact flags of the four legs at steps 0..N-1 (true = stance).
    pub contact: Vec<[bool; 4]>,
    /// Support plane: the friction pyramid is expressed in its frame (`Plane::rotation`).
    pub plane: Plane,
    /// Hazard of the global CBF; `None` makes the global rows inactive.
    pub hazard: Option<GlobalCbfInput>,
    /// Slope of the local CBF; `None` makes the pitch/roll rows inactive.
    pub slope: Option<LocalCbfInput>,
    /// Known disturbance added to the continuous affine term (gravity) of every step: a
    /// generalised acceleration on [rpy, p, omega, v] (rad/s, m/s, rad/s^2, m/s^2), e.g. the
    /// controller's estimate of unmodelled joint friction. Zero by default.
    pub disturbance: SVector<f64, 12>,
}

impl MpcInput {
    /// Standing-still defaults for a horizon of `n` steps: zero state and references, zero lever
    /// arms, all feet in stance, flat ground at z = 0, no hazard, no slope.
    pub fn new(n: usize) -> Self {
        Self {
            x0: SVector::zeros(),
            x_ref: vec![SVector::zeros(); n],
            foot_lever: vec![[Vector3::zeros(); 4]; n],
            contact: vec![[true; 4]; n],
            plane: Plane::default(),
            hazard: None,
            slope: None,
            disturbance: SVector::zeros(),
        }
    }

    /// Checks lengths, finiteness and ranges; errors name the field, e.g. `mpc.x_ref[3][5]`.
    pub fn validate(&self, n: usize) -> Result<()> {
        check_vector("mpc.x0", None, self.x0.as_slice())?;
        check_vector("mpc.disturbance", None, self.disturbance.as_slice())?;
        check_len("mpc.x_ref", self.x_ref.len(), n)?;
        for (k, x) in self.x_ref.iter().enumerate() {
            check_vector("mpc.x_ref", Some(k), x.as_slice())?;
        }
        check_len("mpc.foot_lever", self.foot_lever.len(), n)?;
        for (k, levers) in self.foot_lever.iter().enumerate() {
            for (leg, r) in levers.iter().enumerate() {
                for (j, &v) in r.iter().enumerate() {
                    if !v.is_finite() {
                        let field = indexed_field("mpc.foot_lever", &[k, leg, j]);
                        return Err(Error::NonFinite { field, value: v });
                    }
                }
            }
        }
        check_len("mpc.contact", self.contact.len(), n)?;
        self.validate_plane()?;
        if let Some(h) = &self.hazard {
            check_finite("mpc.hazard.direction_xy", h.direction_xy.x)?;
            check_finite("mpc.hazard.direction_xy", h.direction_xy.y)?;
            check_unit("mpc.hazard.direction_xy", h.direction_xy.norm())?;
            check_finite("mpc.hazard.boundary_point_xy", h.boundary_point_xy.x)?;
            check_finite("mpc.hazard.boundary_point_xy", h.boundary_point_xy.y)?;
        }
        if let Some(s) = &self.slope {
            check_angle("mpc.slope.pitch", s.pitch)?;
            check_angle("mpc.slope.roll", s.roll)?;
        }
        Ok(())
    }

    fn validate_plane(&self) -> Result<()> {
        let n = &self.plane.normal;
        for &v in n.iter() {
            check_finite("mpc.plane.normal", v)?;
        }
        check_finite("mpc.plane.d", self.plane.d)?;
        check_unit("mpc.plane.normal", n.norm())?;
        if n.z <= 1e-6 {
            return Err(Error::OutOfRange {
                field: "mpc.plane.normal",
                value: n.z,
                min: 1e-6,
                max: 1.0,
            });
        }
        Ok(())
    }
}

fn check_vector(base: &'static str, k: Option<usize>, values: &[f64]) -> Result<()> {
    for (j, &v) in values.iter().enumerate() {
        if !v.is_finite() {
            let field = match k {
                Some(k) => indexed_field(base, &[k, j]),
                None => indexed_field(base, &[j]),
            };
            return Err(Error::NonFinite { field, value: v });
        }
    }
    Ok(())
}

fn check_unit(field: &'static str, norm: f64) -> Result<()> {
    if (norm - 1.0).abs() <= 1e-6 {
        Ok(())
    } else {
        Err(Error::OutOfRange {
            field,
            value: norm,
            min: 1.0 - 1e-6,
            max: 1.0 + 1e-6,
        })
    }
}

fn check_angle(field: &'static str, v: f64) -> Result<()> {
    let lim = std::f64::consts::FRAC_PI_2;
    check_finite(field, v)?;
    if v.abs() < lim {
        Ok(())
    } else {
        Err(Error::OutOfRange {
            field,
            value: v,
            min: -lim,
            max: lim,
        })
    }
}

/// Name like `mpc.x_ref[3][5]` as the `&'static str` that [`Error`] carries. Each distinct name
/// is interned (leaked once, then reused), so repeated errors do not grow memory; this only runs
/// on the error path.
fn indexed_field(base: &str, idx: &[usize]) -> &'static str {
    static NAMES: OnceLock<Mutex<HashSet<&'static str>>> = OnceLock::new();
    let mut name = String::from(base);
    for i in idx {
        name.push_str(&format!("[{i}]"));
    }
    let set = NAMES.get_or_init(|| Mutex::new(HashSet::new()));
    let mut set = match set.lock() {
        Ok(guard) => guard,
        Err(poisoned) => poisoned.into_inner(),
    };
    if let Some(&interned) = set.get(name.as_str()) {
        return interned;
    }
    let interned: &'static str = Box::leak(name.into_boxed_str());
    set.insert(interned);
    interned
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_in_reference_names_step_and_component() {
        let mut input = MpcInput::new(5);
        input.x_ref[3][5] = f64::NAN;
        let e = input.validate(5).unwrap_err().to_string();
        assert!(e.starts_with("mpc.x_ref[3][5]: value NaN"), "{e}");
    }

    #[test]
    fn wrong_horizon_length_names_the_vector() {
        let mut input = MpcInput::new(5);
        input.contact.pop();
        let e = input.validate(5).unwrap_err().to_string();
        assert_eq!(e, "mpc.contact: got 4 values, expected 5");
    }

    #[test]
    fn non_unit_hazard_direction_is_rejected() {
        let mut input = MpcInput::new(2);
        input.hazard = Some(GlobalCbfInput {
            direction_xy: Vector2::new(1.0, 1.0),
            boundary_point_xy: Vector2::zeros(),
        });
        let e = input.validate(2).unwrap_err().to_string();
        assert!(e.starts_with("mpc.hazard.direction_xy"), "{e}");
    }

    #[test]
    fn infinite_lever_arm_names_step_leg_and_axis() {
        let mut input = MpcInput::new(3);
        input.foot_lever[2][1].z = f64::INFINITY;
        let e = input.validate(3).unwrap_err().to_string();
        assert!(e.starts_with("mpc.foot_lever[2][1][2]"), "{e}");
    }

    #[test]
    fn interned_names_are_reused() {
        let a = indexed_field("mpc.x0", &[4]);
        let b = indexed_field("mpc.x0", &[4]);
        assert!(std::ptr::eq(a, b));
    }
}
