//! A wall of given stones, planned and placed one after another in a
//! simulated scene: what a robot team does with its own scans (the
//! `drystack wall` command).
//!
//! Each stone in turn is planned with [`Scene::plan_faces`] (the planner
//! chooses the face it rests on and the yaw), then placed by simulation
//! ([`Scene::settle_rock`]) from the planned placing pose, so that the
//! scene holds it, and every rock it moved, at rest. The plan's own
//! simulation predicted that rest; the difference is the prediction error.

use super::{Lookahead, LookaheadConfig, PlanError, Scene, SceneError};
use crate::bullet::Pose;
use crate::env::metrics::{average_discount, pose_distance};
use crate::rock::Rock;
use std::time::Instant;

/// How the wall is planned.
#[derive(Clone, Debug)]
pub struct WallOptions {
    /// Resting faces tried for each stone: its most probable stable poses.
    pub faces: usize,
    /// The planner's settings (its proposals are tried on every face).
    pub planner: LookaheadConfig,
    /// The planner's seed.
    pub seed: u64,
    /// For a pile ([`build_pile`]): the (stone, face) forms the dry pass
    /// keeps for simulation at each step.
    pub keep: usize,
}

impl Default for WallOptions {
    /// Three faces, three proposals at each of four yaws, each simulated in
    /// the fast physics: 36 simulations a stone.
    fn default() -> Self {
        WallOptions {
            faces: 3,
            planner: LookaheadConfig {
                candidates: 3,
                yaws: 4,
                physics: Some(crate::bullet::PhysicsMode::Fast),
                ..LookaheadConfig::default()
            },
            seed: 1,
            keep: super::pile::PILE_KEEP,
        }
    }
}

/// One stone of the wall: where the planner put it and where it came to rest.
#[derive(Clone, Debug, serde::Serialize)]
pub struct WallStone {
    /// The stone's name (its file's stem for a scan).
    pub name: String,
    /// Its index in the pile it was chosen from ([`build_pile`]); `None`
    /// for stones placed in the order given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pile_index: Option<usize>,
    /// Which stable pose it went down on (0: the most probable).
    pub face: Option<usize>,
    /// Its yaw, rad.
    pub yaw: f64,
    /// The planned placing pose of its centre of mass (m, unit quaternion x, y, z, w).
    pub placing: Pose,
    /// Its centre-of-mass pose at rest once placed.
    pub rest: Pose,
    /// The pose of its source file's frame at rest: the transform that takes
    /// the scan's points to where the stone lies.
    pub source_rest: Pose,
    /// The rest the plan's simulation predicted, when it did not blow up.
    pub predicted: Option<Pose>,
    /// Distance between the predicted and the actual centre-of-mass rest, m.
    pub position_error: Option<f64>,
    /// Angle between the predicted and the actual rest orientation, rad.
    pub angle_error: Option<f64>,
    /// The placement error the stone was placed with (the scene's
    /// [`crate::env::EnvConfig::placement_noise`]); `None`: placed exactly.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub placement_error: Option<crate::env::PlacementError>,
    /// Wall time of the decision (the plan alone), s.
    pub decision_s: f64,
    /// Proposals the planner simulated.
    pub proposals: usize,
    /// The wall's IoU with the goal once this stone rests.
    pub iou: f64,
}

