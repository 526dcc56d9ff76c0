//! REINFORCE, Monte-Carlo policy gradient (Williams, 1992; Sutton & Barto
//! 2018, §13.3), as this file computes it at the end of each episode
//! `s_0, a_0, r_0, …, s_{T−1}, a_{T−1}, r_{T−1}`:
//!
//! ```text
//! for t = T−1 … 0:  G_t = r_t + γ G_{t+1}         (G_T = 0)
//! if normalize_returns:  G_t ← (G_t − mean_t G) / (std_t G + ε)
//! θ ← θ − α ∇θ [−(1/T) Σ_t G_t log π(a_t | s_t; θ)]
//! ```
//!
//! Sutton & Barto's box steps once per `t` with a `γ^t` factor; like the
//! report (and PyTorch's reference example) this takes one step on the mean
//! over the episode, without `γ^t`. Standardising the returns, on by default
//! for this agent, is a per-episode baseline and scale. A truncated episode
//! (the time limit) is treated as ending there: REINFORCE has no value
//! function to bootstrap its tail with (MC-A2C does).
//!
//! # A batch of episodes
//! With `batch_episodes = K > 1` the update waits for `K` episodes: each
//! one's `G_t` is computed as above, the returns of all `K` are standardised
//! together, and one step is taken on the mean over all their steps. One
//! episode's standardised returns only compare the steps of that episode
//! with each other: on Acrobot, where every step's reward is −1, `G_t` is a
//! function of the steps left, and the standardised returns of an episode
//! of 80 steps and of one of 500 look the same, so the update cannot tell a
//! good episode from a bad one. Standardised over a batch, a short
//! episode's returns lie above a long one's. (The batch's mean is a
//! constant baseline, not a learnt one: there is no critic.) A batch not yet
//! full is not in a checkpoint: a restarted learner starts a new one.
//!
//! # With actors: a truncated importance weight
//! A step an actor chose with older weights `μ` weighs its term with
//! `ρ_t = min(ρ̄, π(a_t|s_t)/μ(a_t|s_t))` (V-trace's policy-gradient weight,
//! Espeholt et al. 2018; [`super::vtrace`]): the advantage is `ρ_t G_t`. With
//! `ρ_t = 1` (one process, or `--vtrace false`) it is `G_t`, bit for bit.
//! MC-A2C's trust region (`--pg-clip ε`) applies here too when asked; it is
//! off by default, as it did not help REINFORCE (docs/performance.md).

use super::policy_gradient::{EpisodeBuffer, PolicyCore};
use super::{Agent, Core, Feed, Step};
use crate::config::Config;
use rlcore::nn::NnError;

/// The REINFORCE agent.
pub struct Reinforce {
    core: PolicyCore,
    episode: EpisodeBuffer,
    /// `G_t` of the episode (or the batch) being learnt from.
    returns: Vec<f32>,
    normalize_returns: bool,
    /// The buffers of an update.
    scratch: Scratch,
    /// Episodes per update (`batch_episodes`).
    batch_episodes: usize,
    /// The batch so far: its episodes' steps one after the other, with each
    /// step's return `G_t` in place of its reward (`batch.rewards`).
    batch: EpisodeBuffer,
    /// Episodes in `batch`.
    in_batch: usize,
}

impl Reinforce {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        Ok(Reinforce {
            core: PolicyCore::without_critic(cfg, obs_dim, n_actions)?,
            episode: EpisodeBuffer::default(),
            returns: Vec::new(),
            normalize_returns: cfg.normalize_returns,
            scratch: Scratch::default(),
            batch_episodes: cfg.batch_episodes.max(1),
            batch: EpisodeBuffer::default(),
            in_batch: 0,
        })
    }

    /// The end of an episode: its returns join the batch, and the update
    /// (the module doc's box) is taken once the batch holds `batch_episodes`.
    fn learn_from_episode(&mut self) {
        if self.batch_episodes == 1 {
            // One episode per update: no copy into the batch.
            discounted_returns(&self.episode.rewards, self.core.gamma, &mut self.returns);
            Self::update(&mut self.core, &self.episode, &mut self.returns, self.normalize_returns, &mut self.scratch);
            self.episode.clear();
            return;
        }
        // `batch.rewards` holds the batch's returns G_t, episode by episode.
        let start = self.batch.len();
        self.batch.obs.extend_from_slice(&self.episode.obs);
        self.batch.actions.extend_from_slice(&self.episode.actions);
        self.batch.behaviour.extend_from_slice(&self.episode.behaviour);
        discounted_returns(&self.episode.rewards, self.core.gamma, &mut self.returns);
        self.batch.rewards.extend_from_slice(&self.returns);
        debug_assert_eq!(self.batch.len(), start + self.episode.len());
        self.episode.clear();
        self.in_batch += 1;
        if self.in_batch < self.batch_episodes {
            return;
        }
        self.returns.clear();
        self.returns.extend_from_slice(&self.batch.rewards);
        Self::update(&mut self.core, &self.batch, &mut self.returns, self.normalize_returns, &mut self.scratch);
        self.batch.clear();
        self.in_batch = 0;
    }

    /// One step on the steps of `steps` with returns `returns` (standardised
    /// here when `normalize`).
    fn update(core: &mut PolicyCore, steps: &EpisodeBuffer, returns: &mut [f32], normalize: bool, s: &mut Scratch) {
        if normalize {
            standardise(returns);
        }
        // The advantage is the return itself, weighted: A_t = ρ_t G_t.
        let mut pass = core.forward(&steps.obs, steps.len());
        pass.importance_weights(&steps.actions, &steps.behaviour, &mut s.rho, &mut s.c);
        s.advantages.clear();
        s.advantages.extend(s.rho.iter().zip(returns.iter()).map(|(&rho, &g)| rho * g));
        pass.trust_region(&steps.actions, &steps.behaviour, &mut s.advantages);
        pass.step(&steps.actions, &s.advantages, &[]);
    }
}

