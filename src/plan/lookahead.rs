//! A physics-checked planner: it proposes placements (position and yaw)
//! from the cross-correlation baseline, tries each on a fork of the
//! environment ([`StackEnv::fork`]), lets the baseline place the rocks that
//! follow there too (stand-ins drawn from the rock set for the rocks it may
//! not know), and takes the proposal whose simulated outcome scores best.
//!
//! Unlike a [`crate::policy::Policy`], which sees only the maps, the planner
//! needs the scene itself: [`Lookahead::plan`] takes the environment and its
//! answer goes to [`StackEnv::step_with_yaw`].

use super::robust::{Outcome, Sampling, Spread};
use super::settings::JITTER;
pub use super::settings::{LookaheadConfig, Proposer, MAX_JITTER, MAX_NOISE_SAMPLES};
use super::PlanError;
use crate::bullet::Pose;
use crate::env::{Action, Observation, PlacementError, StackEnv, Step};
use crate::policy::baselines::{cross_correlation_proposals, value_proposals};
use crate::policy::qnet::QPolicy;
use crate::policy::{Baseline, BaselineKind, Policy};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// The planner's choice for the rock to place.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Which rock to place: its place in the episode's queue (0: the next
    /// rock; more only with [`LookaheadConfig::choose_rock`]), for
    /// [`StackEnv::choose_next`] before the step.
    pub rock: usize,
    /// Which of the faces given to [`Lookahead::plan_faces`] (or the forms
    /// given to [`Lookahead::plan_forms`]) the rock goes down on: its index
    /// in that list; 0 for [`Lookahead::plan`].
    pub face: usize,
    /// That face's rock-set index; `None` for [`Lookahead::plan`].
    pub face_rock: Option<usize>,
    /// Where to place it.
    pub action: Action,
    /// At what yaw, rad (for [`StackEnv::step_with_yaw`]).
    pub yaw: f64,
    /// Its simulated outcome's score.
    pub score: f64,
    /// Proposals simulated.
    pub proposals: usize,
    /// What the simulation predicts of the planned step itself (before any
    /// look-ahead): `None` when it blew up. A robust plan's is its first
    /// sampled execution's.
    pub prediction: Option<Prediction>,
    /// A robust plan's sampled outcomes ([`LookaheadConfig::noise_samples`]):
    /// the predicted mean and spread of its score under placement error;
    /// `None` when each proposal was simulated once.
    pub spread: Option<Spread>,
    /// Every proposal simulated, in the order proposed (rock, yaw, the
    /// proposer's rank), with its outcome: what a network learns from.
    pub candidates: Vec<Candidate>,
}

/// One simulated proposal of a [`Plan`] and its outcome.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// The queued rock it places (as [`Plan::rock`]).
    pub rock: usize,
    /// The face it places the rock on (as [`Plan::face`]).
    pub face: usize,
    /// Where.
    pub action: Action,
    /// At what yaw, rad.
    pub yaw: f64,
    /// Index of the yaw among the planner's n (yaw = 2π·index / n).
    pub yaw_index: usize,
    /// Its simulated outcome's score (−∞ when the simulation blew up).
    pub score: f64,
    /// What the simulation predicts of the step itself; `None` when it blew up.
    pub prediction: Option<Prediction>,
    /// Its sampled outcomes, under placement error ([`Plan::spread`]); a
    /// proposal dropped by the screening has only the screening samples.
    pub spread: Option<Spread>,
}

/// The simulated outcome of a planned step, to compare with the step taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// The placed rock's centre-of-mass pose at rest (m, unit quaternion).
    pub rest: Pose,
    /// IoU_t after the step.
    pub iou: f64,
    /// AD_t after the step.
    pub ad: f64,
}

/// The look-ahead planner; deterministic for its seed whatever the thread
/// count (each proposal's stand-ins come from its own stream).
pub struct Lookahead {
    config: LookaheadConfig,
    seed: u64,
    /// The network, for [`Proposer::Learned`] and the value.
    network: Option<QPolicy>,
    /// A network of its own for the value ([`Lookahead::with_value_network`]).
    value_network: Option<QPolicy>,
}

