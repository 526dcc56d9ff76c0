//! REINFORCE, Monte-Carlo policy gradient (Williams, 1992; Sutton & Barto
//! 2018, §13.3): at the end of each episode,
//!
//! ```text
//! G_t = Σ_k γ^k r_{t+k}                         (standardised when normalize_returns)
//! θ ← θ − α ∇θ [−mean_t G_t log π(a_t | s_t; θ)]
//! ```
//!
//! Standardising the returns, as PyTorch's reference REINFORCE example does,
//! is on by default for this agent (a per-episode baseline and scale).

use super::actor_critic::{ActorCritic, EpisodeBuffer};
use super::{Agent, AgentStats, Streams, Transition};
use crate::config::Config;
use rlcore::nn::NnError;

/// The REINFORCE agent.
pub struct Reinforce {
    pg: ActorCritic,
    episode: EpisodeBuffer,
    streams: Streams,
    gamma: f32,
    normalize: bool,
    lr_decay: f32,
}

impl Reinforce {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        let mut streams = Streams::new(cfg.seed);
        let pg = ActorCritic::new(cfg, obs_dim, n_actions, false, &mut streams.init)?;
        Ok(Reinforce {
            pg,
            episode: EpisodeBuffer::default(),
            streams,
            gamma: cfg.gamma,
            normalize: cfg.normalize_returns,
            lr_decay: cfg.lr_decay,
        })
    }
}

impl Agent for Reinforce {
    fn act(&mut self, obs: &[f32]) -> usize {
        self.pg.act(obs, &mut self.streams.act)
    }

    fn greedy(&mut self, obs: &[f32]) -> usize {
        self.pg.greedy(obs)
    }

    fn observe(&mut self, t: &Transition<'_>) {
        self.episode.push(t.obs, t.action, t.reward);
        if t.done() {
            self.episode.compute_returns(self.gamma, 0.0);
            if self.normalize {
                self.episode.normalize_returns();
            }
            self.pg.update(&self.episode.obs, &self.episode.actions, &self.episode.returns, &mut self.streams.act);
            self.episode.clear();
        }
    }

    fn end_episode(&mut self, _episode: usize) {
        self.episode.clear();
        self.pg.decay_lr(self.lr_decay);
    }

    fn reinitialise(&mut self) {
        self.pg.reinitialise(&mut self.streams.init);
    }

    fn stats(&self) -> AgentStats {
        AgentStats { updates: self.pg.updates(), epsilon: None, lr: self.pg.lr() }
    }
}
