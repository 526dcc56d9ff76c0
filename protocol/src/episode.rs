//! The result of one finished episode, as an actor reports it for the run's
//! metrics.

use iceoryx2::prelude::ZeroCopySend;

/// A finished episode, 24 bytes, `#[repr(C)]`.
///
/// | offset | size | field |
/// |---|---|---|
/// | 0 | 8 | `ret: f64` |
/// | 8 | 8 | `weights_version: u64` |
/// | 16 | 4 | `length: u32` |
/// | 20 | 2 | `actor: u16` |
/// | 22 | 2 | `env: u16` |
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rl::EpisodeResult")]
#[repr(C)]
pub struct EpisodeResult {
    /// Undiscounted return.
    pub ret: f64,
    /// Weights version the episode's last action was chosen with.
    pub weights_version: u64,
    /// Steps.
    pub length: u32,
    /// Index of the actor process.
    pub actor: u16,
    /// Index of the environment within that actor.
    pub env: u16,
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    #[test]
    fn layout_is_the_documented_one() {
        assert_eq!(size_of::<EpisodeResult>(), 24);
        assert_eq!(
            [
                offset_of!(EpisodeResult, weights_version),
                offset_of!(EpisodeResult, length),
                offset_of!(EpisodeResult, actor),
                offset_of!(EpisodeResult, env)
            ],
            [8, 16, 20, 22]
        );
    }
}
