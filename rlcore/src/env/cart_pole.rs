//! CartPole-v1: an exact `f64` port of Gymnasium 1.x
//! `gymnasium/envs/classic_control/cartpole.py` (Euler integration of
//! 0.02 s per action, the default), with the `TimeLimit` wrapper's 500-step
//! truncation.
//!
//! The arithmetic is written in the same order as Gymnasium's so that one
//! step agrees with it to the last bit (with the same `libm`); see
//! `rlcore/tests/golden.rs` for the comparison against recorded rollouts.

use rand::Rng as _;

use super::EnvId;
use super::{Env, EnvError, EnvSpec, Episode, StepOutcome, checked_state};
use crate::rng::Rng;

// Physical constants of Gymnasium's CartPoleEnv.
const GRAVITY: f64 = 9.8;
const MASS_CART: f64 = 1.0;
const MASS_POLE: f64 = 0.1;
const TOTAL_MASS: f64 = MASS_POLE + MASS_CART;
/// Half the pole's length, as Gymnasium's `length`.
const LENGTH: f64 = 0.5;
const POLE_MASS_LENGTH: f64 = MASS_POLE * LENGTH;
/// Magnitude of the push of either action, newtons.
const FORCE_MAG: f64 = 10.0;
/// Seconds between state updates.
const TAU: f64 = 0.02;
/// The pole falls past ±12° (written as Gymnasium computes it).
const THETA_THRESHOLD: f64 = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
/// The cart leaves the track past ±2.4.
const X_THRESHOLD: f64 = 2.4;
/// Half-width of the uniform start-state distribution.
const RESET_HALF_WIDTH: f64 = 0.05;

/// A pole balanced on a cart (Barto, Sutton and Anderson, 1983), as
/// Gymnasium's `CartPole-v1`.
///
/// State and observation `[x, ẋ, θ, θ̇]` (θ = 0 upright); actions 0 and 1
/// push the cart left and right with 10 N. Reward +1 on every step, the
/// terminal one included; terminated when |x| > 2.4 or |θ| > 12°; truncated
/// on the 500th step.
#[derive(Debug, Clone, Default)]
pub struct CartPole {
    state: [f64; 4],
    episode: Episode,
}

impl CartPole {
    /// Sizes and time limit (`TimeLimit` truncates on the 500th step).
    pub const SPEC: EnvSpec =
        EnvSpec { id: EnvId::CartPoleV1, obs_dim: 4, n_actions: 2, state_dim: 4, max_episode_steps: 500 };

    /// An environment that must be reset before its first step.
    pub fn new() -> Self {
        Self::default()
    }

    fn start(&mut self, state: [f64; 4], obs: &mut [f32]) {
        self.state = state;
        self.episode.start();
        write_obs(&self.state, obs);
    }
}

#[inline(always)]
fn write_obs(s: &[f64; 4], obs: &mut [f32]) {
    let obs = &mut obs[..CartPole::SPEC.obs_dim];
    for (o, &x) in obs.iter_mut().zip(s) {
        *o = x as f32;
    }
}

/// One Euler step of length [`TAU`] under horizontal force `force`
/// (<https://coneural.org/florian/papers/05_cart_pole.pdf>, as Gymnasium
/// writes it).
#[inline(always)]
fn euler(s: &[f64; 4], force: f64) -> [f64; 4] {
    let [x, x_dot, theta, theta_dot] = *s;
    let cos_theta = theta.cos();
    let sin_theta = theta.sin();
    let temp = (force + POLE_MASS_LENGTH * (theta_dot * theta_dot) * sin_theta) / TOTAL_MASS;
    let theta_acc = (GRAVITY * sin_theta - cos_theta * temp)
        / (LENGTH * (4.0 / 3.0 - MASS_POLE * (cos_theta * cos_theta) / TOTAL_MASS));
    let x_acc = temp - POLE_MASS_LENGTH * theta_acc * cos_theta / TOTAL_MASS;
    [x + TAU * x_dot, x_dot + TAU * x_acc, theta + TAU * theta_dot, theta_dot + TAU * theta_acc]
}

