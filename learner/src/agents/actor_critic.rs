//! The policy-gradient update shared by REINFORCE, MC-A2C and TD(0)-A2C.
//!
//! The actor is a softmax policy `π(a|s) = softmax(z(s)/τ)_a` over the logits
//! `z`; the critic a state value `V(s)`. Given, for a batch of steps, targets
//! `y_t` (the return `G_t`, or the TD target `r + γV(s')`), one update is
//!
//! ```text
//! A_t = y_t − V(s_t)        (with a critic: the advantage; without: A_t = y_t)
//! L_π = −mean_t A_t · log π(a_t | s_t)        (A_t held constant)
//! L_V = mean_t (V(s_t) − y_t)²
//! ```
//!
//! With two networks each loss steps its own network; with `shared_net` one
//! trunk ends in `n_actions` logits plus one value, and one step descends
//! `L_π + value_coef · L_V` (the report's `L_T`).

use super::model::Model;
use super::{AgentStats, Streams};
use crate::config::Config;
use rlcore::nn::{NnError, argmax, policy_gradient};
use rlcore::policy::softmax_sample;
use rlcore::rng::Rng;

/// Policy (and value) networks with their update.
pub struct ActorCritic {
    n_actions: usize,
    tau: f32,
    value_coef: f32,
    /// The policy network; with a shared net its last output is `V(s)`.
    actor: Model,
    /// A separate value network, when there is a critic and it is not shared.
    critic: Option<Model>,
    has_critic: bool,
    probs: Vec<f32>,
    values: Vec<f32>,
    d_actor: Vec<f32>,
    d_critic: Vec<f32>,
}

