//! The learner's weights as it broadcasts them: a header (the user header of
//! the `[f32]` sample) and the flat parameter buffer as the payload, laid out
//! as `rlcore::nn` documents.

use iceoryx2::prelude::ZeroCopySend;

/// Header of a weights sample, 48 bytes, `#[repr(C)]`.
///
/// | offset | size | field |
/// |---|---|---|
/// | 0 | 8 | `version: u64` |
/// | 8 | 8 | `sequence: u64` |
/// | 16 | 8 | `published_ns: u64` |
/// | 24 | 8 | `layout_hash: u64` |
/// | 32 | 4 | `n_params: u32` |
/// | 36 | 4 | `epsilon: f32` |
/// | 40 | 4 | `tau: f32` |
/// | 44 | 1 | `algo: u8` ([`crate::AlgoId`] code) |
/// | 45 | 3 | padding, zero |
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rl::WeightsHeader")]
#[repr(C)]
pub struct WeightsHeader {
    /// The learner's update count when the weights were taken.
    pub version: u64,
    /// What makes a sample newer than another, even when no update happened
    /// in between (ε may have moved): the learner's start time in
    /// microseconds since the Unix epoch plus its publications so far, this
    /// one included (so it rises by 1 per publication, and a learner
    /// restarted after a crash publishes higher numbers than the one before
    /// it). Compare sequences only for "newer"; never count from 1.
    pub sequence: u64,
    /// When the learner published it: nanoseconds since the Unix epoch
    /// (`CLOCK_REALTIME`, shared by every process of the host), for the
    /// publish-to-act latency.
    pub published_ns: u64,
    /// `rlcore::nn::Mlp::layout_hash` of the network the weights belong to.
    pub layout_hash: u64,
    /// Number of `f32` parameters in the payload.
    pub n_params: u32,
    /// Current ε of an ε-greedy behaviour policy (0 otherwise).
    pub epsilon: f32,
    /// Softmax temperature τ of a softmax behaviour policy.
    pub tau: f32,
    /// The algorithm's wire code.
    pub algo: u8,
    /// Zero.
    pub _pad: [u8; 3],
}

/// Nanoseconds since the Unix epoch now (0 if the clock is before it): the
/// clock [`WeightsHeader::published_ns`] is read from.
pub fn unix_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos() as u64).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    #[test]
    fn layout_is_the_documented_one() {
        assert_eq!(size_of::<WeightsHeader>(), 48);
        assert_eq!(
            [
                offset_of!(WeightsHeader, sequence),
                offset_of!(WeightsHeader, published_ns),
                offset_of!(WeightsHeader, layout_hash),
                offset_of!(WeightsHeader, n_params),
                offset_of!(WeightsHeader, epsilon),
                offset_of!(WeightsHeader, tau),
                offset_of!(WeightsHeader, algo)
            ],
            [8, 16, 24, 32, 36, 40, 44]
        );
    }
}
