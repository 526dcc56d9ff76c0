//! DQN (Mnih et al., 2015): Q-learning from a replay memory, against a target
//! network held constant for C updates. After every step,
//!
//! ```text
//! store (s, a, r, s', terminated) in the replay memory D
//! (updates_per_step times, 1 by default:)
//! sample a mini-batch of B transitions from D
//! y_j = r_j + γ · (1 − terminated_j) · max_a' Q̂(s'_j, a')      (Q̂: target network)
//! θ ← θ − α ∇θ mean_j (Q(s_j, a_j; θ) − y_j)²
//! every C updates: Q̂ ← Q
//! ```
//!
//! `C = 1` means no target network: the targets come from the online network
//! itself (the report's Figure 3). With `dqn-sarsa` the target is SARSA's:
//! `a'_j ~ π(· | s'_j)` from the current behaviour policy on the online
//! network, valued by the target network, `y_j = r_j + γ Q̂(s'_j, a'_j)`.
//! Transitions that were truncated bootstrap like any non-terminal one.
//!
//! # A stronger DQN (Hessel et al., 2018's parts; each a flag, off by default)
//!
//! ```text
//! --double:      y_j = R_j + γ^k_j (1 − terminated_j) Q̂(s'_j, argmax_a' Q(s'_j, a'))
//! --dueling:     Q(s, a) = V(s) + A(s, a) − mean_a' A(s, a')          (agents::value)
//! --n-step N:    (R_j, s'_j, k_j) = Σ_{i<k} γ^i r_{t+i}, s_{t+k}, k ≤ N   (n_step; k = 1 otherwise)
//! --prioritized: j ~ P(j) ∝ p_j, loss weighted by w_j, then p_j ← (|Q(s_j, a_j) − y_j| + ε)^α   (sum_tree)
//! ```
//!
//! The target network, the SARSA target, `updates_per_step` and
//! `learning_starts` are as above in every combination.
//!
//! # QR-DQN ([`quantile`]; `--quantiles N`, off by default)
//!
//! ```text
//! --quantiles N:  N quantiles θ_i(s, a) per action, Q = mean_i θ_i;
//!                 T_jk = R_j + γ^k_j (1 − terminated_j) θ̂_k(s'_j, argmax_a' Q̂(s'_j, a')), quantile Huber loss
//! ```
//!
//! with `--double` the argmax is the online network's. n-step returns, the
//! target network, prioritized replay and the weight average are as above.
//!
//! # The final policy ([`polyak`]; each a flag, off by default)
//!
//! ```text
//! --target-tau τ:  every C updates: Q̂ ← τ Q + (1 − τ) Q̂        (τ = 1: the hard copy above)
//! --policy-ema β:  after every update: θ̄ ← θ̄ + β (θ − θ̄)     (the policy --save writes)
//! ```
//!
//! With `--policy-ema` the saved and evaluated policy ([`Agent::policy_net`])
//! is θ̄, the average of the online network over about its last 1/β
//! updates; the behaviour policy and what actors receive stay θ.

pub mod polyak;
pub mod quantile;

use super::value::ValueCore;
use super::{Agent, Core, Step};
use crate::config::Config;
use crate::n_step::NStepWindows;
use crate::replay::{Minibatch, ReplayBuffer};
use crate::sum_tree::Priorities;
use polyak::WeightAverage;
use protocol::AlgoId;
use rlcore::nn::{Mlp, NnError, Workspace, argmax};
use rlcore::state::{State, StateError};

/// The DQN agent.
pub struct Dqn {
    core: ValueCore,
    /// θ⁻, the target network's parameters (unused when C = 1).
    target_params: Vec<f32>,
    target_ws: Workspace,
    online_next_ws: Workspace,
    /// `Q̂(s'_j, ·)` and `Q(s'_j, ·)` of the mini-batch (scratch).
    q_next: Vec<f32>,
    q_online: Vec<f32>,
    replay: ReplayBuffer,
    /// The n-step windows (pass-through when n = 1).
    windows: NStepWindows,
    /// Priorities of the replay memory's slots (`--prioritized`).
    priorities: Option<Priorities>,
    /// Transitions stored over the run (β's schedule).
    stored: u64,
    double: bool,
    batch: Minibatch,
    /// `y_j`; with quantiles the mean of `T_j·` (what priorities and VDBE read).
    td_targets: Vec<f32>,
    /// N of QR-DQN (0: off).
    quantiles: usize,
    /// QR-DQN's target quantiles `T_jk` of the mini-batch (`B × N`, scratch).
    target_quantiles: Vec<f32>,
    n_actions: usize,
    batch_size: usize,
    target_period: u64,
    /// τ of the target network's update (1: a hard copy).
    target_tau: f32,
    /// θ̄ of the plain (folded) network, the saved policy (`--policy-ema`).
    average: Option<WeightAverage>,
    learning_starts: usize,
    sarsa_target: bool,
    updates_per_step: f32,
    /// Updates owed to the ratio and not yet taken (fractional).
    owed: f32,
}