impl Lookahead {
    /// A planner with `config` and `seed` (for the stand-in rocks); the
    /// shipped network ([`QPolicy::learned`]) proposes where the settings
    /// ask for a network's proposals, and the shipped value network
    /// ([`QPolicy::learned_value`]) values where they give the value a
    /// weight.
    pub fn new(config: LookaheadConfig, seed: u64) -> Result<Lookahead, PlanError> {
        config.validate()?;
        let shipped = |q: Result<QPolicy, crate::policy::qnet::QNetError>| {
            q.map_err(|e| PlanError::Policy(e.into()))
        };
        let network = if config.proposer != Proposer::CrossCorrelation {
            Some(shipped(QPolicy::learned())?)
        } else {
            None
        };
        let value_network = if config.value_weight != 0.0 {
            Some(shipped(QPolicy::learned_value())?)
        } else {
            None
        };
        Ok(Lookahead {
            config,
            seed,
            network,
            value_network,
        })
    }

    /// [`Lookahead::new`] with `network` as the one that proposes (with
    /// [`Proposer::Learned`] or [`Proposer::Both`]) and values (with a
    /// `value_weight`), unless [`Lookahead::with_value_network`] gives the
    /// value a network of its own.
    pub fn with_network(
        config: LookaheadConfig,
        seed: u64,
        network: QPolicy,
    ) -> Result<Lookahead, PlanError> {
        config.validate()?;
        Ok(Lookahead {
            config,
            seed,
            network: Some(network),
            value_network: None,
        })
    }

    /// This planner with `value` as the network whose value V of the state a
    /// candidate leaves is added to its score (weight
    /// [`LookaheadConfig::value_weight`]), the other network still
    /// proposing: a value trained apart from the proposals
    /// ([`crate::learn::imitate::ImitateConfig::value_steps`]).
    pub fn with_value_network(mut self, value: QPolicy) -> Lookahead {
        self.value_network = Some(value);
        self
    }

    /// The settings.
    pub fn config(&self) -> &LookaheadConfig {
        &self.config
    }

    /// The best proposal for the rock `env` places next, by simulation on
    /// forks of `env` (all cores), which itself is left as it is.
    pub fn plan(&self, env: &StackEnv) -> Result<Plan, PlanError> {
        self.plan_among(env, &[])
    }

    /// [`Lookahead::plan`] for a rock that may go down on any of several
    /// faces: `faces` are rock-set indices of the next rock's turned copies
    /// ([`crate::rock::Rock::resting_on`] its stable poses), each proposed
    /// at every yaw; [`Plan::face`] says which won. The queue's next rock
    /// is not placed itself unless it is among them. An empty list is
    /// [`Lookahead::plan`]. Refused with [`LookaheadConfig::choose_rock`]
    /// (a choice of rock and of face at once is not offered).
    pub fn plan_faces(&self, env: &StackEnv, faces: &[usize]) -> Result<Plan, PlanError> {
        let forms: Vec<(usize, usize)> = faces.iter().map(|&f| (0, f)).collect();
        self.plan_forms(env, &forms)
    }

    /// [`Lookahead::plan_faces`] over several queued rocks at once: each of
    /// `forms` is (the queued rock's place in the queue, the rock-set index
    /// of its turned copy), each proposed at every yaw; [`Plan::rock`] and
    /// [`Plan::face`] (the winning form's index in `forms`) say which won.
    /// What a planner choosing from a pile asks. An empty list is
    /// [`Lookahead::plan`]. Refused with [`LookaheadConfig::choose_rock`]
    /// (the forms name the rocks already).
    pub fn plan_forms(&self, env: &StackEnv, forms: &[(usize, usize)]) -> Result<Plan, PlanError> {
        if !forms.is_empty() && self.config.choose_rock {
            return Err(PlanError::Config(
                "faces and choose_rock cannot be combined: choose the rock first",
            ));
        }
        let n = env.config().rocks.len();
        if let Some(&(_, bad)) = forms.iter().find(|&&(_, f)| f >= n) {
            return Err(PlanError::Env(crate::env::EnvError::Rock(
                crate::rock::RockError::Index { index: bad, len: n },
            )));
        }
        let left = env.episode_rocks().len().saturating_sub(env.placed());
        if let Some(&(bad, _)) = forms.iter().find(|&&(r, _)| r >= left.max(1)) {
            return Err(PlanError::Env(crate::env::EnvError::Rock(
                crate::rock::RockError::Index {
                    index: bad,
                    len: left,
                },
            )));
        }
        self.plan_among(env, forms)
    }

