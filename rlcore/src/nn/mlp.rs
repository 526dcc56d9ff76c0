//! The multilayer perceptron: layer sizes, the flat-buffer layout, and the
//! forward and backward passes over a batch.

use super::{Activation, Init, NnError, dropout, linear};
use crate::rng::Rng;

/// Where one linear layer's parameters sit in the flat buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layer {
    /// Input width.
    pub fan_in: usize,
    /// Output width.
    pub fan_out: usize,
    /// Offset of the `fan_out × fan_in` weight matrix, column-major
    /// (`W[o][i]` at `weight + i·fan_out + o`).
    pub weight: usize,
    /// Offset of the `fan_out` biases, when the network has biases.
    pub bias: Option<usize>,
}

/// Training (dropout active, masks drawn from the generator) or evaluation.
pub enum Mode<'r> {
    /// No dropout.
    Eval,
    /// Dropout with masks from this generator.
    Train(&'r mut Rng),
}

/// A stack of linear layers with an [`Activation`] (and dropout) between them.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    sizes: Vec<usize>,
    activation: Activation,
    dropout: f32,
    layers: Vec<Layer>,
    n_params: usize,
}

/// Activations kept for the backward pass, and scratch for the deltas.
///
/// One workspace serves one network at a time; keep one per network whose
/// forward pass must survive until its backward pass.
#[derive(Debug, Default, Clone)]
pub struct Workspace {
    batch: usize,
    /// `acts[l]` is the input of layer `l`; the last entry is the output.
    acts: Vec<Vec<f32>>,
    /// Dropout mask of hidden layer `l` (input of layer `l + 1`).
    masks: Vec<Vec<f32>>,
    delta: [Vec<f32>; 2],
}

impl Mlp {
    /// A network with these sizes (`[input, hidden..., output]`), with or
    /// without biases, ReLU and then dropout probability `dropout` after each
    /// hidden layer ([`Mlp::with_activation`] for another nonlinearity).
    ///
    /// # Errors
    /// [`NnError`] for fewer than two sizes, a zero size, or dropout outside [0, 1).
    pub fn new(sizes: &[usize], bias: bool, dropout: f32) -> Result<Self, NnError> {
        if sizes.len() < 2 || sizes.contains(&0) {
            return Err(NnError::InvalidSizes(sizes.to_vec()));
        }
        if !(0.0..1.0).contains(&dropout) {
            return Err(NnError::InvalidDropout(dropout));
        }
        let mut layers = Vec::with_capacity(sizes.len() - 1);
        let mut off = 0;
        for w in sizes.windows(2) {
            let (fan_in, fan_out) = (w[0], w[1]);
            let weight = off;
            off += fan_in * fan_out;
            let b = bias.then(|| {
                let b = off;
                off += fan_out;
                b
            });
            layers.push(Layer { fan_in, fan_out, weight, bias: b });
        }
        Ok(Mlp { sizes: sizes.to_vec(), activation: Activation::Relu, dropout, layers, n_params: off })
    }

    /// The same network with `activation` after its hidden layers. The layout,
    /// and so [`Mlp::layout_hash`], does not change: a receiver of the
    /// parameters learns the activation from wherever it learns the sizes.
    #[must_use]
    pub fn with_activation(mut self, activation: Activation) -> Self {
        self.activation = activation;
        self
    }

    /// The hidden layers' nonlinearity.
    pub fn activation(&self) -> Activation {
        self.activation
    }

    /// Total number of parameters (the flat buffer's length).
    pub fn n_params(&self) -> usize {
        self.n_params
    }

    /// Layer sizes, input first.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// Input width.
    pub fn input_dim(&self) -> usize {
        self.sizes[0]
    }

    /// Output width.
    pub fn output_dim(&self) -> usize {
        self.sizes[self.sizes.len() - 1]
    }

