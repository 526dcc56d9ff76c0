//! One environment step as an actor publishes it: `(s, a, r, s')`, how the
//! episode stands, and what the learner needs to know of who played it.
//!
//! A run's observations have one size `d` (the run spec's `obs_dim`, 1 to
//! [`OBS_MAX`]), so a transition is a fixed 32-byte [`TransitionHeader`]
//! followed by `s` and `s'`, `d` floats each: [`stride_words`]`(d) = 4 + d`
//! words of 8 bytes. A batch of `n` transitions is one slice of `n` strides
//! of [`TransitionWord`]s, published as is (zero-copy) and recorded as is
//! (byte for byte). Nothing here allocates: [`write_transition`] fills one
//! slot of a slice, [`Batch`] walks a received slice as [`TransitionRef`]
//! views. [`OwnedTransition`] is for tests and tools, off the hot paths.
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 8 | `weights_version: u64` |
//! | 8 | 4 | `reward: f32` |
//! | 12 | 4 | `behaviour_prob: f32` |
//! | 16 | 4 | `action: u32` |
//! | 20 | 2 | `actor: u16` |
//! | 22 | 2 | `env: u16` |
//! | 24 | 2 | `obs_len: u16` (= `d`) |
//! | 26 | 1 | `flags: u8` |
//! | 27 | 5 | zero |
//! | 32 | 4·d | `obs: f32 × d` |
//! | 32 + 4·d | 4·d | `next_obs: f32 × d` |
//!
//! ```
//! use protocol::{Batch, TransitionHeader, TransitionWord, stride_words, write_transition};
//! let d = 3;
//! let mut words = vec![TransitionWord::default(); 2 * stride_words(d)];
//! for (i, slot) in words.chunks_exact_mut(stride_words(d)).enumerate() {
//!     let h = TransitionHeader { action: i as u32, ..Default::default() };
//!     write_transition(slot, &h, &[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]);
//! }
//! let batch = Batch::new(&words, d).unwrap();
//! assert_eq!(batch.len(), 2);
//! let second = batch.iter().nth(1).unwrap();
//! assert_eq!((second.action, second.obs_len, second.next_obs), (1, 3, &[4.0, 5.0, 6.0][..]));
//! ```

use iceoryx2::prelude::ZeroCopySend;

#[cfg(target_endian = "big")]
compile_error!("the transition layout is little-endian; this platform is not supported");

/// The largest observation size a run may have.
pub const OBS_MAX: usize = 1024;
/// The most actions a run may have (`0..256`; the replay memory stores an action in a byte).
pub const ACTIONS_MAX: usize = 256;
/// Words of a transition's header.
pub const HEADER_WORDS: usize = 4;

/// `terminated` flag bit of [`TransitionHeader::flags`].
pub const TERMINATED: u8 = 1;
/// `truncated` flag bit of [`TransitionHeader::flags`].
pub const TRUNCATED: u8 = 2;

/// Words of one transition of observation size `d`: `4 + d` (`32 + 8·d` bytes).
pub const fn stride_words(d: usize) -> usize {
    HEADER_WORDS + d
}

/// The element of a transitions slice: 8 bytes, aligned to 8. Its content is
/// given by the layout above, never by the word itself.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("rl::TransitionWord")]
#[repr(C)]
#[repr(align(8))]
pub struct TransitionWord {
    /// The 8 bytes, as a little-endian integer.
    pub bits: u64,
}

/// The first 32 bytes of a transition.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(8))]
pub struct TransitionHeader {
    /// Version of the weights the action was chosen with (the learner's update count).
    pub weights_version: u64,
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
    /// Values in `obs` and in `next_obs` (the run's `obs_dim`).
    pub obs_len: u16,
    /// [`TERMINATED`] and [`TRUNCATED`] bits.
    pub flags: u8,
    /// Zero.
    pub _pad: [u8; 5],
}

impl TransitionHeader {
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
}

/// The one place words are reinterpreted as a header and floats.
mod cast {
    use super::{HEADER_WORDS, TransitionHeader, TransitionWord};

