//! Adam (Kingma & Ba, 2015) with PyTorch's defaults and arithmetic, plus
//! gradient-norm clipping and a multiplicative learning-rate decay.
//!
//! The update is PyTorch's `torch.optim.Adam` (no weight decay, no AMSGrad):
//!
//! ```text
//! m ← β1·m + (1−β1)·g          v ← β2·v + (1−β2)·g²
//! θ ← θ − (lr / (1−β1ᵗ)) · m / (√v / √(1−β2ᵗ) + ε)
//! ```
//!
//! with `lr = 1e-3, β1 = 0.9, β2 = 0.999, ε = 1e-8` by default.

use serde::{Deserialize, Serialize};

/// Adam's hyperparameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AdamConfig {
    /// Learning rate α.
    pub lr: f32,
    /// Decay of the first moment.
    pub beta1: f32,
    /// Decay of the second moment.
    pub beta2: f32,
    /// Term added to the denominator.
    pub eps: f32,
    /// Clip the global gradient norm to this before each step (`clip_grad_norm_`).
    pub max_grad_norm: Option<f32>,
}

impl Default for AdamConfig {
    fn default() -> Self {
        AdamConfig { lr: 1e-3, beta1: 0.9, beta2: 0.999, eps: 1e-8, max_grad_norm: None }
    }
}

/// The optimiser state for one flat parameter buffer.
#[derive(Debug, Clone)]
pub struct Adam {
    config: AdamConfig,
    lr: f32,
    m: Vec<f32>,
    v: Vec<f32>,
    t: u64,
}

impl Adam {
    /// An optimiser for `n_params` parameters.
    pub fn new(n_params: usize, config: AdamConfig) -> Self {
        Adam { config, lr: config.lr, m: vec![0.0; n_params], v: vec![0.0; n_params], t: 0 }
    }

    /// One update of `params` with `grads` (clipped in place first when
    /// `max_grad_norm` is set). Returns the gradient norm before clipping when
    /// clipping is on, else 0.
    pub fn step(&mut self, params: &mut [f32], grads: &mut [f32]) -> f32 {
        let norm = match self.config.max_grad_norm {
            Some(max) => clip_grad_norm(grads, max),
            None => 0.0,
        };
        self.t += 1;
        let (b1, b2) = (self.config.beta1, self.config.beta2);
        // Scalars in f64, as PyTorch computes them in Python floats.
        let bc1 = 1.0 - f64::from(b1).powf(self.t as f64);
        let bc2 = 1.0 - f64::from(b2).powf(self.t as f64);
        let step_size = (f64::from(self.lr) / bc1) as f32;
        let bc2_sqrt = bc2.sqrt() as f32;
        let moments = Moments { b1, b2, step_size, bc2_sqrt, eps: self.config.eps };
        moments.apply(params, grads, &mut self.m, &mut self.v);
        norm
    }

    /// The current learning rate.
    pub fn lr(&self) -> f32 {
        self.lr
    }

    /// Multiply the learning rate by `factor` (PyTorch's `ExponentialLR.step()`).
    pub fn decay_lr(&mut self, factor: f32) {
        self.lr *= factor;
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.t
    }

    /// Learning rate, first and second moments, steps (for checkpoints).
    pub fn parts(&self) -> (f32, &[f32], &[f32], u64) {
        (self.lr, &self.m, &self.v, self.t)
    }

    /// Set the learning rate and step count; the moments to fill (for
    /// restoring a checkpoint).
    pub fn moments_mut(&mut self, lr: f32, t: u64) -> (&mut [f32], &mut [f32]) {
        (self.lr, self.t) = (lr, t);
        (&mut self.m, &mut self.v)
    }

    /// Forget the moments and the step count, and restore the initial
    /// learning rate (used when the weights are re-initialised).
    pub fn reset(&mut self) {
        self.m.fill(0.0);
        self.v.fill(0.0);
        self.t = 0;
        self.lr = self.config.lr;
    }
}

/// The scalars of one Adam step.
#[derive(Clone, Copy)]
struct Moments {
    b1: f32,
    b2: f32,
    step_size: f32,
    bc2_sqrt: f32,
    eps: f32,
}

