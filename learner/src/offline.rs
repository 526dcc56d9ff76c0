//! The learner standalone: learning from recorded transitions (`.tdat`
//! files written by actors with `--record`), with no actors at all, and
//! `learner inspect`, which says what recordings hold.
//!
//! ```text
//! for each file: check its header (magic, version, environment, its observation size and
//!     action count, its algorithm), read its chunks (a torn tail is reported; a corrupt
//!     chunk is an error, or with --skip-corrupt skipped)
//!     each record checked as the live inbox checks it: its actor is the header's, its
//!     environment one the actor has (protocol::check::EnvCount), no NaN, action in range,
//!     observation size; rejected ones counted by reason, never used
//!     each (actor, env) followed: whole episodes counted, broken ones counted apart
//! DQN: fill the replay memory with every accepted transition (grown to hold them all)
//! fewer than a mini-batch: an error (no update could be made)
//! repeat --updates times: one mini-batch update (target network every C updates)
//! evaluate the greedy policy; save it (--save)
//! ```
//!
//! Only the off-policy agents (`dqn`, `dqn-sarsa`) learn offline: the others
//! learn from the policy that is acting, and nothing acts here.
//!
//! # Whole and broken episodes
//!
//! An episode is *whole* when every step of it, from the step after its
//! (actor, env)'s previous episode end to its done step, was read and
//! accepted. Only whole episodes count in `episodes` and the mean return.
//! A recording starts with fresh episodes: an actor resets every environment
//! before its first step and creates its file before stepping, and an actor
//! restarted after a crash writes a new file (`actor-<i>.1.tdat`) and resets
//! too. So each (actor, env)'s first step in a file starts an episode, and
//! every file is followed on its own (an episode cut by the crash at the end
//! of `actor-<i>.tdat` does not continue in `actor-<i>.1.tdat`). What breaks
//! an episode:
//!
//! - a skipped corrupt chunk: every episode in progress, and the first
//!   episode of every environment first seen after it (its start may have
//!   been in the lost chunk);
//! - a rejected record (NaN, action, observation size): the episode it is
//!   part of, which ends at it if it is marked done; a record of another
//!   actor or an environment the actor does not have belongs to no episode
//!   of the file and breaks none;
//! - a discontinuity: a step whose `s` is not the `s'` of its environment's
//!   previous step (that step not having ended an episode). Recorded steps
//!   of one (actor, env) must be in time order; this is what can be checked
//!   of it. The step itself is still learned from (a transition stands on
//!   its own).
//!
//! Broken episodes are counted in `episodes_broken`; episodes still in
//! progress at the end of a file (the actor stopped, or a torn tail) in
//! `unfinished`. Neither enters the mean return.

use crate::agents::Agent;
use crate::agents::dqn::Dqn;
use crate::config::Config;
use crate::policy_file::{PolicyFileError, SavedPolicy};
use crate::streams::step;
use protocol::check::{EnvCount, Rejection, Rejections, check_transition};
use protocol::recording::{Damage, RecordingError, RecordingHeader, RecordingReader};
use protocol::{AlgoId, Batch, TransitionRef, TransitionWord};
use rlcore::env::EnvError;
use rlcore::env::EnvId;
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
    /// Transitions rejected by the checks, by reason.
    pub rejected: Rejections,
    /// Whole episodes that ended in the file (see the module docs).
    pub episodes: u64,
    /// Sum of their returns.
    pub return_sum: f64,
    /// Episodes that ended in the file but not whole: a step of them was in a
    /// skipped chunk, rejected, or out of order.
    pub episodes_broken: u64,
    /// Episodes in progress when the file ends.
    pub unfinished: u64,
    /// Steps whose `s` is not their environment's previous `s'`.
    pub discontinuities: u64,
    /// The actor's environments, from the file's first round (`None` if it
    /// was lost to damage; then only the records' actor was checked).
    pub envs: Option<usize>,
    /// Damage found and stepped over.
    pub damage: Vec<Damage>,
}

impl FileReport {
    /// Mean return of the whole episodes that ended in the file (NaN if none).
    pub fn mean_return(&self) -> f64 {
        if self.episodes == 0 { f64::NAN } else { self.return_sum / self.episodes as f64 }
    }
}

