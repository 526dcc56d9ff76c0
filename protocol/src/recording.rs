//! Recorded transitions: the `.tdat` file an actor writes with `--record`
//! (one per actor, `actor-<i>.tdat`), and its reader.
//!
//! The file is a short preamble, a header, then chunks, each one batch of
//! transitions as the actor published it. Every part carries its length and
//! a CRC32, so a file cut short by a crash keeps every whole chunk (the
//! reader reports the torn tail: a last chunk that runs past the end, with
//! no sound chunk after it), and a damaged chunk is found, named by its
//! byte offset, and with `skip_corrupt` skipped to the next good one.
//!
//! ```text
//! preamble  8 B   "RLTDAT" (6 bytes), format version u16 LE (= 2)
//! header          length u32 LE, CRC32 u32 LE of the body, body = bincode(RecordingHeader)
//! chunk*          "CHNK" (4 bytes), length u32 LE, CRC32 u32 LE of the body,
//!                 body = n transitions, each its 32 + 8·d wire bytes
//! ```
//!
//! A chunk's body is the published batch itself: every transition exactly
//! as it crossed shared memory (see `protocol::transition`), with `d` the
//! header's `obs_dim`, so a record is byte for byte the published one. The
//! header is bincode 2 with `config::standard().with_fixed_int_encoding()`:
//! little-endian, fixed-width integers, a `String` as a u64 length and its
//! bytes, a struct as its fields in order. The exact layout is in
//! `protocol/README.md`. Version 1 files (fixed 74-byte bincode records) are
//! refused with an error that names both versions.
//!
//! ```
//! use protocol::recording::{RecordingHeader, RecordingReader, RecordingWriter};
//! let path = std::env::temp_dir().join(format!("doc-{}.tdat", std::process::id()));
//! let header = RecordingHeader::new("acrobot-v1", (6, 3), protocol::AlgoId::Dqn, 1, 0);
//! let mut w = RecordingWriter::create(&path, &header).unwrap();
//! let t = protocol::OwnedTransition::zeros(Default::default(), 6);
//! w.append(&protocol::OwnedTransition::batch(&[t])).unwrap();
//! drop(w);
//! let mut r = RecordingReader::open(&path).unwrap();
//! assert_eq!((r.header().env.as_str(), r.obs_dim()), ("acrobot-v1", 6));
//! let chunk = r.next_chunk(false).unwrap().unwrap();
//! assert_eq!(protocol::Batch::new(&chunk, r.obs_dim()).unwrap().len(), 1);
//! assert!(r.next_chunk(false).unwrap().is_none());
//! # std::fs::remove_file(&path).unwrap();
//! ```

use crate::framed::{FrameError, FrameFormat, LengthField};
use crate::{ACTIONS_MAX, AlgoId, OBS_MAX, TransitionWord, stride_words};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The first six bytes of every recording.
pub const MAGIC: [u8; 6] = *b"RLTDAT";
/// The format version this code writes and reads.
pub const FORMAT_VERSION: u16 = 2;
/// The first four bytes of every chunk.
pub const CHUNK_MAGIC: [u8; 4] = *b"CHNK";
/// Bytes of a chunk's frame before its body.
pub const CHUNK_FRAME: usize = 12;
/// The largest body a chunk may have (larger lengths are corruption).
pub const MAX_CHUNK: usize = 16 << 20;

/// The preamble and header: [`MAGIC`] and [`FORMAT_VERSION`] are the frame's
/// magic, then the header body's length (u32) and CRC.
const HEADER: FrameFormat = FrameFormat {
    magic: &[
        MAGIC[0],
        MAGIC[1],
        MAGIC[2],
        MAGIC[3],
        MAGIC[4],
        MAGIC[5],
        FORMAT_VERSION as u8,
        (FORMAT_VERSION >> 8) as u8,
    ],
    length: LengthField::U32,
    max_body: MAX_CHUNK,
};

