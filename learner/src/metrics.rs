//! What a run reports: one record per episode, the EMA and 100-episode mean
//! of returns, the first time each crossed the environment's thresholds
//! ([`thresholds`]: Acrobot's −100 and −75, CartPole's 475 and 195), and the
//! summary.
//!
//! # Terms
//! - **EMA**: `ema ← (1 − α)·ema + α·G` with `α = ema_alpha` (0.05 by
//!   default, a time constant of about 20 episodes), starting at the first
//!   return. The report's figures and its `--until-ema` stopping rule use it.
//!   It counts as having reached a threshold (a milestone, `--until-ema`)
//!   only once it has averaged its time constant, `⌈1/α⌉` episodes (20 by
//!   default; at most 100): before that it is a few returns, and with many
//!   environments the first episodes to end are the short ones, so a lucky
//!   first return would otherwise stop a run at once. In one process the
//!   first return is a random policy's (Acrobot −500, CartPole about 20),
//!   from which the EMA takes longer than 20 episodes to climb to a goal,
//!   so runs there stop where they did before this rule.
//! - **mean100**: the mean return of the last 100 episodes (of all so far
//!   before the 100th), the figure Gymnasium and Stable-Baselines3 report. It
//!   counts as having reached a threshold only once it spans 100 episodes.
//!
//! # Metrics file
//! JSON lines: one [`EpisodeRecord`] per episode, with `--eval-every` an
//! `{"eval": ...}` line ([`EvalRecord`]) after every N-th, then
//! `{"summary": ...}` ([`Summary`]). Nothing but `wall_s` depends on the machine's speed, so two
//! runs with one seed and config agree byte for byte once `wall_s` is removed.

use crate::env_name::EnvName;
use serde::Serialize;
use std::collections::{BTreeMap, VecDeque};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// The thresholds whose first crossing the summary reports, on Acrobot-v1
/// (and every env without its own: [`thresholds`]): Gymnasium's goal and the
/// report's.
pub const THRESHOLDS: [f64; 2] = [-100.0, -75.0];

/// CartPole-v1's thresholds: Gymnasium's goal for v1 (475, what the
/// benchmark stops at) and for v0 (195).
pub const CARTPOLE_THRESHOLDS: [f64; 2] = [475.0, 195.0];

/// The thresholds of environment `env`: CartPole-v1's for `cartpole-v1` and
/// `gym:CartPole-v1`, [`THRESHOLDS`] for the others.
pub fn thresholds(env: &EnvName) -> [f64; 2] {
    if env.gym_id() == "CartPole-v1" { CARTPOLE_THRESHOLDS } else { THRESHOLDS }
}

/// One finished episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeRecord {
    /// 1-based episode number.
    pub episode: usize,
    /// Undiscounted return.
    #[serde(rename = "return")]
    pub ret: f64,
    /// Steps.
    pub length: u32,
    /// EMA of returns after this episode.
    pub ema: f64,
    /// Mean return of the last (up to) 100 episodes.
    pub mean100: f64,
    /// Environment steps so far, this episode's included.
    pub env_steps: u64,
    /// Seconds since the run started.
    pub wall_s: f64,
    /// The actor that played it (runs with actors only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub actor: Option<u16>,
    /// The weights version it was played with (runs with actors only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub weights_version: Option<u64>,
}

/// When a statistic first reached a threshold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Milestone {
    /// The episode.
    pub episode: usize,
    /// Environment steps by then.
    pub env_steps: u64,
    /// Seconds by then.
    pub wall_s: f64,
}

/// The EMA and 100-episode window over a stream of returns.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct ReturnTracker {
    alpha: f64,
    /// Not in checkpoints (their format stays): the session sets them from
    /// the configuration's env, which a resumed run must share.
    #[serde(skip, default = "acrobot_thresholds")]
    thresholds: [f64; 2],
    ema: Option<f64>,
    window: VecDeque<f64>,
    window_sum: f64,
    best_ema: f64,
    best_mean100: f64,
    ema_reached: [Option<Milestone>; 2],
    mean100_reached: [Option<Milestone>; 2],
}

fn acrobot_thresholds() -> [f64; 2] {
    THRESHOLDS
}

