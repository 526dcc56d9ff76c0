//! MountainCar-v0: an exact `f64` port of Gymnasium 1.x
//! `gymnasium/envs/classic_control/mountain_car.py`, with the `TimeLimit`
//! wrapper's 200-step truncation.

use rand::Rng as _;

use super::EnvId;
use super::{Env, EnvError, EnvSpec, Episode, StepOutcome, checked_state, clip};
use crate::rng::Rng;

const MIN_POSITION: f64 = -1.2;
const MAX_POSITION: f64 = 0.6;
const MAX_SPEED: f64 = 0.07;
const GOAL_POSITION: f64 = 0.5;
const GOAL_VELOCITY: f64 = 0.0;
const FORCE: f64 = 0.001;
const GRAVITY: f64 = 0.0025;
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
#[derive(Debug, Clone, Default)]
pub struct MountainCar {
    state: [f64; 2],
    episode: Episode,
}

impl MountainCar {
    /// Sizes and time limit (`TimeLimit` truncates on the 200th step).
    pub const SPEC: EnvSpec =
        EnvSpec { id: EnvId::MountainCarV0, obs_dim: 2, n_actions: 3, state_dim: 2, max_episode_steps: 200 };

    /// An environment that must be reset before its first step.
    pub fn new() -> Self {
        Self::default()
    }

    fn start(&mut self, state: [f64; 2], obs: &mut [f32]) {
        self.state = state;
        self.episode.start();
        write_obs(&self.state, obs);
    }
}

#[inline(always)]
fn write_obs(s: &[f64; 2], obs: &mut [f32]) {
    let obs = &mut obs[..MountainCar::SPEC.obs_dim];
    obs[0] = s[0] as f32;
    obs[1] = s[1] as f32;
}

impl Env for MountainCar {
    fn spec(&self) -> EnvSpec {
        Self::SPEC
    }

    /// Position from U(−0.6, −0.4) (kept in `f64`), velocity 0.
    fn reset(&mut self, rng: &mut Rng, obs: &mut [f32]) {
        let position = rng.random_range(RESET_LOW..RESET_HIGH);
        self.start([position, 0.0], obs);
    }

    fn reset_to(&mut self, state: &[f64], obs: &mut [f32]) -> Result<(), EnvError> {
        let state = checked_state(state, "MountainCar", "[position, velocity]")?;
        self.start(state, obs);
        Ok(())
    }

    fn step(&mut self, action: usize, obs: &mut [f32]) -> Result<StepOutcome, EnvError> {
        self.episode.check(action, &Self::SPEC)?;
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
        let terminated = position >= GOAL_POSITION && velocity >= GOAL_VELOCITY;
        write_obs(&self.state, obs);
        Ok(self.episode.finish(-1.0, terminated, &Self::SPEC))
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