impl Dqn {
    /// A fresh agent with an empty replay memory.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        let core = ValueCore::new(cfg, obs_dim, n_actions)?;
        let average = (cfg.policy_ema > 0.0).then(|| WeightAverage::new(core.q.plain().1.len(), cfg.policy_ema));
        Ok(Dqn {
            target_params: core.q.model.params.clone(),
            core,
            target_ws: Workspace::default(),
            online_next_ws: Workspace::default(),
            q_next: Vec::new(),
            q_online: Vec::new(),
            replay: ReplayBuffer::new(cfg.memory_size, obs_dim),
            windows: NStepWindows::new(cfg.n_step, cfg.gamma, obs_dim),
            priorities: cfg.prioritized.then(|| {
                Priorities::new(cfg.memory_size, cfg.per_alpha, cfg.per_beta, cfg.per_beta_steps as u64, cfg.per_eps)
            }),
            stored: 0,
            double: cfg.double && cfg.algo == AlgoId::Dqn,
            batch: Minibatch::new(cfg.batch_size, obs_dim),
            td_targets: vec![0.0; cfg.batch_size],
            quantiles: cfg.quantiles,
            target_quantiles: vec![0.0; cfg.batch_size * cfg.quantiles],
            n_actions,
            batch_size: cfg.batch_size,
            target_period: cfg.target_period as u64,
            target_tau: cfg.target_tau,
            average,
            learning_starts: cfg.learning_starts.max(cfg.batch_size),
            sarsa_target: cfg.algo == AlgoId::DqnSarsa,
            updates_per_step: cfg.updates_per_step,
            owed: 0.0,
        })
    }

    /// One update on a mini-batch from the replay memory.
    fn learn(&mut self) {
        let b = self.batch_size;
        let core = &mut self.core;
        match &self.priorities {
            Some(p) => {
                let beta = p.beta(self.stored);
                self.replay.sample_prioritized(p, beta, &mut self.batch, b, &mut core.rngs.act);
            }
            None => self.replay.sample(&mut self.batch, b, &mut core.rngs.act),
        }
        if self.quantiles > 0 {
            self.fit_quantiles();
        } else {
            self.fit_expected();
        }
        let core = &mut self.core;
        core.adapt_exploration(&self.td_targets);
        if let Some(p) = &mut self.priorities {
            for ((&slot, &q), &y) in self.batch.slots.iter().zip(core.q.fitted_q()).zip(&self.td_targets) {
                p.update(slot, q - y);
            }
        }
        if self.target_period > 1 && core.q.model.updates().is_multiple_of(self.target_period) {
            polyak::soft_update(&mut self.target_params, &core.q.model.params, self.target_tau);
        }
        if let Some(avg) = &mut self.average {
            avg.update(core.q.plain().1);
        }
    }

    /// DQN's targets `y_j` and its regression step on the sampled mini-batch.
    fn fit_expected(&mut self) {
        let (b, n) = (self.batch_size, self.n_actions);
        let core = &mut self.core;
        let target_params = if self.target_period > 1 { &self.target_params } else { &core.q.model.params };
        core.q.values_with(target_params, &self.batch.next_obs, b, &mut self.target_ws, &mut self.q_next);
        let q_next = &self.q_next;
        if self.sarsa_target || self.double {
            let online = &core.q.model.params;
            core.q.values_with(online, &self.batch.next_obs, b, &mut self.online_next_ws, &mut self.q_online);
        }
        for j in 0..b {
            let q_next_j = &q_next[j * n..(j + 1) * n];
            self.td_targets[j] = if self.sarsa_target {
                q_next_j[core.explore.select(&self.q_online[j * n..(j + 1) * n], &mut core.rngs.act)]
            } else if self.double {
                q_next_j[argmax(&self.q_online[j * n..(j + 1) * n])]
            } else {
                q_next_j.iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v))
            };
        }
        for j in 0..b {
            let terminated = self.batch.terminated[j] != 0.0;
            self.td_targets[j] =
                n_step_target(self.batch.rewards[j], core.gamma, self.batch.steps[j], terminated, self.td_targets[j]);
        }
        let weights = self.priorities.is_some().then_some(&self.batch.weights[..]);
        core.q.fit_weighted(&self.batch.obs, &self.batch.actions, &self.td_targets, weights, &mut core.rngs.act);
    }

    /// Store a step in the replay memory without learning from it (offline
    /// learning fills the memory first, then only updates). With n-step
    /// returns the step waits in its stream's window until its return is
    /// known.
    pub fn remember(&mut self, t: &Step<'_>) {
        let (replay, priorities, stored) = (&mut self.replay, &mut self.priorities, &mut self.stored);
        self.windows.push(t, |x| {
            let slot = replay.push_n(x.obs, x.action, x.ret, x.next_obs, x.terminated, x.steps);
            if let Some(p) = priorities {
                p.insert(slot);
            }
            *stored += 1;
        });
    }

    /// One update on a mini-batch from the replay memory, if it holds one;
    /// returns whether it did.
    pub fn learn_step(&mut self) -> bool {
        if self.replay.len() < self.batch_size {
            return false;
        }
        self.learn();
        true
    }
}

