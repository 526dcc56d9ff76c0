//! The behaviour policy with Table 1's schedule: ε-greedy with ε decayed per
//! episode once `epsilon_decay_start` episodes have passed, or softmax with
//! temperature τ.
//!
//! Two schedules from the report's future work (its section 5), each off by
//! default:
//! - τ decaying per episode (`--tau-decay F`, `--tau-min T`): after every
//!   episode `τ ← max(F·τ, τ_min)`, from the first episode on (softmax only);
//! - VDBE (`--vdbe-sigma S`, [`super::vdbe`]): ε adapted from the value
//!   differences `α·TD` of the agent's updates instead of decayed per episode
//!   (ε-greedy only; one global ε, see that module).
//!
//! The current ε and τ are what a learner broadcasts to its actors.

use super::vdbe::Vdbe;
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
    /// τ's factor per episode (1: constant).
    tau_decay: f32,
    /// The floor τ decays to.
    tau_min: f32,
    /// VDBE's rule, which then replaces ε's per-episode schedule.
    vdbe: Option<Vdbe>,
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
            tau_decay: cfg.tau_decay,
            tau_min: cfg.tau_min,
            vdbe: cfg.vdbe_sigma.map(|sigma| Vdbe::new(sigma, n_actions)),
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
    /// start episode (not with VDBE, which adapts ε after every update), and
    /// τ ← max(F·τ, τ_min) when τ decays.
    pub fn end_episode(&mut self, episode: usize) {
        if self.vdbe.is_none() && episode > self.decay_start {
            self.epsilon = (self.epsilon * self.decay).max(self.min);
        }
        if self.tau_decay < 1.0 {
            self.tau = (self.tau * self.tau_decay).max(self.tau_min);
        }
    }

    /// Whether ε adapts to value differences (VDBE): only then is
    /// [`Exploration::observe_value_difference`] worth computing for.
    pub fn adapts(&self) -> bool {
        self.vdbe.is_some()
    }

    /// An update moved a value by `value_difference` (`α·TD`): VDBE's
    /// `ε ← δ·f + (1 − δ)·ε`; nothing without VDBE.
    pub fn observe_value_difference(&mut self, value_difference: f32) {
        if let Some(v) = &self.vdbe {
            self.epsilon = v.update(self.epsilon, value_difference);
        }
    }

    /// Store ε and τ under `key`.
    pub fn save(&self, s: &mut rlcore::state::State, key: &str) {
        s.put_f64(&format!("{key}.epsilon"), f64::from(self.epsilon));
        s.put_f64(&format!("{key}.tau"), f64::from(self.tau));
    }

    /// Restore what [`Exploration::save`] stored under `key`.
    ///
    /// A checkpoint written before τ was stored keeps the configured τ,
    /// unless τ decays, whose value it then lacks.
    ///
    /// # Errors
    /// ε is missing, or τ is while τ decays.
    pub fn load(&mut self, s: &rlcore::state::State, key: &str) -> Result<(), rlcore::state::StateError> {
        self.epsilon = s.get_f64(&format!("{key}.epsilon"))? as f32;
        let tau = format!("{key}.tau");
        if s.has(&tau) || self.tau_decay < 1.0 {
            self.tau = s.get_f64(&tau)? as f32;
        }
        Ok(())
    }

    /// The current ε (ε-greedy only).
    pub fn epsilon(&self) -> Option<f32> {
        (self.kind == PolicyKind::EpsilonGreedy).then_some(self.epsilon)
    }

    /// The current τ (softmax only).
    pub fn tau(&self) -> Option<f32> {
        (self.kind == PolicyKind::Softmax).then_some(self.tau)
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

    #[test]
    fn tau_decays_per_episode_to_its_floor_by_hand() {
        let cfg = Config {
            policy: PolicyKind::Softmax,
            tau: 3.0,
            tau_decay: 0.5,
            tau_min: 0.5,
            ..Config::defaults(AlgoId::Sarsa)
        };
        let mut e = Exploration::new(&cfg, 2);
        assert_eq!((e.tau(), e.epsilon()), (Some(3.0), None));
        e.end_episode(1);
        assert_eq!(e.tau(), Some(1.5));
        e.end_episode(2);
        assert_eq!(e.tau(), Some(0.75));
        e.end_episode(3);
        assert_eq!(e.tau(), Some(0.5), "0.375 is below the floor");
        e.end_episode(4);
        assert_eq!(e.tau(), Some(0.5));
        // The decayed τ is the one acted with: at τ = 0.5 the values 0 and ln 2 give π(1) = 4/5.
        let mut rng = rlcore::rng::seeded(3);
        let n = 40_000;
        let ones: usize = (0..n).map(|_| e.select(&[0.0, 2.0f32.ln()], &mut rng)).sum();
        assert!((ones as f64 / n as f64 - 0.8).abs() < 0.01, "{ones}");
        // Without --tau-decay τ stays what it was.
        let mut constant = Exploration::new(&Config { tau_decay: 1.0, ..cfg }, 3);
        constant.end_episode(1);
        assert_eq!(constant.tau(), Some(3.0));
    }

    #[test]
    fn vdbe_adapts_epsilon_per_update_in_place_of_its_schedule() {
        let cfg = Config { vdbe_sigma: Some(0.5), epsilon_decay_start: 0, ..Config::defaults(AlgoId::Sarsa) };
        let mut e = Exploration::new(&cfg, 3);
        assert!(e.adapts());
        e.end_episode(1);
        assert_eq!(e.epsilon(), Some(0.3), "no per-episode decay with VDBE");
        // As vdbe.rs's test by hand: Δ = −0.5, σ = 0.5: ε = 0.354039.
        e.observe_value_difference(-0.5);
        assert!((e.epsilon().unwrap() - 0.354_039).abs() < 1e-6);
        let mut s = rlcore::state::State::default();
        e.save(&mut s, "x");
        let mut back = Exploration::new(&cfg, 3);
        back.load(&s, "x").unwrap();
        assert_eq!(back.epsilon(), e.epsilon());
        // Off, a value difference changes nothing.
        let mut plain = Exploration::new(&Config::defaults(AlgoId::Sarsa), 3);
        plain.observe_value_difference(-0.5);
        assert_eq!((plain.adapts(), plain.epsilon()), (false, Some(0.3)));
    }

    #[test]
    fn a_decayed_tau_is_checkpointed_and_an_old_checkpoint_still_loads() {
        let cfg = Config { policy: PolicyKind::Softmax, tau_decay: 0.5, ..Config::defaults(AlgoId::Q) };
        let mut e = Exploration::new(&cfg, 3);
        e.end_episode(1);
        let mut s = rlcore::state::State::default();
        e.save(&mut s, "x");
        let mut back = Exploration::new(&cfg, 3);
        back.load(&s, "x").unwrap();
        assert_eq!(back.tau(), Some(0.5));
        let mut old = rlcore::state::State::default();
        old.put_f64("x.epsilon", 0.3);
        assert!(back.load(&old, "x").is_err(), "a decaying τ needs its value");
        let mut constant = Exploration::new(&Config { tau_decay: 1.0, ..cfg }, 3);
        constant.load(&old, "x").unwrap();
        assert_eq!(constant.tau(), Some(1.0));
    }
}
