//! Foothold memory: where each foot last stood firmly and how confident that contact was. This
//! is the paper's list of "foot contact positions" P_foot (Algorithm 1 input): a swinging foot
//! keeps its last foothold, so the support triangles stay on the ground instead of following a
//! foot through the air (in a trot every triangle contains a swing foot).
//!
//! A foothold is the mean of the foot positions (and of the probabilities) over the current firm
//! contact, restarted at each touchdown: a standing foot does not move, so averaging its samples
//! removes their noise instead of freezing the noise of the last sample for the whole swing.

use nalgebra::Vector3;

/// Per-leg footholds in the world frame (foot centres, m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootholdMemory {
    /// Last firm-contact position of each foot centre, world, m.
    pub position: [Vector3<f64>; 4],
    /// Contact probability of that sample.
    pub confidence: [f64; 4],
    /// Whether the leg has had a firm contact since the last reset.
    pub valid: [bool; 4],
    /// True on the tick a leg's firm contact begins (touchdown).
    pub touchdown: [bool; 4],
    firm: [bool; 4],
    sum_position: [Vector3<f64>; 4],
    sum_prob: [f64; 4],
    samples: [f64; 4],
}

impl Default for FootholdMemory {
    fn default() -> Self {
        Self {
            position: [Vector3::zeros(); 4],
            confidence: [0.0; 4],
            valid: [false; 4],
            touchdown: [false; 4],
            firm: [false; 4],
            sum_position: [Vector3::zeros(); 4],
            sum_prob: [0.0; 4],
            samples: [0.0; 4],
        }
    }
}

impl FootholdMemory {
    /// Forgets every foothold.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// Sets every foothold to `feet` with `confidence` (e.g. a robot known to stand on its feet),
    /// without a touchdown event.
    pub fn seed(&mut self, feet: &[Vector3<f64>; 4], confidence: f64) {
        *self = Self {
            position: *feet,
            confidence: [confidence; 4],
            valid: [true; 4],
            ..Self::default()
        };
    }

    /// A leg with probability >= `min_prob` is in firm contact: its foothold is the mean of its
    /// positions since touchdown. Other legs keep their last foothold.
    pub fn update(&mut self, feet: &[Vector3<f64>; 4], prob: &[f64; 4], min_prob: f64) {
        for leg in 0..4 {
            let firm = prob[leg] >= min_prob;
            self.touchdown[leg] = firm && !self.firm[leg];
            self.firm[leg] = firm;
            if !firm {
                continue;
            }
            if self.touchdown[leg] {
                self.sum_position[leg] = Vector3::zeros();
                self.sum_prob[leg] = 0.0;
                self.samples[leg] = 0.0;
            }
            self.sum_position[leg] += feet[leg];
            self.sum_prob[leg] += prob[leg];
            self.samples[leg] += 1.0;
            self.position[leg] = self.sum_position[leg] / self.samples[leg];
            self.confidence[leg] = self.sum_prob[leg] / self.samples[leg];
            self.valid[leg] = true;
        }
    }

    /// Whether leg `leg` is in firm contact this tick.
    pub fn is_firm(&self, leg: usize) -> bool {
        self.firm[leg]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn swing_foot_keeps_its_last_firm_position_and_touchdown_fires_once() {
        let mut m = FootholdMemory::default();
        let mut feet = [Vector3::new(0.0, 0.0, 0.02); 4];
        m.update(&feet, &[0.8, 0.8, 0.1, 0.1], 0.5);
        assert_eq!(m.valid, [true, true, false, false]);
        assert_eq!(m.touchdown, [true, true, false, false]);
        feet[0] = Vector3::new(0.1, 0.0, 0.08);
        m.update(&feet, &[0.05, 0.8, 0.1, 0.1], 0.5);
        assert_eq!(m.position[0], Vector3::new(0.0, 0.0, 0.02));
        assert_eq!(m.confidence[0], 0.8);
        assert_eq!(m.touchdown, [false; 4]);
        feet[0] = Vector3::new(0.2, 0.0, 0.02);
        m.update(&feet, &[0.7, 0.8, 0.1, 0.1], 0.5);
        assert!(m.touchdown[0]);
        assert_eq!(m.position[0], feet[0]);
        // During the stance the foothold is the mean of the samples since touchdown.
        feet[0] = Vector3::new(0.2, 0.0, 0.04);
        m.update(&feet, &[0.9, 0.8, 0.1, 0.1], 0.5);
        assert!(!m.touchdown[0]);
        assert!((m.position[0] - Vector3::new(0.2, 0.0, 0.03)).norm() < 1e-15);
        assert!((m.confidence[0] - 0.8).abs() < 1e-15);
    }
}