    fn plan_among(&self, env: &StackEnv, turned: &[(usize, usize)]) -> Result<Plan, PlanError> {
        let t = env.placed();
        let proposals = self.proposals_of(env, turned)?;
        let outcomes = self.outcomes_of(env, &proposals, t)?;
        let mut best: Option<usize> = None;
        let mut candidates = Vec::with_capacity(proposals.len());
        for (k, (o, p)) in outcomes.iter().zip(&proposals).enumerate() {
            if o.eligible && best.is_none_or(|b| o.score > outcomes[b].score) {
                best = Some(k);
            }
            candidates.push(Candidate {
                rock: p.rock,
                face: p.face_index,
                action: p.action,
                yaw: p.yaw,
                yaw_index: p.yaw_index,
                score: o.score,
                prediction: o.prediction,
                spread: o.spread,
            });
        }
        let k = best.ok_or(PlanError::NothingToPlace)?;
        Ok(Plan {
            rock: proposals[k].rock,
            face: proposals[k].face_index,
            face_rock: proposals[k].face,
            action: proposals[k].action,
            yaw: proposals[k].yaw,
            score: outcomes[k].score,
            proposals: proposals.len(),
            prediction: outcomes[k].prediction,
            spread: outcomes[k].spread,
            candidates,
        })
    }

    /// Every proposal: each form (a queued rock, or a turned copy of `turned`)
    /// at each yaw, placed where the proposer puts it.
    fn proposals_of(
        &self,
        env: &StackEnv,
        turned: &[(usize, usize)],
    ) -> Result<Vec<Proposal>, PlanError> {
        let c = &self.config;
        let yaws: Vec<f64> = (0..c.yaws)
            .map(|k| std::f64::consts::TAU * k as f64 / c.yaws as f64)
            .collect();
        let base = env.observation()?;
        let left = env.episode_rocks().len().saturating_sub(env.placed());
        let choices = if c.choose_rock {
            c.visible_rocks.min(left).max(1)
        } else {
            1
        };
        if env.next_rock()?.is_none() {
            return Err(PlanError::NothingToPlace);
        }
        // (queued rock, form): the turned copies given, or each queued rock as it is.
        let forms: Vec<(usize, Option<usize>)> = if turned.is_empty() {
            (0..choices).map(|r| (r, None)).collect()
        } else {
            turned
                .iter()
                .enumerate()
                .map(|(f, &(r, _))| (r, Some(f)))
                .collect()
        };
        let object_map = |rock: usize, face: Option<usize>, yaw: f64| match face {
            Some(f) => Ok(env.object_map_of(turned[f].1, yaw)?),
            None => env
                .queued_object_map(rock, yaw)?
                .ok_or(PlanError::NothingToPlace),
        };
        let mut proposals: Vec<Proposal> = Vec::new();
        for &(rock, face) in &forms {
            // A network of several yaws scores them all in one pass.
            let maps = match &self.network {
                Some(q)
                    if c.proposer != Proposer::CrossCorrelation && q.net().config().yaws > 1 =>
                {
                    let mut obs = base.clone();
                    obs.object = object_map(rock, face, 0.0)?;
                    q.value_maps(&obs)?
                }
                _ => Vec::new(),
            };
            for (yaw_index, &yaw) in yaws.iter().enumerate() {
                let mut obs = base.clone();
                obs.object = object_map(rock, face, yaw)?;
                // The network's own map of this yaw, where it scores it.
                let own = (yaw_index * maps.len() % c.yaws == 0)
                    .then(|| maps.get(yaw_index * maps.len() / c.yaws))
                    .flatten();
                for a in self.propose(&obs, own)? {
                    proposals.push(Proposal {
                        rock,
                        face: face.map(|f| turned[f].1),
                        face_index: face.unwrap_or(0),
                        action: Action::Flat(a),
                        yaw,
                        yaw_index,
                    });
                }
            }
        }
        Ok(proposals)
    }

