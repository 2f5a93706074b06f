//! How far the mapped ground near each foot lies below the support plane, as extra noise of that
//! foot's height row.
//!
//! The foot-height row (see `measurement`) pulls a stance foot to the support plane: a plane
//! fitted over the whole body footprint. Where the ground under the feet is not one plane (a
//! step the feet straddle, a ramp's foot or crest, stairs) the plane is off by centimetres at
//! some feet, and at the default noise the row moves a foot the whole way in ~16 ms; the leg
//! kinematics carry the trunk with it. Measured on the 0.1 m step (docs/step_capability.md, "The
//! plane's misfit near each foot"): a diagonal pair 3-5 cm below the plane lifted the trunk
//! estimate 8 cm in 60 ms, the MPC answered the phantom height, and the robot fell.
//!
//! The mapped cells near a foot say how wrong the plane is there: the misfit m_i^2 is the mean
//! squared depth of the known cells in the 3 x 3 cells around the foot below the plane (cells
//! above it count as on it). Only ground below the plane counts because the failure is a foot on
//! lower ground pulled up to the plane (the trunk estimate lifted with it; on stairs the same
//! pull runs the climb's estimate ~2 cm high per step, docs/foot_sink.md); counting ground above
//! the plane as well weakened the rows of feet on the upper treads too, and 4-step climbs then
//! stopped short in 3 of 10 seeds (docs/stairs.md, "Seeds nobody tuned on").
//!
//! The misfit is the error of the row's target, and the same error every tick of a stance (the
//! map is written by the same feet), so it counts once per stance and not once per tick: the
//! row's variance grows by m_i^2 tau / dt, tau = `KfNoise::plane_misfit_time_s` (the trot's
//! stance, 0.17 s). The growth is capped at q_v tau^2 / dt (q_v the stance foot's vertical
//! process noise): a foot with the largest misfit still reaches its target within about tau.
//! Without the cap a foot whose row is weak yields to nothing and the trunk height follows the
//! accelerometer (measured: the estimate sank 8 cm in 2.5 s walking along the step, fall).
//!
//! The misfit counts only while the ground under the body is not one plane: while some foot's
//! RMS misfit exceeds `KfNoise::plane_misfit_gate_m` (2 cm). The paper's slopes misfit the plane
//! by less at their kinks, and there the rows' pull is what holds the height chain (counted at
//! every misfit, the terrain experiment's platform plane error went from 0.70 to 2.49 cm); a
//! step the feet straddle misfits it by 3-5 cm. On flat ground and a uniform slope the mapped
//! cells lie on the plane and nothing changes. Unknown cells carry no misfit. Allocation-free:
//! 4 x 9 cells per tick.

use nalgebra::Vector3;

use super::noise::KfNoise;
use crate::plane::Plane;
use crate::terrain::TerrainMap;

/// Cells on each side of the foot's cell that enter its misfit (1: the 3 x 3 cells around it).
pub const MISFIT_RING_CELLS: i64 = 1;

