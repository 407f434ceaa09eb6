//! Robust planning's part of the planner: the K placement errors every
//! proposal meets, each (proposal, error) simulated on its own fork, the
//! screening, and the score mean − λ·std ([`Spread`]).

use super::lookahead::{Lookahead, Prediction, Proposal};
use super::PlanError;
use crate::env::{PlacementError, PlacementNoise};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// The score of a proposal's sampled executions under placement error.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Spread {
    /// Mean of the sampled scores (−∞ when any blew up).
    pub mean: f64,
    /// Their standard deviation (n − 1; 0 for one sample or a blow-up).
    pub std: f64,
    /// Executions sampled.
    pub samples: usize,
}

impl Spread {
    /// The mean and standard deviation of `scores`.
    pub fn of(scores: &[f64]) -> Spread {
        let n = scores.len();
        if n == 0 || scores.iter().any(|s| !s.is_finite()) {
            return Spread {
                mean: f64::NEG_INFINITY,
                std: 0.0,
                samples: n,
            };
        }
        let mean = scores.iter().sum::<f64>() / n as f64;
        let std = if n > 1 {
            (scores.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Spread {
            mean,
            std,
            samples: n,
        }
    }

    /// mean − λ·std.
    pub fn score(&self, risk: f64) -> f64 {
        if self.mean == f64::NEG_INFINITY {
            return f64::NEG_INFINITY;
        }
        self.mean - risk * self.std
    }
}

/// One proposal's outcome as the planner ranks it.
pub(super) struct Outcome {
    pub(super) score: f64,
    pub(super) prediction: Option<Prediction>,
    pub(super) spread: Option<Spread>,
    /// False for a proposal dropped by the screening: it cannot be chosen.
    pub(super) eligible: bool,
}

impl Lookahead {
    /// The K placement errors every proposal of step `t` meets: a stream of
    /// the planner's seed and the step, apart from the stand-ins'.
    pub(super) fn draws(&self, model: PlacementNoise, t: usize) -> Vec<PlacementError> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ (t as u64).wrapping_mul(0x9E37_79B9));
        rng.set_stream(2);
        (0..self.config.noise_samples)
            .map(|_| model.draw(&mut rng))
            .collect()
    }

    /// Each proposal's outcome over the sampled executions `draws`: every
    /// proposal on the first [`LookaheadConfig::screen_samples`], then the
    /// [`LookaheadConfig::screen_keep`] best of them (by their mean) on the
    /// rest. Each (proposal, sample) pair is one simulation on its own fork,
    /// all in parallel; the outcome does not depend on the thread count.
    pub(super) fn sampled_outcomes(
        &self,
        snapshot: &crate::env::Snapshot,
        proposals: &[Proposal],
        stand_ins: &[usize],
        draws: &[PlacementError],
    ) -> Result<Vec<Outcome>, PlanError> {
        let c = &self.config;
        let k = draws.len();
        let screening =
            c.screen_samples > 0 && c.screen_samples < k && proposals.len() > c.screen_keep;
        let first = if screening { c.screen_samples } else { k };
        let mut scores: Vec<Vec<f64>> = vec![Vec::with_capacity(k); proposals.len()];
        let mut predictions: Vec<Option<Prediction>> = vec![None; proposals.len()];
        let run = |jobs: Vec<(usize, usize)>,
                   scores: &mut [Vec<f64>],
                   predictions: &mut [Option<Prediction>]|
         -> Result<(), PlanError> {
            let results: Vec<Result<(f64, Option<Prediction>), PlanError>> = jobs
                .par_iter()
                .map(|&(p, s)| {
                    self.simulate(snapshot.fork()?, &proposals[p], stand_ins, Some(draws[s]))
                })
                .collect();
            for (&(p, s), r) in jobs.iter().zip(results) {
                let (score, prediction) = r?;
                scores[p].push(score);
                if s == 0 {
                    predictions[p] = prediction;
                }
            }
            Ok(())
        };
        run(
            (0..proposals.len())
                .flat_map(|p| (0..first).map(move |s| (p, s)))
                .collect(),
            &mut scores,
            &mut predictions,
        )?;
        let mut kept = vec![true; proposals.len()];
        if screening {
            let means: Vec<f64> = scores.iter().map(|s| Spread::of(s).mean).collect();
            let mut order: Vec<usize> = (0..proposals.len()).collect();
            // Best first; ties keep the proposal order, so the plan is reproducible.
            order.sort_by(|&a, &b| means[b].total_cmp(&means[a]));
            for &p in &order[c.screen_keep..] {
                kept[p] = false;
            }
            run(
                order[..c.screen_keep]
                    .iter()
                    .flat_map(|&p| (first..k).map(move |s| (p, s)))
                    .collect(),
                &mut scores,
                &mut predictions,
            )?;
        }
        Ok((0..proposals.len())
            .map(|p| {
                let spread = Spread::of(&scores[p]);
                Outcome {
                    score: spread.score(c.risk),
                    prediction: predictions[p],
                    spread: Some(spread),
                    eligible: kept[p],
                }
            })
            .collect())
    }
}