/// Why a wall could not be built.
#[derive(Debug, thiserror::Error)]
pub enum WallError {
    /// The planner refused its settings.
    #[error("the planner")]
    Planner(#[source] PlanError),
    /// Planning a stone failed.
    #[error("stone {index} ({name}): the plan failed")]
    Plan {
        /// Its place in the list.
        index: usize,
        /// Its name.
        name: String,
        /// What failed.
        #[source]
        source: PlanError,
    },
    /// Placing a stone at its planned pose failed.
    #[error("stone {index} ({name}): placing it failed")]
    Place {
        /// Its place in the list.
        index: usize,
        /// Its name.
        name: String,
        /// What failed.
        #[source]
        source: SceneError,
    },
}

/// Plans and places `stones` in order onto `scene` (which must have a
/// goal), calling `progress` after each. Where the scene's configuration
/// has a placement-error model, each stone is placed with a draw of it
/// (a stream of the options' seed, apart from the planner's) and the next
/// plan starts from the scene as it came to rest. On error the scene holds
/// the stones placed before the one that failed.
pub fn build_wall(
    scene: &mut Scene,
    stones: &[Rock],
    options: &WallOptions,
    mut progress: impl FnMut(&WallStone),
) -> Result<Vec<WallStone>, WallError> {
    let mut builder = Builder::new(scene, options)?;
    let mut out = Vec::with_capacity(stones.len());
    for (index, stone) in stones.iter().enumerate() {
        let t0 = Instant::now();
        let plan = builder
            .scene
            .plan_faces(stone, options.faces, Vec::new(), &builder.planner)
            .map_err(|source| WallError::Plan {
                index,
                name: stone.name.clone(),
                source,
            })?;
        let placed = builder.place(index, stone, &plan, t0.elapsed().as_secs_f64())?;
        progress(&placed);
        out.push(placed);
    }
    Ok(out)
}

/// [`build_wall`] for a pile whose order the planner chooses: at each step
/// it plans which remaining stone of `pile` goes next, on which face, at
/// what yaw and where ([`Scene::plan_pile`], the dry pass keeping
/// [`WallOptions::keep`] forms), until each stone is placed once.
/// [`WallStone::pile_index`] says which it took. Errors name the stone by
/// its index in `pile`.
pub fn build_pile(
    scene: &mut Scene,
    pile: &[Rock],
    options: &WallOptions,
    mut progress: impl FnMut(&WallStone),
) -> Result<Vec<WallStone>, WallError> {
    let mut builder = Builder::new(scene, options)?;
    // Each stone's stable poses and turned copies, once for the whole pile.
    let all_turns = super::pile::turns(pile, options.faces);
    let mut left: Vec<usize> = (0..pile.len()).collect();
    let mut out = Vec::with_capacity(pile.len());
    while !left.is_empty() {
        let t0 = Instant::now();
        let stones: Vec<Rock> = left.iter().map(|&k| pile[k].clone()).collect();
        // `left` stays in pile order, so these are the turns of `stones`, renumbered.
        let turns: Vec<super::pile::Turn> = all_turns
            .iter()
            .filter_map(|t| {
                let at = left.iter().position(|&k| k == t.queued)?;
                Some(super::pile::Turn {
                    queued: at,
                    ..t.clone()
                })
            })
            .collect();
        let plan = builder
            .scene
            .plan_pile_turned(&stones, &turns, options.keep, &builder.planner)
            .map_err(|source| WallError::Plan {
                index: left[0],
                name: pile[left[0]].name.clone(),
                source,
            })?;
        let index = left.remove(plan.rock);
        let mut placed = builder.place(index, &pile[index], &plan, t0.elapsed().as_secs_f64())?;
        placed.pile_index = Some(index);
        progress(&placed);
        out.push(placed);
    }
    Ok(out)
}

/// What placing one stone after another needs: the scene, the planner and
/// the placement error's stream.
struct Builder<'s> {
    scene: &'s mut Scene,
    planner: Lookahead,
    noise: crate::env::PlacementNoise,
    errors: rand_chacha::ChaCha8Rng,
}

