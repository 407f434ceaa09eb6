//! The original's maps bit for bit: the depth pass of PyBullet 3.2.7's
//! TinyRenderer, and stackrl's float32 conversion of depth to height,
//! reproduced operation by operation.
//!
//! # Why this exists
//! The original looks at the scene through a perspective camera 1000 m
//! away. Its clip-space depth is about 5332·d − 5331333 (d the distance to
//! the camera, m; the recorded projection matrix), computed per vertex in
//! single precision, where the products near 5.3e6 have a unit in the last
//! place of 0.5: each rounding is worth up to 0.25 / 5332 ≈ 4.7e-5 m, and the
//! final float32 conversion rounds heights to 2⁻¹⁴ m. The exact rasteriser of [`super::observe`] agrees with these maps
//! to about 1e-4 m per pixel, and the placing height, a maximum over 1024
//! sums of two such pixels, then misses the original's by up to two 2⁻¹⁴ m
//! steps. To replay the original's placements, [`reference_placing_position`]
//! repeats its arithmetic instead: the same float32 matrix products in the
//! same order, the same double-precision barycentric interpolation, the same
//! pixel sampling (integer screen coordinates), back-face culling and
//! conversions. Against the fixtures' depth buffers it is exact on every
//! pixel of the three recorded scenes, and it gives all 50 recorded placing
//! heights bit for bit (tests `tinyrender_*` in `tests/observer.rs` and
//! `tests/parity_stack.rs`).
//!
//! Only the placing formula uses it ([`super::EnvConfig::reference_heights`]);
//! observations stay the exact rasteriser's maps.
//!
//! # Conventions reproduced
//! - A rock's visual vertices are float32: the OBJ's float values minus the
//!   centre of mass in double precision, rounded to float32 (PyBullet moves the
//!   visual mesh into the centre-of-mass frame when it loads the URDF).
//! - The model matrix is the centre-of-mass pose: Bullet's quaternion-to-matrix
//!   formula in double precision, each entry then rounded to float32.
//! - `mat * mat` and `mat * vec` accumulate each dot product from the last
//!   index to the first, in the operands' precision, as TinyRenderer's
//!   `geometry.h` does.
//! - PyBullet flips the depth image's rows; stackrl flips the object map's
//!   columns.

use super::observe::{PlacedMesh, ACTION_SIDE, OBJECT_PIXELS, OVERHEAD_PIXELS, PIXEL_SIZE};
use crate::rock::TriMesh;

type M4 = [[f32; 4]; 4];

/// The original's camera distance, m (stackrl's `Observer.far`).
const FAR: f64 = 1000.0;
/// Height range of the overhead camera, m (the environment's `max_z`).
const OVERHEAD_Z: f64 = 0.375;
/// Depth range of the object camera, m (the object map's side).
const OBJECT_Z: f64 = 0.125;
/// Where the object camera looks: the spawn position of the URDF link frame, m.
const OBJECT_TARGET: [f64; 3] = [0.0, 0.0, 0.5];

/// `a · b` as TinyRenderer's `geometry.h` computes it: from the last index down.
fn dot_f32(a: &[f32; 4], b: &[f32; 4]) -> f32 {
    let mut r = 0.0f32;
    for i in (0..4).rev() {
        r += a[i] * b[i];
    }
    r
}

fn mat_mul(a: &M4, b: &M4) -> M4 {
    let mut out = [[0.0f32; 4]; 4];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell = dot_f32(&a[i], &[b[0][j], b[1][j], b[2][j], b[3][j]]);
        }
    }
    out
}

fn mat_vec(a: &M4, v: &[f32; 4]) -> [f32; 4] {
    [
        dot_f32(&a[0], v),
        dot_f32(&a[1], v),
        dot_f32(&a[2], v),
        dot_f32(&a[3], v),
    ]
}

/// An OpenGL column-major 16-float matrix as TinyRenderer's rows: `m[i][j] = gl[i + 4j]`.
fn from_gl(gl: &[f32; 16]) -> M4 {
    let mut m = [[0.0f32; 4]; 4];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell = gl[i + 4 * j];
        }
    }
    m
}

