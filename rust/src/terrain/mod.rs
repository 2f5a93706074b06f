//! Terrain estimation: the 2.5-D map, the paper's triangle fusion (Algorithm 1), the two baselines,
//! the support plane under the body and the hazard search.
//!
//! [`TerrainEstimator`] is the one entry point the state estimator uses. It keeps the footholds
//! (the last firm-contact position of each foot) and drives the selected method; every method
//! takes the same inputs (foot centres in the world and contact probabilities) and yields a
//! support plane and a map, so they are interchangeable.

pub mod drops;
pub mod footholds;
pub mod fusion;
pub mod grid;
pub mod hazard;
pub mod least_squares;
pub mod local_slope;
pub mod plane_fit;
pub mod point_update;

use nalgebra::Vector3;

use crate::error::{check_all_finite, check_range, Error, Result};

pub use drops::DropLayer;
pub use footholds::FootholdMemory;
pub use fusion::FusionConfig;
pub use grid::{Cell, CellIndex, MapConfig, TerrainMap};
pub use hazard::{find_hazard, find_hazard_with_drops, find_hazard_within, Hazard, HazardConfig};
pub use local_slope::LocalSlopeConfig;
pub use plane_fit::{PlaneEstimate, PlaneFitConfig};
pub use point_update::PointUpdateConfig;

/// Which terrain method builds the map and the plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapMethod {
    /// The paper's support-triangle fusion (Algorithm 1) + PCA plane.
    Fusion,
    /// Baseline: point updating with inpainting and a mean filter + PCA plane.
    PointUpdate,
    /// Baseline: low-passed least-squares plane through the last footholds; no map.
    LocalSlope,
}

/// Everything the terrain estimator needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerrainConfig {
    pub method: MapMethod,
    pub map: MapConfig,
    pub fusion: FusionConfig,
    pub point_update: PointUpdateConfig,
    pub local_slope: LocalSlopeConfig,
    pub plane: PlaneFitConfig,
    /// Radius of the foot sphere, m: the map stores ground heights, the feet are sphere centres.
    pub foot_radius: f64,
    /// Contact probability from which a foot's position counts as a foothold.
    pub foothold_min_prob: f64,
}

impl Default for TerrainConfig {
    /// Fusion at 0.05 m; Go1 foot radius 0.02 m (URDF; the MuJoCo menagerie model uses 0.023);
    /// a foothold needs P(c) >= 0.5, the force-confirmed contact of the default contact model.
    fn default() -> Self {
        Self {
            method: MapMethod::Fusion,
            map: MapConfig::default(),
            fusion: FusionConfig::default(),
            point_update: PointUpdateConfig::default(),
            local_slope: LocalSlopeConfig::default(),
            plane: PlaneFitConfig::default(),
            foot_radius: 0.02,
            foothold_min_prob: 0.5,
        }
    }
}

impl TerrainConfig {
    /// Checks every part; errors name the field.
    pub fn validate(&self) -> Result<()> {
        self.map.validate()?;
        self.fusion.validate()?;
        self.point_update.validate()?;
        self.local_slope.validate()?;
        self.plane.validate()?;
        check_range("terrain.foot_radius", self.foot_radius, 0.0, 0.2)?;
        check_range(
            "terrain.foothold_min_prob",
            self.foothold_min_prob,
            0.0,
            1.0,
        )?;
        Ok(())
    }
}

/// The state of the selected method.
#[derive(Debug, Clone)]
pub enum TerrainMethod {
    Fusion(TerrainMap),
    PointUpdate(point_update::PointUpdateMap),
    LocalSlope(local_slope::LocalSlope),
}

/// Footholds + the selected terrain method.
#[derive(Debug, Clone)]
pub struct TerrainEstimator {
    cfg: TerrainConfig,
    footholds: FootholdMemory,
    method: TerrainMethod,
}

