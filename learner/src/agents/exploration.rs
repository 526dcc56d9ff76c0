//! The behaviour policy with Table 1's schedule: ε-greedy with ε decayed per
//! episode once `epsilon_decay_start` episodes have passed, or softmax with
//! temperature τ.

use crate::config::Config;
use rlcore::policy::{PolicyKind, epsilon_greedy, softmax_sample};
use rlcore::rng::Rng;

/// Chooses actions from action values (or logits) and keeps ε's schedule.
#[derive(Debug, Clone)]
pub struct Exploration {
    kind: PolicyKind,
    epsilon: f32,
    decay: f32,
    decay_start: usize,
    /// The floor ε decays to (`epsilon_min`; 0 by default).
    min: f32,
    tau: f32,
    probs: Vec<f32>,
}

impl Exploration {
    /// The configured policy for `n_actions` actions.
    pub fn new(cfg: &Config, n_actions: usize) -> Self {
        Exploration {
            kind: cfg.policy,
            epsilon: cfg.epsilon,
            decay: cfg.epsilon_decay,
            decay_start: cfg.epsilon_decay_start,
            min: cfg.epsilon_min,
            tau: cfg.tau,
            probs: vec![0.0; n_actions],
        }
    }

    /// The behaviour policy's action for these values.
    pub fn select(&mut self, values: &[f32], rng: &mut Rng) -> usize {
        match self.kind {
            PolicyKind::EpsilonGreedy => epsilon_greedy(values, self.epsilon, rng).0,
            PolicyKind::Softmax => softmax_sample(values, self.tau, &mut self.probs, rng).0,
        }
    }

    /// Episode `episode` (1-based) ended: ε ← max(γ_ε·ε, ε_min) past the
    /// start episode.
    pub fn end_episode(&mut self, episode: usize) {
        if episode > self.decay_start {
            self.epsilon = (self.epsilon * self.decay).max(self.min);
        }
    }

    /// Store ε under `key`.
    pub fn save(&self, s: &mut rlcore::state::State, key: &str) {
        s.put_f64(&format!("{key}.epsilon"), f64::from(self.epsilon));
    }

    /// Restore what [`Exploration::save`] stored under `key`.
    ///
    /// # Errors
    /// It is missing.
    pub fn load(&mut self, s: &rlcore::state::State, key: &str) -> Result<(), rlcore::state::StateError> {
        self.epsilon = s.get_f64(&format!("{key}.epsilon"))? as f32;
        Ok(())
    }

    /// The current ε (ε-greedy only).
    pub fn epsilon(&self) -> Option<f32> {
        (self.kind == PolicyKind::EpsilonGreedy).then_some(self.epsilon)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::AlgoId;

    #[test]
    fn epsilon_decays_only_after_the_start_episode() {
        let mut e = Exploration::new(&Config::defaults(AlgoId::Dqn), 3);
        for ep in 1..=400 {
            e.end_episode(ep);
        }
        assert_eq!(e.epsilon(), Some(0.3));
        e.end_episode(401);
        assert!((e.epsilon().unwrap() - 0.3 * 0.995).abs() < 1e-7);
        let soft = Exploration::new(&Config::defaults(AlgoId::TdA2c), 3);
        assert_eq!(soft.epsilon(), None);
    }

    #[test]
    fn epsilon_decays_to_its_floor_and_no_lower() {
        let cfg = Config {
            epsilon: 1.0,
            epsilon_decay: 0.5,
            epsilon_decay_start: 0,
            epsilon_min: 0.07,
            ..Config::defaults(AlgoId::Dqn)
        };
        let mut e = Exploration::new(&cfg, 3);
        e.end_episode(1);
        assert_eq!(e.epsilon(), Some(0.5));
        for ep in 2..10 {
            e.end_episode(ep);
        }
        assert_eq!(e.epsilon(), Some(0.07));
    }
}
