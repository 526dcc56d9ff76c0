//! Proximal policy optimisation with the clipped surrogate objective
//! (Schulman et al. 2017, Algorithm 1, as Stable-Baselines3 and CleanRL run
//! it). Every environment feeding the learner plays `n_steps` steps; then:
//!
//! ```text
//! π_old ← π_θ;  V(s_t), V(s'_t) read once, without dropout
//! δ_t = r_t + γ V(s'_t) − V(s_t)                     (V(s'_t) = 0 if s'_t is terminal)
//! Â_t = δ_t + γλ Â_{t+1}                             (GAE(λ); nothing carried past an episode's end or the rollout's)
//! R_t = Â_t + V(s_t)                                 (the critic's target)
//! for epoch = 1 … epochs:  for each minibatch M of a fresh permutation of the B = n_steps × n_envs steps:
//!     Â_t standardised over M (--normalize-advantage)
//!     r_t(θ) = π_θ(a_t|s_t) / π_old(a_t|s_t)
//!     L^CLIP = −(1/|M|) Σ_t min(r_t Â_t, clip(r_t, 1−ε, 1+ε) Â_t)
//!     L      = L^CLIP + vf_coef (1/|M|) Σ_t (V(s_t; φ) − R_t)² − ent_coef (1/|M|) Σ_t H(π_θ(·|s_t))
//!     one gradient step on L (each network its own Adam; gradient norm clipped to max_grad_norm)
//! ```
//!
//! With actors, the rollout was played by older weights `μ` than `π_old`
//! (as in APPO): `R_t` and `Â_t` are then V-trace's (with λ, see
//! [`super::rollout`]), from each step's `μ(a_t|s_t)`, and the surrogate's
//! ratio stays `π_θ/π_old`. With `μ = π_old` V-trace is GAE(λ).

use super::policy_gradient::PolicyCore;
use super::rollout::{Batch, Rollouts, Vtrace, add_entropy_grad, importance_ratio, standardise};
use super::vtrace::Truncation;
use super::{Agent, Core, Step};
use crate::config::Config;
use rand::seq::SliceRandom;
use rlcore::nn::NnError;
use rlcore::state::{State, StateError};

/// The PPO agent.
pub struct Ppo {
    core: PolicyCore,
    rollouts: Rollouts,
    gae_lambda: f32,
    clip: f32,
    epochs: usize,
    minibatch: usize,
    ent_coef: f32,
    vf_coef: f32,
    normalize_advantage: bool,
    obs_dim: usize,
    /// Of the rollout: `V(s_t)`, `V(s'_t)`, `log π_old(a_t|s_t)`, `Â_t`, `R_t`.
    values: Vec<f32>,
    next_values: Vec<f32>,
    log_probs_old: Vec<f32>,
    advantages: Vec<f32>,
    returns: Vec<f32>,
    ratios: Vec<f32>,
    /// V-trace for rollouts an actor played; `None` with `--vtrace false`.
    vtrace: Option<Vtrace>,
    order: Vec<usize>,
    /// Of a minibatch.
    mb_obs: Vec<f32>,
    mb_actions: Vec<u8>,
    mb_advantages: Vec<f32>,
    d_logits: Vec<f32>,
    d_values: Vec<f32>,
    probs: Vec<f32>,
}

