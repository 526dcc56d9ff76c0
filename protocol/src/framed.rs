//! Framed files: the one encoding of every file this project writes
//! (recordings, checkpoints, saved policies), and the one atomic writer.
//!
//! A frame is a fixed prefix (magic bytes, with the format version if the
//! format has one), the body's length, the CRC32 (IEEE, as zlib's `crc32`)
//! of the body, and the body:
//!
//! ```text
//! magic   M bytes   (RLTDAT + version u16: a recording's header; CHNK: its chunks;
//!                    RLCKPT01: a checkpoint; RLPOLICY + version u16: a saved policy)
//! length  u32 or u64 LE (the format's choice), the body's bytes
//! crc     u32 LE, CRC32 of the body
//! body    `length` bytes
//! ```
//!
//! [`FrameFormat::decode`] reads and validates one frame (magic, length within
//! the format's limit, whole, CRC) and hands back its body; what the body
//! means is the caller's. [`write_atomic`] writes a whole file so that a
//! killed or failing writer never leaves a half-written file under the final
//! name: a temporary file beside it, written, `fsync`ed, renamed over the
//! final name, and the directory `fsync`ed; on failure the temporary file is
//! removed. Recordings are not whole-file writes (an actor appends a chunk
//! per batch to an open file); they share the frame encoding
//! ([`FrameFormat::begin`] / [`FrameFormat::seal`], allocation-free on a
//! reused buffer) and the reader's validation.
//!
//! This lives in `protocol` because the recording format is part of what
//! processes agree on and `protocol` is the one crate both the actor (which
//! writes recordings) and the learner (checkpoints, policies) depend on.
//!
//! ```
//! use protocol::framed::{FrameFormat, LengthField};
//! const F: FrameFormat = FrameFormat { magic: b"DEMO", length: LengthField::U32, max_body: 1 << 10 };
//! let mut bytes = Vec::new();
//! F.encode(b"hello", &mut bytes);
//! assert_eq!(bytes.len(), 4 + 4 + 4 + 5);
//! let frame = F.decode(&bytes).unwrap();
//! assert_eq!((frame.body, frame.len), (&b"hello"[..], bytes.len()));
//! bytes[13] ^= 1;
//! assert_eq!(F.decode(&bytes).unwrap_err(), protocol::framed::FrameError::Crc);
//! ```

use std::io::Write;
use std::path::{Path, PathBuf};

/// The width of a frame's length field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LengthField {
    /// u32 little-endian.
    U32,
    /// u64 little-endian.
    U64,
}

impl LengthField {
    /// Its bytes.
    pub const fn width(self) -> usize {
        match self {
            LengthField::U32 => 4,
            LengthField::U64 => 8,
        }
    }
}

/// One framed format: its magic, its length field, the largest body it allows.
#[derive(Debug, Clone, Copy)]
pub struct FrameFormat {
    /// The bytes every frame starts with.
    pub magic: &'static [u8],
    /// How the body's length is written.
    pub length: LengthField,
    /// The largest body a frame may have; a longer length is corruption.
    pub max_body: usize,
}

/// Why bytes are not a sound frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// The bytes end before the frame does (its prefix or its body).
    #[error("truncated")]
    Truncated,
    /// The frame does not start with the format's magic.
    #[error("wrong magic bytes")]
    BadMagic,
    /// The length is beyond the format's limit.
    #[error("impossible length")]
    TooLong,
    /// The body does not match its CRC32.
    #[error("CRC mismatch")]
    Crc,
}

/// A sound frame read from bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame<'a> {
    /// Its body.
    pub body: &'a [u8],
    /// Bytes the whole frame takes (prefix and body).
    pub len: usize,
}

impl FrameFormat {
    /// Bytes of a frame before its body.
    pub const fn prefix_len(&self) -> usize {
        self.magic.len() + self.length.width() + 4
    }

    /// Append a frame holding `body` to `out`.
    pub fn encode(&self, body: &[u8], out: &mut Vec<u8>) {
        let start = self.begin(out);
        out.extend_from_slice(body);
        self.seal(out, start);
    }

