//! Advantage actor-critic over n-step rollouts of many environments at once
//! (Mnih et al. 2016, "Asynchronous methods for deep reinforcement
//! learning", in its synchronous form: Stable-Baselines3's A2C). Every
//! environment feeding the learner (the `n_envs` of one process, or `K × N`
//! of `N` actors) plays `n_steps` steps; then one update on the whole batch
//! of `B = n_steps × n_envs` steps:
//!
//! ```text
//! for each environment, t = n−1 … 0 (nothing bootstraps through a terminal s'_t):
//!     G_t = r_t + γ V(s'_t; φ)        at the rollout's last step or an episode's end (V(s'_t) = 0 if terminal)
//!     G_t = r_t + γ G_{t+1}           otherwise                                    (the n-step return)
//! A_t = G_t − V(s_t; φ)                (standardised over the batch with --normalize-advantage)
//! L   = −(1/B) Σ_t A_t log π(a_t|s_t; θ)  +  vf_coef · (1/B) Σ_t (V(s_t; φ) − G_t)²  −  ent_coef · (1/B) Σ_t H(π(·|s_t; θ))
//! one gradient step on L (each network its own Adam; gradient norm clipped to max_grad_norm)
//! ```
//!
//! With actors, steps were played by weights up to a few updates old: the
//! targets and advantages are then V-trace's (λ = 1, [`super::rollout`]),
//! which with `π = μ` are the n-step returns above.
//!
//! `V(s'_t)` and `V(s_t)` in the targets are read without dropout, before
//! the update; the gradient's `V(s_t)` from its training-mode pass. With
//! `--shared-net` one network has both heads (see [`super::policy_gradient`]).

use super::policy_gradient::PolicyCore;
use super::rollout::{Batch, Rollouts, Vtrace, add_entropy_grad, importance_ratio, standardise};
use super::vtrace::Truncation;
use super::{Agent, Core, Step};
use crate::config::Config;
use rlcore::nn::NnError;
use rlcore::state::{State, StateError};

/// The A2C agent.
pub struct A2c {
    core: PolicyCore,
    rollouts: Rollouts,
    ent_coef: f32,
    vf_coef: f32,
    normalize_advantage: bool,
    /// `V(s_t)`, `V(s'_t)`, `G_t`, `A_t` of the rollout being learnt from.
    values: Vec<f32>,
    next_values: Vec<f32>,
    returns: Vec<f32>,
    advantages: Vec<f32>,
    /// `π(a_t|s_t)/μ(a_t|s_t)` (V-trace), as `log π` first.
    ratios: Vec<f32>,
    /// V-trace for rollouts an actor played; `None` with `--vtrace false`.
    vtrace: Option<Vtrace>,
    d_logits: Vec<f32>,
    d_values: Vec<f32>,
    probs: Vec<f32>,
}

impl A2c {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        Ok(A2c {
            core: PolicyCore::with_critic(cfg, obs_dim, n_actions)?,
            rollouts: Rollouts::new(cfg.n_steps, cfg.n_envs, obs_dim),
            ent_coef: cfg.ent_coef,
            vf_coef: cfg.value_coef,
            normalize_advantage: cfg.normalize_advantage,
            values: Vec::new(),
            next_values: Vec::new(),
            returns: Vec::new(),
            advantages: Vec::new(),
            ratios: Vec::new(),
            vtrace: cfg
                .vtrace
                .then(|| Vtrace::new(Truncation { rho_bar: cfg.vtrace_rho_bar, c_bar: cfg.vtrace_c_bar }, 1.0)),
            d_logits: Vec::new(),
            d_values: Vec::new(),
            probs: vec![0.0; n_actions],
        })
    }

    /// The update on a ready rollout (the module doc's box).
    fn learn_from_rollout(&mut self) {
        let b: &Batch = self.rollouts.take();
        let (batch, gamma) = (b.len(), self.core.gamma);
        self.core.values_into(&b.obs, batch, &mut self.values);
        self.core.values_into(&b.next_obs, batch, &mut self.next_values);
        if let (Some(vtrace), true) = (self.vtrace.as_mut(), b.off_policy()) {
            self.core.log_probs_into(&b.obs, batch, &b.actions, &mut self.ratios);
            for (r, &mu) in self.ratios.iter_mut().zip(&b.behaviour_probs) {
                *r = importance_ratio(*r, mu);
            }
            vtrace.targets(
                b,
                &self.values,
                &self.next_values,
                &self.ratios,
                gamma,
                &mut self.returns,
                &mut self.advantages,
            );
        } else {
            n_step_returns(b, &self.next_values, gamma, &mut self.returns);
            self.advantages.clear();
            self.advantages.extend(self.returns.iter().zip(&self.values).map(|(&g, &v)| g - v));
        }
        if self.normalize_advantage {
            standardise(&mut self.advantages);
        }

        let (n, tau) = (self.core.n_actions(), self.core.tau());
        let inv_b = 1.0 / batch as f32;
        let pass = self.core.forward(&b.obs, batch);
        self.d_logits.resize(batch * n, 0.0);
        self.d_values.resize(batch, 0.0);
        for t in 0..batch {
            let d = &mut self.d_logits[t * n..(t + 1) * n];
            // ∂/∂z of −(1/B) A_t log π(a_t|s_t)
            rlcore::nn::policy_gradient(
                pass.logits(t),
                usize::from(b.actions[t]),
                self.advantages[t],
                tau,
                inv_b,
                &mut self.probs,
                d,
            );
            // ∂/∂z of −ent_coef (1/B) H(π(·|s_t))
            add_entropy_grad(&self.probs, tau, self.ent_coef * inv_b, d);
            // ∂/∂V of vf_coef (1/B) (V(s_t) − G_t)²
            self.d_values[t] = self.vf_coef * 2.0 * (pass.values()[t] - self.returns[t]) * inv_b;
        }
        pass.step_with(&self.d_logits, &self.d_values);
    }
}