impl<'s> Builder<'s> {
    fn new(scene: &'s mut Scene, options: &WallOptions) -> Result<Builder<'s>, WallError> {
        use rand::SeedableRng;
        let planner =
            Lookahead::new(options.planner.clone(), options.seed).map_err(WallError::Planner)?;
        let noise = scene.placement_noise();
        let mut errors = rand_chacha::ChaCha8Rng::seed_from_u64(options.seed);
        errors.set_stream(1);
        Ok(Builder {
            scene,
            planner,
            noise,
            errors,
        })
    }

    /// Places `stone` (number `index`) as `plan` says, with a draw of the
    /// placement error when the scene has a model, and reports it.
    fn place(
        &mut self,
        index: usize,
        stone: &Rock,
        plan: &super::ScenePlacement,
        decision_s: f64,
    ) -> Result<WallStone, WallError> {
        let error = (!self.noise.is_none()).then(|| self.noise.draw(&mut self.errors));
        let rest = match error {
            Some(e) => self.scene.place_planned(stone, plan, e),
            None => self.scene.settle_rock(stone, plan.pose),
        }
        .map_err(|source| WallError::Place {
            index,
            name: stone.name.clone(),
            source,
        })?;
        let predicted = plan.prediction.map(|p| p.rest);
        let errors = predicted.map(|p| pose_distance(&p, &rest));
        Ok(WallStone {
            name: stone.name.clone(),
            pile_index: None,
            face: plan.face,
            yaw: plan.yaw,
            placing: plan.pose,
            rest,
            source_rest: stone.source_pose(&rest),
            predicted,
            position_error: errors.map(|e| e.0),
            angle_error: errors.map(|e| e.1),
            placement_error: error,
            decision_s,
            proposals: plan.proposals,
            iou: self.scene.iou().unwrap_or(0.0),
        })
    }
}

/// The wall's average discount AD (the thesis's stability metric): each
/// stone's displacement from its rest when it was placed (`stones`, in
/// order) to its pose in `scene` now, the scene's site setting the scale.
pub fn wall_ad(scene: &Scene, stones: &[WallStone]) -> f64 {
    let placed: Vec<Pose> = stones.iter().map(|s| s.rest).collect();
    let now: Vec<Pose> = scene.rocks().map(|(_, p)| p).collect();
    // The scene's first rocks may predate the wall.
    let offset = now.len().saturating_sub(placed.len());
    average_discount(&placed, &now[offset..], scene.site())
}

/// The object-map side (m) that sees every one of `stones` whole at any
/// face and yaw: twice the largest distance of a vertex from its centre of
/// mass, plus the distance of that centre from the mesh frame's origin (the
/// object map is centred on the origin and turns about the centre of mass).
pub fn stone_size(stones: &[Rock]) -> f64 {
    stones
        .iter()
        .map(|r| {
            let c = r.com;
            let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let reach = r
                .shape()
                .vertices
                .iter()
                .map(|v| norm([v[0] - c[0], v[1] - c[1], v[2] - c[2]]))
                .fold(0.0, f64::max);
            2.0 * (reach + norm(c))
        })
        .fold(0.0, f64::max)
}

/// The goal sized to `stones` on `site`: a wall `height` m high and as deep
/// (across, along y) as the stones' median middle extent, long enough (along
/// x) to hold the space they take up in a wall (the sum of their oriented
/// boxes' volumes: a dry wall holds its stones and the voids between them),
/// laid from the site's low-x end and centred across. The margin at that
/// end is the larger of 5 % of the site's length and the stones' median
/// largest extent, so that a stone at the goal's end does not overhang the
/// site (or a scanned ground's edge); the length is cut at the same margin
/// from the far end. Returns x0, y0, x1, y1, m.
pub fn pile_goal(stones: &[Rock], site: &crate::env::Site, height: f64) -> [f64; 4] {
    let (w, d) = (site.width(), site.depth());
    let boxes: Vec<[f64; 3]> = stones.iter().map(|r| r.obb().extents).collect();
    let median = |k: usize| {
        let mut v: Vec<f64> = boxes.iter().map(|e| e[k]).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied()
    };
    let across = median(1).unwrap_or(0.5 * d).clamp(2.0 * site.pixel, d);
    let volume: f64 = boxes.iter().map(|e| e[0] * e[1] * e[2]).sum();
    let margin = (0.05 * w).max(median(0).unwrap_or(0.0)).min(0.25 * w);
    let along = (volume / (height * across)).clamp(2.0 * site.pixel, w - 2.0 * margin);
    let y0 = 0.5 * (d - across);
    [margin, y0, margin + along, y0 + across]
}

/// The wall's contact graph: of the scene's rocks from `first` on (the
/// wall's stones; earlier ones are not counted), how many touch another of
/// them, and how many stand in the largest connected group, two stones
/// touching when their shapes come within [`super::SCENE_TOLERANCE`].
pub fn contact_groups(scene: &Scene, first: usize) -> (usize, usize) {
    let n = scene.rocks().len().saturating_sub(first);
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut k: usize) -> usize {
        while parent[k] != k {
            parent[k] = parent[parent[k]];
            k = parent[k];
        }
        k
    }
    let mut touching = vec![false; n];
    for (a, b) in scene.contacts(super::SCENE_TOLERANCE) {
        if a < first {
            continue;
        }
        let (a, b) = (a - first, b - first);
        touching[a] = true;
        touching[b] = true;
        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
        parent[ra] = rb;
    }
    let mut sizes = vec![0usize; n];
    for k in 0..n {
        let r = root(&mut parent, k);
        sizes[r] += 1;
    }
    let largest = sizes.into_iter().max().unwrap_or(0);
    (touching.iter().filter(|&&t| t).count(), largest)
}
