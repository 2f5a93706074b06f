//! Online estimate of how deep a loaded foot sits in the ground: the sole sink s, so that the
//! foot centre is r - s above the ground it stands on (r the foot sphere radius).
//!
//! The sink changes where the contact point is: a sphere sunk by s rolls on a circle of radius
//! r - s about its centre (its centre moves (r - s) Omega x n, not r Omega x n), and the ground
//! under a stance foot is r - s below its centre. Measured on flat ground at 1 m/s: the
//! project's MuJoCo Go1 sinks ~0.6 mm (rolling radius 19.4 mm for r = 20 mm), menagerie-derived
//! soft feet ~17 mm (rolling radius ~6 mm for r = 23 mm); taking r for both gives a horizontal
//! odometry error of +5 % and a map 2 cm too low on the soft feet.
//!
//! What each stance shows: from the first contact tick to the opening of the leg's vertical
//! window (`stance`: the load reaches the release force) the foot is free in the filter and the
//! trunk is carried by the IMU and the other legs, so the drop of the kinematic foot (filtered
//! trunk + R p) over that interval is the sink under load. The estimate is the running
//! mean of these drops over the last ~`WINDOW` stances of all legs, clamped to [0, r], less a
//! resolution of 5 mm (`RESOLUTION_M`).

/// Stances (all legs) the running mean spans.
pub const WINDOW: f64 = 40.0;
/// Part of the mean drop not taken as sink, m. Below it the drop is within what the kinematics
/// resolve (r_foot_position ~1 cm) and on the project's model mostly the impact dip that relaxes
/// before the window opens: taking the 2 mm drop it measures at 1 m/s as sink (its rolling
/// radius says 0.6 mm) gave a 4.8 cm height MAE over 60 s in closed loop.
pub const RESOLUTION_M: f64 = 0.005;

/// Per-leg stance tracking and the sink estimate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SoleSink {
    sink: f64,
    in_stance: [bool; 4],
    /// Filtered foot height at the stance's first tick, m (None once sampled).
    start_z: [Option<f64>; 4],
    samples: u64,
    /// Whether the estimate has ever exceeded the resolution.
    seen: bool,
}

impl SoleSink {
    /// The sink estimate, m: the running mean drop less `RESOLUTION_M`, >= 0.
    pub fn sink(&self) -> f64 {
        (self.sink - RESOLUTION_M).max(0.0)
    }

    /// Whether the feet have shown a sink above the resolution since construction. Latched: a
    /// soft foot's mean drop varies with the gait and terrain (4-8 mm at 0.4 m/s on
    /// paper_slopes), and what depends on it (`KfNoise::vertical_velocity_inflation`) must not
    /// toggle with it.
    pub fn sink_seen(&self) -> bool {
        self.seen
    }

    /// Stances measured since construction.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Forget the stances in progress (the estimate belongs to the feet and is kept).
    pub fn reset(&mut self) {
        self.in_stance = [false; 4];
        self.start_z = [None; 4];
    }

    /// One tick after the Kalman update: `stance` says which legs are in stance (contact and not
    /// swung), `vertical` which of them have their vertical window open, `foot_z` the kinematic
    /// foot heights (m); `radius` bounds the estimate.
    pub fn update(
        &mut self,
        stance: &[bool; 4],
        vertical: &[bool; 4],
        foot_z: &[f64; 4],
        radius: f64,
    ) {
        for leg in 0..4 {
            if !stance[leg] {
                self.in_stance[leg] = false;
                self.start_z[leg] = None;
                continue;
            }
            if !self.in_stance[leg] {
                self.in_stance[leg] = true;
                // A window open at the first tick (the load came at once) shows no sink.
                self.start_z[leg] = if vertical[leg] {
                    None
                } else {
                    Some(foot_z[leg])
                };
                continue;
            }
            if let (Some(z0), true) = (self.start_z[leg], vertical[leg]) {
                let drop = (z0 - foot_z[leg]).clamp(0.0, radius);
                self.sink += (drop - self.sink) / WINDOW.min(self.samples as f64 + 1.0);
                self.samples += 1;
                self.seen |= self.sink() > 0.0;
                self.start_z[leg] = None;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_drop_between_first_contact_and_the_vertical_window_is_the_sink() {
        let mut s = SoleSink::default();
        for _ in 0..50 {
            s.update(&[false; 4], &[false; 4], &[0.1; 4], 0.02);
            s.update(&[true; 4], &[false; 4], &[0.02; 4], 0.02);
            s.update(&[true; 4], &[false; 4], &[0.012; 4], 0.02);
            s.update(&[true; 4], &[true; 4], &[0.008; 4], 0.02);
            s.update(&[true; 4], &[true; 4], &[0.0; 4], 0.02);
        }
        assert!(
            (s.sink() - (0.012 - RESOLUTION_M)).abs() < 1e-9,
            "{}",
            s.sink()
        );
        assert_eq!(s.samples(), 200);
        assert!(s.sink_seen());
    }

    #[test]
    fn a_drop_within_the_resolution_is_no_sink_and_a_seen_sink_stays_seen() {
        let mut s = SoleSink::default();
        let stance = |s: &mut SoleSink, drop: f64| {
            s.update(&[false; 4], &[false; 4], &[0.1; 4], 0.02);
            s.update(&[true; 4], &[false; 4], &[0.02; 4], 0.02);
            s.update(&[true; 4], &[true; 4], &[0.02 - drop; 4], 0.02);
        };
        for _ in 0..20 {
            stance(&mut s, 0.002);
        }
        assert_eq!(s.sink(), 0.0);
        assert!(!s.sink_seen(), "a stiff foot's 2 mm dip is not a sink");
        for _ in 0..20 {
            stance(&mut s, 0.02);
        }
        assert!(s.sink() > 0.0 && s.sink_seen());
        for _ in 0..40 {
            stance(&mut s, 0.0);
        }
        assert_eq!(s.sink(), 0.0);
        assert!(s.sink_seen(), "latched");
    }

    #[test]
    fn the_sink_is_clamped_to_the_radius_and_a_rise_counts_as_none() {
        let mut s = SoleSink::default();
        s.update(
            &[true, true, false, false],
            &[false; 4],
            &[0.05, 0.0, 0.0, 0.0],
            0.02,
        );
        s.update(
            &[true, true, false, false],
            &[true; 4],
            &[0.0, 0.01, 0.0, 0.0],
            0.02,
        );
        assert!(
            (s.sink() - (0.01 - RESOLUTION_M)).abs() < 1e-12,
            "mean of 0.02 and 0: {}",
            s.sink()
        );
    }
}
