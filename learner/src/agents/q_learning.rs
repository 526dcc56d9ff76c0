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

use super::value::ValueCore;
use super::{Agent, Core, Step, td_target};
use crate::config::Config;
use rlcore::nn::NnError;

/// The semi-gradient Q-learning agent.
pub struct QLearning {
    core: ValueCore,
}

impl QLearning {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        Ok(QLearning { core: ValueCore::new(cfg, obs_dim, n_actions)? })
    }
}

impl Agent for QLearning {
    fn core(&self) -> &dyn Core {
        &self.core
    }

    fn core_mut(&mut self) -> &mut dyn Core {
        &mut self.core
    }

    fn observe(&mut self, t: &Step<'_>) {
        let max_q_next = self.core.max_next(t.next_obs, t.terminated);
        let y = td_target(t.reward, self.core.gamma, t.terminated, max_q_next);
        self.core.fit_one(t.obs, t.action, y);
    }
}