fn sub3(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross3(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalized(v: [f32; 3]) -> [f32; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / n, v[1] / n, v[2] / n]
}

fn dot3(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// PyBullet's `computeViewMatrix(eye, target, up)` (single precision), column-major.
pub fn view_matrix(eye: [f32; 3], target: [f32; 3], up: [f32; 3]) -> [f32; 16] {
    let f = normalized(sub3(target, eye));
    let u = normalized(up);
    let s = normalized(cross3(f, u));
    let u = cross3(s, f);
    let mut m = [0.0f32; 16];
    for k in 0..3 {
        m[k * 4] = s[k];
        m[k * 4 + 1] = u[k];
        m[k * 4 + 2] = -f[k];
    }
    m[12] = -dot3(s, eye);
    m[13] = -dot3(u, eye);
    m[14] = dot3(f, eye);
    m[15] = 1.0;
    m
}

/// PyBullet's `computeProjectionMatrix(left, right, bottom, top, near, far)`
/// (single precision), column-major.
pub fn projection_matrix(
    left: f32,
    right: f32,
    bottom: f32,
    top: f32,
    near: f32,
    far: f32,
) -> [f32; 16] {
    let mut m = [0.0f32; 16];
    m[0] = (2.0 * near) / (right - left);
    m[5] = (2.0 * near) / (top - bottom);
    m[8] = (right + left) / (right - left);
    m[9] = (top + bottom) / (top - bottom);
    m[10] = -(far + near) / (far - near);
    m[11] = -1.0;
    m[14] = -(2.0 * far * near) / (far - near);
    m
}

/// One of the original's two cameras.
#[derive(Clone, Debug)]
pub struct ReferenceCamera {
    /// Eye position, m (for back-face culling).
    eye: [f64; 3],
    /// `computeViewMatrix`'s result, column-major.
    pub view: [f32; 16],
    /// `computeProjectionMatrix`'s result, column-major.
    pub projection: [f32; 16],
    /// Image side, px.
    side: usize,
}

impl ReferenceCamera {
    /// The overhead camera: 1000 m above the map's centre, looking down,
    /// image up = −x, frustum 0.5 m × 0.5 m, depth range `OVERHEAD_Z`.
    pub fn overhead() -> ReferenceCamera {
        let half = OVERHEAD_PIXELS as f64 * PIXEL_SIZE / 2.0;
        let eye = [half, half, FAR];
        ReferenceCamera {
            eye,
            view: view_matrix(
                [half as f32, half as f32, FAR as f32],
                [half as f32, half as f32, 0.0],
                [-1.0, 0.0, 0.0],
            ),
            projection: projection_matrix(
                -half as f32,
                half as f32,
                -half as f32,
                half as f32,
                (FAR - OVERHEAD_Z) as f32,
                FAR as f32,
            ),
            side: OVERHEAD_PIXELS,
        }
    }

    /// The object camera: 1000 m below the spawn position, looking up, image
    /// up = −x, frustum 0.125 m × 0.125 m, depth range ±0.0625 m around the
    /// spawn position.
    pub fn object() -> ReferenceCamera {
        let t = OBJECT_TARGET;
        let eye = [t[0], t[1], t[2] - FAR];
        let half = OBJECT_PIXELS as f64 * PIXEL_SIZE / 2.0;
        let f32s = |v: [f64; 3]| [v[0] as f32, v[1] as f32, v[2] as f32];
        ReferenceCamera {
            eye,
            view: view_matrix(f32s(eye), f32s(t), [-1.0, 0.0, 0.0]),
            projection: projection_matrix(
                -half as f32,
                half as f32,
                -half as f32,
                half as f32,
                (FAR - OBJECT_Z / 2.0) as f32,
                (FAR + OBJECT_Z / 2.0) as f32,
            ),
            side: OBJECT_PIXELS,
        }
    }

    /// PyBullet's depth image (values in [0, 1], 1 = nothing) of `bodies`
    /// over image rows `rows` and columns `cols` (after PyBullet's row
    /// flip), row-major over the window.
    fn depth(
        &self,
        bodies: &[VisualBody],
        rows: std::ops::Range<usize>,
        cols: std::ops::Range<usize>,
    ) -> Vec<f32> {
        let p = from_gl(&self.projection);
        let v = from_gl(&self.view);
        let near = self.projection[14] / (self.projection[10] - 1.0);
        let far = self.projection[14] / (self.projection[10] + 1.0);
        let side = self.side;
        // Screen row py is image row side − 1 − py.
        let (py0, py1) = (side - rows.end, side - rows.start);
        let (px0, px1) = (cols.start, cols.end);
        let (w, h) = (cols.len(), rows.len());
        // The window of the z-buffer, indexed [py − py0][px − px0].
        let mut z = vec![-far; w * h];
        let half = side as f32 / 2.0;
        let viewport: M4 = [
            [half, 0.0, 0.0, half],
            [0.0, half, 0.0, half],
            [0.0, 0.0, 0.5, 0.5],
            [0.0, 0.0, 0.0, 1.0],
        ];
        for body in bodies {
            let pmv = mat_mul(&p, &mat_mul(&v, &body.model));
            let clip: Vec<[f32; 4]> = body
                .vertices
                .iter()
                .map(|q| mat_vec(&pmv, &[q[0], q[1], q[2], 1.0]))
                .collect();
            let world: Vec<[f64; 3]> = body
                .vertices
                .iter()
                .map(|q| {
                    let r = mat_vec(&body.model, &[q[0], q[1], q[2], 1.0]);
                    [r[0] as f64, r[1] as f64, r[2] as f64]
                })
                .collect();
            for tri in body.triangles {
                let [a, b, c] = tri.map(|k| k as usize);
                if culled(world[a], world[b], world[c], self.eye) {
                    continue;
                }
                let cl = [clip[a], clip[b], clip[c]];
                let pts = cl.map(|q| mat_vec(&viewport, &q));
                let pts2 = pts.map(|q| [q[0] / q[3], q[1] / q[3]]);
                let clamp = [(side - 1) as f32, (side - 1) as f32];
                let mut lo = [f32::MAX; 2];
                let mut hi = [-f32::MAX; 2];
                for q in &pts2 {
                    for k in 0..2 {
                        lo[k] = 0.0f32.max(lo[k].min(q[k]));
                        hi[k] = clamp[k].min(hi[k].max(q[k]));
                    }
                }
                let d = pts2.map(|q| [q[0] as f64, q[1] as f64]);
                let clipd = [cl[0][2] as f64, cl[1][2] as f64, cl[2][2] as f64];
                let ws = [pts[0][3] as f64, pts[1][3] as f64, pts[2][3] as f64];
                // TinyRenderer's loops: P.x from (int) lo.x while P.x <= hi.x.
                let x_start = (lo[0] as i64).max(px0 as i64);
                let y_start = (lo[1] as i64).max(py0 as i64);
                let mut x = x_start;
                while (x as f32) <= hi[0] && x < px1 as i64 {
                    let mut y = y_start;
                    while (y as f32) <= hi[1] && y < py1 as i64 {
                        let bc = barycentric(d, [x as f64, y as f64]);
                        if bc[0] >= 0.0 && bc[1] >= 0.0 && bc[2] >= 0.0 {
                            let mut bcc = [bc[0] / ws[0], bc[1] / ws[1], bc[2] / ws[2]];
                            let sum = bcc[0] + bcc[1] + bcc[2];
                            bcc = bcc.map(|q| q / sum);
                            let mut r = 0.0f64;
                            for k in (0..3).rev() {
                                r += clipd[k] * bcc[k];
                            }
                            let frag = -r;
                            let cell = &mut z[(y as usize - py0) * w + (x as usize - px0)];
                            if (*cell as f64) <= frag
                                && frag >= -(far as f64)
                                && frag <= near as f64
                            {
                                *cell = frag as f32;
                            }
                        }
                        y += 1;
                    }
                    x += 1;
                }
            }
        }
        depth_image(&z, rows, side, py0, w, near, far)
    }
}

/// PyBullet's conversion of the z-buffer window `z` (rows from screen row
/// `py0`, `w` wide) to a [0, 1] depth image over image rows `rows`, and its
/// row flip: image row r is screen row side − 1 − r.
fn depth_image(
    z: &[f32],
    rows: std::ops::Range<usize>,
    side: usize,
    py0: usize,
    w: usize,
    near: f32,
    far: f32,
) -> Vec<f32> {
    let mut out = vec![0.0f32; w * rows.len()];
    for (r, row) in rows.enumerate() {
        let py = side - 1 - row;
        for c in 0..w {
            let zc = -z[(py - py0) * w + c];
            let num = far * (near + zc);
            let den = 2.0 * far as f64 * near as f64 + (far * zc) as f64 - (near * zc) as f64;
            out[r * w + c] = (num as f64 / den) as f32;
        }
    }
    out
}

/// TinyRenderer's back-face test, in double precision as in PyBullet.
fn culled(v0: [f64; 3], v1: [f64; 3], v2: [f64; 3], eye: [f64; 3]) -> bool {
    let e1 = [v1[0] - v0[0], v1[1] - v0[1], v1[2] - v0[2]];
    let e2 = [v2[0] - v0[0], v2[1] - v0[1], v2[2] - v0[2]];
    let n = [
        e1[1] * e2[2] - e1[2] * e2[1],
        e1[2] * e2[0] - e1[0] * e2[2],
        e1[0] * e2[1] - e1[1] * e2[0],
    ];
    let to = [v0[0] - eye[0], v0[1] - eye[1], v0[2] - eye[2]];
    to[0] * n[0] + to[1] * n[1] + to[2] * n[2] >= 0.0
}

/// TinyRenderer's `barycentric(A, B, C, P)`, in double precision.
fn barycentric(t: [[f64; 2]; 3], p: [f64; 2]) -> [f64; 3] {
    let [a, b, c] = t;
    let s = [
        [c[0] - a[0], b[0] - a[0], a[0] - p[0]],
        [c[1] - a[1], b[1] - a[1], a[1] - p[1]],
    ];
    let u = [
        s[0][1] * s[1][2] - s[0][2] * s[1][1],
        s[0][2] * s[1][0] - s[0][0] * s[1][2],
        s[0][0] * s[1][1] - s[0][1] * s[1][0],
    ];
    if u[2].abs() > 1e-2 {
        [1.0 - (u[0] + u[1]) / u[2], u[1] / u[2], u[0] / u[2]]
    } else {
        [-1.0, 1.0, 1.0]
    }
}

/// A rock as TinyRenderer holds it: float32 vertices in the centre-of-mass
/// frame, and its model matrix.
struct VisualBody<'a> {
    vertices: Vec<[f32; 3]>,
    triangles: &'a [[u32; 3]],
    model: M4,
}

impl<'a> VisualBody<'a> {
    fn new(mesh: &'a TriMesh, com: [f64; 3], position: [f64; 3], q: [f64; 4]) -> Self {
        let vertices = mesh
            .vertices
            .iter()
            .map(|v| {
                [
                    ((v[0] as f32) as f64 - com[0]) as f32,
                    ((v[1] as f32) as f64 - com[1]) as f32,
                    ((v[2] as f32) as f64 - com[2]) as f32,
                ]
            })
            .collect();
        // btMatrix3x3::setRotation.
        let [x, y, z, w] = q;
        let d = x * x + y * y + z * z + w * w;
        let s = 2.0 / d;
        let (xs, ys, zs) = (x * s, y * s, z * s);
        let (wx, wy, wz) = (w * xs, w * ys, w * zs);
        let (xx, xy, xz) = (x * xs, x * ys, x * zs);
        let (yy, yz, zz) = (y * ys, y * zs, z * zs);
        let basis = [
            [1.0 - (yy + zz), xy - wz, xz + wy],
            [xy + wz, 1.0 - (xx + zz), yz - wx],
            [xz - wy, yz + wx, 1.0 - (xx + yy)],
        ];
        let mut model = [[0.0f32; 4]; 4];
        for i in 0..3 {
            for j in 0..3 {
                model[i][j] = basis[i][j] as f32;
            }
            model[i][3] = position[i] as f32;
        }
        model[3][3] = 1.0;
        VisualBody {
            vertices,
            triangles: &mesh.triangles,
            model,
        }
    }

    fn placed(rock: &PlacedMesh<'a>) -> Self {
        VisualBody::new(
            rock.mesh,
            rock.com,
            rock.pose.position,
            rock.pose.orientation_xyzw,
        )
    }
}

/// stackrl's overhead conversion, float32: h = far − far·(far − max_z)/(far − max_z·d).
fn overhead_height(d: f32) -> f32 {
    let far = FAR as f32;
    let k = (FAR * (FAR - OVERHEAD_Z)) as f32;
    far - k / (far - OVERHEAD_Z as f32 * d)
}

/// stackrl's object conversion, float32:
/// h = far + oz/2 − (far² − (oz/2)²)/(far + oz·(1/2 − d)).
fn object_height(d: f32) -> f32 {
    let far = FAR as f32;
    let half = OBJECT_Z / 2.0;
    let a = (FAR + half) as f32;
    let k = (FAR * FAR - half * half) as f32;
    a - k / (far + OBJECT_Z as f32 * (0.5 - d))
}

/// The original's overhead map of `rocks` over map rows `rows` and columns
/// `cols` (rows along x), float32 heights (m), row-major over the window.
pub fn reference_overhead_window(
    rocks: &[PlacedMesh],
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
) -> Vec<f32> {
    let bodies: Vec<VisualBody> = rocks.iter().map(VisualBody::placed).collect();
    ReferenceCamera::overhead()
        .depth(&bodies, rows, cols)
        .into_iter()
        .map(overhead_height)
        .collect()
}

/// The original's whole overhead map (128 × 128, rows along x), float32 heights, m.
pub fn reference_overhead_map(rocks: &[PlacedMesh]) -> Vec<f32> {
    reference_overhead_window(rocks, 0..OVERHEAD_PIXELS, 0..OVERHEAD_PIXELS)
}

/// PyBullet's depth image of the overhead camera (128 × 128, values in
/// [0, 1], 1 where nothing is seen), as `getCameraImage` returns it.
pub fn reference_overhead_depth(rocks: &[PlacedMesh]) -> Vec<f32> {
    let bodies: Vec<VisualBody> = rocks.iter().map(VisualBody::placed).collect();
    ReferenceCamera::overhead().depth(&bodies, 0..OVERHEAD_PIXELS, 0..OVERHEAD_PIXELS)
}

/// PyBullet's depth image of the object camera (32 × 32, before stackrl's
/// column flip) of a rock (mesh frame, centre of mass `com`, m) at its spawn pose.
pub fn reference_object_depth(mesh: &TriMesh, com: [f64; 3]) -> Vec<f32> {
    let t = OBJECT_TARGET;
    let body = VisualBody::new(
        mesh,
        com,
        [t[0] + com[0], t[1] + com[1], t[2] + com[2]],
        [0.0, 0.0, 0.0, 1.0],
    );
    ReferenceCamera::object().depth(&[body], 0..OBJECT_PIXELS, 0..OBJECT_PIXELS)
}

/// The original's object map of a rock (mesh frame, centre of mass `com`,
/// m) at its spawn pose: 32 × 32, rows along x, float32 heights, m.
pub fn reference_object_map(mesh: &TriMesh, com: [f64; 3]) -> Vec<f32> {
    let d = reference_object_depth(mesh, com);
    let n = OBJECT_PIXELS;
    // stackrl reverses the columns.
    let mut out = vec![0.0f32; n * n];
    for k in 0..n {
        for l in 0..n {
            out[k * n + l] = object_height(d[k * n + (n - 1 - l)]);
        }
    }
    out
}

/// The original's placing position for action (i, j): the placing formula
/// on [`reference_overhead_window`] and `object` ([`reference_object_map`]),
/// in float32 as numpy ≥ 2 evaluates it; x, y as in
/// [`super::observe::placing_position`]. `None` when (i, j) is out of range
/// or the object map covers nothing.
pub fn reference_placing_position(
    rocks: &[PlacedMesh],
    object: &[f32],
    i: usize,
    j: usize,
) -> Option<[f64; 3]> {
    if i >= ACTION_SIDE || j >= ACTION_SIDE || object.len() != OBJECT_PIXELS * OBJECT_PIXELS {
        return None;
    }
    let n = OBJECT_PIXELS;
    let o = reference_overhead_window(rocks, i..i + n, j..j + n);
    let threshold = super::observe::COVER_THRESHOLD as f32;
    let z = o
        .iter()
        .zip(object)
        .filter(|(_, &b)| b > threshold)
        .map(|(&a, &b)| a + b)
        .reduce(f32::max)?;
    let half = n as f64 * PIXEL_SIZE / 2.0;
    Some([
        i as f64 * PIXEL_SIZE + half,
        j as f64 * PIXEL_SIZE + half,
        (z - half as f32) as f64,
    ])
}
