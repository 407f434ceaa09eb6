//! The site: the workspace's size and the maps' scale.
//!
//! The thesis works on a 0.5 m square seen as 128 × 128 pixels of 1/256 m,
//! with rocks seen as 32 × 32 pixels (0.125 m) and heights up to 0.375 m.
//! A real site is larger and its stones heavier: [`Site`] holds the scale,
//! and [`Site::THESIS`] is the thesis's, whose every derived length equals
//! the constants of [`super::observe`] bit for bit.
//!
//! Every length the environment derives scales with the object map's side
//! s = object_pixels · pixel: the goal's height is max_z − s, the spawn
//! height max_z + s, and the AD metric's translation scale s. A site whose
//! lengths are all k times the thesis's (with stones k times larger) sees the
//! same maps in pixels, k times higher, and makes the same decisions.

use super::observe::{
    object_map_in, placing_height_in, placing_position_in, Grid, OverheadRaster, PlacedMesh, MAX_Z,
    OBJECT_PIXELS, OBJECT_SAMPLE_OFFSET, OVERHEAD_PIXELS, OVERHEAD_SAMPLE_OFFSET, PIXEL_SIZE,
};
use crate::rock::TriMesh;

/// A site's scale: the overhead map's pixel size and extent, the object
/// map's side and the highest observable height. The overhead map's corner
/// is the world origin; rows run along x, columns along y.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Site {
    /// Pixel side of every map, m.
    pub pixel: f64,
    /// Overhead-map rows (along x): the site is `rows · pixel` m long in x.
    pub rows: usize,
    /// Overhead-map columns (along y): the site is `cols · pixel` m wide in y.
    pub cols: usize,
    /// Object-map side, px: the largest stone footprint the maps see is
    /// `object_pixels · pixel` m across (larger stones are clipped).
    pub object_pixels: usize,
    /// Highest observable height, m (maps clip to it).
    pub max_z: f64,
}

/// Why a site cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SiteError {
    /// A length that is not finite and positive.
    #[error("the site's {what} must be finite and > 0 m, got {value}")]
    Length {
        /// Which length.
        what: &'static str,
        /// The value given, m.
        value: f64,
    },
    /// An object map with no pixel, or one larger than the overhead map.
    #[error(
        "an object map of {object} px does not fit an overhead map of {rows} × {cols} px \
         (it needs 1 ≤ object ≤ rows, cols)"
    )]
    Pixels {
        /// Object-map side, px.
        object: usize,
        /// Overhead rows.
        rows: usize,
        /// Overhead columns.
        cols: usize,
    },
    /// More pixels than the maps are meant to hold.
    #[error(
        "a site of {rows} × {cols} px is larger than {MAX_SITE_PIXELS} pixels: use larger pixels"
    )]
    TooLarge {
        /// Overhead rows.
        rows: usize,
        /// Overhead columns.
        cols: usize,
    },
}

/// The most overhead-map pixels a site may have (4096², 64 MiB of f32 per map).
pub const MAX_SITE_PIXELS: usize = 4096 * 4096;

impl Default for Site {
    fn default() -> Self {
        Site::THESIS
    }
}

impl Site {
    /// The thesis's site: 128 × 128 px of 1/256 m, a 32 px object map, heights to 0.375 m.
    pub const THESIS: Site = Site {
        pixel: PIXEL_SIZE,
        rows: OVERHEAD_PIXELS,
        cols: OVERHEAD_PIXELS,
        object_pixels: OBJECT_PIXELS,
        max_z: MAX_Z,
    };

