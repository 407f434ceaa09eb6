//! The planner's settings on the command line, shared by `evaluate` and `label`.

use clap::Args;
use drystack::bullet::PhysicsMode;
use drystack::env::PlacementNoise;
use drystack::plan::{LookaheadConfig, PlanError, Proposer};

/// `--placement-noise` and `--planner-noise`: POSITION,YAW[,TILT] (`8mm,3deg`,
/// `0.008,0.052`), each σ finite and ≥ 0 and the angles at most 45°; the
/// position's bound is the site's, checked where the environment is made.
pub fn parse_noise(text: &str) -> Result<PlacementNoise, String> {
    let n = PlacementNoise::parse(text).map_err(crate::msg)?;
    n.validate(f64::INFINITY).map_err(crate::msg)?;
    Ok(n)
}

/// The look-ahead planner's options. Each left out keeps the value of the
/// planner's preset: `lookahead` ([`LookaheadConfig::default`]) or
/// `lookahead-learned` ([`LookaheadConfig::learned`]).
#[derive(Args, Clone, Debug)]
pub struct PlannerArgs {
    /// The planner: proposals per yaw, k (the proposer's k best local optima) [lookahead: 6].
    #[arg(long)]
    pub candidates: Option<usize>,
    /// The planner: yaws per proposal, evenly spaced over a full turn [lookahead: 8].
    #[arg(long)]
    pub yaws: Option<usize>,
    /// The planner: rocks placed after each proposal in its simulation (at least the M − 1 visible
    /// ones) [lookahead: 0].
    #[arg(long)]
    pub depth: Option<usize>,
    /// The planner: rocks of the episode the planner sees, M (1: only the rock to place); each
    /// simulation places the M − 1 that follow after its proposal [lookahead: 1].
    #[arg(long)]
    pub visible_rocks: Option<usize>,
    /// The planner: the policy whose value map proposes the placements
    /// (cross-correlation, learned, or both: each one's k) [lookahead: cross-correlation].
    #[arg(long)]
    pub proposer: Option<String>,
    /// The planner: also choose which of the visible rocks to place now.
    #[arg(long)]
    pub choose_rock: bool,
    /// The planner: weight of IoU_t in the score of a simulated outcome [lookahead: 1].
    #[arg(long)]
    pub iou_weight: Option<f64>,
    /// The planner: weight of DIoU_t in the score [lookahead: 0].
    #[arg(long)]
    pub diou_weight: Option<f64>,
    /// The planner: weight of AD_t in the score [lookahead: 0.5].
    #[arg(long)]
    pub ad_weight: Option<f64>,
    /// The planner: physics of the planner's simulations (default: the same as --physics).
    #[arg(long)]
    pub planner_physics: Option<PhysicsMode>,
    /// The planner: weight of the network's value of the state each simulated
    /// candidate leaves, added to its score (0: none) [lookahead: 0].
    #[arg(long)]
    pub value_weight: Option<f64>,
    /// The planner: the network (safetensors) that proposes (with
    /// --proposer learned) and values (with --value-weight), instead of the
    /// shipped one.
    #[arg(long)]
    pub planner_network: Option<std::path::PathBuf>,
    /// The planner: a network (safetensors) of its own whose value is added
    /// (with --value-weight), the other still proposing.
    #[arg(long)]
    pub value_network: Option<std::path::PathBuf>,
    /// The planner: perturbed copies of each proposal simulated beside it (±1 action pixel in i
    /// and j, ±3° of yaw; 0 to 6), the proposal scored by their mean [lookahead: 0].
    #[arg(long)]
    pub jitter: Option<usize>,
    /// Robust planning's settings.
    #[command(flatten)]
    pub robust: RobustArgs,
}

impl PlannerArgs {
    /// The planner's settings: `preset` with the options given, checked.
    pub fn config_from(&self, preset: LookaheadConfig) -> Result<LookaheadConfig, PlanError> {
        let c = LookaheadConfig {
            candidates: self.candidates.unwrap_or(preset.candidates),
            proposer: match &self.proposer {
                Some(name) => Proposer::from_name(name)?,
                None => preset.proposer,
            },
            yaws: self.yaws.unwrap_or(preset.yaws),
            depth: self.depth.unwrap_or(preset.depth),
            visible_rocks: self.visible_rocks.unwrap_or(preset.visible_rocks),
            choose_rock: self.choose_rock || preset.choose_rock,
            iou_weight: self.iou_weight.unwrap_or(preset.iou_weight),
            diou_weight: self.diou_weight.unwrap_or(preset.diou_weight),
            ad_weight: self.ad_weight.unwrap_or(preset.ad_weight),
            value_weight: self.value_weight.unwrap_or(preset.value_weight),
            physics: self.planner_physics.or(preset.physics),
            jitter: self.jitter.unwrap_or(preset.jitter),
            ..self.robust.over(preset.clone())
        };
        c.validate()?;
        Ok(c)
    }
}

/// Robust planning's options (`evaluate`, `label`, `render`, `wall`): each
/// left out keeps the preset's value.
#[derive(Args, Clone, Debug, Default)]
pub struct RobustArgs {
    /// The planner: executions of each proposal sampled from the placement-error model, K,
    /// scored by mean − risk·std over the same K errors for every proposal (0: each once, as
    /// commanded) [lookahead: 0, lookahead-robust: 8].
    #[arg(long)]
    pub noise_samples: Option<usize>,
    /// The planner: λ, the weight of the sampled outcomes' standard deviation taken from their
    /// mean [lookahead-robust: 1].
    #[arg(long, allow_hyphen_values = true)]
    pub risk: Option<f64>,
    /// The planner: the placement-error model it samples, POSITION,YAW[,TILT] (8mm,3deg), instead
    /// of the environment's --placement-noise (planning for a robot's error where execution is
    /// exact).
    #[arg(long, value_parser = parse_noise)]
    pub planner_noise: Option<PlacementNoise>,
    /// The planner: samples every proposal meets before all but the --screen-keep best are
    /// dropped (0: none dropped) [lookahead-robust: 2].
    #[arg(long)]
    pub screen_samples: Option<usize>,
    /// The planner: proposals kept after the screening samples [lookahead-robust: 6].
    #[arg(long)]
    pub screen_keep: Option<usize>,
}

impl RobustArgs {
    /// `preset` with the robust options given.
    pub fn over(&self, preset: LookaheadConfig) -> LookaheadConfig {
        LookaheadConfig {
            noise_samples: self.noise_samples.unwrap_or(preset.noise_samples),
            noise: self.planner_noise.or(preset.noise),
            risk: self.risk.unwrap_or(preset.risk),
            screen_samples: self.screen_samples.unwrap_or(preset.screen_samples),
            screen_keep: self.screen_keep.unwrap_or(preset.screen_keep),
            ..preset
        }
    }
}