impl Env for CartPole {
    fn spec(&self) -> EnvSpec {
        Self::SPEC
    }

    /// Draws U(−0.05, 0.05)⁴, kept in `f64` (Gymnasium does not round
    /// CartPole's start state).
    fn reset(&mut self, rng: &mut Rng, obs: &mut [f32]) {
        let state = std::array::from_fn(|_| rng.random_range(-RESET_HALF_WIDTH..RESET_HALF_WIDTH));
        self.start(state, obs);
    }

    fn reset_to(&mut self, state: &[f64], obs: &mut [f32]) -> Result<(), EnvError> {
        let state = checked_state(state, "CartPole", "[x, x_dot, theta, theta_dot]")?;
        self.start(state, obs);
        Ok(())
    }

    fn step(&mut self, action: usize, obs: &mut [f32]) -> Result<StepOutcome, EnvError> {
        self.episode.check(action, &Self::SPEC)?;
        let force = if action == 1 { FORCE_MAG } else { -FORCE_MAG };
        let s = euler(&self.state, force);
        self.state = s;
        let [x, _, theta, _] = s;
        // Gymnasium's comparisons, so that NaN (from absurd start states)
        // does not terminate, as there; `contains` would.
        #[allow(clippy::manual_range_contains)]
        let terminated = x < -X_THRESHOLD || x > X_THRESHOLD || theta < -THETA_THRESHOLD || theta > THETA_THRESHOLD;
        write_obs(&s, obs);
        // Gymnasium pays 1 on the step that ends the episode too.
        Ok(self.episode.finish(1.0, terminated, &Self::SPEC))
    }

    fn state(&self) -> &[f64] {
        &self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_threshold_is_twelve_degrees() {
        assert!((THETA_THRESHOLD - 12f64.to_radians()).abs() < 1e-15);
        assert_eq!(TOTAL_MASS, 1.1);
    }

    #[test]
    fn at_rest_upright_only_the_push_moves_it() {
        let mut env = CartPole::new();
        let mut obs = [0.0f32; 4];
        env.reset_to(&[0.0; 4], &mut obs).unwrap();
        let out = env.step(1, &mut obs).unwrap();
        assert_eq!(out, StepOutcome { reward: 1.0, terminated: false, truncated: false });
        let s = env.state();
        // Positions move only on the next step (explicit Euler); the push
        // accelerates the cart right and tips the pole left.
        assert_eq!((s[0], s[2]), (0.0, 0.0));
        assert!(s[1] > 0.0 && s[3] < 0.0, "{s:?}");
    }

    #[test]
    fn a_falling_pole_terminates_paying_one_and_then_refuses_steps() {
        let mut env = CartPole::new();
        let mut obs = [0.0f32; 4];
        env.reset_to(&[0.0, 0.0, 0.2, 1.0], &mut obs).unwrap();
        let out = env.step(0, &mut obs).unwrap();
        assert!(out.terminated && !out.truncated && out.reward == 1.0, "{out:?}");
        assert_eq!(env.step(0, &mut obs), Err(EnvError::EpisodeOver));
        // Leaving the track ends it too, on either side.
        for x in [2.39, -2.39] {
            env.reset_to(&[x, 5.0 * x.signum(), 0.0, 0.0], &mut obs).unwrap();
            assert!(env.step(1, &mut obs).unwrap().terminated);
        }
    }

    #[test]
    fn reset_to_rejects_bad_states() {
        let mut env = CartPole::new();
        let mut obs = [0.0f32; 4];
        assert!(matches!(env.reset_to(&[0.0; 3], &mut obs), Err(EnvError::InvalidState(_))));
        assert!(matches!(env.reset_to(&[0.0, 0.0, f64::NAN, 0.0], &mut obs), Err(EnvError::InvalidState(_))));
        assert_eq!(env.step(0, &mut obs), Err(EnvError::NotReset));
        env.reset_to(&[0.0; 4], &mut obs).unwrap();
        assert_eq!(env.step(2, &mut obs), Err(EnvError::ActionOutOfRange { action: 2, n_actions: 2 }));
    }
}