impl ReturnTracker {
    /// An empty tracker with EMA smoothing factor `alpha` and the thresholds
    /// of Acrobot-v1 ([`THRESHOLDS`]).
    pub fn new(alpha: f64) -> Self {
        Self::with_thresholds(alpha, THRESHOLDS)
    }

    /// An empty tracker with EMA smoothing factor `alpha` whose milestones
    /// are the first crossings of `thresholds` ([`thresholds`] of the env).
    pub fn with_thresholds(alpha: f64, thresholds: [f64; 2]) -> Self {
        ReturnTracker {
            alpha,
            thresholds,
            ema: None,
            window: VecDeque::with_capacity(100),
            window_sum: 0.0,
            best_ema: f64::NEG_INFINITY,
            best_mean100: f64::NEG_INFINITY,
            ema_reached: [None; 2],
            mean100_reached: [None; 2],
        }
    }

    /// Add a return; gives `(ema, mean100)` after it.
    pub fn record(&mut self, ret: f64, at: Milestone) -> (f64, f64) {
        let ema = match self.ema {
            None => ret,
            Some(e) => (1.0 - self.alpha) * e + self.alpha * ret,
        };
        self.ema = Some(ema);
        if self.window.len() == 100 {
            self.window_sum -= self.window.pop_front().unwrap_or(0.0);
        }
        self.window.push_back(ret);
        self.window_sum += ret;
        let mean100 = self.window_sum / self.window.len() as f64;
        self.best_ema = self.best_ema.max(ema);
        let full = self.window.len() == 100;
        if full {
            self.best_mean100 = self.best_mean100.max(mean100);
        }
        let settled = self.ema_settled();
        for (i, &t) in self.thresholds.iter().enumerate() {
            if settled && ema >= t && self.ema_reached[i].is_none() {
                self.ema_reached[i] = Some(at);
            }
            if full && mean100 >= t && self.mean100_reached[i].is_none() {
                self.mean100_reached[i] = Some(at);
            }
        }
        (ema, mean100)
    }

    /// The current EMA (`-inf` before any episode).
    pub fn ema(&self) -> f64 {
        self.ema.unwrap_or(f64::NEG_INFINITY)
    }

    /// Episodes the EMA must average before it counts as reaching a
    /// threshold: its time constant `⌈1/α⌉`, at most the 100 the window
    /// holds (which is what counts them, so checkpoints keep their format).
    pub fn ema_warmup(&self) -> usize {
        // 1/0.05 is 20 up to rounding: the ε keeps ⌈·⌉ from making it 21.
        ((1.0 / self.alpha - 1e-9).ceil().max(1.0) as usize).min(100)
    }

    /// Has the EMA averaged [`Self::ema_warmup`] episodes?
    pub fn ema_settled(&self) -> bool {
        self.window.len() >= self.ema_warmup()
    }

    /// The current EMA and mean of the last (up to) 100 returns (`-inf` and
    /// NaN before any episode).
    pub fn current(&self) -> (f64, f64) {
        (self.ema(), if self.window.is_empty() { f64::NAN } else { self.window_sum / self.window.len() as f64 })
    }

    /// The mean of the last 100 returns, once there have been 100.
    pub fn full_mean100(&self) -> Option<f64> {
        (self.window.len() == 100).then(|| self.window_sum / 100.0)
    }

    /// The thresholds whose first crossings it records (after a checkpoint
    /// is read back, [`THRESHOLDS`] until [`Self::set_thresholds`]).
    pub fn thresholds(&self) -> [f64; 2] {
        self.thresholds
    }

    /// Record crossings of `thresholds` from now on (a resumed run's env's).
    pub fn set_thresholds(&mut self, thresholds: [f64; 2]) {
        self.thresholds = thresholds;
    }

    /// When the EMA first reached each of the thresholds.
    pub fn ema_reached(&self) -> &[Option<Milestone>] {
        &self.ema_reached
    }

    /// When the full 100-episode mean first reached each of the thresholds.
    pub fn mean100_reached(&self) -> &[Option<Milestone>] {
        &self.mean100_reached
    }

    fn milestones(&self, m: &[Option<Milestone>]) -> BTreeMap<String, Option<Milestone>> {
        self.thresholds.iter().zip(m).map(|(t, m)| (format!("{t}"), *m)).collect()
    }
}

