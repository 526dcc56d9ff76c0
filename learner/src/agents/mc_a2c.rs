//! Monte-Carlo advantage actor-critic: REINFORCE with a learned baseline
//! (Sutton & Barto 2018, §13.4), as this file computes it at the end of each
//! episode `s_0, a_0, r_0, …, s_{T−1}, a_{T−1}, r_{T−1}, s_T`:
//!
//! ```text
//! G_T = 0 if s_T is terminal, V(s_T; φ) if the episode was truncated
//! for t = T−1 … 0:  G_t = r_t + γ G_{t+1}
//! A_t = G_t − V(s_t; φ)
//! θ ← θ − α ∇θ [−(1/T) Σ_t A_t log π(a_t | s_t; θ)]
//! φ ← φ − α ∇φ (1/T) Σ_t (V(s_t; φ) − G_t)²
//! ```
//!
//! As in the report, one step on the mean over the episode (Sutton & Barto's
//! box steps once per `t`, with a `γ^t` factor). `V(s_T)` is read without
//! dropout, `V(s_t)` from the update's own training-mode forward pass. With
//! `--shared-net` both losses step one network (see [`super::policy_gradient`]).
//!
//! With `normalize_returns` (off by default; the report's code has it) the
//! returns are standardised over the episode, as REINFORCE's are, before the
//! advantages are formed, and the critic fits the standardised returns.

use super::policy_gradient::{EpisodeBuffer, PolicyCore};
use super::{Agent, Core, Feed, Step};
use crate::config::Config;
use rlcore::nn::NnError;

/// The MC-A2C agent.
pub struct McA2c {
    core: PolicyCore,
    episode: EpisodeBuffer,
    /// `G_t` of the episode being learnt from.
    returns: Vec<f32>,
    /// `A_t` of the episode being learnt from.
    advantages: Vec<f32>,
    normalize_returns: bool,
}

impl McA2c {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        Ok(McA2c {
            core: PolicyCore::with_critic(cfg, obs_dim, n_actions)?,
            episode: EpisodeBuffer::default(),
            returns: Vec::new(),
            advantages: Vec::new(),
            normalize_returns: cfg.normalize_returns,
        })
    }

    /// The update at the end of an episode whose last step `last` led to
    /// `s_T` (the module doc's box).
    fn learn_from_episode(&mut self, last: &Step<'_>) {
        let g_tail = if last.terminated { 0.0 } else { self.core.value(last.next_obs) };
        discounted_returns(&self.episode.rewards, self.core.gamma, g_tail, &mut self.returns);
        if self.normalize_returns {
            super::reinforce::standardise(&mut self.returns);
        }
        let pass = self.core.forward(&self.episode.obs, self.episode.len());
        self.advantages.clear();
        self.advantages.extend(self.returns.iter().zip(pass.values()).map(|(&g, &v)| g - v));
        pass.step(&self.episode.actions, &self.advantages, &self.returns);
        self.episode.clear();
    }
}

/// `G_t = r_t + γ G_{t+1}` back from `G_T = g_tail`.
fn discounted_returns(rewards: &[f32], gamma: f32, g_tail: f32, returns: &mut Vec<f32>) {
    returns.resize(rewards.len(), 0.0);
    let mut g = g_tail;
    for (g_t, &r) in returns.iter_mut().zip(rewards).rev() {
        g = r + gamma * g;
        *g_t = g;
    }
}

impl Agent for McA2c {
    fn core(&self) -> &dyn Core {
        &self.core
    }

    fn core_mut(&mut self) -> &mut dyn Core {
        &mut self.core
    }

    fn observe(&mut self, t: &Step<'_>) {
        self.episode.push(t.obs, t.action, t.reward);
        if t.done() {
            self.learn_from_episode(t);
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
    fn returns_discount_back_from_the_tail() {
        let mut g = Vec::new();
        discounted_returns(&[-1.0, -1.0, -1.0], 0.5, 0.0, &mut g);
        assert_eq!(g, vec![-1.75, -1.5, -1.0]);
        discounted_returns(&[-1.0, -1.0, -1.0], 0.5, -8.0, &mut g);
        assert_eq!(g, vec![-2.75, -3.5, -5.0]);
    }

    /// A truncated episode's returns bootstrap from `V(s_T)`; a terminated
    /// one's do not. Seen through the critic's first step: with the same
    /// episode, only the truncated one's targets carry `γ^{T−t} V(s_T)`.
    #[test]
    fn only_a_truncated_episode_bootstraps_its_tail() {
        let mut cfg = Config::defaults(AlgoId::McA2c);
        cfg.hidden = vec![8];
        let (obs, s_t) = ([0.1f32; 6], [0.7f32, -0.2, 0.4, 0.9, 1.5, -2.0]);
        let mut returns = Vec::new();
        for truncated in [false, true] {
            let mut agent = McA2c::new(&cfg, 6, 3).unwrap();
            let v_tail = agent.core.value(&s_t);
            assert!(v_tail.abs() > 1e-6, "the check needs V(s_T) ≠ 0");
            agent.observe(&Step {
                obs: &obs,
                action: 0,
                reward: -1.0,
                next_obs: &s_t,
                terminated: !truncated,
                truncated,
                next_action: None,
            });
            assert_eq!(agent.core.stats().updates, 1);
            assert!(agent.episode.is_empty());
            returns.push((agent.returns[0], v_tail));
        }
        assert_eq!(returns[0].0, -1.0);
        assert_eq!(returns[1].0, -1.0 + cfg.gamma * returns[1].1);
    }

    /// `normalize_returns` (the report's code): the critic's targets are the
    /// episode's standardised returns; without it, the returns themselves.
    #[test]
    fn returns_are_standardised_only_when_asked() {
        for normalize in [false, true] {
            let mut cfg = Config::defaults(AlgoId::McA2c);
            cfg.hidden = vec![8];
            cfg.normalize_returns = normalize;
            let mut agent = McA2c::new(&cfg, 6, 3).unwrap();
            let obs = [0.1f32; 6];
            for t in 0..3 {
                agent.observe(&Step {
                    obs: &obs,
                    action: 0,
                    reward: -1.0,
                    next_obs: &obs,
                    terminated: t == 2,
                    truncated: false,
                    next_action: None,
                });
            }
            let mean = agent.returns.iter().sum::<f32>() / 3.0;
            if normalize {
                assert!(mean.abs() < 1e-6, "mean {mean}");
            } else {
                assert_eq!(agent.returns[2], -1.0);
            }
        }
    }
}
