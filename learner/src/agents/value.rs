//! An action-value function `Q(s, ·)` as a network with one output per
//! action, fitted by regressing `Q(s, a)` on given targets (the semi-gradient
//! step: the target is a constant of the update), and [`ValueCore`], what
//! the three value-based agents share.

use super::exploration::Exploration;
use super::model::Model;
use super::{AgentStats, Core, Rngs};
use crate::config::{Config, Loss};
use rlcore::nn::{Mlp, NnError, argmax, huber, mse};
use rlcore::rng::Rng;
use rlcore::state::{State, StateError};

/// `Q(s, ·)` and the scratch its updates need.
pub struct QFunction {
    /// The network.
    pub model: Model,
    n_actions: usize,
    loss: Loss,
    q_sa: Vec<f32>,
    grad_sa: Vec<f32>,
    d_out: Vec<f32>,
}

impl QFunction {
    /// A Q-network for `obs_dim` observations and `n_actions` actions shaped
    /// by `cfg.hidden`.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize, init_rng: &mut Rng) -> Result<Self, NnError> {
        let model = Model::new(&cfg.layer_sizes(obs_dim, n_actions), cfg, init_rng)?;
        Ok(QFunction { model, n_actions, loss: cfg.loss, q_sa: Vec::new(), grad_sa: Vec::new(), d_out: Vec::new() })
    }

    /// `Q(s, ·)` for a batch of observations (`batch × n_actions`).
    pub fn values(&mut self, obs: &[f32], batch: usize) -> &[f32] {
        self.model.eval(obs, batch)
    }

    /// One gradient step on `loss(Q(s_b, a_b), y_b)` averaged over the batch;
    /// returns the loss.
    pub fn fit(&mut self, obs: &[f32], actions: &[u8], targets: &[f32], rng: &mut Rng) -> f32 {
        let batch = actions.len();
        let n = self.n_actions;
        self.q_sa.resize(batch, 0.0);
        self.grad_sa.resize(batch, 0.0);
        self.d_out.resize(batch * n, 0.0);
        let q = self.model.train(obs, batch, rng);
        for (b, (&a, q_sa)) in actions.iter().zip(self.q_sa.iter_mut()).enumerate() {
            *q_sa = q[b * n + usize::from(a)];
        }
        let loss = match self.loss {
            Loss::Mse => mse(&self.q_sa, targets, &mut self.grad_sa),
            Loss::Huber => huber(&self.q_sa, targets, 1.0, &mut self.grad_sa),
        };
        // Only the taken action's output receives gradient.
        self.d_out.fill(0.0);
        for (b, (&a, &g)) in actions.iter().zip(&self.grad_sa).enumerate() {
            self.d_out[b * n + usize::from(a)] = g;
        }
        self.model.step(&self.d_out);
        loss
    }
}

/// The parts of Q-learning, SARSA and DQN that are the same: a Q-network, a
/// behaviour policy over its values, the random number generators, γ and the
/// α decay.
pub struct ValueCore {
    /// `Q(s, ·; θ)`.
    pub q: QFunction,
    /// ε-greedy or softmax over `Q(s, ·)`.
    pub explore: Exploration,
    /// The agent's random number generators.
    pub(crate) rngs: Rngs,
    /// Discount factor γ.
    pub gamma: f32,
    lr_decay: f32,
}

impl ValueCore {
    /// A fresh Q-network shaped by `cfg` and its policy.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        let mut rngs = Rngs::new(cfg.seed);
        let q = QFunction::new(cfg, obs_dim, n_actions, &mut rngs.init)?;
        Ok(ValueCore { q, explore: Exploration::new(cfg, n_actions), rngs, gamma: cfg.gamma, lr_decay: cfg.lr_decay })
    }

    /// `max_a Q(s', a)` (0 for a terminal `s'`, whose value is never used).
    pub fn max_next(&mut self, next_obs: &[f32], terminated: bool) -> f32 {
        if terminated {
            return 0.0;
        }
        self.q.values(next_obs, 1).iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v))
    }

    /// One semi-gradient step towards `y` for the pair `(s, a)`.
    pub fn fit_one(&mut self, obs: &[f32], action: usize, y: f32) {
        self.q.fit(obs, &[action as u8], &[y], &mut self.rngs.act);
    }
}

impl Core for ValueCore {
    /// The behaviour policy's action over `Q(s, ·)`.
    fn act(&mut self, obs: &[f32]) -> usize {
        let q = self.q.values(obs, 1);
        self.explore.select(q, &mut self.rngs.act)
    }

    /// `argmax_a Q(s, a)`.
    fn greedy(&mut self, obs: &[f32]) -> usize {
        argmax(self.q.values(obs, 1))
    }

    /// Advance ε's and α's schedules.
    fn end_episode(&mut self, episode: usize) {
        self.explore.end_episode(episode);
        self.q.model.decay_lr(self.lr_decay);
    }

    fn reinitialise(&mut self) {
        self.q.model.reinitialise(&mut self.rngs.init);
    }

    fn stats(&self) -> AgentStats {
        AgentStats { updates: self.q.model.updates(), epsilon: self.explore.epsilon(), lr: self.q.model.lr() }
    }

    /// The Q-network and its parameters.
    fn behaviour_net(&self) -> (&Mlp, &[f32]) {
        (&self.q.model.net, &self.q.model.params)
    }

    /// `agent.q`, `agent.explore` and `agent.rng`.
    fn save(&self, s: &mut State) {
        self.q.model.save(s, "agent.q");
        self.explore.save(s, "agent.explore");
        self.rngs.save(s, "agent.rng");
    }

    fn load(&mut self, s: &State) -> Result<(), StateError> {
        self.q.model.load(s, "agent.q")?;
        self.explore.load(s, "agent.explore")?;
        self.rngs.load(s, "agent.rng")
    }
}
