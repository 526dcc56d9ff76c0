//! What one zenoh sample of the bridge holds: a 16-byte header that names
//! the message kind, the actor index it concerns, and the run it belongs to
//! (its [`RunTag`]), then the message's bytes as iceoryx2 held them.
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic `RLB1` |
//! | 4 | 1 | kind ([`Kind`]) |
//! | 5 | 1 | zero |
//! | 6 | 2 | actor index (u16 LE; 0 where none applies) |
//! | 8 | 8 | run tag (u64 LE) |
//! | 16 | … | body |
//!
//! A receiver refuses (counts and skips, never forwards) a frame with another
//! magic, an unknown kind or another run's tag, so a bridge of another run —
//! even one reachable under the same key expressions — never crosses.

/// The frame's magic bytes (version 1 of this layout).
pub const MAGIC: [u8; 4] = *b"RLB1";

/// Bytes of the header before the body.
pub const HEADER_LEN: usize = 16;

/// What a frame's body is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Kind {
    /// A `RunSpec`.
    Spec = 1,
    /// A `WeightsHeader` then the `[f32]` parameters.
    Weights = 2,
    /// A `Credit` for the frame's actor index.
    Credit = 3,
    /// A `Control`.
    Control = 4,
    /// A `Status`.
    Status = 5,
    /// A batch of transitions of the frame's actor index, as its slice's bytes.
    Transitions = 6,
    /// `EpisodeResult`s, one after the other.
    Episodes = 7,
    /// The learner's host has every transitions batch of the frame's actor
    /// index before `next` from the sender `epoch` ([`Sequenced`]).
    Ack = 8,
    /// The learner's `[Silence]`, one per actor of the run.
    Silence = 9,
}

impl Kind {
    fn from_code(code: u8) -> Option<Kind> {
        use Kind::*;
        [Spec, Weights, Credit, Control, Status, Transitions, Episodes, Ack, Silence]
            .into_iter()
            .find(|k| *k as u8 == code)
    }
}

/// What ties a frame to one run: FNV-1a 64 over the run id's bytes, a 0xff
/// separator, and the spec's `layout_hash` as 8 little-endian bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunTag(pub u64);

impl RunTag {
    /// The tag of run `run` whose spec has `layout_hash`.
    pub fn new(run: &str, layout_hash: u64) -> RunTag {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in run.bytes().chain([0xff]).chain(layout_hash.to_le_bytes()) {
            h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
        RunTag(h)
    }
}

/// Why a received frame was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// Shorter than the header, or another magic: not the bridge's.
    #[error("not a bridge frame ({0} bytes, wrong magic or too short)")]
    NotAFrame(usize),
    /// A kind this bridge does not know.
    #[error("unknown frame kind {0}")]
    UnknownKind(u8),
    /// Another run's frame.
    #[error("a frame of another run (tag {got:#018x}, this run's is {want:#018x})")]
    ForeignRun {
        /// The frame's tag.
        got: u64,
        /// This run's.
        want: u64,
    },
}

/// A frame as received: its kind, actor index and body.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame<'a> {
    /// What the body is.
    pub kind: Kind,
    /// The actor index it concerns (0 where none applies).
    pub index: u16,
    /// The message bytes.
    pub body: &'a [u8],
}

/// The first 16 bytes of a transitions or ack body: which remote bridge
/// process sent it (`epoch`, chosen at its start) and the batch's number in
/// its index's stream (`seq`; for an ack, the next one expected). A batch
/// is sent again until acknowledged, so a link that drops and reconnects
/// loses nothing, and the learner's bridge drops the copies it already has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sequenced {
    /// The sending bridge's epoch.
    pub epoch: u64,
    /// The batch's number (an ack: the next expected).
    pub seq: u64,
}

impl Sequenced {
    /// Its 16 bytes.
    pub fn to_bytes(self) -> [u8; 16] {
        let mut b = [0u8; 16];
        b[..8].copy_from_slice(&self.epoch.to_le_bytes());
        b[8..].copy_from_slice(&self.seq.to_le_bytes());
        b
    }

