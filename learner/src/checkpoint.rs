//! Checkpoints: everything a run needs to continue where it was — the
//! agent's networks, target network, optimiser moments, ε and learning
//! rate, random streams (and DQN's replay memory), the episode and step
//! counters, the EMA and re-initialisation rules — written between episodes
//! every `--checkpoint-every` updates and when the run stops (its goal,
//! Ctrl-C, SIGTERM).
//!
//! ```text
//! <dir>/ckpt-<episode, 9 digits>.rlck:
//!     magic "RLCKPT04" (8 bytes), length u64 LE, CRC32 u32 LE of the body,
//!     body = bincode 2 (standard, fixed-width integers) of Checkpoint
//! ```
//!
//! Each is written atomically by `protocol::framed` (a temporary file beside
//! it, `fsync`, rename, `fsync` of the directory: a killed writer leaves the
//! previous checkpoints and no partial `ckpt-*.rlck`) and the newest `keep`
//! are kept. On resume the newest that
//! reads back sound is used; a damaged newer one is reported and skipped.
//! With `--resume` and no checkpoint yet, the run starts from the beginning.

use crate::config::Config;
use crate::metrics::ReturnTracker;
use crate::session::Rules;
use protocol::framed::{FrameError, FrameFormat, LengthField, write_atomic};
use rlcore::state::State;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The first bytes of a checkpoint file.
///
/// Version 02: the best evaluation mean replaced the weights sequence.
/// Version 03: the configuration's environment is its name (a built-in's
/// or `gym:<Id>`), with the `obs_dim` and `n_actions` of a `gym:` one.
/// Version 04: the configuration has gained keys since 03 (the hidden layers'
/// activation the last of them); bincode is positional, so any new key is a
/// new version. An older checkpoint is refused, naming both versions.
pub const MAGIC: [u8; 8] = *b"RLCKPT04";

/// The largest checkpoint body (bincode's limit too).
const MAX_BODY: usize = 1 << 30;

/// A checkpoint file is one frame: [`MAGIC`], length u64, CRC32, body.
const FRAME: FrameFormat = FrameFormat { magic: &MAGIC, length: LengthField::U64, max_body: MAX_BODY };

/// A run's state between two episodes.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The run's configuration.
    pub config: Config,
    /// Episodes finished.
    pub episode: usize,
    /// Environment steps (or transitions consumed) so far.
    pub env_steps: u64,
    /// Seconds of training before the checkpoint (wall times continue from it).
    pub wall_s: f64,
    /// Policy lag so far (min, sum, max; runs with actors).
    pub lag: (u64, u64, u64),
    /// EMA, 100-episode window and milestones.
    pub tracker: ReturnTracker,
    /// The re-initialisation rule's progress.
    pub rules: Rules,
    /// The best mean of the periodic greedy evaluation so far (`--eval-every`).
    pub best_eval: Option<f64>,
    /// Agent (`agent.*`) and, in one process, the environment's stream (`env.rng`).
    pub state: State,
}

/// Why a checkpoint cannot be written or used.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// Reading or writing failed.
    #[error("{path}: {cause}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The error.
        cause: std::io::Error,
    },
    /// The checkpoint is of another run.
    #[error(
        "{path}: made with another configuration ({key} = {theirs}, this run has {ours}); use another --checkpoint-dir"
    )]
    Mismatch {
        /// The file.
        path: PathBuf,
        /// The first key that differs.
        key: String,
        /// Its value in the checkpoint.
        theirs: String,
        /// Its value in this run.
        ours: String,
    },
    /// A fresh run (no `--resume`) was given a directory that holds another
    /// run's checkpoints: it would mix its own with them, and the rotation
    /// would delete its own first (theirs are of later episodes).
    #[error(
        "{} holds the checkpoints of an earlier run (the newest: {}): --resume continues that run; to start afresh, give another --checkpoint-dir or remove them",
        dir.display(),
        newest.display()
    )]
    InUse {
        /// The directory.
        dir: PathBuf,
        /// Its newest checkpoint.
        newest: PathBuf,
    },
    /// `--resume` found checkpoints, and none of them can be read.
    #[error(
        "{}: none of its {count} checkpoints can be read (the newest: {newest}); to start afresh, give another --checkpoint-dir or remove them",
        dir.display()
    )]
    Unreadable {
        /// The directory.
        dir: PathBuf,
        /// How many checkpoint files it holds.
        count: usize,
        /// Why the newest cannot be read.
        newest: String,
    },
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_fixed_int_encoding().with_limit::<MAX_BODY>()
}

