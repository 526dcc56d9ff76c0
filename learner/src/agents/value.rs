//! An action-value function `Q(s, ·)` as a network with one output per
//! action, fitted by regressing `Q(s, a)` on given targets (the semi-gradient
//! step: the target is a constant of the update).

use super::model::Model;
use crate::config::{Config, Loss};
use rlcore::nn::{NnError, huber, mse};
use rlcore::rng::Rng;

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
