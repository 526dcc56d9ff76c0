//! Messages as raw bytes: the bridge forwards what iceoryx2 holds without
//! interpreting it, so it needs to view a message (or a slice of them) as
//! its bytes and to fill a loaned shared-memory slice from bytes that came
//! over the network. [`Plain`] marks the types for which both are sound.

use std::mem::{MaybeUninit, size_of};

/// A `#[repr(C)]` type whose every byte is initialised (padding spelled out
/// as fields) and for which every bit pattern is a valid value: integers,
/// floats and arrays of them. Such a value can be read from, and written as,
/// its bytes.
///
/// # Safety
/// Implement only for types that satisfy the above; the bridge copies bytes
/// from the network into them.
pub unsafe trait Plain: Copy + 'static {}

// SAFETY: every message of `protocol` is #[repr(C)] with explicit padding
// fields and only integer, float and byte-array fields.
unsafe impl Plain for protocol::TransitionWord {}
// SAFETY: as above.
unsafe impl Plain for protocol::EpisodeResult {}
// SAFETY: as above.
unsafe impl Plain for protocol::Credit {}
// SAFETY: as above.
unsafe impl Plain for protocol::Control {}
// SAFETY: as above.
unsafe impl Plain for protocol::Status {}
// SAFETY: as above.
unsafe impl Plain for protocol::Silence {}
// SAFETY: as above.
unsafe impl Plain for protocol::RunSpec {}
// SAFETY: as above.
unsafe impl Plain for protocol::WeightsHeader {}
// SAFETY: a float; every bit pattern is one.
unsafe impl Plain for f32 {}

/// The bytes of `values`.
pub fn bytes_of<T: Plain>(values: &[T]) -> &[u8] {
    // SAFETY: T is Plain, so all of its bytes are initialised; the length
    // is that of the slice in bytes.
    unsafe { std::slice::from_raw_parts(values.as_ptr().cast::<u8>(), std::mem::size_of_val(values)) }
}

/// One value read from the first `size_of::<T>()` bytes of `bytes`
/// (unaligned); `None` if `bytes` is not exactly that long.
pub fn read<T: Plain>(bytes: &[u8]) -> Option<T> {
    if bytes.len() != size_of::<T>() {
        return None;
    }
    // SAFETY: the length was checked, T is Plain (any bit pattern is valid),
    // and read_unaligned has no alignment requirement.
    Some(unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) })
}

/// How many `T` `bytes` holds; `None` if its length is not a whole number of them.
pub fn count<T: Plain>(bytes: &[u8]) -> Option<usize> {
    let size = size_of::<T>();
    (size > 0 && bytes.len().is_multiple_of(size)).then_some(bytes.len() / size)
}

/// Fill `dst` with `src` (exactly `dst.len() * size_of::<T>()` bytes).
///
/// # Panics
/// Never for a caller that checked the length with [`count`]; a mismatched
/// length is a programming error and asserts.
pub fn fill<T: Plain>(dst: &mut [MaybeUninit<T>], src: &[u8]) {
    fill_from(dst, [src]);
}

/// Fill `dst` with the bytes of `parts`, one after the other (together
/// exactly `dst.len() * size_of::<T>()` bytes): a message that arrived in
/// several buffers goes into shared memory without being joined first.
///
/// # Panics
/// As [`fill`]: the caller checks the total length.
pub fn fill_from<'a, T: Plain>(dst: &mut [MaybeUninit<T>], parts: impl IntoIterator<Item = &'a [u8]>) {
    let total = std::mem::size_of_val(dst);
    let out = dst.as_mut_ptr().cast::<u8>();
    let mut at = 0;
    for part in parts {
        assert!(at + part.len() <= total, "fill: the caller checks the length");
        // SAFETY: `at + part.len()` is within dst (asserted), the regions
        // cannot overlap (one is a loaned sample, the other a received
        // buffer), and T is Plain, so any bytes make valid values.
        unsafe { std::ptr::copy_nonoverlapping(part.as_ptr(), out.add(at), part.len()) }
        at += part.len();
    }
    assert_eq!(at, total, "fill: the caller checks the length");
}

