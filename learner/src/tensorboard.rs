//! A run's scalars as a TensorBoard event file (`--tensorboard DIR`), as
//! Stable-Baselines3's `tensorboard_log` writes them: `tensorboard --logdir
//! DIR` shows the learning curves while the run goes on, with env steps on
//! the x axis.
//!
//! The file, `DIR/events.out.tfevents.<unix seconds>.<host>.<pid>`, is
//! TensorFlow's record format: each record is its length (`u64` LE), the
//! masked CRC-32C of those 8 bytes, the bytes of one `Event` protobuf, and
//! their masked CRC-32C. The first event names the file version
//! (`brain.Event:2`); a resumed run's file starts with a `SessionLog` START
//! just after the step it resumes from, on which TensorBoard drops what an
//! earlier file had after that step (the episodes the run replays). Every later
//! event is a `Summary` of `simple_value`s at one step. The few protobuf
//! fields used are written by hand ([`event`]); nothing here depends on
//! TensorFlow or protobuf.
//!
//! Every event reaches the file as it is written (one `write` per episode,
//! as the metrics file's lines), so a crash loses none: a resumed run's view
//! has every episode up to its checkpoint.

use std::io::Write;
use std::path::Path;

/// The CRC-32C (Castagnoli) of `bytes`.
pub fn crc32c(bytes: &[u8]) -> u32 {
    const TABLE: [u32; 256] = {
        let mut table = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 { 0x82F6_3B78 ^ (c >> 1) } else { c >> 1 };
                k += 1;
            }
            table[i] = c;
            i += 1;
        }
        table
    };
    !bytes.iter().fold(!0u32, |c, &b| TABLE[((c ^ u32::from(b)) & 0xff) as usize] ^ (c >> 8))
}

/// TensorFlow's masked CRC-32C of `bytes` (a CRC of data holding CRCs is weak otherwise).
pub fn masked_crc(bytes: &[u8]) -> u32 {
    let c = crc32c(bytes);
    c.rotate_right(15).wrapping_add(0xa282_ead8)
}

/// What one event carries besides its time and step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Body<'a> {
    /// `file_version` (the first event of a file).
    FileVersion(&'a str),
    /// A `SessionLog` with status START.
    Start,
    /// A `Summary` of `(tag, simple_value)`s.
    Scalars(&'a [(&'a str, f32)]),
}

/// Append the bytes of an `Event` protobuf to `out`: `wall_time` (field 1,
/// double), `step` (2, int64), then `file_version` (3), `summary` (5:
/// `value` (1) messages of `tag` (1) and `simple_value` (2, float)) or
/// `session_log` (7: `status` (1) = 1, START).
pub fn event(out: &mut Vec<u8>, wall_time: f64, step: u64, body: Body<'_>) {
    out.push(0x09);
    out.extend_from_slice(&wall_time.to_le_bytes());
    out.push(0x10);
    varint(out, step);
    match body {
        Body::FileVersion(v) => field_bytes(out, 3, v.as_bytes()),
        Body::Start => field_bytes(out, 7, &[0x08, 0x01]),
        Body::Scalars(values) => {
            let mut summary = Vec::new();
            for &(tag, v) in values {
                let mut value = Vec::with_capacity(tag.len() + 8);
                field_bytes(&mut value, 1, tag.as_bytes());
                value.push(0x15);
                value.extend_from_slice(&v.to_le_bytes());
                field_bytes(&mut summary, 1, &value);
            }
            field_bytes(out, 5, &summary);
        }
    }
}

fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// A length-delimited field (wire type 2).
fn field_bytes(out: &mut Vec<u8>, field: u8, bytes: &[u8]) {
    out.push((field << 3) | 2);
    varint(out, bytes.len() as u64);
    out.extend_from_slice(bytes);
}

/// One record of the file around `data`.
pub fn record(out: &mut Vec<u8>, data: &[u8]) {
    let len = (data.len() as u64).to_le_bytes();
    out.extend_from_slice(&len);
    out.extend_from_slice(&masked_crc(&len).to_le_bytes());
    out.extend_from_slice(data);
    out.extend_from_slice(&masked_crc(data).to_le_bytes());
}

/// Writes one run's event file.
pub struct EventWriter {
    file: std::fs::File,
    scratch: Vec<u8>,
    event: Vec<u8>,
}