    /// A site `width` × `depth` m (x × y), whose maps see stones up to
    /// `stone` m across with `object_pixels` px: the pixel is
    /// `stone / object_pixels`, the overhead map the site's extent rounded
    /// up to whole pixels, and heights reach three stone sizes (the thesis's
    /// 0.375 m over 0.125 m stones).
    pub fn for_stones(
        width: f64,
        depth: f64,
        stone: f64,
        object_pixels: usize,
    ) -> Result<Site, SiteError> {
        for (what, value) in [("width", width), ("depth", depth), ("stone size", stone)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(SiteError::Length { what, value });
            }
        }
        let pixel = stone / object_pixels.max(1) as f64;
        let site = Site {
            pixel,
            rows: (width / pixel).ceil() as usize,
            cols: (depth / pixel).ceil() as usize,
            object_pixels,
            max_z: 3.0 * stone,
        };
        site.check()?;
        Ok(site)
    }

    /// The thesis's site with every length times `factor` (the same pixel counts).
    pub fn scaled(factor: f64) -> Site {
        Site {
            pixel: PIXEL_SIZE * factor,
            max_z: MAX_Z * factor,
            ..Site::THESIS
        }
    }

    /// Checks that the site can be observed: positive finite lengths and
    /// an object map that fits the overhead map.
    pub fn check(&self) -> Result<(), SiteError> {
        for (what, value) in [("pixel", self.pixel), ("max_z", self.max_z)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(SiteError::Length { what, value });
            }
        }
        if self.object_pixels == 0
            || self.object_pixels > self.rows
            || self.object_pixels > self.cols
        {
            return Err(SiteError::Pixels {
                object: self.object_pixels,
                rows: self.rows,
                cols: self.cols,
            });
        }
        if self.max_z <= self.object_side() {
            return Err(SiteError::Length {
                what: "max_z minus the object map's side (the goal's height)",
                value: self.goal_z(),
            });
        }
        if self.rows.saturating_mul(self.cols) > MAX_SITE_PIXELS {
            return Err(SiteError::TooLarge {
                rows: self.rows,
                cols: self.cols,
            });
        }
        Ok(())
    }

    /// The site's extent along x, m.
    pub fn width(&self) -> f64 {
        self.rows as f64 * self.pixel
    }

    /// The site's extent along y, m.
    pub fn depth(&self) -> f64 {
        self.cols as f64 * self.pixel
    }

    /// Half the object map's side, m: the object map's centre is the rock's
    /// mesh origin, and the placing formula's offset.
    pub fn object_half(&self) -> f64 {
        self.object_pixels as f64 * self.pixel / 2.0
    }

    /// The object map's side, m: the length every derived height and the
    /// AD metric's translation scale are measured in.
    pub fn object_side(&self) -> f64 {
        self.object_pixels as f64 * self.pixel
    }

    /// The goal's height, m: max_z − the object map's side (0.25 m in the thesis).
    pub fn goal_z(&self) -> f64 {
        self.max_z - self.object_side()
    }

    /// Where a new rock waits before it is placed (mesh frame, identity
    /// orientation): (0, 0, max_z + the object map's side), 0.5 m in the thesis.
    pub fn spawn_position(&self) -> [f64; 3] {
        [0.0, 0.0, self.max_z + self.object_side()]
    }

    /// Action rows: placements (i, j) with i < rows − object + 1.
    pub fn action_rows(&self) -> usize {
        self.rows + 1 - self.object_pixels
    }

    /// Action columns: placements (i, j) with j < cols − object + 1.
    pub fn action_cols(&self) -> usize {
        self.cols + 1 - self.object_pixels
    }

    /// Actions in all: action rows × action columns (9 409 in the thesis).
    pub fn actions(&self) -> usize {
        self.action_rows() * self.action_cols()
    }

    /// The flat index of placement (i, j): i · action columns + j.
    pub fn flat(&self, i: usize, j: usize) -> usize {
        i * self.action_cols() + j
    }

    /// The overhead map's grid: corner at the world origin, sampled where
    /// the original's renderer samples ([`OVERHEAD_SAMPLE_OFFSET`]).
    pub fn overhead_grid(&self) -> Grid {
        Grid {
            origin: [0.0, 0.0],
            pixel: self.pixel,
            rows: self.rows,
            cols: self.cols,
            offset: OVERHEAD_SAMPLE_OFFSET,
        }
    }

    /// The object map's grid: centred on the mesh frame's origin, sampled
    /// at the original's points ([`OBJECT_SAMPLE_OFFSET`]).
    pub fn object_grid(&self) -> Grid {
        let h = self.object_half();
        Grid {
            origin: [-h, -h],
            pixel: self.pixel,
            rows: self.object_pixels,
            cols: self.object_pixels,
            offset: OBJECT_SAMPLE_OFFSET,
        }
    }

    /// The pixel (row, column) holding world point (x, y), m; may lie off the map.
    pub fn pixel_of(&self, x: f64, y: f64) -> (i64, i64) {
        (
            (x / self.pixel).floor() as i64,
            (y / self.pixel).floor() as i64,
        )
    }

    /// The object map of `mesh` on this site's object grid
    /// ([`super::observe::object_map`] at the thesis's): `object_pixels`²
    /// values, pixel (k, l) holding `object_half − z_bottom` m, 0 where uncovered.
    pub fn object_map(&self, mesh: &TriMesh) -> Vec<f64> {
        object_map_in(mesh, &self.object_grid())
    }

    /// [`super::observe::placing_height_on_ground`] on this site.
    pub fn placing_height_on_ground(&self, object: &[f64]) -> Option<f64> {
        placing_height_in(object, self.object_half())
    }

    /// The placing formula on this site ([`super::observe::placing_position`]
    /// at the thesis's): the centre-of-mass position that lays `object` onto
    /// `overhead` at action (i, j); `None` off the action grid or when the
    /// object map covers no pixel.
    pub fn placing_position(
        &self,
        overhead: &[f64],
        object: &[f64],
        i: usize,
        j: usize,
    ) -> Option<[f64; 3]> {
        placing_position_in(
            &self.overhead_grid(),
            overhead,
            object,
            self.object_pixels,
            i,
            j,
        )
    }

    /// The overhead map of `rocks` on this site: rows × cols px, heights
    /// clipped to [0, max_z].
    pub fn overhead_map(&self, rocks: &[PlacedMesh]) -> Vec<f64> {
        self.raster().map(rocks)
    }

    /// An incremental raster of this site's overhead map.
    pub fn raster(&self) -> OverheadRaster {
        OverheadRaster::new(self.overhead_grid(), self.max_z)
    }

    /// True when (x, y), m, lies on the site: 0 ≤ x < width, 0 ≤ y < depth.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        (0.0..self.width()).contains(&x) && (0.0..self.depth()).contains(&y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::goal::GOAL_Z;
    use crate::env::observe::{ACTION_SIDE, OBJECT_HALF_SIZE, OVERHEAD_GRID};
    use crate::env::Action;
    use crate::env::SPAWN_POSITION;

    #[test]
    fn the_thesis_site_derives_the_thesis_constants_exactly() {
        let s = Site::THESIS;
        assert_eq!(s.object_half(), OBJECT_HALF_SIZE);
        assert_eq!(s.goal_z(), GOAL_Z);
        assert_eq!(s.spawn_position(), SPAWN_POSITION);
        assert_eq!(s.object_side(), crate::env::metrics::DISCOUNT_DISTANCE);
        assert_eq!(
            (s.action_rows(), s.action_cols()),
            (ACTION_SIDE, ACTION_SIDE)
        );
        assert_eq!(s.overhead_grid(), OVERHEAD_GRID);
        assert_eq!(s.width(), 0.5);
        for a in [0, 96, 97, 9408, 9409] {
            assert_eq!(s.action_pixel(Action::Flat(a)), Action::Flat(a).pixel());
        }
    }

    #[test]
    fn sites_are_checked() {
        let s = Site::for_stones(1.7, 0.8, 0.5, 32).unwrap();
        assert_eq!(s.pixel, 0.5 / 32.0);
        assert_eq!((s.rows, s.cols), (109, 52));
        assert_eq!(s.action_pixel(Action::Flat(78 * 21 - 1)), Some((77, 20)));
        assert_eq!(s.action_pixel(Action::Pixel(77, 21)), None);
        assert!(matches!(
            Site::for_stones(0.2, 0.8, 0.5, 32),
            Err(SiteError::Pixels { .. })
        ));
        assert!(matches!(
            Site::for_stones(f64::NAN, 0.8, 0.5, 32),
            Err(SiteError::Length { what: "width", .. })
        ));
        assert!(matches!(
            Site::for_stones(100.0, 100.0, 0.01, 32),
            Err(SiteError::TooLarge { .. })
        ));
    }
}
