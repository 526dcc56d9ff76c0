//! Environments: exact ports of Gymnasium's classic-control tasks, and a batch
//! of them with auto-reset.
//!
//! An [`Env`] keeps its physical state in `f64`, as Gymnasium does, and writes
//! observations as `f32`, as Gymnasium's observation space declares. Time
//! limits (Gymnasium's `TimeLimit` wrapper) are part of the environment here:
//! [`StepOutcome::truncated`] is set on the step that reaches the limit.
//!
//! ```
//! use rlcore::env::{make, Env, EnvId};
//! let mut env = make(EnvId::AcrobotV1);
//! let mut rng = rlcore::rng::seeded(0);
//! let mut obs = vec![0.0f32; env.obs_dim()];
//! env.reset(&mut rng, &mut obs);
//! let out = env.step(1, &mut obs).unwrap();
//! assert_eq!(out.reward, -1.0);
//! ```

mod acrobot;
mod cart_pole;
mod id;
mod mountain_car;
pub mod probe;
mod vec_env;

pub use acrobot::Acrobot;
pub use cart_pole::CartPole;
pub use id::{EnvId, UnknownEnv};
pub use mountain_car::MountainCar;
pub use probe::Probe100;
pub use vec_env::{VecEnv, VecStep};

use crate::rng::Rng;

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
        action: u64,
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

/// What stays fixed for an environment kind: its sizes and its time limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EnvSpec {
    /// Which environment this is.
    pub id: EnvId,
    /// Length of an observation.
    pub obs_dim: usize,
    /// Number of discrete actions.
    pub n_actions: usize,
    /// Length of the physical state (Acrobot: θ1, θ2, θ̇1, θ̇2).
    pub state_dim: usize,
    /// Steps after which an episode is truncated.
    pub max_episode_steps: usize,
}

impl EnvSpec {
    /// The spec of environment `id`, without making one.
    pub fn of(id: EnvId) -> Self {
        match id {
            EnvId::AcrobotV1 => Acrobot::SPEC,
            EnvId::MountainCarV0 => MountainCar::SPEC,
            EnvId::CartPoleV1 => CartPole::SPEC,
            EnvId::Probe100 => Probe100::SPEC,
        }
    }
}

/// A single environment.
pub trait Env: Send {
    /// Sizes and time limit of this environment.
    fn spec(&self) -> EnvSpec;
    /// Start a new episode from the environment's initial-state distribution.
    fn reset(&mut self, rng: &mut Rng, obs: &mut [f32]);
    /// Start a new episode from the given physical state, unmodified.
    fn reset_to(&mut self, state: &[f64], obs: &mut [f32]) -> Result<(), EnvError>;
    /// Apply `action`, write the next observation into `obs`.
    fn step(&mut self, action: usize, obs: &mut [f32]) -> Result<StepOutcome, EnvError>;
    /// The current physical state.
    fn state(&self) -> &[f64];

    /// Which environment this is.
    fn id(&self) -> EnvId {
        self.spec().id
    }
    /// Length of an observation.
    fn obs_dim(&self) -> usize {
        self.spec().obs_dim
    }
    /// Number of discrete actions.
    fn n_actions(&self) -> usize {
        self.spec().n_actions
    }
    /// Length of the physical state (Acrobot: θ1, θ2, θ̇1, θ̇2).
    fn state_dim(&self) -> usize {
        self.spec().state_dim
    }
    /// Steps after which an episode is truncated.
    fn max_episode_steps(&self) -> usize {
        self.spec().max_episode_steps
    }
}

/// A boxed environment of the given kind.
pub fn make(id: EnvId) -> Box<dyn Env> {
    match id {
        EnvId::AcrobotV1 => Box::new(Acrobot::new()),
        EnvId::MountainCarV0 => Box::new(MountainCar::new()),
        EnvId::CartPoleV1 => Box::new(CartPole::new()),
        EnvId::Probe100 => Box::new(Probe100::new()),
    }
}

