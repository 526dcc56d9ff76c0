//! Monte-Carlo advantage actor-critic: REINFORCE with a learned baseline
//! (Sutton & Barto 2018, §13.4), as this file computes it at the end of each
//! episode `s_0, a_0, r_0, …, s_{T−1}, a_{T−1}, r_{T−1}, s_T`:
//!
//! ```text
//! G_T = 0 if s_T is terminal, V(s_T; φ) if the episode was truncated
//! for t = T−1 … 0:  G_t = r_t + γ G_{t+1}
//! A_t = G_t − V(s_t; φ)
//! θ ← θ − α ∇θ [−(1/T) Σ_t A_t log π(a_t | s_t; θ)]
//! φ ← φ − α ∇φ (1/T) Σ_t (V(s_t; φ) − G_t)²
//! ```
//!
//! As in the report, one step on the mean over the episode (Sutton & Barto's
//! box steps once per `t`, with a `γ^t` factor). `V(s_T)` is read without
//! dropout, `V(s_t)` from the update's own training-mode forward pass. With
//! `--shared-net` both losses step one network (see [`super::policy_gradient`]).
//!
//! # With actors: V-trace
//! An episode an actor played is partly the work of older weights `μ`. With
//! V-trace (Espeholt et al. 2018; [`super::vtrace`]) the targets `G_t` become
//! V-trace's `v_t` and the advantages `ρ_t (r_t + γ v_{t+1} − V(s_t))`, with
//! `ρ_t = min(ρ̄, π(a_t|s_t)/μ(a_t|s_t))` and `c_t = min(c̄, …)` in the
//! traces. Where `ρ_t = c_t = 1` (one process: no `μ`; or `--vtrace false`)
//! these are exactly the box's `G_t` and `G_t − V(s_t)`, bit for bit.
//!
//! # With actors: a trust region
//! The episodes in flight (actors × envs) are played by about the same
//! weights and end close together, and each is one full step at α. With
//! `pg_clip = ε` (0.2 by default) an actor's step whose action the policy
//! has since made more than `1 + ε` times as likely (`A_t > 0`), or less
//! than `1 − ε` times (`A_t < 0`), adds no gradient (PPO's clip;
//! [`super::policy_gradient::Pass::trust_region`]). One process has no
//! behaviour probability and is never clipped.
//!
//! With `normalize_returns` (off by default; the report's code has it) the
//! returns are standardised over the episode, as REINFORCE's are, before the
//! advantages are formed, and the critic fits the standardised returns.

use super::policy_gradient::{EpisodeBuffer, PolicyCore};
use super::{Agent, Core, Feed, Step, vtrace};
use crate::config::Config;
use rlcore::nn::NnError;

/// The MC-A2C agent.
pub struct McA2c {
    core: PolicyCore,
    episode: EpisodeBuffer,
    /// `G_t` of the episode being learnt from.
    returns: Vec<f32>,
    /// `A_t` of the episode being learnt from.
    advantages: Vec<f32>,
    /// V-trace's `ρ_t` and `c_t` of the episode being learnt from.
    rho: Vec<f32>,
    c: Vec<f32>,
    normalize_returns: bool,
}

impl McA2c {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        Ok(McA2c {
            core: PolicyCore::with_critic(cfg, obs_dim, n_actions)?,
            episode: EpisodeBuffer::default(),
            returns: Vec::new(),
            advantages: Vec::new(),
            rho: Vec::new(),
            c: Vec::new(),
            normalize_returns: cfg.normalize_returns,
        })
    }

    /// The update at the end of an episode whose last step `last` led to
    /// `s_T` (the module doc's box).
    ///
    /// `G_t` (V-trace's `v_t`) and `A_t` come from [`vtrace::targets`],
    /// which with `ρ_t = c_t = 1` is the recursion `G_t = r_t + γ G_{t+1}`.
    fn learn_from_episode(&mut self, last: &Step<'_>) {
        let g_tail = if last.terminated { 0.0 } else { self.core.value(last.next_obs) };
        let ep = &self.episode;
        let mut pass = self.core.forward(&ep.obs, ep.len());
        pass.importance_weights(&ep.actions, &ep.behaviour, &mut self.rho, &mut self.c);
        let gamma = pass.gamma();
        vtrace::targets(
            &ep.rewards,
            pass.values(),
            g_tail,
            gamma,
            &self.rho,
            &self.c,
            &mut self.returns,
            &mut self.advantages,
        );
        if self.normalize_returns {
            // The report's code: standardised returns, `A_t = G_t − V(s_t)`
            // (times `ρ_t`, 1 on-policy).
            super::reinforce::standardise(&mut self.returns);
            for (((a, &g), &v), &rho) in self.advantages.iter_mut().zip(&self.returns).zip(pass.values()).zip(&self.rho)
            {
                *a = rho * (g - v);
            }
        }
        pass.trust_region(&ep.actions, &ep.behaviour, &mut self.advantages);
        pass.step(&ep.actions, &self.advantages, &self.returns);
        self.episode.clear();
    }
}

