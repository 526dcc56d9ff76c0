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
//!
//! # With actors: V-trace
//! A step an actor chose with older weights `μ` is corrected with V-trace
//! (Espeholt et al. 2018; [`super::vtrace`]) over its one step: with
//! `ρ = min(ρ̄, π(a|s)/μ(a|s))`
//!
//! ```text
//! v = V(s) + ρ δ  (computed as y − (1 − ρ) δ)     the critic's target instead of y
//! A = ρ δ                                          the policy gradient's advantage instead of δ
//! ```
//!
//! (the traces `c` do not enter one step). With `ρ = 1` (one process, or
//! `--vtrace false`) these are `y` and `δ`, bit for bit.
//!
//! Two keys run it as the report's code did (`--preset report-code`):
//! `discount_actor_loss` multiplies the actor's loss by `I = γ^t` (`t` the
//! step of the episode, from 0), as the box does; `critic_full_gradient`
//! reads `V(s')` from the update's training-mode pass and differentiates the
//! critic's loss through it too, `∇φ ℓ(V(s) − r − γV(s'))`, where the box
//! holds the target constant (the semi-gradient). On a terminal step the
//! code's target `r + γV(s') − γV(s')` has no gradient through `V(s')`.
//! `I` needs each environment's steps in order, so with `discount_actor_loss`
//! a run with actors feeds this agent whole episodes ([`Feed::Episodes`]: it
//! still takes one step per transition, each environment's in order).

use super::policy_gradient::PolicyCore;
use super::{Agent, Core, Feed, Step, td_target};
use crate::config::Config;
use rlcore::nn::NnError;

/// The TD(0)-A2C agent.
pub struct TdA2c {
    core: PolicyCore,
    /// V-trace's `ρ` and `c` of the step being learnt from.
    rho: Vec<f32>,
    c: Vec<f32>,
    /// `cfg.discount_actor_loss`.
    discount_actor_loss: bool,
    /// `cfg.critic_full_gradient`.
    full_gradient: bool,
    /// `I = γ^t` of the episode's current step.
    i: f32,
}

impl TdA2c {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        Ok(TdA2c {
            core: PolicyCore::with_critic(cfg, obs_dim, n_actions)?,
            rho: Vec::new(),
            c: Vec::new(),
            discount_actor_loss: cfg.discount_actor_loss,
            full_gradient: cfg.critic_full_gradient,
            i: 1.0,
        })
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
        let i = if self.discount_actor_loss { self.i } else { 1.0 };
        let action = [t.action as u8];
        if self.full_gradient {
            // The report's code, which has no actors: the configuration
            // refuses V-trace with it, so `ρ = 1` here.
            let gamma = self.core.gamma;
            let pass = self.core.forward_with_next(t.obs, t.next_obs);
            let c = if t.terminated { 0.0 } else { gamma };
            let y = t.reward + c * pass.next_value();
            let delta = y - pass.values()[0];
            pass.through_next(c).step(&action, &[i * delta], &[y]);
        } else {
            let y = self.td_target(t);
            let mut pass = self.core.forward(t.obs, 1);
            pass.importance_weights(&action, &[t.behaviour_prob], &mut self.rho, &mut self.c);
            let rho = self.rho[0];
            let delta = y - pass.values()[0];
            let v = y - (1.0 - rho) * delta;
            pass.step(&action, &[i * rho * delta], &[v]);
        }
        self.i = if t.done() { 1.0 } else { self.i * self.core.gamma };
    }

    fn end_episode(&mut self, episode: usize) {
        self.i = 1.0;
        self.core.end_episode(episode);
    }

    /// Steps in arrival order; whole episodes with `discount_actor_loss`,
    /// whose `I = γ^t` counts one environment's steps.
    fn feed(&self) -> Feed {
        if self.discount_actor_loss { Feed::Episodes } else { Feed::Steps }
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
        let step = |terminated, truncated| Step { terminated, truncated, ..Step::new(&obs, 1, -1.0, &next) };
        let v_next = agent.core.value(&next);
        assert!(v_next.abs() > 1e-6, "the check needs V(s') ≠ 0");
        let plain = agent.td_target(&step(false, false));
        assert_eq!(agent.td_target(&step(false, true)), plain);
        assert_eq!(plain, -1.0 + cfg.gamma * v_next);
        assert_eq!(agent.td_target(&step(true, false)), -1.0);
        assert_eq!(agent.td_target(&step(true, true)), -1.0);
    }

    /// `discount_actor_loss`: `I` is `γ^t` of the step being learnt from,
    /// and 1 again at the next episode; without the key the actor's loss is
    /// never discounted.
    #[test]
    fn the_actor_loss_is_discounted_by_gamma_to_the_t_only_when_asked() {
        for discount in [false, true] {
            let mut cfg = Config::defaults(AlgoId::TdA2c);
            cfg.hidden = vec![8];
            cfg.gamma = 0.5;
            cfg.discount_actor_loss = discount;
            cfg.critic_full_gradient = discount;
            let mut agent = TdA2c::new(&cfg, 6, 3).unwrap();
            let obs = [0.1f32; 6];
            let step = |truncated| Step { truncated, ..Step::new(&obs, 1, -1.0, &obs) };
            for _ in 0..3 {
                agent.observe(&step(false));
            }
            assert_eq!(agent.i, 0.125, "γ^3 after three steps");
            agent.observe(&step(true));
            assert_eq!(agent.i, 1.0, "a new episode starts at t = 0");
            assert_eq!(agent.feed(), if discount { Feed::Episodes } else { Feed::Steps });
            assert_eq!(agent.core.stats().updates, 4);
        }
    }
}
