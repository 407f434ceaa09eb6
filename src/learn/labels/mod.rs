//! Labels from the teacher: the planner ([`crate::plan::Lookahead`]) run
//! over episodes, each visited state written with the planner's choice and
//! every candidate it simulated, for a network to learn from.
//!
//! A run writes one shard per episode into a folder (`shard-000042.dsl`,
//! [`shard`]), each through a temporary file and a rename, and a
//! `manifest.json` listing the shards with their checksums. Episode e is
//! seeded `seed + e` (the environment and the planner's stand-ins), so a
//! shard does not depend on the thread count or on which run made it, and a
//! run that was stopped resumes by making only the shards that are missing.
//!
//! The states labelled are those a rollout visits: the teacher's own (plain
//! imitation), or another policy's, the teacher still labelling every state,
//! with a share of the steps taken by the teacher (DAgger's mixture, Ross et
//! al. 2011).

pub mod shard;

pub use shard::{LabelError, LabeledCandidate, LabeledState, Shard, ShardHeader};

use crate::bullet::PhysicsMode;
use crate::env::observe::ACTION_SIDE;
use crate::env::{EnvConfig, EnvError, StackEnv};
use crate::learn::StoreError;
use crate::plan::{Lookahead, LookaheadConfig, PlanError};
use crate::policy::qnet::QPolicy;
use crate::policy::{Policy, PolicyError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// What a labelling run is: everything a shard's labels depend on. A run
/// resumes only into a folder whose shards have the same settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LabelSettings {
    /// The rock set's name (`train`, `test`, `standard` or a folder).
    pub rocks: String,
    /// Rocks per episode.
    pub episode_length: usize,
    /// The environment's physics (the planner's simulations follow it
    /// unless `planner.physics` says otherwise).
    pub physics: PhysicsMode,
    /// The teacher.
    pub planner: LookaheadConfig,
    /// The network the teacher proposes with or values by (expert
    /// iteration), described (its file and checksum); `None`: the shipped
    /// one where the teacher's settings ask for a network (and left out of
    /// the JSON, as in the runs made before there was a choice).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub teacher_network: Option<String>,
    /// Who takes the steps: `teacher`, or a policy's description (its name
    /// or its checkpoint and that file's checksum).
    pub rollout: String,
    /// With a policy's rollout, the share of steps the teacher takes
    /// instead (DAgger's β; 1 with the teacher's own rollout).
    pub teacher_share: f64,
    /// Seed of episode 0.
    pub seed: u64,
    /// The robot's placement error the episodes are executed with (the
    /// environment's [`EnvConfig::placement_noise`]); a robust teacher
    /// plans for it. `None` (left out of the JSON, as in the runs made
    /// before there was a choice): exact placing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub placement_noise: Option<crate::env::PlacementNoise>,
}

/// Makes the rollout policy of an episode from its seed.
pub type MakeRollout<'a> = dyn Fn(u64) -> Result<Box<dyn Policy>, PolicyError> + Sync + 'a;

