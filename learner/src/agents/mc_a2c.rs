//! Monte-Carlo advantage actor-critic (REINFORCE with a learned baseline;
//! Sutton & Barto 2018, §13.4): at the end of each episode,
//!
//! ```text
//! G_t = Σ_k γ^k r_{t+k}  (+ γ^{T−t} V(s_T) if the episode was truncated)
//! A_t = G_t − V(s_t; φ)
//! θ ← θ − α ∇θ [−mean_t A_t log π(a_t | s_t; θ)]
//! φ ← φ − α ∇φ mean_t (V(s_t; φ) − G_t)²
//! ```

use super::actor_critic::{ActorCritic, EpisodeBuffer};
use super::{Agent, AgentStats, Streams, Transition};
use crate::config::Config;
use rlcore::nn::NnError;

/// The MC-A2C agent.
pub struct McA2c {
    ac: ActorCritic,
    episode: EpisodeBuffer,
    streams: Streams,
    gamma: f32,
    lr_decay: f32,
}

impl McA2c {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        let mut streams = Streams::new(cfg.seed);
        let ac = ActorCritic::new(cfg, obs_dim, n_actions, true, &mut streams.init)?;
        Ok(McA2c { ac, episode: EpisodeBuffer::default(), streams, gamma: cfg.gamma, lr_decay: cfg.lr_decay })
    }
}

impl Agent for McA2c {
    fn act(&mut self, obs: &[f32]) -> usize {
        self.ac.act(obs, &mut self.streams.act)
    }

    fn greedy(&mut self, obs: &[f32]) -> usize {
        self.ac.greedy(obs)
    }

    fn observe(&mut self, t: &Transition<'_>) {
        self.episode.push(t.obs, t.action, t.reward);
        if t.done() {
            // G_T: nothing after a terminal state; V(s_T) after a time limit.
            let tail = if t.terminated { 0.0 } else { self.ac.value(t.next_obs) };
            self.episode.compute_returns(self.gamma, tail);
            self.ac.update(&self.episode.obs, &self.episode.actions, &self.episode.returns, &mut self.streams.act);
            self.episode.clear();
        }
    }

    fn end_episode(&mut self, _episode: usize) {
        self.episode.clear();
        self.ac.decay_lr(self.lr_decay);
    }

    fn reinitialise(&mut self) {
        self.ac.reinitialise(&mut self.streams.init);
    }

    fn stats(&self) -> AgentStats {
        AgentStats { updates: self.ac.updates(), epsilon: None, lr: self.ac.lr() }
    }
}