/// The bytes of `parts` after the first `skip`, as slices of them.
pub fn skip_bytes<'a>(parts: impl IntoIterator<Item = &'a [u8]>, mut skip: usize) -> impl Iterator<Item = &'a [u8]> {
    parts.into_iter().filter_map(move |p| {
        let rest = p.get(skip.min(p.len())..).unwrap_or_default();
        skip = skip.saturating_sub(p.len());
        (!rest.is_empty()).then_some(rest)
    })
}

/// Copy the first bytes of `parts` into `dst`, as many as fit; returns how
/// many were copied.
pub fn prefix<'a>(parts: impl IntoIterator<Item = &'a [u8]>, dst: &mut [u8]) -> usize {
    let mut at = 0;
    for p in parts {
        let n = p.len().min(dst.len() - at);
        dst[at..at + n].copy_from_slice(&p[..n]);
        at += n;
        if at == dst.len() {
            break;
        }
    }
    at
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_transition_batch_goes_through_bytes_unchanged() {
        let h = protocol::TransitionHeader { reward: -1.0, action: 2, actor: 3, env: 1, ..Default::default() };
        let stride = protocol::stride_words(6);
        let mut batch = vec![protocol::TransitionWord::default(); 2 * stride];
        protocol::write_transition(&mut batch[..stride], &h, &[0.5; 6], &[1.5; 6]);
        protocol::write_transition(
            &mut batch[stride..],
            &protocol::TransitionHeader { action: 1, ..h },
            &[2.5; 6],
            &[3.5; 6],
        );
        let bytes = bytes_of(&batch);
        assert_eq!(bytes.len(), 160);
        assert_eq!(count::<protocol::TransitionWord>(bytes), Some(20));
        assert_eq!(count::<protocol::TransitionWord>(&bytes[..159]), None);
        let mut out = vec![MaybeUninit::<protocol::TransitionWord>::uninit(); 2 * stride];
        fill(&mut out, bytes);
        // SAFETY: fill wrote every word.
        let out: Vec<_> = out.into_iter().map(|t| unsafe { t.assume_init() }).collect();
        assert_eq!(out, batch);
        assert_eq!(read::<protocol::TransitionWord>(&bytes[80..88]), Some(batch[stride]));
        assert_eq!(read::<protocol::TransitionWord>(&bytes[1..8]), None);
    }

    #[test]
    fn a_message_in_several_buffers_fills_as_if_joined() {
        let values: Vec<f32> = (0..10).map(|i| i as f32 * 0.5 - 1.0).collect();
        let bytes = bytes_of(&values);
        // A 6-byte frame head, then the values cut at odd places.
        let head = [9u8; 6];
        let joined: Vec<u8> = head.iter().chain(bytes).copied().collect();
        let parts: Vec<&[u8]> = vec![&joined[..4], &joined[4..7], &joined[7..7], &joined[7..30], &joined[30..]];
        let mut out = vec![MaybeUninit::<f32>::uninit(); 10];
        fill_from(&mut out, skip_bytes(parts.iter().copied(), 6));
        // SAFETY: fill_from wrote every value (it asserts the length).
        let out: Vec<f32> = out.into_iter().map(|v| unsafe { v.assume_init() }).collect();
        assert_eq!(out, values);
        let mut first = [0u8; 8];
        assert_eq!(prefix(parts.iter().copied(), &mut first), 8);
        assert_eq!(first[..], joined[..8]);
        let mut all = [0u8; 64];
        assert_eq!(prefix(parts.iter().copied(), &mut all), joined.len());
        assert_eq!(skip_bytes(parts.iter().copied(), 100).count(), 0);
    }

    #[test]
    #[should_panic(expected = "the caller checks the length")]
    fn too_few_bytes_assert() {
        let mut out = vec![MaybeUninit::<f32>::uninit(); 2];
        fill_from(&mut out, [&[0u8; 4][..], &[0u8; 3][..]]);
    }
}
