//! Elevation maps made by rasterising rock meshes directly (a z-buffer over
//! triangles; no camera, no GPU).
//!
//! # Pixel rule
//! Pixel (i, j) of a map is sampled at one point, x = x0 + (i + s_x)·p,
//! y = y0 + (j + s_y)·p, with rows i along x and columns j along y, and
//! (s_x, s_y) a fixed sample offset in pixels. A triangle covers a pixel when
//! the sample point lies inside its xy projection or on its boundary; the map
//! keeps the highest (overhead) or lowest (bottom view) surface point over
//! each covered sample point.
//!
//! The original renders with PyBullet's TinyRenderer, which samples each
//! pixel at an integer screen coordinate, i.e. at a pixel corner, not its
//! centre. After PyBullet's row flip (and the object map's column flip) the
//! object map samples at (i + 1, j + 1)·p from its corner. Using the same
//! points ([`OBJECT_SAMPLE_OFFSET`]) matches the recorded object maps to a
//! mean of about 3e-5 m; sampling at pixel centres instead shifts the map by
//! half a pixel and misses them by about 1.4e-3 m on sloped surfaces.

use crate::rock::TriMesh;

/// Pixel size of the thesis's maps, m (0.125 m / 32 px).
pub const PIXEL_SIZE: f64 = 0.125 / 32.0;
/// Side of the object map, px.
pub const OBJECT_PIXELS: usize = 32;
/// Half the side of the object map, m: the object map's centre is the rock's centre of mass.
pub const OBJECT_HALF_SIZE: f64 = OBJECT_PIXELS as f64 * PIXEL_SIZE / 2.0;
/// Sample offset of the object map, px: where the original's renderer samples.
pub const OBJECT_SAMPLE_OFFSET: [f64; 2] = [1.0, 1.0];
/// Sample offset of a pixel centre, px.
pub const CENTRE_SAMPLE_OFFSET: [f64; 2] = [0.5, 0.5];
/// Object-map values at or below this (m) count as "not covered" in the placing formula.
pub const COVER_THRESHOLD: f64 = 1e-4;

/// Which surface a rasterisation keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Surface {
    /// The highest point over each pixel (the view from above).
    Top,
    /// The lowest point under each pixel (the view from below).
    Bottom,
}

/// A regular grid of sample points: `rows × cols` square pixels of side
/// `pixel` (m), corner at `origin` (m), sampled at `origin + (i + offset)·pixel`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// World (x, y) of the corner of pixel (0, 0), m.
    pub origin: [f64; 2],
    /// Pixel side, m.
    pub pixel: f64,
    /// Rows (along x).
    pub rows: usize,
    /// Columns (along y).
    pub cols: usize,
    /// Sample point inside each pixel, in pixels from its low corner.
    pub offset: [f64; 2],
}

/// Rasterises triangles (world coordinates, m) onto `grid`. Uncovered
/// pixels are `None`; row-major, rows along x.
pub fn rasterize(
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
    grid: &Grid,
    surface: Surface,
) -> Vec<Option<f64>> {
    let mut out: Vec<Option<f64>> = vec![None; grid.rows * grid.cols];
    raster_core(vertices, triangles, grid, None, |k, z| {
        let cell = &mut out[k];
        *cell = Some(match (*cell, surface) {
            (None, _) => z,
            (Some(o), Surface::Top) => o.max(z),
            (Some(o), Surface::Bottom) => o.min(z),
        });
    });
    out
}

/// Raises `map` (row-major over `grid`, m) to the top surface of a closed
/// mesh with outward triangles, clipped to `max_z`. Only upward-facing
/// triangles are drawn: on a closed outward mesh they hold every top point.
pub fn raise_to_top(
    map: &mut [f64],
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
    grid: &Grid,
    max_z: f64,
) {
    raster_core(vertices, triangles, grid, Some(true), |k, z| {
        let cell = &mut map[k];
        *cell = cell.max(z.min(max_z));
    });
}

