//! A network with its parameters, gradients, Adam state and workspace: the
//! unit every agent trains.

use crate::config::Config;
use rlcore::nn::{Adam, AdamConfig, Init, Mlp, Mode, NnError, WeightPenalty, Workspace};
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
    /// `cfg.reinit_keeps_adam`: [`Model::reinitialise`] leaves the optimiser be.
    reinit_keeps_adam: bool,
    updates: u64,
    /// `cfg.l1`, `cfg.l2`: the weight penalty's gradient, added to every step's.
    penalty: Option<WeightPenalty>,
}

impl Model {
    /// A network of `sizes` configured by `cfg` (biases, activation, dropout, init, Adam),
    /// initialised from `init_rng`.
    ///
    /// # Errors
    /// Invalid sizes or dropout.
    pub fn new(sizes: &[usize], cfg: &Config, init_rng: &mut Rng) -> Result<Model, NnError> {
        let net = Mlp::new(sizes, cfg.bias, cfg.dropout)?.with_activation(cfg.activation);
        let n = net.n_params();
        let mut params = vec![0.0; n];
        net.init_params(&mut params, cfg.init, init_rng);
        let opt = Adam::new(n, AdamConfig { lr: cfg.lr, max_grad_norm: cfg.max_grad_norm, ..AdamConfig::default() });
        Ok(Model {
            net,
            params,
            grads: vec![0.0; n],
            opt,
            ws: Workspace::default(),
            init: cfg.init,
            reinit_keeps_adam: cfg.reinit_keeps_adam,
            updates: 0,
            penalty: WeightPenalty::new(cfg.l1, cfg.l2),
        })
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
    /// take one Adam step (with `l1`/`l2`, on the gradient plus the weight
    /// penalty's).
    pub fn step(&mut self, d_out: &[f32]) {
        self.net.backward(&self.params, &mut self.ws, d_out, &mut self.grads);
        if let Some(p) = &self.penalty {
            p.add_gradient(&self.net, &self.params, &mut self.grads);
        }
        self.opt.step(&mut self.params, &mut self.grads);
        self.updates += 1;
    }

    /// `∂L/∂θ` of the last forward pass for `d_out = ∂L/∂output`, into
    /// `grads` (the parameters' length), without a step: what an eligibility
    /// trace accumulates.
    pub fn gradient_into(&mut self, d_out: &[f32], grads: &mut [f32]) {
        self.net.backward(&self.params, &mut self.ws, d_out, grads);
    }

    /// One Adam step on a gradient the caller formed (a trace's `δ·z`), with
    /// `l1`/`l2` the weight penalty's added, as [`Model::step`] does.
    pub fn step_with_gradient(&mut self, grads: &[f32]) {
        self.grads.copy_from_slice(grads);
        if let Some(p) = &self.penalty {
            p.add_gradient(&self.net, &self.params, &mut self.grads);
        }
        self.opt.step(&mut self.params, &mut self.grads);
        self.updates += 1;
    }

    /// Fresh weights and a fresh optimiser; with `reinit_keeps_adam` (the
    /// report's code) fresh weights only, Adam's moments, step count and
    /// learning rate kept.
    pub fn reinitialise(&mut self, init_rng: &mut Rng) {
        self.net.init_params(&mut self.params, self.init, init_rng);
        if !self.reinit_keeps_adam {
            self.opt.reset();
        }
    }

    /// Adam's step count (steps since the optimiser was created or reset).
    pub fn adam_steps(&self) -> u64 {
        self.opt.steps()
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

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::AlgoId;
    use rlcore::rng::seeded;

    fn trained(keep: bool) -> (Model, Rng) {
        let cfg = Config { bias: true, reinit_keeps_adam: keep, ..Config::defaults(AlgoId::McA2c) };
        let mut rng = seeded(7);
        let mut m = Model::new(&[3, 4, 2], &cfg, &mut rng).unwrap();
        for _ in 0..3 {
            m.train(&[0.5, -1.0, 2.0], 1, &mut rng);
            m.step(&[1.0, -1.0]);
        }
        m.decay_lr(0.5);
        (m, rng)
    }

    /// `reinit_keeps_adam` (the report's code) keeps Adam's steps and α
    /// through a re-initialisation; without it the optimiser starts afresh.
    /// Either way the weights are redrawn and the biases are zero, as the
    /// report's code's `init_weights` leaves them.
    #[test]
    fn a_reinitialisation_keeps_adam_only_when_asked_and_always_zeroes_the_biases() {
        for keep in [false, true] {
            let (mut m, mut rng) = trained(keep);
            let before = m.params.clone();
            assert_eq!((m.adam_steps(), m.lr()), (3, 0.5 * 1e-3));
            m.reinitialise(&mut rng);
            assert_ne!(m.params, before, "keep {keep}: weights not redrawn");
            let expect = if keep { (3, 0.5 * 1e-3) } else { (0, 1e-3) };
            assert_eq!((m.adam_steps(), m.lr()), expect, "keep {keep}");
            for l in m.net.layers() {
                let b = l.bias.expect("the network has biases");
                assert!(m.params[b..b + l.fan_out].iter().all(|&x| x == 0.0), "keep {keep}: a bias is not 0");
            }
        }
    }

    /// `--l2`/`--l1` reach the optimiser through [`Model::step`] and
    /// [`Model::step_with_gradient`]: with a zero loss gradient Adam's first
    /// step is `−α·sign(C₂w + C₁ sign w)` on every weight, and no bias moves;
    /// without a penalty nothing moves.
    #[test]
    fn the_weight_penalty_is_added_to_every_step_and_spares_the_biases() {
        for (l1, l2) in [(None, Some(0.1)), (Some(0.01), None), (None, None)] {
            for traced in [false, true] {
                let cfg = Config { bias: true, l1, l2, ..Config::defaults(AlgoId::McA2c) };
                let mut rng = seeded(3);
                let mut m = Model::new(&[3, 4, 2], &cfg, &mut rng).unwrap();
                m.params[12] = 0.5; // a bias of the first layer (after its 12 weights)
                let before = m.params.clone();
                m.train(&[0.5, -1.0, 2.0], 1, &mut rng);
                if traced {
                    m.step_with_gradient(&vec![0.0; before.len()]);
                } else {
                    m.step(&[0.0, 0.0]);
                }
                for l in m.net.layers() {
                    let weights = l.weight..l.weight + l.fan_in * l.fan_out;
                    for (i, (&p, &w)) in m.params[weights.clone()].iter().zip(&before[weights]).enumerate() {
                        let moved = if l1.is_none() && l2.is_none() { 0.0 } else { -1e-3 * w.signum() };
                        assert!((p - (w + moved)).abs() < 1e-7, "{l1:?} {l2:?}: weight {i} of a layer");
                    }
                    let b = l.bias.expect("biases");
                    assert_eq!(&m.params[b..b + l.fan_out], &before[b..b + l.fan_out], "a bias moved");
                }
            }
        }
    }

    /// The report's code steps actor and critic with one Adam over both
    /// networks; Adam's moments and step count are per parameter, so that is
    /// the same as one Adam for each (what the agents here do), step for step.
    #[test]
    fn one_adam_over_two_networks_is_one_adam_each() {
        let cfg = AdamConfig::default();
        let (a0, b0) = (vec![0.3f32, -0.2, 0.9], vec![1.5f32, -0.7]);
        let mut joint: Vec<f32> = a0.iter().chain(&b0).copied().collect();
        let (mut a, mut b) = (a0.clone(), b0.clone());
        let (mut opt_joint, mut opt_a, mut opt_b) = (Adam::new(5, cfg), Adam::new(3, cfg), Adam::new(2, cfg));
        for k in 0..20 {
            let g: Vec<f32> = (0..5).map(|i| ((k * 5 + i) as f32 * 0.37).sin() * (1.0 + i as f32)).collect();
            opt_joint.step(&mut joint, &mut g.clone());
            opt_a.step(&mut a, &mut g[..3].to_vec());
            opt_b.step(&mut b, &mut g[3..].to_vec());
        }
        assert_eq!(&joint[..3], &a[..]);
        assert_eq!(&joint[3..], &b[..]);
        assert_ne!(a, a0);
    }
}