impl ActorCritic {
    /// Networks for `obs_dim` observations and `n_actions` actions; a critic
    /// only when `with_critic`.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(
        cfg: &Config,
        obs_dim: usize,
        n_actions: usize,
        with_critic: bool,
        init_rng: &mut Rng,
    ) -> Result<Self, NnError> {
        let shared = with_critic && cfg.shared_net;
        let actor_out = if shared { n_actions + 1 } else { n_actions };
        let actor = Model::new(&cfg.layer_sizes(obs_dim, actor_out), cfg, init_rng)?;
        let critic =
            if with_critic && !shared { Some(Model::new(&cfg.layer_sizes(obs_dim, 1), cfg, init_rng)?) } else { None };
        Ok(ActorCritic {
            n_actions,
            tau: cfg.tau,
            value_coef: cfg.value_coef,
            actor,
            critic,
            has_critic: with_critic,
            probs: vec![0.0; n_actions],
            values: Vec::new(),
            d_actor: Vec::new(),
            d_critic: Vec::new(),
        })
    }

    fn actor_width(&self) -> usize {
        self.actor.net.output_dim()
    }

    /// Sample an action from `π(·|s)` (no dropout).
    pub fn act(&mut self, obs: &[f32], rng: &mut Rng) -> usize {
        let out = self.actor.eval(obs, 1);
        softmax_sample(&out[..self.n_actions], self.tau, &mut self.probs, rng).0
    }

    /// The most likely action under `π(·|s)`.
    pub fn greedy(&mut self, obs: &[f32]) -> usize {
        let n = self.n_actions;
        argmax(&self.actor.eval(obs, 1)[..n])
    }

    /// `V(s)` of one observation (no dropout); 0 without a critic.
    pub fn value(&mut self, obs: &[f32]) -> f32 {
        match (&mut self.critic, self.has_critic) {
            (Some(c), _) => c.eval(obs, 1)[0],
            (None, true) => {
                let n = self.n_actions;
                self.actor.eval(obs, 1)[n]
            }
            (None, false) => 0.0,
        }
    }

    /// One update over `batch` steps `(obs_t, a_t)` towards targets `y_t`.
    pub fn update(&mut self, obs: &[f32], actions: &[u8], targets: &[f32], rng: &mut Rng) {
        let batch = actions.len();
        let (n, width) = (self.n_actions, self.actor_width());
        let inv_b = 1.0 / batch as f32;
        self.values.resize(batch, 0.0);
        self.d_actor.resize(batch * width, 0.0);

        // Critic first (separate network): its forward gives the baseline.
        if let Some(critic) = &mut self.critic {
            self.d_critic.resize(batch, 0.0);
            let v = critic.train(obs, batch, rng);
            self.values.copy_from_slice(&v[..batch]);
            for ((d, &v), &y) in self.d_critic.iter_mut().zip(&self.values).zip(targets) {
                *d = 2.0 * (v - y) * inv_b;
            }
            critic.step(&self.d_critic);
        }

        let out = self.actor.train(obs, batch, rng);
        for b in 0..batch {
            let row = &out[b * width..(b + 1) * width];
            if self.critic.is_none() && self.has_critic {
                self.values[b] = row[n];
            } else if !self.has_critic {
                self.values[b] = 0.0;
            }
            let advantage = targets[b] - self.values[b];
            let d = &mut self.d_actor[b * width..(b + 1) * width];
            let a = usize::from(actions[b]);
            policy_gradient(&row[..n], a, advantage, self.tau, inv_b, &mut self.probs, &mut d[..n]);
            if width > n {
                d[n] = self.value_coef * 2.0 * (self.values[b] - targets[b]) * inv_b;
            }
        }
        self.actor.step(&self.d_actor);
    }

    /// The policy network and its parameters.
    pub fn behaviour_net(&self) -> (&rlcore::nn::Mlp, &[f32]) {
        (&self.actor.net, &self.actor.params)
    }

    /// Fresh weights for every network.
    pub fn reinitialise(&mut self, init_rng: &mut Rng) {
        self.actor.reinitialise(init_rng);
        if let Some(c) = &mut self.critic {
            c.reinitialise(init_rng);
        }
    }

    /// Updates taken by the actor (one per call of [`ActorCritic::update`]).
    pub fn updates(&self) -> u64 {
        self.actor.updates()
    }

    /// The actor's learning rate.
    pub fn lr(&self) -> f32 {
        self.actor.lr()
    }

    /// Store the networks under `key`.
    pub fn save(&self, s: &mut rlcore::state::State, key: &str) {
        self.actor.save(s, &format!("{key}.actor"));
        if let Some(c) = &self.critic {
            c.save(s, &format!("{key}.critic"));
        }
    }

    /// Restore what [`ActorCritic::save`] stored.
    ///
    /// # Errors
    /// A part is missing or of another size.
    pub fn load(&mut self, s: &rlcore::state::State, key: &str) -> Result<(), rlcore::state::StateError> {
        self.actor.load(s, &format!("{key}.actor"))?;
        match &mut self.critic {
            Some(c) => c.load(s, &format!("{key}.critic")),
            None => Ok(()),
        }
    }

    /// Multiply every network's learning rate by `factor`.
    pub fn decay_lr(&mut self, factor: f32) {
        self.actor.decay_lr(factor);
        if let Some(c) = &mut self.critic {
            c.decay_lr(factor);
        }
    }
}

/// What REINFORCE, MC-A2C and TD(0)-A2C share: the networks, the random
/// streams, γ and the α decay.
pub struct PolicyAgent {
    /// Policy (and value) networks.
    pub ac: ActorCritic,
    /// The agent's random streams.
    pub(crate) streams: Streams,
    /// Discount factor γ.
    pub gamma: f32,
    lr_decay: f32,
}