    /// Start a frame at the end of `buf` (its magic and room for length and
    /// CRC); append the body to `buf`, then [`FrameFormat::seal`] with the
    /// returned start. Returns where the frame starts.
    pub fn begin(&self, buf: &mut Vec<u8>) -> usize {
        let start = buf.len();
        buf.extend_from_slice(self.magic);
        buf.resize(start + self.prefix_len(), 0);
        start
    }

    /// Fill in the length and CRC of the frame begun at `start`, whose body
    /// is everything in `buf` after its prefix.
    ///
    /// # Panics
    /// If `start` is not where [`FrameFormat::begin`] began a frame in `buf`
    /// (a bug in the caller, never the data).
    pub fn seal(&self, buf: &mut [u8], start: usize) {
        let at = start + self.magic.len();
        let body_at = start + self.prefix_len();
        let body_len = buf.len() - body_at;
        let crc = crc32fast::hash(&buf[body_at..]);
        match self.length {
            LengthField::U32 => buf[at..at + 4].copy_from_slice(&(body_len as u32).to_le_bytes()),
            LengthField::U64 => buf[at..at + 8].copy_from_slice(&(body_len as u64).to_le_bytes()),
        }
        let crc_at = at + self.length.width();
        buf[crc_at..crc_at + 4].copy_from_slice(&crc.to_le_bytes());
    }

    /// Read the frame at the start of `data` (anything after it is left alone).
    ///
    /// # Errors
    /// See [`FrameError`]; checked in this order: magic (as far as `data`
    /// goes), prefix whole, length within limit, body whole, CRC.
    pub fn decode<'a>(&self, data: &'a [u8]) -> Result<Frame<'a>, FrameError> {
        let m = self.magic.len();
        if data[..data.len().min(m)] != self.magic[..data.len().min(m)] {
            return Err(FrameError::BadMagic);
        }
        let prefix = self.prefix_len();
        let Some(head) = data.get(..prefix) else { return Err(FrameError::Truncated) };
        let w = self.length.width();
        let mut len_bytes = [0u8; 8];
        len_bytes[..w].copy_from_slice(&head[m..m + w]);
        let len = u64::from_le_bytes(len_bytes);
        if len > self.max_body as u64 {
            return Err(FrameError::TooLong);
        }
        let len = len as usize;
        let mut crc = [0u8; 4];
        crc.copy_from_slice(&head[m + w..prefix]);
        let Some(body) = data.get(prefix..prefix + len) else { return Err(FrameError::Truncated) };
        if crc32fast::hash(body) != u32::from_le_bytes(crc) {
            return Err(FrameError::Crc);
        }
        Ok(Frame { body, len: prefix + len })
    }
}

/// The temporary file [`write_atomic`] writes before renaming it to `path`:
/// beside it (same directory, so the rename is atomic), hidden, and unique
/// to this process and call.
fn temp_path(path: &Path) -> PathBuf {
    static CALLS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp{}-{n}", std::process::id()))
}

/// Write the file `path` atomically with `bytes`: after it returns `Ok`, the
/// file holds `bytes` and survives a crash; if it fails or the process is
/// killed, `path` is what it was before (the old file, or absent).
///
/// # Errors
/// Creating, writing, syncing or renaming failed (the temporary file is
/// removed then).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |file| file.write_all(bytes))
}