/// A chunk: [`CHUNK_MAGIC`], the body's length (u32, at most [`MAX_CHUNK`]) and CRC.
const CHUNK: FrameFormat = FrameFormat { magic: &CHUNK_MAGIC, length: LengthField::U32, max_body: MAX_CHUNK };

/// bincode's settings. The limit makes a corrupt length (a string or vector
/// "of 2⁶⁴ items" whose CRC happens to match) an error instead of a huge
/// allocation: the fuzzer found that one.
fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_fixed_int_encoding().with_limit::<MAX_CHUNK>()
}

/// What a recording is of.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RecordingHeader {
    /// Environment spelling (`acrobot-v1`).
    pub env: String,
    /// Observation size `d` (1 to [`OBS_MAX`]): each record is `32 + 8·d` bytes.
    pub obs_dim: u16,
    /// Number of actions.
    pub n_actions: u16,
    /// The algorithm the actor acted for (`dqn`).
    pub algo: String,
    /// The run seed.
    pub seed: u64,
    /// The actor that wrote it.
    pub actor: u16,
    /// Seconds since the Unix epoch when the file was created.
    pub created_unix_s: u64,
}

impl RecordingHeader {
    /// A header for actor `actor` of a run of `algo` on `env` (whose
    /// observations and actions number `(obs_dim, n_actions)`) with `seed`,
    /// made now.
    pub fn new(env: &str, (obs_dim, n_actions): (usize, usize), algo: AlgoId, seed: u64, actor: u16) -> Self {
        RecordingHeader {
            env: env.to_string(),
            obs_dim: obs_dim as u16,
            n_actions: n_actions as u16,
            algo: algo.to_string(),
            seed,
            actor,
            created_unix_s: crate::unix_ns() / 1_000_000_000,
        }
    }
}

/// Why a recording cannot be written or read. Every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// Reading or writing failed.
    #[error("{path}: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        cause: std::io::Error,
    },
    /// `--record DIR` names something that is not a directory.
    #[error("--record {path}: not a directory (a recording directory holds one actor-<i>.tdat per actor)")]
    NotADirectory {
        /// What was given.
        path: PathBuf,
    },
    /// The file does not start with `RLTDAT`.
    #[error("{path}: not a transitions recording (wrong magic bytes)")]
    BadMagic {
        /// The file.
        path: PathBuf,
    },
    /// A format version this code does not know.
    #[error("{path}: recording format version {version}, this program reads version {FORMAT_VERSION}")]
    UnknownVersion {
        /// The file.
        path: PathBuf,
        /// The version found.
        version: u16,
    },
    /// The file ends inside its preamble or header.
    #[error("{path}: truncated header ({len} bytes)")]
    TruncatedHeader {
        /// The file.
        path: PathBuf,
        /// The file's length.
        len: usize,
    },
    /// The header fails its CRC or does not decode.
    #[error("{path}: corrupt header")]
    CorruptHeader {
        /// The file.
        path: PathBuf,
    },
    /// The header's observation size is not one a transition can have.
    #[error("{path}: the header says {obs_dim} observations, a transition carries 1 to {OBS_MAX}")]
    ObsDim {
        /// The file.
        path: PathBuf,
        /// What the header says.
        obs_dim: u16,
    },
    /// The header's action count is not one a run can have.
    #[error("{path}: the header says {n_actions} actions, a run has 1 to {ACTIONS_MAX}")]
    NActions {
        /// The file.
        path: PathBuf,
        /// What the header says.
        n_actions: u16,
    },
    /// A chunk fails its check (and corrupt chunks are not to be skipped).
    #[error("{path}: corrupt chunk at byte offset {offset} ({why}); --skip-corrupt skips it")]
    CorruptChunk {
        /// The file.
        path: PathBuf,
        /// Where the chunk starts.
        offset: usize,
        /// What is wrong.
        why: &'static str,
    },
    /// The header's observation size or action count is not its environment's.
    #[error("{path}: the header says {found} {what}, but {env} has {expected}")]
    WrongShape {
        /// The file.
        path: PathBuf,
        /// Its environment.
        env: String,
        /// `observations` or `actions`.
        what: &'static str,
        /// What the header says.
        found: usize,
        /// What the environment has.
        expected: usize,
    },
    /// The header's `algo` is not one of the algorithms' spellings.
    #[error("{path}: unknown algorithm '{algo}' in the header")]
    UnknownAlgo {
        /// The file.
        path: PathBuf,
        /// What it says.
        algo: String,
    },
    /// The recording is of another environment than the one asked for.
    #[error("{path}: a recording of {found}, not {expected}")]
    WrongEnv {
        /// The file.
        path: PathBuf,
        /// Its environment.
        found: String,
        /// The one asked for.
        expected: String,
    },
}

