//! Semi-gradient Q-learning (Watkins, 1989; Sutton & Barto 2018, §10.1 with
//! the max target): after every step,
//!
//! ```text
//! y = r + γ · (1 − terminated) · max_a' Q(s', a')
//! θ ← θ − α ∇θ ½(Q(s, a; θ) − y)²        (y held constant: semi-gradient)
//! ```
//!
//! with a one-hidden-layer network without biases, an ε-greedy (or softmax)
//! behaviour policy and the learning rate decayed by γ_α per episode.

use super::exploration::Exploration;
use super::value::QFunction;
use super::{Agent, AgentStats, Streams, Transition, td_target};
use crate::config::Config;
use rlcore::nn::{NnError, argmax};

/// The semi-gradient Q-learning agent.
pub struct QLearning {
    q: QFunction,
    explore: Exploration,
    streams: Streams,
    gamma: f32,
    lr_decay: f32,
}

impl QLearning {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        let mut streams = Streams::new(cfg.seed);
        let q = QFunction::new(cfg, obs_dim, n_actions, &mut streams.init)?;
        Ok(QLearning {
            q,
            explore: Exploration::new(cfg, n_actions),
            streams,
            gamma: cfg.gamma,
            lr_decay: cfg.lr_decay,
        })
    }
}

impl Agent for QLearning {
    fn act(&mut self, obs: &[f32]) -> usize {
        let q = self.q.values(obs, 1);
        self.explore.select(q, &mut self.streams.act)
    }

    fn greedy(&mut self, obs: &[f32]) -> usize {
        argmax(self.q.values(obs, 1))
    }

    fn observe(&mut self, t: &Transition<'_>) {
        let max_q_next = if t.terminated {
            0.0
        } else {
            let q_next = self.q.values(t.next_obs, 1);
            q_next.iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v))
        };
        let y = td_target(t.reward, self.gamma, t.terminated, max_q_next);
        self.q.fit(t.obs, &[t.action as u8], &[y], &mut self.streams.act);
    }

    fn end_episode(&mut self, episode: usize) {
        self.explore.end_episode(episode);
        self.q.model.decay_lr(self.lr_decay);
    }

    fn reinitialise(&mut self) {
        self.q.model.reinitialise(&mut self.streams.init);
    }

    fn stats(&self) -> AgentStats {
        AgentStats { updates: self.q.model.updates(), epsilon: self.explore.epsilon(), lr: self.q.model.lr() }
    }
}
