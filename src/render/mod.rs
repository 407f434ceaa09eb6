//! Pictures for people: elevation maps as colour images, the goal's
//! outline, and a shaded top view of the structure, written as PNG.
//!
//! Images are row-major RGB with row 0 at the top. A map's row i runs along
//! x and column j along y (the observation layout), so a map picture shows
//! x downwards and y to the right, the way the arrays print.

use crate::env::goal::Goal;
use crate::env::observe::{raise_to_top, rasterize, Grid, PlacedMesh, Surface, OVERHEAD_PIXELS};
use crate::env::Site;
use crate::rock::FileError;
use std::path::Path;

pub mod glb;

/// An 8-bit RGB image, row-major, row 0 at the top.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// `width · height` RGB triples.
    pub rgb: Vec<[u8; 3]>,
}

impl Image {
    /// A `width × height` image of one colour.
    pub fn filled(width: usize, height: usize, colour: [u8; 3]) -> Image {
        Image {
            width,
            height,
            rgb: vec![colour; width * height],
        }
    }

    /// The pixel at (row, col).
    pub fn get(&self, row: usize, col: usize) -> [u8; 3] {
        self.rgb[row * self.width + col]
    }

    fn set(&mut self, row: usize, col: usize, c: [u8; 3]) {
        self.rgb[row * self.width + col] = c;
    }

