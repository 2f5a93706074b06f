//! The 2.5-D terrain map: a fixed-size window of square cells that scrolls with the robot.
//!
//! Geometry. The world xy plane is tiled by square cells of side `resolution`; the cell with global
//! index (ix, iy) covers `[ix r, (ix+1) r) x [iy r, (iy+1) r)` and its centre is `((ix+0.5) r, (iy+0.5) r)`.
//! The map holds the `nx x ny` cells of a window whose lower-left cell is `origin`. Storage is a
//! 2-D ring buffer: cell (ix, iy) lives in slot `(iy mod ny) * nx + (ix mod nx)`, so scrolling the
//! window moves no data. Only the slots of the rows/columns that enter the window are cleared to
//! unknown (they held the cells that just left). The robot can therefore walk without limit: memory
//! is allocated once in [`TerrainMap::new`] and never grows.
//!
//! Export convention (for Python): arrays of shape (ny, nx), row j = y, column i = x, element
//! [j, i] is the cell whose centre is `(x0 + (i+0.5) r, y0 + (j+0.5) r)` with `(x0, y0)` the world
//! position of the window's lower-left corner. Unknown heights are NaN. Heights are f64 metres.

use crate::error::{check_finite, check_len, Error, Result};

/// Geometry of the map window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapConfig {
    /// Cell side, m (0.2, 0.1 and 0.05 are the paper's three levels).
    pub resolution: f64,
    /// Window side along world x, m (rounded to a whole number of cells).
    pub length_x: f64,
    /// Window side along world y, m (rounded to a whole number of cells).
    pub length_y: f64,
    /// The window recentres on the robot when the robot is farther than this from the window
    /// centre along x or y, m. Must leave at least 1.5 m between the robot and the window edge.
    pub recentre_distance: f64,
}

impl Default for MapConfig {
    /// 8 m x 8 m at 0.05 m, recentred after 1 m: the robot always has >= 3 m of map around it,
    /// more than the hazard search's 1.2 m reach plus the body.
    fn default() -> Self {
        Self {
            resolution: 0.05,
            length_x: 8.0,
            length_y: 8.0,
            recentre_distance: 1.0,
        }
    }
}

impl MapConfig {
    /// Checks the values; errors name the field.
    pub fn validate(&self) -> Result<()> {
        check_finite("map.resolution", self.resolution)?;
        check_finite("map.length_x", self.length_x)?;
        check_finite("map.length_y", self.length_y)?;
        check_finite("map.recentre_distance", self.recentre_distance)?;
        if !(0.005..=1.0).contains(&self.resolution) {
            return Err(Error::OutOfRange {
                field: "map.resolution",
                value: self.resolution,
                min: 0.005,
                max: 1.0,
            });
        }
        for (field, len) in [
            ("map.length_x", self.length_x),
            ("map.length_y", self.length_y),
        ] {
            let cells = (len / self.resolution).round();
            if !(4.0..=4096.0).contains(&cells) || len < 3.0 {
                return Err(Error::InvalidConfig {
                    field,
                    reason: "window must be >= 3 m long and hold 4..=4096 cells per side",
                });
            }
        }
        let half = 0.5 * self.length_x.min(self.length_y);
        if self.recentre_distance < 0.0 || self.recentre_distance > half - 1.5 {
            return Err(Error::OutOfRange {
                field: "map.recentre_distance",
                value: self.recentre_distance,
                min: 0.0,
                max: half - 1.5,
            });
        }
        Ok(())
    }
}

/// One map cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// Ground height, m (meaningful only when `known`).
    pub height: f64,
    /// Accumulated confidence (method-specific scale, >= 0).
    pub confidence: f64,
    /// Whether the cell has been observed.
    pub known: bool,
}

impl Cell {
    /// A cell never observed.
    pub const UNKNOWN: Cell = Cell {
        height: 0.0,
        confidence: 0.0,
        known: false,
    };
}

/// Global cell index: cell (ix, iy) covers `[ix r, (ix+1) r) x [iy r, (iy+1) r)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CellIndex {
    pub ix: i64,
    pub iy: i64,
}

/// An inclusive rectangle of global cell indices, already clipped to the window.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IndexRect {
    pub ix0: i64,
    pub ix1: i64,
    pub iy0: i64,
    pub iy1: i64,
}

impl IndexRect {
    /// Iterates the cells row by row (y outer, x inner); allocation-free.
    pub fn iter(&self) -> impl Iterator<Item = CellIndex> {
        let (ix0, ix1) = (self.ix0, self.ix1);
        (self.iy0..=self.iy1).flat_map(move |iy| (ix0..=ix1).map(move |ix| CellIndex { ix, iy }))
    }
}

