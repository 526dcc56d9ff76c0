//! Value-Difference Based Exploration (VDBE; Tokic, 2010, "Adaptive
//! ε-greedy exploration in reinforcement learning based on value
//! differences"): ε follows how much the value estimates still change.
//!
//! After every update with TD error `TD` and step size `α` the value of the
//! updated pair moved by `Δ = α·TD` (exactly, in the tabular case of the
//! paper), and
//!
//! ```text
//! f(Δ, σ) = (1 − e^{−|Δ|/σ}) / (1 + e^{−|Δ|/σ})     (= tanh(|Δ| / 2σ), in [0, 1))
//! ε ← δ · f(Δ, σ) + (1 − δ) · ε                        δ = 1/|A|
//! ```
//!
//! σ > 0 is the inverse sensitivity: the smaller σ, the smaller a value
//! difference that already pushes ε towards 1. Large differences (a value
//! function still far off) mean exploring, small ones (converged estimates)
//! mean exploiting. δ = 1/|A| is the paper's choice.
//!
//! # Adaptation to continuous states
//! The paper keeps one ε per (discrete) state. Acrobot's states are
//! continuous and the value function is a network, so there is no table to
//! keep ε in: this implementation keeps **one global ε**, updated after
//! every gradient step, which is the usual adaptation of VDBE to function
//! approximation. Its `α` is the network's current learning rate (Adam's
//! step size, decayed by γ_α), so `α·TD` is the step a plain SGD update
//! would move `Q(s, a)` by: σ is on the scale of those steps (about
//! `1e-4 · |TD|` with Table 1's α), not of the TD errors themselves. A DQN
//! update fits a mini-batch: its `TD` is the mean absolute TD error of the
//! batch, one ε update per gradient step.
//!
//! A value difference that is not a number (a diverged network) leaves ε
//! as it is rather than making it NaN.

/// The VDBE rule: σ and δ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vdbe {
    /// σ, the inverse sensitivity.
    sigma: f32,
    /// δ, the weight of the newest value difference (1/|A|).
    delta: f32,
}

impl Vdbe {
    /// The rule with inverse sensitivity `sigma` for `n_actions` actions
    /// (δ = 1/|A|).
    pub fn new(sigma: f32, n_actions: usize) -> Self {
        Vdbe { sigma, delta: 1.0 / n_actions.max(1) as f32 }
    }

    /// `f(Δ, σ) = (1 − e^{−|Δ|/σ}) / (1 + e^{−|Δ|/σ})`.
    pub fn f(&self, value_difference: f32) -> f32 {
        let e = (-value_difference.abs() / self.sigma).exp();
        (1.0 - e) / (1.0 + e)
    }

    /// `ε ← δ·f(Δ, σ) + (1 − δ)·ε` for the value difference `Δ = α·TD`; ε
    /// unchanged when `Δ` is NaN.
    pub fn update(&self, epsilon: f32, value_difference: f32) -> f32 {
        if value_difference.is_nan() {
            return epsilon;
        }
        self.delta * self.f(value_difference) + (1.0 - self.delta) * epsilon
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_update_by_hand() {
        // σ = 0.5, |A| = 3: δ = 1/3. Δ = α·TD = 0.01 · (−50) = −0.5, |Δ|/σ = 1:
        // f = (1 − e^−1)/(1 + e^−1) = 0.632121/1.367879 = 0.462117.
        let v = Vdbe::new(0.5, 3);
        let f = v.f(0.01 * -50.0);
        assert!((f - 0.462_117).abs() < 1e-6, "{f}");
        // ε = 0.3 → 0.462117/3 + 0.3·2/3 = 0.154039 + 0.2 = 0.354039.
        let eps = v.update(0.3, 0.01 * -50.0);
        assert!((eps - 0.354_039).abs() < 1e-6, "{eps}");
        // No value difference pulls ε towards 0 by a third each update.
        assert!((v.update(0.3, 0.0) - 0.2).abs() < 1e-7);
        // A huge one pushes it towards 1, never past.
        let mut e = 0.0;
        for _ in 0..200 {
            e = v.update(e, 1e9);
        }
        assert!((e - 1.0).abs() < 1e-5 && e <= 1.0, "{e}");
        assert_eq!(v.f(f32::INFINITY), 1.0);
        // f is tanh(|Δ|/2σ), even in Δ.
        assert!((v.f(0.3) - (0.3f32 / 1.0).tanh()).abs() < 1e-6);
        assert_eq!(v.f(0.3), v.f(-0.3));
    }

    #[test]
    fn a_nan_value_difference_leaves_epsilon_alone() {
        let v = Vdbe::new(1.0, 3);
        assert_eq!(v.update(0.25, f32::NAN), 0.25);
    }

    #[test]
    fn delta_is_one_over_the_action_count() {
        // f(Δ) with |Δ|/σ = ln 3: e = 1/3, f = (2/3)/(4/3) = 1/2.
        let v = Vdbe::new(1.0, 2);
        let d = 3f32.ln();
        assert!((v.f(d) - 0.5).abs() < 1e-6);
        // |A| = 2: ε ← ½·½ + ½·0 = ¼.
        assert!((v.update(0.0, d) - 0.25).abs() < 1e-6);
    }
}
