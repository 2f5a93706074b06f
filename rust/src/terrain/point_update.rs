//! Baseline: point updating (Yang et al. 2023), re-implemented from its description.
//!
//! On each touchdown the cell under the foot is overwritten with the foot height minus the foot
//! radius (hard overwrite: no weights, no variance). The exported map is then derived like the
//! reference filter chain: unknown cells within `inpaint_radius` of measured cells are inpainted
//! with the inverse-distance mean of those measurements, and the inpainted layer goes through a
//! mean filter of radius `mean_radius` over its known cells (unknown cells stay unknown). Only the
//! neighbourhood of a changed cell is recomputed, so the per-touchdown cost is bounded.
//! Defaults are the reference's radii (0.06 m, 0.2 m). At 0.05 m cells the inpainting reaches only
//! the 8 neighbours of a foothold, so the area between the left and right foot tracks stays
//! unknown: the trench the paper shows for this method at high resolution.
//!
//! Exported confidence: 1 for a measured cell before filtering; after the mean filter, the
//! fraction of the filter disc that was known.

use super::footholds::FootholdMemory;
use super::grid::{CellIndex, MapConfig, TerrainMap};
use crate::error::{check_finite, Error, Result};

/// Radii of the point-updating filter chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointUpdateConfig {
    /// Inpainting reach around measured cells, m.
    pub inpaint_radius: f64,
    /// Mean-filter radius, m.
    pub mean_radius: f64,
}

impl Default for PointUpdateConfig {
    fn default() -> Self {
        Self {
            inpaint_radius: 0.06,
            mean_radius: 0.2,
        }
    }
}

impl PointUpdateConfig {
    /// Checks the values; errors name the field.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [
            ("point_update.inpaint_radius", self.inpaint_radius),
            ("point_update.mean_radius", self.mean_radius),
        ] {
            check_finite(field, v)?;
            if !(0.0..=1.0).contains(&v) {
                return Err(Error::OutOfRange {
                    field,
                    value: v,
                    min: 0.0,
                    max: 1.0,
                });
            }
        }
        Ok(())
    }
}

/// The point-updating map: measured, inpainted and filtered layers sharing one geometry.
#[derive(Debug, Clone)]
pub struct PointUpdateMap {
    raw: TerrainMap,
    inpainted: TerrainMap,
    filtered: TerrainMap,
    /// (dx, dy, 1/distance) of the inpainting disc, centre excluded.
    inpaint_disc: Vec<(i64, i64, f64)>,
    /// (dx, dy) of the mean-filter disc, centre included.
    mean_disc: Vec<(i64, i64)>,
    inpaint_cells: i64,
    mean_cells: i64,
}

fn disc(radius: f64, res: f64) -> Vec<(i64, i64, f64)> {
    let n = (radius / res + 1e-9).floor() as i64;
    let mut out = Vec::new();
    for dy in -n..=n {
        for dx in -n..=n {
            let d = res * ((dx * dx + dy * dy) as f64).sqrt();
            if d <= radius + 1e-9 {
                out.push((dx, dy, d));
            }
        }
    }
    out
}

impl PointUpdateMap {
    /// Allocates the three layers and the filter discs.
    pub fn new(map: &MapConfig, cfg: &PointUpdateConfig) -> Result<Self> {
        cfg.validate()?;
        let raw = TerrainMap::new(map)?;
        let res = map.resolution;
        let inpaint_disc = disc(cfg.inpaint_radius, res)
            .into_iter()
            .filter(|&(_, _, d)| d > 0.0)
            .map(|(x, y, d)| (x, y, 1.0 / d))
            .collect();
        let mean_disc = disc(cfg.mean_radius, res)
            .into_iter()
            .map(|(x, y, _)| (x, y))
            .collect();
        Ok(Self {
            inpainted: raw.clone(),
            filtered: raw.clone(),
            raw,
            inpaint_disc,
            mean_disc,
            inpaint_cells: (cfg.inpaint_radius / res + 1e-9).floor() as i64,
            mean_cells: (cfg.mean_radius / res + 1e-9).floor() as i64,
        })
    }

    /// The exported (filtered) map.
    pub fn map(&self) -> &TerrainMap {
        &self.filtered
    }

    /// The measured footholds before inpainting and filtering.
    pub fn raw(&self) -> &TerrainMap {
        &self.raw
    }

    /// Clears all layers.
    pub fn clear(&mut self) {
        self.raw.clear();
        self.inpainted.clear();
        self.filtered.clear();
    }

    /// Scrolls all layers with the robot.
    pub fn recentre(&mut self, x: f64, y: f64) {
        self.raw.recentre(x, y);
        self.inpainted.recentre(x, y);
        self.filtered.recentre(x, y);
    }

    /// Overwrites the cells of this tick's touchdowns and refreshes the filtered layers around
    /// them. Returns the number of cells overwritten.
    pub fn update(&mut self, footholds: &FootholdMemory, foot_radius: f64) -> usize {
        let mut n = 0;
        for leg in 0..4 {
            if !(footholds.touchdown[leg] && footholds.valid[leg]) {
                continue;
            }
            let p = footholds.position[leg];
            let Some(idx) = self.raw.index_of(p.x, p.y) else {
                continue;
            };
            if self.raw.set(idx, p.z - foot_radius, 1.0) {
                self.refresh_around(idx);
                n += 1;
            }
        }
        n
    }

