//! One-step (TD(0)) advantage actor-critic (Sutton & Barto 2018, §13.5), as
//! this file computes it after every step `(s, a, r, s')`:
//!
//! ```text
//! y = r + γ · (1 − terminated) · V(s'; φ)        (bootstraps through truncation)
//! δ = y − V(s; φ)
//! θ ← θ − α ∇θ [−δ log π(a | s; θ)]
//! φ ← φ − α ∇φ (V(s; φ) − y)²
//! ```
//!
//! Without the box's `I = γ^t` factor, as is usual. `V(s')` is read without
//! dropout, `V(s)` from the update's own training-mode forward pass. With
//! `--shared-net` both losses step one network (see [`super::policy_gradient`]).

use super::policy_gradient::PolicyCore;
use super::{Agent, Core, Step, td_target};
use crate::config::Config;
use rlcore::nn::NnError;

/// The TD(0)-A2C agent.
pub struct TdA2c {
    core: PolicyCore,
}

impl TdA2c {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        Ok(TdA2c { core: PolicyCore::with_critic(cfg, obs_dim, n_actions)? })
    }

    /// The TD target `y = r + γ(1 − terminated)V(s')` of a step.
    pub fn td_target(&mut self, t: &Step<'_>) -> f32 {
        let v_next = if t.terminated { 0.0 } else { self.core.value(t.next_obs) };
        td_target(t.reward, self.core.gamma, t.terminated, v_next)
    }
}

impl Agent for TdA2c {
    fn core(&self) -> &dyn Core {
        &self.core
    }

    fn core_mut(&mut self) -> &mut dyn Core {
        &mut self.core
    }

    fn observe(&mut self, t: &Step<'_>) {
        let y = self.td_target(t);
        let pass = self.core.forward(t.obs, 1);
        let delta = y - pass.values()[0];
        pass.step(&[t.action as u8], &[delta], &[y]);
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
        let step = |terminated, truncated| Step {
            obs: &obs,
            action: 1,
            reward: -1.0,
            next_obs: &next,
            terminated,
            truncated,
            next_action: None,
            stream: 0,
        };
        let v_next = agent.core.value(&next);
        assert!(v_next.abs() > 1e-6, "the check needs V(s') ≠ 0");
        let plain = agent.td_target(&step(false, false));
        assert_eq!(agent.td_target(&step(false, true)), plain);
        assert_eq!(plain, -1.0 + cfg.gamma * v_next);
        assert_eq!(agent.td_target(&step(true, false)), -1.0);
        assert_eq!(agent.td_target(&step(true, true)), -1.0);
    }
}
