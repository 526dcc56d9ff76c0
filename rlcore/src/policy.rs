//! Behaviour policies: how an action is chosen from a network's outputs.
//!
//! - ε-greedy over action values: a uniformly random action with probability
//!   ε, else the greedy one.
//! - softmax (Boltzmann) with temperature τ: `π(a) ∝ exp(x_a / τ)`, over action
//!   values for the value-based agents or over logits for the policy agents.
//!
//! Both return the probability the behaviour policy gave the chosen action, which
//! off-policy corrections need.

use crate::nn::{argmax, softmax};
use crate::rng::Rng;
use rand::Rng as _;
use serde::{Deserialize, Serialize};

/// Which rule turns action values into an action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PolicyKind {
    /// ε-greedy.
    EpsilonGreedy,
    /// Softmax with temperature τ.
    Softmax,
}

impl std::str::FromStr for PolicyKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "epsilon-greedy" | "egreedy" | "e-greedy" => Ok(PolicyKind::EpsilonGreedy),
            "softmax" | "boltzmann" => Ok(PolicyKind::Softmax),
            _ => Err(format!("unknown policy '{s}' (expected epsilon-greedy or softmax)")),
        }
    }
}

/// ε-greedy: returns `(action, probability of that action)`.
pub fn epsilon_greedy(values: &[f32], epsilon: f32, rng: &mut Rng) -> (usize, f32) {
    let n = values.len();
    let greedy = argmax(values);
    let action = if rng.random::<f32>() < epsilon { rng.random_range(0..n) } else { greedy };
    let p_random = epsilon / n as f32;
    let prob = if action == greedy { 1.0 - epsilon + p_random } else { p_random };
    (action, prob)
}

/// Sample from `softmax(values / tau)`, using `probs` as scratch (it holds the
/// distribution afterwards); returns `(action, probability)`.
pub fn softmax_sample(values: &[f32], tau: f32, probs: &mut [f32], rng: &mut Rng) -> (usize, f32) {
    softmax(values, tau, probs);
    let action = sample_categorical(probs, rng);
    (action, probs[action])
}

/// Draw an index from a probability vector (inverse CDF; the last index
/// absorbs rounding).
pub fn sample_categorical(probs: &[f32], rng: &mut Rng) -> usize {
    let u = rng.random::<f32>();
    let mut acc = 0.0;
    for (i, &p) in probs.iter().enumerate() {
        acc += p;
        if u < acc {
            return i;
        }
    }
    probs.len() - 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epsilon_greedy_frequencies() {
        let mut rng = crate::rng::seeded(1);
        let mut counts = [0usize; 3];
        let n = 60_000;
        for _ in 0..n {
            let (a, p) = epsilon_greedy(&[0.0, 5.0, 1.0], 0.3, &mut rng);
            counts[a] += 1;
            let expect = if a == 1 { 0.8 } else { 0.1 };
            assert!((p - expect).abs() < 1e-6);
        }
        assert!((counts[1] as f64 / n as f64 - 0.8).abs() < 0.01, "{counts:?}");
        assert_eq!(epsilon_greedy(&[0.0, 5.0, 1.0], 0.0, &mut rng), (1, 1.0));
    }

    #[test]
    fn softmax_sampling_frequencies() {
        let mut rng = crate::rng::seeded(2);
        let mut probs = [0.0f32; 2];
        let mut ones = 0;
        let n = 50_000;
        for _ in 0..n {
            ones += softmax_sample(&[0.0, 2.0f32.ln()], 1.0, &mut probs, &mut rng).0;
        }
        // π(1) = 2/3.
        assert!((ones as f64 / n as f64 - 2.0 / 3.0).abs() < 0.01);
    }
}