/// The scrolling 2.5-D map.
#[derive(Debug, Clone)]
pub struct TerrainMap {
    resolution: f64,
    nx: usize,
    ny: usize,
    /// Global index of the window's lower-left cell.
    origin: CellIndex,
    recentre_cells: i64,
    cells: Vec<Cell>,
}

impl TerrainMap {
    /// Allocates the window (all cells unknown), centred on the world origin.
    pub fn new(cfg: &MapConfig) -> Result<Self> {
        cfg.validate()?;
        let nx = (cfg.length_x / cfg.resolution).round() as usize;
        let ny = (cfg.length_y / cfg.resolution).round() as usize;
        Ok(Self {
            resolution: cfg.resolution,
            nx,
            ny,
            origin: CellIndex {
                ix: -(nx as i64 / 2),
                iy: -(ny as i64 / 2),
            },
            recentre_cells: (cfg.recentre_distance / cfg.resolution).floor() as i64,
            cells: vec![Cell::UNKNOWN; nx * ny],
        })
    }

    /// Cell side, m.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Window size in cells, (nx along x, ny along y).
    pub fn shape(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// Global index of the window's lower-left cell.
    pub fn origin_index(&self) -> CellIndex {
        self.origin
    }

    /// World position of the window's lower-left corner, (x0, y0) m.
    pub fn origin(&self) -> (f64, f64) {
        (
            self.origin.ix as f64 * self.resolution,
            self.origin.iy as f64 * self.resolution,
        )
    }

    /// Global index of the cell containing (x, y); `None` for non-finite input.
    pub fn index_of(&self, x: f64, y: f64) -> Option<CellIndex> {
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
        Some(CellIndex {
            ix: (x / self.resolution).floor() as i64,
            iy: (y / self.resolution).floor() as i64,
        })
    }

    /// World xy of the centre of cell `idx`.
    pub fn centre_of(&self, idx: CellIndex) -> (f64, f64) {
        (
            (idx.ix as f64 + 0.5) * self.resolution,
            (idx.iy as f64 + 0.5) * self.resolution,
        )
    }

    /// Whether `idx` lies inside the current window.
    pub fn contains(&self, idx: CellIndex) -> bool {
        let dx = idx.ix - self.origin.ix;
        let dy = idx.iy - self.origin.iy;
        (0..self.nx as i64).contains(&dx) && (0..self.ny as i64).contains(&dy)
    }

    fn slot(&self, idx: CellIndex) -> Option<usize> {
        if !self.contains(idx) {
            return None;
        }
        let sx = idx.ix.rem_euclid(self.nx as i64) as usize;
        let sy = idx.iy.rem_euclid(self.ny as i64) as usize;
        Some(sy * self.nx + sx)
    }

    /// The cell `idx`, or `None` outside the window.
    pub fn get(&self, idx: CellIndex) -> Option<&Cell> {
        self.slot(idx).map(|s| &self.cells[s])
    }

    /// Mutable access to cell `idx`, or `None` outside the window.
    pub fn get_mut(&mut self, idx: CellIndex) -> Option<&mut Cell> {
        self.slot(idx).map(move |s| &mut self.cells[s])
    }

    /// Marks cell `idx` known with `height` and `confidence`; false (nothing written) outside the window.
    pub fn set(&mut self, idx: CellIndex, height: f64, confidence: f64) -> bool {
        match self.get_mut(idx) {
            Some(c) => {
                *c = Cell {
                    height,
                    confidence,
                    known: true,
                };
                true
            }
            None => false,
        }
    }

    /// The cell containing world (x, y), or `None` outside the window / for non-finite input.
    pub fn cell_at(&self, x: f64, y: f64) -> Option<Cell> {
        self.index_of(x, y).and_then(|i| self.get(i)).copied()
    }

    /// Height of the known cell containing (x, y); `None` when unknown, outside or non-finite.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        self.cell_at(x, y).filter(|c| c.known).map(|c| c.height)
    }

    /// Clears every cell to unknown (the window stays where it is).
    pub fn clear(&mut self) {
        self.cells.fill(Cell::UNKNOWN);
    }

    /// Number of known cells in the window.
    pub fn known_count(&self) -> usize {
        self.cells.iter().filter(|c| c.known).count()
    }

    /// Cells whose centres lie in the world rectangle [xmin, xmax] x [ymin, ymax], clipped to the
    /// window; `None` when the rectangle holds no cell centre of the window or is not finite.
    pub fn index_rect(&self, xmin: f64, ymin: f64, xmax: f64, ymax: f64) -> Option<IndexRect> {
        if !(xmin.is_finite() && ymin.is_finite() && xmax.is_finite() && ymax.is_finite()) {
            return None;
        }
        let r = self.resolution;
        // Centre (i+0.5) r >= xmin  <=>  i >= xmin/r - 0.5.
        let ix0 = ((xmin / r - 0.5).ceil() as i64).max(self.origin.ix);
        let ix1 = ((xmax / r - 0.5).floor() as i64).min(self.origin.ix + self.nx as i64 - 1);
        let iy0 = ((ymin / r - 0.5).ceil() as i64).max(self.origin.iy);
        let iy1 = ((ymax / r - 0.5).floor() as i64).min(self.origin.iy + self.ny as i64 - 1);
        (ix0 <= ix1 && iy0 <= iy1).then_some(IndexRect { ix0, ix1, iy0, iy1 })
    }

