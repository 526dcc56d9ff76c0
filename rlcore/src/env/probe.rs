//! `probe-100`: a **test-only** environment with 100 observation values,
//! each distinct and recomputable, to check that observations larger than
//! any classic-control task's cross the actor, the transport, the replay
//! memory and the recording byte for byte. It has nothing to learn: do not
//! train on it for results.
//!
//! An episode starts with a `key` drawn from the reset stream (an integer
//! below 2²⁰, exact in `f32`). The observation after `t` steps is
//! [`probe_obs`]`(key, t)`: `obs[0] = key`, `obs[1] = t`, and every other value
//! a hash of `(key, t, j)` spread over all four bytes (magnitudes in
//! [1, 2), either sign), so a swapped byte, a shifted offset or a value of
//! another step shows. An episode terminates after `10 + key % 7` steps
//! (episodes of 10 to 16 steps), reward −1 per step; its time limit (50)
//! is never reached. Actions (4 of them) change nothing.

use rand::Rng as _;

use super::EnvId;
use super::{Env, EnvError, EnvSpec, Episode, StepOutcome, checked_state};
use crate::rng::Rng;

/// Observation values of [`Probe100`].
pub const PROBE_OBS: usize = 100;

/// The observation of an episode with `key` after `t` steps (see the module docs).
pub fn probe_obs(key: u32, t: u32, obs: &mut [f32]) {
    let obs = &mut obs[..PROBE_OBS];
    obs[0] = key as f32;
    obs[1] = t as f32;
    for (j, v) in obs.iter_mut().enumerate().skip(2) {
        let h = splitmix64((u64::from(key) << 32) | (u64::from(t) << 8) | j as u64);
        // Sign from bit 63, exponent of [1, 2), mantissa from the low bits.
        let bits = ((h >> 32) as u32 & 0x8000_0000) | 0x3f80_0000 | (h as u32 & 0x007f_ffff);
        *v = f32::from_bits(bits);
    }
}

/// Steps of the episode with `key`.
pub fn probe_length(key: u32) -> u32 {
    10 + key % 7
}

fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The test-only environment of the module docs. State `[key, t]`.
#[derive(Debug, Clone, Default)]
pub struct Probe100 {
    state: [f64; 2],
    episode: Episode,
}

impl Probe100 {
    /// Sizes and time limit.
    pub const SPEC: EnvSpec =
        EnvSpec { id: EnvId::Probe100, obs_dim: PROBE_OBS, n_actions: 4, state_dim: 2, max_episode_steps: 50 };

    /// An environment that must be reset before its first step.
    pub fn new() -> Self {
        Self::default()
    }

    fn key_and_step(&self) -> (u32, u32) {
        (self.state[0] as u32, self.state[1] as u32)
    }
}

impl Env for Probe100 {
    fn spec(&self) -> EnvSpec {
        Self::SPEC
    }

    fn reset(&mut self, rng: &mut Rng, obs: &mut [f32]) {
        let key: u32 = rng.random_range(0..1 << 20);
        self.state = [f64::from(key), 0.0];
        self.episode.start();
        probe_obs(key, 0, obs);
    }

    fn reset_to(&mut self, state: &[f64], obs: &mut [f32]) -> Result<(), EnvError> {
        let [key, t] = checked_state(state, "probe-100", "[key, t]")?;
        let whole = |x: f64| x >= 0.0 && x < f64::from(1u32 << 20) && x.fract() == 0.0;
        if !whole(key) || !whole(t) {
            return Err(EnvError::InvalidState(format!("probe-100 needs whole numbers below 2^20, got [{key}, {t}]")));
        }
        self.state = [key, t];
        self.episode.start();
        let (key, t) = self.key_and_step();
        probe_obs(key, t, obs);
        Ok(())
    }

    fn step(&mut self, action: usize, obs: &mut [f32]) -> Result<StepOutcome, EnvError> {
        self.episode.check(action, &Self::SPEC)?;
        let (key, t) = self.key_and_step();
        let t = t + 1;
        self.state[1] = f64::from(t);
        probe_obs(key, t, obs);
        Ok(self.episode.finish(-1.0, t >= probe_length(key), &Self::SPEC))
    }

    fn state(&self) -> &[f64] {
        &self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn observations_are_recomputable_and_distinct() {
        let mut env = Probe100::new();
        let mut obs = vec![0.0f32; PROBE_OBS];
        env.reset(&mut crate::rng::seeded(3), &mut obs);
        let key = obs[0] as u32;
        let mut again = vec![0.0f32; PROBE_OBS];
        for t in 1..=probe_length(key) {
            let out = env.step(t as usize % 4, &mut obs).unwrap();
            probe_obs(key, t, &mut again);
            assert_eq!(obs, again);
            assert_eq!(obs[1], t as f32);
            assert_eq!((out.reward, out.terminated, out.truncated), (-1.0, t == probe_length(key), false));
        }
        let mut bits: Vec<u32> = obs.iter().map(|v| v.to_bits()).collect();
        assert!(obs.iter().all(|v| v.is_finite()));
        bits.sort_unstable();
        bits.dedup();
        assert_eq!(bits.len(), PROBE_OBS, "every value distinct");
        assert_eq!(env.step(0, &mut obs), Err(EnvError::EpisodeOver));
    }
}