/// One periodic greedy evaluation (`--eval-every`), written to the metrics
/// file as `{"eval": ...}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalRecord {
    /// Training episodes finished when it was taken.
    pub episode: usize,
    /// Environment steps by then.
    pub env_steps: u64,
    /// Greedy episodes played.
    pub episodes: usize,
    /// Their mean return.
    pub mean: f64,
    /// Their standard deviation (population).
    pub std: f64,
    /// The best mean of the run so far (with `--save FILE`, kept as `FILE.best`).
    pub best: bool,
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopReason {
    /// The episode budget was used.
    Episodes,
    /// The EMA reached `until_ema`.
    UntilEma,
    /// The 100-episode mean reached `until_mean100`.
    UntilMean100,
    /// The run's time budget (`max_seconds`) was used.
    MaxSeconds,
    /// SIGINT or SIGTERM asked it to stop.
    Signal,
}

/// The last line of a metrics file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Algorithm.
    pub algo: String,
    /// Environment.
    pub env: String,
    /// Seed.
    pub seed: u64,
    /// Episodes played.
    pub episodes: usize,
    /// Environment steps.
    pub env_steps: u64,
    /// Gradient updates.
    pub updates: u64,
    /// Re-initialisations of the weights.
    pub reinitialisations: u32,
    /// Why the run ended.
    pub stopped: StopReason,
    /// Final EMA.
    pub final_ema: f64,
    /// Best EMA.
    pub best_ema: f64,
    /// Best full 100-episode mean (null before 100 episodes).
    pub best_mean100: Option<f64>,
    /// First crossing of each threshold by the EMA (key: threshold).
    pub ema_reached: BTreeMap<String, Option<Milestone>>,
    /// First crossing of each threshold by the full 100-episode mean.
    pub mean100_reached: BTreeMap<String, Option<Milestone>>,
    /// Seconds the run took.
    pub wall_s: f64,
    /// Transport figures of a run with actors.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distributed: Option<DistributedStats>,
}

/// What a run with actors adds to its summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DistributedStats {
    /// Actor processes.
    pub actors: usize,
    /// Transitions received, valid or not.
    pub transitions_received: u64,
    /// Transitions rejected (never trained on).
    pub transitions_rejected: u64,
    /// Weight broadcasts.
    pub broadcasts: u64,
    /// Policy lag of the episodes (learner's version at arrival − the version played with): min, mean, max.
    pub lag_min: u64,
    /// Mean lag.
    pub lag_avg: f64,
    /// Maximum lag.
    pub lag_max: u64,
    /// Episodes left out of the metrics because some of their steps were
    /// rejected, or their end never came (their actor restarted in the middle).
    pub episodes_broken: u64,
    /// Transitions each actor could run ahead of the learner.
    pub max_ahead: u64,
    /// Steps per environment and round, in a `--lockstep` run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lockstep: Option<u64>,
}

impl Summary {
    /// The summary of a run whose returns `tracker` followed.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        algo: &str,
        env: &str,
        seed: u64,
        episodes: usize,
        env_steps: u64,
        updates: u64,
        reinitialisations: u32,
        stopped: StopReason,
        tracker: &ReturnTracker,
        wall_s: f64,
    ) -> Self {
        Summary {
            algo: algo.to_string(),
            env: env.to_string(),
            seed,
            episodes,
            env_steps,
            updates,
            reinitialisations,
            stopped,
            final_ema: tracker.ema(),
            best_ema: tracker.best_ema,
            best_mean100: tracker.best_mean100.is_finite().then_some(tracker.best_mean100),
            ema_reached: tracker.milestones(&tracker.ema_reached),
            mean100_reached: tracker.milestones(&tracker.mean100_reached),
            wall_s,
            distributed: None,
        }
    }
}

/// Writes a metrics file, flushing every line so a crash loses nothing
/// already reported.
pub struct MetricsWriter {
    out: BufWriter<File>,
}

