//! The planner's settings on the command line, shared by `evaluate` and `label`.

use clap::Args;
use drystack::bullet::PhysicsMode;
use drystack::plan::{LookaheadConfig, PlanError, Proposer};

/// The look-ahead planner's options.
#[derive(Args, Clone, Debug)]
pub struct PlannerArgs {
    /// The planner: proposals per yaw (the baseline's k best local minima).
    #[arg(long, default_value_t = LookaheadConfig::default().candidates)]
    pub candidates: usize,
    /// The planner: yaws per proposal, evenly spaced over a full turn.
    #[arg(long, default_value_t = LookaheadConfig::default().yaws)]
    pub yaws: usize,
    /// The planner: rocks placed after each proposal in its simulation (at least the M − 1 visible ones).
    #[arg(long, default_value_t = LookaheadConfig::default().depth)]
    pub depth: usize,
    /// The planner: rocks of the episode the planner sees, M (1: only the rock to place); each
    /// simulation places the M − 1 that follow after its proposal.
    #[arg(long, default_value_t = LookaheadConfig::default().visible_rocks)]
    pub visible_rocks: usize,
    /// The planner: the policy whose value map proposes the placements
    /// (cross-correlation or learned).
    #[arg(long, default_value = "cross-correlation")]
    pub proposer: String,
    /// The planner: also choose which of the visible rocks to place now.
    #[arg(long)]
    pub choose_rock: bool,
    /// The planner: weight of IoU_t in the score of a simulated outcome.
    #[arg(long, default_value_t = LookaheadConfig::default().iou_weight)]
    pub iou_weight: f64,
    /// The planner: weight of DIoU_t in the score.
    #[arg(long, default_value_t = LookaheadConfig::default().diou_weight)]
    pub diou_weight: f64,
    /// The planner: weight of AD_t in the score.
    #[arg(long, default_value_t = LookaheadConfig::default().ad_weight)]
    pub ad_weight: f64,
    /// The planner: physics of the planner's simulations (default: the same as --physics).
    #[arg(long)]
    pub planner_physics: Option<PhysicsMode>,
    /// The planner: weight of the network's value of the state each simulated
    /// candidate leaves, added to its score (0: none).
    #[arg(long, default_value_t = LookaheadConfig::default().value_weight)]
    pub value_weight: f64,
    /// The planner: the network (safetensors) that proposes (with
    /// --proposer learned) and values (with --value-weight), instead of the
    /// shipped one.
    #[arg(long)]
    pub planner_network: Option<std::path::PathBuf>,
}

impl PlannerArgs {
    /// The planner's settings, checked.
    pub fn config(&self) -> Result<LookaheadConfig, PlanError> {
        let c = LookaheadConfig {
            candidates: self.candidates,
            proposer: Proposer::from_name(&self.proposer)?,
            yaws: self.yaws,
            depth: self.depth,
            visible_rocks: self.visible_rocks,
            choose_rock: self.choose_rock,
            iou_weight: self.iou_weight,
            diou_weight: self.diou_weight,
            ad_weight: self.ad_weight,
            value_weight: self.value_weight,
            physics: self.planner_physics,
        };
        c.validate()?;
        Ok(c)
    }
}
