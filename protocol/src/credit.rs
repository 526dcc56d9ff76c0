//! Flow control from the learner to one actor: how far the actor may run
//! ahead of what the learner has consumed, so that an actor faster than the
//! learner waits (blocked on an event, not spinning) instead of queueing
//! stale experience, and the lag between acting and learning stays bounded.

use iceoryx2::prelude::ZeroCopySend;

/// A grant to one actor, 24 bytes, `#[repr(C)]`.
///
/// | offset | size | field |
/// |---|---|---|
/// | 0 | 8 | `allowance: u64` |
/// | 8 | 8 | `min_sequence: u64` |
/// | 16 | 8 | `consumed: u64` |
///
/// Counting every transition the learner has taken from this actor index
/// (`consumed`), the actor may have published `allowance` in all; before it
/// steps past the previous allowance it must act with weights whose
/// `sequence` is at least `min_sequence` (0: any). An actor that (re)starts
/// counts its own transitions from the `consumed` of the first grant it
/// sees, so a restarted actor gets the same slack as the one it replaces.
/// In `--lockstep` runs that makes each round use exactly the weights the
/// learner published at the end of the round before.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("rl::Credit")]
#[repr(C)]
pub struct Credit {
    /// Transitions the actor may have published so far, in all.
    pub allowance: u64,
    /// Weights sequence number to act with before using this grant.
    pub min_sequence: u64,
    /// Transitions the learner has taken from this actor index so far.
    pub consumed: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_the_documented_one() {
        assert_eq!(std::mem::size_of::<Credit>(), 24);
        assert_eq!(std::mem::offset_of!(Credit, min_sequence), 8);
        assert_eq!(std::mem::offset_of!(Credit, consumed), 16);
    }
}