/// The buffers of one update, kept between updates.
#[derive(Default)]
struct Scratch {
    /// `ρ_t G_t` of the steps being learnt from.
    advantages: Vec<f32>,
    /// V-trace's `ρ_t` and `c_t` (unused here) of those steps.
    rho: Vec<f32>,
    c: Vec<f32>,
}

/// `G_t = r_t + γ G_{t+1}` back from `G_T = 0`.
fn discounted_returns(rewards: &[f32], gamma: f32, returns: &mut Vec<f32>) {
    returns.resize(rewards.len(), 0.0);
    let mut g = 0.0;
    for (g_t, &r) in returns.iter_mut().zip(rewards).rev() {
        g = r + gamma * g;
        *g_t = g;
    }
}

/// `G_t ← (G_t − mean) / (std + ε)`, with the unbiased standard deviation and
/// `ε = f32::EPSILON`; an episode of one step is left as it is.
pub(crate) fn standardise(returns: &mut [f32]) {
    let n = returns.len();
    if n < 2 {
        return;
    }
    let mean = returns.iter().sum::<f32>() / n as f32;
    let var = returns.iter().map(|g| (g - mean) * (g - mean)).sum::<f32>() / (n - 1) as f32;
    let std = var.sqrt() + f32::EPSILON;
    for g in returns {
        *g = (*g - mean) / std;
    }
}

impl Agent for Reinforce {
    fn core(&self) -> &dyn Core {
        &self.core
    }

    fn core_mut(&mut self) -> &mut dyn Core {
        &mut self.core
    }

    fn observe(&mut self, t: &Step<'_>) {
        self.episode.push(t);
        if t.done() {
            self.learn_from_episode();
        }
    }

    fn end_episode(&mut self, episode: usize) {
        self.episode.clear();
        self.core.end_episode(episode);
    }

    fn feed(&self) -> Feed {
        Feed::Episodes
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::AlgoId;

    #[test]
    fn returns_discount_back_from_the_end_and_standardise_to_mean_0_std_1() {
        let mut g = Vec::new();
        discounted_returns(&[-1.0, -1.0, -1.0], 0.5, &mut g);
        assert_eq!(g, vec![-1.75, -1.5, -1.0]);
        standardise(&mut g);
        let mean = g.iter().sum::<f32>() / 3.0;
        let var = g.iter().map(|x| (x - mean) * (x - mean)).sum::<f32>() / 2.0;
        assert!(mean.abs() < 1e-6 && (var - 1.0).abs() < 1e-5, "mean {mean}, var {var}");
        let mut one = vec![-3.0];
        standardise(&mut one);
        assert_eq!(one, vec![-3.0]);
    }

    /// Play one episode of `len` steps (reward −1 each, terminated at the
    /// end) into `agent`.
    fn episode(agent: &mut Reinforce, len: usize) {
        let obs = [0.1f32; 6];
        for t in 0..len {
            agent.observe(&Step { terminated: t + 1 == len, ..Step::new(&obs, t % 3, -1.0, &obs) });
        }
    }

    /// `batch_episodes = 2`: the update waits for the second episode, and the
    /// returns of both are standardised together, so the short episode's
    /// returns lie above the long one's (one episode's own standardised
    /// returns would have mean 0 each).
    #[test]
    fn a_batch_of_episodes_is_one_update_on_returns_standardised_together() {
        let mut cfg = Config::defaults(AlgoId::Reinforce);
        cfg.hidden = vec![8];
        cfg.batch_episodes = 2;
        let mut agent = Reinforce::new(&cfg, 6, 3).unwrap();
        episode(&mut agent, 3);
        assert_eq!(agent.core.stats().updates, 0, "no update before the batch is full");
        episode(&mut agent, 9);
        assert_eq!(agent.core.stats().updates, 1);
        assert_eq!(agent.returns.len(), 12);
        let mean = |g: &[f32]| g.iter().sum::<f32>() / g.len() as f32;
        let (short, long) = agent.returns.split_at(3);
        assert!(mean(&agent.returns).abs() < 1e-5, "the batch's returns have mean 0");
        assert!(mean(short) > 0.5 && mean(long) < 0.0, "short {}, long {}", mean(short), mean(long));
        assert!(agent.batch.is_empty() && agent.in_batch == 0);
        episode(&mut agent, 4);
        assert_eq!(agent.core.stats().updates, 1);
        episode(&mut agent, 4);
        assert_eq!(agent.core.stats().updates, 2);
    }

    /// One episode per update (`batch_episodes = 1`, Table 1's) steps at the
    /// end of every episode on that episode's own standardised returns.
    #[test]
    fn one_episode_per_update_standardises_each_episode_alone() {
        let mut cfg = Config::defaults(AlgoId::Reinforce);
        cfg.hidden = vec![8];
        let mut agent = Reinforce::new(&cfg, 6, 3).unwrap();
        episode(&mut agent, 3);
        episode(&mut agent, 9);
        assert_eq!(agent.core.stats().updates, 2);
        assert_eq!(agent.returns.len(), 9);
        assert!(agent.returns.iter().sum::<f32>().abs() < 1e-5);
        assert!(agent.batch.is_empty());
    }
}
