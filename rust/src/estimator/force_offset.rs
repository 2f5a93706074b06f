//! Online foot-force offsets: what each foot sensor reads with no load, learnt in the air.
//!
//! A Go1's foot sensors read offsets of tens of units that differ per leg and drift with
//! temperature; the contact model's force sigmoid (F_mid = 5 N) would read a 30 N offset as a
//! permanent contact. A foot that the controller has been swinging for `SETTLE_S` and that is
//! more than `AIR_DISTANCE_M` above the last plane by the leg kinematics carries no load, so its
//! reading is its offset: the mean of the first air ticks, then a first-order filter with time
//! constant `TAU_S` follows it (drift is far slower than a gait cycle, noise averages over the
//! ~100 air ticks of a swing). The
//! estimator subtracts the offsets from the readings before contact estimation, the stance
//! weights and the compression offsets. The kinematic test keeps a foot that hits an obstacle
//! mid-swing out of the estimate. With ideal sensors the offsets stay at the noise level.
//!
//! Gains and the stand. A reading is r = o + g F / s (F the normal force in N, s the contact
//! model's `force_scale`, g a relative gain, 1 nominal); the corrected reading handed to contact
//! estimation is (r - o) / g, in the nominal sensor units. The air gives o only; the stand, with
//! the robot's known weight on four still feet ([`super::force_calibration`]), gives a second
//! point (F_i, r_i) per leg: g = s (r - o) / F for a leg whose offset the air has measured (at
//! least `MIN_AIR_TICKS` since the stand last set it), else o = r - g F / s with the gain kept
//! (at start-up, before the first swing). A long stand recalibrates every window, so the last
//! gain is the one of the most settled load distribution. Gains are clamped to [`GAIN_MIN`, `GAIN_MAX`]: a
//! reading outside that is a broken sensor, not a gain. A leg whose static load is below
//! `MIN_GAIN_LOAD_N` keeps its gain (the load's model error would dominate).

/// Swing time before a foot's reading is taken as its offset, s (the unloading transient of
/// lift-off is over within ~20 ms in MuJoCo).
pub const SETTLE_S: f64 = 0.04;
/// Height of the sole above the last plane from which the foot is surely in the air, m.
pub const AIR_DISTANCE_M: f64 = 0.02;
/// Time constant of the offset filter, s.
pub const TAU_S: f64 = 0.3;

/// Air ticks since the stand last set a leg's offset from which it counts as measured, 50 ms.
pub const MIN_AIR_TICKS: u32 = 25;
/// Accepted range of a calibrated gain.
pub const GAIN_MIN: f64 = 0.5;
pub const GAIN_MAX: f64 = 2.0;
/// Smallest static load that calibrates a gain, N: the load's model error (CoM of the home pose,
/// minimum-norm split, ~1 N) would be a large part of a smaller one.
pub const MIN_GAIN_LOAD_N: f64 = 15.0;

/// Per-leg offsets, gains and swing times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceOffsets {
    offset: [f64; 4],
    gain: [f64; 4],
    swing_age: [f64; 4],
    updates: u64,
    /// Air updates per leg since the stand last set the offset.
    air_ticks: [u32; 4],
    /// Air updates per leg since construction.
    air_total: [u32; 4],
    calibrations: u64,
    stand: StandCalibrator,
}

impl Default for ForceOffsets {
    /// Zero offsets, unit gains, the project's Go1 model's mass and home-pose CoM.
    fn default() -> Self {
        let robot = crate::robot::home_composite();
        Self::new(robot.mass, robot.com)
    }
}

impl ForceOffsets {
    /// Zero offsets and unit gains for a robot of `mass` (kg) with its CoM at `com_body` (body
    /// frame, m), the weight the stand calibration expects.
    pub fn new(mass: f64, com_body: nalgebra::Vector3<f64>) -> Self {
        Self {
            offset: [0.0; 4],
            gain: [1.0; 4],
            swing_age: [0.0; 4],
            updates: 0,
            air_ticks: [0; 4],
            air_total: [0; 4],
            calibrations: 0,
            stand: StandCalibrator::new(mass, com_body),
        }
    }

    /// Offsets of the sensor readings, sensor units.
    pub fn offsets(&self) -> &[f64; 4] {
        &self.offset
    }

    /// Relative gains of the sensors (1: nominal).
    pub fn gains(&self) -> &[f64; 4] {
        &self.gain
    }

