//! Acrobot-v1: an exact `f64` port of Gymnasium 1.x
//! `gymnasium/envs/classic_control/acrobot.py` ("book" dynamics, one RK4 step
//! of 0.2 s per action), with the `TimeLimit` wrapper's 500-step truncation.
//!
//! The arithmetic is written in the same order as Gymnasium's so that one step
//! agrees with it to the last bit or so (with the same `libm`); see
//! `rlcore/tests/golden.rs` for the comparison against recorded rollouts.

use std::f64::consts::PI;

use rand::Rng as _;

use super::EnvId;
use super::{Env, EnvError, EnvSpec, Episode, StepOutcome, checked_state, clip};
use crate::rng::Rng;

/// Integration time step of one env step, seconds.
const DT: f64 = 0.2;
/// Bound of θ̇1 (rad/s), applied after each step.
const MAX_VEL_1: f64 = 4.0 * PI;
/// Bound of θ̇2 (rad/s), applied after each step.
const MAX_VEL_2: f64 = 9.0 * PI;
/// Torques of actions 0, 1, 2.
const TORQUES: [f64; 3] = [-1.0, 0.0, 1.0];
/// Half-width of the uniform start-state distribution.
const RESET_HALF_WIDTH: f64 = 0.1;
/// Beyond this magnitude an angle is first reduced with `rem_euclid` rather
/// than by repeated subtraction (which would take over 10^4 iterations, or
/// forever for huge or infinite values; Gymnasium itself would hang there).
const WRAP_LOOP_LIMIT: f64 = 1.0e5;

// Physical constants of Gymnasium's AcrobotEnv (kept as named values so the
// expressions below read like the equations; the compiler folds them).
const M1: f64 = 1.0;
const M2: f64 = 1.0;
const L1: f64 = 1.0;
const LC1: f64 = 0.5;
const LC2: f64 = 0.5;
const I1: f64 = 1.0;
const I2: f64 = 1.0;
const G: f64 = 9.8;

/// The two-link underactuated pendulum of Sutton (1996), as Gymnasium's
/// `Acrobot-v1`.
///
/// State `[θ1, θ2, θ̇1, θ̇2]` (θ2 relative to link 1, 0 = hanging down);
/// observation `[cos θ1, sin θ1, cos θ2, sin θ2, θ̇1, θ̇2]` as `f32`; actions
/// 0, 1, 2 apply torque −1, 0, +1 on the second joint. Reward −1 per step and
/// 0 on the step that reaches the goal height; truncated on the 500th step.
#[derive(Debug, Clone, Default)]
pub struct Acrobot {
    state: [f64; 4],
    episode: Episode,
}