/// Damage a reader found and stepped over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Damage {
    /// The file ends inside a chunk (a writer killed mid-write): `bytes`
    /// from `offset` on were ignored.
    TornTail {
        /// Where the partial chunk starts.
        offset: usize,
        /// Its bytes.
        bytes: usize,
    },
    /// A chunk failed its check and was skipped (`skip_corrupt`).
    Corrupt {
        /// Where it starts.
        offset: usize,
        /// Bytes skipped to the next good chunk (or the end).
        skipped: usize,
    },
}

impl std::fmt::Display for Damage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Damage::TornTail { offset, bytes } => write!(f, "torn tail: {bytes} bytes from offset {offset} ignored"),
            Damage::Corrupt { offset, skipped } => {
                write!(f, "corrupt chunk at offset {offset}: {skipped} bytes skipped")
            }
        }
    }
}

/// Make `dir` the directory recordings go to: created if missing (with its
/// parents), refused if it is a file.
///
/// # Errors
/// [`RecordingError::NotADirectory`], or the I/O error of creating it.
pub fn recording_dir(dir: &Path) -> Result<(), RecordingError> {
    if dir.exists() && !dir.is_dir() {
        return Err(RecordingError::NotADirectory { path: dir.to_path_buf() });
    }
    std::fs::create_dir_all(dir).map_err(|cause| RecordingError::Io { path: dir.to_path_buf(), cause })
}

/// Appends chunks to a recording.
pub struct RecordingWriter {
    path: PathBuf,
    file: std::fs::File,
    stride: usize,
    buf: Vec<u8>,
    transitions: u64,
}

impl RecordingWriter {
    /// Create (or truncate) `path` and write its preamble and header.
    ///
    /// # Errors
    /// The file cannot be created or written.
    pub fn create(path: &Path, header: &RecordingHeader) -> Result<Self, RecordingError> {
        let io = |cause| RecordingError::Io { path: path.to_path_buf(), cause };
        let body = bincode::serde::encode_to_vec(header, config())
            .map_err(|e| io(std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string())))?;
        let mut head = Vec::with_capacity(HEADER.prefix_len() + body.len());
        HEADER.encode(&body, &mut head);
        let d = usize::from(header.obs_dim);
        if !(1..=OBS_MAX).contains(&d) {
            return Err(RecordingError::ObsDim { path: path.to_path_buf(), obs_dim: header.obs_dim });
        }
        let mut file = std::fs::File::create(path).map_err(io)?;
        file.write_all(&head).map_err(io)?;
        Ok(RecordingWriter { path: path.to_path_buf(), file, stride: stride_words(d), buf: Vec::new(), transitions: 0 })
    }

    /// Append `batch`, whole transitions of the header's `obs_dim` as
    /// published, as one chunk (one write; a batch larger than
    /// [`MAX_CHUNK`] is split into as many chunks as it takes).
    ///
    /// # Errors
    /// Writing failed, or `batch` is not a whole number of transitions.
    pub fn append(&mut self, batch: &[TransitionWord]) -> Result<(), RecordingError> {
        let io = |cause| RecordingError::Io { path: self.path.clone(), cause };
        if !batch.len().is_multiple_of(self.stride) {
            let why =
                format!("a batch of {} words is not a whole number of {}-word transitions", batch.len(), self.stride);
            return Err(io(std::io::Error::new(std::io::ErrorKind::InvalidInput, why)));
        }
        let per_chunk = (MAX_CHUNK / (8 * self.stride)) * self.stride;
        self.buf.clear();
        for part in batch.chunks(per_chunk) {
            let start = CHUNK.begin(&mut self.buf);
            self.buf.extend(part.iter().flat_map(|w| w.bits.to_le_bytes()));
            CHUNK.seal(&mut self.buf, start);
        }
        self.file.write_all(&self.buf).map_err(io)?;
        self.transitions += (batch.len() / self.stride) as u64;
        Ok(())
    }

    /// Transitions written so far.
    pub fn transitions(&self) -> u64 {
        self.transitions
    }

    /// Flush the file to disk.
    ///
    /// # Errors
    /// `fsync` failed.
    pub fn sync(&self) -> Result<(), RecordingError> {
        self.file.sync_data().map_err(|cause| RecordingError::Io { path: self.path.clone(), cause })
    }
}

