//! Baseline: local slope approximation. The least-squares plane through the last stance positions
//! of the four feet (lowered by the foot radius), low-passed: every update blends height (taken at
//! the new feet centroid, so the filter does not depend on the distance to the world origin) and
//! both slopes with weight `alpha` towards the new fit, as the Cheetah-derived estimators do.
//!
//! This method has no map. Its [`LocalSlope::map`] is a window of the configured geometry that
//! scrolls with the robot and stays all-unknown, so exports are all NaN and the hazard search
//! never finds a hazard with it.

use super::footholds::FootholdMemory;
use super::grid::{MapConfig, TerrainMap};
use super::least_squares::{fit_height_plane, HeightPlane};
use crate::error::{check_finite, Error, Result};
use crate::plane::Plane;

/// Low-pass of the local slope.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalSlopeConfig {
    /// Weight of the new least-squares fit per update, in (0, 1].
    pub alpha: f64,
}

impl Default for LocalSlopeConfig {
    fn default() -> Self {
        Self { alpha: 0.1 }
    }
}

impl LocalSlopeConfig {
    /// Checks the values; errors name the field.
    pub fn validate(&self) -> Result<()> {
        check_finite("local_slope.alpha", self.alpha)?;
        if !(self.alpha > 0.0 && self.alpha <= 1.0) {
            return Err(Error::OutOfRange {
                field: "local_slope.alpha",
                value: self.alpha,
                min: 0.0,
                max: 1.0,
            });
        }
        Ok(())
    }
}

/// The low-passed four-foot plane.
#[derive(Debug, Clone)]
pub struct LocalSlope {
    cfg: LocalSlopeConfig,
    state: Option<HeightPlane>,
    empty: TerrainMap,
}

impl LocalSlope {
    /// Builds the estimator; `map` only sets the geometry of the (empty) exported window.
    pub fn new(map: &MapConfig, cfg: &LocalSlopeConfig) -> Result<Self> {
        cfg.validate()?;
        Ok(Self {
            cfg: *cfg,
            state: None,
            empty: TerrainMap::new(map)?,
        })
    }

    /// Forgets the plane.
    pub fn clear(&mut self) {
        self.state = None;
    }

    /// Scrolls the (empty) window with the robot.
    pub fn recentre(&mut self, x: f64, y: f64) {
        self.empty.recentre(x, y);
    }

    /// Refits through the valid footholds and low-passes. Returns false when they do not span a plane.
    pub fn update(&mut self, footholds: &FootholdMemory, foot_radius: f64) -> bool {
        let Some(fit) = fit_height_plane(&footholds.position, &footholds.valid, 0.02) else {
            return false;
        };
        let fit = fit.lowered_along_normal(foot_radius);
        let a = self.cfg.alpha;
        self.state = Some(match self.state {
            None => fit,
            Some(old) => HeightPlane {
                height: (1.0 - a) * old.height_at(fit.x0, fit.y0) + a * fit.height,
                slope_x: (1.0 - a) * old.slope_x + a * fit.slope_x,
                slope_y: (1.0 - a) * old.slope_y + a * fit.slope_y,
                ..fit
            },
        });
        true
    }

    /// The current plane, if any update succeeded since the last clear.
    pub fn plane(&self) -> Option<Plane> {
        self.state.map(|s| s.to_plane())
    }

    /// The all-unknown window (see the module doc).
    pub fn map(&self) -> &TerrainMap {
        &self.empty
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn stance(cx: f64, f: impl Fn(f64, f64) -> f64) -> FootholdMemory {
        let mut m = FootholdMemory::default();
        let feet = [(0.19, -0.13), (0.19, 0.13), (-0.19, -0.13), (-0.19, 0.13)]
            .map(|(x, y)| Vector3::new(cx + x, y, f(cx + x, y) + 0.02));
        m.update(&feet, &[1.0; 4], 0.5);
        m
    }

    #[test]
    fn converges_to_the_slope_of_the_feet_and_low_passes_changes() {
        let mut ls = LocalSlope::new(&MapConfig::default(), &LocalSlopeConfig::default()).unwrap();
        assert!(ls.plane().is_none());
        let flat = stance(0.0, |_, _| 0.0);
        assert!(ls.update(&flat, 0.02));
        assert!(ls.plane().unwrap().height_at(0.0, 0.0).abs() < 1e-12);
        let slope = stance(30.0, |x, _| 0.2 * (x - 30.0));
        ls.update(&slope, 0.0);
        // One update moves 10 % of the way.
        let n = ls.plane().unwrap().normal;
        assert!((-n.x / n.z - 0.02).abs() < 1e-12);
        for _ in 0..200 {
            ls.update(&slope, 0.0);
        }
        let n = ls.plane().unwrap().normal;
        assert!((-n.x / n.z - 0.2).abs() < 1e-6);
        assert_eq!(ls.map().known_count(), 0);
    }
}
