//! Persistent state as named values: what a checkpoint stores of a network,
//! its optimiser, a random stream, a schedule. Keys are dotted paths
//! (`agent.q.adam.m`); each owner writes its parts under a prefix and reads
//! them back, and a missing or misshapen part is an error naming its key.
//!
//! ```
//! use rlcore::state::State;
//! let mut s = State::default();
//! s.put_f32s("w", &[1.0, 2.0]);
//! s.put_u64("t", 7);
//! let mut w = [0.0; 2];
//! s.get_f32s_into("w", &mut w).unwrap();
//! assert_eq!((w, s.get_u64("t").unwrap()), ([1.0, 2.0], 7));
//! assert!(s.get_u64("missing").is_err());
//! ```

use crate::nn::Adam;
use crate::rng::Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Named buffers and numbers.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct State {
    f32s: BTreeMap<String, Vec<f32>>,
    bytes: BTreeMap<String, Vec<u8>>,
    u64s: BTreeMap<String, u64>,
    f64s: BTreeMap<String, f64>,
}

/// A part of a state is missing or has the wrong size.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StateError {
    /// No value under this key.
    #[error("checkpoint has no '{0}'")]
    Missing(String),
    /// A buffer of the wrong length.
    #[error("checkpoint's '{key}' has {found} values, {expected} expected")]
    Length {
        /// The key.
        key: String,
        /// Its length.
        found: usize,
        /// The length needed.
        expected: usize,
    },
}

impl State {
    /// Store `v` under `key`.
    pub fn put_f32s(&mut self, key: &str, v: &[f32]) {
        self.f32s.insert(key.to_string(), v.to_vec());
    }

    /// Store bytes under `key`.
    pub fn put_bytes(&mut self, key: &str, v: &[u8]) {
        self.bytes.insert(key.to_string(), v.to_vec());
    }

    /// Store a counter under `key`.
    pub fn put_u64(&mut self, key: &str, v: u64) {
        self.u64s.insert(key.to_string(), v);
    }

    /// Store a number under `key` (an `f32` round-trips exactly).
    pub fn put_f64(&mut self, key: &str, v: f64) {
        self.f64s.insert(key.to_string(), v);
    }

    /// The buffer under `key`.
    ///
    /// # Errors
    /// [`StateError::Missing`].
    pub fn get_f32s(&self, key: &str) -> Result<&[f32], StateError> {
        self.f32s.get(key).map(Vec::as_slice).ok_or_else(|| StateError::Missing(key.to_string()))
    }

    /// Copy the buffer under `key` into `out`, which it must fit exactly.
    ///
    /// # Errors
    /// Missing, or of another length.
    pub fn get_f32s_into(&self, key: &str, out: &mut [f32]) -> Result<(), StateError> {
        let v = self.get_f32s(key)?;
        if v.len() != out.len() {
            return Err(StateError::Length { key: key.to_string(), found: v.len(), expected: out.len() });
        }
        out.copy_from_slice(v);
        Ok(())
    }

    /// The bytes under `key`.
    ///
    /// # Errors
    /// [`StateError::Missing`].
    pub fn get_bytes(&self, key: &str) -> Result<&[u8], StateError> {
        self.bytes.get(key).map(Vec::as_slice).ok_or_else(|| StateError::Missing(key.to_string()))
    }

    /// The counter under `key`.
    ///
    /// # Errors
    /// [`StateError::Missing`].
    pub fn get_u64(&self, key: &str) -> Result<u64, StateError> {
        self.u64s.get(key).copied().ok_or_else(|| StateError::Missing(key.to_string()))
    }

    /// The number under `key`.
    ///
    /// # Errors
    /// [`StateError::Missing`].
    pub fn get_f64(&self, key: &str) -> Result<f64, StateError> {
        self.f64s.get(key).copied().ok_or_else(|| StateError::Missing(key.to_string()))
    }

    /// Whether anything is stored under `key` (any kind).
    pub fn has(&self, key: &str) -> bool {
        self.f32s.contains_key(key)
            || self.bytes.contains_key(key)
            || self.u64s.contains_key(key)
            || self.f64s.contains_key(key)
    }
}

/// Store `rng`'s exact position under `key` (seed, stream, word position).
pub fn put_rng(s: &mut State, key: &str, rng: &Rng) {
    s.put_bytes(&format!("{key}.seed"), &rng.get_seed());
    s.put_u64(&format!("{key}.stream"), rng.get_stream());
    let pos = rng.get_word_pos();
    s.put_u64(&format!("{key}.pos_hi"), (pos >> 64) as u64);
    s.put_u64(&format!("{key}.pos_lo"), pos as u64);
}

/// The random stream stored under `key`, at the position it was stored at.
///
/// # Errors
/// A part is missing or the seed is not 32 bytes.
pub fn get_rng(s: &State, key: &str) -> Result<Rng, StateError> {
    use rand::SeedableRng;
    let seed_key = format!("{key}.seed");
    let bytes = s.get_bytes(&seed_key)?;
    let seed: [u8; 32] =
        bytes.try_into().map_err(|_| StateError::Length { key: seed_key.clone(), found: bytes.len(), expected: 32 })?;
    let mut rng = Rng::from_seed(seed);
    rng.set_stream(s.get_u64(&format!("{key}.stream"))?);
    let pos =
        (u128::from(s.get_u64(&format!("{key}.pos_hi"))?) << 64) | u128::from(s.get_u64(&format!("{key}.pos_lo"))?);
    rng.set_word_pos(pos);
    Ok(rng)
}

impl Adam {
    /// Store the learning rate, moments and step count under `key`.
    pub fn save(&self, s: &mut State, key: &str) {
        let (lr, m, v, t) = self.parts();
        s.put_f64(&format!("{key}.lr"), f64::from(lr));
        s.put_f32s(&format!("{key}.m"), m);
        s.put_f32s(&format!("{key}.v"), v);
        s.put_u64(&format!("{key}.t"), t);
    }

    /// Restore what [`Adam::save`] stored under `key`.
    ///
    /// # Errors
    /// A part is missing or of another size.
    pub fn load(&mut self, s: &State, key: &str) -> Result<(), StateError> {
        let lr = s.get_f64(&format!("{key}.lr"))? as f32;
        let t = s.get_u64(&format!("{key}.t"))?;
        let (m, v) = self.moments_mut(lr, t);
        s.get_f32s_into(&format!("{key}.m"), m)?;
        s.get_f32s_into(&format!("{key}.v"), v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng as _;

    #[test]
    fn a_random_stream_resumes_where_it_was() {
        let mut rng = crate::rng::seeded(9);
        let _: [u64; 5] = rng.random();
        let mut s = State::default();
        put_rng(&mut s, "r", &rng);
        let mut back = get_rng(&s, "r").unwrap();
        assert_eq!(rng.random::<u64>(), back.random::<u64>());
        assert_eq!(get_rng(&s, "x").unwrap_err(), StateError::Missing("x.seed".into()));
    }
}
