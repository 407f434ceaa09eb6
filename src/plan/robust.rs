//! Robust planning's sampling: the K placement errors every proposal meets
//! (common random numbers), each (proposal, error) scored in parallel, the
//! screening on the first samples, and the score mean − λ·std ([`Spread`]).
//! The planner supplies the simulation; this module knows no environment
//! and no planner.

use super::settings::LookaheadConfig;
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

/// One proposal's outcome as the planner ranks it; `P` is the planner's
/// prediction of the placed rock's rest.
pub(super) struct Outcome<P> {
    pub(super) score: f64,
    pub(super) prediction: Option<P>,
    pub(super) spread: Option<Spread>,
    /// False for a proposal dropped by the screening: it cannot be chosen.
    pub(super) eligible: bool,
}

/// How many executions to sample and which of them screen the proposals.
#[derive(Clone, Copy)]
pub(super) struct Sampling {
    /// The planner's seed.
    pub(super) seed: u64,
    /// K: executions sampled per (kept) proposal.
    pub(super) samples: usize,
    /// λ of mean − λ·std.
    pub(super) risk: f64,
    /// Samples every proposal meets before the screening (0: no screening).
    pub(super) screen_samples: usize,
    /// Proposals kept by the screening.
    pub(super) screen_keep: usize,
}

impl Sampling {
    /// The sampling `config` asks for, for a planner seeded `seed`.
    pub(super) fn of(config: &LookaheadConfig, seed: u64) -> Sampling {
        Sampling {
            seed,
            samples: config.noise_samples,
            risk: config.risk,
            screen_samples: config.screen_samples,
            screen_keep: config.screen_keep,
        }
    }

    /// The K placement errors every proposal of step `t` meets: a stream of
    /// the planner's seed and the step, apart from the stand-ins'.
    pub(super) fn draws(&self, model: PlacementNoise, t: usize) -> Vec<PlacementError> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ (t as u64).wrapping_mul(0x9E37_79B9));
        rng.set_stream(2);
        (0..self.samples).map(|_| model.draw(&mut rng)).collect()
    }

    /// Each of `proposals` proposals' outcome over the sampled executions
    /// `draws`: every proposal on the first `screen_samples`, then the
    /// `screen_keep` best of them (by their mean) on the rest.
    /// `simulate(p, error)` scores proposal `p` executed with `error` (and
    /// predicts its rest); each (proposal, sample) pair is one call, all in
    /// parallel, so the outcome does not depend on the thread count.
    pub(super) fn outcomes<P, E, F>(
        &self,
        proposals: usize,
        draws: &[PlacementError],
        simulate: F,
    ) -> Result<Vec<Outcome<P>>, E>
    where
        P: Copy + Send,
        E: Send,
        F: Fn(usize, PlacementError) -> Result<(f64, Option<P>), E> + Sync,
    {
        let k = draws.len();
        let screening =
            self.screen_samples > 0 && self.screen_samples < k && proposals > self.screen_keep;
        let first = if screening { self.screen_samples } else { k };
        let mut scores: Vec<Vec<f64>> = vec![Vec::with_capacity(k); proposals];
        let mut predictions: Vec<Option<P>> = vec![None; proposals];
        let run = |jobs: Vec<(usize, usize)>,
                   scores: &mut [Vec<f64>],
                   predictions: &mut [Option<P>]|
         -> Result<(), E> {
            let results: Vec<Result<(f64, Option<P>), E>> = jobs
                .par_iter()
                .map(|&(p, s)| simulate(p, draws[s]))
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
            (0..proposals)
                .flat_map(|p| (0..first).map(move |s| (p, s)))
                .collect(),
            &mut scores,
            &mut predictions,
        )?;
        let mut kept = vec![true; proposals];
        if screening {
            let means: Vec<f64> = scores.iter().map(|s| Spread::of(s).mean).collect();
            let mut order: Vec<usize> = (0..proposals).collect();
            // Best first; ties keep the proposal order, so the plan is reproducible.
            order.sort_by(|&a, &b| means[b].total_cmp(&means[a]));
            for &p in &order[self.screen_keep..] {
                kept[p] = false;
            }
            run(
                order[..self.screen_keep]
                    .iter()
                    .flat_map(|&p| (first..k).map(move |s| (p, s)))
                    .collect(),
                &mut scores,
                &mut predictions,
            )?;
        }
        Ok((0..proposals)
            .map(|p| {
                let spread = Spread::of(&scores[p]);
                Outcome {
                    score: spread.score(self.risk),
                    prediction: predictions[p],
                    spread: Some(spread),
                    eligible: kept[p],
                }
            })
            .collect())
    }
}
