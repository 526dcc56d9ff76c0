//! The learner standalone: learning from recorded transitions (`.tdat`
//! files written by actors with `--record`), with no actors at all, and
//! `learner inspect`, which says what recordings hold.
//!
//! ```text
//! for each file: check its header (magic, version, environment), read its chunks
//!     (a torn tail is reported; a corrupt chunk is an error, or with --skip-corrupt skipped)
//!     each transition checked (NaN, action range, observation size): rejected ones counted, never used
//! DQN: fill the replay memory with every accepted transition (grown to hold them all)
//! repeat --updates times: one mini-batch update (target network every C updates)
//! evaluate the greedy policy; save it (--save)
//! ```
//!
//! Only the off-policy agents (`dqn`, `dqn-sarsa`) learn offline: the others
//! learn from the policy that is acting, and nothing acts here.

use crate::agents::dqn::Dqn;
use crate::config::Config;
use crate::policy_file::{PolicyFileError, SavedPolicy};
use crate::streams::step;
use protocol::check::{Rejections, check_transition};
use protocol::recording::{Damage, RecordingError, RecordingHeader, RecordingReader};
use protocol::{AlgoId, EnvId, Transition};
use rlcore::env::EnvError;
use rlcore::nn::NnError;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// What one recording held.
#[derive(Debug, Clone)]
pub struct FileReport {
    /// The file.
    pub path: PathBuf,
    /// Its header.
    pub header: RecordingHeader,
    /// Whole chunks read.
    pub chunks: u64,
    /// Transitions read (valid or not).
    pub transitions: u64,
    /// Transitions rejected by the checks.
    pub rejected: Rejections,
    /// Episodes that ended in the file.
    pub episodes: u64,
    /// Sum of their returns.
    pub return_sum: f64,
    /// Damage found and stepped over.
    pub damage: Vec<Damage>,
}

impl FileReport {
    /// Mean return of the episodes that ended in the file (NaN if none).
    pub fn mean_return(&self) -> f64 {
        if self.episodes == 0 { f64::NAN } else { self.return_sum / self.episodes as f64 }
    }
}