impl Ppo {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        Ok(Ppo {
            core: PolicyCore::with_critic(cfg, obs_dim, n_actions)?,
            rollouts: Rollouts::new(cfg.n_steps, cfg.n_envs, obs_dim),
            gae_lambda: cfg.gae_lambda,
            clip: cfg.clip,
            epochs: cfg.epochs,
            minibatch: cfg.minibatch,
            ent_coef: cfg.ent_coef,
            vf_coef: cfg.value_coef,
            normalize_advantage: cfg.normalize_advantage,
            obs_dim,
            values: Vec::new(),
            next_values: Vec::new(),
            log_probs_old: Vec::new(),
            advantages: Vec::new(),
            returns: Vec::new(),
            ratios: Vec::new(),
            vtrace: cfg.vtrace.then(|| {
                Vtrace::new(Truncation { rho_bar: cfg.vtrace_rho_bar, c_bar: cfg.vtrace_c_bar }, cfg.gae_lambda)
            }),
            order: Vec::new(),
            mb_obs: Vec::new(),
            mb_actions: Vec::new(),
            mb_advantages: Vec::new(),
            d_logits: Vec::new(),
            d_values: Vec::new(),
            probs: vec![0.0; n_actions],
        })
    }

    /// The update on a ready rollout (the module doc's box).
    fn learn_from_rollout(&mut self) {
        let b: &Batch = self.rollouts.take();
        let (batch, gamma, lambda) = (b.len(), self.core.gamma, self.gae_lambda);
        self.core.values_into(&b.obs, batch, &mut self.values);
        self.core.values_into(&b.next_obs, batch, &mut self.next_values);
        self.core.log_probs_into(&b.obs, batch, &b.actions, &mut self.log_probs_old);
        if let (Some(vtrace), true) = (self.vtrace.as_mut(), b.off_policy()) {
            self.ratios.clear();
            self.ratios
                .extend(self.log_probs_old.iter().zip(&b.behaviour_probs).map(|(&lp, &mu)| importance_ratio(lp, mu)));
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
            gae(b, &self.values, &self.next_values, gamma, lambda, &mut self.advantages);
            self.returns.clear();
            self.returns.extend(self.advantages.iter().zip(&self.values).map(|(&a, &v)| a + v));
        }

        let (n, tau, d) = (self.core.n_actions(), self.core.tau(), self.obs_dim);
        let m_max = self.minibatch.min(batch);
        self.order.clear();
        self.order.extend(0..batch);
        for _epoch in 0..self.epochs {
            self.order.shuffle(&mut self.core.rngs.act);
            for mb in self.order.chunks(m_max) {
                let m = mb.len();
                self.mb_obs.clear();
                self.mb_actions.clear();
                self.mb_advantages.clear();
                for &i in mb {
                    self.mb_obs.extend_from_slice(&b.obs[i * d..(i + 1) * d]);
                    self.mb_actions.push(b.actions[i]);
                    self.mb_advantages.push(self.advantages[i]);
                }
                if self.normalize_advantage {
                    standardise(&mut self.mb_advantages);
                }
                let inv_m = 1.0 / m as f32;
                let pass = self.core.forward(&self.mb_obs, m);
                self.d_logits.resize(m * n, 0.0);
                self.d_values.resize(m, 0.0);
                for (k, &i) in mb.iter().enumerate() {
                    let dz = &mut self.d_logits[k * n..(k + 1) * n];
                    let a = usize::from(self.mb_actions[k]);
                    // ∂/∂z of −(1/|M|) min(r Â, clip(r) Â)
                    clipped_surrogate(
                        pass.logits(k),
                        a,
                        self.log_probs_old[i],
                        self.mb_advantages[k],
                        self.clip,
                        tau,
                        inv_m,
                        &mut self.probs,
                        dz,
                    );
                    // ∂/∂z of −ent_coef (1/|M|) H(π_θ(·|s_t))
                    add_entropy_grad(&self.probs, tau, self.ent_coef * inv_m, dz);
                    // ∂/∂V of vf_coef (1/|M|) (V(s_t) − R_t)²
                    self.d_values[k] = self.vf_coef * 2.0 * (pass.values()[k] - self.returns[i]) * inv_m;
                }
                pass.step_with(&self.d_logits, &self.d_values);
            }
        }
    }
}

/// GAE(λ)'s advantages `Â_t` of a rollout's segments (the module doc's
/// box), from `V(s_t)` (`values`) and `V(s'_t)` (`next_values`).
pub fn gae(b: &Batch, values: &[f32], next_values: &[f32], gamma: f32, lambda: f32, advantages: &mut Vec<f32>) {
    let n = b.n_steps;
    advantages.resize(b.len(), 0.0);
    for start in (0..b.len()).step_by(n) {
        let mut last_gae_lam = 0.0f32;
        for t in (start..start + n).rev() {
            if t + 1 == start + n || b.ended[t] {
                last_gae_lam = 0.0;
            }
            let v_next = if b.terminated[t] { 0.0 } else { next_values[t] };
            let delta = b.rewards[t] + gamma * v_next - values[t];
            last_gae_lam = delta + gamma * lambda * last_gae_lam;
            advantages[t] = last_gae_lam;
        }
    }
}

/// PPO's clipped surrogate loss of one step, `−min(r Â, clip(r, 1−ε, 1+ε)
/// Â)` with `r = π(a|s)/π_old(a|s)`, `π = softmax(logits/τ)`; writes
/// `∂loss/∂logits` (scaled by `scale`, e.g. `1/|M|`) into `grad` and returns
/// the unscaled loss. The gradient is `−Â r ∇ log π(a|s)` where the
/// unclipped term is the smaller, 0 where the clipped one is (the ratio has
/// left `[1−ε, 1+ε]` in the direction the advantage favours). `probs` is
/// scratch (it holds `π` afterwards).
#[allow(clippy::too_many_arguments)]
pub fn clipped_surrogate(
    logits: &[f32],
    action: usize,
    log_prob_old: f32,
    advantage: f32,
    clip: f32,
    tau: f32,
    scale: f32,
    probs: &mut [f32],
    grad: &mut [f32],
) -> f32 {
    rlcore::nn::softmax(logits, tau, probs);
    let log_prob = probs[action].max(f32::MIN_POSITIVE).ln();
    let ratio = (log_prob - log_prob_old).exp();
    let unclipped = ratio * advantage;
    let clipped = ratio.clamp(1.0 - clip, 1.0 + clip) * advantage;
    // ∂loss/∂log π(a|s)
    let d_log_prob = if unclipped <= clipped { -unclipped } else { 0.0 };
    for (j, (g, &p)) in grad.iter_mut().zip(probs.iter()).enumerate() {
        let indicator = if j == action { 1.0 } else { 0.0 };
        *g = d_log_prob * (indicator - p) / tau * scale;
    }
    -unclipped.min(clipped)
}

