//! What the learner tells actors: stop. (`HEARTBEAT` is reserved; nothing
//! sends it yet: the learner's `Status` and the launcher's process
//! supervision tell who is alive.)

use iceoryx2::prelude::ZeroCopySend;

/// Stop stepping, publish what is buffered, and exit.
pub const STOP: u32 = 1;
/// Reserved: "I am alive" (from an actor; `actor` says who). Not sent yet.
pub const HEARTBEAT: u32 = 2;

/// A control message, 16 bytes, `#[repr(C)]`.
///
/// | offset | size | field |
/// |---|---|---|
/// | 0 | 8 | `sequence: u64` |
/// | 8 | 4 | `command: u32` ([`STOP`], [`HEARTBEAT`]) |
/// | 12 | 2 | `actor: u16` (`u16::MAX`: every actor) |
/// | 14 | 2 | padding, zero |
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("rl::Control")]
#[repr(C)]
pub struct Control {
    /// Increases by one with every message a sender sends.
    pub sequence: u64,
    /// What to do.
    pub command: u32,
    /// The actor it concerns, or `u16::MAX` for all.
    pub actor: u16,
    /// Zero.
    pub _pad: [u8; 2],
}

/// `actor` value addressing every actor.
pub const EVERY_ACTOR: u16 = u16::MAX;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_the_documented_one() {
        assert_eq!(std::mem::size_of::<Control>(), 16);
        assert_eq!(std::mem::offset_of!(Control, command), 8);
        assert_eq!(std::mem::offset_of!(Control, actor), 12);
    }
}