    /// Stand calibrations since construction.
    pub fn calibrations(&self) -> u64 {
        self.calibrations
    }

    /// Air ticks used to update the offsets since construction.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Forget the swing times (a reset stands the robot on its feet); the offsets are kept, they
    /// belong to the sensors.
    pub fn reset(&mut self) {
        self.swing_age = [0.0; 4];
        self.stand.restart();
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
                // Growing memory first (the mean of the first air ticks, so the first swing
                // already gives the offset), then the first-order filter.
                self.air_total[leg] = self.air_total[leg].saturating_add(1);
                let g = gain.max(1.0 / f64::from(self.air_total[leg]));
                self.offset[leg] += g * (reading[leg] - self.offset[leg]);
                self.updates += 1;
                self.air_ticks[leg] = self.air_ticks[leg].saturating_add(1);
            }
        }
    }

    /// Feeds the stand detector; when a still window completes, calibrates (module doc) with
    /// `force_scale` (N per sensor unit) and returns true.
    pub fn update_stand(&mut self, sample: &StandSample, force_scale: f64) -> bool {
        match self.stand.update(sample) {
            Some(window) => {
                self.calibrate(&window, force_scale);
                true
            }
            None => false,
        }
    }

    /// One calibration from a still window's mean readings and loads (module doc).
    pub fn calibrate(&mut self, window: &StandWindow, force_scale: f64) {
        for leg in 0..4 {
            let (r, load) = (window.reading[leg], window.load[leg]);
            if self.air_ticks[leg] >= MIN_AIR_TICKS {
                if load < MIN_GAIN_LOAD_N {
                    continue;
                }
                let g = force_scale * (r - self.offset[leg]) / load;
                if g.is_finite() {
                    self.gain[leg] = g.clamp(GAIN_MIN, GAIN_MAX);
                }
            } else {
                // The stand now defines the offset; the air must measure it again before it
                // can anchor a gain.
                self.offset[leg] = r - self.gain[leg] * load / force_scale;
                self.air_ticks[leg] = 0;
            }
        }
        self.calibrations += 1;
    }

    /// `reading` with the offsets removed and the gains divided out (nominal sensor units).
    pub fn corrected(&self, reading: &[f64; 4]) -> [f64; 4] {
        std::array::from_fn(|leg| (reading[leg] - self.offset[leg]) / self.gain[leg])
    }
}

use super::force_calibration::{StandCalibrator, StandSample, StandWindow};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stand_gives_offsets_before_any_swing_and_gains_once_the_air_gave_offsets() {
        let load = [35.0, 33.0, 28.0, 26.0];
        let (o, g) = ([30.0, -12.0, 5.0, 55.0], [1.1, 0.9, 1.0, 1.2]);
        let reading: [f64; 4] = std::array::from_fn(|i| o[i] + g[i] * load[i]);
        let window = StandWindow { reading, load };
        let mut f = ForceOffsets::default();
        f.calibrate(&window, 1.0);
        assert_eq!(f.calibrations(), 1);
        assert_eq!(f.gains(), &[1.0; 4], "no air offsets yet: gains kept");
        let c = f.corrected(&reading);
        assert!((0..4).all(|i| (c[i] - load[i]).abs() < 1e-9), "{c:?}");
        // A swing gives the true offsets; the next stand the gains.
        for _ in 0..2000 {
            f.update(&o, &[0.05; 4], &[true; 4], 0.002);
        }
        f.calibrate(&window, 1.0);
        for (got, want) in f.gains().iter().zip(&g) {
            assert!((got - want).abs() < 2e-2, "{:?}", f.gains());
        }
        let c = f.corrected(&std::array::from_fn(|i| o[i] + g[i] * 50.0));
        assert!(c.iter().all(|v| (v - 50.0).abs() < 1.0), "{c:?}");
    }

    #[test]
    fn a_broken_sensor_reading_gives_a_clamped_gain() {
        let mut f = ForceOffsets::default();
        for _ in 0..200 {
            f.update(&[0.0; 4], &[0.05; 4], &[true; 4], 0.002);
        }
        f.calibrate(
            &StandWindow {
                reading: [500.0, 0.0, 30.0, 30.0],
                load: [30.0; 4],
            },
            1.0,
        );
        assert_eq!(f.gains()[0], GAIN_MAX);
        assert_eq!(f.gains()[1], GAIN_MIN);
    }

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