    /// Whether the layers have biases.
    pub fn has_bias(&self) -> bool {
        self.layers[0].bias.is_some()
    }

    /// Dropout probability of the hidden layers.
    pub fn dropout(&self) -> f32 {
        self.dropout
    }

    /// The layers' offsets in the flat buffer.
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }

    /// A hash of the layout (sizes and biases; FNV-1a), so that a receiver of
    /// a parameter buffer can check it was made for the same network.
    pub fn layout_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |v: u64| {
            for b in v.to_le_bytes() {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        };
        eat(self.sizes.len() as u64);
        for &s in &self.sizes {
            eat(s as u64);
        }
        eat(u64::from(self.has_bias()));
        h
    }

    /// Draw fresh weights (layer by layer, in layout order) and zero the biases.
    pub fn init_params(&self, params: &mut [f32], init: Init, rng: &mut Rng) {
        for l in &self.layers {
            init.fill(&mut params[l.weight..l.weight + l.fan_in * l.fan_out], l.fan_in, l.fan_out, rng);
            if let Some(b) = l.bias {
                params[b..b + l.fan_out].fill(0.0);
            }
        }
    }

    /// Forward pass of `batch` inputs (`input.len() == batch · input_dim`);
    /// returns the `batch · output_dim` outputs, which stay in `ws` for
    /// [`Mlp::backward`].
    ///
    /// # Panics
    /// If `params` or `input` are shorter than the network needs.
    pub fn forward<'w>(
        &self,
        params: &[f32],
        input: &[f32],
        batch: usize,
        ws: &'w mut Workspace,
        mut mode: Mode<'_>,
    ) -> &'w [f32] {
        assert!(params.len() >= self.n_params, "parameter buffer too short");
        ws.prepare(self, batch);
        ws.acts[0][..input.len()].copy_from_slice(input);
        let last = self.layers.len() - 1;
        for (l, layer) in self.layers.iter().enumerate() {
            let (before, after) = ws.acts.split_at_mut(l + 1);
            let x = &before[l];
            let y = &mut after[0][..layer.fan_out * batch];
            linear::forward(layer, params, x, y, batch);
            if l < last {
                self.activation.forward(y);
                if let (Mode::Train(rng), true) = (&mut mode, self.dropout > 0.0) {
                    dropout::forward_train(self.dropout, y, &mut ws.masks[l][..y.len()], rng);
                } else {
                    ws.masks[l][..y.len()].fill(1.0);
                }
            }
        }
        &ws.acts[self.layers.len()][..self.output_dim() * batch]
    }

    /// Backward pass for the last forward pass run with `ws`: given
    /// `d_out = ∂L/∂output` (`batch · output_dim`), writes `∂L/∂θ` into
    /// `grads` (overwriting it; same layout as the parameters).
    ///
    /// # Panics
    /// If `d_out` does not match the batch of the last forward pass.
    pub fn backward(&self, params: &[f32], ws: &mut Workspace, d_out: &[f32], grads: &mut [f32]) {
        let batch = ws.batch;
        assert_eq!(d_out.len(), batch * self.output_dim(), "d_out does not match the forward batch");
        let [cur, next] = &mut ws.delta;
        cur[..d_out.len()].copy_from_slice(d_out);
        for l in (0..self.layers.len()).rev() {
            let layer = &self.layers[l];
            let x = &ws.acts[l];
            if l == 0 {
                linear::backward(layer, params, x, cur, grads, None, batch);
            } else {
                let n = layer.fan_in * batch;
                linear::backward(layer, params, x, cur, grads, Some(&mut next[..n]), batch);
                // x = dropout(f(z)): mask, then the activation's derivative.
                let mask = &ws.masks[l - 1][..n];
                dropout::backward(mask, &mut next[..n]);
                self.activation.backward(&x[..n], mask, &mut next[..n]);
                std::mem::swap(cur, next);
            }
        }
    }
}

