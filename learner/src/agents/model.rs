//! A network with its parameters, gradients, Adam state and workspace: the
//! unit every agent trains.

use crate::config::Config;
use rlcore::nn::{Adam, AdamConfig, Init, Mlp, Mode, NnError, Workspace};
use rlcore::rng::Rng;
use rlcore::state::{State, StateError};

/// A trainable network.
pub struct Model {
    /// Shape and layout.
    pub net: Mlp,
    /// The flat parameter buffer.
    pub params: Vec<f32>,
    grads: Vec<f32>,
    opt: Adam,
    ws: Workspace,
    init: Init,
    updates: u64,
}

impl Model {
    /// A network of `sizes` configured by `cfg` (biases, dropout, init, Adam),
    /// initialised from `init_rng`.
    ///
    /// # Errors
    /// Invalid sizes or dropout.
    pub fn new(sizes: &[usize], cfg: &Config, init_rng: &mut Rng) -> Result<Model, NnError> {
        let net = Mlp::new(sizes, cfg.bias, cfg.dropout)?;
        let n = net.n_params();
        let mut params = vec![0.0; n];
        net.init_params(&mut params, cfg.init, init_rng);
        let opt = Adam::new(n, AdamConfig { lr: cfg.lr, max_grad_norm: cfg.max_grad_norm, ..AdamConfig::default() });
        Ok(Model { net, params, grads: vec![0.0; n], opt, ws: Workspace::default(), init: cfg.init, updates: 0 })
    }

    /// Outputs for a batch, without dropout.
    pub fn eval(&mut self, x: &[f32], batch: usize) -> &[f32] {
        self.net.forward(&self.params, x, batch, &mut self.ws, Mode::Eval)
    }

    /// Outputs for a batch in training mode (dropout on), kept for [`Model::step`].
    pub fn train(&mut self, x: &[f32], batch: usize, rng: &mut Rng) -> &[f32] {
        self.net.forward(&self.params, x, batch, &mut self.ws, Mode::Train(rng))
    }

    /// Backpropagate `d_out = ∂L/∂output` through the last forward pass and
    /// take one Adam step.
    pub fn step(&mut self, d_out: &[f32]) {
        self.net.backward(&self.params, &mut self.ws, d_out, &mut self.grads);
        self.opt.step(&mut self.params, &mut self.grads);
        self.updates += 1;
    }

    /// Fresh weights and a fresh optimiser.
    pub fn reinitialise(&mut self, init_rng: &mut Rng) {
        self.net.init_params(&mut self.params, self.init, init_rng);
        self.opt.reset();
    }

    /// Multiply the learning rate by `factor`.
    pub fn decay_lr(&mut self, factor: f32) {
        self.opt.decay_lr(factor);
    }

    /// The current learning rate.
    pub fn lr(&self) -> f32 {
        self.opt.lr()
    }

    /// Gradient steps taken over the model's life (re-initialisations included).
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Store parameters, optimiser state and update count under `key`.
    pub fn save(&self, s: &mut State, key: &str) {
        s.put_f32s(&format!("{key}.params"), &self.params);
        s.put_u64(&format!("{key}.updates"), self.updates);
        self.opt.save(s, &format!("{key}.adam"));
    }

    /// Restore what [`Model::save`] stored under `key`.
    ///
    /// # Errors
    /// A part is missing or of another size (another network).
    pub fn load(&mut self, s: &State, key: &str) -> Result<(), StateError> {
        s.get_f32s_into(&format!("{key}.params"), &mut self.params)?;
        self.updates = s.get_u64(&format!("{key}.updates"))?;
        self.opt.load(s, &format!("{key}.adam"))
    }
}
