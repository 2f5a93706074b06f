//! Contact probability from foot force and foot-plane distance (paper Sec. III-B, eq. 3-6).
//!
//! P(c) = k_pos P_pos + k_force P_force (eq. 3) with the paper's stated intent rather than its
//! printed signs (docs/paper_reading.md, "Contact probability"): higher probability for a smaller distance and a larger force,
//! and the signed point-plane distance including D,
//!
//! - P_pos = 1 - sigmoid(sigma_pos (d - P_mid)), d = (K . p + D)/|K| - r_foot, in **centimetres**:
//!   the distance of the bottom of the foot sphere (centre p, radius r_foot) to the plane,
//!   positive above it;
//! - P_force = sigmoid(sigma_force (F - F_mid)), F = force_scale * reading, in the **sensor's
//!   units**; Table II's F_mid = 5, sigma_force = 0.78 fit newtons of normal force (a loaded Go1
//!   foot carries 30-60 N), so `force_scale` converts another sensor's readings into newtons.
//!
//! Units. sigma_pos * P_mid = 0.0128 whatever the length unit, so a foot exactly on the plane has
//! P_pos = 0.503 for any choice; the unit only sets how fast P_pos falls with height. In
//! centimetres P_pos is 0.78 at 1 cm inside the plane, 0.22 at 1 cm above, 0.07 at 2 cm and below
//! 0.01 at 4 cm: a band that matches the estimation error of a foot on the support plane (a
//! few mm) and the first centimetre of a swing. In metres the sigmoid would be flat (0.50 +- 0.01
//! over the whole swing) and in millimetres a 1 mm plane error would already halve it.
//!
//! Decision. With these weights a loaded foot on the plane has P(c) ~ 0.80, a foot on the plane
//! whose force reading dropped out (pseudo-contact) ~ 0.21, and a swinging foot below 0.1 once it
//! is ~1 cm up. The decision is a hysteresis on P(c): contact begins when P(c) >= `on_threshold`
//! (0.5: needs the force, F >= ~F_mid, or a foot deep in the plane) and lasts while P(c) >=
//! `off_threshold` (0.12: the foot stays within ~8 mm of the plane). Contact therefore starts with
//! force evidence and the terrain term carries it through force drop-outs. `ForceOnly` (the
//! decoupled framework, no terrain information) uses P(c) = P_force and contact iff
//! P_force >= `force_only_threshold`.

use crate::error::{check_finite, Error, Result};

/// Where the contact probability comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactSource {
    /// Force and distance to the plane (the paper's fusion).
    Fused,
    /// Force only (no terrain information).
    ForceOnly,
}

/// Contact model parameters (defaults: paper Table II; units in the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactConfig {
    pub source: ContactSource,
    /// Weight of the position term; k_pos + k_force = 1.
    pub k_pos: f64,
    /// Weight of the force term.
    pub k_force: f64,
    /// Position sigmoid slope, 1/cm.
    pub sigma_pos: f64,
    /// Position sigmoid midpoint, cm.
    pub p_mid: f64,
    /// Force sigmoid slope, 1/(sensor unit after `force_scale`).
    pub sigma_force: f64,
    /// Force sigmoid midpoint, sensor units after `force_scale`.
    pub f_mid: f64,
    /// Multiplies the raw force reading before the sigmoid.
    pub force_scale: f64,
    /// Contact begins at P(c) >= this.
    pub on_threshold: f64,
    /// Contact continues while P(c) >= this.
    pub off_threshold: f64,
    /// Force-only decision threshold on P_force.
    pub force_only_threshold: f64,
}

impl Default for ContactConfig {
    fn default() -> Self {
        Self {
            source: ContactSource::Fused,
            k_pos: 0.4,
            k_force: 0.6,
            sigma_pos: 1.28,
            p_mid: 0.01,
            sigma_force: 0.78,
            f_mid: 5.0,
            force_scale: 1.0,
            on_threshold: 0.5,
            off_threshold: 0.12,
            force_only_threshold: 0.5,
        }
    }
}

fn sigmoid(a: f64) -> f64 {
    1.0 / (1.0 + (-a).exp())
}

