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

use super::value::ValueAgent;
use super::{Agent, AgentStats, Transition, td_target};
use crate::config::Config;
use rlcore::nn::{Mlp, NnError};

/// The semi-gradient Q-learning agent.
pub struct QLearning(ValueAgent);

impl QLearning {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        Ok(QLearning(ValueAgent::new(cfg, obs_dim, n_actions)?))
    }
}

impl Agent for QLearning {
    fn act(&mut self, obs: &[f32]) -> usize {
        self.0.act(obs)
    }

    fn greedy(&mut self, obs: &[f32]) -> usize {
        self.0.greedy(obs)
    }

    fn observe(&mut self, t: &Transition<'_>) {
        let max_q_next = self.0.max_next(t.next_obs, t.terminated);
        let y = td_target(t.reward, self.0.gamma, t.terminated, max_q_next);
        self.0.fit_one(t.obs, t.action, y);
    }

    fn end_episode(&mut self, episode: usize) {
        self.0.end_episode(episode);
    }

    fn reinitialise(&mut self) {
        self.0.reinitialise();
    }

    fn stats(&self) -> AgentStats {
        self.0.stats()
    }

    fn behaviour_net(&self) -> (&Mlp, &[f32]) {
        self.0.behaviour_net()
    }

    fn save(&self, s: &mut rlcore::state::State, _replay: bool) {
        self.0.save(s);
    }

    fn load(&mut self, s: &rlcore::state::State) -> Result<(), rlcore::state::StateError> {
        self.0.load(s)
    }
}