impl Agent for Dqn {
    fn core(&self) -> &dyn Core {
        &self.core
    }

    fn core_mut(&mut self) -> &mut dyn Core {
        &mut self.core
    }

    fn observe(&mut self, t: &Step<'_>) {
        self.remember(t);
        if self.replay.len() >= self.learning_starts {
            self.owed += self.updates_per_step;
            while self.owed >= 1.0 {
                self.learn();
                self.owed -= 1.0;
            }
        }
    }

    /// Fresh online weights, copied to the target network; a new average.
    fn reinitialise(&mut self) {
        self.core.reinitialise();
        self.target_params.copy_from_slice(&self.core.q.model.params);
        if let Some(avg) = &mut self.average {
            avg.reset();
        }
    }

    /// θ̄ with `--policy-ema` once an update has been made, else the
    /// behaviour network.
    fn policy_net(&self) -> (&Mlp, &[f32]) {
        let (net, params) = self.core.q.plain();
        (net, self.average.as_ref().and_then(WeightAverage::get).unwrap_or(params))
    }

    /// The core's parts, `agent.target`, `agent.owed`, `agent.stored`, the
    /// n-step windows under `agent.nstep`, θ̄ under `agent.average`
    /// (`--policy-ema`), and with `replay` the replay memory under
    /// `agent.replay` (and its priorities under `agent.per`).
    fn save(&self, s: &mut State, replay: bool) {
        self.core.save(s);
        s.put_f32s("agent.target", &self.target_params);
        if let Some(avg) = &self.average {
            avg.save(s, "agent.average");
        }
        s.put_f64("agent.owed", f64::from(self.owed));
        s.put_u64("agent.stored", self.stored);
        self.windows.save(s, "agent.nstep");
        if replay {
            self.replay.save(s, "agent.replay");
            if let Some(p) = &self.priorities {
                p.save(s, "agent.per");
            }
        }
    }

    /// Restore what [`Agent::save`] stored; the replay memory only if it was
    /// saved (otherwise it is refilled as the run goes on).
    fn load(&mut self, s: &State) -> Result<(), StateError> {
        self.core.load(s)?;
        s.get_f32s_into("agent.target", &mut self.target_params)?;
        self.owed = s.get_f64("agent.owed")? as f32;
        if s.has("agent.stored") {
            self.stored = s.get_u64("agent.stored")?;
        }
        self.windows.load(s, "agent.nstep")?;
        if let Some(avg) = &mut self.average {
            if s.has("agent.average.params") {
                avg.load(s, "agent.average")?;
            } else {
                avg.reset(); // a checkpoint from a run without the average starts one
            }
        }
        if s.has("agent.replay.len") {
            self.replay.load(s, "agent.replay")?;
            if let Some(p) = &mut self.priorities {
                p.load(s, "agent.per")?;
            }
        }
        Ok(())
    }
}