    const _: () = assert!(size_of::<TransitionHeader>() == HEADER_WORDS * size_of::<TransitionWord>());
    const _: () = assert!(align_of::<TransitionHeader>() <= align_of::<TransitionWord>());
    const _: () = assert!(align_of::<f32>() <= align_of::<TransitionWord>() && size_of::<TransitionWord>() == 8);

    /// One transition's words as its header and its `2·d` floats.
    ///
    /// # Panics
    /// If `words` is shorter than a header.
    pub(super) fn parts(words: &[TransitionWord]) -> (&TransitionHeader, &[f32]) {
        let (head, body) = words.split_at(HEADER_WORDS);
        // SAFETY: `head` is 32 initialised bytes aligned to 8, the size and (at
        // most) the alignment of `TransitionHeader` (checked above), which is
        // `repr(C)` of integers, floats and a byte array: every bit pattern is a
        // valid value. `body` is `body.len() · 8` initialised bytes aligned to
        // 8 ≥ align of f32, any bit pattern a valid f32. Both borrow `words`,
        // so they live no longer and the memory is not written meanwhile.
        unsafe {
            (
                &*head.as_ptr().cast::<TransitionHeader>(),
                std::slice::from_raw_parts(body.as_ptr().cast::<f32>(), body.len() * 2),
            )
        }
    }

    /// As [`parts`], mutably.
    ///
    /// # Panics
    /// If `words` is shorter than a header.
    pub(super) fn parts_mut(words: &mut [TransitionWord]) -> (&mut TransitionHeader, &mut [f32]) {
        let (head, body) = words.split_at_mut(HEADER_WORDS);
        // SAFETY: as in `parts`; in addition every value written through the
        // header or the floats is a valid bit pattern for the words, and the
        // two borrows are of disjoint halves of `words`, borrowed exclusively.
        unsafe {
            (
                &mut *head.as_mut_ptr().cast::<TransitionHeader>(),
                std::slice::from_raw_parts_mut(body.as_mut_ptr().cast::<f32>(), body.len() * 2),
            )
        }
    }
}

/// Fill `slot` (one transition's [`stride_words`]`(obs.len())` words of a
/// batch, loaned or not) with `header`, `obs` and `next_obs`. `obs_len` is set
/// to `obs.len()` and the padding to zero, whatever `header` says.
///
/// # Panics
/// If `slot` is not `stride_words(obs.len())` words or `next_obs` is not as
/// long as `obs` (a programming error, never a peer's).
pub fn write_transition(slot: &mut [TransitionWord], header: &TransitionHeader, obs: &[f32], next_obs: &[f32]) {
    let d = obs.len();
    assert!(slot.len() == stride_words(d) && next_obs.len() == d, "a slot of {} words for d = {d}", slot.len());
    let (h, floats) = cast::parts_mut(slot);
    *h = TransitionHeader { obs_len: d as u16, _pad: [0; 5], ..*header };
    floats[..d].copy_from_slice(obs);
    floats[d..].copy_from_slice(next_obs);
}

/// A borrowed view of one transition in a slice of words. It dereferences to
/// its header (`t.action`, `t.done()`).
#[derive(Debug, Clone, Copy)]
pub struct TransitionRef<'a> {
    /// The fixed fields.
    pub header: &'a TransitionHeader,
    /// `s`, the observation the action was chosen on.
    pub obs: &'a [f32],
    /// `s'`, the observation after the step (the final one if the episode ended).
    pub next_obs: &'a [f32],
    words: &'a [TransitionWord],
}

impl<'a> TransitionRef<'a> {
    /// View `words`, one whole transition (its length gives `d`).
    ///
    /// # Panics
    /// If `words` is shorter than a header.
    pub fn new(words: &'a [TransitionWord]) -> Self {
        let (header, floats) = cast::parts(words);
        let (obs, next_obs) = floats.split_at(floats.len() / 2);
        TransitionRef { header, obs, next_obs, words }
    }

    /// Its words, as published (to copy it whole).
    pub fn words(&self) -> &'a [TransitionWord] {
        self.words
    }
}