/// Reads a recording chunk by chunk.
pub struct RecordingReader {
    path: PathBuf,
    data: Vec<u8>,
    pos: usize,
    header: RecordingHeader,
    damage: Vec<Damage>,
}

impl RecordingReader {
    /// Open `path` and check its preamble and header.
    ///
    /// # Errors
    /// It cannot be read, is not a recording, has an unknown version, or a
    /// truncated or corrupt header.
    pub fn open(path: &Path) -> Result<Self, RecordingError> {
        let data = std::fs::read(path).map_err(|cause| RecordingError::Io { path: path.to_path_buf(), cause })?;
        Self::from_bytes(path, data)
    }

    /// Read a recording held in memory (`path` names it in messages).
    ///
    /// # Errors
    /// As [`RecordingReader::open`].
    pub fn from_bytes(path: &Path, data: Vec<u8>) -> Result<Self, RecordingError> {
        let path = path.to_path_buf();
        if data.len() < MAGIC.len() {
            return Err(if MAGIC.starts_with(&data) {
                RecordingError::TruncatedHeader { path, len: data.len() }
            } else {
                RecordingError::BadMagic { path }
            });
        }
        if data[..MAGIC.len()] != MAGIC {
            return Err(RecordingError::BadMagic { path });
        }
        let truncated = |path: PathBuf, len| RecordingError::TruncatedHeader { path, len };
        let Some(version) = data.get(6..8).map(|b| u16::from_le_bytes([b[0], b[1]])) else {
            return Err(truncated(path, data.len()));
        };
        if version != FORMAT_VERSION {
            return Err(RecordingError::UnknownVersion { path, version });
        }
        let (body, pos) = match HEADER.decode(&data) {
            Ok(frame) => (frame.body, frame.len),
            Err(FrameError::Truncated) => return Err(truncated(path, data.len())),
            Err(FrameError::BadMagic | FrameError::TooLong | FrameError::Crc) => {
                return Err(RecordingError::CorruptHeader { path });
            }
        };
        let Ok((header, used)) = bincode::serde::decode_from_slice::<RecordingHeader, _>(body, config()) else {
            return Err(RecordingError::CorruptHeader { path });
        };
        if used != body.len() {
            return Err(RecordingError::CorruptHeader { path });
        }
        if !(1..=OBS_MAX).contains(&usize::from(header.obs_dim)) {
            return Err(RecordingError::ObsDim { path, obs_dim: header.obs_dim });
        }
        if !(1..=ACTIONS_MAX).contains(&usize::from(header.n_actions)) {
            return Err(RecordingError::NActions { path, n_actions: header.n_actions });
        }
        Ok(RecordingReader { path, data, pos, header, damage: Vec::new() })
    }