impl ContactConfig {
    /// Checks the values; errors name the field.
    pub fn validate(&self) -> Result<()> {
        for (field, v, min, max) in [
            ("contact.k_pos", self.k_pos, 0.0, 1.0),
            ("contact.k_force", self.k_force, 0.0, 1.0),
            ("contact.sigma_pos", self.sigma_pos, 1e-6, 1e6),
            ("contact.p_mid", self.p_mid, -1e3, 1e3),
            ("contact.sigma_force", self.sigma_force, 1e-9, 1e6),
            ("contact.f_mid", self.f_mid, -1e6, 1e6),
            ("contact.force_scale", self.force_scale, 1e-9, 1e9),
            ("contact.on_threshold", self.on_threshold, 0.0, 1.0),
            ("contact.off_threshold", self.off_threshold, 0.0, 1.0),
            (
                "contact.force_only_threshold",
                self.force_only_threshold,
                0.0,
                1.0,
            ),
        ] {
            check_finite(field, v)?;
            if !(min..=max).contains(&v) {
                return Err(Error::OutOfRange {
                    field,
                    value: v,
                    min,
                    max,
                });
            }
        }
        if (self.k_pos + self.k_force - 1.0).abs() > 1e-9 {
            return Err(Error::InvalidConfig {
                field: "contact.k_pos",
                reason: "k_pos + k_force must equal 1 (paper eq. 3)",
            });
        }
        if self.off_threshold > self.on_threshold {
            return Err(Error::InvalidConfig {
                field: "contact.off_threshold",
                reason: "must be <= contact.on_threshold",
            });
        }
        Ok(())
    }

    /// Eq. (4) with the stated intent: `distance` is the foot sole's signed distance to the plane, m.
    pub fn position_probability(&self, distance: f64) -> f64 {
        1.0 - sigmoid(self.sigma_pos * (100.0 * distance - self.p_mid))
    }

    /// Eq. (6) with the stated intent: `force` is the raw sensor reading.
    pub fn force_probability(&self, force: f64) -> f64 {
        sigmoid(self.sigma_force * (self.force_scale * force - self.f_mid))
    }

    /// Eq. (3) (or P_force alone for `ForceOnly`).
    pub fn probability(&self, distance: f64, force: f64) -> f64 {
        match self.source {
            ContactSource::Fused => {
                self.k_pos * self.position_probability(distance)
                    + self.k_force * self.force_probability(force)
            }
            ContactSource::ForceOnly => self.force_probability(force),
        }
    }
}

/// Per-leg contact probabilities and decisions.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactEstimate {
    pub prob: [f64; 4],
    pub contact: [bool; 4],
}

/// The contact estimator: the model plus the hysteresis state of each leg.
#[derive(Debug, Clone)]
pub struct ContactEstimator {
    cfg: ContactConfig,
    last: ContactEstimate,
}

impl ContactEstimator {
    /// Validates `cfg`; all legs start out of contact.
    pub fn new(cfg: &ContactConfig) -> Result<Self> {
        cfg.validate()?;
        Ok(Self {
            cfg: *cfg,
            last: ContactEstimate::default(),
        })
    }

    /// The model in use.
    pub fn config(&self) -> &ContactConfig {
        &self.cfg
    }

    /// All legs out of contact.
    pub fn reset(&mut self) {
        self.last = ContactEstimate::default();
    }

    /// One tick: `distance` per leg (foot sole to the last plane, m; ignored by `ForceOnly`) and
    /// the raw force readings. Inputs are assumed finite (checked at the estimator boundary).
    pub fn update(&mut self, distance: &[f64; 4], force: &[f64; 4]) -> ContactEstimate {
        for leg in 0..4 {
            let p = self.cfg.probability(distance[leg], force[leg]);
            let contact = match self.cfg.source {
                ContactSource::ForceOnly => p >= self.cfg.force_only_threshold,
                ContactSource::Fused if self.last.contact[leg] => p >= self.cfg.off_threshold,
                ContactSource::Fused => p >= self.cfg.on_threshold,
            };
            self.last.prob[leg] = p;
            self.last.contact[leg] = contact;
        }
        self.last
    }