/// The target `R + γ^k · v(s')`, with `v(s') = 0` when `s'` is terminal:
/// [`super::td_target`] for a return spanning `k` steps (`k = 1` is exactly it).
pub fn n_step_target(ret: f32, gamma: f32, k: u8, terminated: bool, next_value: f32) -> f32 {
    super::td_target(ret, gamma.powi(i32::from(k)), terminated, next_value)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A DQN whose network is `s ↦ W₂ · relu(w₁ s)` with one input and one
    /// hidden unit and no biases: on `s' = [1]` with `w₁ = 1`, `Q(s', ·) = W₂`.
    fn tiny(cfg_of: impl FnOnce(&mut Config)) -> Dqn {
        let mut cfg = Config::tuned(AlgoId::Dqn);
        (cfg.hidden, cfg.bias, cfg.batch_size, cfg.learning_starts, cfg.target_period) = (vec![1], false, 1, 1, 1000);
        cfg.gamma = 0.9;
        cfg_of(&mut cfg);
        let mut d = Dqn::new(&cfg, 1, 3).unwrap();
        d.core.q.model.params.copy_from_slice(&[1.0, 0.0, 5.0, 1.0]); // online Q(s', ·) = 0, 5, 1
        d.core.q.refold();
        d.target_params.copy_from_slice(&[1.0, 3.0, -2.0, 7.0]); // target Q̂(s', ·) = 3, −2, 7
        d
    }

    fn target_of(d: &mut Dqn, ret: f32, terminated: bool, k: u8) -> f32 {
        d.replay.push_n(&[1.0], 0, ret, &[1.0], terminated, k);
        if let Some(p) = &mut d.priorities {
            p.insert(0);
        }
        assert!(d.learn_step());
        d.td_targets[0]
    }

    #[test]
    fn dqn_takes_the_target_networks_max_and_double_dqn_the_online_argmax() {
        // DQN: max_a Q̂(s', a) = 7. Double: argmax_a Q(s', a) = 1, Q̂(s', 1) = −2.
        let y = target_of(&mut tiny(|_| {}), -1.0, false, 1);
        assert!((y - (-1.0 + 0.9 * 7.0)).abs() < 1e-6, "{y}");
        let y = target_of(&mut tiny(|c| c.double = true), -1.0, false, 1);
        assert!((y - (-1.0 + 0.9 * -2.0)).abs() < 1e-6, "{y}");
        let y = target_of(&mut tiny(|c| c.double = true), -1.0, true, 1);
        assert_eq!(y, -1.0, "a terminal s' has no value");
    }

    #[test]
    fn an_n_step_transition_bootstraps_with_gamma_to_the_k() {
        // R = −2.71 over k = 3 steps: y = R + 0.9³ · 7; terminal: y = R.
        let y = target_of(&mut tiny(|c| c.n_step = 3), -2.71, false, 3);
        assert!((y - (-2.71 + 0.729 * 7.0)).abs() < 1e-5, "{y}");
        let y = target_of(&mut tiny(|c| c.n_step = 3), -2.71, true, 3);
        assert_eq!(y, -2.71);
        // A window cut short by the episode's end (k = 2 < n) bootstraps with γ².
        let y = target_of(&mut tiny(|c| c.n_step = 3), -1.9, false, 2);
        assert!((y - (-1.9 + 0.81 * 7.0)).abs() < 1e-5, "{y}");
    }

    #[test]
    fn n_step_steps_reach_the_replay_memory_with_their_returns() {
        let mut d = tiny(|c| c.n_step = 2);
        let obs: Vec<[f32; 1]> = (0..4).map(|i| [i as f32]).collect();
        for i in 0..3 {
            d.remember(&Step { terminated: i == 2, ..Step::new(&obs[i], i, -(i as f32 + 1.0), &obs[i + 1]) });
        }
        // (s0, −1 − 0.9·2, s2, k 2), (s1, −2 − 0.9·3, s3 terminal, k 2), (s2, −3, s3 terminal, k 1).
        assert_eq!(d.replay.len(), 3);
        let mut batch = Minibatch::new(64, 1);
        d.replay.sample(&mut batch, 64, &mut rlcore::rng::seeded(4));
        for b in 0..64 {
            let (s, r, next, term, k) =
                (batch.obs[b], batch.rewards[b], batch.next_obs[b], batch.terminated[b], batch.steps[b]);
            let want = match s as usize {
                0 => (-2.8, 2.0, 0.0, 2),
                1 => (-4.7, 3.0, 1.0, 2),
                _ => (-3.0, 3.0, 1.0, 1),
            };
            assert!(
                (r - want.0).abs() < 1e-6 && (next, term, k) == (want.1, want.2, want.3),
                "s {s}: {r} {next} {term} {k}"
            );
        }
    }

    #[test]
    fn prioritized_replay_sets_the_priority_to_the_td_error() {
        // α = 1, ε = 0.5: after one update on (s' = [1], a = 0, R = −1), p = |Q(s, 0) − y| + 0.5.
        let mut d = tiny(|c| (c.prioritized, c.per_alpha, c.per_eps) = (true, 1.0, 0.5));
        let q_before = 0.0; // Q([1], 0) = W₂[0] = 0
        let y = target_of(&mut d, -1.0, false, 1);
        let p = d.priorities.as_ref().unwrap().tree().get(0);
        assert!((p - f64::from((q_before - y).abs() + 0.5)).abs() < 1e-5, "{p} vs {}", (q_before - y).abs() + 0.5);
        assert_eq!(d.batch.weights[0], 1.0, "one transition: its weight is the batch's largest");
    }

    #[test]
    fn every_new_state_survives_a_checkpoint() {
        let mut d = tiny(|c| (c.n_step, c.prioritized) = (3, true));
        let obs: Vec<[f32; 1]> = (0..10).map(|i| [i as f32 * 0.1]).collect();
        let step = |i: usize| Step::new(&obs[i], i % 3, -1.0, &obs[i + 1]);
        for i in 0..6 {
            d.observe(&step(i));
        }
        let mut s = State::default();
        d.save(&mut s, true);
        let mut back = tiny(|c| (c.n_step, c.prioritized) = (3, true));
        back.load(&s).unwrap();
        assert_eq!((back.windows.pending(), back.stored, back.replay.len()), (2, 4, 4));
        for i in 6..9 {
            d.observe(&step(i));
            back.observe(&step(i));
        }
        assert_eq!(back.core.q.model.params, d.core.q.model.params, "the same updates after a resume");
        let (p, q) = (d.priorities.as_ref().unwrap().tree(), back.priorities.as_ref().unwrap().tree());
        assert_eq!((0..7).map(|i| p.get(i)).collect::<Vec<_>>(), (0..7).map(|i| q.get(i)).collect::<Vec<_>>());
    }

    #[test]
    fn a_soft_target_update_moves_tau_of_the_way_every_c_updates() {
        let mut d = tiny(|c| (c.target_period, c.target_tau) = (2, 0.25));
        let before = d.target_params.clone();
        target_of(&mut d, -1.0, false, 1);
        assert_eq!(d.target_params, before, "held for C = 2 updates");
        assert!(d.learn_step());
        let online = d.core.q.model.params.clone();
        assert_ne!(online, before);
        for ((t, o), b) in d.target_params.iter().zip(&online).zip(&before) {
            assert!((t - (0.25 * o + 0.75 * b)).abs() < 1e-6, "{t} vs 0.25·{o} + 0.75·{b}");
        }
        let mut hard = tiny(|c| c.target_period = 2);
        target_of(&mut hard, -1.0, false, 1);
        assert!(hard.learn_step());
        assert_eq!(hard.target_params, hard.core.q.model.params, "τ = 1: the hard copy");
    }

    #[test]
    fn the_saved_policy_is_the_moving_average_of_the_online_weights() {
        let plain = tiny(|_| {});
        assert_eq!(plain.policy_net().1, plain.behaviour_net().1, "without --policy-ema: the online network");
        let averaged = |dueling: bool| {
            if !dueling {
                return tiny(|c| c.policy_ema = 0.5);
            }
            let mut cfg = Config::tuned(AlgoId::Dqn);
            (cfg.hidden, cfg.bias, cfg.batch_size, cfg.learning_starts) = (vec![2], true, 1, 1);
            (cfg.dueling, cfg.policy_ema) = (true, 0.5);
            Dqn::new(&cfg, 1, 3).unwrap()
        };
        for dueling in [false, true] {
            let mut d = averaged(dueling);
            assert_eq!(d.policy_net().1, d.behaviour_net().1, "before any update: the online network");
            let mut by_hand: Vec<f32> = Vec::new();
            for i in 0..3 {
                target_of(&mut d, -1.0 - i as f32, false, 1);
                let online = d.behaviour_net().1.to_vec();
                if by_hand.is_empty() {
                    by_hand = online;
                } else {
                    for (m, o) in by_hand.iter_mut().zip(&online) {
                        *m += 0.5 * (o - *m);
                    }
                }
            }
            assert_eq!(d.policy_net().0.output_dim(), 3, "a plain Q-network (dueling folded)");
            assert_ne!(d.policy_net().1, d.behaviour_net().1, "dueling {dueling}: the average lags");
            for (a, b) in d.policy_net().1.iter().zip(&by_hand) {
                assert!((a - b).abs() < 1e-6, "dueling {dueling}: {:?} vs {by_hand:?}", d.policy_net().1);
            }
            let mut s = State::default();
            d.save(&mut s, false);
            let mut back = averaged(dueling);
            back.load(&s).unwrap();
            assert_eq!(back.policy_net().1, d.policy_net().1, "θ̄ survives a checkpoint");
            d.reinitialise();
            assert_eq!(d.policy_net().1, d.behaviour_net().1, "fresh weights start a new average");
        }
    }
}
