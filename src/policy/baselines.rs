//! The thesis's baselines (section 3.5; stackrl `baselines.py`): random,
//! random within the goal, cross-correlation, and the original's extra
//! heuristics `height` and `difference`.
//!
//! Every heuristic scores each placement (i, j) with a value map C (97 × 97,
//! lower is better), then picks within the goal mask: the lowest local
//! minimum of C inside the mask (3 × 3 neighbourhood, the border padded with
//! 0), or, when the mask holds no local minimum, the lowest value inside the
//! mask. Maps are divided by the goal height g_max first, as the original
//! does. The value map a [`Decision`] returns is −C inside the mask and
//! −(max of C in the mask + 0.001) outside, the original's convention.
//!
//! The baselines act at any site ([`Observation::site`]): the maps' sizes
//! come from it, and a decision's flat index is on that site's action grid.

use super::{check_map, Decision, Policy, PolicyError};
use crate::env::observe::ACTION_SIDE;
use crate::env::{Action, Observation, Site};
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Share of the best achievable goal coverage a placement must reach to be in
/// the goal mask.
pub const GOAL_MASK_THRESHOLD: f64 = 0.75;

/// Which baseline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaselineKind {
    /// A uniform action over all 9409.
    Random,
    /// A uniform random value map, then the goal-mask selection: in effect a
    /// random placement in the mask.
    RandomGoal,
    /// C = correlate_valid(o, n) / Σ n: the placement that overlaps the least
    /// material, i.e. fills the lowest spot the rock fits.
    CrossCorrelation,
    /// The height of the rock's top if placed there, max over n > 0 of (o + n).
    Height,
    /// The weighted squared gap between the rock's bottom and the surface
    /// under it, weights growing with the distance from the rock's centre.
    Difference,
}

impl BaselineKind {
    /// Every kind, in the order of the thesis's table and then the extras.
    pub const ALL: [BaselineKind; 5] = [
        BaselineKind::Random,
        BaselineKind::RandomGoal,
        BaselineKind::CrossCorrelation,
        BaselineKind::Height,
        BaselineKind::Difference,
    ];

    /// The name the command line uses.
    pub fn name(self) -> &'static str {
        match self {
            BaselineKind::Random => "random",
            BaselineKind::RandomGoal => "random-goal",
            BaselineKind::CrossCorrelation => "cross-correlation",
            BaselineKind::Height => "height",
            BaselineKind::Difference => "difference",
        }
    }

    /// The kind with this name; other names, those of
    /// [`super::PolicyName`] included, are [`PolicyError::Unknown`].
    pub fn from_name(name: &str) -> Result<BaselineKind, PolicyError> {
        BaselineKind::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| PolicyError::Unknown(name.to_string()))
    }
}

/// A baseline policy. The random ones draw from their own seeded stream.
#[derive(Clone, Debug)]
pub struct Baseline {
    kind: BaselineKind,
    rng: ChaCha8Rng,
}