/// Why a labelling run stopped.
#[derive(Debug, thiserror::Error)]
pub enum LabelRunError {
    /// A shard or the manifest could not be read or written, or is corrupt.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// A shard in the folder was made with other settings.
    #[error(
        "{}: labelled with other settings than this run's; label into another folder \
         (this run: {ours}; the shard: {theirs})",
        .path.display()
    )]
    OtherSettings {
        /// The shard.
        path: PathBuf,
        /// This run's settings, JSON.
        ours: String,
        /// The shard's, JSON.
        theirs: String,
    },
    /// The settings are not usable.
    #[error("{0}")]
    Config(&'static str),
    /// The rocks could not be loaded.
    #[error("rocks")]
    Rocks(#[from] crate::rock::RockError),
    /// The planner failed.
    #[error("the teacher")]
    Plan(#[from] PlanError),
    /// The environment failed.
    #[error("the environment")]
    Env(#[from] EnvError),
    /// The rollout policy failed.
    #[error("the rollout policy")]
    Policy(#[from] PolicyError),
    /// A state could not be stored.
    #[error("a label")]
    Label(#[from] LabelError),
    /// The worker threads could not be started.
    #[error("worker threads")]
    Threads(#[from] rayon::ThreadPoolBuildError),
}

/// Hooks a labelling run calls from its workers (for a progress bar).
pub trait LabelObserver: Sync {
    /// Shards already in the folder when the run started.
    fn resumed(&self, _shards: usize, _states: usize) {}
    /// One state was labelled.
    fn state(&self) {}
    /// A shard was written.
    fn shard(&self, _header: &ShardHeader) {}
}

impl LabelObserver for () {}

/// What a run did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LabelSummary {
    /// Shards in the folder at the end (this run's and earlier ones').
    pub shards: usize,
    /// States in them.
    pub states: usize,
    /// Shards this run made.
    pub made: usize,
    /// States in those.
    pub made_states: usize,
    /// This run's wall time, s.
    pub wall_s: f64,
}

impl LabelSummary {
    /// States this run labelled per second of wall time.
    pub fn states_per_s(&self) -> f64 {
        self.made_states as f64 / self.wall_s.max(1e-9)
    }
}

/// One shard of the manifest.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ManifestEntry {
    /// File name in the folder.
    pub file: String,
    /// Episode index.
    pub episode: u64,
    /// States.
    pub states: usize,
    /// Size, bytes.
    pub bytes: u64,
    /// FNV-1a 64 of the file's bytes, hex.
    pub fnv1a: String,
}

/// The folder's index: the settings and every shard (small enough to
/// commit; the shards can be made again from it, and checked against it).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// `drystack-labels`.
    pub format: String,
    /// [`shard::SHARD_VERSION`].
    pub version: u32,
    /// The run's settings.
    pub settings: LabelSettings,
    /// The shards, by episode.
    pub shards: Vec<ManifestEntry>,
}

/// A file's bytes' FNV-1a 64 checksum as 16 hex digits (as the manifest
/// lists shards; the CLI names a rollout's checkpoint by it).
pub fn checksum(bytes: &[u8]) -> String {
    format!("{:016x}", shard::fnv1a(bytes))
}

/// The shard file of episode `e`.
pub fn shard_path(dir: &Path, e: usize) -> PathBuf {
    dir.join(format!("shard-{e:06}.dsl"))
}

/// Runs the teacher over episodes `0..episodes` into `dir`, making only the
/// shards not there yet, on `threads` workers (each planner decision also
/// spreads its simulations over them). `rollout` makes the policy that takes
/// the steps when `settings.rollout` is not `teacher`.
/// `teacher_network` is the network of `settings.teacher_network`.
pub fn label(
    dir: &Path,
    settings: &LabelSettings,
    episodes: usize,
    threads: usize,
    rollout: Option<&MakeRollout<'_>>,
    teacher_network: Option<&QPolicy>,
    observer: &dyn LabelObserver,
) -> Result<LabelSummary, LabelRunError> {
    if threads == 0 {
        return Err(LabelRunError::Config("labelling needs at least 1 thread"));
    }
    check(settings, rollout.is_some(), teacher_network.is_some())?;
    let config = env_config(settings)?;
    let wall = Instant::now();
    let folder = LabelFolder::open(dir, settings, episodes)?;
    let (have, have_states) = (folder.entries.len(), folder.states());
    observer.resumed(have, have_states);
    let jobs = Jobs {
        config: &config,
        settings,
        todo: &folder.todo.clone(),
        next: AtomicUsize::new(0),
        rollout,
        teacher_network,
        observer,
        made: Mutex::new((0, 0)),
        folder: Mutex::new(folder),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let results = pool.install(|| {
        let out: Mutex<Vec<Result<(), LabelRunError>>> = Mutex::new(Vec::new());
        rayon::scope(|s| {
            for _ in 0..threads {
                s.spawn(|_| {
                    let r = jobs.work();
                    if r.is_err() {
                        // The others stop after their current episode.
                        jobs.next.store(usize::MAX / 2, Ordering::Relaxed);
                    }
                    out.lock().unwrap_or_else(|p| p.into_inner()).push(r);
                });
            }
        });
        out.into_inner().unwrap_or_else(|p| p.into_inner())
    });
    for r in results {
        r?;
    }
    let (made, made_states) = jobs.made.into_inner().unwrap_or_else(|p| p.into_inner());
    Ok(LabelSummary {
        shards: have + made,
        states: have_states + made_states,
        made,
        made_states,
        wall_s: wall.elapsed().as_secs_f64(),
    })
}

/// Checks the settings against what is given for them: a rollout policy
/// exactly when the settings name one, a teacher network exactly when they
/// describe one.
fn check(settings: &LabelSettings, rollout: bool, network: bool) -> Result<(), LabelRunError> {
    if !(0.0..=1.0).contains(&settings.teacher_share) {
        return Err(LabelRunError::Config(
            "the teacher's share must be in [0, 1]",
        ));
    }
    if settings.teacher_network.is_some() != network {
        return Err(LabelRunError::Config(
            "a teacher network is described in the settings and given, or neither",
        ));
    }
    if (settings.rollout == "teacher") == rollout {
        return Err(LabelRunError::Config(
            "a policy rollout needs its policy, the teacher's needs none",
        ));
    }
    settings.planner.validate()?;
    Ok(())
}

/// The environment the settings label in.
fn env_config(settings: &LabelSettings) -> Result<EnvConfig, LabelRunError> {
    if settings.episode_length == 0 {
        return Err(LabelRunError::Config("episodes need at least 1 rock"));
    }
    Ok(EnvConfig {
        episode_length: settings.episode_length,
        rocks: crate::rock::RockSet::named(&settings.rocks)?,
        physics: settings.physics.settings(),
        placement_noise: settings.placement_noise.unwrap_or_default(),
        ..EnvConfig::default()
    })
}

/// Episode `e` labelled on an environment of its own: the shard that
/// [`label`] writes for it, made where the folder is not (a worker process,
/// a Ray task) and given to [`LabelFolder::add`] there.
pub fn label_one(
    settings: &LabelSettings,
    e: usize,
    rollout: Option<&MakeRollout<'_>>,
    teacher_network: Option<&QPolicy>,
) -> Result<Shard, LabelRunError> {
    check(settings, rollout.is_some(), teacher_network.is_some())?;
    let mut env = StackEnv::new(env_config(settings)?)?;
    let ours = serde_json::to_value(settings)
        .map_err(|e| StoreError::invalid(Path::new("the settings"), e))?;
    label_episode(&mut env, settings, &ours, e, rollout, teacher_network, &())
}

/// A labelling run's folder: the shards already there (each read whole and
/// made with the run's settings) and the episodes still to label. Shards
/// join it one by one, each written through a temporary file and a rename
/// and the manifest rewritten after it, so a killed run's folder lists
/// every whole shard it holds.
pub struct LabelFolder {
    dir: PathBuf,
    settings: LabelSettings,
    ours: serde_json::Value,
    entries: std::collections::BTreeMap<usize, ManifestEntry>,
    todo: Vec<usize>,
}

impl LabelFolder {
    /// Opens (creating) `dir` for episodes `0..episodes` of `settings`: a
    /// shard there made with other settings is
    /// [`LabelRunError::OtherSettings`], a corrupt one a [`StoreError`]
    /// naming it.
    pub fn open(
        dir: &Path,
        settings: &LabelSettings,
        episodes: usize,
    ) -> Result<LabelFolder, LabelRunError> {
        std::fs::create_dir_all(dir).map_err(|e| StoreError::read(dir, e))?;
        let ours = serde_json::to_value(settings).map_err(|e| StoreError::invalid(dir, e))?;
        let mut folder = LabelFolder {
            dir: dir.to_path_buf(),
            settings: settings.clone(),
            ours,
            entries: std::collections::BTreeMap::new(),
            todo: Vec::new(),
        };
        for e in 0..episodes {
            let path = shard_path(dir, e);
            if !path.exists() {
                folder.todo.push(e);
                continue;
            }
            let bytes = std::fs::read(&path).map_err(|err| StoreError::read(&path, err))?;
            let shard = folder.checked(&path, &bytes)?;
            folder
                .entries
                .insert(e, ManifestEntry::of(e, shard.states.len(), &bytes));
        }
        write_manifest(dir, settings, &folder.entries)?;
        Ok(folder)
    }

    /// The episodes without a shard, in order.
    pub fn todo(&self) -> &[usize] {
        &self.todo
    }

    /// States in the folder's shards.
    pub fn states(&self) -> usize {
        self.entries.values().map(|m| m.states).sum()
    }

    /// The shard read from `bytes` (as if from `path`), if it was made with
    /// this folder's settings.
    fn checked(&self, path: &Path, bytes: &[u8]) -> Result<Shard, LabelRunError> {
        let shard = Shard::from_bytes(path, bytes)?;
        self.check_settings(path, &shard.header)?;
        Ok(shard)
    }

    /// Whether a shard (at `path`) was made with this folder's settings.
    fn check_settings(&self, path: &Path, header: &ShardHeader) -> Result<(), LabelRunError> {
        // Compared as settings, not as JSON: a field added since the shard
        // was made reads as its default.
        let theirs: Option<LabelSettings> = serde_json::from_value(header.settings.clone()).ok();
        if theirs.as_ref() != Some(&self.settings) {
            return Err(LabelRunError::OtherSettings {
                path: path.to_path_buf(),
                ours: self.ours.to_string(),
                theirs: header.settings.to_string(),
            });
        }
        Ok(())
    }

    /// Adds a shard's bytes (from [`Shard::to_bytes`]), checked as a shard
    /// read from the folder is: written as its episode's file, then the
    /// manifest. Returns the shard's header.
    pub fn add(&mut self, bytes: &[u8]) -> Result<ShardHeader, LabelRunError> {
        let shard = Shard::from_bytes(Path::new("the shard given"), bytes)?;
        let e = usize::try_from(shard.header.episode)
            .map_err(|_| LabelRunError::Config("the shard's episode is out of range"))?;
        self.check_settings(&shard_path(&self.dir, e), &shard.header)?;
        self.insert(e, shard.states.len(), bytes)?;
        Ok(shard.header)
    }

    /// Writes episode `e`'s shard (`states` states, `bytes`), then the manifest.
    fn insert(&mut self, e: usize, states: usize, bytes: &[u8]) -> Result<(), LabelRunError> {
        let path = shard_path(&self.dir, e);
        crate::rock::write_atomic(&path, bytes).map_err(|err| StoreError::write(&path, err))?;
        self.entries.insert(e, ManifestEntry::of(e, states, bytes));
        self.todo.retain(|&t| t != e);
        write_manifest(&self.dir, &self.settings, &self.entries)?;
        Ok(())
    }
}

/// The episodes to label and what the workers share.
struct Jobs<'a> {
    config: &'a EnvConfig,
    settings: &'a LabelSettings,
    todo: &'a [usize],
    next: AtomicUsize,
    rollout: Option<&'a MakeRollout<'a>>,
    teacher_network: Option<&'a QPolicy>,
    observer: &'a dyn LabelObserver,
    /// Shards and states made.
    made: Mutex<(usize, usize)>,
    /// The folder, which the shards join.
    folder: Mutex<LabelFolder>,
}

impl Jobs<'_> {
    /// One worker: its own environment, the next episode not yet begun
    /// until none is left.
    fn work(&self) -> Result<(), LabelRunError> {
        let mut env = StackEnv::new(self.config.clone())?;
        let ours = self
            .folder
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .ours
            .clone();
        loop {
            let k = self.next.fetch_add(1, Ordering::Relaxed);
            let Some(&e) = self.todo.get(k) else {
                return Ok(());
            };
            let shard = label_episode(
                &mut env,
                self.settings,
                &ours,
                e,
                self.rollout,
                self.teacher_network,
                self.observer,
            )?;
            // Made here with the folder's settings: written without reading it back.
            let bytes = shard.to_bytes();
            self.folder
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .insert(e, shard.states.len(), &bytes)?;
            self.observer.shard(&shard.header);
            let mut m = self.made.lock().unwrap_or_else(|p| p.into_inner());
            m.0 += 1;
            m.1 += shard.states.len();
        }
    }
}

/// Episode `e`: the rollout's steps, every state labelled by the teacher.
pub fn label_episode(
    env: &mut StackEnv,
    settings: &LabelSettings,
    ours: &serde_json::Value,
    e: usize,
    rollout: Option<&MakeRollout<'_>>,
    teacher_network: Option<&QPolicy>,
    observer: &dyn LabelObserver,
) -> Result<Shard, LabelRunError> {
    let seed = settings.seed.wrapping_add(e as u64);
    let teacher = match teacher_network {
        Some(q) => Lookahead::with_network(settings.planner.clone(), seed, q.clone())?,
        None => Lookahead::new(settings.planner.clone(), seed)?,
    };
    let mut student = rollout.map(|make| make(seed)).transpose()?;
    // Which steps the teacher takes in a mixed rollout: a stream of its own,
    // so that the labels do not depend on the student's draws.
    let mut mix = ChaCha8Rng::seed_from_u64(seed ^ 0x6C61_6265_6C73);
    let (mut obs, _) = env.reset(Some(seed))?;
    let mut states = Vec::new();
    loop {
        let t = env.placed();
        let plan = teacher.plan(env)?;
        let teacher_index = plan
            .candidates
            .iter()
            .position(|c| c.rock == plan.rock && c.action == plan.action && c.yaw == plan.yaw)
            .ok_or(LabelRunError::Config("the plan is none of its candidates"))?;
        let candidates = plan
            .candidates
            .iter()
            .map(|c| {
                let (iou, ad) = c
                    .prediction
                    .map_or((f32::NAN, f32::NAN), |p| (p.iou as f32, p.ad as f32));
                LabeledCandidate {
                    yaw_index: c.yaw_index as u8,
                    action: flat(c.action),
                    iou,
                    ad,
                    score: if c.score.is_finite() {
                        c.score as f32
                    } else {
                        f32::NAN
                    },
                }
            })
            .collect();
        let teacher_steps = student.is_none() || mix.random::<f64>() < settings.teacher_share;
        let step = match student.as_mut() {
            Some(p) if !teacher_steps => {
                let (action, yaw) = p.act_with_yaw(&obs)?;
                (env.step_with_yaw(action, yaw)?, action, yaw)
            }
            _ => (Lookahead::execute(&plan, env)?, plan.action, plan.yaw),
        };
        let (step, action, yaw) = step;
        states.push(LabeledState::new(
            &obs,
            t,
            teacher_index,
            (yaw, flat(action) as usize),
            (step.info.iou, step.info.ad),
            candidates,
        )?);
        observer.state();
        if step.terminated || step.truncated {
            break;
        }
        obs = step.observation;
    }
    Ok(Shard {
        header: ShardHeader {
            episode: e as u64,
            seed,
            states: states.len(),
            settings: ours.clone(),
        },
        states,
    })
}

/// An action as its flat index (an out-of-range one as the grid's size,
/// which the step has refused before it gets here).
fn flat(a: crate::env::Action) -> u32 {
    a.pixel()
        .map_or(ACTION_SIDE * ACTION_SIDE, |(i, j)| i * ACTION_SIDE + j) as u32
}

impl ManifestEntry {
    /// The entry of episode `e`'s shard of `states` states, `bytes` long.
    fn of(e: usize, states: usize, bytes: &[u8]) -> ManifestEntry {
        ManifestEntry {
            file: format!("shard-{e:06}.dsl"),
            episode: e as u64,
            states,
            bytes: bytes.len() as u64,
            fnv1a: checksum(bytes),
        }
    }
}

/// Writes `manifest.json` into `dir`: the settings and `entries`.
fn write_manifest(
    dir: &Path,
    settings: &LabelSettings,
    entries: &std::collections::BTreeMap<usize, ManifestEntry>,
) -> Result<(), StoreError> {
    let manifest = Manifest {
        format: "drystack-labels".into(),
        version: shard::SHARD_VERSION,
        settings: settings.clone(),
        shards: entries.values().cloned().collect(),
    };
    crate::learn::write_json(&dir.join("manifest.json"), &manifest)
}

/// Reads every shard of `dir` that its manifest lists, in episode order,
/// checking each against the manifest's checksum.
pub fn read_all(dir: &Path) -> Result<(Manifest, Vec<Shard>), StoreError> {
    let path = dir.join("manifest.json");
    let text = std::fs::read(&path).map_err(|e| StoreError::read(&path, e))?;
    let manifest: Manifest =
        serde_json::from_slice(&text).map_err(|e| StoreError::invalid(&path, e))?;
    let mut shards = Vec::with_capacity(manifest.shards.len());
    for m in &manifest.shards {
        let p = dir.join(&m.file);
        let bytes = std::fs::read(&p).map_err(|e| StoreError::read(&p, e))?;
        if checksum(&bytes) != m.fnv1a {
            return Err(StoreError::invalid(
                &p,
                "does not match the manifest's checksum",
            ));
        }
        shards.push(Shard::from_bytes(&p, &bytes)?);
    }
    Ok((manifest, shards))
}
