//! One-step (TD(0)) advantage actor-critic (Sutton & Barto 2018, §13.5,
//! without the γ^t factor, as is usual): after every step,
//!
//! ```text
//! y = r + γ · (1 − terminated) · V(s'; φ)        (bootstraps through truncation)
//! δ = y − V(s; φ)
//! θ ← θ − α ∇θ [−δ log π(a | s; θ)]
//! φ ← φ − α ∇φ (V(s; φ) − y)²
//! ```

use super::actor_critic::PolicyAgent;
use super::{Agent, AgentStats, Transition, td_target};
use crate::config::Config;
use rlcore::nn::{Mlp, NnError};

/// The TD(0)-A2C agent.
pub struct TdA2c(PolicyAgent);

impl TdA2c {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        Ok(TdA2c(PolicyAgent::new(cfg, obs_dim, n_actions, true)?))
    }

    /// The TD target `r + γ(1 − terminated)V(s')` of a step.
    pub fn td_target(&mut self, t: &Transition<'_>) -> f32 {
        let v_next = if t.terminated { 0.0 } else { self.0.ac.value(t.next_obs) };
        td_target(t.reward, self.0.gamma, t.terminated, v_next)
    }
}

impl Agent for TdA2c {
    fn act(&mut self, obs: &[f32]) -> usize {
        self.0.act(obs)
    }

    fn greedy(&mut self, obs: &[f32]) -> usize {
        self.0.ac.greedy(obs)
    }

    fn observe(&mut self, t: &Transition<'_>) {
        let y = self.td_target(t);
        self.0.update(t.obs, &[t.action as u8], &[y]);
    }

    fn end_episode(&mut self, _episode: usize) {
        self.0.end_episode();
    }

    fn reinitialise(&mut self) {
        self.0.reinitialise();
    }

    fn stats(&self) -> AgentStats {
        self.0.stats()
    }

    fn behaviour_net(&self) -> (&Mlp, &[f32]) {
        self.0.ac.behaviour_net()
    }

    fn save(&self, s: &mut rlcore::state::State, _replay: bool) {
        self.0.save(s);
    }

    fn load(&mut self, s: &rlcore::state::State) -> Result<(), rlcore::state::StateError> {
        self.0.load(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::AlgoId;

    /// The classic silent bug on a time limit: treating truncation as
    /// termination. A truncated step must bootstrap from V(s'); only a
    /// terminal one may drop it.
    #[test]
    fn targets_bootstrap_through_truncation_not_termination() {
        let mut cfg = Config::defaults(AlgoId::TdA2c);
        cfg.hidden = vec![8];
        let mut agent = TdA2c::new(&cfg, 6, 3).unwrap();
        let (obs, next) = ([0.1f32; 6], [0.7f32, -0.2, 0.4, 0.9, 1.5, -2.0]);
        let step = |terminated, truncated| Transition {
            obs: &obs,
            action: 1,
            reward: -1.0,
            next_obs: &next,
            terminated,
            truncated,
            next_action: None,
        };
        let v_next = agent.0.ac.value(&next);
        assert!(v_next.abs() > 1e-6, "the check needs V(s') ≠ 0");
        let plain = agent.td_target(&step(false, false));
        assert_eq!(agent.td_target(&step(false, true)), plain);
        assert_eq!(plain, -1.0 + cfg.gamma * v_next);
        assert_eq!(agent.td_target(&step(true, false)), -1.0);
        assert_eq!(agent.td_target(&step(true, true)), -1.0);
    }
}