impl PolicyAgent {
    /// Fresh networks shaped by `cfg`; a critic only `with_critic`.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize, with_critic: bool) -> Result<Self, NnError> {
        let mut streams = Streams::new(cfg.seed);
        let ac = ActorCritic::new(cfg, obs_dim, n_actions, with_critic, &mut streams.init)?;
        Ok(PolicyAgent { ac, streams, gamma: cfg.gamma, lr_decay: cfg.lr_decay })
    }

    /// An action sampled from `π(·|s)`.
    pub fn act(&mut self, obs: &[f32]) -> usize {
        self.ac.act(obs, &mut self.streams.act)
    }

    /// One update towards `targets` (see [`ActorCritic::update`]).
    pub fn update(&mut self, obs: &[f32], actions: &[u8], targets: &[f32]) {
        self.ac.update(obs, actions, targets, &mut self.streams.act);
    }

    /// Advance α's schedule.
    pub fn end_episode(&mut self) {
        self.ac.decay_lr(self.lr_decay);
    }

    /// Fresh weights and optimisers.
    pub fn reinitialise(&mut self) {
        self.ac.reinitialise(&mut self.streams.init);
    }

    /// Counters and schedules.
    pub fn stats(&self) -> AgentStats {
        AgentStats { updates: self.ac.updates(), epsilon: None, lr: self.ac.lr() }
    }

    /// Store the networks and random streams under `agent.`.
    pub fn save(&self, s: &mut rlcore::state::State) {
        self.ac.save(s, "agent.ac");
        self.streams.save(s, "agent.rng");
    }

    /// Restore what [`PolicyAgent::save`] stored.
    ///
    /// # Errors
    /// A part is missing or of another size.
    pub fn load(&mut self, s: &rlcore::state::State) -> Result<(), rlcore::state::StateError> {
        self.ac.load(s, "agent.ac")?;
        self.streams.load(s, "agent.rng")
    }
}

/// Rewards, observations and actions of the episode so far, for the
/// Monte-Carlo agents.
#[derive(Debug, Default, Clone)]
pub struct EpisodeBuffer {
    /// `T × obs_dim` observations.
    pub obs: Vec<f32>,
    /// Actions.
    pub actions: Vec<u8>,
    /// Rewards.
    pub rewards: Vec<f32>,
    /// Returns `G_t`, filled by [`EpisodeBuffer::compute_returns`].
    pub returns: Vec<f32>,
}

impl EpisodeBuffer {
    /// Append one step.
    pub fn push(&mut self, obs: &[f32], action: usize, reward: f32) {
        self.obs.extend_from_slice(obs);
        self.actions.push(action as u8);
        self.rewards.push(reward);
    }

    /// `G_t = r_t + γ G_{t+1}`, with `G_T = tail` (0 after a terminal state,
    /// `V(s_T)` to bootstrap a truncated episode).
    pub fn compute_returns(&mut self, gamma: f32, tail: f32) {
        self.returns.resize(self.rewards.len(), 0.0);
        let mut g = tail;
        for (ret, &r) in self.returns.iter_mut().zip(&self.rewards).rev() {
            g = r + gamma * g;
            *ret = g;
        }
    }

    /// Standardise the returns: `(G − mean) / (std + ε)` (unbiased std).
    pub fn normalize_returns(&mut self) {
        let n = self.returns.len();
        if n < 2 {
            return;
        }
        let mean = self.returns.iter().sum::<f32>() / n as f32;
        let var = self.returns.iter().map(|g| (g - mean) * (g - mean)).sum::<f32>() / (n - 1) as f32;
        let std = var.sqrt() + f32::EPSILON;
        for g in &mut self.returns {
            *g = (*g - mean) / std;
        }
    }

    /// The episode ended: returns with tail `G_T = tail` (standardised when
    /// `normalize`), one update of `agent` over every step, then forget it.
    pub fn finish(&mut self, agent: &mut PolicyAgent, tail: f32, normalize: bool) {
        self.compute_returns(agent.gamma, tail);
        if normalize {
            self.normalize_returns();
        }
        agent.update(&self.obs, &self.actions, &self.returns);
        self.clear();
    }

    /// Forget the episode (keeping the storage).
    pub fn clear(&mut self) {
        self.obs.clear();
        self.actions.clear();
        self.rewards.clear();
        self.returns.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn returns_discount_back_from_the_tail() {
        let mut ep = EpisodeBuffer::default();
        for _ in 0..3 {
            ep.push(&[0.0], 0, -1.0);
        }
        ep.compute_returns(0.5, 0.0);
        assert_eq!(ep.returns, vec![-1.75, -1.5, -1.0]);
        ep.compute_returns(0.5, -8.0);
        assert_eq!(ep.returns, vec![-2.75, -3.5, -5.0]);
        ep.normalize_returns();
        assert!(ep.returns.iter().sum::<f32>().abs() < 1e-5);
    }
}