impl Agent for Ppo {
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

    /// The networks, optimisers and random number generators (the
    /// minibatch permutations draw from the agent's `act` stream); the
    /// rollout being collected is not kept (see [`Ppo::load`]).
    fn save(&self, s: &mut State, _replay: bool) {
        self.core.save(s);
    }

    /// Restore what [`Ppo::save`] stored and start the rollouts afresh.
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

    /// One segment of four steps, γ = 0.5, λ = 0.5; the episode ends by
    /// termination at t = 1 and the rollout cuts the next one at t = 3.
    #[test]
    fn gae_against_a_hand_computation() {
        let b = Batch {
            obs: vec![0.0; 4],
            next_obs: vec![0.0; 4],
            actions: vec![0; 4],
            rewards: vec![1.0, 2.0, -1.0, 0.0],
            terminated: vec![false, true, false, false],
            ended: vec![false, true, false, false],
            behaviour_probs: vec![f32::NAN; 4],
            n_steps: 4,
        };
        let values = [1.0, 0.5, 2.0, 4.0];
        let next_values = [0.5, 7.0, 4.0, 8.0];
        let mut a = Vec::new();
        gae(&b, &values, &next_values, 0.5, 0.5, &mut a);
        // t=3: δ = 0 + 4 − 4 = 0; Â = 0.
        // t=2: δ = −1 + 2 − 2 = −1; Â = −1 + 0.25·0 = −1.
        // t=1 (terminal): δ = 2 − 0.5 = 1.5; Â = 1.5.
        // t=0: δ = 1 + 0.25 − 1 = 0.25; Â = 0.25 + 0.25·1.5 = 0.625.
        assert_eq!(a, [0.625, 1.5, -1.0, 0.0]);
        // λ = 1, ratios 1: V-trace's targets are GAE's returns, bit for bit here.
        let (mut v, mut pg) = (Vec::new(), Vec::new());
        gae(&b, &values, &next_values, 0.5, 1.0, &mut a);
        Vtrace::new(ONE, 1.0).targets(&b, &values, &next_values, &[1.0; 4], 0.5, &mut v, &mut pg);
        let returns: Vec<f32> = a.iter().zip(&values).map(|(a, v)| a + v).collect();
        assert_eq!(v, returns);
        // V-trace with λ and ρ = 1 is GAE(λ).
        gae(&b, &values, &next_values, 0.5, 0.5, &mut a);
        Vtrace::new(ONE, 0.5).targets(&b, &values, &next_values, &[1.0; 4], 0.5, &mut v, &mut pg);
        let returns: Vec<f32> = a.iter().zip(&values).map(|(a, v)| a + v).collect();
        assert_eq!(v, returns);
    }

