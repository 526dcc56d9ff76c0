//! Semi-gradient SARSA (Rummery & Niranjan, 1994; Sutton & Barto 2018,
//! §10.1): after every step the next action `a'` is drawn from the behaviour
//! policy, used in the target and then actually taken,
//!
//! ```text
//! a' ~ π(· | s')
//! y = r + γ · (1 − terminated) · Q(s', a')
//! θ ← θ − α ∇θ ½(Q(s, a; θ) − y)²
//! ```
//!
//! When the episode is truncated, `a'` is drawn for the target only (the next
//! episode starts from a reset).

use super::exploration::Exploration;
use super::value::QFunction;
use super::{Agent, AgentStats, Streams, Transition, td_target};
use crate::config::Config;
use rlcore::nn::{NnError, argmax};

/// The semi-gradient SARSA agent.
pub struct Sarsa {
    q: QFunction,
    explore: Exploration,
    streams: Streams,
    gamma: f32,
    lr_decay: f32,
    /// `a'`, chosen in the last update, to be taken next.
    next_action: Option<usize>,
}

impl Sarsa {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        let mut streams = Streams::new(cfg.seed);
        let q = QFunction::new(cfg, obs_dim, n_actions, &mut streams.init)?;
        Ok(Sarsa {
            q,
            explore: Exploration::new(cfg, n_actions),
            streams,
            gamma: cfg.gamma,
            lr_decay: cfg.lr_decay,
            next_action: None,
        })
    }
}

impl Agent for Sarsa {
    fn act(&mut self, obs: &[f32]) -> usize {
        if let Some(a) = self.next_action.take() {
            return a;
        }
        let q = self.q.values(obs, 1);
        self.explore.select(q, &mut self.streams.act)
    }

    fn greedy(&mut self, obs: &[f32]) -> usize {
        argmax(self.q.values(obs, 1))
    }

    fn observe(&mut self, t: &Transition<'_>) {
        let q_next_a = if t.terminated {
            self.next_action = None;
            0.0
        } else {
            let q_next = self.q.values(t.next_obs, 1);
            let a_next = self.explore.select(q_next, &mut self.streams.act);
            self.next_action = (!t.truncated).then_some(a_next);
            q_next[a_next]
        };
        let y = td_target(t.reward, self.gamma, t.terminated, q_next_a);
        self.q.fit(t.obs, &[t.action as u8], &[y], &mut self.streams.act);
    }

    fn end_episode(&mut self, episode: usize) {
        self.next_action = None;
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