/// The shared scan: calls `put(index, z)` for every sample point inside a
/// triangle's xy projection (boundary included), with z interpolated there.
/// `upward`: Some(true) draws only counter-clockwise (seen from above)
/// triangles, Some(false) only clockwise ones, None all.
fn raster_core(
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
    grid: &Grid,
    upward: Option<bool>,
    mut put: impl FnMut(usize, f64),
) {
    let Grid {
        rows, cols, pixel, ..
    } = *grid;
    let origin = [
        grid.origin[0] + grid.offset[0] * pixel,
        grid.origin[1] + grid.offset[1] * pixel,
    ];
    for t in triangles {
        let [a, b, c] = t.map(|i| vertices[i as usize]);
        // Signed double area in xy; zero-area (vertical) triangles hold no surface point
        // that the neighbouring faces do not also give.
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
        if area == 0.0 || upward.is_some_and(|up| (area > 0.0) != up) {
            continue;
        }
        let xmin = a[0].min(b[0]).min(c[0]);
        let xmax = a[0].max(b[0]).max(c[0]);
        let ymin = a[1].min(b[1]).min(c[1]);
        let ymax = a[1].max(b[1]).max(c[1]);
        // Sample points i·p + origin within [xmin, xmax] (origin includes the offset).
        let i0 = ((xmin - origin[0]) / pixel).ceil().max(0.0) as usize;
        let i1 = ((xmax - origin[0]) / pixel).floor();
        let j0 = ((ymin - origin[1]) / pixel).ceil().max(0.0) as usize;
        let j1 = ((ymax - origin[1]) / pixel).floor();
        if i1 < 0.0 || j1 < 0.0 {
            continue;
        }
        let i1 = (i1 as usize).min(rows.saturating_sub(1));
        let j1 = (j1 as usize).min(cols.saturating_sub(1));
        let sign = area.signum();
        let edges = [(b, c), (c, a), (a, b)];
        for i in i0..=i1 {
            let x = origin[0] + i as f64 * pixel;
            // Scanline: on this row each edge function is linear in y,
            // w(y) = (p[0] − x)(q[1] − y) − (q[0] − x)(p[1] − y), so the inside
            // is an interval. It only narrows the columns tried (widened by
            // one pixel against rounding); the exact test below decides.
            let (mut lo, mut hi) = (j0 as f64, j1 as f64);
            for (p, q) in edges {
                let alpha = (p[0] - x) * q[1] - (q[0] - x) * p[1];
                let beta = (q[0] - x) - (p[0] - x);
                let (alpha, beta) = (alpha * sign, beta * sign);
                if beta > 0.0 {
                    lo = lo.max(((-alpha / beta - origin[1]) / pixel).floor() - 1.0);
                } else if beta < 0.0 {
                    hi = hi.min(((-alpha / beta - origin[1]) / pixel).ceil() + 1.0);
                }
            }
            if lo > hi {
                continue;
            }
            for j in lo as usize..=hi as usize {
                let y = origin[1] + j as f64 * pixel;
                let w0 = (b[0] - x) * (c[1] - y) - (c[0] - x) * (b[1] - y);
                let w1 = (c[0] - x) * (a[1] - y) - (a[0] - x) * (c[1] - y);
                let w2 = (a[0] - x) * (b[1] - y) - (b[0] - x) * (a[1] - y);
                let inside = if area > 0.0 {
                    w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0
                } else {
                    w0 <= 0.0 && w1 <= 0.0 && w2 <= 0.0
                };
                if inside {
                    put(i * cols + j, (w0 * a[2] + w1 * b[2] + w2 * c[2]) / area);
                }
            }
        }
    }
}

