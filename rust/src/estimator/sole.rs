//! Online estimate of how deep a loaded foot sits in the ground: the sole sink s, so that the
//! foot centre is r - s above the ground it stands on (r the foot sphere radius).
//!
//! The sink changes where the contact point is: a sphere sunk by s rolls on a circle of radius
//! r - s about its centre (its centre moves (r - s) Omega x n, not r Omega x n), and the ground
//! under a stance foot is r - s below its centre. Measured on flat ground at 1 m/s: the
//! project's MuJoCo Go1 sinks ~0.6 mm (rolling radius 19.4 mm for r = 20 mm), menagerie-derived
//! soft feet ~20 mm (the truth: 20-22 mm below r in stance; r = 23 mm); taking r for both gives
//! a horizontal odometry error of +5 % and a map 2 cm too low on the soft feet.
//!
//! What each stance shows: from the end of the controller's swing (the foot meets the ground
//! about then, unloaded) to the opening of the leg's vertical window (`stance`: the load reaches
//! the release force) the foot is free in the filter and the trunk is carried by the IMU and the
//! other legs, so the drop of the kinematic foot (filtered trunk + R p) over that interval is the
//! sink under load. The estimate is the running mean of these drops over the last ~`WINDOW`
//! stances of all legs, clamped to [0, r]. The reference is the swing's end, not the first
//! contact tick: a soft contact builds its force over its first centimetre of penetration
//! (measured, soft feet at 1 m/s: the foot centre is 2 mm below r at the swing's end, 9 mm
//! below at the contact decision, 24 mm below when the window opens), so a drop from the
//! contact decision missed a third of the sink (rolling radius 14 mm instead of ~3 mm, +2.4 %
//! horizontal odometry error). On the project's stiff foot both references agree (0.2 mm). A
//! foot still in the air when its swing ends (a late touchdown: the menagerie-style test model
//! ends its swings ~2 cm up) drops by more than r and is clamped to r, so such a foot reads a
//! deeper sink than it has (~20 mm against 16-19 mm, -2 % horizontal odometry there); dropping
//! those samples instead keeps the early touchdowns only, which read 7.5 mm (+2.3 %).
//! Without a swing schedule (a replay without it) the first contact tick is the reference.

/// Stances (all legs) the running mean spans.
pub const WINDOW: f64 = 40.0;

/// Per-leg stance tracking and the sink estimate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SoleSink {
    sink: f64,
    in_stance: [bool; 4],
    /// Whether each leg was swung by the controller at the previous tick.
    swung: [bool; 4],
    /// Kinematic foot height where the controller's swing ended, m (the touchdown reference).
    swing_end_z: [Option<f64>; 4],
    /// Reference foot height of the stance in progress, m (None once sampled).
    start_z: [Option<f64>; 4],
    samples: u64,
}

impl SoleSink {
    /// The sink estimate, m: the running mean drop, in [0, radius].
    pub fn sink(&self) -> f64 {
        self.sink
    }

    /// Stances measured since construction.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Forget the stances in progress (the estimate belongs to the feet and is kept).
    pub fn reset(&mut self) {
        self.in_stance = [false; 4];
        self.swung = [false; 4];
        self.swing_end_z = [None; 4];
        self.start_z = [None; 4];
    }