impl Agent for McA2c {
    fn core(&self) -> &dyn Core {
        &self.core
    }

    fn core_mut(&mut self) -> &mut dyn Core {
        &mut self.core
    }

    fn observe(&mut self, t: &Step<'_>) {
        self.episode.push(t);
        if t.done() {
            self.learn_from_episode(t);
        }
    }

    fn end_episode(&mut self, episode: usize) {
        self.episode.clear();
        self.core.end_episode(episode);
    }

    fn feed(&self) -> Feed {
        Feed::Episodes
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::AlgoId;

    #[test]
    fn returns_discount_back_from_the_tail() {
        let (mut g, mut a) = (Vec::new(), Vec::new());
        let (values, ones) = ([0.0; 3], [1.0; 3]);
        vtrace::targets(&[-1.0, -1.0, -1.0], &values, 0.0, 0.5, &ones, &ones, &mut g, &mut a);
        assert_eq!(g, vec![-1.75, -1.5, -1.0]);
        vtrace::targets(&[-1.0, -1.0, -1.0], &values, -8.0, 0.5, &ones, &ones, &mut g, &mut a);
        assert_eq!(g, vec![-2.75, -3.5, -5.0]);
    }

    /// A truncated episode's returns bootstrap from `V(s_T)`; a terminated
    /// one's do not. Seen through the critic's first step: with the same
    /// episode, only the truncated one's targets carry `γ^{T−t} V(s_T)`.
    #[test]
    fn only_a_truncated_episode_bootstraps_its_tail() {
        let mut cfg = Config::defaults(AlgoId::McA2c);
        cfg.hidden = vec![8];
        let (obs, s_t) = ([0.1f32; 6], [0.7f32, -0.2, 0.4, 0.9, 1.5, -2.0]);
        let mut returns = Vec::new();
        for truncated in [false, true] {
            let mut agent = McA2c::new(&cfg, 6, 3).unwrap();
            let v_tail = agent.core.value(&s_t);
            assert!(v_tail.abs() > 1e-6, "the check needs V(s_T) ≠ 0");
            agent.observe(&Step { terminated: !truncated, truncated, ..Step::new(&obs, 0, -1.0, &s_t) });
            assert_eq!(agent.core.stats().updates, 1);
            assert!(agent.episode.is_empty());
            returns.push((agent.returns[0], v_tail));
        }
        assert_eq!(returns[0].0, -1.0);
        assert_eq!(returns[1].0, -1.0 + cfg.gamma * returns[1].1);
    }

    /// `normalize_returns` (the report's code): the critic's targets are the
    /// episode's standardised returns; without it, the returns themselves.
    #[test]
    fn returns_are_standardised_only_when_asked() {
        for normalize in [false, true] {
            let mut cfg = Config::defaults(AlgoId::McA2c);
            cfg.hidden = vec![8];
            cfg.normalize_returns = normalize;
            let mut agent = McA2c::new(&cfg, 6, 3).unwrap();
            let obs = [0.1f32; 6];
            for t in 0..3 {
                agent.observe(&Step { terminated: t == 2, ..Step::new(&obs, 0, -1.0, &obs) });
            }
            let mean = agent.returns.iter().sum::<f32>() / 3.0;
            if normalize {
                assert!(mean.abs() < 1e-6, "mean {mean}");
            } else {
                assert_eq!(agent.returns[2], -1.0);
            }
        }
    }
}