/// Why offline learning or inspection failed.
#[derive(Debug, thiserror::Error)]
pub enum OfflineError {
    /// A recording is unreadable.
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// A recording names an environment this program does not know.
    #[error("{path}: unknown environment '{env}'")]
    UnknownEnv {
        /// The file.
        path: PathBuf,
        /// What it says.
        env: String,
    },
    /// Recordings of more than one environment were given.
    #[error("{path}: a recording of {found}, but the first one is of {first}")]
    MixedEnvs {
        /// The file.
        path: PathBuf,
        /// Its environment.
        found: String,
        /// The first file's.
        first: String,
    },
    /// Nothing to learn from.
    #[error("no valid transitions in the recordings")]
    Empty,
    /// The algorithm cannot learn offline.
    #[error("--algo {0} cannot learn from recordings: offline learning needs an off-policy agent (dqn or dqn-sarsa)")]
    NotOffPolicy(AlgoId),
    /// The network cannot be built.
    #[error("cannot build the network: {0}")]
    Network(#[from] NnError),
    /// Evaluation failed.
    #[error("evaluation: {0}")]
    Env(#[from] EnvError),
    /// The policy could not be saved.
    #[error(transparent)]
    Save(#[from] PolicyFileError),
}

/// Recordings read and checked.
pub struct Loaded {
    /// Their environment.
    pub env: EnvId,
    /// Every accepted transition, file after file, in recorded order.
    pub transitions: Vec<Transition>,
    /// One report per file.
    pub files: Vec<FileReport>,
}

/// Read `files` (all of one environment, `env` if given), checking every
/// transition; corrupt chunks are skipped only with `skip_corrupt`.
///
/// # Errors
/// See [`OfflineError`].
pub fn load(files: &[PathBuf], env: Option<EnvId>, skip_corrupt: bool) -> Result<Loaded, OfflineError> {
    let mut loaded = Loaded { env: env.unwrap_or(EnvId::AcrobotV1), transitions: Vec::new(), files: Vec::new() };
    for (i, path) in files.iter().enumerate() {
        let mut reader = RecordingReader::open(path)?;
        let found: EnvId = reader
            .header()
            .env
            .parse()
            .map_err(|_| OfflineError::UnknownEnv { path: path.clone(), env: reader.header().env.clone() })?;
        match (env, i) {
            (Some(e), _) => reader.expect_env(e)?,
            (None, 0) => loaded.env = found,
            (None, _) if found != loaded.env => {
                return Err(OfflineError::MixedEnvs {
                    path: path.clone(),
                    found: found.to_string(),
                    first: loaded.env.to_string(),
                });
            }
            _ => {}
        }
        let (obs_dim, n_actions) = rlcore::env::spec(found);
        let mut report = FileReport {
            path: path.clone(),
            header: reader.header().clone(),
            chunks: 0,
            transitions: 0,
            rejected: Rejections::default(),
            episodes: 0,
            return_sum: 0.0,
            damage: Vec::new(),
        };
        let mut returns: BTreeMap<(u16, u16), f64> = BTreeMap::new();
        while let Some(chunk) = reader.next_chunk(skip_corrupt)? {
            report.chunks += 1;
            for t in chunk {
                report.transitions += 1;
                if let Err(why) = check_transition(&t, obs_dim, n_actions) {
                    report.rejected.record(why);
                    returns.remove(&(t.actor, t.env));
                    continue;
                }
                let ret = returns.entry((t.actor, t.env)).or_insert(0.0);
                *ret += f64::from(t.reward);
                if t.done() {
                    report.episodes += 1;
                    report.return_sum += *ret;
                    returns.remove(&(t.actor, t.env));
                }
                loaded.transitions.push(t);
            }
        }
        report.damage = reader.damage().to_vec();
        loaded.files.push(report);
    }
    Ok(loaded)
}

/// How to learn offline.
#[derive(Debug, Clone)]
pub struct OfflineOptions {
    /// The recordings.
    pub files: Vec<PathBuf>,
    /// Mini-batch updates (default: one per transition).
    pub updates: Option<u64>,
    /// Skip corrupt chunks instead of failing.
    pub skip_corrupt: bool,
    /// Where to save the trained policy.
    pub save: Option<PathBuf>,
    /// Greedy evaluation episodes at the end (0: none).
    pub eval_episodes: usize,
    /// Print progress on stderr.
    pub progress: bool,
}

/// What offline learning did.
#[derive(Debug, Clone)]
pub struct OfflineReport {
    /// The files read.
    pub files: Vec<FileReport>,
    /// Transitions learned from.
    pub transitions: usize,
    /// Updates made.
    pub updates: u64,
    /// Greedy returns of the evaluation episodes.
    pub eval_returns: Vec<f64>,
    /// Seconds spent updating.
    pub train_s: f64,
}

/// Train `cfg.algo` (DQN) on the recordings of `opts`.
///
/// # Errors
/// See [`OfflineError`].
pub fn train(cfg: &Config, opts: &OfflineOptions) -> Result<OfflineReport, OfflineError> {
    if !matches!(cfg.algo, AlgoId::Dqn | AlgoId::DqnSarsa) {
        return Err(OfflineError::NotOffPolicy(cfg.algo));
    }
    rlcore::nn::flush_denormals();
    let loaded = load(&opts.files, Some(cfg.env), opts.skip_corrupt)?;
    if loaded.transitions.is_empty() {
        return Err(OfflineError::Empty);
    }
    let (obs_dim, n_actions) = rlcore::env::spec(cfg.env);
    let mut cfg = cfg.clone();
    cfg.memory_size = cfg.memory_size.max(loaded.transitions.len());
    let mut dqn = Dqn::new(&cfg, obs_dim, n_actions)?;
    for t in &loaded.transitions {
        dqn.remember(&step(t, None));
    }
    let updates = opts.updates.unwrap_or(loaded.transitions.len() as u64);
    let start = Instant::now();
    let mut bar = ProgressBar::new(updates, opts.progress);
    for u in 1..=updates {
        dqn.learn_step();
        bar.tick(u);
    }
    bar.finish();
    let train_s = start.elapsed().as_secs_f64();
    let saved = SavedPolicy::of(&dqn, cfg.algo, cfg.env, n_actions);
    let eval_returns = saved.evaluate(&saved.network()?, cfg.env, opts.eval_episodes, cfg.seed)?;
    if let Some(path) = &opts.save {
        saved.save(path)?;
    }
    Ok(OfflineReport { files: loaded.files, transitions: loaded.transitions.len(), updates, eval_returns, train_s })
}

/// A progress bar on stderr, `updates 12000/50000  [####....]  24 %  3.1 k/s
/// ETA 12 s`: redrawn in place four times a second on a terminal, a line
/// every five seconds otherwise (a log file).
struct ProgressBar {
    total: u64,
    start: Instant,
    last: Instant,
    on: bool,
    terminal: bool,
}

impl ProgressBar {
    fn new(total: u64, on: bool) -> Self {
        use std::io::IsTerminal;
        let terminal = std::io::stderr().is_terminal();
        ProgressBar { total, start: Instant::now(), last: Instant::now(), on, terminal }
    }

    fn tick(&mut self, done: u64) {
        let every = if self.terminal { Duration::from_millis(250) } else { Duration::from_secs(5) };
        if !self.on || self.last.elapsed() < every {
            return;
        }
        self.last = Instant::now();
        self.draw(done);
    }

    fn draw(&self, done: u64) {
        let secs = self.start.elapsed().as_secs_f64().max(1e-9);
        let rate = done as f64 / secs;
        let eta = if rate > 0.0 { (self.total - done) as f64 / rate } else { f64::INFINITY };
        let pct = 100.0 * done as f64 / self.total.max(1) as f64;
        let width = 30;
        let filled = (width as f64 * done as f64 / self.total.max(1) as f64) as usize;
        let bar: String = "#".repeat(filled) + &".".repeat(width - filled.min(width));
        let mut err = std::io::stderr().lock();
        let (start, end) = if self.terminal { ("\r", "") } else { ("", "\n") };
        let _ = write!(
            err,
            "{start}updates {done}/{}  [{bar}] {pct:>3.0} %  {:.1} k/s  ETA {eta:.0} s  {end}",
            self.total,
            rate / 1e3
        );
        let _ = err.flush();
    }

    fn finish(&self) {
        if self.on {
            self.draw(self.total);
            if self.terminal {
                eprintln!();
            }
        }
    }
}