/// Observation length and action count of an environment, without making one.
pub fn spec(id: EnvId) -> (usize, usize) {
    let spec = EnvSpec::of(id);
    (spec.obs_dim, spec.n_actions)
}

impl EnvError {
    /// [`EnvError::ActionOutOfRange`] for `action`.
    fn action_out_of_range(action: usize, n_actions: usize) -> Self {
        Self::ActionOutOfRange { action: action as u64, n_actions }
    }
}

/// `state` as an array of `N` finite values, for `reset_to`; the errors
/// name environment `env` and the state's `layout`.
fn checked_state<const N: usize>(state: &[f64], env: &str, layout: &str) -> Result<[f64; N], EnvError> {
    let state: [f64; N] = state
        .try_into()
        .map_err(|_| EnvError::InvalidState(format!("{env} needs {N} values {layout}, got {}", state.len())))?;
    match state.iter().find(|x| !x.is_finite()) {
        Some(bad) => Err(EnvError::InvalidState(format!("{env} state values must be finite, got {bad}"))),
        None => Ok(state),
    }
}

/// Python's `min(max(x, lo), hi)`, as Gymnasium clips (NaN passes through).
#[inline(always)]
fn clip(x: f64, lo: f64, hi: f64) -> f64 {
    let x = if lo > x { lo } else { x };
    if hi < x { hi } else { x }
}

/// Where an environment is in its episode: the checks before every step
/// (reset first, not past the end, a valid action) and the step count that
/// truncates at the time limit.
#[derive(Debug, Clone, Default)]
struct Episode {
    steps: usize,
    started: bool,
    over: bool,
}

impl Episode {
    /// A new episode begins (by `reset` or `reset_to`).
    fn start(&mut self) {
        *self = Self { steps: 0, started: true, over: false };
    }

    /// Whether `action` may be taken now, in an environment of `spec`.
    #[inline(always)]
    fn check(&self, action: usize, spec: &EnvSpec) -> Result<(), EnvError> {
        if !self.started {
            Err(EnvError::NotReset)
        } else if self.over {
            Err(EnvError::EpisodeOver)
        } else if action >= spec.n_actions {
            Err(EnvError::action_out_of_range(action, spec.n_actions))
        } else {
            Ok(())
        }
    }

    /// Count a step that earned `reward`; truncated on reaching the limit.
    #[inline(always)]
    fn finish(&mut self, reward: f64, terminated: bool, spec: &EnvSpec) -> StepOutcome {
        self.steps += 1;
        let truncated = self.steps >= spec.max_episode_steps;
        self.over = terminated || truncated;
        StepOutcome { reward, terminated, truncated }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_clips_and_passes_nan() {
        assert_eq!(clip(100.0, -2.0, 3.0), 3.0);
        assert_eq!(clip(-100.0, -2.0, 3.0), -2.0);
        assert_eq!(clip(1.5, -2.0, 3.0), 1.5);
        assert!(clip(f64::NAN, -2.0, 3.0).is_nan());
    }

    #[test]
    fn checked_state_names_the_problem() {
        let got = checked_state::<2>(&[1.0], "Car", "[x, v]");
        assert_eq!(got, Err(EnvError::InvalidState("Car needs 2 values [x, v], got 1".into())));
        let got = checked_state::<2>(&[1.0, f64::NAN], "Car", "[x, v]");
        assert_eq!(got, Err(EnvError::InvalidState("Car state values must be finite, got NaN".into())));
        assert_eq!(checked_state::<2>(&[1.0, -0.0], "Car", "[x, v]"), Ok([1.0, -0.0]));
    }

    #[test]
    fn specs_agree_with_the_environments() {
        for &id in EnvId::ALL {
            let env = make(id);
            assert_eq!(env.spec(), EnvSpec::of(id));
            assert_eq!(env.id(), id);
            assert_eq!(spec(id), (env.obs_dim(), env.n_actions()));
            assert_eq!(env.state().len(), env.state_dim());
        }
    }
}