impl Workspace {
    /// Size the buffers for `batch` (allocating only past the largest batch seen).
    fn prepare(&mut self, net: &Mlp, batch: usize) {
        self.batch = batch;
        let widest = net.sizes.iter().copied().max().unwrap_or(0) * batch;
        if self.acts.len() != net.sizes.len() {
            self.acts = vec![Vec::new(); net.sizes.len()];
            self.masks = vec![Vec::new(); net.sizes.len().saturating_sub(2)];
        }
        for (a, &s) in self.acts.iter_mut().zip(&net.sizes) {
            grow(a, s * batch);
        }
        for (m, &s) in self.masks.iter_mut().zip(&net.sizes[1..]) {
            grow(m, s * batch);
        }
        for d in &mut self.delta {
            grow(d, widest);
        }
    }

    /// The batch of the last forward pass.
    pub fn batch(&self) -> usize {
        self.batch
    }
}

fn grow(v: &mut Vec<f32>, len: usize) {
    if v.len() < len {
        v.resize(len, 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_offsets_follow_the_documented_order() {
        let net = Mlp::new(&[6, 4, 3], true, 0.0).unwrap();
        let l = net.layers();
        assert_eq!((l[0].weight, l[0].bias), (0, Some(24)));
        assert_eq!((l[1].weight, l[1].bias), (28, Some(40)));
        assert_eq!(net.n_params(), 43);
        let nb = Mlp::new(&[6, 4, 3], false, 0.0).unwrap();
        assert_eq!(nb.n_params(), 36);
        assert_ne!(net.layout_hash(), nb.layout_hash());
    }

    #[test]
    fn forward_matches_a_hand_computation() {
        // W0 = [[1, -1], [0.5, 2]], b0 = [0, -3]; W1 = [[1, 1]], b1 = [0.5].
        let net = Mlp::new(&[2, 2, 1], true, 0.0).unwrap();
        let params = [1.0, 0.5, -1.0, 2.0, 0.0, -3.0, 1.0, 1.0, 0.5];
        let mut ws = Workspace::default();
        // x = [2, 1]: z = [1, 0]; relu → [1, 0]; y = 1 + 0 + 0.5.
        // x = [0, 2]: z = [-2, 1]; relu → [0, 1]; y = 1.5.
        let y = net.forward(&params, &[2.0, 1.0, 0.0, 2.0], 2, &mut ws, Mode::Eval);
        assert_eq!(y, &[1.5, 1.5]);
    }

    #[test]
    fn tanh_forward_matches_a_hand_computation() {
        // The network above with tanh: x = [2, 1] gives z = [1, 0], tanh → [tanh 1, 0],
        // y = tanh 1 + 0.5; x = [0, 2] gives z = [-2, 1], y = tanh(-2) + tanh 1 + 0.5.
        let net = Mlp::new(&[2, 2, 1], true, 0.0).unwrap().with_activation(Activation::Tanh);
        let params = [1.0, 0.5, -1.0, 2.0, 0.0, -3.0, 1.0, 1.0, 0.5];
        let mut ws = Workspace::default();
        let y = net.forward(&params, &[2.0, 1.0, 0.0, 2.0], 2, &mut ws, Mode::Eval).to_vec();
        let t1 = 1.0f64.tanh();
        for (got, want) in y.iter().zip([t1 + 0.5, (-2.0f64).tanh() + t1 + 0.5]) {
            assert!((f64::from(*got) - want).abs() < 1e-6, "{got} {want}");
        }
        assert_eq!(net.layout_hash(), Mlp::new(&[2, 2, 1], true, 0.0).unwrap().layout_hash());
    }

    #[test]
    fn rejects_bad_shapes() {
        assert!(Mlp::new(&[3], false, 0.0).is_err());
        assert!(Mlp::new(&[3, 0, 2], false, 0.0).is_err());
        assert!(Mlp::new(&[3, 2], false, 1.0).is_err());
    }
}