    /// Writes a PNG to `path` through a temporary file and a rename, so a
    /// failed write leaves no half-written picture.
    pub fn write_png(&self, path: &Path) -> Result<(), FileError> {
        let encode = || -> Result<Vec<u8>, png::EncodingError> {
            let mut bytes = Vec::new();
            let mut enc = png::Encoder::new(&mut bytes, self.width as u32, self.height as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc.write_header()?;
            let flat: Vec<u8> = self.rgb.iter().flatten().copied().collect();
            w.write_image_data(&flat)?;
            w.finish()?;
            Ok(bytes)
        };
        let bytes = encode().map_err(|e| FileError {
            path: path.to_path_buf(),
            line: None,
            message: format!("cannot encode PNG: {e}"),
            io: None,
        })?;
        crate::rock::write_atomic(path, &bytes)
    }
}

/// A perceptually ordered colour for `t` ∈ [0, 1] (dark blue → green →
/// yellow, close to matplotlib's viridis), so heights read at a glance.
pub fn colormap(t: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as f64;
    let mix = |c: usize| (STOPS[k][c] * (1.0 - f) + STOPS[k + 1][c] * f).round() as u8;
    [mix(0), mix(1), mix(2)]
}

/// A map (row-major, `rows × cols`, m) coloured by height from 0 to `max`
/// (m), each map pixel drawn as a `scale × scale` block.
pub fn map_image(map: &[f64], rows: usize, cols: usize, max: f64, scale: usize) -> Image {
    assert_eq!(map.len(), rows * cols, "map size");
    let mut img = Image::filled(cols * scale, rows * scale, [0, 0, 0]);
    for i in 0..rows * scale {
        for j in 0..cols * scale {
            let z = map[(i / scale) * cols + j / scale];
            img.set(i, j, colormap(z / max));
        }
    }
    img
}

/// Colour of the goal's outline.
pub const GOAL_COLOUR: [u8; 3] = [230, 40, 40];

/// Draws the outline of `goal` on an image made from a map of the goal's
/// size at `scale` (half a map pixel wide, at least one image pixel).
pub fn draw_goal_outline(img: &mut Image, goal: &Goal, scale: usize) {
    outline(img, goal, scale as f64, scale.max(2) / 2);
}

/// Draws `goal`'s border, `width` image pixels wide inside the rectangle,
/// with map pixel u at image row round(u·scale).
fn outline(img: &mut Image, goal: &Goal, scale: f64, width: usize) {
    let to = |u: usize, n: usize| ((u as f64 * scale).round() as usize).min(n);
    let (r0, r1) = (to(goal.u0, img.height), to(goal.u1, img.height));
    let (c0, c1) = (to(goal.v0, img.width), to(goal.v1, img.width));
    if r1 <= r0 + width || c1 <= c0 + width {
        return;
    }
    for i in r0..r1 {
        for j in c0..c1 {
            if i < r0 + width || i + width >= r1 || j < c0 + width || j + width >= c1 {
                img.set(i, j, GOAL_COLOUR);
            }
        }
    }
}

/// Height (m) drawn brightest in the map pictures: two rock radii, so a
/// single layer of rocks reads mid-scale and higher layers saturate.
pub const PICTURE_MAX_Z: f64 = 0.125;

/// The overhead map coloured by height (0 to [`PICTURE_MAX_Z`]) with the
/// goal's outline, each map pixel `scale × scale`.
pub fn overhead_picture(overhead: &[f64], goal: &Goal, scale: usize) -> Image {
    let mut img = map_image(
        overhead,
        OVERHEAD_PIXELS,
        OVERHEAD_PIXELS,
        PICTURE_MAX_Z,
        scale,
    );
    draw_goal_outline(&mut img, goal, scale);
    img
}

/// [`overhead_picture`] of a map of `site` (rows × cols), coloured from 0 to
/// the site's object-map side (the thesis's [`PICTURE_MAX_Z`]).
pub fn overhead_picture_on(site: &Site, overhead: &[f64], goal: &Goal, scale: usize) -> Image {
    let mut img = map_image(overhead, site.rows, site.cols, site.object_side(), scale);
    draw_goal_outline(&mut img, goal, scale);
    img
}

/// Palette of rock tints for the top view: warm and cool greys, so
/// neighbouring rocks can be told apart.
/// The owner mark of a pixel where the scanned ground is the top surface.
const GROUND: usize = usize::MAX - 1;
/// The scanned ground's colour before lighting: earth.
const GROUND_TINT: [f64; 3] = [0.66, 0.58, 0.45];

const ROCK_TINTS: [[f64; 3]; 6] = [
    [0.78, 0.74, 0.68],
    [0.66, 0.68, 0.72],
    [0.74, 0.70, 0.60],
    [0.62, 0.62, 0.60],
    [0.80, 0.77, 0.74],
    [0.58, 0.61, 0.64],
];

/// A shaded top view of the structure over the overhead map's square
/// (0.5 m × 0.5 m), `px` pixels a side: each rock tinted, lit by a lamp to
/// the north-west (Lambert shading of the surface's slope), the ground a
/// flat green-grey, and the goal outlined. Row 0 is x = 0, as in the maps.
pub fn top_view(scene: &[PlacedMesh], goal: &Goal, px: usize) -> Image {
    top_view_on(
        &Site::THESIS,
        scene,
        goal,
        px as f64 / OVERHEAD_PIXELS as f64,
    )
}

/// [`top_view`] of `site`: `scale` picture pixels per map pixel (the
/// picture is ⌈rows·scale⌉ × ⌈cols·scale⌉, at least 1 × 1).
pub fn top_view_on(site: &Site, scene: &[PlacedMesh], goal: &Goal, scale: f64) -> Image {
    top_view_over(site, None, scene, goal, scale)
}

/// [`top_view_on`] over a scanned `ground` (world frame, m): where no rock
/// covers it, the ground is drawn as shaded height, lit as the rocks are and
/// darker where lower.
pub fn top_view_over(
    site: &Site,
    ground: Option<&crate::rock::TriMesh>,
    scene: &[PlacedMesh],
    goal: &Goal,
    scale: f64,
) -> Image {
    let rows = ((site.rows as f64 * scale).round() as usize).max(1);
    let cols = ((site.cols as f64 * scale).round() as usize).max(1);
    let pixel = site.width() / rows as f64;
    let grid = Grid {
        origin: [0.0, 0.0],
        pixel,
        rows,
        cols,
        offset: [0.5, 0.5],
    };
    // The height of the highest surface and what it belongs to: a rock's
    // index, GROUND, or nothing (the flat ground at z = 0).
    let mut height = vec![0.0f64; rows * cols];
    let mut owner = vec![usize::MAX; rows * cols];
    let mut ground_top = 0.0f64;
    if let Some(g) = ground {
        let top = rasterize(&g.vertices, &g.triangles, &grid, Surface::Top);
        for ((h, o), z) in height.iter_mut().zip(&mut owner).zip(top) {
            if let Some(z) = z.filter(|z| *z > 0.0) {
                (*h, *o) = (z, GROUND);
                ground_top = ground_top.max(z);
            }
        }
    }
    let mut layer = vec![0.0f64; rows * cols];
    for (k, rock) in scene.iter().enumerate() {
        layer.iter_mut().for_each(|z| *z = 0.0);
        raise_to_top(
            &mut layer,
            &rock.world_vertices(),
            &rock.mesh.triangles,
            &grid,
            f64::INFINITY,
        );
        for ((h, o), &z) in height.iter_mut().zip(&mut owner).zip(&layer) {
            if z > *h {
                *h = z;
                *o = k;
            }
        }
    }
    let light = nalgebra::Vector3::new(-0.5, -0.4, 0.77).normalize();
    let mut img = Image::filled(cols, rows, [0, 0, 0]);
    let at = |i: usize, j: usize| height[i.min(rows - 1) * cols + j.min(cols - 1)];
    for i in 0..rows {
        for j in 0..cols {
            let k = owner[i * cols + j];
            let lit = || {
                let dzdx = (at(i + 1, j) - at(i.saturating_sub(1), j)) / (2.0 * pixel);
                let dzdy = (at(i, j + 1) - at(i, j.saturating_sub(1))) / (2.0 * pixel);
                let n = nalgebra::Vector3::new(-dzdx, -dzdy, 1.0).normalize();
                0.35 + 0.65 * n.dot(&light).max(0.0)
            };
            let colour = if k == usize::MAX {
                [0.55, 0.60, 0.52]
            } else if k == GROUND {
                // Lower ground darker: the scan's relief reads at a glance.
                let lift = 0.55 + 0.45 * (height[i * cols + j] / ground_top.max(1e-9)).min(1.0);
                GROUND_TINT.map(|c| c * lit() * lift)
            } else {
                // Higher rocks slightly brighter, so layers separate.
                let lift = 0.85 + 0.15 * (height[i * cols + j] / site.max_z).min(1.0);
                ROCK_TINTS[k % ROCK_TINTS.len()].map(|c| c * lit() * lift)
            };
            img.set(
                i,
                j,
                colour.map(|c| (c * 255.0).round().clamp(0.0, 255.0) as u8),
            );
        }
    }
    // The goal outline, scaled from map pixels.
    outline(&mut img, goal, rows as f64 / site.rows as f64, 2);
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colormap_runs_from_dark_to_bright_and_clamps() {
        let lum = |c: [u8; 3]| c.iter().map(|&x| f64::from(x)).sum::<f64>();
        assert_eq!(colormap(0.0), [68, 1, 84]);
        assert_eq!(colormap(1.0), [253, 231, 37]);
        assert_eq!(colormap(-1.0), colormap(0.0));
        assert_eq!(colormap(f64::NAN), colormap(0.0));
        assert!(lum(colormap(0.25)) < lum(colormap(0.75)));
    }

    #[test]
    fn map_image_scales_pixels_and_goal_outline_marks_the_border() {
        let mut map = vec![0.0; 4 * 4];
        map[5] = 1.0; // row 1, col 1
        let img = map_image(&map, 4, 4, 1.0, 3);
        assert_eq!((img.width, img.height), (12, 12));
        assert_eq!(img.get(4, 4), colormap(1.0));
        assert_eq!(img.get(0, 0), colormap(0.0));
        let goal = Goal {
            u0: 1,
            v0: 1,
            u1: 3,
            v1: 3,
            rows: 4,
            cols: 4,
        };
        let mut img = map_image(&map, 4, 4, 1.0, 3);
        draw_goal_outline(&mut img, &goal, 3);
        assert_eq!(img.get(3, 3), GOAL_COLOUR);
        assert_eq!(img.get(8, 5), GOAL_COLOUR);
        assert_eq!(img.get(6, 6), colormap(0.0), "inside stays");
        assert_eq!(img.get(0, 0), colormap(0.0), "outside stays");
    }
}