impl Moments {
    /// The element-wise update, compiled for AVX2 where the CPU has it (the
    /// arithmetic is the same on every path: no fused operations).
    fn apply(self, params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked above).
            unsafe { self.apply_avx2(params, grads, m, v) };
            return;
        }
        self.apply_portable(params, grads, m, v);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn apply_avx2(self, params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32]) {
        self.apply_portable(params, grads, m, v);
    }

    #[inline(always)]
    fn apply_portable(self, params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32]) {
        let n = params.len();
        let (grads, m, v) = (&grads[..n], &mut m[..n], &mut v[..n]);
        let Moments { b1, b2, step_size, bc2_sqrt, eps } = self;
        for i in 0..n {
            let g = grads[i];
            m[i] = b1 * m[i] + (1.0 - b1) * g;
            v[i] = b2 * v[i] + (1.0 - b2) * g * g;
            let denom = v[i].sqrt() / bc2_sqrt + eps;
            params[i] -= step_size * m[i] / denom;
        }
    }
}

/// Scale `grads` so their L2 norm is at most `max_norm` (as
/// `torch.nn.utils.clip_grad_norm_`); returns the norm before scaling.
pub fn clip_grad_norm(grads: &mut [f32], max_norm: f32) -> f32 {
    let norm = grads.iter().map(|&g| f64::from(g) * f64::from(g)).sum::<f64>().sqrt() as f32;
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for g in grads.iter_mut() {
            *g *= coef;
        }
    }
    norm
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two steps worked by hand from the formulas above (what
    /// `torch.optim.Adam([p], lr=0.1)` prints for p=[1, -2], grads [0.5, -0.1]
    /// then [0.2, 0.3]).
    #[test]
    fn matches_a_hand_worked_step() {
        let mut p = [1.0f32, -2.0];
        let mut opt = Adam::new(2, AdamConfig { lr: 0.1, ..AdamConfig::default() });
        opt.step(&mut p, &mut [0.5, -0.1]);
        // t=1: m = 0.1 g, v = 0.001 g², m̂ = g, v̂ = g² → θ −= 0.1·g/(|g|+ε).
        assert!((p[0] - 0.9).abs() < 1e-6, "{p:?}");
        assert!((p[1] - -1.9).abs() < 1e-6, "{p:?}");
        opt.step(&mut p, &mut [0.2, 0.3]);
        // t=2, first coordinate: m = 0.9·0.05 + 0.1·0.2 = 0.065; v = 0.999·0.00025 + 0.001·0.04
        // = 0.00028975; m̂ = 0.065/0.19; √v̂ = √(0.00028975/0.001999).
        let m_hat = 0.065f64 / 0.19;
        let v_hat = (0.00028975f64 / (1.0 - 0.999f64 * 0.999)).sqrt();
        let expect0 = 0.9 - 0.1 * m_hat / (v_hat + 1e-8);
        assert!((f64::from(p[0]) - expect0).abs() < 1e-6, "{} vs {expect0}", p[0]);
        // Second coordinate: m = 0.9·(−0.01) + 0.1·0.3 = 0.021; v = 0.999·0.00001 + 0.001·0.09.
        let m_hat = 0.021f64 / 0.19;
        let v_hat = ((0.999 * 0.00001 + 0.001 * 0.09) / (1.0 - 0.999f64 * 0.999)).sqrt();
        let expect1 = -1.9 - 0.1 * m_hat / (v_hat + 1e-8);
        assert!((f64::from(p[1]) - expect1).abs() < 1e-6, "{} vs {expect1}", p[1]);
        assert_eq!(opt.steps(), 2);
    }

    #[test]
    fn clipping_scales_to_the_max_norm_and_leaves_small_gradients() {
        let mut g = [3.0f32, 4.0];
        assert!((clip_grad_norm(&mut g, 1.0) - 5.0).abs() < 1e-6);
        assert!((g[0] - 0.6).abs() < 1e-5 && (g[1] - 0.8).abs() < 1e-5);
        let mut small = [0.1f32, 0.1];
        clip_grad_norm(&mut small, 1.0);
        assert_eq!(small, [0.1, 0.1]);
    }

    #[test]
    fn lr_decay_and_reset() {
        let mut opt = Adam::new(1, AdamConfig { lr: 1e-3, ..AdamConfig::default() });
        opt.decay_lr(0.5);
        assert!((opt.lr() - 5e-4).abs() < 1e-9);
        opt.step(&mut [0.0], &mut [1.0]);
        opt.reset();
        assert_eq!((opt.lr(), opt.steps()), (1e-3, 0));
    }
}