    /// What the recording is of.
    pub fn header(&self) -> &RecordingHeader {
        &self.header
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Check the recording is of `env`.
    ///
    /// # Errors
    /// [`RecordingError::WrongEnv`].
    pub fn expect_env(&self, env: &str) -> Result<(), RecordingError> {
        if self.header.env == env {
            Ok(())
        } else {
            Err(RecordingError::WrongEnv {
                path: self.path.clone(),
                found: self.header.env.clone(),
                expected: env.to_string(),
            })
        }
    }

    /// Check the header's observation size and action count are
    /// `(obs_dim, n_actions)`, its environment's, and that its `algo` is one
    /// of [`AlgoId`]'s spellings.
    ///
    /// # Errors
    /// [`RecordingError::WrongShape`], naming both values;
    /// [`RecordingError::UnknownAlgo`].
    pub fn expect_shape(&self, (obs_dim, n_actions): (usize, usize)) -> Result<(), RecordingError> {
        let h = &self.header;
        for (what, found, expected) in
            [("observations", usize::from(h.obs_dim), obs_dim), ("actions", usize::from(h.n_actions), n_actions)]
        {
            if found != expected {
                return Err(RecordingError::WrongShape {
                    path: self.path.clone(),
                    env: h.env.clone(),
                    what,
                    found,
                    expected,
                });
            }
        }
        if h.algo.parse::<AlgoId>().is_err() {
            return Err(RecordingError::UnknownAlgo { path: self.path.clone(), algo: h.algo.clone() });
        }
        Ok(())
    }

    /// The observation size of its transitions (the header's, checked to be
    /// 1 to [`OBS_MAX`]): view a chunk with `protocol::Batch::new(&chunk, obs_dim)`.
    pub fn obs_dim(&self) -> usize {
        usize::from(self.header.obs_dim)
    }

    /// Damage found so far (a torn tail, skipped chunks).
    pub fn damage(&self) -> &[Damage] {
        &self.damage
    }

    /// The chunk at `at`, if it is whole and sound: its transitions' words and
    /// its length; `Err(why)` if it is damaged, `Ok(None)` if it is cut short.
    fn chunk_at(&self, at: usize) -> Result<Option<(Vec<TransitionWord>, usize)>, &'static str> {
        let (body, len) = match CHUNK.decode(&self.data[at..]) {
            Ok(frame) => (frame.body, frame.len),
            Err(FrameError::Truncated) => return Ok(None),
            Err(FrameError::BadMagic) => return Err("bad chunk magic"),
            Err(FrameError::TooLong) => return Err("impossible length"),
            Err(FrameError::Crc) => return Err("CRC mismatch"),
        };
        if !body.len().is_multiple_of(8 * stride_words(self.obs_dim())) {
            return Err("body not a whole number of transitions");
        }
        let words =
            body.chunks_exact(8).map(|b| TransitionWord { bits: u64::from_le_bytes(b.try_into().unwrap_or_default()) });
        Ok(Some((words.collect(), len)))
    }

    /// Where the first sound chunk at or after `from` starts (the end of the
    /// data if none does).
    fn next_sound_chunk(&self, from: usize) -> usize {
        (from..self.data.len())
            .find(|&at| self.data[at..].starts_with(&CHUNK_MAGIC) && matches!(self.chunk_at(at), Ok(Some(_))))
            .unwrap_or(self.data.len())
    }