impl std::ops::Deref for TransitionRef<'_> {
    type Target = TransitionHeader;

    fn deref(&self) -> &TransitionHeader {
        self.header
    }
}

/// A slice of words that is not a whole number of transitions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("a batch of {words} words is not a whole number of {stride}-word transitions (observation size {d})")]
pub struct BatchLengthError {
    /// The words received.
    pub words: usize,
    /// Words per transition.
    pub stride: usize,
    /// The run's observation size.
    pub d: usize,
}

/// A received batch: whole transitions of observation size `d`.
#[derive(Debug, Clone, Copy)]
pub struct Batch<'a> {
    words: &'a [TransitionWord],
    d: usize,
}

impl<'a> Batch<'a> {
    /// View `words` as transitions of observation size `d`.
    ///
    /// # Errors
    /// Its length is not a multiple of [`stride_words`]`(d)`: a peer with another
    /// observation size or another layout.
    pub fn new(words: &'a [TransitionWord], d: usize) -> Result<Self, BatchLengthError> {
        let stride = stride_words(d);
        if words.len().is_multiple_of(stride) {
            Ok(Batch { words, d })
        } else {
            Err(BatchLengthError { words: words.len(), stride, d })
        }
    }

    /// Transitions in the batch.
    pub fn len(&self) -> usize {
        self.words.len() / stride_words(self.d)
    }

    /// No transition.
    pub fn is_empty(&self) -> bool {
        self.words.is_empty()
    }

    /// Its transitions, in order.
    pub fn iter(&self) -> impl Iterator<Item = TransitionRef<'a>> + use<'a> {
        self.words.chunks_exact(stride_words(self.d)).map(TransitionRef::new)
    }
}

/// A transition that owns its observations (tests, tools; never a hot path).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OwnedTransition {
    /// The fixed fields (`obs_len` is set from `obs` when written).
    pub header: TransitionHeader,
    /// `s`.
    pub obs: Vec<f32>,
    /// `s'`, as long as `obs`.
    pub next_obs: Vec<f32>,
}

impl OwnedTransition {
    /// `header` with zero observations of size `d` (`obs_len` set to `d`).
    pub fn zeros(header: TransitionHeader, d: usize) -> Self {
        OwnedTransition {
            header: TransitionHeader { obs_len: d as u16, ..header },
            obs: vec![0.0; d],
            next_obs: vec![0.0; d],
        }
    }

    /// A copy of a view.
    pub fn of(t: &TransitionRef<'_>) -> Self {
        OwnedTransition { header: *t.header, obs: t.obs.to_vec(), next_obs: t.next_obs.to_vec() }
    }

    /// Append its words to `out` (see [`write_transition`]).
    pub fn append_to(&self, out: &mut Vec<TransitionWord>) {
        let start = out.len();
        out.resize(start + stride_words(self.obs.len()), TransitionWord::default());
        write_transition(&mut out[start..], &self.header, &self.obs, &self.next_obs);
    }