    /// The clipped objective's value by hand in each of its regimes, and its
    /// gradient against a finite difference.
    #[test]
    fn the_clipped_surrogate_against_a_hand_computation() {
        let (logits, tau, clip) = ([0.2f32, -0.4, 0.9], 1.0f32, 0.2f32);
        let mut p = [0.0f32; 3];
        rlcore::nn::softmax(&logits, tau, &mut p);
        let mut g = [0.0f32; 3];
        let mut probs = [0.0f32; 3];
        let loss = |lp_old: f32, adv: f32, z: &[f32; 3]| {
            let (mut probs, mut g) = ([0.0f32; 3], [0.0f32; 3]);
            clipped_surrogate(z, 1, lp_old, adv, clip, tau, 1.0, &mut probs, &mut g)
        };
        // r = 1 (π_old = π): −Â, gradient −Â ∇ log π.
        let lp = p[1].ln();
        let l = clipped_surrogate(&logits, 1, lp, 2.0, clip, tau, 1.0, &mut probs, &mut g);
        assert!((l + 2.0).abs() < 1e-6);
        for j in 0..3 {
            let expected = -2.0 * (if j == 1 { 1.0 } else { 0.0 } - p[j]);
            assert!((g[j] - expected).abs() < 1e-6);
        }
        // r = 1.5 > 1 + ε with Â = 2 > 0: the clipped term, −1.2·2, and no gradient.
        let lp_old = (p[1] / 1.5).ln();
        let l = clipped_surrogate(&logits, 1, lp_old, 2.0, clip, tau, 1.0, &mut probs, &mut g);
        assert!((l + 2.4).abs() < 1e-5, "{l}");
        assert_eq!(g, [0.0; 3]);
        // r = 1.5 with Â = −2 < 0: the unclipped term, 1.5·2 = 3, with gradient.
        let l = clipped_surrogate(&logits, 1, lp_old, -2.0, clip, tau, 1.0, &mut probs, &mut g);
        assert!((l - 3.0).abs() < 1e-5, "{l}");
        // r = 0.5 < 1 − ε with Â = −2: the clipped term, 0.8·2 = 1.6, no gradient.
        let lp_low = (p[1] / 0.5).ln();
        assert!((loss(lp_low, -2.0, &logits) - 1.6).abs() < 1e-5);
        // Every unclipped regime's gradient is the loss's derivative.
        for (lp_old, adv) in [(lp, 2.0), (lp_old, -2.0), (lp_low, 2.0), (lp, -0.7)] {
            clipped_surrogate(&logits, 1, lp_old, adv, clip, tau, 1.0, &mut probs, &mut g);
            for j in 0..3 {
                let (mut up, mut down) = (logits, logits);
                up[j] += 1e-3;
                down[j] -= 1e-3;
                let fd = (loss(lp_old, adv, &up) - loss(lp_old, adv, &down)) / 2e-3;
                assert!((fd - g[j]).abs() < 2e-3, "Â {adv}, j {j}: {fd} vs {}", g[j]);
            }
        }
    }

    /// What [`Ppo::save`] stores is what the agent continues from: a fresh
    /// agent loaded from it has the same policy, critic and random streams
    /// (it draws the same actions), and no steps of the old rollout.
    #[test]
    fn a_saved_agent_continues_where_it_was() {
        let mut cfg = Config::defaults(AlgoId::Ppo);
        (cfg.hidden, cfg.n_envs, cfg.n_steps, cfg.minibatch, cfg.epochs, cfg.seed) = (vec![16], 1, 4, 2, 2, 7);
        let mut agent = Ppo::new(&cfg, 6, 3).unwrap();
        let obs = [0.2f32, -0.1, 0.4, 0.3, 0.0, 0.5];
        for i in 0..6 {
            let action = agent.act(&obs);
            let next = [0.1 * i as f32; 6];
            agent.observe(&Step::new(&obs, action, -1.0, &next));
        }
        assert_eq!(agent.stats().updates, 2 * 2);
        let mut state = State::default();
        agent.save(&mut state, false);
        let mut other = Ppo::new(&Config { seed: 99, ..cfg }, 6, 3).unwrap();
        other.load(&state).unwrap();
        assert!(!other.rollouts.ready());
        assert_eq!(other.core.value(&obs), agent.core.value(&obs));
        let acts = |a: &mut Ppo| (0..20).map(|_| a.act(&obs)).collect::<Vec<_>>();
        assert_eq!(acts(&mut other), acts(&mut agent));
        assert_eq!(other.stats(), agent.stats());
    }

    /// A rollout of `n_steps × n_envs` steps gives `epochs × ⌈B / minibatch⌉`
    /// gradient steps, and raises the probability of a rewarded action.
    #[test]
    fn epochs_of_minibatches_follow_the_advantage() {
        let mut cfg = Config::defaults(AlgoId::Ppo);
        (cfg.hidden, cfg.n_envs, cfg.n_steps, cfg.minibatch, cfg.epochs) = (vec![16], 2, 5, 4, 3);
        let mut agent = Ppo::new(&cfg, 6, 3).unwrap();
        let obs = [0.2f32, -0.1, 0.4, 0.3, 0.0, 0.5];
        let prob = |agent: &mut Ppo| {
            let mut lp = Vec::new();
            agent.core.log_probs_into(&obs, 1, &[2], &mut lp);
            lp[0].exp()
        };
        let p0 = prob(&mut agent);
        for i in 0..10 {
            let action = i % 3;
            agent.observe(&Step {
                terminated: true,
                stream: i % 2,
                ..Step::new(&obs, action, if action == 2 { 1.0 } else { 0.0 }, &obs)
            });
        }
        assert_eq!(agent.stats().updates, 3 * 3, "3 epochs of minibatches 4, 4, 2");
        assert!(prob(&mut agent) > p0, "π(rewarded action) grew");
    }
}