    /// The next chunk's transitions, as published (whole transitions of
    /// [`RecordingReader::obs_dim`]); `None` at the end (a torn tail is
    /// recorded as [`Damage::TornTail`]). A damaged chunk is an error, or
    /// with `skip_corrupt` recorded as [`Damage::Corrupt`] and skipped to the
    /// next sound chunk.
    ///
    /// # Errors
    /// [`RecordingError::CorruptChunk`] (without `skip_corrupt`).
    pub fn next_chunk(&mut self, skip_corrupt: bool) -> Result<Option<Vec<TransitionWord>>, RecordingError> {
        loop {
            if self.pos >= self.data.len() {
                return Ok(None);
            }
            let at = self.pos;
            // A chunk that runs past the end is a torn tail only if it is the
            // last: with a sound chunk after it, its length was damaged.
            let chunk = match self.chunk_at(at) {
                Ok(None) if self.next_sound_chunk(at + 1) < self.data.len() => {
                    Err("its length runs past the end of the file, and sound chunks follow")
                }
                chunk => chunk,
            };
            match chunk {
                Ok(Some((transitions, len))) => {
                    self.pos += len;
                    return Ok(Some(transitions));
                }
                Ok(None) => {
                    self.damage.push(Damage::TornTail { offset: at, bytes: self.data.len() - at });
                    self.pos = self.data.len();
                    return Ok(None);
                }
                Err(why) if !skip_corrupt => {
                    return Err(RecordingError::CorruptChunk { path: self.path.clone(), offset: at, why });
                }
                Err(_) => {
                    // Resynchronise on the next chunk magic that starts a sound chunk.
                    let next = self.next_sound_chunk(at + 1);
                    self.damage.push(Damage::Corrupt { offset: at, skipped: next - at });
                    self.pos = next;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Batch, OwnedTransition, TERMINATED, TransitionHeader};

    #[test]
    fn a_recording_directory_is_made_with_its_parents_and_a_file_is_refused() {
        let root = std::env::temp_dir().join(format!("rec-dir-{}", std::process::id()));
        let deep = root.join("a/b");
        recording_dir(&deep).unwrap();
        assert!(deep.is_dir());
        recording_dir(&deep).unwrap();
        let file = root.join("a/file");
        std::fs::write(&file, b"not a directory").unwrap();
        let e = recording_dir(&file).unwrap_err();
        assert!(matches!(e, RecordingError::NotADirectory { .. }), "{e}");
        assert!(e.to_string().contains("not a directory"), "{e}");
        std::fs::remove_dir_all(&root).unwrap();
    }

    fn batch(first: u64, n: usize) -> Vec<TransitionWord> {
        let ts: Vec<OwnedTransition> = (0..n as u64)
            .map(|i| {
                let h = TransitionHeader {
                    weights_version: first + i,
                    action: (i % 3) as u32,
                    reward: -1.0,
                    flags: if i + 1 == n as u64 { TERMINATED } else { 0 },
                    ..Default::default()
                };
                let mut t = OwnedTransition::zeros(h, 6);
                t.obs[5] = i as f32;
                t
            })
            .collect();
        OwnedTransition::batch(&ts)
    }

    fn recording(chunks: usize) -> (PathBuf, Vec<u8>) {
        // A file of its own per call: the tests run in parallel.
        static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("rec-test-{}-{n}.tdat", std::process::id()));
        let mut w =
            RecordingWriter::create(&path, &RecordingHeader::new("acrobot-v1", (6, 3), AlgoId::Dqn, 7, 1)).unwrap();
        for c in 0..chunks {
            w.append(&batch(100 * c as u64, 10)).unwrap();
        }
        drop(w);
        let bytes = std::fs::read(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        (path, bytes)
    }

    fn read_all(path: &Path, data: Vec<u8>, skip: bool) -> Result<(Vec<u64>, Vec<Damage>), RecordingError> {
        let mut r = RecordingReader::from_bytes(path, data)?;
        let mut versions = Vec::new();
        while let Some(chunk) = r.next_chunk(skip)? {
            versions.extend(Batch::new(&chunk, r.obs_dim()).unwrap().iter().map(|t| t.weights_version));
        }
        Ok((versions, r.damage().to_vec()))
    }

    #[test]
    fn a_chunk_is_the_published_bytes() {
        let (_, data) = recording(1);
        let published = batch(0, 10);
        let body = &data[header_len(&data) + CHUNK_FRAME..];
        assert_eq!(body.len(), 10 * 80, "ten Acrobot transitions of 80 bytes");
        let wire: Vec<u8> = published.iter().flat_map(|w| w.bits.to_le_bytes()).collect();
        assert_eq!(body, &wire[..]);
    }

    #[test]
    fn a_batch_larger_than_a_chunk_is_split_and_kept_whole() {
        let path = std::env::temp_dir().join(format!("rec-big-{}.tdat", std::process::id()));
        let d = OBS_MAX;
        let mut w =
            RecordingWriter::create(&path, &RecordingHeader::new("gym:Big-v0", (d, 2), AlgoId::Dqn, 7, 0)).unwrap();
        let per_chunk = MAX_CHUNK / (8 * stride_words(d));
        let n = per_chunk + 3;
        let mut words = vec![TransitionWord::default(); n * stride_words(d)];
        for (i, slot) in words.chunks_exact_mut(stride_words(d)).enumerate() {
            let h = TransitionHeader { weights_version: i as u64, ..Default::default() };
            crate::write_transition(slot, &h, &vec![i as f32; d], &vec![0.5; d]);
        }
        w.append(&words).unwrap();
        assert!(w.append(&words[1..]).is_err(), "a ragged batch is refused");
        drop(w);
        let mut r = RecordingReader::open(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        let (first, second) = (r.next_chunk(false).unwrap().unwrap(), r.next_chunk(false).unwrap().unwrap());
        assert_eq!((first.len() / stride_words(d), second.len() / stride_words(d)), (per_chunk, 3));
        assert_eq!([first, second].concat(), words);
        assert!(r.next_chunk(false).unwrap().is_none());
    }

    /// A header (with a sound CRC) whose action count no run has is refused
    /// when the file is opened, not found later as every action "out of range".
    #[test]
    fn a_header_with_no_actions_or_too_many_is_refused() {
        for (n, ok) in [(0, false), (1, true), (ACTIONS_MAX, true), (ACTIONS_MAX + 1, false)] {
            let path = std::env::temp_dir().join(format!("rec-actions-{n}-{}.tdat", std::process::id()));
            RecordingWriter::create(&path, &RecordingHeader::new("gym:X-v0", (4, n), AlgoId::Dqn, 7, 0)).unwrap();
            let r = RecordingReader::open(&path);
            std::fs::remove_file(&path).unwrap();
            match r {
                Ok(r) => assert!(ok && usize::from(r.header().n_actions) == n, "{n} actions accepted"),
                Err(e) => assert!(!ok && e.to_string().contains(&format!("the header says {n} actions")), "{n}: {e}"),
            }
        }
    }

    #[test]
    fn what_is_written_is_read_back() {
        let (path, data) = recording(3);
        let r = RecordingReader::from_bytes(&path, data.clone()).unwrap();
        assert_eq!((r.header().env.as_str(), r.header().seed, r.header().actor), ("acrobot-v1", 7, 1));
        assert!(r.expect_env("mountaincar-v0").unwrap_err().to_string().contains("not mountaincar-v0"));
        let (versions, damage) = read_all(&path, data, false).unwrap();
        assert_eq!(versions.len(), 30);
        assert_eq!(&versions[10..12], &[100, 101]);
        assert!(damage.is_empty());
    }

    #[test]
    fn a_torn_tail_keeps_every_whole_chunk() {
        let (path, data) = recording(3);
        for cut in [data.len() - 1, data.len() - 300, data.len() - 759] {
            let (versions, damage) = read_all(&path, data[..cut].to_vec(), false).unwrap();
            assert_eq!(versions.len(), 20, "cut at {cut}");
            assert!(matches!(damage[..], [Damage::TornTail { .. }]), "cut at {cut}: {damage:?}");
        }
    }

    #[test]
    fn a_corrupt_chunk_is_named_or_skipped() {
        let (path, mut data) = recording(3);
        // Flip a byte inside the middle one of three equal chunks.
        let (head, chunk_len) = (header_len(&data), (data.len() - header_len(&data)) / 3);
        data[head + chunk_len + 40] ^= 0xff;
        let err = read_all(&path, data.clone(), false).unwrap_err().to_string();
        assert!(err.contains(&format!("offset {}", head + chunk_len)), "{err}");
        assert!(err.contains("CRC mismatch"), "{err}");
        let (versions, damage) = read_all(&path, data, true).unwrap();
        assert_eq!(versions.len(), 20);
        assert_eq!(damage, [Damage::Corrupt { offset: head + chunk_len, skipped: chunk_len }]);
    }

    /// A chunk whose length field was damaged to run past the end, with
    /// sound chunks after it, is corruption (named, or skipped), not a torn
    /// tail that would silently drop every chunk after it.
    #[test]
    fn a_length_past_the_end_before_sound_chunks_is_corruption_not_a_torn_tail() {
        let (path, mut data) = recording(3);
        let (head, chunk_len) = (header_len(&data), (data.len() - header_len(&data)) / 3);
        data[head + 4..head + 8].copy_from_slice(&(1u32 << 20).to_le_bytes());
        let err = read_all(&path, data.clone(), false).unwrap_err().to_string();
        assert!(err.contains(&format!("offset {head}")) && err.contains("sound chunks follow"), "{err}");
        let (versions, damage) = read_all(&path, data, true).unwrap();
        assert_eq!(versions.len(), 20, "the two chunks after it are kept");
        assert_eq!(damage, [Damage::Corrupt { offset: head, skipped: chunk_len }]);
    }

    fn header_len(data: &[u8]) -> usize {
        16 + u32::from_le_bytes(data[8..12].try_into().unwrap()) as usize
    }

    #[test]
    fn the_frames_are_the_documented_ones() {
        assert_eq!(HEADER.magic, [&MAGIC[..], &FORMAT_VERSION.to_le_bytes()].concat());
        assert_eq!((HEADER.prefix_len(), CHUNK.prefix_len()), (16, CHUNK_FRAME));
    }

    #[test]
    fn a_header_must_fit_its_environment() {
        let (path, data) = recording(1);
        let r = RecordingReader::from_bytes(&path, data).unwrap();
        assert!(r.expect_shape((6, 3)).is_ok());
        let err = r.expect_shape((4, 3)).unwrap_err().to_string();
        assert!(err.contains("the header says 6 observations, but acrobot-v1 has 4"), "{err}");
        let err = r.expect_shape((6, 2)).unwrap_err().to_string();
        assert!(err.contains("3 actions, but acrobot-v1 has 2"), "{err}");
        let mut h = r.header().clone();
        h.algo = "trpo".into();
        let other = std::env::temp_dir().join(format!("rec-algo-{}.tdat", std::process::id()));
        drop(RecordingWriter::create(&other, &h).unwrap());
        let err = RecordingReader::open(&other).unwrap().expect_shape((6, 3)).unwrap_err().to_string();
        std::fs::remove_file(&other).unwrap();
        assert!(err.contains("unknown algorithm 'trpo'"), "{err}");
    }

    #[test]
    fn bad_preambles_are_clear_errors() {
        let (path, data) = recording(1);
        let msg = |d: Vec<u8>| RecordingReader::from_bytes(&path, d).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(msg(b"PK\x03\x04 not ours".to_vec()).contains("wrong magic"));
        let mut v1 = data.clone();
        v1[6] = 1;
        let err = msg(v1);
        assert!(err.contains("format version 1, this program reads version 2"), "{err}");
        assert!(msg(data[..11].to_vec()).contains("truncated header"));
        assert!(msg(data[..3].to_vec()).contains("truncated header"));
        let mut bad = data.clone();
        bad[20] ^= 1;
        assert!(msg(bad).contains("corrupt header"));
    }
}