    /// Each proposal's outcome: simulated once (with its jitter copies), or
    /// over the placement errors sampled for step `t`.
    fn outcomes_of(
        &self,
        env: &StackEnv,
        proposals: &[Proposal],
        t: usize,
    ) -> Result<Vec<Outcome<Prediction>>, PlanError> {
        let c = &self.config;
        // The stand-ins: the same for every proposal, so that proposals
        // compete on the same future; a stream per episode step.
        let stand_ins = self.stand_ins(env, t);
        // An environment is not shared between threads, its snapshot is:
        // each thread makes the forks it simulates.
        let mut snapshot = env.snapshot()?;
        if let Some(mode) = c.physics {
            snapshot.set_physics(mode.settings());
        }
        Ok(match c.noise_in(env) {
            Some(model) => {
                let side = env.site().width().min(env.site().depth());
                model.validate(side).map_err(crate::env::EnvError::from)?;
                let sampling = Sampling::of(c, self.seed);
                let draws = sampling.draws(model, t);
                sampling.outcomes(proposals.len(), &draws, |p, e| {
                    self.simulate(snapshot.fork()?, &proposals[p], &stand_ins, Some(e))
                })?
            }
            None => proposals
                .par_iter()
                .map(|p| {
                    let (score, prediction) = self.robust_outcome(&snapshot, p, &stand_ins)?;
                    Ok(Outcome {
                        score,
                        prediction,
                        spread: None,
                        eligible: true,
                    })
                })
                .collect::<Result<_, PlanError>>()?,
        })
    }

    /// [`Lookahead::plan`], then the planned step on `env` itself (the
    /// chosen rock moved to the front of the queue first).
    pub fn plan_and_step(&self, env: &mut StackEnv) -> Result<(Plan, Step), PlanError> {
        let plan = self.plan(env)?;
        let step = Lookahead::execute(&plan, env)?;
        Ok((plan, step))
    }

    /// Takes `plan`'s step on `env`: its rock moved to the front of the
    /// queue, placed at its action and yaw.
    pub fn execute(plan: &Plan, env: &mut StackEnv) -> Result<Step, PlanError> {
        env.choose_next(plan.rock)?;
        if let Some(face) = plan.face_rock {
            env.replace_next(face)?;
        }
        Ok(env.step_with_yaw(plan.action, plan.yaw)?)
    }

    /// The proposer's placements for `obs` (flat actions, best first);
    /// `own`: the network's value map of this yaw, when it scores the yaw.
    fn propose(
        &self,
        obs: &Observation,
        own: Option<&ndarray::Array2<f32>>,
    ) -> Result<Vec<usize>, PlanError> {
        if self.config.proposer == Proposer::Both {
            let mut all = cross_correlation_proposals(obs, self.config.candidates)?;
            if self.network.is_some() {
                for a in self.propose_with(Proposer::Learned, obs, own)? {
                    if !all.contains(&a) {
                        all.push(a);
                    }
                }
            }
            return Ok(all);
        }
        self.propose_with(self.config.proposer, obs, own)
    }

    /// The proposals of one proposer (not [`Proposer::Both`]).
    fn propose_with(
        &self,
        proposer: Proposer,
        obs: &Observation,
        own: Option<&ndarray::Array2<f32>>,
    ) -> Result<Vec<usize>, PlanError> {
        match (&self.network, proposer) {
            (None, _) | (_, Proposer::CrossCorrelation | Proposer::Both) => {
                Ok(cross_correlation_proposals(obs, self.config.candidates)?)
            }
            (Some(_), Proposer::Learned) if own.is_some() => {
                let values: Vec<f32> = own.into_iter().flatten().copied().collect();
                let first = crate::policy::qnet::argmax(&values);
                Ok(value_proposals(
                    obs,
                    &values,
                    first,
                    self.config.candidates,
                )?)
            }
            (Some(q), Proposer::Learned) => {
                // decide() needs the policy mutably; a clone shares the weights.
                let d = q.clone().decide(obs)?;
                let (i, j) = obs.site.action_pixel(d.action).ok_or(PlanError::NoValues)?;
                let values = d.values.ok_or(PlanError::NoValues)?;
                let values: Vec<f32> = values.iter().copied().collect();
                Ok(value_proposals(
                    obs,
                    &values,
                    obs.site.flat(i, j),
                    self.config.candidates,
                )?)
            }
        }
    }