impl TerrainEstimator {
    /// Allocates the map(s) once; nothing allocates afterwards.
    pub fn new(cfg: &TerrainConfig) -> Result<Self> {
        cfg.validate()?;
        let method = match cfg.method {
            MapMethod::Fusion => TerrainMethod::Fusion(TerrainMap::new(&cfg.map)?),
            MapMethod::PointUpdate => TerrainMethod::PointUpdate(
                point_update::PointUpdateMap::new(&cfg.map, &cfg.point_update)?,
            ),
            MapMethod::LocalSlope => {
                TerrainMethod::LocalSlope(local_slope::LocalSlope::new(&cfg.map, &cfg.local_slope)?)
            }
        };
        Ok(Self {
            cfg: *cfg,
            footholds: FootholdMemory::default(),
            method,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &TerrainConfig {
        &self.cfg
    }

    /// Which method runs.
    pub fn method(&self) -> MapMethod {
        self.cfg.method
    }

    /// Clears the map / plane and the footholds (the window stays where it is).
    pub fn clear(&mut self) {
        self.footholds.reset();
        match &mut self.method {
            TerrainMethod::Fusion(m) => m.clear(),
            TerrainMethod::PointUpdate(m) => m.clear(),
            TerrainMethod::LocalSlope(m) => m.clear(),
        }
    }

    /// Clears like [`clear`](Self::clear), then takes `feet` (world foot centres) as the footholds of
    /// a robot standing on them, with confidence `foothold_min_prob`, so the first map update has
    /// support triangles before every leg has stepped.
    pub fn clear_standing_on(&mut self, feet: &[Vector3<f64>; 4]) -> Result<()> {
        for f in feet {
            check_all_finite("terrain.feet", f.as_slice())?;
        }
        self.clear();
        self.footholds.seed(feet, self.cfg.foothold_min_prob);
        Ok(())
    }

    /// Scrolls the map window with the robot at (x, y).
    pub fn recentre(&mut self, x: f64, y: f64) {
        match &mut self.method {
            TerrainMethod::Fusion(m) => {
                m.recentre(x, y);
            }
            TerrainMethod::PointUpdate(m) => m.recentre(x, y),
            TerrainMethod::LocalSlope(m) => m.recentre(x, y),
        }
    }

    /// One map update from the foot centres `feet` (world, m) and their contact probabilities.
    pub fn update(&mut self, feet: &[Vector3<f64>; 4], prob: &[f64; 4]) -> Result<()> {
        for f in feet {
            check_all_finite("terrain.feet", f.as_slice())?;
        }
        check_all_finite("terrain.prob", prob)?;
        for &p in prob {
            if !(0.0..=1.0).contains(&p) {
                return Err(Error::OutOfRange {
                    field: "terrain.prob",
                    value: p,
                    min: 0.0,
                    max: 1.0,
                });
            }
        }
        self.footholds
            .update(feet, prob, self.cfg.foothold_min_prob);
        let r = self.cfg.foot_radius;
        match &mut self.method {
            TerrainMethod::Fusion(m) => {
                let h = &self.footholds;
                fusion::fuse_support_triangles(
                    m,
                    &h.position,
                    &h.confidence,
                    &h.valid,
                    r,
                    &self.cfg.fusion,
                );
            }
            TerrainMethod::PointUpdate(m) => {
                m.update(&self.footholds, r);
            }
            TerrainMethod::LocalSlope(m) => {
                m.update(&self.footholds, r);
            }
        }
        Ok(())
    }

    /// The support plane under a body at `base` (x, y) with heading `yaw`: PCA over the map for the
    /// map methods, the low-passed foot plane for local slope; the feet in contact (`feet`, world
    /// foot centres) are the fallback. Local slope reports `cells = 0, from_map = false`.
    pub fn support_plane(
        &self,
        base: (f64, f64),
        yaw: f64,
        feet: &[Vector3<f64>; 4],
        contact: &[bool; 4],
    ) -> PlaneEstimate {
        let r = self.cfg.foot_radius;
        match &self.method {
            TerrainMethod::LocalSlope(m) => PlaneEstimate {
                plane: m
                    .plane()
                    .unwrap_or_else(|| plane_fit::feet_plane(feet, contact, r)),
                cells: 0,
                from_map: false,
            },
            _ => plane_fit::support_plane(self.map(), base, yaw, feet, contact, r, &self.cfg.plane),
        }
    }

    /// The exported map of the active method (all unknown for local slope).
    pub fn map(&self) -> &TerrainMap {
        match &self.method {
            TerrainMethod::Fusion(m) => m,
            TerrainMethod::PointUpdate(m) => m.map(),
            TerrainMethod::LocalSlope(m) => m.map(),
        }
    }

    /// Mutable access to the map for a direct observation (a step found by an early touchdown,
    /// [`crate::swing::touchdown`]): the fusion map only. The point-update map is rebuilt from
    /// its raw points every update, and local slope has no map: both give `None`.
    pub fn map_mut(&mut self) -> Option<&mut TerrainMap> {
        match &mut self.method {
            TerrainMethod::Fusion(m) => Some(m),
            TerrainMethod::PointUpdate(_) | TerrainMethod::LocalSlope(_) => None,
        }
    }

    /// The footholds used by the last update.
    pub fn footholds(&self) -> &FootholdMemory {
        &self.footholds
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trot_stance(
        cx: f64,
        phase: usize,
        z: impl Fn(f64, f64) -> f64,
    ) -> ([Vector3<f64>; 4], [f64; 4]) {
        let feet = [(0.19, -0.13), (0.19, 0.13), (-0.19, -0.13), (-0.19, 0.13)]
            .map(|(x, y)| Vector3::new(cx + x, y, z(cx + x, y) + 0.02));
        // FR+RL in stance on even phases, FL+RR on odd ones.
        let prob = if phase % 2 == 0 {
            [0.8, 0.05, 0.05, 0.8]
        } else {
            [0.05, 0.8, 0.8, 0.05]
        };
        (feet, prob)
    }

    #[test]
    fn every_method_yields_a_plane_on_a_slope() {
        let t = 0.2;
        for method in [
            MapMethod::Fusion,
            MapMethod::PointUpdate,
            MapMethod::LocalSlope,
        ] {
            let mut te = TerrainEstimator::new(&TerrainConfig {
                method,
                ..TerrainConfig::default()
            })
            .unwrap();
            for k in 0..40 {
                let cx = 0.05 * k as f64;
                let (feet, prob) = trot_stance(cx, k, |x, _| t * x);
                for _ in 0..5 {
                    te.update(&feet, &prob).unwrap();
                }
            }
            let feet = trot_stance(2.0, 0, |x, _| t * x).0;
            let est = te.support_plane((2.0, 0.0), 0.0, &feet, &[true; 4]);
            let slope = -est.plane.normal.x / est.plane.normal.z;
            // Point updating is flattened by its mean filter at the front edge of the map.
            let tol = if method == MapMethod::PointUpdate {
                0.06
            } else {
                0.005
            };
            assert!((slope - t).abs() < tol, "{method:?}: slope {slope}");
            assert!(
                (est.plane.height_at(2.0, 0.0) - 0.4).abs() < 0.02,
                "{method:?}"
            );
            assert_eq!(est.from_map, method != MapMethod::LocalSlope, "{method:?}");
        }
    }

    #[test]
    fn bad_probability_is_rejected_with_the_field() {
        let mut te = TerrainEstimator::new(&TerrainConfig::default()).unwrap();
        let e = te
            .update(&[Vector3::zeros(); 4], &[0.5, 1.5, 0.0, 0.0])
            .unwrap_err();
        assert!(e.to_string().contains("terrain.prob"));
        let e = te
            .update(&[Vector3::new(f64::NAN, 0.0, 0.0); 4], &[0.5; 4])
            .unwrap_err();
        assert!(e.to_string().contains("terrain.feet"));
    }
}