    /// Split a body into its sequence prefix and the rest.
    pub fn split(body: &[u8]) -> Option<(Sequenced, &[u8])> {
        let (head, rest) = (body.get(..16)?, body.get(16..)?);
        let word = |r: &[u8]| {
            let mut w = [0u8; 8];
            w.copy_from_slice(r);
            u64::from_le_bytes(w)
        };
        Some((Sequenced { epoch: word(&head[..8]), seq: word(&head[8..]) }, rest))
    }
}

/// A frame's header, in a buffer with room for `body` more bytes: the
/// caller appends the body.
pub fn start(kind: Kind, index: u16, tag: RunTag, body: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + body);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&[kind as u8, 0]);
    out.extend_from_slice(&index.to_le_bytes());
    out.extend_from_slice(&tag.0.to_le_bytes());
    out
}

/// Encode a frame whose body is `parts` one after the other.
pub fn encode(kind: Kind, index: u16, tag: RunTag, parts: &[&[u8]]) -> Vec<u8> {
    let mut out = start(kind, index, tag, parts.iter().map(|p| p.len()).sum::<usize>());
    for p in parts {
        out.extend_from_slice(p);
    }
    out
}

/// Decode `bytes`, refusing a frame that is not one of run `tag`'s.
///
/// # Errors
/// See [`FrameError`].
pub fn decode(bytes: &[u8], tag: RunTag) -> Result<Frame<'_>, FrameError> {
    let (Some(head), Some(body)) = (bytes.get(..HEADER_LEN), bytes.get(HEADER_LEN..)) else {
        return Err(FrameError::NotAFrame(bytes.len()));
    };
    if head[..4] != MAGIC {
        return Err(FrameError::NotAFrame(bytes.len()));
    }
    let kind = Kind::from_code(head[4]).ok_or(FrameError::UnknownKind(head[4]))?;
    let index = u16::from_le_bytes([head[6], head[7]]);
    let mut t = [0u8; 8];
    t.copy_from_slice(&head[8..16]);
    let got = u64::from_le_bytes(t);
    if got != tag.0 {
        return Err(FrameError::ForeignRun { got, want: tag.0 });
    }
    Ok(Frame { kind, index, body })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_round_trips_and_another_runs_is_refused() {
        let tag = RunTag::new("r1-5", 42);
        let bytes = encode(Kind::Credit, 3, tag, &[b"abc", b"de"]);
        assert_eq!(bytes.len(), HEADER_LEN + 5);
        let mut started = start(Kind::Credit, 3, tag, 5);
        started.extend_from_slice(b"abcde");
        assert_eq!(started, bytes);
        let f = decode(&bytes, tag).unwrap();
        assert_eq!((f.kind, f.index, f.body), (Kind::Credit, 3, &b"abcde"[..]));
        // Same layout, another run id; same run id, another network.
        for other in [RunTag::new("r1-6", 42), RunTag::new("r1-5", 43)] {
            assert_ne!(other, tag);
            assert!(matches!(decode(&bytes, other), Err(FrameError::ForeignRun { .. })));
        }
        assert_eq!(decode(&bytes[..10], tag), Err(FrameError::NotAFrame(10)));
        let mut bad = bytes.clone();
        bad[0] = b'X';
        assert_eq!(decode(&bad, tag), Err(FrameError::NotAFrame(bytes.len())));
        bad = bytes.clone();
        bad[4] = 99;
        assert_eq!(decode(&bad, tag), Err(FrameError::UnknownKind(99)));
    }

    #[test]
    fn a_sequence_prefix_round_trips() {
        let s = Sequenced { epoch: 7, seq: u64::MAX - 1 };
        let mut body = s.to_bytes().to_vec();
        body.extend_from_slice(b"xyz");
        assert_eq!(Sequenced::split(&body), Some((s, &b"xyz"[..])));
        assert_eq!(Sequenced::split(&body[..15]), None);
    }
}
