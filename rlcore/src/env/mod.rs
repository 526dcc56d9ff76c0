//! Environments: exact ports of Gymnasium's classic-control tasks, and a batch
//! of them with auto-reset.
//!
//! An [`Env`] keeps its physical state in `f64`, as Gymnasium does, and writes
//! observations as `f32`, as Gymnasium's observation space declares. Time
//! limits (Gymnasium's `TimeLimit` wrapper) are part of the environment here:
//! [`StepOutcome::truncated`] is set on the step that reaches the limit.
//!
//! ```
//! use rlcore::env::{make, Env};
//! use protocol::EnvId;
//! let mut env = make(EnvId::AcrobotV1);
//! let mut rng = rlcore::rng::seeded(0);
//! let mut obs = vec![0.0f32; env.obs_dim()];
//! env.reset(&mut rng, &mut obs);
//! let out = env.step(1, &mut obs).unwrap();
//! assert_eq!(out.reward, -1.0);
//! ```

mod acrobot;
pub mod driver;
mod mountain_car;
mod vec_env;

pub use acrobot::Acrobot;
pub use mountain_car::MountainCar;
pub use vec_env::{VecEnv, VecStep};

use crate::rng::Rng;
use protocol::EnvId;

/// What a step did besides writing the next observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// The reward of this step.
    pub reward: f64,
    /// The episode reached a terminal state (no bootstrapping past it).
    pub terminated: bool,
    /// The episode hit its time limit (the next state still has a value).
    pub truncated: bool,
}

impl StepOutcome {
    /// The episode is over, by termination or truncation.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// Why an environment refused a call.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// The action index is not one of the environment's actions.
    #[error("action {action} is out of range (this environment has actions 0..{n_actions})")]
    ActionOutOfRange {
        /// The action given.
        action: i64,
        /// How many actions there are.
        n_actions: usize,
    },
    /// `step` was called before any `reset`.
    #[error("step before reset")]
    NotReset,
    /// `step` was called after the episode ended.
    #[error("the episode has ended (terminated or truncated); reset first")]
    EpisodeOver,
    /// A state given to `reset_to` has the wrong length or a non-finite value.
    #[error("invalid state: {0}")]
    InvalidState(String),
}

/// A single environment.
pub trait Env: Send {
    /// Which environment this is.
    fn id(&self) -> EnvId;
    /// Length of an observation.
    fn obs_dim(&self) -> usize;
    /// Number of discrete actions.
    fn n_actions(&self) -> usize;
    /// Length of the physical state (Acrobot: θ1, θ2, θ̇1, θ̇2).
    fn state_dim(&self) -> usize;
    /// Steps after which an episode is truncated.
    fn max_episode_steps(&self) -> usize;
    /// Start a new episode from the environment's initial-state distribution.
    fn reset(&mut self, rng: &mut Rng, obs: &mut [f32]);
    /// Start a new episode from the given physical state, unmodified.
    fn reset_to(&mut self, state: &[f64], obs: &mut [f32]) -> Result<(), EnvError>;
    /// Apply `action`, write the next observation into `obs`.
    fn step(&mut self, action: usize, obs: &mut [f32]) -> Result<StepOutcome, EnvError>;
    /// The current physical state.
    fn state(&self) -> &[f64];
}

/// A boxed environment of the given kind.
pub fn make(id: EnvId) -> Box<dyn Env> {
    match id {
        EnvId::AcrobotV1 => Box::new(Acrobot::new()),
        EnvId::MountainCarV0 => Box::new(MountainCar::new()),
    }
}

/// Observation length and action count of an environment, without making one.
pub fn spec(id: EnvId) -> (usize, usize) {
    match id {
        EnvId::AcrobotV1 => (Acrobot::OBS_DIM, Acrobot::N_ACTIONS),
        EnvId::MountainCarV0 => (MountainCar::OBS_DIM, MountainCar::N_ACTIONS),
    }
}