/// [`write_atomic`], with `write` filling the temporary file.
///
/// # Errors
/// `write` or the file system failed; `path` is untouched and the
/// temporary file removed.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let tmp = temp_path(path);
    let result = (|| {
        let mut file = std::fs::File::create(&tmp)?;
        write(&mut file)?;
        file.sync_all()?;
        drop(file);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
        return result;
    }
    // The rename is durable once the directory is: a failure here leaves the
    // new file in place, so it is not reported as a failed write.
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const F32: FrameFormat = FrameFormat { magic: b"AB", length: LengthField::U32, max_body: 100 };
    const F64: FrameFormat = FrameFormat { magic: b"XYZ", length: LengthField::U64, max_body: 100 };

    #[test]
    fn frames_have_the_documented_bytes() {
        let mut out = vec![9];
        F32.encode(b"body", &mut out);
        let crc = crc32fast::hash(b"body").to_le_bytes();
        assert_eq!(out, [&[9][..], b"AB", &4u32.to_le_bytes(), &crc, b"body"].concat());
        let mut out = Vec::new();
        F64.encode(b"", &mut out);
        assert_eq!(out, [&b"XYZ"[..], &0u64.to_le_bytes(), &crc32fast::hash(b"").to_le_bytes()].concat());
        assert_eq!(F64.decode(&out).unwrap(), Frame { body: b"", len: 15 });
    }

    #[test]
    fn every_defect_is_named() {
        let mut good = Vec::new();
        F32.encode(b"0123456789", &mut good);
        good.extend_from_slice(b"trailing");
        assert_eq!(F32.decode(&good).unwrap(), Frame { body: b"0123456789", len: 20 });
        assert_eq!(F32.decode(b"").unwrap_err(), FrameError::Truncated);
        assert_eq!(F32.decode(b"A").unwrap_err(), FrameError::Truncated);
        assert_eq!(F32.decode(b"AC").unwrap_err(), FrameError::BadMagic);
        assert_eq!(F32.decode(&good[..9]).unwrap_err(), FrameError::Truncated);
        assert_eq!(F32.decode(&good[..19]).unwrap_err(), FrameError::Truncated);
        let mut long = good.clone();
        long[2..6].copy_from_slice(&101u32.to_le_bytes());
        assert_eq!(F32.decode(&long).unwrap_err(), FrameError::TooLong);
        let mut huge = Vec::new();
        F64.encode(b"x", &mut huge);
        huge[3..11].copy_from_slice(&u64::MAX.to_le_bytes());
        assert_eq!(F64.decode(&huge).unwrap_err(), FrameError::TooLong);
        for i in 10..20 {
            let mut bad = good.clone();
            bad[i] ^= 0x10;
            assert_eq!(F32.decode(&bad).unwrap_err(), FrameError::Crc, "byte {i}");
        }
    }

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("framed-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn entries(d: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            std::fs::read_dir(d).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    #[test]
    fn an_atomic_write_replaces_the_file_and_leaves_nothing_else() {
        let d = dir("replace");
        let path = d.join("f.bin");
        write_atomic(&path, b"old").unwrap();
        write_atomic(&path, b"new contents").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new contents");
        assert_eq!(entries(&d), ["f.bin"]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    /// A writer failing half-way (as a full disk would make it) leaves the
    /// old file whole under the final name, or no file if there was none,
    /// and no temporary file.
    #[test]
    fn a_failed_write_leaves_the_old_file_or_none() {
        let d = dir("fail");
        let path = d.join("f.bin");
        let half = |f: &mut std::fs::File| {
            f.write_all(b"half of it")?;
            Err(std::io::Error::other("disk full"))
        };
        assert_eq!(write_atomic_with(&path, half).unwrap_err().to_string(), "disk full");
        assert!(entries(&d).is_empty(), "{:?}", entries(&d));
        write_atomic(&path, b"old").unwrap();
        assert!(write_atomic_with(&path, half).is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(entries(&d), ["f.bin"]);
        // A rename that fails (the final name is a non-empty directory).
        let blocked = d.join("blocked");
        std::fs::create_dir_all(blocked.join("inside")).unwrap();
        assert!(write_atomic(&blocked, b"x").is_err());
        assert!(blocked.join("inside").is_dir());
        assert_eq!(entries(&d), ["blocked", "f.bin"]);
        // A directory that does not exist: an error, nothing created.
        assert!(write_atomic(&d.join("missing").join("f.bin"), b"x").is_err());
        assert_eq!(entries(&d), ["blocked", "f.bin"]);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