    /// One tick after the Kalman update: `stance` says which legs are in stance (contact and not
    /// swung), `vertical` which of them have their vertical window open, `swung` which legs the
    /// controller swings, `foot_z` the kinematic foot heights (m); `radius` bounds the estimate.
    pub fn update(
        &mut self,
        stance: &[bool; 4],
        vertical: &[bool; 4],
        swung: &[bool; 4],
        foot_z: &[f64; 4],
        radius: f64,
    ) {
        for leg in 0..4 {
            if swung[leg] {
                self.swing_end_z[leg] = None;
            } else if self.swung[leg] {
                self.swing_end_z[leg] = Some(foot_z[leg]);
            }
            self.swung[leg] = swung[leg];
            if !stance[leg] {
                self.in_stance[leg] = false;
                self.start_z[leg] = None;
                continue;
            }
            if !self.in_stance[leg] {
                self.in_stance[leg] = true;
                // The reference is the height where the swing ended (the foot meets the ground
                // about then, unloaded); without a schedule, the first contact tick. A window
                // open at the first tick without a swing-end height (the load came at once)
                // shows no sink.
                self.start_z[leg] = match (self.swing_end_z[leg].take(), vertical[leg]) {
                    (Some(z), _) => Some(z),
                    (None, false) => Some(foot_z[leg]),
                    (None, true) => None,
                };
            }
            if let (Some(z0), true) = (self.start_z[leg], vertical[leg]) {
                let drop = (z0 - foot_z[leg]).clamp(0.0, radius);
                self.sink += (drop - self.sink) / WINDOW.min(self.samples as f64 + 1.0);
                self.samples += 1;
                self.start_z[leg] = None;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NONE: [bool; 4] = [false; 4];
    const ALL: [bool; 4] = [true; 4];

    /// One stance: swing ends at `z_end`, contact at `z_contact`, window opens at `z_open`.
    fn stance(s: &mut SoleSink, z_end: f64, z_contact: f64, z_open: f64) {
        s.update(&NONE, &NONE, &ALL, &[0.1; 4], 0.02);
        s.update(&NONE, &NONE, &NONE, &[z_end; 4], 0.02);
        s.update(&ALL, &NONE, &NONE, &[z_contact; 4], 0.02);
        s.update(&ALL, &ALL, &NONE, &[z_open; 4], 0.02);
        s.update(&ALL, &ALL, &NONE, &[z_open - 0.01; 4], 0.02);
    }

    #[test]
    fn the_drop_from_the_swing_end_to_the_vertical_window_is_the_sink() {
        let mut s = SoleSink::default();
        for _ in 0..50 {
            stance(&mut s, 0.021, 0.014, -0.001);
        }
        assert!((s.sink() - 0.02).abs() < 1e-9, "{}", s.sink());
        assert_eq!(s.samples(), 200);
    }

    #[test]
    fn without_a_schedule_the_first_contact_tick_is_the_reference() {
        let mut s = SoleSink::default();
        for _ in 0..50 {
            s.update(&NONE, &NONE, &NONE, &[0.1; 4], 0.02);
            s.update(&ALL, &NONE, &NONE, &[0.02; 4], 0.02);
            s.update(&ALL, &NONE, &NONE, &[0.012; 4], 0.02);
            s.update(&ALL, &ALL, &NONE, &[0.008; 4], 0.02);
            s.update(&ALL, &ALL, &NONE, &[0.0; 4], 0.02);
        }
        assert!((s.sink() - 0.012).abs() < 1e-9, "{}", s.sink());
    }

    #[test]
    fn the_sink_is_clamped_to_the_radius_and_a_rise_counts_as_none() {
        let mut s = SoleSink::default();
        stance(&mut s, 0.05, 0.04, -0.01);
        assert!((s.sink() - 0.02).abs() < 1e-12, "clamped: {}", s.sink());
        stance(&mut s, 0.0, 0.0, 0.01);
        assert!(
            (s.sink() - 0.01).abs() < 1e-12,
            "mean of 0.02 and 0: {}",
            s.sink()
        );
    }

    #[test]
    fn a_reset_forgets_the_stance_in_progress_and_keeps_the_estimate() {
        let mut s = SoleSink::default();
        stance(&mut s, 0.02, 0.02, 0.01);
        s.update(&NONE, &NONE, &ALL, &[0.1; 4], 0.02);
        s.update(&NONE, &NONE, &NONE, &[0.3; 4], 0.02);
        s.reset();
        s.update(&ALL, &NONE, &NONE, &[0.02; 4], 0.02);
        s.update(&ALL, &ALL, &NONE, &[0.02; 4], 0.02);
        assert!((s.sink() - 0.005).abs() < 1e-12, "{}", s.sink());
    }
}