/// The n-step returns `G_t` of a rollout's segments (the module doc's box),
/// from `V(s'_t)` (`next_values`).
pub fn n_step_returns(b: &Batch, next_values: &[f32], gamma: f32, returns: &mut Vec<f32>) {
    let n = b.n_steps;
    returns.resize(b.len(), 0.0);
    for start in (0..b.len()).step_by(n) {
        let mut g = 0.0f32;
        for t in (start..start + n).rev() {
            let bootstrap = if b.terminated[t] {
                0.0
            } else if t + 1 == start + n || b.ended[t] {
                next_values[t]
            } else {
                g
            };
            g = b.rewards[t] + gamma * bootstrap;
            returns[t] = g;
        }
    }
}

impl Agent for A2c {
    fn core(&self) -> &dyn Core {
        &self.core
    }

    fn core_mut(&mut self) -> &mut dyn Core {
        &mut self.core
    }

    fn observe(&mut self, t: &Step<'_>) {
        if self.rollouts.push(t) {
            self.learn_from_rollout();
        }
    }

    /// The networks, optimisers and random number generators; the rollout
    /// being collected is not kept (see [`A2c::load`]).
    fn save(&self, s: &mut State, _replay: bool) {
        self.core.save(s);
    }

    /// Restore what [`A2c::save`] stored and start the rollouts afresh: the
    /// environments' steps after a checkpoint do not continue the ones held
    /// before it.
    fn load(&mut self, s: &State) -> Result<(), StateError> {
        self.rollouts.clear();
        self.core.load(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ρ̄ = c̄ = 1.
    const ONE: Truncation = Truncation { rho_bar: 1.0, c_bar: 1.0 };
    use protocol::AlgoId;

    /// Two environments' segments of three steps, γ = 0.5: the first ends an
    /// episode by termination at t = 1, the second by truncation at t = 0.
    fn batch() -> Batch {
        Batch {
            obs: vec![0.0; 6],
            next_obs: vec![0.0; 6],
            actions: vec![0; 6],
            rewards: vec![-1.0, -1.0, -1.0, -1.0, -1.0, -1.0],
            terminated: vec![false, true, false, false, false, false],
            ended: vec![false, true, false, true, false, false],
            behaviour_probs: vec![f32::NAN; 6],
            n_steps: 3,
        }
    }

    #[test]
    fn n_step_returns_against_a_hand_computation() {
        let next_values = [9.0, 9.0, -4.0, -2.0, 9.0, -8.0];
        let mut g = Vec::new();
        n_step_returns(&batch(), &next_values, 0.5, &mut g);
        // env 0: t=2 bootstraps V(s'_2) = −4: −1 − 2 = −3; t=1 terminal: −1; t=0: −1 − 0.5 = −1.5.
        // env 1: t=2: −1 − 4 = −5; t=1: −1 − 2.5 = −3.5; t=0 truncated: −1 + 0.5·(−2) = −2.
        assert_eq!(g, [-1.5, -1.0, -3.0, -2.0, -3.5, -5.0]);
    }

    /// With π = μ (ratios 1) V-trace's targets are the n-step returns
    /// (given, as in a real rollout, `V(s'_t) = V(s_{t+1})` inside an episode).
    #[test]
    fn vtrace_with_equal_policies_gives_the_n_step_returns() {
        let values = [0.5, -0.25, 2.0, 1.0, -3.0, 0.75];
        let next_values = [-0.25, 9.0, -4.0, -2.0, 0.75, -8.0];
        let (mut g, mut v, mut a) = (Vec::new(), Vec::new(), Vec::new());
        n_step_returns(&batch(), &next_values, 0.5, &mut g);
        Vtrace::new(ONE, 1.0).targets(&batch(), &values, &next_values, &[1.0; 6], 0.5, &mut v, &mut a);
        for t in 0..6 {
            assert!((g[t] - v[t]).abs() < 1e-6, "t {t}: {} vs {}", g[t], v[t]);
            assert!((a[t] - (g[t] - values[t])).abs() < 1e-6);
        }
    }

    /// An update happens once every environment has `n_steps` steps, and
    /// moves the critic towards the n-step returns.
    #[test]
    fn one_update_per_rollout_of_every_environment() {
        let mut cfg = Config::defaults(AlgoId::A2c);
        (cfg.hidden, cfg.n_envs, cfg.n_steps, cfg.lr) = (vec![16], 2, 4, 1e-2);
        let mut agent = A2c::new(&cfg, 6, 3).unwrap();
        let obs = [0.2f32, -0.1, 0.4, 0.3, 0.0, 0.5];
        let v0 = agent.core.value(&obs);
        for round in 0..40u64 {
            for env in 0..2 {
                agent.observe(&Step { terminated: true, stream: env, ..Step::new(&obs, 1, -1.0, &obs) });
            }
            assert_eq!(agent.stats().updates, (round + 1) / 4);
        }
        assert!((agent.core.value(&obs) + 1.0).abs() < (v0 + 1.0).abs(), "V(s) moved towards G = −1");
    }
}