impl Acrobot {
    /// Sizes and time limit (`TimeLimit` truncates on the 500th step).
    pub const SPEC: EnvSpec =
        EnvSpec { id: EnvId::AcrobotV1, obs_dim: 6, n_actions: TORQUES.len(), state_dim: 4, max_episode_steps: 500 };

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

/// Veltkamp's constant 2^27 + 1, to split an `f64` into two 26-bit halves.
const SPLITTER: f64 = 134_217_729.0;

/// `x.powf(2.0)`: Gymnasium squares with `**2`, which is libm's `pow`, and
/// glibc's `pow` is not always the correctly rounded `x * x` (it differs in
/// about 0.1% of cases). `pow` is slow, though, so it is called only when it
/// might differ: glibc documents its `pow` as accurate to 0.54 ulp, so when
/// the exact square lies within 0.44 ulp of `x * x` (residual computed
/// exactly with Dekker's product) no other `f64` is close enough for `pow`
/// to return it, and `x * x` is the answer.
#[inline(always)]
fn sq(x: f64) -> f64 {
    let p = x * x;
    // Outside this range the split could overflow or lose bits; a power of
    // two has a neighbour half an ulp away. Both are rare: use `pow`.
    if (1e-140..1e140).contains(&x.abs()) && p.to_bits() & ((1u64 << 52) - 1) != 0 {
        let c = x * SPLITTER;
        let hi = c - (c - x);
        let lo = x - hi;
        let residual = ((hi * hi - p) + 2.0 * hi * lo) + lo * lo;
        let ulp = f64::from_bits(p.to_bits() + 1) - p;
        if residual.abs() < 0.44 * ulp {
            return p;
        }
    }
    // Hiding the exponent keeps LLVM from rewriting `pow(x, 2.0)` as `x * x`.
    x.powf(std::hint::black_box(2.0))
}

/// Time derivative of `[θ1, θ2, θ̇1, θ̇2]` under torque `a` ("book" dynamics,
/// gravity terms written as `cos(x − π/2)` as in Gymnasium).
#[inline(always)]
fn dsdt(s: &[f64; 4], a: f64) -> [f64; 4] {
    let [theta1, theta2, dtheta1, dtheta2] = *s;
    let cos_t2 = theta2.cos();
    let sin_t2 = theta2.sin();
    let d1 = M1 * (LC1 * LC1) + M2 * ((L1 * L1 + LC2 * LC2) + (2.0 * L1 * LC2) * cos_t2) + I1 + I2;
    let d2 = M2 * (LC2 * LC2 + (L1 * LC2) * cos_t2) + I2;
    let phi2 = (M2 * LC2 * G) * (theta1 + theta2 - PI / 2.0).cos();
    let phi1 = (-M2 * L1 * LC2) * sq(dtheta2) * sin_t2 - (2.0 * M2 * L1 * LC2) * dtheta2 * dtheta1 * sin_t2
        + ((M1 * LC1 + M2 * L1) * G) * (theta1 - PI / 2.0).cos()
        + phi2;
    let ddtheta2 =
        (a + d2 / d1 * phi1 - (M2 * L1 * LC2) * sq(dtheta1) * sin_t2 - phi2) / (M2 * (LC2 * LC2) + I2 - sq(d2) / d1);
    let ddtheta1 = -(d2 * ddtheta2 + phi1) / d1;
    [dtheta1, dtheta2, ddtheta1, ddtheta2]
}

/// One classic RK4 step of length [`DT`] (the torque is constant over it:
/// Gymnasium's fifth, zero-derivative state component).
#[inline(always)]
fn rk4(y0: &[f64; 4], a: f64) -> [f64; 4] {
    let half = DT / 2.0;
    let k1 = dsdt(y0, a);
    let k2 = dsdt(&std::array::from_fn(|j| y0[j] + half * k1[j]), a);
    let k3 = dsdt(&std::array::from_fn(|j| y0[j] + half * k2[j]), a);
    let k4 = dsdt(&std::array::from_fn(|j| y0[j] + DT * k3[j]), a);
    let w = DT / 6.0;
    std::array::from_fn(|j| y0[j] + w * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]))
}

/// Into [−π, π] by repeated subtraction/addition of 2π, as Gymnasium does.
#[inline(always)]
fn wrap(mut x: f64) -> f64 {
    if x.abs() > WRAP_LOOP_LIMIT {
        // Only reachable from absurd start states; NaN for infinities.
        x = (x + PI).rem_euclid(2.0 * PI) - PI;
    }
    let diff = PI - -PI;
    while x > PI {
        x -= diff;
    }
    while x < -PI {
        x += diff;
    }
    x
}

#[inline(always)]
fn write_obs(s: &[f64; 4], obs: &mut [f32]) {
    let obs = &mut obs[..Acrobot::SPEC.obs_dim];
    obs[0] = s[0].cos() as f32;
    obs[1] = s[0].sin() as f32;
    obs[2] = s[1].cos() as f32;
    obs[3] = s[1].sin() as f32;
    obs[4] = s[2] as f32;
    obs[5] = s[3] as f32;
}

impl Env for Acrobot {
    fn spec(&self) -> EnvSpec {
        Self::SPEC
    }

    /// Draws U(−0.1, 0.1)⁴ and rounds each component to `f32`, as Gymnasium
    /// stores its start state as float32.
    fn reset(&mut self, rng: &mut Rng, obs: &mut [f32]) {
        let state = std::array::from_fn(|_| f64::from(rng.random_range(-RESET_HALF_WIDTH..RESET_HALF_WIDTH) as f32));
        self.start(state, obs);
    }