impl Baseline {
    /// A baseline of `kind`; `seed` seeds the random ones.
    pub fn new(kind: BaselineKind, seed: u64) -> Baseline {
        Baseline {
            kind,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// Which baseline this is.
    pub fn kind(&self) -> BaselineKind {
        self.kind
    }

    /// The baseline's value map (97 × 97, lower is preferred) and its goal
    /// mask, for a checked, full-resolution observation of a baseline other
    /// than `Random`.
    fn values_and_mask(&mut self, obs: &Observation) -> Result<(Vec<f32>, Vec<bool>), PolicyError> {
        let d = Dims::of(&obs.site);
        let g_max = obs.goal.iter().copied().fold(0.0f32, f32::max);
        if g_max <= 0.0 {
            return Err(PolicyError::NoGoal);
        }
        let o: Vec<f32> = obs.overhead.iter().map(|&v| v / g_max).collect();
        let n: Vec<f32> = obs.object.iter().map(|&v| v / g_max).collect();
        let g: Vec<f32> = obs.goal.iter().map(|&v| v / g_max).collect();
        let values = match self.kind {
            BaselineKind::Random => unreachable!("handled above"),
            BaselineKind::RandomGoal => {
                (0..d.actions()).map(|_| self.rng.random::<f32>()).collect()
            }
            BaselineKind::CrossCorrelation => {
                let s: f32 = n.iter().sum();
                let mut c = correlate_valid_rect(&o, d.rows, d.cols, &n, d.n);
                if s > 0.0 {
                    c.iter_mut().for_each(|v| *v /= s);
                }
                c
            }
            BaselineKind::Height => height_map(&o, &n, &d),
            BaselineKind::Difference => difference_map(&o, &n, &d),
        };
        let mask = goal_mask_on(&o, &g, &n, &d);
        Ok((values, mask))
    }

    /// The action this baseline picks among the placements a policy at
    /// `factor` times the thesis's pixel size can express: the same rule
    /// over the values and mask at (factor·i, factor·j). Returns (i, j) on
    /// that coarser grid (side 96 / factor + 1). `Random` draws uniformly on it.
    pub fn decide_on_grid(
        &mut self,
        obs: &Observation,
        factor: usize,
    ) -> Result<(usize, usize), PolicyError> {
        check_site(obs, &Site::THESIS)?;
        let side = (A - 1) / factor.max(1) + 1;
        if self.kind == BaselineKind::Random {
            let k = self.rng.random_range(0..side * side);
            return Ok((k / side, k % side));
        }
        let (values, mask) = self.values_and_mask(obs)?;
        let f = factor.max(1);
        let pick = |v: &[f32], i: usize, j: usize| v[i * f * A + j * f];
        let mut sub_values = Vec::with_capacity(side * side);
        let mut sub_mask = Vec::with_capacity(side * side);
        for i in 0..side {
            for j in 0..side {
                sub_values.push(pick(&values, i, j));
                sub_mask.push(mask[i * f * A + j * f]);
            }
        }
        let k = select_on(&sub_values, &sub_mask, side);
        Ok((k / side, k % side))
    }
}

const A: usize = ACTION_SIDE;

/// The map and action-grid sizes of a site, px.
struct Dims {
    rows: usize,
    cols: usize,
    n: usize,
    ar: usize,
    ac: usize,
}

impl Dims {
    fn of(site: &Site) -> Dims {
        Dims {
            rows: site.rows,
            cols: site.cols,
            n: site.object_pixels,
            ar: site.action_rows(),
            ac: site.action_cols(),
        }
    }

    fn actions(&self) -> usize {
        self.ar * self.ac
    }
}

/// Checks that the observation's maps have its site's sizes (and that the
/// site is observable), and returns them.
fn check_dims(obs: &Observation) -> Result<Dims, PolicyError> {
    obs.site.check().map_err(PolicyError::Site)?;
    let d = Dims::of(&obs.site);
    check_map(&obs.overhead, "overhead", (d.rows, d.cols))?;
    check_map(&obs.goal, "goal", (d.rows, d.cols))?;
    check_map(&obs.object, "object", (d.n, d.n))?;
    Ok(d)
}

/// Checks that the observation was made at `site`, with maps of its sizes.
pub(crate) fn check_site(obs: &Observation, site: &Site) -> Result<(), PolicyError> {
    if obs.site != *site {
        return Err(PolicyError::OtherSite {
            trained: Box::new(*site),
            got: Box::new(obs.site),
        });
    }
    check_dims(obs).map(|_| ())
}

impl Policy for Baseline {
    fn name(&self) -> &str {
        self.kind.name()
    }

    fn decide(&mut self, obs: &Observation) -> Result<Decision, PolicyError> {
        let d = check_dims(obs)?;
        if self.kind == BaselineKind::Random {
            return Ok(Decision {
                action: Action::Flat(self.rng.random_range(0..d.actions())),
                yaw: 0.0,
                values: None,
            });
        }
        let (values, mask) = self.values_and_mask(obs)?;
        let k = select_rect(&values, &mask, d.ar, d.ac);
        let in_mask_max = values
            .iter()
            .zip(&mask)
            .filter(|(_, &m)| m)
            .map(|(&v, _)| v)
            .fold(f32::NEG_INFINITY, f32::max);
        let shown: Vec<f32> = values
            .iter()
            .zip(&mask)
            .map(|(&v, &m)| if m { -v } else { -(in_mask_max + 0.001) })
            .collect();
        Ok(Decision {
            action: Action::Flat(k),
            yaw: 0.0,
            values: Some(
                Array2::from_shape_vec((d.ar, d.ac), shown)
                    .unwrap_or_else(|_| unreachable!("one value per action")),
            ),
        })
    }
}

/// Valid-mode cross-correlation of `o` (`side × side`, row-major) with the
/// kernel `n` (`k × k`): out[i, j] = Σ_{a,b} o[i + a, j + b]·n[a, b], for
/// 0 ≤ i, j ≤ side − k.
///
/// Computed as one axpy of a whole output row per kernel entry, so the inner
/// loop runs over contiguous memory and vectorises, and zero kernel entries
/// (the pixels the rock does not cover) cost nothing.
pub fn correlate_valid(o: &[f32], side: usize, n: &[f32], k: usize) -> Vec<f32> {
    correlate_valid_rect(o, side, side, n, k)
}

/// [`correlate_valid`] of a `rows × cols` map: (rows − k + 1) × (cols − k + 1) values.
pub fn correlate_valid_rect(o: &[f32], rows: usize, cols: usize, n: &[f32], k: usize) -> Vec<f32> {
    assert!(k <= rows && k <= cols && o.len() == rows * cols && n.len() == k * k);
    let (mr, mc) = (rows - k + 1, cols - k + 1);
    let mut out = vec![0.0f32; mr * mc];
    for a in 0..k {
        for b in 0..k {
            let w = n[a * k + b];
            if w == 0.0 {
                continue;
            }
            for i in 0..mr {
                let src = &o[(i + a) * cols + b..(i + a) * cols + b + mc];
                let dst = &mut out[i * mc..(i + 1) * mc];
                for (d, &s) in dst.iter_mut().zip(src) {
                    *d += w * s;
                }
            }
        }
    }
    out
}

/// The goal mask: placements where the rock's footprint (n > 0) covers at
/// least [`GOAL_MASK_THRESHOLD`] of the most not-yet-filled goal pixels
/// (o < g) any placement covers. All placements when no goal pixel is left.
pub fn goal_mask(o: &[f32], g: &[f32], n: &[f32]) -> Vec<bool> {
    goal_mask_on(o, g, n, &Dims::of(&Site::THESIS))
}

/// [`goal_mask`] on maps of the sizes `d` names.
fn goal_mask_on(o: &[f32], g: &[f32], n: &[f32], d: &Dims) -> Vec<bool> {
    let open: Vec<f32> = o
        .iter()
        .zip(g)
        .map(|(&o, &g)| if o < g { 1.0 } else { 0.0 })
        .collect();
    let foot: Vec<f32> = n.iter().map(|&v| if v > 0.0 { 1.0 } else { 0.0 }).collect();
    // Counts of 0/1 products are exact integers in f32 (≤ 1024).
    let count = correlate_valid_rect(&open, d.rows, d.cols, &foot, d.n);
    let best = count.iter().copied().fold(0.0f32, f32::max);
    let need = GOAL_MASK_THRESHOLD as f32 * best;
    count.iter().map(|&c| c >= need).collect()
}

/// The selection rule: the lowest local minimum of `values` (97 × 97)
/// inside `mask`, a local minimum being a value equal to the minimum of its
/// 3 × 3 neighbourhood with the border padded by 0; if there is none, the
/// lowest value inside the mask; if the mask is empty, the lowest value.
/// Ties go to the first index in row-major order.
pub fn select(values: &[f32], mask: &[bool]) -> usize {
    select_on(values, mask, A)
}

/// The cross-correlation baseline's `k` best proposals on `obs`: its local
/// minima (as in [`select`]) inside the goal mask, lowest first, so the
/// first is the baseline's own choice; where there are fewer than `k`, only
/// those (and where there is none, the baseline's fallback choice alone).
/// Flat action indices.
pub fn cross_correlation_proposals(obs: &Observation, k: usize) -> Result<Vec<usize>, PolicyError> {
    let d = check_dims(obs)?;
    let mut cc = Baseline::new(BaselineKind::CrossCorrelation, 0);
    let (values, mask) = cc.values_and_mask(obs)?;
    let mut minima: Vec<usize> = (0..d.actions())
        .filter(|&q| mask[q] && is_local_min(&values, d.ar, d.ac, q / d.ac, q % d.ac))
        .collect();
    // Stable: ties keep row-major order, as select's do.
    minima.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    minima.truncate(k.max(1));
    if minima.is_empty() {
        minima.push(select_rect(&values, &mask, d.ar, d.ac));
    }
    Ok(minima)
}

/// A policy's `k` best proposals from its value map (`values`: 97 × 97,
/// higher preferred, as [`super::Decision::values`]): the local maxima
/// inside the goal mask, highest first, after `first` (the policy's own
/// choice, always kept). Flat action indices.
pub fn value_proposals(
    obs: &Observation,
    values: &[f32],
    first: usize,
    k: usize,
) -> Result<Vec<usize>, PolicyError> {
    let d = check_dims(obs)?;
    let (ar, ac) = (d.ar, d.ac);
    if values.len() != d.actions() || first >= d.actions() {
        return Err(PolicyError::ValueMap {
            len: values.len(),
            first,
        });
    }
    let g_max = obs.goal.iter().copied().fold(0.0f32, f32::max);
    if g_max <= 0.0 {
        return Err(PolicyError::NoGoal);
    }
    let scaled = |m: &Array2<f32>| m.iter().map(|&v| v / g_max).collect::<Vec<f32>>();
    let mask = goal_mask_on(
        &scaled(&obs.overhead),
        &scaled(&obs.goal),
        &scaled(&obs.object),
        &d,
    );
    // A local maximum over the neighbours that exist (no padding: values
    // of any sign).
    let is_max = |q: usize| {
        let (i, j) = ((q / ac) as i64, (q % ac) as i64);
        (-1i64..=1).all(|di| {
            (-1i64..=1).all(|dj| {
                let (a, b) = (i + di, j + dj);
                !(0..ar as i64).contains(&a)
                    || !(0..ac as i64).contains(&b)
                    || values[a as usize * ac + b as usize] <= values[q]
            })
        })
    };
    let mut maxima: Vec<usize> = (0..d.actions())
        .filter(|&q| q != first && mask[q] && is_max(q))
        .collect();
    maxima.sort_by(|&a, &b| values[b].total_cmp(&values[a]));
    maxima.truncate(k.max(1) - 1);
    maxima.insert(0, first);
    Ok(maxima)
}

/// True when `values[i, j]` is the minimum of its 3 × 3 neighbourhood, the
/// border padded with 0 (the baselines' local minimum).
fn is_local_min(values: &[f32], rows: usize, cols: usize, i: usize, j: usize) -> bool {
    let v = values[i * cols + j];
    for di in -1i64..=1 {
        for dj in -1i64..=1 {
            let (a, b) = (i as i64 + di, j as i64 + dj);
            let u = if (0..rows as i64).contains(&a) && (0..cols as i64).contains(&b) {
                values[a as usize * cols + b as usize]
            } else {
                0.0
            };
            if u < v {
                return false;
            }
        }
    }
    true
}

/// [`select`] on a `side × side` grid of values.
pub fn select_on(values: &[f32], mask: &[bool], side: usize) -> usize {
    select_rect(values, mask, side, side)
}

/// [`select`] on a `rows × cols` grid of values.
pub fn select_rect(values: &[f32], mask: &[bool], rows: usize, cols: usize) -> usize {
    let is_min = |i: usize, j: usize| is_local_min(values, rows, cols, i, j);
    let argmin = |keep: &dyn Fn(usize) -> bool| {
        let mut best: Option<(usize, f32)> = None;
        for (k, &v) in values.iter().enumerate() {
            if keep(k) && best.is_none_or(|(_, b)| v < b) {
                best = Some((k, v));
            }
        }
        best.map(|(k, _)| k)
    };
    argmin(&|k| mask[k] && is_min(k / cols, k % cols))
        .or_else(|| argmin(&|k| mask[k]))
        .or_else(|| argmin(&|_| true))
        .unwrap_or(0)
}

/// The rock's footprint: (row, column, depth) of every covered object pixel.
fn footprint(n: &[f32], side: usize) -> Vec<(usize, usize, f32)> {
    n.iter()
        .enumerate()
        .filter(|(_, &v)| v > 0.0)
        .map(|(k, &v)| (k / side, k % side, v))
        .collect()
}

/// max over the footprint of (o + n) at each placement; 0 with no footprint.
fn height_map(o: &[f32], n: &[f32], d: &Dims) -> Vec<f32> {
    let fp = footprint(n, d.n);
    let mut out = vec![0.0f32; d.actions()];
    for i in 0..d.ar {
        for j in 0..d.ac {
            out[i * d.ac + j] = fp
                .iter()
                .map(|&(a, b, v)| o[(i + a) * d.cols + j + b] + v)
                .fold(0.0, f32::max);
        }
    }
    out
}

/// Σ w·(h0 − h)² with h = o + n over the object window, h0 its max over the
/// footprint, and w ∝ (distance from the window's centre)² on the footprint,
/// normalised to sum 1 (the original's exponents 2 and 2).
fn difference_map(o: &[f32], n: &[f32], d: &Dims) -> Vec<f32> {
    let fp = footprint(n, d.n);
    let c = d.n as f32 / 2.0;
    let mut w: Vec<f32> = fp
        .iter()
        .map(|&(a, b, _)| (a as f32 - c).powi(2) + (b as f32 - c).powi(2))
        .collect();
    let total: f32 = w.iter().sum();
    if total > 0.0 {
        w.iter_mut().for_each(|x| *x /= total);
    }
    let mut out = vec![0.0f32; d.actions()];
    let mut h = vec![0.0f32; fp.len()];
    for i in 0..d.ar {
        for j in 0..d.ac {
            for (hk, &(a, b, v)) in h.iter_mut().zip(&fp) {
                *hk = o[(i + a) * d.cols + j + b] + v;
            }
            let h0 = h.iter().copied().fold(0.0, f32::max);
            out[i * d.ac + j] = h
                .iter()
                .zip(&w)
                .map(|(&x, &wk)| wk * (h0 - x).powi(2))
                .sum();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::observe::{OBJECT_PIXELS as N, OVERHEAD_PIXELS as O};

    fn lcg(seed: &mut u64) -> f32 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 40) as f32 / (1u64 << 24) as f32
    }

    /// The naive 97·97·32·32 loop, the oracle for the fast correlation.
    fn correlate_naive(o: &[f32], n: &[f32]) -> Vec<f32> {
        let mut out = vec![0.0f32; A * A];
        for i in 0..A {
            for j in 0..A {
                let mut s = 0.0f64;
                for a in 0..N {
                    for b in 0..N {
                        s += f64::from(o[(i + a) * O + j + b]) * f64::from(n[a * N + b]);
                    }
                }
                out[i * A + j] = s as f32;
            }
        }
        out
    }

    #[test]
    fn fast_correlation_equals_the_naive_loop() {
        let mut s = 1;
        let o: Vec<f32> = (0..O * O).map(|_| lcg(&mut s)).collect();
        let n: Vec<f32> = (0..N * N)
            .map(|_| {
                let v = lcg(&mut s);
                if v < 0.4 {
                    0.0
                } else {
                    v
                }
            })
            .collect();
        let fast = correlate_valid(&o, O, &n, N);
        let slow = correlate_naive(&o, &n);
        for (a, b) in fast.iter().zip(&slow) {
            assert!((a - b).abs() <= 1e-4 * b.abs().max(1.0), "{a} vs {b}");
        }
    }

    #[test]
    fn selection_prefers_the_lowest_local_minimum_in_the_mask() {
        let mut v = vec![0.5f32; A * A];
        v[10 * A + 10] = 0.2; // a local minimum, outside the mask
        v[40 * A + 40] = 0.3; // a local minimum inside
        v[50 * A + 50] = 0.25; // lower, inside, but a neighbour is lower still
        v[50 * A + 51] = 0.1; // the neighbour is outside the mask
        let mut mask = vec![false; A * A];
        for i in 30..60 {
            for j in 30..51 {
                mask[i * A + j] = true;
            }
        }
        assert_eq!(select(&v, &mask), 40 * A + 40);
        // No local minimum in the mask (values rise towards the padded border
        // only through the mask's edge): the lowest value in the mask.
        let ramp: Vec<f32> = (0..A * A).map(|k| 1.0 + (k % A) as f32).collect();
        let mut mask = vec![false; A * A];
        mask[5 * A + 7] = true;
        mask[5 * A + 9] = true;
        assert_eq!(select(&ramp, &mask), 5 * A + 7);
        // Border values are never minima while positive (padding is 0).
        let mut border = vec![1.0f32; A * A];
        border[3] = 0.5;
        border[40 * A + 40] = 0.9;
        assert_eq!(select(&border, &vec![true; A * A]), 40 * A + 40);
    }

    #[test]
    fn goal_mask_keeps_placements_that_cover_most_of_the_open_goal() {
        let mut g = vec![0.0f32; O * O];
        for u in 40..80 {
            for v in 40..80 {
                g[u * O + v] = 1.0;
            }
        }
        let o = vec![0.0f32; O * O];
        let mut n = vec![0.0f32; N * N];
        for a in 8..24 {
            for b in 8..24 {
                n[a * N + b] = 0.2;
            }
        }
        let mask = goal_mask(&o, &g, &n);
        // The footprint (rows/cols 8..24 of the window) fully inside the goal:
        // i + 8 ≥ 40 and i + 24 ≤ 80, i.e. 32 ≤ i ≤ 56.
        assert!(mask[32 * A + 32] && mask[56 * A + 56] && mask[44 * A + 50]);
        assert!(!mask[0] && !mask[20 * A + 44]);
        // Filled goal pixels no longer count.
        let full = g.clone();
        assert!(goal_mask(&full, &g, &n).iter().all(|&m| m));
    }
}