    /// Rocks for the simulated steps after the proposal: the episode's own
    /// for the M − 1 the planner may see, stand-ins after those, up to
    /// [`LookaheadConfig::simulated_after`] in all.
    fn stand_ins(&self, env: &StackEnv, t: usize) -> Vec<usize> {
        let episode = env.episode_rocks();
        let left = episode
            .len()
            .saturating_sub(t + 1)
            .min(self.config.simulated_after());
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ (t as u64).wrapping_mul(0x9E37_79B9));
        let n = env.config().rocks.len();
        (0..left)
            .map(|d| {
                if d + 1 < self.config.visible_rocks {
                    episode[t + 1 + d]
                } else {
                    rng.random_range(0..n)
                }
            })
            .collect()
    }

    /// The proposal's simulated score and prediction, the score averaged
    /// with its [`LookaheadConfig::jitter`] perturbed copies' (the
    /// prediction is the proposal's own).
    fn robust_outcome(
        &self,
        snapshot: &crate::env::Snapshot,
        p: &Proposal,
        stand_ins: &[usize],
    ) -> Result<(f64, Option<Prediction>), PlanError> {
        let (own, prediction) = self.simulate(snapshot.fork()?, p, stand_ins, None)?;
        if self.config.jitter == 0 {
            return Ok((own, prediction));
        }
        let Action::Flat(a) = p.action else {
            unreachable!("proposals are flat actions")
        };
        let site = snapshot.site();
        let (rows, cols) = (site.action_rows() as i64, site.action_cols() as i64);
        let (i, j) = (a as i64 / cols, a as i64 % cols);
        let mut sum = own;
        for &(di, dj, dyaw) in &JITTER[..self.config.jitter] {
            let (ni, nj) = ((i + di).clamp(0, rows - 1), (j + dj).clamp(0, cols - 1));
            let moved = Proposal {
                action: Action::Flat(site.flat(ni as usize, nj as usize)),
                yaw: p.yaw + dyaw.to_radians(),
                ..*p
            };
            sum += self.simulate(snapshot.fork()?, &moved, stand_ins, None)?.0;
        }
        Ok((sum / (1 + self.config.jitter) as f64, prediction))
    }

    /// The score and prediction of proposal `p` simulated on `fork`,
    /// executed exactly or with `error`, then the look-ahead's rocks placed
    /// by the baseline.
    fn simulate(
        &self,
        mut fork: StackEnv,
        p: &Proposal,
        upcoming: &[usize],
        error: Option<PlacementError>,
    ) -> Result<(f64, Option<Prediction>), PlanError> {
        // The chosen rock goes first; the queue's others follow in the
        // order they were seen (the swap puts the next rock in its place).
        fork.choose_next(p.rock)?;
        if let Some(face) = p.face {
            fork.replace_next(face)?;
        }
        fork.set_upcoming(&upcoming_after(&fork, p.rock, upcoming))?;
        let mut step = match error {
            Some(e) => fork.step_with_error(p.action, p.yaw, e)?,
            None => fork.step_with_yaw(p.action, p.yaw)?,
        };
        let prediction = match (step.truncated, fork.poses()?.last()) {
            (false, Some(rest)) => Some(Prediction {
                rest: *rest,
                iou: step.info.iou,
                ad: step.info.ad,
            }),
            _ => None,
        };
        let mut follower = Baseline::new(BaselineKind::CrossCorrelation, 0);
        for _ in 0..upcoming.len() {
            if step.terminated || step.truncated {
                break;
            }
            let a = follower.act(&step.observation)?;
            step = fork.step(a)?;
        }
        if step.truncated {
            // The simulation blew up or ran out of time: the worst outcome.
            return Ok((f64::NEG_INFINITY, prediction));
        }
        let mut score = self.config.score(&step.info);
        if self.config.value_weight != 0.0 {
            if let Some(q) = self.value_network.as_ref().or(self.network.as_ref()) {
                score += self.config.value_weight * q.state_value(&step.observation)? as f64;
            }
        }
        Ok((score, prediction))
    }
}

/// One proposal: which queued rock, where, at what yaw.
#[derive(Clone, Copy)]
struct Proposal {
    rock: usize,
    /// The rock-set index of the face placed instead of the queued rock.
    face: Option<usize>,
    /// Its index in the planner's list of faces (0 without faces).
    face_index: usize,
    action: Action,
    yaw: f64,
    yaw_index: usize,
}

/// The rocks a fork places after the chosen one: the planner's list, except
/// that when rock `chosen` of the queue was taken first, the next rock (swapped
/// into its place) stands where it was.
fn upcoming_after(fork: &StackEnv, chosen: usize, upcoming: &[usize]) -> Vec<usize> {
    let mut u = upcoming.to_vec();
    if chosen > 0 {
        if let Some(slot) = u.get_mut(chosen - 1) {
            *slot = fork.episode_rocks()[fork.placed() + chosen];
        }
    }
    u
}
