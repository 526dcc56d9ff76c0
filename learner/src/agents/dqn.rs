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

use super::value::ValueCore;
use super::{Agent, Core, Step, td_target};
use crate::config::Config;
use crate::replay::{Minibatch, ReplayBuffer};
use protocol::AlgoId;
use rlcore::nn::{Mode, NnError, Workspace};
use rlcore::state::{State, StateError};

/// The DQN agent.
pub struct Dqn {
    core: ValueCore,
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
        let core = ValueCore::new(cfg, obs_dim, n_actions)?;
        Ok(Dqn {
            target_params: core.q.model.params.clone(),
            core,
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
        let core = &mut self.core;
        self.replay.sample(&mut self.batch, b, &mut core.rngs.act);
        let net = &core.q.model.net;
        let target_params = if self.target_period > 1 { &self.target_params } else { &core.q.model.params };
        let q_next = net.forward(target_params, &self.batch.next_obs, b, &mut self.target_ws, Mode::Eval);
        if self.sarsa_target {
            let q_online =
                net.forward(&core.q.model.params, &self.batch.next_obs, b, &mut self.online_next_ws, Mode::Eval);
            for j in 0..b {
                let a_next = core.explore.select(&q_online[j * n..(j + 1) * n], &mut core.rngs.act);
                self.td_targets[j] = q_next[j * n + a_next];
            }
        } else {
            for j in 0..b {
                self.td_targets[j] = q_next[j * n..(j + 1) * n].iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v));
            }
        }
        for j in 0..b {
            let terminated = self.batch.terminated[j] != 0.0;
            self.td_targets[j] = td_target(self.batch.rewards[j], core.gamma, terminated, self.td_targets[j]);
        }
        core.q.fit(&self.batch.obs, &self.batch.actions, &self.td_targets, &mut core.rngs.act);
        if self.target_period > 1 && core.q.model.updates().is_multiple_of(self.target_period) {
            self.target_params.copy_from_slice(&core.q.model.params);
        }
    }

    /// Store a step in the replay memory without learning from it (offline
    /// learning fills the memory first, then only updates).
    pub fn remember(&mut self, t: &Step<'_>) {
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

    /// Fresh online weights, copied to the target network.
    fn reinitialise(&mut self) {
        self.core.reinitialise();
        self.target_params.copy_from_slice(&self.core.q.model.params);
    }

    /// The core's parts, `agent.target`, `agent.owed`, and with `replay` the
    /// replay memory under `agent.replay`.
    fn save(&self, s: &mut State, replay: bool) {
        self.core.save(s);
        s.put_f32s("agent.target", &self.target_params);
        s.put_f64("agent.owed", f64::from(self.owed));
        if replay {
            self.replay.save(s, "agent.replay");
        }
    }

    /// Restore what [`Agent::save`] stored; the replay memory only if it was
    /// saved (otherwise it is refilled as the run goes on).
    fn load(&mut self, s: &State) -> Result<(), StateError> {
        self.core.load(s)?;
        s.get_f32s_into("agent.target", &mut self.target_params)?;
        self.owed = s.get_f64("agent.owed")? as f32;
        if s.has("agent.replay.len") {
            self.replay.load(s, "agent.replay")?;
        }
        Ok(())
    }
}
