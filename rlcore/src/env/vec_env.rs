//! A batch of environments stepped together, with auto-reset, and the
//! delegating `impl Env for Box<dyn Env>` that lets a batch mix kinds.

use super::{Env, EnvError, EnvSpec, StepOutcome};
use crate::rng::{Rng, derive_seed, seeded};

/// What one environment of a [`VecEnv`] did in the last step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct VecStep {
    /// The reward of this step.
    pub reward: f64,
    /// The episode reached a terminal state.
    pub terminated: bool,
    /// The episode hit its time limit.
    pub truncated: bool,
    /// Sum of the rewards of the episode so far, this step included; when the
    /// step ended the episode, the return of the finished episode.
    pub episode_return: f64,
    /// Steps of the episode so far, this step included; when the step ended
    /// the episode, its length.
    pub episode_length: u32,
}

impl VecStep {
    /// The episode ended with this step (and the environment was reset).
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// K environments stepped as a batch; an environment whose episode ends is
/// reset at once from its own random stream.
///
/// Environment `i` draws its start states from
/// `seeded(derive_seed(seed, "env", i))`, so a one-environment batch starts
/// the same episodes as a single environment seeded with
/// `derive_seed(seed, "env", 0)`.
///
/// ```
/// use rlcore::env::{Acrobot, VecEnv, VecStep};
/// let mut envs = VecEnv::new(vec![Acrobot::new(), Acrobot::new()], 7);
/// envs.reset_all();
/// let mut out = [VecStep::default(); 2];
/// envs.step(&[0, 2], &mut out).unwrap();
/// assert_eq!(envs.obs().len(), 2 * 6);
/// assert_eq!(out[1].reward, -1.0);
/// ```
#[derive(Debug, Clone)]
pub struct VecEnv<E: Env> {
    envs: Vec<E>,
    rngs: Vec<Rng>,
    obs_dim: usize,
    n_actions: usize,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    returns: Vec<f64>,
    lengths: Vec<u32>,
    ready: bool,
}

impl<E: Env> VecEnv<E> {
    /// A batch of `envs` whose random streams derive from `seed`. Call
    /// [`VecEnv::reset_all`] before the first step.
    ///
    /// # Panics
    /// If `envs` is empty or the environments disagree on observation length
    /// or action count.
    pub fn new(envs: Vec<E>, seed: u64) -> Self {
        assert!(!envs.is_empty(), "a VecEnv needs at least one environment");
        let obs_dim = envs[0].obs_dim();
        let n_actions = envs[0].n_actions();
        assert!(
            envs.iter().all(|e| e.obs_dim() == obs_dim && e.n_actions() == n_actions),
            "all environments of a VecEnv must have the same obs_dim and n_actions"
        );
        let k = envs.len();
        let rngs = (0..k).map(|i| seeded(derive_seed(seed, "env", i as u64))).collect();
        Self {
            envs,
            rngs,
            obs_dim,
            n_actions,
            obs: vec![0.0; k * obs_dim],
            next_obs: vec![0.0; k * obs_dim],
            returns: vec![0.0; k],
            lengths: vec![0; k],
            ready: false,
        }
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Always false: a batch has at least one environment.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Length of one observation.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Number of discrete actions.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// The environments (for inspecting their state).
    pub fn envs(&self) -> &[E] {
        &self.envs
    }

    /// Start a new episode in every environment (from each one's own
    /// stream, which continues where it was). `next_obs` is set to the
    /// start observations as well.
    pub fn reset_all(&mut self) {
        let d = self.obs_dim;
        for (i, (env, rng)) in self.envs.iter_mut().zip(&mut self.rngs).enumerate() {
            env.reset(rng, &mut self.obs[i * d..(i + 1) * d]);
        }
        self.next_obs.copy_from_slice(&self.obs);
        self.returns.fill(0.0);
        self.lengths.fill(0);
        self.ready = true;
    }

    /// K × `obs_dim` observations, row-major: what to act on next. For an
    /// environment that just finished, the first observation of its new
    /// episode.
    pub fn obs(&self) -> &[f32] {
        &self.obs
    }

    /// K × `obs_dim` successor observations of the last step, row-major: for
    /// an environment that just finished, the final observation of the
    /// finished episode (what a replay transition stores).
    pub fn next_obs(&self) -> &[f32] {
        &self.next_obs
    }

    /// Step every environment `i` with `actions[i]`, writing what happened to
    /// `out[i]`; finished environments are reset. All actions are checked
    /// before any environment moves. Does not allocate.
    ///
    /// # Errors
    /// [`EnvError::NotReset`] before [`VecEnv::reset_all`];
    /// [`EnvError::ActionOutOfRange`] for the first invalid action (nothing
    /// is stepped then).
    ///
    /// # Panics
    /// If `actions` or `out` do not have one entry per environment.
    pub fn step(&mut self, actions: &[usize], out: &mut [VecStep]) -> Result<(), EnvError> {
        let k = self.envs.len();
        assert_eq!(actions.len(), k, "one action per environment");
        assert_eq!(out.len(), k, "one output slot per environment");
        if !self.ready {
            return Err(EnvError::NotReset);
        }
        if let Some(&bad) = actions.iter().find(|&&a| a >= self.n_actions) {
            return Err(EnvError::action_out_of_range(bad, self.n_actions));
        }
        let d = self.obs_dim;
        for i in 0..k {
            let row = i * d..(i + 1) * d;
            let env = &mut self.envs[i];
            let outcome = env.step(actions[i], &mut self.next_obs[row.clone()])?;
            self.returns[i] += outcome.reward;
            self.lengths[i] += 1;
            out[i] = VecStep {
                reward: outcome.reward,
                terminated: outcome.terminated,
                truncated: outcome.truncated,
                episode_return: self.returns[i],
                episode_length: self.lengths[i],
            };
            if outcome.done() {
                env.reset(&mut self.rngs[i], &mut self.obs[row]);
                self.returns[i] = 0.0;
                self.lengths[i] = 0;
            } else {
                self.obs[row.clone()].copy_from_slice(&self.next_obs[row]);
            }
        }
        Ok(())
    }
}

impl Env for Box<dyn Env> {
    fn spec(&self) -> EnvSpec {
        (**self).spec()
    }

    fn reset(&mut self, rng: &mut Rng, obs: &mut [f32]) {
        (**self).reset(rng, obs);
    }

    fn reset_to(&mut self, state: &[f64], obs: &mut [f32]) -> Result<(), EnvError> {
        (**self).reset_to(state, obs)
    }

    fn step(&mut self, action: usize, obs: &mut [f32]) -> Result<StepOutcome, EnvError> {
        (**self).step(action, obs)
    }

    fn state(&self) -> &[f64] {
        (**self).state()
    }
}