/// A directory of checkpoints.
#[derive(Debug, Clone)]
pub struct CheckpointDir {
    dir: PathBuf,
    keep: usize,
}

impl CheckpointDir {
    /// Checkpoints in `dir` (created now), keeping the newest `keep`.
    ///
    /// # Errors
    /// The directory cannot be created.
    pub fn new(dir: &Path, keep: usize) -> Result<Self, CheckpointError> {
        std::fs::create_dir_all(dir).map_err(|cause| CheckpointError::Io { path: dir.to_path_buf(), cause })?;
        Ok(CheckpointDir { dir: dir.to_path_buf(), keep: keep.max(1) })
    }

    fn files(&self) -> Vec<PathBuf> {
        checkpoint_files(&self.dir)
    }

    /// Write `c` atomically and drop the oldest beyond `keep`; returns its path.
    ///
    /// # Errors
    /// Writing failed (the previous checkpoints are untouched).
    pub fn save(&self, c: &Checkpoint) -> Result<PathBuf, CheckpointError> {
        let path = self.dir.join(format!("ckpt-{:09}.rlck", c.episode));
        let io = |cause| CheckpointError::Io { path: path.clone(), cause };
        let mut bytes = Vec::new();
        let start = FRAME.begin(&mut bytes);
        bincode::serde::encode_into_std_write(c, &mut bytes, config())
            .map_err(|e| io(std::io::Error::other(e.to_string())))?;
        FRAME.seal(&mut bytes, start);
        write_atomic(&path, &bytes).map_err(io)?;
        let files = self.files();
        for old in &files[..files.len().saturating_sub(self.keep)] {
            let _ = std::fs::remove_file(old);
        }
        Ok(path)
    }

    /// Read one checkpoint file.
    ///
    /// # Errors
    /// It cannot be read, or is not a sound checkpoint.
    pub fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
        let bad = |why: &str| CheckpointError::Io {
            path: path.to_path_buf(),
            cause: std::io::Error::new(std::io::ErrorKind::InvalidData, why.to_string()),
        };
        let bytes = std::fs::read(path).map_err(|cause| CheckpointError::Io { path: path.to_path_buf(), cause })?;
        let body = match FRAME.decode(&bytes) {
            Ok(frame) => frame.body,
            Err(FrameError::BadMagic) if bytes.len() >= 8 && bytes[..6] == MAGIC[..6] => {
                let theirs = String::from_utf8_lossy(&bytes[6..8]);
                let ours = String::from_utf8_lossy(&MAGIC[6..8]);
                return Err(bad(&format!("checkpoint format {theirs}, this program reads format {ours} only")));
            }
            Err(FrameError::BadMagic) => return Err(bad("not a checkpoint (wrong magic bytes)")),
            Err(FrameError::Truncated) => return Err(bad("truncated checkpoint")),
            Err(FrameError::TooLong) => return Err(bad("damaged checkpoint (impossible length)")),
            Err(FrameError::Crc) => return Err(bad("damaged checkpoint (CRC mismatch)")),
        };
        bincode::serde::decode_from_slice(body, config()).map(|(c, _)| c).map_err(|_| bad("damaged checkpoint"))
    }

    /// The newest sound checkpoint, checked against `cfg`; `None` if the
    /// directory holds no checkpoint. Damaged newer ones are logged and set
    /// aside as `FILE.damaged`: kept for a look, but out of the rotation,
    /// which would otherwise delete the resumed run's own checkpoints before
    /// them (theirs sort after, by episode).
    ///
    /// # Errors
    /// The newest sound checkpoint belongs to another configuration, or
    /// there are checkpoints and none is sound (then nothing is moved).
    pub fn latest(&self, cfg: &Config) -> Result<Option<(PathBuf, Checkpoint)>, CheckpointError> {
        let files = self.files();
        let mut damaged = Vec::new();
        for path in files.iter().rev() {
            match Self::read(path) {
                Ok(c) => {
                    compatible(path, &c.config, cfg)?;
                    for (bad, e) in damaged {
                        set_aside(bad, &e);
                    }
                    return Ok(Some((path.clone(), c)));
                }
                Err(e) => damaged.push((path, e)),
            }
        }
        match damaged.first() {
            None => Ok(None),
            Some((_, e)) => {
                Err(CheckpointError::Unreadable { dir: self.dir.clone(), count: files.len(), newest: e.to_string() })
            }
        }
    }
}

