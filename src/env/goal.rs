//! The goal: a rectangle of the overhead map to fill up to a fixed height.

use rand::Rng;
use rand_distr::{Beta, Distribution};

/// Height of the goal, m (max_z − 0.125).
pub const GOAL_Z: f64 = 0.25;
/// The margin rule: the offset is drawn from [⌊u_max/8⌋, ⌊7·u_max/8⌋].
pub const MARGIN_FACTOR: usize = 8;

/// A goal rectangle on a `rows × cols` overhead map: pixels [u0, u1) × [v0, v1)
/// at height `z` (m).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Goal {
    /// First row.
    pub u0: usize,
    /// First column.
    pub v0: usize,
    /// Row past the end.
    pub u1: usize,
    /// Column past the end.
    pub v1: usize,
    /// Map rows.
    pub rows: usize,
    /// Map columns.
    pub cols: usize,
}

impl Goal {
    /// True when pixel (u, v) lies in the rectangle.
    pub fn contains(&self, u: i64, v: i64) -> bool {
        u >= self.u0 as i64 && v >= self.v0 as i64 && u < self.u1 as i64 && v < self.v1 as i64
    }

    /// The goal map at the thesis's height: [`GOAL_Z`] inside, 0 outside; row-major, m.
    pub fn map(&self) -> Vec<f64> {
        self.map_at(GOAL_Z)
    }

    /// The goal map filled to `z` (m; a site's [`crate::env::Site::goal_z`])
    /// inside, 0 outside; row-major.
    pub fn map_at(&self, z: f64) -> Vec<f64> {
        let mut m = vec![0.0; self.rows * self.cols];
        for u in self.u0..self.u1 {
            for v in self.v0..self.v1 {
                m[u * self.cols + v] = z;
            }
        }
        m
    }

    /// Area, px.
    pub fn area(&self) -> usize {
        (self.u1 - self.u0) * (self.v1 - self.v0)
    }

    /// Samples a goal as the thesis does, on a `size × size` map with an
    /// object map of `object` px and area ratio `ratio`: area ⌊ratio·size²⌋;
    /// b ∈ {1, 3} uniformly; height h = ⌊h_min + Beta(b, 4 − b)·(h_max − h_min)⌋;
    /// width w = clamp(⌊area/h⌋, object, size); offsets uniform in the margin rule.
    pub fn sample(rng: &mut impl Rng, size: usize, object: usize, ratio: f64) -> Goal {
        Goal::sample_on(rng, size, size, object, ratio)
    }

    /// [`Goal::sample`] on a `rows × cols` map: area ⌊ratio·rows·cols⌋,
    /// height (rows) between max(object, ⌊area/cols⌋) and min(rows,
    /// ⌊area/object⌋), width (columns) clamp(⌊area/h⌋, object, cols). A square
    /// map draws exactly what [`Goal::sample`] draws.
    pub fn sample_on(
        rng: &mut impl Rng,
        rows: usize,
        cols: usize,
        object: usize,
        ratio: f64,
    ) -> Goal {
        let area = (ratio * (rows * cols) as f64) as usize;
        let h_min = object.max(area / cols).min(rows);
        let h_max = rows.min(area / object.max(1)).max(h_min);
        let b = if rng.random_bool(0.5) { 1.0 } else { 3.0 };
        let beta = Beta::new(b, 4.0 - b).unwrap_or_else(|_| unreachable!("valid Beta parameters"));
        let x: f64 = beta.sample(rng);
        let h = ((h_min as f64 + x * (h_max - h_min) as f64) as usize).clamp(1, rows);
        let w = (area / h).clamp(object.min(cols), cols);
        let offset = |rng: &mut dyn rand::RngCore, max: usize| {
            let lo = max / MARGIN_FACTOR;
            let hi = (MARGIN_FACTOR - 1) * max / MARGIN_FACTOR;
            rng.random_range(lo..=hi)
        };
        let u = offset(rng, rows - h);
        let v = offset(rng, cols - w);
        Goal {
            u0: u,
            v0: v,
            u1: u + h,
            v1: v + w,
            rows,
            cols,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn sampled_goals_follow_the_rules() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..500 {
            let g = Goal::sample(&mut rng, 128, 32, 0.25);
            let (h, w) = (g.u1 - g.u0, g.v1 - g.v0);
            assert!((32..=128).contains(&h) && (32..=128).contains(&w), "{g:?}");
            assert!(w == (4096 / h).clamp(32, 128));
            assert!(g.u0 >= (128 - h) / 8 && g.u0 <= 7 * (128 - h) / 8);
            assert!(g.v0 >= (128 - w) / 8 && g.v0 <= 7 * (128 - w) / 8);
            assert!(g.u1 <= 128 && g.v1 <= 128);
        }
        let a = Goal::sample(
            &mut rand_chacha::ChaCha8Rng::seed_from_u64(9),
            128,
            32,
            0.25,
        );
        let b = Goal::sample(
            &mut rand_chacha::ChaCha8Rng::seed_from_u64(9),
            128,
            32,
            0.25,
        );
        assert_eq!(a, b);
    }
}
