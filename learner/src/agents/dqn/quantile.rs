//! QR-DQN (Dabney, Rowland, Bellemare & Munos, 2018, "Distributional
//! Reinforcement Learning with Quantile Regression"; `--quantiles N`): the
//! network learns N quantiles `θ_1..θ_N` of the return of each action, at
//! the quantile midpoints `τ̂_i = (2i + 1) / 2N` (0-based `i`), and the agent
//! acts on their mean `Q(s, a) = (1/N) Σ_i θ_i(s, a)`. On a mini-batch from
//! the replay memory:
//!
//! ```text
//! a*_j = argmax_a (1/N) Σ_k θ̂_k(s'_j, a)           (--double: the online θ's mean)
//! T_jk = R_j + γ^k_j (1 − terminated_j) θ̂_k(s'_j, a*_j)     k = 1..N   (θ̂: target network)
//! u_jik = T_jk − θ_i(s_j, a_j)
//! ρ^κ_τ(u) = |τ − 1{u < 0}| · L_κ(u) / κ,   L_κ(u) = ½u² if |u| ≤ κ, else κ(|u| − ½κ)    (κ = 1)
//! θ ← θ − α ∇θ mean_j w_j Σ_i (1/N) Σ_k ρ^κ_τ̂_i(u_jik)
//! ```
//!
//! (`w_j` = 1 unless `--prioritized`.) Everything else is DQN's: the n-step
//! returns, the target network's period and τ, the replay memory, the
//! weight average. With `--prioritized` a transition's priority comes from
//! `Q(s_j, a_j) − mean_k T_jk`, the mean quantiles' TD error, as does VDBE's
//! value difference.
//!
//! The mean over the quantiles is linear in the last hidden layer, so the
//! network actors receive and `--save` writes is a plain Q-network of n
//! outputs (`agents::value`'s fold): nothing downstream knows about quantiles.

use super::{Dqn, n_step_target};
use crate::agents::value::mean_quantiles;
use rlcore::nn::argmax;

/// The quantile midpoint `τ̂_i = (2i + 1) / 2N` of quantile `i` (0-based) of `N`.
pub fn midpoint(i: usize, big_n: usize) -> f32 {
    (2 * i + 1) as f32 / (2 * big_n) as f32
}

/// The quantile Huber loss of one sample, `Σ_i (1/M) Σ_k ρ^κ_τ̂_i(T_k − θ_i)`
/// over the N quantiles `theta` and the M target quantiles `targets`;
/// writes `scale · ∂loss/∂θ_i` into `grad` (`scale`: a batch mean's `1/B`,
/// times an importance weight) and returns the unscaled loss.
pub fn quantile_huber(theta: &[f32], targets: &[f32], kappa: f32, scale: f32, grad: &mut [f32]) -> f32 {
    let (big_n, inv_m) = (theta.len(), 1.0 / targets.len() as f32);
    let mut loss = 0.0;
    for (i, (&th, g)) in theta.iter().zip(grad.iter_mut()).enumerate() {
        let tau = midpoint(i, big_n);
        let (mut l_i, mut dl_i) = (0.0, 0.0);
        for &t in targets {
            // Without branches (N × M pairs per sample, signs at random):
            // |τ − 1{u < 0}| = τ + 1{u < 0}(1 − 2τ); with c = min(|u|, κ),
            // L_κ(u) = c (|u| − ½c) and L_κ'(u) = clamp(u, −κ, κ).
            let u = t - th;
            let weight = tau + f32::from(u < 0.0) * (1.0 - 2.0 * tau);
            let c = u.abs().min(kappa);
            l_i += weight * c * (u.abs() - 0.5 * c);
            dl_i += weight * u.clamp(-kappa, kappa);
        }
        loss += l_i;
        *g = -scale * dl_i * inv_m / kappa; // ∂u/∂θ_i = −1
    }
    loss * inv_m / kappa
}

