//! What the learner says about the run, twice a second, for the launcher's
//! status line and its watch on hung actors (and anyone else who wants to
//! watch): the run's [`Status`], and the [`Silence`] of each actor.

use iceoryx2::prelude::ZeroCopySend;

/// The learner's view of the run, 64 bytes, `#[repr(C)]`.
///
/// | offset | size | field |
/// |---|---|---|
/// | 0 | 8 | `elapsed_s: f64` |
/// | 8 | 8 | `episodes: u64` |
/// | 16 | 8 | `env_steps: u64` |
/// | 24 | 8 | `updates: u64` |
/// | 32 | 8 | `ema: f64` (NaN before the first episode) |
/// | 40 | 8 | `mean100: f64` (NaN before the first episode) |
/// | 48 | 8 | `rejected: u64` |
/// | 56 | 8 | `lag_avg: f64` (updates; mean over the episodes so far) |
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rl::Status")]
#[repr(C)]
pub struct Status {
    /// Seconds since the learner started training.
    pub elapsed_s: f64,
    /// Episodes finished.
    pub episodes: u64,
    /// Transitions consumed.
    pub env_steps: u64,
    /// Gradient updates.
    pub updates: u64,
    /// EMA of returns.
    pub ema: f64,
    /// Mean of the last 100 returns.
    pub mean100: f64,
    /// Transitions rejected.
    pub rejected: u64,
    /// Mean policy lag of the episodes so far, in updates.
    pub lag_avg: f64,
}

/// How long the learner has been waiting on one actor: milliseconds since
/// it last took a transition from it, counted only while the actor could
/// step (its grant covers a step of all its environments and the learner has
/// nothing of it left to take); 0 while it cannot (it waits for credit, or
/// for a lockstep round's weights), so an actor the learner holds back never
/// looks hung. Published as a slice, element `i` for actor `i`, on
/// `rl/RUN/silence`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("rl::Silence")]
#[repr(C)]
pub struct Silence {
    /// Milliseconds.
    pub ms: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_the_documented_one() {
        assert_eq!(std::mem::size_of::<Status>(), 64);
        assert_eq!(std::mem::offset_of!(Status, rejected), 48);
        assert_eq!(std::mem::size_of::<Silence>(), 8);
    }
}