/// Extra variance of each foot's height target, m^2: m_i^2 tau / dt, capped at q_v tau^2 / dt,
/// and zero while no foot's misfit exceeds the gate (module doc). `feet` are foot centres
/// (world, m); `plane` is the plane the rows use.
pub fn foot_height_variance(
    map: &TerrainMap,
    plane: &Plane,
    feet: &[Vector3<f64>; 4],
    noise: &KfNoise,
    dt: f64,
) -> [f64; 4] {
    let tau = noise.plane_misfit_time_s;
    if tau <= 0.0 || dt <= 0.0 {
        return [0.0; 4];
    }
    let mut mean_sq = [0.0; 4];
    for (v, f) in mean_sq.iter_mut().zip(feet) {
        let Some(rect) = map
            .index_of(f.x, f.y)
            .and_then(|c| map.index_square(c, MISFIT_RING_CELLS))
        else {
            continue;
        };
        let (mut n, mut sum_sq) = (0usize, 0.0);
        for idx in rect.iter() {
            if let Some(cell) = map.get(idx).filter(|c| c.known) {
                let (x, y) = map.centre_of(idx);
                let depth = (plane.height_at(x, y) - cell.height).max(0.0);
                sum_sq += depth * depth;
                n += 1;
            }
        }
        if n > 0 {
            *v = sum_sq / n as f64;
        }
    }
    let gate = noise.plane_misfit_gate_m;
    if mean_sq.iter().all(|&m| m < gate * gate) {
        return [0.0; 4];
    }
    let cap = noise.q_foot_stance * noise.vertical_stance_foot_factor * tau * tau / dt;
    mean_sq.map(|m| (m * tau / dt).min(cap))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::MapConfig;

    const DT: f64 = 0.002;

    /// A map known on x in [-1, 1], y in [-1, 1] with ground height `z(x)`.
    fn map_with(z: impl Fn(f64) -> f64) -> TerrainMap {
        let mut m = TerrainMap::new(&MapConfig::default()).unwrap();
        let rect = m.index_rect(-1.0, -1.0, 1.0, 1.0).unwrap();
        for i in rect.iter() {
            let (x, _) = m.centre_of(i);
            m.set(i, z(x), 10.0);
        }
        m
    }

    fn feet() -> [Vector3<f64>; 4] {
        [(0.19, -0.13), (0.19, 0.13), (-0.19, -0.13), (-0.19, 0.13)]
            .map(|(x, y)| Vector3::new(x, y, 0.02))
    }

    #[test]
    fn ground_on_the_plane_adds_nothing() {
        let noise = KfNoise::default();
        let flat = map_with(|_| 0.0);
        let v = foot_height_variance(&flat, &Plane::flat(0.0), &feet(), &noise, DT);
        assert_eq!(v, [0.0; 4]);
        let slope = map_with(|x| 0.2 * x);
        let n = Vector3::new(-0.2, 0.0, 1.0);
        let plane = Plane::through_point(&Vector3::zeros(), &n).unwrap();
        let v = foot_height_variance(&slope, &plane, &feet(), &noise, DT);
        assert!(v.iter().all(|&v| v < 1e-20), "{v:?}");
    }

    #[test]
    fn a_misfit_below_the_gate_changes_nothing_as_at_the_kinks_of_the_papers_slopes() {
        let noise = KfNoise::default();
        let m = map_with(|x| if x > 0.0 { -0.015 } else { 0.0 });
        let v = foot_height_variance(&m, &Plane::flat(0.0), &feet(), &noise, DT);
        assert_eq!(v, [0.0; 4]);
    }

    #[test]
    fn ground_above_the_plane_counts_as_on_it() {
        // Front feet on an upper tread 10 cm above the plane: their rows keep pulling.
        let noise = KfNoise::default();
        let m = map_with(|x| if x > 0.0 { 0.1 } else { 0.0 });
        let v = foot_height_variance(&m, &Plane::flat(0.0), &feet(), &noise, DT);
        assert_eq!(v, [0.0; 4]);
    }

    #[test]
    fn past_the_gate_each_foot_gets_its_own_misfit_counted_once_per_stance() {
        let noise = KfNoise::default();
        // Front feet (x = 0.19) on ground 5 cm below the plane, hind feet (x = -0.19) on
        // ground 1 cm below it.
        let m = map_with(|x| {
            if x > 0.0 {
                -0.05
            } else if x < -0.1 {
                -0.01
            } else {
                0.0
            }
        });
        let v = foot_height_variance(&m, &Plane::flat(0.0), &feet(), &noise, DT);
        let per_stance = noise.plane_misfit_time_s / DT;
        for leg in [2, 3] {
            assert!((v[leg] - 1e-4 * per_stance).abs() < 1e-12, "{v:?}");
        }
        assert!(v[0] > v[2] && v[0] == v[1], "{v:?}");
    }

    #[test]
    fn the_inflation_is_capped_so_the_foot_still_reaches_its_target_within_a_stance() {
        let noise = KfNoise::default();
        let m = map_with(|x| if x > 0.0 { -0.1 } else { 0.0 });
        let v = foot_height_variance(&m, &Plane::flat(0.0), &feet(), &noise, DT);
        let tau = noise.plane_misfit_time_s;
        let cap = noise.q_foot_stance * noise.vertical_stance_foot_factor * tau * tau / DT;
        assert_eq!(v[0], cap);
        assert!(v[0] < 1e-2 * tau / DT);
        // A held foot (vertical process noise q_v) under a row of that variance: from the
        // steady state, a 5 cm error decays by about e^-1 over tau.
        let q = noise.q_foot_stance * noise.vertical_stance_foot_factor * DT;
        let (mut p, mut err) = (q, 0.05);
        let ticks = (tau / DT).round() as usize;
        for tick in 0..20 * ticks {
            if tick == 19 * ticks {
                err = 0.05;
            }
            p += q;
            let k = p / (p + cap);
            err *= 1.0 - k;
            p *= 1.0 - k;
        }
        assert!((0.2..0.5).contains(&(err / 0.05)), "{}", err / 0.05);
    }

    #[test]
    fn unknown_cells_and_a_zero_time_carry_no_misfit() {
        let mut noise = KfNoise::default();
        let empty = TerrainMap::new(&MapConfig::default()).unwrap();
        let v = foot_height_variance(&empty, &Plane::flat(0.5), &feet(), &noise, DT);
        assert_eq!(v, [0.0; 4]);
        noise.plane_misfit_time_s = 0.0;
        let m = map_with(|_| -0.1);
        let v = foot_height_variance(&m, &Plane::flat(0.0), &feet(), &noise, DT);
        assert_eq!(v, [0.0; 4]);
    }
}
