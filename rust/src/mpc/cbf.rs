//! Control-barrier-function rows (paper Sec. IV), each written as `coeffs . x_k - s <= b` with
//! its own non-negative slack s. Inactive rows keep their structural entries with zero
//! coefficients and the harmless bound 0 <= 1.

use nalgebra::Vector2;

use super::config::CbfConfig;
use super::input::{GlobalCbfInput, LocalCbfInput};

/// Bound of an inactive row: 0 - s <= 1 holds for every s >= 0.
pub const INACTIVE_B: f64 = 1.0;

/// One CBF row: coefficients on the state components it touches and its bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row<const K: usize> {
    pub coeffs: [f64; K],
    pub b: f64,
}

impl<const K: usize> Row<K> {
    const INACTIVE: Self = Row {
        coeffs: [0.0; K],
        b: INACTIVE_B,
    };
}

/// Global row on (vx, vy, px, py) of x_k, with positions relative to `origin_xy`. From
/// -d.Pdot >= -alpha (d.S' - d.P - gamma): d.v + alpha d.p <= alpha (d.(S' - origin) - gamma).
pub fn global_row(
    hazard: Option<&GlobalCbfInput>,
    origin_xy: &Vector2<f64>,
    cfg: &CbfConfig,
) -> Row<4> {
    match hazard {
        Some(h) if cfg.global_enabled => {
            let d = h.direction_xy;
            let a = cfg.alpha_global;
            Row {
                coeffs: [d.x, d.y, a * d.x, a * d.y],
                b: a * (d.dot(&(h.boundary_point_xy - origin_xy)) - cfg.gamma),
            }
        }
        _ => Row::INACTIVE,
    }
}

/// Which attitude axes the stance legs `contact` (leg order FR, FL, RR, RL) can hold: roll needs
/// a stance foot on each side, pitch one at each end. A pace's one-sided support (or a bound's
/// front or hind pair) stands on a line along that axis: ground forces, which only push, turn the
/// body about it one way only, so a two-sided attitude barrier on it is infeasible whenever the
/// gait's own sway crosses the band, and relaxing it every solve (as happened, ~50 solves/s)
/// distorts the MPC until the pace falls. The local rows of a step are therefore active only on
/// the axes its support holds. Returns (pitch, roll).
pub fn supported_axes(contact: &[bool; 4]) -> (bool, bool) {
    let right = contact[0] || contact[2];
    let left = contact[1] || contact[3];
    let front = contact[0] || contact[1];
    let hind = contact[2] || contact[3];
    (front && hind, left && right)
}

/// `rows` (as from [`local_rows`]) with the rows of the axes `contact` does not hold made
/// inactive (see [`supported_axes`]).
pub fn local_rows_for_support(rows: [Row<3>; 4], contact: &[bool; 4]) -> [Row<3>; 4] {
    let (pitch, roll) = supported_axes(contact);
    let mut out = rows;
    for (r, row) in out.iter_mut().enumerate() {
        let held = if r < 2 { pitch } else { roll };
        if !held {
            *row = Row::INACTIVE;
        }
    }
    out
}