/// The object map: the rock seen from below at its spawn pose (identity
/// orientation), 32 × 32 px, row-major with rows along x, sampled at the
/// original's points ([`OBJECT_SAMPLE_OFFSET`]).
///
/// As in the original, the map is centred on the mesh frame's origin (the
/// URDF link frame that `loadURDF` spawns), not on the centre of mass, and
/// pixel (k, l) holds `0.0625 − z_bottom` m, the depth of the pixel's bottom
/// point below the plane 0.0625 m above that origin; 0 where the rock does
/// not cover the pixel. The placing formula then gives the pose of the centre
/// of mass, so a rock whose centre of mass is off the mesh origin is placed
/// off by that offset: this is the reference's behaviour, kept for parity.
pub fn object_map(mesh: &TriMesh) -> Vec<f64> {
    object_map_in(mesh, &OBJECT_GRID)
}

/// The thesis's object-map grid: 32 × 32 px of [`PIXEL_SIZE`] centred on
/// the mesh frame's origin, sampled at [`OBJECT_SAMPLE_OFFSET`].
pub const OBJECT_GRID: Grid = Grid {
    origin: [-OBJECT_HALF_SIZE, -OBJECT_HALF_SIZE],
    pixel: PIXEL_SIZE,
    rows: OBJECT_PIXELS,
    cols: OBJECT_PIXELS,
    offset: OBJECT_SAMPLE_OFFSET,
};

/// [`object_map`] on `grid`, a square grid centred on the mesh frame's
/// origin: pixel (k, l) holds `half − z_bottom` m with half = −origin, 0
/// where uncovered.
pub fn object_map_in(mesh: &TriMesh, grid: &Grid) -> Vec<f64> {
    let half = -grid.origin[0];
    rasterize(&mesh.vertices, &mesh.triangles, grid, Surface::Bottom)
        .into_iter()
        .map(|z| z.map_or(0.0, |z| (half - z).max(0.0)))
        .collect()
}

/// The centre-of-mass height at which the original places a rock with
/// object map `object` on empty ground: the placing formula `max(o + n) − 0.0625` over covered
/// pixels, with o = 0 (m). `None` when no pixel is covered.
pub fn placing_height_on_ground(object: &[f64]) -> Option<f64> {
    placing_height_in(object, OBJECT_HALF_SIZE)
}

/// [`placing_height_on_ground`] for an object map of half side `half`, m.
pub fn placing_height_in(object: &[f64], half: f64) -> Option<f64> {
    object
        .iter()
        .copied()
        .filter(|&n| n > COVER_THRESHOLD)
        .reduce(f64::max)
        .map(|n| n - half)
}

/// Side of the overhead map, px.
pub const OVERHEAD_PIXELS: usize = 128;
/// Highest observable height, m (heights are clipped to it).
pub const MAX_Z: f64 = 0.375;
/// Sample offset of the overhead map, px: where the original's renderer
/// samples (its camera's up vector −x and PyBullet's row flip put row i at
/// x = (i + 1)·p and column j at y = j·p).
pub const OVERHEAD_SAMPLE_OFFSET: [f64; 2] = [1.0, 0.0];

/// A placed rock as the observer sees it: its mesh (mesh frame, m), centre
/// of mass in the mesh frame (m) and the pose of its centre of mass.
pub struct PlacedMesh<'a> {
    /// The mesh in its own frame, m.
    pub mesh: &'a TriMesh,
    /// Centre of mass in the mesh frame, m.
    pub com: [f64; 3],
    /// Centre-of-mass pose in the world.
    pub pose: crate::bullet::Pose,
}