/// The checkpoint files in `dir` (`ckpt-*.rlck`), oldest first; none if it
/// cannot be read (or does not exist).
fn checkpoint_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("ckpt-") && n.ends_with(".rlck"))
                })
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

/// The newest checkpoint file in `dir`, if it holds any.
pub fn newest_in(dir: &Path) -> Option<PathBuf> {
    checkpoint_files(dir).pop()
}

/// Rename a damaged checkpoint to `FILE.damaged`, saying so.
fn set_aside(path: &Path, why: &CheckpointError) {
    let mut aside = path.as_os_str().to_owned();
    aside.push(".damaged");
    match std::fs::rename(path, &aside) {
        Ok(()) => tracing::warn!("skipping checkpoint: {why}; set aside as {}", Path::new(&aside).display()),
        Err(e) => tracing::warn!("skipping checkpoint: {why} (it could not be set aside: {e})"),
    }
}

/// The checkpoint's configuration is this run's, except for when to stop.
fn compatible(path: &Path, theirs: &Config, ours: &Config) -> Result<(), CheckpointError> {
    let (a, b) = (serde_json::to_value(theirs).unwrap_or_default(), serde_json::to_value(ours).unwrap_or_default());
    let (Some(a), Some(b)) = (a.as_object(), b.as_object()) else { return Ok(()) };
    for (key, value) in a {
        if matches!(key.as_str(), "episodes" | "until_ema" | "until_mean100") {
            continue;
        }
        if b.get(key) != Some(value) {
            return Err(CheckpointError::Mismatch {
                path: path.to_path_buf(),
                key: key.clone(),
                theirs: value.to_string(),
                ours: b.get(key).map(|v| v.to_string()).unwrap_or_default(),
            });
        }
    }
    Ok(())
}

/// How a run checkpoints.
#[derive(Debug, Clone)]
pub struct Checkpointing {
    /// Where.
    pub dir: CheckpointDir,
    /// Updates between checkpoints (at the next episode end).
    pub every: u64,
    /// Include DQN's replay memory.
    pub replay: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::AlgoId;

    fn checkpoint(cfg: &Config, episode: usize) -> Checkpoint {
        let mut state = State::default();
        state.put_f32s("agent.w", &[1.5, -2.0]);
        Checkpoint {
            config: cfg.clone(),
            episode,
            env_steps: 10 * episode as u64,
            wall_s: 1.0,
            lag: (0, 0, 0),
            tracker: ReturnTracker::new(0.05),
            rules: Rules::new(cfg),
            best_eval: None,
            state,
        }
    }

