//! MountainCar-v0: an exact `f64` port of Gymnasium 1.x
//! `gymnasium/envs/classic_control/mountain_car.py`, with the `TimeLimit`
//! wrapper's 200-step truncation.

use rand::Rng as _;

use super::{Env, EnvError, StepOutcome};
use crate::rng::Rng;
use protocol::EnvId;

const MIN_POSITION: f64 = -1.2;
const MAX_POSITION: f64 = 0.6;
const MAX_SPEED: f64 = 0.07;
const GOAL_POSITION: f64 = 0.5;
const GOAL_VELOCITY: f64 = 0.0;
const FORCE: f64 = 0.001;
const GRAVITY: f64 = 0.0025;
/// Steps after which `TimeLimit` truncates.
const MAX_EPISODE_STEPS: u32 = 200;
/// Start positions are drawn from U(`RESET_LOW`, `RESET_HIGH`), velocity 0.
const RESET_LOW: f64 = -0.6;
const RESET_HIGH: f64 = -0.4;

/// An under-powered car in a valley (Moore, 1990), as Gymnasium's
/// `MountainCar-v0`.
///
/// State and observation `[position, velocity]`; actions 0, 1, 2 push left,
/// not at all, right. Reward −1 on every step, the terminal one included;
/// terminated at `position >= 0.5` with `velocity >= 0`; truncated on the
/// 200th step.
#[derive(Debug, Clone)]
pub struct MountainCar {
    state: [f64; 2],
    steps: u32,
    started: bool,
    over: bool,
}

impl Default for MountainCar {
    fn default() -> Self {
        Self::new()
    }
}

/// Python's `min(max(x, lo), hi)` (NaN passes through).
#[inline(always)]
fn clip(x: f64, lo: f64, hi: f64) -> f64 {
    let x = if lo > x { lo } else { x };
    if hi < x { hi } else { x }
}

impl MountainCar {
    /// Length of an observation.
    pub const OBS_DIM: usize = 2;
    /// Number of discrete actions.
    pub const N_ACTIONS: usize = 3;
    /// Length of the physical state.
    pub const STATE_DIM: usize = 2;

    /// An environment that must be reset before its first step.
    pub fn new() -> Self {
        Self { state: [0.0; 2], steps: 0, started: false, over: false }
    }

    fn start(&mut self, state: [f64; 2], obs: &mut [f32]) {
        self.state = state;
        self.steps = 0;
        self.started = true;
        self.over = false;
        write_obs(&self.state, obs);
    }
}

#[inline(always)]
fn write_obs(s: &[f64; 2], obs: &mut [f32]) {
    let obs = &mut obs[..MountainCar::OBS_DIM];
    obs[0] = s[0] as f32;
    obs[1] = s[1] as f32;
}

impl Env for MountainCar {
    fn id(&self) -> EnvId {
        EnvId::MountainCarV0
    }

    fn obs_dim(&self) -> usize {
        Self::OBS_DIM
    }

    fn n_actions(&self) -> usize {
        Self::N_ACTIONS
    }

    fn state_dim(&self) -> usize {
        Self::STATE_DIM
    }

    fn max_episode_steps(&self) -> usize {
        MAX_EPISODE_STEPS as usize
    }

    /// Position from U(−0.6, −0.4) (kept in `f64`), velocity 0.
    fn reset(&mut self, rng: &mut Rng, obs: &mut [f32]) {
        let position = rng.random_range(RESET_LOW..RESET_HIGH);
        self.start([position, 0.0], obs);
    }

    fn reset_to(&mut self, state: &[f64], obs: &mut [f32]) -> Result<(), EnvError> {
        let state: [f64; 2] = state.try_into().map_err(|_| {
            EnvError::InvalidState(format!("MountainCar needs 2 values [position, velocity], got {}", state.len()))
        })?;
        if let Some(bad) = state.iter().find(|x| !x.is_finite()) {
            return Err(EnvError::InvalidState(format!("MountainCar state values must be finite, got {bad}")));
        }
        self.start(state, obs);
        Ok(())
    }

    fn step(&mut self, action: usize, obs: &mut [f32]) -> Result<StepOutcome, EnvError> {
        if !self.started {
            return Err(EnvError::NotReset);
        }
        if self.over {
            return Err(EnvError::EpisodeOver);
        }
        if action >= Self::N_ACTIONS {
            return Err(EnvError::ActionOutOfRange {
                action: i64::try_from(action).unwrap_or(i64::MAX),
                n_actions: Self::N_ACTIONS,
            });
        }
        let [mut position, mut velocity] = self.state;
        // The push and gravity terms are summed before being added.
        velocity += (action as f64 - 1.0) * FORCE + (3.0 * position).cos() * (-GRAVITY);
        velocity = clip(velocity, -MAX_SPEED, MAX_SPEED);
        position += velocity;
        position = clip(position, MIN_POSITION, MAX_POSITION);
        if position == MIN_POSITION && velocity < 0.0 {
            velocity = 0.0;
        }
        self.state = [position, velocity];
        self.steps += 1;
        let terminated = position >= GOAL_POSITION && velocity >= GOAL_VELOCITY;
        let truncated = self.steps >= MAX_EPISODE_STEPS;
        self.over = terminated || truncated;
        write_obs(&self.state, obs);
        Ok(StepOutcome { reward: -1.0, terminated, truncated })
    }

    fn state(&self) -> &[f64] {
        &self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn left_wall_stops_the_car() {
        let mut env = MountainCar::new();
        let mut obs = [0.0f32; 2];
        env.reset_to(&[-1.19, -0.05], &mut obs).unwrap();
        env.step(0, &mut obs).unwrap();
        assert_eq!(env.state(), &[MIN_POSITION, 0.0]);
    }

    #[test]
    fn terminal_step_still_costs_one() {
        let mut env = MountainCar::new();
        let mut obs = [0.0f32; 2];
        env.reset_to(&[0.49, 0.05], &mut obs).unwrap();
        let out = env.step(2, &mut obs).unwrap();
        assert!(out.terminated);
        assert_eq!(out.reward, -1.0);
        assert_eq!(env.step(2, &mut obs), Err(EnvError::EpisodeOver));
    }
}
