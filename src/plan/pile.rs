//! Choosing from a pile: which stone goes next and on which face, before
//! the planner decides where ([`super::Scene::plan_pile`]).
//!
//! Simulating every stone of a pile on every face at every yaw costs a pile
//! of eight about 24 times one stone's plan. A dry pass first scores each
//! (stone, face) on the maps alone: the cross-correlation baseline's place
//! for it at each yaw, the stone laid there by the placing formula (its
//! bottom onto the overhead map, its top surface drawn over it) and the IoU
//! with the goal that would give. Only the best few forms are simulated.

use super::PlanError;
use crate::env::metrics::iou;
use crate::env::observe::{rasterize, Surface};
use crate::env::{Action, StackEnv};
use crate::policy::baselines::cross_correlation_proposals;
use crate::rock::Rock;
use rayon::prelude::*;

/// Forms kept from the dry pass by default: one. The dry pass then chooses
/// the stone and its face, and the simulation the yaw and the place. On the
/// scans measured (`docs/scans.md`, "A pile") keeping one form built walls
/// of higher IoU than keeping three, in a third of the time.
pub const PILE_KEEP: usize = 1;

/// A stone of the queue turned onto one of its stable poses.
#[derive(Clone, Debug)]
pub(crate) struct Turn {
    /// The stone's place in the queue (its index in the pile).
    pub queued: usize,
    /// Which of its stable poses ([`Rock::stable_poses`], most probable first).
    pub face: usize,
    /// The turn from the stone as given to the copy (x, y, z, w).
    pub rotation: [f64; 4],
    /// The turned copy.
    pub rock: Rock,
}

/// The `faces` most probable resting faces (at least one) of each stone of
/// `stones`, numbered by their place in it.
pub(crate) fn turns(stones: &[Rock], faces: usize) -> Vec<Turn> {
    stones
        .iter()
        .enumerate()
        .flat_map(|(queued, stone)| {
            stone
                .stable_poses()
                .into_iter()
                .take(faces.max(1))
                .enumerate()
                .map(move |(face, p)| Turn {
                    queued,
                    face,
                    rotation: p.rotation_xyzw,
                    rock: stone.resting_on(&p),
                })
        })
        .collect()
}

/// The dry pass: each of `turns` scored by the best IoU with `env`'s goal
/// that the cross-correlation baseline's place for it reaches at any of
/// `yaws` evenly spaced yaws, laid by the placing formula on the current
/// maps. Returns the indices into `turns` of the `keep` best (at least
/// one), best first; ties keep the turns' order.
pub(crate) fn prune(
    env: &StackEnv,
    turns: &[Turn],
    yaws: usize,
    keep: usize,
) -> Result<Vec<usize>, PlanError> {
    if turns.len() <= keep {
        return Ok((0..turns.len()).collect());
    }
    let maps = Maps {
        obs: env.observation()?,
        ground: env.ground_heights().map(<[f64]>::to_vec),
        goal: env.goal(),
    };
    let yaws = yaws.max(1);
    let scores: Vec<f64> = turns
        .par_iter()
        .map(|t| {
            (0..yaws)
                .map(|y| maps.dry_iou(&t.rock, std::f64::consts::TAU * y as f64 / yaws as f64))
                .try_fold(f64::NEG_INFINITY, |best, s| s.map(|s| best.max(s)))
        })
        .collect::<Result<_, PlanError>>()?;
    let mut order: Vec<usize> = (0..turns.len()).collect();
    order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]));
    order.truncate(keep.max(1));
    Ok(order)
}

/// What the dry pass reads of the scene: its observation, the scanned
/// ground's heights (if any) and the goal.
struct Maps {
    obs: crate::env::Observation,
    ground: Option<Vec<f64>>,
    goal: crate::env::goal::Goal,
}

impl Maps {
    /// The IoU with the goal once `rock` is laid at `yaw` where the
    /// cross-correlation baseline would put it: its centre of mass at the
    /// placing formula's height, its top surface drawn onto the overhead
    /// map, nothing simulated.
    fn dry_iou(&self, rock: &Rock, yaw: f64) -> Result<f64, PlanError> {
        let site = self.obs.site;
        let mesh = crate::env::stack::turned(rock, yaw);
        let n = site.object_pixels;
        let object: Vec<f64> = site.object_map(&mesh);
        let mut obs = self.obs.clone();
        obs.object = ndarray::Array2::from_shape_fn((n, n), |(k, l)| object[k * n + l] as f32);
        let a = cross_correlation_proposals(&obs, 1)?[0];
        let (i, j) = site.action_pixel(Action::Flat(a)).ok_or(PlanError::Env(
            crate::env::EnvError::Action(Action::Flat(a)),
        ))?;
        let mut map: Vec<f64> = obs.overhead.iter().map(|&v| v as f64).collect();
        let Some([_, _, z]) = site.placing_position(&map, &object, i, j) else {
            return Ok(f64::NEG_INFINITY);
        };
        let top = rasterize(
            &mesh.vertices,
            &mesh.triangles,
            &site.object_grid(),
            Surface::Top,
        );
        for (k, t) in top.iter().enumerate() {
            if let Some(t) = t {
                let cell = &mut map[(i + k / n) * site.cols + j + k % n];
                // The formula places the centre of mass; the map is of the mesh frame.
                *cell = cell.max(z + t - rock.com[2]).min(site.max_z);
            }
        }
        let built = match &self.ground {
            Some(base) => crate::env::ground::above(&map, base),
            None => map,
        };
        Ok(iou(&built, &self.goal, &site))
    }
}