    #[test]
    fn the_newest_sound_checkpoint_is_used_and_old_ones_pruned() {
        let dir = std::env::temp_dir().join(format!("ckpt-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let cfg = Config::defaults(AlgoId::Dqn);
        let ckpts = CheckpointDir::new(&dir, 2).unwrap();
        for e in [10, 20, 30] {
            ckpts.save(&checkpoint(&cfg, e)).unwrap();
        }
        assert_eq!(ckpts.files().len(), 2, "kept the newest two");
        let (path, c) = ckpts.latest(&cfg).unwrap().unwrap();
        assert_eq!((c.episode, c.state.get_f32s("agent.w").unwrap()), (30, &[1.5, -2.0][..]));
        // A damaged newest one falls back to the one before.
        let mut bytes = std::fs::read(&path).unwrap();
        let n = bytes.len();
        bytes[n - 1] ^= 1;
        std::fs::write(&path, bytes).unwrap();
        assert_eq!(ckpts.latest(&cfg).unwrap().unwrap().1.episode, 20);
        // ... and is set aside, out of the rotation: the resumed run's next
        // checkpoint (of an earlier episode than the damaged one) is kept.
        let aside = dir.join("ckpt-000000030.rlck.damaged");
        assert!(aside.is_file() && !path.exists());
        ckpts.save(&checkpoint(&cfg, 25)).unwrap();
        assert_eq!(ckpts.files(), [dir.join("ckpt-000000020.rlck"), dir.join("ckpt-000000025.rlck")]);
        assert_eq!(ckpts.latest(&cfg).unwrap().unwrap().1.episode, 25);
        // Another configuration is refused, naming the key.
        let mut other = cfg.clone();
        other.lr = 0.5;
        let err = ckpts.latest(&other).unwrap_err().to_string();
        assert!(err.contains("lr = "), "{err}");
        let mut longer = cfg.clone();
        longer.episodes = 99_999;
        assert!(ckpts.latest(&longer).is_ok(), "only when to stop may change");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Checkpoints none of which can be read are an error naming the
    /// directory and the newest's fault, and nothing is moved; an empty
    /// directory is no checkpoint yet.
    #[test]
    fn checkpoints_none_of_which_can_be_read_are_an_error_and_stay() {
        let dir = std::env::temp_dir().join(format!("ckpt-unreadable-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let cfg = Config::defaults(AlgoId::Dqn);
        let ckpts = CheckpointDir::new(&dir, 3).unwrap();
        assert!(ckpts.latest(&cfg).unwrap().is_none());
        assert_eq!(newest_in(&dir), None);
        for e in [10, 20] {
            let path = ckpts.save(&checkpoint(&cfg, e)).unwrap();
            std::fs::write(&path, b"not a checkpoint").unwrap();
        }
        let err = ckpts.latest(&cfg).unwrap_err().to_string();
        assert!(err.contains("none of its 2 checkpoints can be read"), "{err}");
        assert!(err.contains("ckpt-000000020.rlck: not a checkpoint (wrong magic bytes)"), "{err}");
        assert_eq!(ckpts.files().len(), 2, "nothing set aside");
        assert_eq!(newest_in(&dir), Some(dir.join("ckpt-000000020.rlck")));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The file is magic, u64 length, CRC32, bincode body (as before the
    /// writer was shared), and a save that fails leaves the checkpoints that
    /// were there, no partial one under a `ckpt-` name and no temporary file.
    #[test]
    fn the_format_is_pinned_and_a_failed_save_leaves_the_old_ones() {
        let dir = std::env::temp_dir().join(format!("ckpt-fail-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let cfg = Config::defaults(AlgoId::Dqn);
        let ckpts = CheckpointDir::new(&dir, 3).unwrap();
        let path = ckpts.save(&checkpoint(&cfg, 10)).unwrap();
        let body = bincode::serde::encode_to_vec(checkpoint(&cfg, 10), config()).unwrap();
        let expected =
            [&MAGIC[..], &(body.len() as u64).to_le_bytes(), &crc32fast::hash(&body).to_le_bytes(), &body].concat();
        assert_eq!(std::fs::read(&path).unwrap(), expected);
        // The next checkpoint's name is taken by a non-empty directory: the rename fails.
        std::fs::create_dir_all(dir.join("ckpt-000000020.rlck").join("x")).unwrap();
        assert!(ckpts.save(&checkpoint(&cfg, 20)).is_err());
        let mut names: Vec<String> =
            std::fs::read_dir(&dir).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        assert_eq!(names, ["ckpt-000000010.rlck", "ckpt-000000020.rlck"], "no temporary file left");
        std::fs::remove_dir_all(dir.join("ckpt-000000020.rlck")).unwrap();
        assert_eq!(ckpts.latest(&cfg).unwrap().unwrap().1.episode, 10);
        // Truncated and foreign files are named as such.
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 1]).unwrap();
        assert!(CheckpointDir::read(&path).unwrap_err().to_string().contains("truncated checkpoint"));
        std::fs::write(&path, b"RLPOLICY").unwrap();
        assert!(CheckpointDir::read(&path).unwrap_err().to_string().contains("wrong magic"));
        // An older format (its body no longer fits this Config) is named by version.
        let mut old = bytes.clone();
        old[6..8].copy_from_slice(b"03");
        std::fs::write(&path, &old).unwrap();
        let e = CheckpointDir::read(&path).unwrap_err().to_string();
        assert!(e.contains("checkpoint format 03, this program reads format 04 only"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
