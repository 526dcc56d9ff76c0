//! Activation functions: the hidden layers' [`Activation`] (ReLU or tanh, in
//! place, with their backward passes), softmax with a temperature,
//! log-softmax and argmax over one vector of action values.

use serde::{Deserialize, Serialize};

/// The nonlinearity after every hidden layer (the output layer is linear).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Activation {
    /// `max(x, 0)`: the report's, and every preset's but where one says otherwise.
    #[default]
    Relu,
    /// `tanh(x)`: Stable-Baselines3's default for its actor-critic policies.
    Tanh,
}

impl Activation {
    /// Its name on the command line and in a TOML file.
    pub fn name(self) -> &'static str {
        match self {
            Activation::Relu => "relu",
            Activation::Tanh => "tanh",
        }
    }

    /// Apply it to a hidden layer's outputs in place.
    pub(crate) fn forward(self, x: &mut [f32]) {
        match self {
            Activation::Relu => relu_forward(x),
            Activation::Tanh => x.iter_mut().for_each(|v| *v = tanh(*v)),
        }
    }

    /// `dy ← dy · f'(z)` for a hidden layer whose output after dropout is `x`
    /// (`x = mask · f(z)`, with `dy` already multiplied by the mask).
    pub(crate) fn backward(self, x: &[f32], mask: &[f32], dy: &mut [f32]) {
        match self {
            // relu(z) > 0 exactly where x > 0 (or the mask, already applied, zeroed dy).
            Activation::Relu => relu_backward(x, dy),
            // tanh'(z) = 1 − tanh(z)², with tanh(z) = x / mask where the mask kept the unit.
            Activation::Tanh => {
                for ((d, &v), &m) in dy.iter_mut().zip(x).zip(mask) {
                    let t = if m == 0.0 { 0.0 } else { v / m };
                    *d *= 1.0 - t * t;
                }
            }
        }
    }
}

/// tanh as a rational function of odd degree 13 over even degree 6 on
/// [−7.9, 7.9], its value at ±7.9 outside (Eigen's `generic_fast_tanh_float`): within
/// 4·10⁻⁷ (3 ulps near ±1) of `f64::tanh`, and, unlike `f32::tanh`, written as arithmetic the
/// compiler vectorises (`f32::tanh` is a libm call per element, which made
/// a 64×64 network's step 4× slower than with ReLU).
#[inline]
pub fn tanh(x: f32) -> f32 {
    const A: [f32; 7] =
        [4.893_524_6e-3, 6.372_619_3e-4, 1.485_722_4e-5, 5.122_297e-8, -8.604_672e-11, 2.000_188e-13, -2.760_768_5e-16];
    const B: [f32; 4] = [4.893_525e-3, 2.268_434_6e-3, 1.185_347_1e-4, 1.198_258_4e-6];
    // Plain products and sums: `mul_add` is a libm call without the `fma`
    // target feature, which the portable build does not assume.
    let x = x.clamp(-7.905_311, 7.905_311);
    let x2 = x * x;
    let mut p = A[6];
    for a in A[..6].iter().rev() {
        p = p * x2 + a;
    }
    let q = ((B[3] * x2 + B[2]) * x2 + B[1]) * x2 + B[0];
    p * x / q
}

impl std::str::FromStr for Activation {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "relu" => Ok(Activation::Relu),
            "tanh" => Ok(Activation::Tanh),
            _ => Err(format!("unknown activation '{s}' (expected relu or tanh)")),
        }
    }
}

/// `x ← max(x, 0)` in place.
pub fn relu_forward(x: &mut [f32]) {
    for v in x {
        *v = v.max(0.0);
    }
}

/// `dy ← dy · 1[y > 0]`, given the ReLU's output `y`.
///
/// Written as a select with an unconditional store, so that it vectorises (a
/// conditional store compiled to a branch per element: a fifth of a small
/// DQN update's time).
pub fn relu_backward(y: &[f32], dy: &mut [f32]) {
    for (d, &v) in dy.iter_mut().zip(y) {
        *d = if v <= 0.0 { 0.0 } else { *d };
    }
}

/// `out = softmax(logits / tau)`, computed stably (max subtracted first).
pub fn softmax(logits: &[f32], tau: f32, out: &mut [f32]) {
    let max = logits.iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v));
    let mut sum = 0.0;
    for (o, &l) in out.iter_mut().zip(logits) {
        *o = ((l - max) / tau).exp();
        sum += *o;
    }
    for o in out.iter_mut() {
        *o /= sum;
    }
}

/// `out = log softmax(logits / tau)`, computed stably.
pub fn log_softmax(logits: &[f32], tau: f32, out: &mut [f32]) {
    let max = logits.iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v));
    let lse = logits.iter().map(|&l| ((l - max) / tau).exp()).sum::<f32>().ln();
    for (o, &l) in out.iter_mut().zip(logits) {
        *o = (l - max) / tau - lse;
    }
}

/// Index of the largest value (the first one on ties, as `torch.argmax`).
pub fn argmax(values: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in values.iter().enumerate().skip(1) {
        if v > values[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn softmax_is_a_distribution_and_log_softmax_matches() {
        let logits = [1.0, 2.0, -3.0];
        let (mut p, mut lp) = ([0.0; 3], [0.0; 3]);
        softmax(&logits, 0.5, &mut p);
        log_softmax(&logits, 0.5, &mut lp);
        assert!((p.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        for (a, b) in p.iter().zip(&lp) {
            assert!((a.ln() - b).abs() < 1e-5);
        }
        // Large logits do not overflow.
        softmax(&[1000.0, 0.0, 0.0], 1.0, &mut p);
        assert!((p[0] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn the_fast_tanh_is_within_4e_7_of_libm_and_saturates() {
        let mut worst = 0.0f64;
        for i in -100_000..=100_000 {
            let x = i as f32 * 1e-4; // [−10, 10]
            worst = worst.max((f64::from(tanh(x)) - f64::from(x).tanh()).abs());
        }
        assert!(worst < 4e-7, "{worst}");
        assert_eq!((tanh(0.0), tanh(30.0), tanh(-30.0)), (0.0, tanh(8.0), -tanh(8.0)));
        assert!(1.0 - tanh(30.0) < 4e-7 && tanh(-1e-3) < 0.0);
        assert!(tanh(f32::NAN).is_nan());
    }

    #[test]
    fn argmax_takes_first_of_ties() {
        assert_eq!(argmax(&[1.0, 3.0, 3.0]), 1);
        assert_eq!(argmax(&[-1.0]), 0);
    }
}