    /// Index rectangle of the cells within `radius` cells of `centre` (a square), clipped.
    pub fn index_square(&self, centre: CellIndex, radius: i64) -> Option<IndexRect> {
        let ix0 = (centre.ix - radius).max(self.origin.ix);
        let ix1 = (centre.ix + radius).min(self.origin.ix + self.nx as i64 - 1);
        let iy0 = (centre.iy - radius).max(self.origin.iy);
        let iy1 = (centre.iy + radius).min(self.origin.iy + self.ny as i64 - 1);
        (ix0 <= ix1 && iy0 <= iy1).then_some(IndexRect { ix0, ix1, iy0, iy1 })
    }

    /// Recentres the window on (x, y) when that point is more than `recentre_distance` from the
    /// window centre along x or y. Returns whether the window moved. Non-finite input is ignored.
    pub fn recentre(&mut self, x: f64, y: f64) -> bool {
        let Some(c) = self.index_of(x, y) else {
            return false;
        };
        let centre = CellIndex {
            ix: self.origin.ix + self.nx as i64 / 2,
            iy: self.origin.iy + self.ny as i64 / 2,
        };
        if (c.ix - centre.ix).abs() <= self.recentre_cells
            && (c.iy - centre.iy).abs() <= self.recentre_cells
        {
            return false;
        }
        self.move_origin(CellIndex {
            ix: c.ix - self.nx as i64 / 2,
            iy: c.iy - self.ny as i64 / 2,
        });
        true
    }

    /// Moves the window so that its lower-left cell is `new_origin`; cells that leave are cleared.
    pub fn move_origin(&mut self, new_origin: CellIndex) {
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        let sx = new_origin.ix - self.origin.ix;
        let sy = new_origin.iy - self.origin.iy;
        if sx.abs() >= nx || sy.abs() >= ny {
            self.clear();
        } else {
            // Entering columns reuse the slots of the leaving ones: clear those slot columns.
            let cols = if sx >= 0 {
                self.origin.ix + nx..new_origin.ix + nx
            } else {
                new_origin.ix..self.origin.ix
            };
            for ix in cols {
                let s = ix.rem_euclid(nx) as usize;
                for row in 0..self.ny {
                    self.cells[row * self.nx + s] = Cell::UNKNOWN;
                }
            }
            let rows = if sy >= 0 {
                self.origin.iy + ny..new_origin.iy + ny
            } else {
                new_origin.iy..self.origin.iy
            };
            for iy in rows {
                let s = iy.rem_euclid(ny) as usize;
                self.cells[s * self.nx..(s + 1) * self.nx].fill(Cell::UNKNOWN);
            }
        }
        self.origin = new_origin;
    }