/// Why offline learning or inspection failed.
#[derive(Debug, thiserror::Error)]
pub enum OfflineError {
    /// A recording is unreadable, or its header does not fit its environment.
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
    /// Too few transitions for a single mini-batch update.
    #[error(
        "the recordings hold {have} valid transitions, and a mini-batch update needs at least {need} \
         (batch_size); no update can be made"
    )]
    TooFew {
        /// Accepted transitions.
        have: usize,
        /// The mini-batch size.
        need: usize,
    },
    /// `--updates 0`: nothing would be learned.
    #[error("--updates must be at least 1 (0 would save the untrained network)")]
    NoUpdates,
    /// Fewer updates were made than asked for (the agent declined some).
    #[error("only {made} of the {asked} updates asked for were made")]
    UpdatesMissing {
        /// Updates made.
        made: u64,
        /// Updates asked for.
        asked: u64,
    },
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
    /// The environment is not one this process can step (a `gym:` one).
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
}

/// Recordings read and checked.
pub struct Loaded {
    /// Their environment.
    pub env: EnvId,
    /// Observations per transition (the environment's).
    pub obs_dim: usize,
    /// Every accepted transition, file after file, in recorded order, as
    /// recorded (see [`Loaded::transitions`]).
    pub words: Vec<TransitionWord>,
    /// One report per file.
    pub files: Vec<FileReport>,
}

impl Loaded {
    /// The accepted transitions.
    pub fn transitions(&self) -> impl Iterator<Item = TransitionRef<'_>> {
        self.words.chunks_exact(protocol::stride_words(self.obs_dim)).map(TransitionRef::new)
    }

    /// How many were accepted.
    pub fn len(&self) -> usize {
        self.words.len() / protocol::stride_words(self.obs_dim)
    }

    /// None was accepted.
    pub fn is_empty(&self) -> bool {
        self.words.is_empty()
    }
}

/// One (actor, env) of a file, followed from episode end to episode end.
#[derive(Debug, Clone)]
struct Stream {
    /// Return of the episode so far.
    ret: f64,
    /// Steps of the episode so far.
    steps: u32,
    /// A step of this episode was lost, rejected or out of order.
    broken: bool,
    /// `s'` of the previous step, if it did not end an episode (and was accepted).
    next_obs: Option<Vec<f32>>,
}

impl Stream {
    fn new(broken: bool) -> Self {
        Stream { ret: 0.0, steps: 0, broken, next_obs: None }
    }
}

/// Follows every (actor, env) of one file and counts its episodes.
struct Episodes<'a> {
    report: &'a mut FileReport,
    streams: BTreeMap<u16, Stream>,
    /// Records were lost (a skipped chunk): an environment first seen from
    /// now on may have started its episode in them.
    lost: bool,
}

impl Episodes<'_> {
    /// A chunk was skipped: every episode in progress is cut.
    fn lose(&mut self) {
        self.lost = true;
        for s in self.streams.values_mut() {
            s.broken = true;
            s.next_obs = None;
        }
    }

    fn stream(&mut self, env: u16) -> &mut Stream {
        let lost = self.lost;
        self.streams.entry(env).or_insert_with(|| Stream::new(lost))
    }

    /// An accepted step.
    fn accept(&mut self, t: &TransitionRef<'_>) {
        let s = self.stream(t.env);
        let continuous = s.next_obs.as_ref().is_none_or(|prev| {
            prev.len() == t.obs.len() && prev.iter().zip(t.obs).all(|(a, b)| a.to_bits() == b.to_bits())
        });
        s.broken |= !continuous;
        s.ret += f64::from(t.reward);
        s.steps += 1;
        match (&mut s.next_obs, t.done()) {
            (_, true) => s.next_obs = None,
            (Some(prev), false) => prev.copy_from_slice(t.next_obs),
            (None, false) => s.next_obs = Some(t.next_obs.to_vec()),
        }
        let s = s.clone();
        if !continuous {
            self.report.discontinuities += 1;
        }
        if t.done() {
            self.end(t.env, s);
        }
    }

    /// A rejected step of environment `t.env` (its origin was checked).
    fn reject(&mut self, t: &TransitionRef<'_>) {
        let s = self.stream(t.env);
        s.broken = true;
        s.steps += 1;
        s.next_obs = None;
        let s = s.clone();
        if t.done() {
            self.end(t.env, s);
        }
    }

    fn end(&mut self, env: u16, s: Stream) {
        if s.broken {
            self.report.episodes_broken += 1;
        } else {
            self.report.episodes += 1;
            self.report.return_sum += s.ret;
        }
        self.streams.insert(env, Stream::new(false));
    }

    fn finish(self) {
        self.report.unfinished = self.streams.values().filter(|s| s.steps > 0).count() as u64;
    }
}