impl Dqn {
    /// QR-DQN's targets `T_jk` (into `target_quantiles`, their means into
    /// `td_targets`) and its quantile-regression step, on the sampled
    /// mini-batch.
    pub(super) fn fit_quantiles(&mut self) {
        let (b, n, big_n) = (self.batch_size, self.n_actions, self.quantiles);
        let core = &mut self.core;
        let target_params = if self.target_period > 1 { &self.target_params } else { &core.q.model.params };
        let theta_next = core.q.outputs_with(target_params, &self.batch.next_obs, b, &mut self.target_ws);
        // a*_j from the mean quantiles: the target network's, or the online one's (--double).
        let q_choose = if self.double {
            let online = &core.q.model.params;
            core.q.values_with(online, &self.batch.next_obs, b, &mut self.online_next_ws, &mut self.q_online);
            &self.q_online
        } else {
            self.q_next.resize(b * n, 0.0);
            mean_quantiles(theta_next, big_n, &mut self.q_next);
            &self.q_next
        };
        for j in 0..b {
            let a_star = argmax(&q_choose[j * n..(j + 1) * n]);
            let next = &theta_next[(j * n + a_star) * big_n..(j * n + a_star + 1) * big_n];
            let terminated = self.batch.terminated[j] != 0.0;
            let t_j = &mut self.target_quantiles[j * big_n..(j + 1) * big_n];
            for (t, &theta) in t_j.iter_mut().zip(next) {
                *t = n_step_target(self.batch.rewards[j], core.gamma, self.batch.steps[j], terminated, theta);
            }
            self.td_targets[j] = t_j.iter().sum::<f32>() / big_n as f32;
        }
        let (targets, inv_b) = (&self.target_quantiles, 1.0 / b as f32);
        let weights = self.priorities.is_some().then_some(&self.batch.weights[..]);
        core.q.fit_quantiles(&self.batch.obs, &self.batch.actions, &mut core.rngs.act, |j, theta, grad| {
            let scale = weights.map_or(inv_b, |w| w[j] * inv_b);
            quantile_huber(theta, &targets[j * big_n..(j + 1) * big_n], 1.0, scale, grad);
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agents::{Agent, Step};
    use crate::config::Config;
    use protocol::AlgoId;

    #[test]
    fn the_quantile_huber_loss_and_its_gradient_by_hand() {
        // θ = 0, 1 at τ̂ = 1/4, 3/4; targets 0.5, 3; κ = 1.
        // θ_0 = 0: u = 0.5 (weight 1/4, L = 0.125, L' = 0.5), u = 3 (weight 1/4, L = 2.5, L' = 1).
        // θ_1 = 1: u = −0.5 (weight 1 − 3/4, L = 0.125, L' = −0.5), u = 2 (weight 3/4, L = 1.5, L' = 1).
        // loss = (1/2)(0.03125 + 0.625 + 0.03125 + 1.125) = 0.90625;
        // ∂/∂θ_0 = −(1/2)(0.125 + 0.25) = −0.1875, ∂/∂θ_1 = −(1/2)(−0.125 + 0.75) = −0.3125.
        let mut grad = [0.0; 2];
        let loss = quantile_huber(&[0.0, 1.0], &[0.5, 3.0], 1.0, 1.0, &mut grad);
        assert!((loss - 0.90625).abs() < 1e-6, "{loss}");
        assert!((grad[0] + 0.1875).abs() < 1e-6 && (grad[1] + 0.3125).abs() < 1e-6, "{grad:?}");
        quantile_huber(&[0.0, 1.0], &[0.5, 3.0], 1.0, 0.25, &mut grad);
        assert!((grad[0] + 0.25 * 0.1875).abs() < 1e-6, "scaled: {grad:?}");
        // And against finite differences, over both branches of L_κ and both signs of u.
        let (theta, targets) = ([-0.3f32, 0.4, 2.2], [0.1f32, -1.5, 1.9, 0.35]);
        let mut grad = [0.0; 3];
        quantile_huber(&theta, &targets, 1.0, 1.0, &mut grad);
        let h = 1e-3;
        for i in 0..3 {
            let (mut up, mut down, mut scratch) = (theta, theta, [0.0; 3]);
            up[i] += h;
            down[i] -= h;
            let numeric = (quantile_huber(&up, &targets, 1.0, 1.0, &mut scratch)
                - quantile_huber(&down, &targets, 1.0, 1.0, &mut scratch))
                / (2.0 * h);
            assert!((grad[i] - numeric).abs() < 1e-3, "θ_{i}: {} vs {numeric}", grad[i]);
        }
    }

    #[test]
    fn quantile_regression_moves_each_quantile_to_its_own_level() {
        // Fitted to targets 0, 1, ..., 9 by gradient steps, θ_i at τ̂_i = 1/4, 3/4 settle
        // where a quarter (three quarters) of the targets lie below: within [2, 3] and [6, 7].
        let targets: Vec<f32> = (0..10).map(|k| k as f32).collect();
        let (mut theta, mut grad) = ([5.0f32, 5.0], [0.0; 2]);
        for _ in 0..4000 {
            quantile_huber(&theta, &targets, 1.0, 1.0, &mut grad);
            for (t, g) in theta.iter_mut().zip(&grad) {
                *t -= 0.01 * g;
            }
        }
        assert!((2.0..=3.0).contains(&theta[0]) && (6.0..=7.0).contains(&theta[1]), "{theta:?}");
    }

    /// A QR-DQN with N = 2 whose network is `s ↦ W₂ · relu(w₁ s)` with one
    /// input and one hidden unit and no biases: on `s' = [1]` with `w₁ = 1`,
    /// `θ(s', ·) = W₂` (action a's quantiles at 2a, 2a + 1).
    fn tiny(cfg_of: impl FnOnce(&mut Config)) -> Dqn {
        let mut cfg = Config::tuned(AlgoId::Dqn);
        (cfg.hidden, cfg.bias, cfg.batch_size, cfg.learning_starts, cfg.target_period) = (vec![1], false, 1, 1, 1000);
        (cfg.gamma, cfg.quantiles) = (0.9, 2);
        cfg_of(&mut cfg);
        let mut d = Dqn::new(&cfg, 1, 3).unwrap();
        d.core.q.model.params.copy_from_slice(&[1.0, 0.0, 0.0, 4.0, 6.0, 1.0, 1.0]); // online means 0, 5, 1
        d.core.q.refold();
        d.target_params.copy_from_slice(&[1.0, 1.0, 5.0, -2.0, -2.0, 6.0, 8.0]); // target means 3, −2, 7
        d
    }

    fn targets_of(d: &mut Dqn, ret: f32, terminated: bool, k: u8) -> Vec<f32> {
        d.replay.push_n(&[1.0], 0, ret, &[1.0], terminated, k);
        assert!(d.learn_step());
        d.target_quantiles.clone()
    }

    fn close(a: &[f32], b: &[f32]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5)
    }

    #[test]
    fn the_target_is_the_target_networks_quantiles_at_the_argmax_of_their_mean() {
        // a* = argmax of the target's means (3, −2, 7) = 2: T = −1 + 0.9 · (6, 8).
        let t = targets_of(&mut tiny(|_| {}), -1.0, false, 1);
        assert!(close(&t, &[-1.0 + 0.9 * 6.0, -1.0 + 0.9 * 8.0]), "{t:?}");
        // --double: a* = argmax of the online means (0, 5, 1) = 1, valued by the target: −1 + 0.9 · (−2, −2).
        let t = targets_of(&mut tiny(|c| c.double = true), -1.0, false, 1);
        assert!(close(&t, &[-2.8, -2.8]), "{t:?}");
        // Terminal: no bootstrap. 3-step: γ³.
        assert!(close(&targets_of(&mut tiny(|_| {}), -1.0, true, 1), &[-1.0, -1.0]));
        let t = targets_of(&mut tiny(|c| c.n_step = 3), -2.71, false, 3);
        assert!(close(&t, &[-2.71 + 0.729 * 6.0, -2.71 + 0.729 * 8.0]), "{t:?}");
        let mut d = tiny(|_| {});
        targets_of(&mut d, -1.0, false, 1);
        assert!((d.td_targets[0] - (-1.0 + 0.9 * 7.0)).abs() < 1e-5, "the mean target: {}", d.td_targets[0]);
    }

    #[test]
    fn only_the_taken_actions_quantiles_get_the_loss_gradient() {
        // One update on (s = [1], a = 0, R = −1): the online θ(s, 0) = (0, 0), T = (4.4, 6.2),
        // every u > 1, so ∂L/∂θ_i = −τ̂_i (times 1/B = 1): −1/4, −3/4; the other actions' outputs get 0.
        let mut d = tiny(|_| {});
        targets_of(&mut d, -1.0, false, 1);
        assert_eq!(d.core.q.fitted_q(), &[0.0], "Q(s, a) the mean quantile before the step");
        let d_out = d.core.q.d_out();
        assert!(close(d_out, &[-0.25, -0.75, 0.0, 0.0, 0.0, 0.0]), "{d_out:?}");
    }

    #[test]
    fn actors_and_saved_policies_see_the_mean_quantiles_as_a_plain_q_network() {
        let mut cfg = Config::tuned(AlgoId::Dqn);
        (cfg.hidden, cfg.bias, cfg.quantiles, cfg.batch_size, cfg.learning_starts) = (vec![5, 4], true, 3, 4, 4);
        let mut d = Dqn::new(&cfg, 2, 3).unwrap();
        let obs = [[0.3f32, -1.2], [0.8, 1.5], [0.1, -0.4], [-0.9, 0.2], [0.5, 0.5]];
        for round in 0..6 {
            let (net, params) = d.behaviour_net();
            assert_eq!((net.output_dim(), d.core.q.model.net.output_dim()), (3, 9), "n outputs, n · N quantiles");
            let (net, params) = (net.clone(), params.to_vec());
            let mut ws = rlcore::nn::Workspace::default();
            for s in &obs {
                let plain = net.forward(&params, s, 1, &mut ws, rlcore::nn::Mode::Eval);
                let theta = d.core.q.model.eval(s, 1).to_vec();
                let mut mean = [0.0; 3];
                mean_quantiles(&theta, 3, &mut mean);
                assert!(close(plain, &mean), "round {round}: {plain:?} vs {mean:?}");
            }
            d.observe(&Step::new(&obs[round % 4], round % 3, -1.0, &obs[round % 4 + 1]));
        }
        assert!(d.core.q.model.updates() > 0);
    }
}