    /// Copies the window into row-major (ny, nx) arrays (see the module doc): heights with NaN for
    /// unknown, confidence (0 for unknown) and the known flags. Allocation-free; each slice must
    /// hold nx*ny values.
    pub fn export(
        &self,
        heights: &mut [f64],
        confidence: &mut [f64],
        known: &mut [bool],
    ) -> Result<()> {
        let n = self.nx * self.ny;
        check_len("map.export.heights", heights.len(), n)?;
        check_len("map.export.confidence", confidence.len(), n)?;
        check_len("map.export.known", known.len(), n)?;
        for j in 0..self.ny {
            for i in 0..self.nx {
                let idx = CellIndex {
                    ix: self.origin.ix + i as i64,
                    iy: self.origin.iy + j as i64,
                };
                let c = self.get(idx).copied().unwrap_or(Cell::UNKNOWN);
                let k = j * self.nx + i;
                heights[k] = if c.known { c.height } else { f64::NAN };
                confidence[k] = c.confidence;
                known[k] = c.known;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(res: f64) -> TerrainMap {
        TerrainMap::new(&MapConfig {
            resolution: res,
            ..MapConfig::default()
        })
        .unwrap()
    }

    #[test]
    fn resolutions_give_expected_cell_counts() {
        for (res, n) in [(0.2, 40), (0.1, 80), (0.05, 160)] {
            assert_eq!(map(res).shape(), (n, n));
        }
    }

    #[test]
    fn query_by_world_position_returns_the_written_cell() {
        let mut m = map(0.05);
        let idx = m.index_of(1.23, -0.51).unwrap();
        assert_eq!(idx, CellIndex { ix: 24, iy: -11 });
        assert!(m.set(idx, 0.4, 1.0));
        assert_eq!(m.height_at(1.249, -0.501), Some(0.4));
        assert_eq!(m.height_at(1.251, -0.501), None);
        assert_eq!(m.height_at(f64::NAN, 0.0), None);
        let (cx, cy) = m.centre_of(idx);
        assert!((cx - 1.225).abs() < 1e-12 && (cy + 0.525).abs() < 1e-12);
    }

    #[test]
    fn points_outside_the_window_are_none_not_a_panic() {
        let mut m = map(0.1);
        assert_eq!(m.height_at(100.0, 0.0), None);
        let far = m.index_of(-50.0, 30.0).unwrap();
        assert!(!m.set(far, 1.0, 1.0));
        assert!(m.get(far).is_none());
    }

    #[test]
    fn index_rect_selects_cells_whose_centres_lie_inside() {
        let m = map(0.1);
        let r = m.index_rect(0.0, 0.0, 0.3, 0.1).unwrap();
        // Centres 0.05, 0.15, 0.25 in x; 0.05 in y.
        assert_eq!(
            r,
            IndexRect {
                ix0: 0,
                ix1: 2,
                iy0: 0,
                iy1: 0
            }
        );
        assert_eq!(r.iter().count(), 3);
        assert!(m.index_rect(0.01, 0.01, 0.04, 0.04).is_none());
        // Clipped at the window edge.
        let r = m.index_rect(-100.0, -100.0, 100.0, 100.0).unwrap();
        assert_eq!(r.iter().count(), 80 * 80);
    }

    #[test]
    fn scrolling_keeps_overlap_and_clears_cells_that_left() {
        let mut m = map(0.1);
        let keep = m.index_of(0.5, 0.5).unwrap();
        let lost = m.index_of(-3.5, 0.5).unwrap();
        m.set(keep, 0.1, 1.0);
        m.set(lost, 0.2, 1.0);
        assert!(m.recentre(2.0, 0.0));
        assert_eq!(m.height_at(0.5, 0.5), Some(0.1));
        assert_eq!(m.height_at(-3.5, 0.5), None);
        // The slot that held `lost` now holds a new cell on the +x side, which must be unknown.
        let entered = CellIndex {
            ix: lost.ix + 80,
            iy: lost.iy,
        };
        assert!(m.contains(entered));
        assert!(!m.get(entered).unwrap().known);
        // Small moves do not scroll.
        assert!(!m.recentre(2.5, 0.5));
    }

    #[test]
    fn walking_100_m_in_one_direction_never_grows_or_panics() {
        let mut m = map(0.05);
        let mut x = 0.0;
        while x < 100.0 {
            m.recentre(x, 0.3 * x);
            let idx = m.index_of(x, 0.3 * x).unwrap();
            assert!(m.set(idx, 0.01 * x, 1.0));
            x += 0.01;
        }
        assert_eq!(m.shape(), (160, 160));
        assert_eq!(m.cells.len(), 160 * 160);
        // Recent footprints remain, old ones were dropped with the window.
        assert!((m.height_at(99.99, 29.997).unwrap() - 0.9999).abs() < 1e-9);
        assert_eq!(m.height_at(50.0, 15.0), None);
        // Every known cell is inside the window and no more than the window's diagonal of
        // the path can be known.
        assert!(m.known_count() <= 2 * 160);
    }

    #[test]
    fn export_is_row_major_y_rows_with_nan_unknown() {
        let mut m = map(0.2);
        m.recentre(5.0, -2.0);
        let (x0, y0) = m.origin();
        let idx = m.index_of(x0 + 0.3, y0 + 0.5).unwrap(); // column 1, row 2
        m.set(idx, 0.7, 2.0);
        let n = 40 * 40;
        let (mut h, mut c, mut k) = (vec![0.0; n], vec![0.0; n], vec![false; n]);
        m.export(&mut h, &mut c, &mut k).unwrap();
        assert_eq!(h[2 * 40 + 1], 0.7);
        assert_eq!(c[2 * 40 + 1], 2.0);
        assert!(k[2 * 40 + 1]);
        assert_eq!(k.iter().filter(|&&b| b).count(), 1);
        assert!(h[0].is_nan());
        let e = m.export(&mut h[..10], &mut c, &mut k).unwrap_err();
        assert!(e.to_string().contains("map.export.heights"));
    }

    #[test]
    fn bad_config_names_the_field() {
        let e = TerrainMap::new(&MapConfig {
            resolution: 0.0,
            ..MapConfig::default()
        })
        .unwrap_err();
        assert!(e.to_string().contains("map.resolution"));
        let e = TerrainMap::new(&MapConfig {
            recentre_distance: 3.5,
            ..MapConfig::default()
        })
        .unwrap_err();
        assert!(e.to_string().contains("map.recentre_distance"));
    }
}
