//! One environment step as an actor publishes it: `(s, a, r, s')`, how the
//! episode stands, and what the learner needs to know of who played it.

use iceoryx2::prelude::ZeroCopySend;

/// The longest observation a transition carries (Acrobot-v1's 6; MountainCar
/// uses the first 2 and leaves the rest 0).
pub const OBS_MAX: usize = 6;

/// `terminated` flag bit of [`Transition::flags`].
pub const TERMINATED: u8 = 1;
/// `truncated` flag bit of [`Transition::flags`].
pub const TRUNCATED: u8 = 2;

/// A transition, 80 bytes, `#[repr(C)]`, little-endian on every supported
/// platform. Published in slices (`[Transition]`), one slice per batch.
///
/// | offset | size | field |
/// |---|---|---|
/// | 0 | 8 | `weights_version: u64` |
/// | 8 | 24 | `obs: [f32; 6]` |
/// | 32 | 24 | `next_obs: [f32; 6]` |
/// | 56 | 4 | `reward: f32` |
/// | 60 | 4 | `behaviour_prob: f32` |
/// | 64 | 4 | `action: u32` |
/// | 68 | 2 | `actor: u16` |
/// | 70 | 2 | `env: u16` |
/// | 72 | 1 | `flags: u8` |
/// | 73 | 1 | `obs_len: u8` |
/// | 74 | 6 | padding, zero |
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rl::Transition")]
#[repr(C)]
pub struct Transition {
    /// Version of the weights the action was chosen with (the learner's update count).
    pub weights_version: u64,
    /// Observation `s` the action was chosen on (`obs_len` values used).
    pub obs: [f32; OBS_MAX],
    /// Observation `s'` after the step (the final one if the episode ended).
    pub next_obs: [f32; OBS_MAX],
    /// Reward `r`.
    pub reward: f32,
    /// Probability the behaviour policy gave `action` (for off-policy corrections).
    pub behaviour_prob: f32,
    /// Action index `a`.
    pub action: u32,
    /// Index of the actor process.
    pub actor: u16,
    /// Index of the environment within that actor.
    pub env: u16,
    /// [`TERMINATED`] and [`TRUNCATED`] bits.
    pub flags: u8,
    /// Number of used values in `obs` and `next_obs`.
    pub obs_len: u8,
    /// Zero.
    pub _pad: [u8; 6],
}

impl Transition {
    /// `s'` is terminal.
    pub fn terminated(&self) -> bool {
        self.flags & TERMINATED != 0
    }

    /// The episode hit its time limit at `s'`.
    pub fn truncated(&self) -> bool {
        self.flags & TRUNCATED != 0
    }

    /// The step ended the episode (terminated or truncated).
    pub fn done(&self) -> bool {
        self.terminated() || self.truncated()
    }

    /// The observation `s` (its used part).
    pub fn obs(&self) -> &[f32] {
        &self.obs[..usize::from(self.obs_len).min(OBS_MAX)]
    }

    /// The observation `s'` (its used part).
    pub fn next_obs(&self) -> &[f32] {
        &self.next_obs[..usize::from(self.obs_len).min(OBS_MAX)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{align_of, offset_of, size_of};

    #[test]
    fn layout_is_the_documented_one() {
        assert_eq!((size_of::<Transition>(), align_of::<Transition>()), (80, 8));
        assert_eq!(offset_of!(Transition, weights_version), 0);
        assert_eq!(offset_of!(Transition, obs), 8);
        assert_eq!(offset_of!(Transition, next_obs), 32);
        assert_eq!(offset_of!(Transition, reward), 56);
        assert_eq!(offset_of!(Transition, behaviour_prob), 60);
        assert_eq!(offset_of!(Transition, action), 64);
        assert_eq!(offset_of!(Transition, actor), 68);
        assert_eq!(offset_of!(Transition, env), 70);
        assert_eq!(offset_of!(Transition, flags), 72);
        assert_eq!(offset_of!(Transition, obs_len), 73);
    }

    #[test]
    fn flags_and_used_observation() {
        let t = Transition { flags: TRUNCATED, obs_len: 2, obs: [1.0, 2.0, 9.0, 9.0, 9.0, 9.0], ..Default::default() };
        assert!(t.truncated() && !t.terminated());
        assert_eq!(t.obs(), &[1.0, 2.0]);
        let bad = Transition { obs_len: 200, ..Default::default() };
        assert_eq!(bad.obs().len(), OBS_MAX);
    }
}
