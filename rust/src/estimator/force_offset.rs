//! Online foot-force offsets: what each foot sensor reads with no load, learnt in the air.
//!
//! A Go1's foot sensors read offsets of tens of units that differ per leg and drift with
//! temperature; the contact model's force sigmoid (F_mid = 5 N) would read a 30 N offset as a
//! permanent contact. A foot that the controller has been swinging for `SETTLE_S` and that is
//! more than `AIR_DISTANCE_M` above the last plane by the leg kinematics carries no load, so its
//! reading is its offset; a first-order filter with time constant `TAU_S` follows it (drift is
//! far slower than a gait cycle, noise averages over the ~100 air ticks of a swing). The
//! estimator subtracts the offsets from the readings before contact estimation, the stance
//! weights and the compression offsets. The kinematic test keeps a foot that hits an obstacle
//! mid-swing out of the estimate. With ideal sensors the offsets stay at the noise level.

/// Swing time before a foot's reading is taken as its offset, s (the unloading transient of
/// lift-off is over within ~20 ms in MuJoCo).
pub const SETTLE_S: f64 = 0.04;
/// Height of the sole above the last plane from which the foot is surely in the air, m.
pub const AIR_DISTANCE_M: f64 = 0.02;
/// Time constant of the offset filter, s.
pub const TAU_S: f64 = 0.3;

/// Per-leg offsets and swing times.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForceOffsets {
    offset: [f64; 4],
    swing_age: [f64; 4],
    updates: u64,
}

impl ForceOffsets {
    /// Offsets of the sensor readings, sensor units.
    pub fn offsets(&self) -> &[f64; 4] {
        &self.offset
    }

    /// Air ticks used to update the offsets since construction.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Forget the swing times (a reset stands the robot on its feet); the offsets are kept, they
    /// belong to the sensors.
    pub fn reset(&mut self) {
        self.swing_age = [0.0; 4];
    }

    /// Advances by `dt` (s): legs swung by the controller (`scheduled_swing`) whose soles are
    /// `distance` (m) above the last plane update their offsets with `reading` (sensor units).
    pub fn update(
        &mut self,
        reading: &[f64; 4],
        distance: &[f64; 4],
        scheduled_swing: &[bool; 4],
        dt: f64,
    ) {
        let gain = (dt / TAU_S).min(1.0);
        for leg in 0..4 {
            if !scheduled_swing[leg] {
                self.swing_age[leg] = 0.0;
                continue;
            }
            self.swing_age[leg] += dt;
            if self.swing_age[leg] >= SETTLE_S && distance[leg] > AIR_DISTANCE_M {
                self.offset[leg] += gain * (reading[leg] - self.offset[leg]);
                self.updates += 1;
            }
        }
    }

    /// `reading` with the offsets removed.
    pub fn corrected(&self, reading: &[f64; 4]) -> [f64; 4] {
        std::array::from_fn(|leg| reading[leg] - self.offset[leg])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_foot_in_the_air_learns_its_offset_and_the_reading_is_corrected() {
        let mut f = ForceOffsets::default();
        let reading = [30.0, -12.0, 0.0, 55.0];
        let swing = [true, true, false, true];
        for _ in 0..3000 {
            f.update(&reading, &[0.05; 4], &swing, 0.002);
        }
        let c = f.corrected(&[30.0, -12.0, 40.0, 95.0]);
        assert!(c[0].abs() < 1e-3 && c[1].abs() < 1e-3, "{c:?}");
        assert_eq!(c[2], 40.0, "a stance leg's offset is not touched");
        assert!((c[3] - 40.0).abs() < 1e-3, "{c:?}");
    }

    #[test]
    fn a_swinging_foot_near_the_ground_or_early_in_its_swing_does_not_update() {
        let mut f = ForceOffsets::default();
        for _ in 0..1000 {
            f.update(&[80.0; 4], &[0.01; 4], &[true; 4], 0.002);
        }
        assert_eq!(
            f.offsets(),
            &[0.0; 4],
            "a foot 1 cm up may touch: not an offset"
        );
        let mut f = ForceOffsets::default();
        for _ in 0..19 {
            f.update(&[80.0; 4], &[0.05; 4], &[true; 4], 0.002);
        }
        assert_eq!(
            f.updates(),
            0,
            "the first 40 ms of a swing are the unloading"
        );
    }
}
