//! Polyak averaging of network weights, DQN's two uses of it (each off by
//! default):
//!
//! ```text
//! --target-tau τ:  every C updates   θ⁻ ← τ θ + (1 − τ) θ⁻      (soft target; τ = 1 is DQN's hard copy)
//! --policy-ema β:  after every update θ̄ ← θ̄ + β (θ − θ̄)         (θ̄ = θ at the first update)
//! ```
//!
//! θ̄, an exponential moving average over about the last 1/β updates of the
//! online network, is the policy `--save` writes and the periodic
//! evaluation plays: a noisy last iterate of Q-learning (the greedy policy
//! of a Q-function that moves with every mini-batch) averaged out
//! (Polyak & Juditsky, 1992; the EMA of weights as in Izmailov et al.'s
//! SWA, 2018, which averages uniformly). The behaviour policy and what
//! actors receive stay the online network's.

use rlcore::state::{State, StateError};

/// `target ← τ online + (1 − τ) target`, element by element; `τ = 1` copies.
pub fn soft_update(target: &mut [f32], online: &[f32], tau: f32) {
    if tau >= 1.0 {
        target.copy_from_slice(online);
        return;
    }
    for (t, &o) in target.iter_mut().zip(online) {
        *t = tau * o + (1.0 - tau) * *t;
    }
}

/// θ̄, the exponential moving average of a network's weights.
pub struct WeightAverage {
    beta: f32,
    params: Vec<f32>,
    /// Whether θ̄ holds an average (false until the first update after a
    /// start or a re-initialisation).
    started: bool,
}

impl WeightAverage {
    /// An empty average of `n` weights with rate `beta` in (0, 1).
    pub fn new(n: usize, beta: f32) -> Self {
        WeightAverage { beta, params: vec![0.0; n], started: false }
    }

    /// Fold in the weights after an update: `θ̄ ← θ̄ + β (θ − θ̄)`, or
    /// `θ̄ ← θ` at the first.
    pub fn update(&mut self, params: &[f32]) {
        if !self.started {
            self.params.copy_from_slice(params);
            self.started = true;
            return;
        }
        let beta = self.beta;
        for (m, &p) in self.params.iter_mut().zip(params) {
            *m += beta * (p - *m);
        }
    }

    /// Forget the average (fresh weights start a new one).
    pub fn reset(&mut self) {
        self.started = false;
    }

    /// θ̄, or `None` before the first update.
    pub fn get(&self) -> Option<&[f32]> {
        self.started.then_some(&self.params[..])
    }

    /// Store θ̄ under `key` (`key.params`, `key.started`).
    pub fn save(&self, s: &mut State, key: &str) {
        s.put_f32s(&format!("{key}.params"), &self.params);
        s.put_u64(&format!("{key}.started"), u64::from(self.started));
    }

    /// Restore what [`WeightAverage::save`] stored under `key`.
    ///
    /// # Errors
    /// A part is missing or of another size.
    pub fn load(&mut self, s: &State, key: &str) -> Result<(), StateError> {
        s.get_f32s_into(&format!("{key}.params"), &mut self.params)?;
        self.started = s.get_u64(&format!("{key}.started"))? != 0;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_soft_update_moves_tau_of_the_way_and_tau_one_copies() {
        let mut t = [1.0, -2.0, 4.0];
        soft_update(&mut t, &[3.0, 2.0, 4.0], 0.25);
        assert_eq!(t, [1.5, -1.0, 4.0]); // 0.25·3 + 0.75·1, 0.25·2 − 0.75·2, 4
        soft_update(&mut t, &[7.0, 8.0, 9.0], 1.0);
        assert_eq!(t, [7.0, 8.0, 9.0]);
    }

    #[test]
    fn the_average_starts_at_the_first_weights_then_moves_beta_of_the_way() {
        let mut m = WeightAverage::new(2, 0.5);
        assert_eq!(m.get(), None);
        m.update(&[2.0, -4.0]);
        assert_eq!(m.get(), Some(&[2.0, -4.0][..]));
        m.update(&[4.0, 0.0]); // 2 + 0.5·(4 − 2), −4 + 0.5·(0 + 4)
        assert_eq!(m.get(), Some(&[3.0, -2.0][..]));
        m.update(&[3.0, 2.0]);
        assert_eq!(m.get(), Some(&[3.0, 0.0][..]));
        m.reset();
        assert_eq!(m.get(), None);
        m.update(&[9.0, 9.0]);
        assert_eq!(m.get(), Some(&[9.0, 9.0][..]), "a reset starts a new average");
    }

    #[test]
    fn a_small_beta_weighs_the_last_updates_geometrically() {
        // After θ = 0 then k updates of θ = 1, θ̄ = 1 − (1 − β)^k.
        let beta = 0.01f32;
        let mut m = WeightAverage::new(1, beta);
        m.update(&[0.0]);
        for _ in 0..100 {
            m.update(&[1.0]);
        }
        let want = 1.0 - (1.0 - f64::from(beta)).powi(100);
        assert!((f64::from(m.get().unwrap()[0]) - want).abs() < 1e-5, "{:?} vs {want}", m.get());
    }

    #[test]
    fn the_average_survives_a_checkpoint() {
        let mut m = WeightAverage::new(2, 0.1);
        let mut s = State::default();
        m.save(&mut s, "avg");
        let mut back = WeightAverage::new(2, 0.1);
        back.load(&s, "avg").unwrap();
        assert_eq!(back.get(), None);
        m.update(&[1.0, 2.0]);
        m.update(&[3.0, 4.0]);
        m.save(&mut s, "avg");
        back.load(&s, "avg").unwrap();
        assert_eq!(back.get(), m.get());
        let mut wrong = WeightAverage::new(3, 0.1);
        assert!(wrong.load(&s, "avg").is_err(), "another network's size is refused");
    }
}