impl EventWriter {
    /// A new event file in `dir` (created if missing); `resumed_at`: the run
    /// resumes after this many env steps.
    ///
    /// # Errors
    /// The directory or the file cannot be made or written.
    pub fn create(dir: &Path, resumed_at: Option<u64>) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
        let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
        let host: String = host.trim().chars().filter(|c| c.is_ascii_alphanumeric() || *c == '-').collect();
        let name = format!("events.out.tfevents.{}.{}.{}", now.as_secs(), host, std::process::id());
        let path = dir.join(name);
        let file = std::fs::OpenOptions::new().write(true).create_new(true).open(&path)?;
        let mut w = EventWriter { file, scratch: Vec::new(), event: Vec::new() };
        w.write(resumed_at.unwrap_or(0), Body::FileVersion("brain.Event:2"))?;
        if let Some(step) = resumed_at {
            // TensorBoard drops what is at this step or later: the episode
            // that ended at `step` is the checkpoint's, and stays.
            w.write(step + 1, Body::Start)?;
        }
        Ok(w)
    }

    /// Write `values` at `step`.
    ///
    /// # Errors
    /// Writing failed.
    pub fn scalars(&mut self, step: u64, values: &[(&str, f32)]) -> std::io::Result<()> {
        self.write(step, Body::Scalars(values))
    }

    fn write(&mut self, step: u64, body: Body<'_>) -> std::io::Result<()> {
        let wall = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
        self.event.clear();
        event(&mut self.event, wall.as_secs_f64(), step, body);
        self.scratch.clear();
        record(&mut self.scratch, &self.event);
        self.file.write_all(&self.scratch)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The records of an event file's bytes, each checked against its two
    /// CRCs; `Err` names the first that is torn or damaged.
    ///
    /// # Errors
    /// A record shorter than its header or length, or a CRC that does not match.
    fn records(bytes: &[u8]) -> Result<Vec<&[u8]>, String> {
        let mut out = Vec::new();
        let mut at = 0;
        while at < bytes.len() {
            let head = bytes.get(at..at + 12).ok_or(format!("a torn record header at byte {at}"))?;
            let (len, crc) = head.split_at(8);
            if masked_crc(len).to_le_bytes() != crc {
                return Err(format!("the length's CRC does not match at byte {at}"));
            }
            let n = usize::try_from(u64::from_le_bytes(len.try_into().map_err(|_| "length")?))
                .map_err(|e| e.to_string())?;
            let data = bytes.get(at + 12..at + 12 + n).ok_or(format!("a torn record at byte {at}"))?;
            let crc = bytes.get(at + 12 + n..at + 16 + n).ok_or(format!("a torn record CRC at byte {at}"))?;
            if masked_crc(data).to_le_bytes() != crc {
                return Err(format!("the data's CRC does not match at byte {at}"));
            }
            out.push(data);
            at += 16 + n;
        }
        Ok(out)
    }

    #[test]
    fn crc32c_is_castagnolis() {
        // The check value of CRC-32C (RFC 3720, B.4) and its all-zero vector.
        assert_eq!(crc32c(b"123456789"), 0xE306_9283);
        assert_eq!(crc32c(&[0u8; 32]), 0x8A91_36AA);
        assert_eq!(crc32c(b""), 0);
    }

    #[test]
    fn an_event_is_the_protobuf_tensorboard_reads() {
        // Event{wall_time: 1.5, step: 300, summary: {value: [{tag: "a/b", simple_value: 2.0}]}}, by hand.
        let mut out = Vec::new();
        event(&mut out, 1.5, 300, Body::Scalars(&[("a/b", 2.0)]));
        let mut want = vec![0x09];
        want.extend_from_slice(&1.5f64.to_le_bytes());
        want.extend_from_slice(&[0x10, 0xAC, 0x02]); // 300 as a varint
        want.extend_from_slice(&[0x2A, 0x0C, 0x0A, 0x0A, 0x0A, 0x03, b'a', b'/', b'b', 0x15]);
        want.extend_from_slice(&2.0f32.to_le_bytes());
        assert_eq!(out, want);
        let mut start = Vec::new();
        event(&mut start, 0.0, 7, Body::Start);
        assert_eq!(&start[9..], [0x10, 0x07, 0x3A, 0x02, 0x08, 0x01]);
    }

    #[test]
    fn records_are_framed_and_a_damaged_one_is_named() {
        let mut bytes = Vec::new();
        record(&mut bytes, b"one");
        record(&mut bytes, b"");
        assert_eq!(records(&bytes).unwrap(), [b"one".as_slice(), b"".as_slice()]);
        let mut damaged = bytes.clone();
        damaged[13] ^= 1;
        assert!(records(&damaged).unwrap_err().contains("data's CRC"), "{:?}", records(&damaged));
        assert!(records(&bytes[..bytes.len() - 1]).unwrap_err().contains("torn"));
    }
}