    fn refresh_around(&mut self, idx: CellIndex) {
        if let Some(rect) = self.raw.index_square(idx, self.inpaint_cells) {
            for c in rect.iter() {
                self.inpaint_cell(c);
            }
        }
        if let Some(rect) = self
            .raw
            .index_square(idx, self.inpaint_cells + self.mean_cells)
        {
            for c in rect.iter() {
                self.filter_cell(c);
            }
        }
    }

    fn inpaint_cell(&mut self, c: CellIndex) {
        let value = match self.raw.get(c) {
            Some(cell) if cell.known => Some((cell.height, 1.0)),
            _ => {
                let (mut num, mut den) = (0.0, 0.0);
                for &(dx, dy, w) in &self.inpaint_disc {
                    let n = CellIndex {
                        ix: c.ix + dx,
                        iy: c.iy + dy,
                    };
                    if let Some(cell) = self.raw.get(n).filter(|k| k.known) {
                        num += w * cell.height;
                        den += w;
                    }
                }
                (den > 0.0).then(|| (num / den, 0.5))
            }
        };
        write(&mut self.inpainted, c, value);
    }

    fn filter_cell(&mut self, c: CellIndex) {
        let value = match self.inpainted.get(c) {
            Some(cell) if cell.known => {
                let (mut sum, mut n) = (0.0, 0usize);
                for &(dx, dy) in &self.mean_disc {
                    let k = CellIndex {
                        ix: c.ix + dx,
                        iy: c.iy + dy,
                    };
                    if let Some(cell) = self.inpainted.get(k).filter(|k| k.known) {
                        sum += cell.height;
                        n += 1;
                    }
                }
                Some((sum / n as f64, n as f64 / self.mean_disc.len() as f64))
            }
            _ => None,
        };
        write(&mut self.filtered, c, value);
    }
}

fn write(map: &mut TerrainMap, c: CellIndex, value: Option<(f64, f64)>) {
    if let Some(cell) = map.get_mut(c) {
        match value {
            Some((h, conf)) => {
                cell.height = h;
                cell.confidence = conf;
                cell.known = true;
            }
            None => *cell = super::grid::Cell::UNKNOWN,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn touchdown(m: &mut PointUpdateMap, mem: &mut FootholdMemory, leg: usize, p: Vector3<f64>) {
        let mut feet = mem.position;
        feet[leg] = p;
        let mut prob = [0.0; 4];
        mem.update(&feet, &prob, 0.5);
        prob[leg] = 1.0;
        mem.update(&feet, &prob, 0.5);
        m.update(mem, 0.02);
    }

    fn map(res: f64) -> PointUpdateMap {
        PointUpdateMap::new(
            &MapConfig {
                resolution: res,
                ..MapConfig::default()
            },
            &PointUpdateConfig::default(),
        )
        .unwrap()
    }

    #[test]
    fn touchdown_overwrites_the_foot_cell_with_ground_height() {
        let mut m = map(0.05);
        let mut mem = FootholdMemory::default();
        touchdown(&mut m, &mut mem, 0, Vector3::new(0.31, 0.12, 0.12));
        assert!((m.raw().height_at(0.31, 0.12).unwrap() - 0.1).abs() < 1e-12);
        touchdown(&mut m, &mut mem, 0, Vector3::new(0.32, 0.13, 0.07));
        assert!((m.raw().height_at(0.31, 0.12).unwrap() - 0.05).abs() < 1e-12);
        assert!((m.map().height_at(0.31, 0.12).unwrap() - 0.05).abs() < 1e-12);
    }

    #[test]
    fn inpainting_reaches_only_the_neighbours_at_high_resolution() {
        let mut m = map(0.05);
        let mut mem = FootholdMemory::default();
        touchdown(&mut m, &mut mem, 0, Vector3::new(0.01, 0.01, 0.02));
        // 3 x 3 block (distances 0.05 and 0.0707 > 0.06 for corners: only 4 neighbours + centre).
        assert_eq!(m.map().known_count(), 5);
        assert!(m.map().height_at(0.06, 0.01).is_some());
        assert!(m.map().height_at(0.06, 0.06).is_none());
        assert!(m.map().height_at(0.11, 0.01).is_none());
    }

    #[test]
    fn mean_filter_averages_neighbouring_footholds() {
        let mut m = map(0.1);
        let mut mem = FootholdMemory::default();
        touchdown(&mut m, &mut mem, 0, Vector3::new(0.05, 0.05, 0.02));
        touchdown(&mut m, &mut mem, 1, Vector3::new(0.15, 0.05, 0.12));
        // At 0.1 m the inpainting does nothing; the mean disc of radius 0.2 covers both cells.
        let h = m.map().height_at(0.05, 0.05).unwrap();
        assert!((h - 0.05).abs() < 1e-12, "{h}");
        assert_eq!(m.map().known_count(), 2);
    }
}
