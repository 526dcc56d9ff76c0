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
    /// `G_t` of the episode being learnt from.
    returns: Vec<f32>,
    normalize_returns: bool,
    /// `ρ_t G_t` of the episode being learnt from.
    advantages: Vec<f32>,
    /// V-trace's `ρ_t` and `c_t` (unused here) of that episode.
    rho: Vec<f32>,
    c: Vec<f32>,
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
            advantages: Vec::new(),
            rho: Vec::new(),
            c: Vec::new(),
        })
    }

    /// The update at the end of an episode (the module doc's box).
    fn learn_from_episode(&mut self) {
        discounted_returns(&self.episode.rewards, self.core.gamma, &mut self.returns);
        if self.normalize_returns {
            standardise(&mut self.returns);
        }
        // The advantage is the return itself, weighted: A_t = ρ_t G_t.
        let ep = &self.episode;
        let mut pass = self.core.forward(&ep.obs, ep.len());
        pass.importance_weights(&ep.actions, &ep.behaviour, &mut self.rho, &mut self.c);
        self.advantages.clear();
        self.advantages.extend(self.rho.iter().zip(&self.returns).map(|(&rho, &g)| rho * g));
        pass.trust_region(&ep.actions, &ep.behaviour, &mut self.advantages);
        pass.step(&ep.actions, &self.advantages, &[]);
        self.episode.clear();
    }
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
}