impl MetricsWriter {
    /// Create (truncate) the file.
    ///
    /// # Errors
    /// The file cannot be created.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        Ok(MetricsWriter { out: BufWriter::new(File::create(path)?) })
    }

    /// Continue the file of a run resumed after `episodes` episodes: keep its
    /// lines of episodes 1 to `episodes` (a line after them, or the summary,
    /// was written after the checkpoint and is dropped), then append.
    ///
    /// # Errors
    /// The file cannot be read or rewritten.
    pub fn resume(path: &Path, episodes: usize) -> std::io::Result<Self> {
        let (text, existed) = match std::fs::read_to_string(path) {
            Ok(t) => (t, true),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => (String::new(), false),
            Err(e) => return Err(e),
        };
        let mut kept = String::new();
        let mut seen = std::collections::BTreeSet::new();
        for line in text.lines() {
            let Ok(v) = serde_json::from_str::<serde_json::Value>(line) else { continue };
            let played = v.get("episode").and_then(serde_json::Value::as_u64);
            let episode = played.or_else(|| v.get("eval").and_then(|e| e.get("episode")).and_then(|e| e.as_u64()));
            if episode.is_some_and(|e| e as usize <= episodes) {
                kept.push_str(line);
                kept.push('\n');
                seen.extend(played);
            }
        }
        // A file that holds the run must hold every episode up to the
        // checkpoint's, or continuing it would leave a gap. (A new file
        // starts at the next episode.)
        if existed && seen.len() != episodes {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!(
                    "it holds {} of the {episodes} episodes the checkpoint has played: continuing it would leave a \
                     gap; give --metrics the run's whole file, or a new one",
                    seen.len()
                ),
            ));
        }
        let tmp = path.with_extension("resume.tmp");
        std::fs::write(&tmp, kept)?;
        std::fs::rename(&tmp, path)?;
        let file = std::fs::OpenOptions::new().append(true).open(path)?;
        Ok(MetricsWriter { out: BufWriter::new(file) })
    }

    /// Append one JSON line.
    ///
    /// # Errors
    /// Writing failed.
    pub fn line<T: Serialize>(&mut self, value: &T) -> std::io::Result<()> {
        serde_json::to_writer(&mut self.out, value)?;
        self.out.write_all(b"\n")?;
        self.out.flush()
    }

    /// Append an evaluation line `{"eval": ...}`.
    ///
    /// # Errors
    /// Writing failed.
    pub fn eval(&mut self, eval: &EvalRecord) -> std::io::Result<()> {
        #[derive(Serialize)]
        struct Wrapped<'a> {
            eval: &'a EvalRecord,
        }
        self.line(&Wrapped { eval })
    }

    /// Append the summary line `{"summary": ...}`.
    ///
    /// # Errors
    /// Writing failed.
    pub fn summary(&mut self, summary: &Summary) -> std::io::Result<()> {
        #[derive(Serialize)]
        struct Wrapped<'a> {
            summary: &'a Summary,
        }
        self.line(&Wrapped { summary })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(episode: usize) -> Milestone {
        Milestone { episode, env_steps: episode as u64 * 10, wall_s: 0.0 }
    }

    #[test]
    fn ema_and_window() {
        let mut t = ReturnTracker::new(0.5);
        assert_eq!(t.record(-500.0, at(1)), (-500.0, -500.0));
        assert_eq!(t.record(-100.0, at(2)), (-300.0, -300.0));
        for i in 3..=102 {
            t.record(-80.0, at(i));
        }
        let (ema, mean) = t.record(-80.0, at(103));
        assert!((ema - -80.0).abs() < 1e-9 && (mean - -80.0).abs() < 1e-12);
        // The EMA crossed −100 at episode 6 (−300 → −190 → −135 → −107.5 → −93.75);
        // the full window first reached −100 at episode 100.
        assert_eq!(t.ema_reached()[0].unwrap().episode, 6);
        assert_eq!(t.mean100_reached()[0].unwrap().episode, 100);
        assert!(t.ema_reached()[1].is_none());
    }

    #[test]
    fn a_lucky_first_return_is_no_milestone_until_the_ema_has_averaged_its_time_constant() {
        let mut t = ReturnTracker::new(0.05);
        assert_eq!(t.ema_warmup(), 20);
        // The first episode to end is a short one: the EMA is −63 at once, but it is one return.
        t.record(-63.0, at(1));
        assert!(t.ema() >= -75.0 && !t.ema_settled());
        for i in 2..=19 {
            t.record(-90.0, at(i));
        }
        assert!(t.ema_reached().iter().all(Option::is_none), "not before 20 episodes");
        t.record(-90.0, at(20));
        assert!(t.ema_settled());
        assert_eq!((t.ema_reached()[0], t.ema_reached()[1]), (Some(at(20)), None));
        // The time constant is ⌈1/α⌉, bounded by the window that counts it.
        assert_eq!(ReturnTracker::new(1.0).ema_warmup(), 1);
        assert_eq!(ReturnTracker::new(0.3).ema_warmup(), 4);
        assert_eq!(ReturnTracker::new(0.001).ema_warmup(), 100);
    }

    #[test]
    fn cartpole_milestones_are_its_goals_and_survive_a_checkpoint() {
        let cartpole: EnvName = "cartpole-v1".parse().unwrap();
        assert_eq!(thresholds(&cartpole), [475.0, 195.0]);
        assert_eq!(thresholds(&"gym:CartPole-v1".parse().unwrap()), [475.0, 195.0]);
        assert_eq!(thresholds(&"acrobot-v1".parse().unwrap()), THRESHOLDS);
        let mut t = ReturnTracker::with_thresholds(0.05, thresholds(&cartpole));
        for i in 1..=99 {
            t.record(300.0, at(i));
        }
        assert!(t.mean100_reached().iter().all(Option::is_none), "not before 100 episodes");
        t.record(300.0, at(100));
        assert_eq!((t.mean100_reached()[0], t.mean100_reached()[1]), (None, Some(at(100))));
        // Each 500 replacing a 300 adds 2: 300 + 2·88 = 476 ≥ 475.
        for i in 101..=200 {
            t.record(500.0, at(i));
        }
        assert_eq!(t.mean100_reached()[0], Some(at(188)));
        let s = Summary::new("mc-a2c", "cartpole-v1", 1, 200, 2000, 200, 0, StopReason::Episodes, &t, 0.0);
        assert_eq!(s.mean100_reached.keys().collect::<Vec<_>>(), ["195", "475"]);
        // The EMA (α = 0.05) was 300 from the first return, but counts from its 20th.
        assert_eq!((s.mean100_reached["475"], s.ema_reached["195"]), (Some(at(188)), Some(at(20))));
        // A checkpoint keeps the milestones; the session puts the thresholds back.
        let bytes = bincode::serde::encode_to_vec(&t, bincode::config::standard()).unwrap();
        let (mut back, _): (ReturnTracker, _) =
            bincode::serde::decode_from_slice(&bytes, bincode::config::standard()).unwrap();
        assert_eq!(back.thresholds(), THRESHOLDS);
        back.set_thresholds(thresholds(&cartpole));
        assert_eq!(back.mean100_reached(), t.mean100_reached());
    }

    #[test]
    fn a_resumed_file_keeps_the_evaluations_of_the_episodes_it_keeps() {
        let path = std::env::temp_dir().join(format!("metrics-resume-{}.jsonl", std::process::id()));
        let eval = |episode| EvalRecord { episode, env_steps: 0, episodes: 2, mean: -90.0, std: 1.0, best: true };
        let mut w = MetricsWriter::create(&path).unwrap();
        for e in 1..=4 {
            let mut r = EpisodeRecord {
                episode: e,
                ret: -100.0,
                length: 100,
                ema: -100.0,
                mean100: -100.0,
                env_steps: 100 * e as u64,
                wall_s: 0.0,
                actor: None,
                weights_version: None,
            };
            r.ret -= e as f64;
            w.line(&r).unwrap();
            if e % 2 == 0 {
                w.eval(&eval(e)).unwrap();
            }
        }
        drop(w);
        drop(MetricsWriter::resume(&path, 3).unwrap());
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4, "episodes 1-3 and the evaluation after episode 2: {text}");
        assert!(lines[2].starts_with("{\"eval\":{\"episode\":2,"), "{text}");
        // A file that lacks episodes the checkpoint played is not continued
        // with a gap; a new file is started.
        let err = MetricsWriter::resume(&path, 5).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(err.contains("it holds 3 of the 5 episodes"), "{err}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), text, "the refused file is left as it was");
        std::fs::remove_file(&path).unwrap();
        drop(MetricsWriter::resume(&path, 5).unwrap());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "");
        std::fs::remove_file(&path).unwrap();
    }
}