/// Read `files` (all of one environment, `env` if given), checking every
/// header and transition; corrupt chunks are skipped only with
/// `skip_corrupt`. See the module docs for what counts as an episode.
///
/// # Errors
/// See [`OfflineError`].
pub fn load(files: &[PathBuf], env: Option<EnvId>, skip_corrupt: bool) -> Result<Loaded, OfflineError> {
    let first = env.unwrap_or(EnvId::AcrobotV1);
    let mut loaded = Loaded { env: first, obs_dim: rlcore::env::spec(first).0, words: Vec::new(), files: Vec::new() };
    for (i, path) in files.iter().enumerate() {
        let mut reader = RecordingReader::open(path)?;
        let found: EnvId = reader
            .header()
            .env
            .parse()
            .map_err(|_| OfflineError::UnknownEnv { path: path.clone(), env: reader.header().env.clone() })?;
        match (env, i) {
            (Some(e), _) => reader.expect_env(e.as_str())?,
            (None, 0) => (loaded.env, loaded.obs_dim) = (found, rlcore::env::spec(found).0),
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
        reader.expect_shape((obs_dim, n_actions))?;
        let mut report = FileReport {
            path: path.clone(),
            header: reader.header().clone(),
            chunks: 0,
            transitions: 0,
            rejected: Rejections::default(),
            episodes: 0,
            return_sum: 0.0,
            episodes_broken: 0,
            unfinished: 0,
            discontinuities: 0,
            envs: None,
            damage: Vec::new(),
        };
        let mut origin = EnvCount::new(reader.header().actor);
        let mut rejected = Rejections::default();
        let mut episodes = Episodes { report: &mut report, streams: BTreeMap::new(), lost: false };
        loop {
            let damaged = reader.damage().len();
            let chunk = reader.next_chunk(skip_corrupt)?;
            if reader.damage()[damaged..].iter().any(|d| matches!(d, Damage::Corrupt { .. })) {
                origin.lost();
                episodes.lose();
            }
            let Some(chunk) = chunk else { break };
            episodes.report.chunks += 1;
            // The reader gives whole transitions of the header's obs_dim,
            // which expect_shape made the environment's.
            let Ok(batch) = Batch::new(&chunk, reader.obs_dim()) else {
                // Not possible from a sound reader; counted, never silent.
                rejected.record(Rejection::BatchLength);
                origin.lost();
                episodes.lose();
                continue;
            };
            for t in batch.iter() {
                episodes.report.transitions += 1;
                match origin.check(&t).and_then(|()| check_transition(&t, obs_dim, n_actions)) {
                    Ok(()) => {
                        episodes.accept(&t);
                        loaded.words.extend_from_slice(t.words());
                    }
                    Err(Rejection::Origin) => {
                        rejected.record(Rejection::Origin);
                    }
                    Err(why) => {
                        rejected.record(why);
                        episodes.reject(&t);
                    }
                }
            }
        }
        episodes.finish();
        report.rejected = rejected;
        report.envs = origin.envs().or(origin.seen());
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
    if opts.updates == Some(0) {
        return Err(OfflineError::NoUpdates);
    }
    let env = cfg.builtin_env()?;
    let loaded = load(&opts.files, Some(env), opts.skip_corrupt)?;
    // What gates an update is Dqn::learn_step's: a mini-batch of distinct
    // stored transitions (the memory is grown below to hold them all).
    if loaded.len() < cfg.batch_size {
        return Err(OfflineError::TooFew { have: loaded.len(), need: cfg.batch_size });
    }
    let (obs_dim, n_actions) = rlcore::env::spec(env);
    let mut cfg = cfg.clone();
    cfg.memory_size = cfg.memory_size.max(loaded.len());
    let mut dqn = Dqn::new(&cfg, obs_dim, n_actions)?;
    for t in loaded.transitions() {
        dqn.remember(&step(&t, None, 0));
    }
    let asked = opts.updates.unwrap_or(loaded.len() as u64);
    let start = Instant::now();
    let before = dqn.stats().updates;
    let mut bar = ProgressBar::new(asked, opts.progress);
    for u in 1..=asked {
        if !dqn.learn_step() {
            break;
        }
        bar.tick(u);
    }
    bar.finish();
    let updates = dqn.stats().updates - before;
    if updates != asked {
        return Err(OfflineError::UpdatesMissing { made: updates, asked });
    }
    let train_s = start.elapsed().as_secs_f64();
    let saved = SavedPolicy::of(&dqn, cfg.algo, env.as_str(), n_actions);
    let eval_returns = saved.evaluate(&saved.network()?, env, opts.eval_episodes, cfg.seed)?;
    if let Some(path) = &opts.save {
        saved.save(path)?;
    }
    let transitions = loaded.len();
    Ok(OfflineReport { files: loaded.files, transitions, updates, eval_returns, train_s })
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

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::recording::RecordingWriter;
    use protocol::{OwnedTransition, TERMINATED, TransitionHeader};
    use std::path::Path;

    /// One planned record: its transition and, if it is a step of an
    /// episode, which one (env, episode number).
    struct Planned {
        t: OwnedTransition,
        episode: Option<(u16, usize)>,
    }

    /// Two environments stepped in rounds, episodes of the given lengths per
    /// environment, observations continuous within an episode; `extra`
    /// records (foreign ones) inserted before the record they are keyed by.
    fn plan(lengths: [&[usize]; 2], rounds: usize, extra: &[(usize, OwnedTransition)]) -> Vec<Planned> {
        let mut out = Vec::new();
        let mut pos = [(0usize, 0usize, 0.0f32); 2]; // (episode, step in it, observation)
        for _ in 0..rounds {
            for env in 0..2u16 {
                if let Some((_, t)) = extra.iter().find(|(at, _)| *at == out.len()) {
                    out.push(Planned { t: t.clone(), episode: None });
                }
                let (episode, step, x) = &mut pos[usize::from(env)];
                let len = lengths[usize::from(env)][*episode % lengths[usize::from(env)].len()];
                let done = *step + 1 == len;
                let h = TransitionHeader {
                    action: 1,
                    reward: -1.0,
                    env,
                    flags: if done { TERMINATED } else { 0 },
                    ..Default::default()
                };
                let mut t = OwnedTransition::zeros(h, 6);
                (t.obs[0], t.next_obs[0]) = (*x, *x + 1.0);
                out.push(Planned { t, episode: Some((env, *episode)) });
                (*step, *x) = if done { (0, *x + 1000.0) } else { (*step + 1, *x + 1.0) };
                if done {
                    *episode += 1;
                }
            }
        }
        out
    }

    fn temp(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("offline-{name}-{}.tdat", std::process::id()))
    }

    /// Write `records` in chunks of `per_chunk`, corrupting chunk `bad`.
    fn write(path: &Path, records: &[Planned], per_chunk: usize, bad: Option<usize>) {
        let header = RecordingHeader::new("acrobot-v1", (6, 3), AlgoId::Dqn, 1, 0);
        let mut w = RecordingWriter::create(path, &header).unwrap();
        let mut offsets = Vec::new();
        let mut at = std::fs::metadata(path).unwrap().len() as usize;
        for chunk in records.chunks(per_chunk) {
            offsets.push(at);
            let ts: Vec<OwnedTransition> = chunk.iter().map(|p| p.t.clone()).collect();
            w.append(&OwnedTransition::batch(&ts)).unwrap();
            at += 12 + 80 * ts.len();
        }
        drop(w);
        if let Some(c) = bad {
            let mut bytes = std::fs::read(path).unwrap();
            bytes[offsets[c] + 30] ^= 0x40;
            std::fs::write(path, bytes).unwrap();
        }
    }

    /// The episodes that can be known whole: every step read (not in the
    /// corrupt chunk) and accepted, and the previous episode of its
    /// environment seen to end; and those whose done step was read but that
    /// are not whole.
    /// Returns (whole, broken, sum of the whole ones' returns).
    fn truth(records: &[Planned], per_chunk: usize, bad: Option<usize>, rejected: &[usize]) -> (u64, u64, f64) {
        // Per episode: all steps read and accepted, its done step read, its return.
        let mut eps: BTreeMap<(u16, usize), (bool, bool, f64)> = BTreeMap::new();
        for (i, p) in records.iter().enumerate() {
            let Some(key) = p.episode else { continue };
            let read = bad != Some(i / per_chunk);
            let e = eps.entry(key).or_insert((true, false, 0.0));
            e.0 &= read && !rejected.contains(&i);
            e.1 |= read && p.t.header.done();
            e.2 += f64::from(p.t.header.reward);
        }
        let (mut whole, mut broken, mut sum) = (0, 0, 0.0);
        for (&(env, n), &(all, done, ret)) in &eps {
            let prev_seen_ending = n == 0 || eps.get(&(env, n - 1)).is_some_and(|e| e.1);
            match (all && done && prev_seen_ending, done) {
                (true, _) => (whole, sum) = (whole + 1, sum + ret),
                (false, true) => broken += 1,
                (false, false) => {}
            }
        }
        (whole, broken, sum)
    }

    #[test]
    fn only_whole_episodes_count_after_a_skipped_chunk() {
        let records = plan([&[5, 9, 4, 7], &[8, 3, 6]], 60, &[]);
        let path = temp("skipped");
        for bad in [1, 4, 7] {
            write(&path, &records, 8, Some(bad));
            let f = &load(std::slice::from_ref(&path), None, true).unwrap().files[0];
            let (whole, broken, sum) = truth(&records, 8, Some(bad), &[]);
            assert!(broken > 0, "chunk {bad} cuts an episode");
            assert_eq!((f.episodes, f.episodes_broken, f.return_sum), (whole, broken, sum), "chunk {bad}: {f:?}");
            assert_eq!((f.envs, f.discontinuities, f.rejected.total()), (Some(2), 0, 0));
        }
        // Undamaged: every episode that ends is whole.
        write(&path, &records, 8, None);
        let f = &load(std::slice::from_ref(&path), None, false).unwrap().files[0];
        let (whole, broken, sum) = truth(&records, 8, None, &[]);
        assert_eq!((f.episodes, f.episodes_broken, broken, f.unfinished, f.return_sum), (whole, 0, 0, 2, sum));
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn rejected_and_foreign_records_are_counted_by_reason() {
        let foreign = OwnedTransition::zeros(TransitionHeader { actor: 3, ..Default::default() }, 6);
        let beyond = OwnedTransition::zeros(TransitionHeader { env: 2, ..Default::default() }, 6);
        let mut records = plan([&[6], &[5]], 30, &[(10, foreign), (21, beyond)]);
        // A NaN in env 1's third episode, an action out of range in env 0's fifth.
        let nan = records.iter().position(|p| p.episode == Some((1, 2))).unwrap() + 2;
        records[nan].t.header.reward = f32::NAN;
        let action = records.iter().position(|p| p.episode == Some((0, 4))).unwrap();
        records[action].t.header.action = 3;
        let path = temp("rejected");
        write(&path, &records, 7, None);
        let loaded = load(std::slice::from_ref(&path), None, false).unwrap();
        let f = &loaded.files[0];
        assert_eq!(f.rejected.count(Rejection::Origin), 2);
        assert_eq!(f.rejected.count(Rejection::NonFinite), 1);
        assert_eq!(f.rejected.count(Rejection::ActionOutOfRange), 1);
        assert_eq!(loaded.len(), records.len() - 4);
        let (whole, broken, sum) = truth(&records, 7, None, &[nan, action]);
        assert_eq!((f.episodes, f.episodes_broken, broken, f.return_sum), (whole, 2, 2, sum));
        assert_eq!(f.discontinuities, 0, "foreign records are no step of any episode");
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn out_of_order_steps_break_their_episode() {
        let mut records = plan([&[6], &[6]], 24, &[]);
        // Swap two consecutive steps of env 0's second episode.
        let i = records.iter().position(|p| p.episode == Some((0, 1))).unwrap() + 4;
        records.swap(i, i + 2);
        let path = temp("order");
        write(&path, &records, 10, None);
        let f = load(std::slice::from_ref(&path), None, false).unwrap().files.remove(0);
        assert_eq!((f.episodes, f.episodes_broken), (7, 1));
        assert_eq!(f.discontinuities, 3, "s3 after s1, s2 after s3, s4 after s2");
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn fewer_transitions_than_a_batch_is_an_error_and_nothing_is_saved() {
        let records = plan([&[5], &[5]], 10, &[]);
        let path = temp("few");
        write(&path, &records, 8, None);
        let mut cfg = Config::defaults(AlgoId::Dqn);
        cfg.hidden = vec![8];
        cfg.batch_size = 21;
        let save = temp("few-policy");
        let opts = OfflineOptions {
            files: vec![path.clone()],
            updates: Some(100),
            skip_corrupt: false,
            save: Some(save.clone()),
            eval_episodes: 0,
            progress: false,
        };
        let err = train(&cfg, &opts).unwrap_err().to_string();
        assert!(err.contains("20 valid transitions") && err.contains("at least 21"), "{err}");
        assert!(!save.exists());
        cfg.batch_size = 20;
        let r = train(&cfg, &opts).unwrap();
        assert_eq!((r.updates, r.transitions), (100, 20));
        assert!(SavedPolicy::load(&save).is_ok());
        let zero = OfflineOptions { updates: Some(0), ..opts };
        assert!(train(&cfg, &zero).unwrap_err().to_string().contains("--updates must be at least 1"));
        std::fs::remove_file(&path).unwrap();
        std::fs::remove_file(&save).unwrap();
    }
}