impl<'a> PlacedMesh<'a> {
    /// Rock k of `rocks` at `poses[k]` (pairs beyond the shorter list are dropped).
    pub fn scene(
        rocks: &'a [crate::rock::Rock],
        poses: &[crate::bullet::Pose],
    ) -> Vec<PlacedMesh<'a>> {
        rocks
            .iter()
            .zip(poses)
            .map(|(r, p)| PlacedMesh {
                mesh: r.shape(),
                com: r.com,
                pose: *p,
            })
            .collect()
    }

    /// The mesh's vertices in world coordinates, m: p + R(q)·(v − com).
    pub fn world_vertices(&self) -> Vec<[f64; 3]> {
        let iso = self.pose.to_isometry();
        self.mesh
            .vertices
            .iter()
            .map(|v| {
                let local = nalgebra::Point3::new(
                    v[0] - self.com[0],
                    v[1] - self.com[1],
                    v[2] - self.com[2],
                );
                (iso * local).coords.into()
            })
            .collect()
    }
}

/// The overhead map's grid: 128 × 128 px of [`PIXEL_SIZE`], corner at the
/// world origin, sampled at [`OVERHEAD_SAMPLE_OFFSET`].
pub const OVERHEAD_GRID: Grid = Grid {
    origin: [0.0, 0.0],
    pixel: PIXEL_SIZE,
    rows: OVERHEAD_PIXELS,
    cols: OVERHEAD_PIXELS,
    offset: OVERHEAD_SAMPLE_OFFSET,
};

/// The overhead elevation map: the highest surface over each pixel of the
/// 0.5 m × 0.5 m square with its corner at the world origin, 128 × 128 px,
/// row-major with rows along x; empty ground is 0, heights are clipped to
/// [0, [`MAX_Z`]].
pub fn overhead_map(rocks: &[PlacedMesh]) -> Vec<f64> {
    OverheadRaster::default().map(rocks)
}

/// One rock's top surface over the pixels of its xy bounding box.
#[derive(Clone, Debug)]
struct Patch {
    pose: crate::bullet::Pose,
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
    /// Heights (m, 0 where uncovered), row-major over `rows × cols`.
    heights: Vec<f64>,
}

impl Patch {
    fn new(rock: &PlacedMesh, g: &Grid, max_z: f64) -> Patch {
        let v = rock.world_vertices();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &v {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        // Sample points inside [lo, hi], one pixel of slack each side
        // (raster_core does the exact test).
        let range = |k: usize, n: usize| {
            let to_px = |w: f64| (w - g.origin[k]) / g.pixel - g.offset[k];
            let a = (to_px(lo[k]).floor() - 1.0).clamp(0.0, n as f64) as usize;
            let b = (to_px(hi[k]).ceil() + 2.0).clamp(0.0, n as f64) as usize;
            a..b.max(a)
        };
        let (rows, cols) = (range(0, g.rows), range(1, g.cols));
        let width = cols.len();
        let mut heights = vec![0.0f64; rows.len() * width];
        if !heights.is_empty() {
            raster_core(&v, &rock.mesh.triangles, g, Some(true), |k, z| {
                let (i, j) = (k / g.cols, k % g.cols);
                if rows.contains(&i) && cols.contains(&j) {
                    let cell = &mut heights[(i - rows.start) * width + j - cols.start];
                    *cell = cell.max(z.min(max_z));
                }
            });
        }
        Patch {
            pose: rock.pose,
            rows,
            cols,
            heights,
        }
    }
}

/// The overhead map made incrementally: each rock's top surface is kept as a
/// patch over its bounding pixels, and only rocks whose pose changed (bit
/// for bit) since the last call are rasterised again. At rest, Bullet puts
/// bodies to sleep and their poses stop changing, so a step usually
/// re-rasterises the new rock and the few it disturbed. The map equals
/// [`overhead_map`] of the same scene exactly.
#[derive(Clone, Debug)]
pub struct OverheadRaster {
    grid: Grid,
    max_z: f64,
    patches: Vec<Patch>,
    redrawn: usize,
}

impl Default for OverheadRaster {
    fn default() -> Self {
        OverheadRaster::new(OVERHEAD_GRID, MAX_Z)
    }
}

impl OverheadRaster {
    /// An empty raster of the overhead map over `grid`, heights clipped to
    /// `max_z` (m); the default is the thesis's.
    pub fn new(grid: Grid, max_z: f64) -> OverheadRaster {
        OverheadRaster {
            grid,
            max_z,
            patches: Vec::new(),
            redrawn: 0,
        }
    }