/// The four local rows on (wx, wy, angle) of x_k at heading `yaw`, in the order pitch lower,
/// pitch upper, roll lower, roll upper. Euler rates (yaw-only model): roll_dot = c wx + s wy,
/// pitch_dot = -s wx + c wy.
///   pitch_dot >= -alpha (pitch - pitch_min)  <=>  -pitch_dot - alpha pitch <= -alpha pitch_min
///  -pitch_dot >=  alpha (pitch - pitch_max)  <=>   pitch_dot + alpha pitch <=  alpha pitch_max
/// and the same for roll.
pub fn local_rows(slope: Option<&LocalCbfInput>, yaw: f64, cfg: &CbfConfig) -> [Row<3>; 4] {
    let Some(slope) = slope.filter(|_| cfg.local_enabled) else {
        return [Row::INACTIVE; 4];
    };
    let a = cfg.alpha_local;
    let (s, c) = yaw.sin_cos();
    let pitch_rate = [-s, c];
    let roll_rate = [c, s];
    let bound = |rate: [f64; 2], centre: f64, delta: f64, upper: bool| {
        let sign = if upper { 1.0 } else { -1.0 };
        let limit = if upper {
            centre + delta
        } else {
            centre - delta
        };
        Row {
            coeffs: [sign * rate[0], sign * rate[1], sign * a],
            b: sign * a * limit,
        }
    };
    [
        bound(pitch_rate, slope.pitch, cfg.delta_pitch, false),
        bound(pitch_rate, slope.pitch, cfg.delta_pitch, true),
        bound(roll_rate, slope.roll, cfg.delta_roll, false),
        bound(roll_rate, slope.roll, cfg.delta_roll, true),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn global_row_is_tight_exactly_at_the_margin_with_zero_speed() {
        let cfg = CbfConfig::default();
        let h = GlobalCbfInput {
            direction_xy: Vector2::new(0.6, 0.8),
            boundary_point_xy: Vector2::new(2.0, 1.0),
        };
        let origin = Vector2::new(0.5, -0.3);
        let row = global_row(Some(&h), &origin, &cfg);
        // A point at distance gamma before the boundary along d, standing still.
        let p = h.boundary_point_xy - h.direction_xy * cfg.gamma - origin;
        let lhs = row.coeffs[2] * p.x + row.coeffs[3] * p.y;
        assert!((lhs - row.b).abs() < 1e-12);
    }

    #[test]
    fn disabled_or_absent_rows_are_inactive() {
        let cfg = CbfConfig {
            local_enabled: false,
            ..CbfConfig::default()
        };
        let slope = LocalCbfInput {
            pitch: 0.2,
            roll: 0.0,
        };
        assert!(local_rows(Some(&slope), 0.3, &cfg)
            .iter()
            .all(|r| r.coeffs == [0.0; 3] && r.b == INACTIVE_B));
        assert_eq!(global_row(None, &Vector2::zeros(), &cfg).b, INACTIVE_B);
    }

    #[test]
    fn line_supports_release_the_axis_they_cannot_hold() {
        // FR, FL, RR, RL
        assert_eq!(supported_axes(&[true, false, false, true]), (true, true)); // trot
        assert_eq!(supported_axes(&[true, false, true, false]), (true, false)); // pace, right
        assert_eq!(supported_axes(&[true, true, false, false]), (false, true)); // bound, front
        assert_eq!(supported_axes(&[false; 4]), (false, false));
        let cfg = CbfConfig::default();
        let slope = LocalCbfInput {
            pitch: 0.1,
            roll: 0.05,
        };
        let rows = local_rows(Some(&slope), 0.2, &cfg);
        let pace = local_rows_for_support(rows, &[false, true, false, true]);
        assert_eq!(pace[..2], rows[..2]);
        assert!(pace[2..]
            .iter()
            .all(|r| r.b == INACTIVE_B && r.coeffs == [0.0; 3]));
        assert_eq!(local_rows_for_support(rows, &[true; 4]), rows);
    }

    #[test]
    fn local_rows_at_zero_yaw_bound_pitch_between_slope_and_delta() {
        let cfg = CbfConfig::default();
        let slope = LocalCbfInput {
            pitch: 0.3,
            roll: -0.1,
        };
        let rows = local_rows(Some(&slope), 0.0, &cfg);
        // At rest (zero rates) the rows reduce to pitch_min <= pitch <= pitch_max.
        let pmin = 0.3 - cfg.delta_pitch;
        let pmax = 0.3 + cfg.delta_pitch;
        assert!((rows[0].coeffs[2] * pmin - rows[0].b).abs() < 1e-12);
        assert!((rows[1].coeffs[2] * pmax - rows[1].b).abs() < 1e-12);
        // Upper pitch row: +pitch_dot = +wy at zero yaw.
        assert_eq!(rows[1].coeffs[..2], [0.0, 1.0]);
    }
}