    /// The words of a batch of `ts` (all of one observation size).
    pub fn batch(ts: &[OwnedTransition]) -> Vec<TransitionWord> {
        let mut out = Vec::new();
        for t in ts {
            t.append_to(&mut out);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{align_of, offset_of, size_of};

    #[test]
    fn the_header_is_the_documented_one() {
        assert_eq!((size_of::<TransitionWord>(), align_of::<TransitionWord>()), (8, 8));
        assert_eq!((size_of::<TransitionHeader>(), align_of::<TransitionHeader>()), (32, 8));
        assert_eq!(offset_of!(TransitionHeader, weights_version), 0);
        assert_eq!(offset_of!(TransitionHeader, reward), 8);
        assert_eq!(offset_of!(TransitionHeader, behaviour_prob), 12);
        assert_eq!(offset_of!(TransitionHeader, action), 16);
        assert_eq!(offset_of!(TransitionHeader, actor), 20);
        assert_eq!(offset_of!(TransitionHeader, env), 22);
        assert_eq!(offset_of!(TransitionHeader, obs_len), 24);
        assert_eq!(offset_of!(TransitionHeader, flags), 26);
        assert_eq!(offset_of!(TransitionHeader, _pad), 27);
    }

    /// Little-endian bytes of a slice of words (as a recording stores them).
    fn bytes(words: &[TransitionWord]) -> Vec<u8> {
        words.iter().flat_map(|w| w.bits.to_le_bytes()).collect()
    }

    #[test]
    fn every_observation_size_lands_at_its_documented_offsets() {
        for d in [1usize, 2, 6, 100, 512, 1024] {
            assert_eq!(stride_words(d) * 8, 32 + 8 * d, "d = {d}");
            let header = TransitionHeader {
                weights_version: 0x0102_0304_0506_0708,
                reward: -1.5,
                behaviour_prob: 0.25,
                action: 255,
                actor: 0x0a0b,
                env: 0x0c0d,
                obs_len: 9999,
                flags: TRUNCATED,
                _pad: [7; 5],
            };
            let obs: Vec<f32> = (0..d).map(|i| i as f32 + 0.5).collect();
            let next: Vec<f32> = (0..d).map(|i| -(i as f32) - 0.25).collect();
            let mut slot = vec![TransitionWord { bits: u64::MAX }; stride_words(d)];
            write_transition(&mut slot, &header, &obs, &next);
            let b = bytes(&slot);
            assert_eq!(b.len(), 32 + 8 * d);
            assert_eq!(b[0..8], 0x0102_0304_0506_0708u64.to_le_bytes());
            assert_eq!(b[8..12], (-1.5f32).to_le_bytes());
            assert_eq!(b[12..16], 0.25f32.to_le_bytes());
            assert_eq!(b[16..20], 255u32.to_le_bytes());
            assert_eq!((&b[20..22], &b[22..24]), (&[0x0b, 0x0a][..], &[0x0d, 0x0c][..]));
            assert_eq!(b[24..26], (d as u16).to_le_bytes(), "obs_len is d");
            assert_eq!((b[26], &b[27..32]), (TRUNCATED, &[0u8; 5][..]), "flags, zero padding");
            for i in 0..d {
                assert_eq!(b[32 + 4 * i..36 + 4 * i], obs[i].to_le_bytes(), "obs[{i}], d = {d}");
                assert_eq!(b[32 + 4 * d + 4 * i..36 + 4 * d + 4 * i], next[i].to_le_bytes(), "next_obs[{i}]");
            }
            // And back through the view.
            let t = TransitionRef::new(&slot);
            assert_eq!((t.obs, t.next_obs), (&obs[..], &next[..]));
            assert_eq!((t.weights_version, t.action, t.actor, t.env), (0x0102_0304_0506_0708, 255, 0x0a0b, 0x0c0d));
            assert!(t.truncated() && !t.terminated() && t.done());
        }
    }

    #[test]
    fn a_batch_round_trips_and_a_ragged_one_is_refused() {
        let d = 100;
        let ts: Vec<OwnedTransition> = (0..5u32)
            .map(|i| {
                let mut t =
                    OwnedTransition::zeros(TransitionHeader { action: i, env: i as u16, ..Default::default() }, d);
                t.obs.iter_mut().enumerate().for_each(|(j, v)| *v = (i * 1000 + j as u32) as f32);
                t.next_obs.iter_mut().enumerate().for_each(|(j, v)| *v = -((i * 1000 + j as u32) as f32));
                t
            })
            .collect();
        let words = OwnedTransition::batch(&ts);
        let batch = Batch::new(&words, d).unwrap();
        assert_eq!(batch.len(), 5);
        let back: Vec<OwnedTransition> = batch.iter().map(|t| OwnedTransition::of(&t)).collect();
        assert_eq!(back, ts);
        let err = Batch::new(&words[..words.len() - 1], d).unwrap_err();
        assert_eq!(err, BatchLengthError { words: 5 * 104 - 1, stride: 104, d: 100 });
        assert!(err.to_string().contains("not a whole number of 104-word transitions"), "{err}");
        assert!(Batch::new(&words, 7).is_err(), "another observation size does not divide it");
        assert!(Batch::new(&[], d).unwrap().is_empty());
    }
}
