//! The actor role: steps a batch of environments with a behaviour policy and
//! hands every transition to a sink.
//!
//! - [`runtime`]: the actor process of a run, as wiring — joins the run from
//!   its id and index (the learner's [`protocol::RunSpec`] says the rest),
//!   builds an [`Actor`] from the spec, publishes transition batches
//!   ([`adder`]), and steps only as far as the learner's credit allows
//!   ([`credit`]).
//! - [`Actor`] (Acme's actor): the behaviour network, the behaviour policy
//!   and the weights client ([`weights_client`]); `select_actions(obs) ->
//!   (actions, probs)`.
//! - [`mod@bench`]: benchmark-only ways of taking part (random actions, or the
//!   transport alone), outside the production loop.
//! - [`EnvLoop`]: the same environments stepped standalone, with uniformly
//!   random actions (for speed checks).
//!
//! ```
//! use actor::{EnvLoop, EpisodeStats};
//! use rlcore::env::EnvId;
//! let mut lp = EnvLoop::new(EnvId::AcrobotV1, 4, 7);
//! let mut rng = rlcore::rng::seeded(7);
//! let stats: EpisodeStats = lp.run_random(2_000, &mut rng).unwrap();
//! assert_eq!(stats.env_steps, 2_000 * 4);
//! ```
#![warn(missing_docs)]

pub mod actor;
pub mod adder;
pub mod bench;
pub mod credit;
pub mod runtime;
pub mod weights_client;

pub use actor::{Actor, Choosing};

use rand::Rng as _;
use rlcore::env::EnvId;
use rlcore::env::{Env, EnvError, VecEnv, VecStep, make};
use rlcore::rng::Rng;

/// What the episodes that finished during a run added up to.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EpisodeStats {
    /// Environment steps taken (all environments).
    pub env_steps: u64,
    /// Episodes finished.
    pub episodes: u64,
    /// Sum of the finished episodes' returns.
    pub return_sum: f64,
    /// Sum of the finished episodes' lengths.
    pub length_sum: u64,
}

impl EpisodeStats {
    /// Mean return of the finished episodes (NaN if none).
    pub fn mean_return(&self) -> f64 {
        self.return_sum / self.episodes as f64
    }
}

/// K environments of one kind, stepped together with auto-reset.
pub struct EnvLoop {
    envs: VecEnv<Box<dyn Env>>,
    actions: Vec<usize>,
    out: Vec<VecStep>,
}

impl EnvLoop {
    /// `k` environments of kind `id`, environment `i` seeded from
    /// `derive_seed(seed, "env", i)`.
    pub fn new(id: EnvId, k: usize, seed: u64) -> Self {
        let mut envs = VecEnv::new((0..k).map(|_| make(id)).collect(), seed);
        envs.reset_all();
        EnvLoop { envs, actions: vec![0; k], out: vec![VecStep::default(); k] }
    }

    /// Step every environment `steps` times with actions from `policy`
    /// (given the `k × obs_dim` observations, it fills one action per
    /// environment).
    ///
    /// # Errors
    /// The policy chose an action out of range.
    pub fn run(&mut self, steps: u64, mut policy: impl FnMut(&[f32], &mut [usize])) -> Result<EpisodeStats, EnvError> {
        let mut stats = EpisodeStats::default();
        for _ in 0..steps {
            policy(self.envs.obs(), &mut self.actions);
            self.envs.step(&self.actions, &mut self.out)?;
            stats.env_steps += self.out.len() as u64;
            for s in self.out.iter().filter(|s| s.done()) {
                stats.episodes += 1;
                stats.return_sum += s.episode_return;
                stats.length_sum += u64::from(s.episode_length);
            }
        }
        Ok(stats)
    }

    /// [`EnvLoop::run`] with uniformly random actions.
    ///
    /// # Errors
    /// Never in practice (random actions are in range).
    pub fn run_random(&mut self, steps: u64, rng: &mut Rng) -> Result<EpisodeStats, EnvError> {
        let n = self.envs.n_actions();
        self.run(steps, |_, actions| actions.iter_mut().for_each(|a| *a = rng.random_range(0..n)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_acrobot_episodes_are_long_and_counted() {
        let mut lp = EnvLoop::new(EnvId::AcrobotV1, 8, 1);
        let stats = lp.run_random(5_000, &mut rlcore::rng::seeded(1)).unwrap();
        assert_eq!(stats.env_steps, 40_000);
        assert!(stats.episodes >= 40, "{stats:?}");
        // A random policy rarely swings up: most episodes run to the limit.
        assert!(stats.mean_return() < -400.0 && stats.mean_return() >= -500.0, "{stats:?}");
        assert!(stats.length_sum <= stats.env_steps);
    }

    #[test]
    fn an_out_of_range_action_is_an_error() {
        let mut lp = EnvLoop::new(EnvId::MountainCarV0, 2, 1);
        assert!(lp.run(1, |_, a| a.fill(3)).is_err());
    }
}
