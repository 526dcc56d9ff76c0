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

use super::value::ValueAgent;
use super::{Agent, AgentStats, Transition, td_target};
use crate::config::Config;
use crate::replay::{Minibatch, ReplayBuffer};
use protocol::AlgoId;
use rlcore::nn::{Mlp, Mode, NnError, Workspace};

/// The DQN agent.
pub struct Dqn {
    base: ValueAgent,
    /// θ⁻, the target network's parameters (unused when C = 1).
    target_params: Vec<f32>,
    target_ws: Workspace,
    online_next_ws: Workspace,
    replay: ReplayBuffer,
    batch: Minibatch,
    td_targets: Vec<f32>,
    n_actions: usize,
    batch_size: usize,
    target_period: u64,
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
        let base = ValueAgent::new(cfg, obs_dim, n_actions)?;
        Ok(Dqn {
            target_params: base.q.model.params.clone(),
            base,
            target_ws: Workspace::default(),
            online_next_ws: Workspace::default(),
            replay: ReplayBuffer::new(cfg.memory_size, obs_dim),
            batch: Minibatch::new(cfg.batch_size, obs_dim),
            td_targets: vec![0.0; cfg.batch_size],
            n_actions,
            batch_size: cfg.batch_size,
            target_period: cfg.target_period as u64,
            learning_starts: cfg.learning_starts.max(cfg.batch_size),
            sarsa_target: cfg.algo == AlgoId::DqnSarsa,
            updates_per_step: cfg.updates_per_step,
            owed: 0.0,
        })
    }

    /// One update on a mini-batch from the replay memory.
    fn learn(&mut self) {
        let (b, n) = (self.batch_size, self.n_actions);
        let base = &mut self.base;
        self.replay.sample(&mut self.batch, b, &mut base.streams.act);
        let net = &base.q.model.net;
        let target_params = if self.target_period > 1 { &self.target_params } else { &base.q.model.params };
        let q_next = net.forward(target_params, &self.batch.next_obs, b, &mut self.target_ws, Mode::Eval);
        if self.sarsa_target {
            let q_online =
                net.forward(&base.q.model.params, &self.batch.next_obs, b, &mut self.online_next_ws, Mode::Eval);
            for j in 0..b {
                let a_next = base.explore.select(&q_online[j * n..(j + 1) * n], &mut base.streams.act);
                self.td_targets[j] = q_next[j * n + a_next];
            }
        } else {
            for j in 0..b {
                self.td_targets[j] = q_next[j * n..(j + 1) * n].iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v));
            }
        }
        for j in 0..b {
            let terminated = self.batch.terminated[j] != 0.0;
            self.td_targets[j] = td_target(self.batch.rewards[j], base.gamma, terminated, self.td_targets[j]);
        }
        base.q.fit(&self.batch.obs, &self.batch.actions, &self.td_targets, &mut base.streams.act);
        if self.target_period > 1 && base.q.model.updates().is_multiple_of(self.target_period) {
            self.target_params.copy_from_slice(&base.q.model.params);
        }
    }

    /// Store a step in the replay memory without learning from it (offline
    /// learning fills the memory first, then only updates).
    pub fn remember(&mut self, t: &Transition<'_>) {
        self.replay.push(t.obs, t.action as u8, t.reward, t.next_obs, t.terminated);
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
    fn act(&mut self, obs: &[f32]) -> usize {
        self.base.act(obs)
    }

    fn greedy(&mut self, obs: &[f32]) -> usize {
        self.base.greedy(obs)
    }

    fn observe(&mut self, t: &Transition<'_>) {
        self.remember(t);
        if self.replay.len() >= self.learning_starts {
            self.owed += self.updates_per_step;
            while self.owed >= 1.0 {
                self.learn();
                self.owed -= 1.0;
            }
        }
    }

    fn end_episode(&mut self, episode: usize) {
        self.base.end_episode(episode);
    }

    fn reinitialise(&mut self) {
        self.base.reinitialise();
        self.target_params.copy_from_slice(&self.base.q.model.params);
    }

    fn stats(&self) -> AgentStats {
        self.base.stats()
    }

    fn behaviour_net(&self) -> (&Mlp, &[f32]) {
        self.base.behaviour_net()
    }

    fn save(&self, s: &mut rlcore::state::State, replay: bool) {
        self.base.save(s);
        s.put_f32s("agent.target", &self.target_params);
        s.put_f64("agent.owed", f64::from(self.owed));
        if replay {
            self.replay.save(s, "agent.replay");
        }
    }

    fn load(&mut self, s: &rlcore::state::State) -> Result<(), rlcore::state::StateError> {
        self.base.load(s)?;
        s.get_f32s_into("agent.target", &mut self.target_params)?;
        self.owed = s.get_f64("agent.owed")? as f32;
        if s.has("agent.replay.len") {
            self.replay.load(s, "agent.replay")?;
        }
        Ok(())
    }
}
