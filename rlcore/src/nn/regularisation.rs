//! L1 and L2 weight regularisation: the gradient of a penalty on the
//! weights (never the biases) added to a loss's gradient before the
//! optimiser's step.
//!
//! For a network's weights `w` (every entry of every layer's `W_l`, see the
//! [parameter layout](super)) the penalty and the term it adds to `∂L/∂w` are
//!
//! ```text
//! L2:  (C₂/2)·Σ w²    ∂/∂w = C₂·w        (PyTorch's `weight_decay = C₂` in Adam)
//! L1:   C₁·Σ |w|      ∂/∂w = C₁·sign(w)  (sign(0) = 0, the subgradient 0)
//! ```
//!
//! Both may be on at once (the elastic net). The terms are added to the
//! gradient itself, so Adam's moments see them (L2 regularisation, not
//! AdamW's decoupled decay), and gradient-norm clipping, which Adam applies
//! to the gradient it is given, clips the sum.

use super::Mlp;

/// The coefficients `C₁` and `C₂` of a weight penalty; 0 is off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeightPenalty {
    /// `C₁`, the L1 coefficient.
    pub l1: f32,
    /// `C₂`, the L2 coefficient.
    pub l2: f32,
}

impl WeightPenalty {
    /// The penalty of these coefficients, `None` (nothing to add) when
    /// neither is given.
    pub fn new(l1: Option<f32>, l2: Option<f32>) -> Option<Self> {
        (l1.is_some() || l2.is_some()).then(|| WeightPenalty { l1: l1.unwrap_or(0.0), l2: l2.unwrap_or(0.0) })
    }

    /// `grads[w] += C₂·w + C₁·sign(w)` for every weight `w` of `net` in
    /// `params`; biases are left as they are.
    pub fn add_gradient(&self, net: &Mlp, params: &[f32], grads: &mut [f32]) {
        let WeightPenalty { l1, l2 } = *self;
        for l in net.layers() {
            let range = l.weight..l.weight + l.fan_in * l.fan_out;
            for (g, &w) in grads[range.clone()].iter_mut().zip(&params[range]) {
                let sign = if w > 0.0 {
                    1.0
                } else if w < 0.0 {
                    -1.0
                } else {
                    0.0
                };
                *g += l2 * w + l1 * sign;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The terms worked by hand on a network `[2, 2, 1]` with biases:
    /// weights get `C₂·w + C₁·sign(w)`, biases nothing.
    #[test]
    fn the_penalty_adds_its_gradient_to_the_weights_only() {
        let net = Mlp::new(&[2, 2, 1], true, 0.0).unwrap();
        // W0 (4 values) at 0, b0 at 4..6, W1 (2 values) at 6..8, b1 at 8.
        let params = [0.5f32, -2.0, 0.0, 1.0, 3.0, -3.0, -0.25, 4.0, 7.0];
        let g0 = [0.1f32, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9];
        let mut grads = g0;
        WeightPenalty::new(Some(0.01), Some(0.1)).unwrap().add_gradient(&net, &params, &mut grads);
        let expect = [
            0.1 + 0.1 * 0.5 + 0.01,
            0.2 + 0.1 * -2.0 - 0.01,
            0.3, // w = 0: L2's term is 0, L1's subgradient 0
            0.4 + 0.1 * 1.0 + 0.01,
            0.5, // biases untouched
            0.6,
            0.7 + 0.1 * -0.25 - 0.01,
            0.8 + 0.1 * 4.0 + 0.01,
            0.9,
        ];
        for (i, (g, e)) in grads.iter().zip(expect).enumerate() {
            assert!((g - e).abs() < 1e-7, "parameter {i}: {g} against {e}");
        }
        // L2 alone is PyTorch's weight decay: g + C₂·w exactly.
        let mut grads = g0;
        WeightPenalty::new(None, Some(0.1)).unwrap().add_gradient(&net, &params, &mut grads);
        assert_eq!(grads[1], 0.2 + 0.1 * -2.0);
        assert_eq!(grads[4], 0.5);
        assert_eq!(WeightPenalty::new(None, None), None, "neither given: nothing to add");
    }
}
