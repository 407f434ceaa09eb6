//! Policies that observe at a coarser resolution than the environment.
//!
//! The environment always renders the thesis's maps (pixel 1/256 m: 128 ×
//! 128 overhead and goal maps, 32 × 32 object maps) and places, scores and
//! simulates exactly as the thesis does. A policy at `factor` f sees maps of
//! side 128 / f and 32 / f, each pixel the maximum of an f × f block (the
//! highest surface, so that a coarse map never hides an obstacle), and its
//! action (i, j) on the grid of side 96 / f + 1 is the environment's action
//! (f·i, f·j): the coarse object map then lies over the coarse overhead map
//! exactly where the fine one lies over the fine one.
//!
//! The reference's `resolution_factor` did this by rendering coarser maps;
//! here only the policy's view changes, so a coarse policy's IoU_30 and
//! AD_30 compare directly with Table 1.

use super::PolicyError;
use crate::env::observe::{ACTION_SIDE, OBJECT_PIXELS, OVERHEAD_PIXELS};
use crate::env::{Action, Observation};
use ndarray::Array2;

/// The factor a network with `overhead` × `overhead` and `object` ×
/// `object` inputs observes at: 128 / overhead, which must also be 32 / object.
pub fn factor_for(overhead: usize, object: usize) -> Result<usize, PolicyError> {
    let ok = overhead > 0
        && object > 0
        && OVERHEAD_PIXELS.is_multiple_of(overhead)
        && OVERHEAD_PIXELS / overhead == OBJECT_PIXELS / object.max(1)
        && OBJECT_PIXELS.is_multiple_of(object);
    if !ok {
        return Err(PolicyError::Resolution { overhead, object });
    }
    Ok(OVERHEAD_PIXELS / overhead)
}

/// The side of the action grid at `factor`: 96 / factor + 1.
pub fn action_side(factor: usize) -> usize {
    (ACTION_SIDE - 1) / factor + 1
}

/// `map` reduced by the maximum over `factor` × `factor` blocks; sides must
/// be multiples of `factor`.
pub fn downsample_max(map: &Array2<f32>, factor: usize) -> Array2<f32> {
    if factor == 1 {
        return map.clone();
    }
    let (r, c) = map.dim();
    let mut out = Array2::<f32>::from_elem((r / factor, c / factor), f32::NEG_INFINITY);
    for ((i, j), &v) in map.indexed_iter() {
        let o = &mut out[(i / factor, j / factor)];
        if v > *o {
            *o = v;
        }
    }
    out
}

/// The observation as a policy at `factor` sees it.
pub fn downsample(obs: &Observation, factor: usize) -> Observation {
    let s = obs.site;
    Observation {
        overhead: downsample_max(&obs.overhead, factor),
        goal: downsample_max(&obs.goal, factor),
        object: downsample_max(&obs.object, factor),
        site: crate::env::Site {
            pixel: s.pixel * factor as f64,
            rows: s.rows / factor,
            cols: s.cols / factor,
            object_pixels: s.object_pixels / factor,
            max_z: s.max_z,
        },
    }
}

/// The environment's action for action (i, j) of a policy at `factor`.
pub fn to_env_action(i: usize, j: usize, factor: usize) -> Action {
    Action::Pixel(i * factor, j * factor)
}

/// A coarse `side × side` value map (row-major) spread onto the
/// environment's 97 × 97 actions, each action taking the value of the
/// coarse action nearest below it, for pictures.
pub fn upsample_values(values: &[f32], side: usize, factor: usize) -> Array2<f32> {
    Array2::from_shape_fn((ACTION_SIDE, ACTION_SIDE), |(i, j)| {
        let (a, b) = ((i / factor).min(side - 1), (j / factor).min(side - 1));
        values[a * side + b]
    })
}