    fn reset_to(&mut self, state: &[f64], obs: &mut [f32]) -> Result<(), EnvError> {
        let state = checked_state(state, "Acrobot", "[theta1, theta2, dtheta1, dtheta2]")?;
        self.start(state, obs);
        Ok(())
    }

    fn step(&mut self, action: usize, obs: &mut [f32]) -> Result<StepOutcome, EnvError> {
        self.episode.check(action, &Self::SPEC)?;
        let ns = rk4(&self.state, TORQUES[action]);
        let s = [wrap(ns[0]), wrap(ns[1]), clip(ns[2], -MAX_VEL_1, MAX_VEL_1), clip(ns[3], -MAX_VEL_2, MAX_VEL_2)];
        self.state = s;
        let terminated = -s[0].cos() - (s[1] + s[0]).cos() > 1.0;
        write_obs(&s, obs);
        Ok(self.episode.finish(if terminated { 0.0 } else { -1.0 }, terminated, &Self::SPEC))
    }

    fn state(&self) -> &[f64] {
        &self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_matches_repeated_subtraction() {
        assert_eq!(wrap(0.5), 0.5);
        assert_eq!(wrap(PI), PI);
        assert_eq!(wrap(PI + 0.1), PI + 0.1 - 2.0 * PI);
        assert_eq!(wrap(-PI - 0.1), -PI - 0.1 + 2.0 * PI);
        assert_eq!(wrap(7.0 * PI), 7.0 * PI - 2.0 * PI - 2.0 * PI - 2.0 * PI);
        let w = wrap(1e12);
        assert!((-PI..=PI).contains(&w));
        assert!(wrap(f64::INFINITY).is_nan());
        assert!(wrap(f64::NAN).is_nan());
    }

    #[test]
    fn sq_is_libm_pow() {
        use rand::Rng as _;
        let pow = |x: f64| x.powf(std::hint::black_box(2.0));
        let mut rng = crate::rng::seeded(5);
        let mut differs_from_mul = 0;
        for i in 0..2_000_000u32 {
            let x: f64 = match i % 4 {
                0 => rng.random_range(-30.0..30.0),
                1 => rng.random_range(0.5..2.0),
                2 => f64::from_bits(rng.random::<u64>()),
                _ => rng.random_range(-1e-3..1e-3),
            };
            let want = pow(x);
            assert!(
                sq(x).to_bits() == want.to_bits() || (x.is_nan() && sq(x).is_nan()),
                "{x:e}: {} vs pow {want}",
                sq(x)
            );
            if want != x * x {
                differs_from_mul += 1;
            }
        }
        for x in [0.0, -0.0, 1.0, 2.0, 0.5, f64::MAX, f64::MIN_POSITIVE, 1e-320, f64::INFINITY] {
            assert_eq!(sq(x).to_bits(), pow(x).to_bits(), "{x:e}");
        }
        // Only meaningful with a libm whose pow is not correctly rounded.
        eprintln!("pow(x, 2) != x * x for {differs_from_mul} of 2e6 samples");
    }

    #[test]
    fn absurd_states_do_not_hang() {
        let mut env = Acrobot::new();
        let mut obs = [0.0f32; 6];
        env.reset_to(&[1e300, -1e300, 1e200, -1e200], &mut obs).unwrap();
        for _ in 0..500 {
            env.step(2, &mut obs).unwrap();
        }
    }

    #[test]
    fn reset_to_rejects_bad_states() {
        let mut env = Acrobot::new();
        let mut obs = [0.0f32; 6];
        assert!(matches!(env.reset_to(&[0.0; 3], &mut obs), Err(EnvError::InvalidState(_))));
        assert!(matches!(env.reset_to(&[0.0, f64::NAN, 0.0, 0.0], &mut obs), Err(EnvError::InvalidState(_))));
        assert_eq!(env.step(0, &mut obs), Err(EnvError::NotReset));
    }
}