    /// The last estimate.
    pub fn last(&self) -> &ContactEstimate {
        &self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic uniform numbers in [0, 1) (xorshift64*), so the test needs no crate.
    struct Rng(u64);
    impl Rng {
        fn uniform(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn normal(&mut self) -> f64 {
            let (u1, u2) = (self.uniform().max(1e-12), self.uniform());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        }
    }

    #[test]
    fn probabilities_follow_the_stated_intent() {
        let c = ContactConfig::default();
        assert!(c.position_probability(0.0) > c.position_probability(0.01));
        assert!(c.position_probability(-0.01) > c.position_probability(0.0));
        assert!((c.position_probability(0.0) - 0.5032).abs() < 1e-3);
        assert!(c.position_probability(0.04) < 0.01);
        assert!(c.force_probability(40.0) > 0.999);
        assert!(c.force_probability(0.0) < 0.03);
        assert!((c.force_probability(5.0) - 0.5).abs() < 1e-12);
        let loaded = c.probability(0.0, 40.0);
        let pseudo = c.probability(0.0, 1.0);
        assert!((loaded - 0.80).abs() < 0.01 && (pseudo - 0.21).abs() < 0.02);
        assert!(pseudo > c.off_threshold && pseudo < c.on_threshold);
        assert!(c.probability(0.01, 0.0) < c.off_threshold);
    }

    #[test]
    fn force_scale_converts_readings() {
        let c = ContactConfig {
            force_scale: 0.1,
            ..ContactConfig::default()
        };
        assert!((c.force_probability(50.0) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn bad_weights_and_thresholds_are_rejected_with_the_field() {
        let e = ContactEstimator::new(&ContactConfig {
            k_pos: 0.5,
            ..ContactConfig::default()
        })
        .unwrap_err();
        assert!(e.to_string().contains("contact.k_pos"));
        let e = ContactEstimator::new(&ContactConfig {
            off_threshold: 0.6,
            ..ContactConfig::default()
        })
        .unwrap_err();
        assert!(e.to_string().contains("contact.off_threshold"));
    }

    /// A gait cycle at 500 Hz: 0.3 s stance whose middle 40 % has the force reading below the
    /// threshold (pseudo-contact) while the foot stays on the plane (distance noise 2 mm), then a
    /// 0.2 s swing 8 cm high. Returns (true stance ticks, fused hits, force-only hits, fused swing
    /// false positives, swing ticks).
    fn pseudo_contact_run(seed: u64) -> (usize, usize, usize, usize, usize) {
        let mut rng = Rng(seed);
        let mut fused = ContactEstimator::new(&ContactConfig::default()).unwrap();
        let mut force_only = ContactEstimator::new(&ContactConfig {
            source: ContactSource::ForceOnly,
            ..ContactConfig::default()
        })
        .unwrap();
        let (stance, swing) = (150usize, 100usize);
        let (mut n_stance, mut hit_f, mut hit_o, mut false_pos, mut n_swing) = (0, 0, 0, 0, 0);
        for _cycle in 0..20 {
            for k in 0..stance + swing {
                let in_stance = k < stance;
                let (dist, force) = if in_stance {
                    let pseudo =
                        (k as f64) > 0.3 * stance as f64 && (k as f64) < 0.7 * stance as f64;
                    let f = if pseudo { 2.0 } else { 45.0 };
                    (0.002 * rng.normal(), f + 1.0 * rng.normal())
                } else {
                    let s = (k - stance) as f64 / swing as f64;
                    (
                        0.08 * (std::f64::consts::PI * s).sin() + 0.002 * rng.normal(),
                        rng.normal(),
                    )
                };
                let df = [dist; 4];
                let ff = [force; 4];
                let a = fused.update(&df, &ff).contact[0];
                let b = force_only.update(&df, &ff).contact[0];
                if in_stance {
                    n_stance += 1;
                    hit_f += a as usize;
                    hit_o += b as usize;
                } else {
                    n_swing += 1;
                    false_pos += a as usize;
                }
            }
        }
        (n_stance, hit_f, hit_o, false_pos, n_swing)
    }

    #[test]
    fn pseudo_contact_is_kept_by_fusion_and_missed_by_force_only() {
        for seed in [1u64, 7, 42] {
            let (n, fused, force_only, fp, n_swing) = pseudo_contact_run(seed);
            let fused_rate = fused as f64 / n as f64;
            let force_rate = force_only as f64 / n as f64;
            assert!(fused_rate >= 0.9, "seed {seed}: fused covers {fused_rate}");
            assert!(
                force_rate < 0.7,
                "seed {seed}: force-only covers {force_rate}"
            );
            // The terrain term must not hold a swinging foot in contact beyond lift-off.
            assert!(
                (fp as f64) < 0.1 * n_swing as f64,
                "seed {seed}: {fp} swing ticks in contact"
            );
        }
    }
}