    /// Forgets every patch (a new scene).
    pub fn clear(&mut self) {
        self.patches.clear();
    }

    /// How many rocks the last [`OverheadRaster::map`] call rasterised.
    pub fn redrawn(&self) -> usize {
        self.redrawn
    }

    /// The overhead map of `rocks` (see [`overhead_map`]). Rock k is taken to
    /// be the same mesh as rock k of the previous call; [`OverheadRaster::clear`]
    /// between scenes.
    pub fn map(&mut self, rocks: &[PlacedMesh]) -> Vec<f64> {
        self.patches.truncate(rocks.len());
        self.redrawn = 0;
        let grid = self.grid;
        for (k, rock) in rocks.iter().enumerate() {
            match self.patches.get(k) {
                Some(p) if p.pose == rock.pose => {}
                _ => {
                    let patch = Patch::new(rock, &grid, self.max_z);
                    self.redrawn += 1;
                    if k < self.patches.len() {
                        self.patches[k] = patch;
                    } else {
                        self.patches.push(patch);
                    }
                }
            }
        }
        let n = grid.cols;
        let mut map = vec![0.0f64; grid.rows * n];
        for p in &self.patches {
            let w = p.cols.len();
            for (r, i) in p.rows.clone().enumerate() {
                let row = &mut map[i * n + p.cols.start..i * n + p.cols.end];
                for (cell, &z) in row.iter_mut().zip(&p.heights[r * w..(r + 1) * w]) {
                    *cell = cell.max(z);
                }
            }
        }
        map
    }
}

/// Actions per side: placements (i, j) with 0 ≤ i, j < 97.
pub const ACTION_SIDE: usize = OVERHEAD_PIXELS - OBJECT_PIXELS + 1;

/// The placing formula: the centre-of-mass position that lays the object map
/// onto the overhead map at offset (i, j): x = i·p + 0.0625, y = j·p + 0.0625,
/// z = max over {n > 1e-4} of (o + n) − 0.0625 (m). `None` when (i, j) is out
/// of range or the object map covers no pixel.
pub fn placing_position(overhead: &[f64], object: &[f64], i: usize, j: usize) -> Option<[f64; 3]> {
    placing_position_in(&OVERHEAD_GRID, overhead, object, OBJECT_PIXELS, i, j)
}

/// [`placing_position`] on an overhead map over `grid` (rows × cols, m)
/// with an `n × n` object map: x = i·p + half, y = j·p + half, z = max over
/// covered pixels of (o + n) − half, half = n·p/2 (m); `None` when (i, j)
/// is off the (rows − n + 1) × (cols − n + 1) action grid or nothing is covered.
pub fn placing_position_in(
    grid: &Grid,
    overhead: &[f64],
    object: &[f64],
    n: usize,
    i: usize,
    j: usize,
) -> Option<[f64; 3]> {
    if n > grid.rows || n > grid.cols || i > grid.rows - n || j > grid.cols - n {
        return None;
    }
    let (cols, pixel) = (grid.cols, grid.pixel);
    let half = n as f64 * pixel / 2.0;
    let mut z: Option<f64> = None;
    for k in 0..n {
        for l in 0..n {
            let o = object[k * n + l];
            if o > COVER_THRESHOLD {
                let h = overhead[(i + k) * cols + j + l] + o;
                z = Some(z.map_or(h, |z| z.max(h)));
            }
        }
    }
    z.map(|z| [i as f64 * pixel + half, j as f64 * pixel + half, z - half])
}

/// An object map (m, `side × side` with side = [`OBJECT_PIXELS`], as in
/// observations) turned by `yaw` (rad, counter-clockwise seen from above)
/// about the vertical through `centre` (m, in the mesh frame: the centre of
/// mass; the generator's rocks have theirs at the origin), made from the map
/// alone: what [`crate::env::StackEnv::object_map_at`] makes from the mesh,
/// for a controller that has only the map.
///
/// Each pixel's sample point is turned back by −yaw onto the given map. The
/// pixel is covered when the nearest pixel there is, and takes the bilinear
/// mean of the covered ones among the four around that point. Yaw 0 returns
/// the map unchanged; other yaws differ from the mesh's map by the
/// resampling (measured in `tests/it/turned_map.rs`).
///
/// # Panics
/// When `map` does not hold [`OBJECT_PIXELS`]² values.
pub fn turn_object_map(map: &[f32], yaw: f64, centre: [f64; 2]) -> Vec<f32> {
    let n = OBJECT_PIXELS;
    assert_eq!(map.len(), n * n, "an object map has {n} × {n} pixels");
    if yaw == 0.0 {
        return map.to_vec();
    }
    let (s, c) = yaw.sin_cos();
    // Pixel k samples x = −half + (k + offset)·p; k as a function of x:
    let index =
        |x: f64, axis: usize| (x + OBJECT_HALF_SIZE) / PIXEL_SIZE - OBJECT_SAMPLE_OFFSET[axis];
    let point = |k: usize, axis: usize| {
        -OBJECT_HALF_SIZE + (k as f64 + OBJECT_SAMPLE_OFFSET[axis]) * PIXEL_SIZE
    };
    let covered = |a: i64, b: i64| {
        (0..n as i64).contains(&a)
            && (0..n as i64).contains(&b)
            && map[a as usize * n + b as usize] as f64 > COVER_THRESHOLD
    };
    let mut out = vec![0.0f32; n * n];
    for k in 0..n {
        for l in 0..n {
            let (x, y) = (point(k, 0) - centre[0], point(l, 1) - centre[1]);
            // R(−yaw)·(x, y): where the turned rock's point came from.
            let (xs, ys) = (centre[0] + c * x + s * y, centre[1] - s * x + c * y);
            let (u, v) = (index(xs, 0), index(ys, 1));
            if !covered(u.round() as i64, v.round() as i64) {
                continue;
            }
            let (u0, v0) = (u.floor(), v.floor());
            let (fu, fv) = (u - u0, v - v0);
            let (mut sum, mut weight) = (0.0, 0.0);
            for (du, wu) in [(0, 1.0 - fu), (1, fu)] {
                for (dv, wv) in [(0, 1.0 - fv), (1, fv)] {
                    let (a, b) = (u0 as i64 + du, v0 as i64 + dv);
                    let w = wu * wv;
                    if w > 0.0 && covered(a, b) {
                        sum += w * map[a as usize * n + b as usize] as f64;
                        weight += w;
                    }
                }
            }
            if weight > 0.0 {
                out[k * n + l] = (sum / weight) as f32;
            }
        }
    }
    out
}

/// The centroid (m, mesh frame) of the pixels an object map covers: the
/// centre of the rock's footprint seen from below.
pub fn object_map_centroid(map: &[f32]) -> [f64; 2] {
    let n = OBJECT_PIXELS;
    let (mut sx, mut sy, mut count) = (0.0, 0.0, 0usize);
    for k in 0..n {
        for l in 0..n {
            if map[k * n + l] as f64 > COVER_THRESHOLD {
                sx += -OBJECT_HALF_SIZE + (k as f64 + OBJECT_SAMPLE_OFFSET[0]) * PIXEL_SIZE;
                sy += -OBJECT_HALF_SIZE + (l as f64 + OBJECT_SAMPLE_OFFSET[1]) * PIXEL_SIZE;
                count += 1;
            }
        }
    }
    if count == 0 {
        return [0.0, 0.0];
    }
    [sx / count as f64, sy / count as f64]
}
