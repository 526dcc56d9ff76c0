//! Reading recordings: each file's header and chunks checked, each record
//! checked as the live inbox checks it, and each (actor, env)'s episodes
//! followed (the module doc of [`crate::offline`] says what counts as whole).

use super::OfflineError;
use crate::env_name::EnvName;
use protocol::check::{EnvCount, Rejection, Rejections, check_transition};
use protocol::recording::{Damage, RecordingHeader, RecordingReader};
use protocol::{Batch, TransitionRef, TransitionWord};
use std::collections::BTreeMap;
use std::path::PathBuf;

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
    /// Where its accepted transitions are in [`Loaded::words`].
    pub words: std::ops::Range<usize>,
}

impl FileReport {
    /// Mean return of the whole episodes that ended in the file (NaN if none).
    pub fn mean_return(&self) -> f64 {
        if self.episodes == 0 { f64::NAN } else { self.return_sum / self.episodes as f64 }
    }
}

/// Recordings read and checked.
#[derive(Debug)]
pub struct Loaded {
    /// Their environment.
    pub env: EnvName,
    /// Observations per transition: a built-in environment's, or for a
    /// `gym:` one the first recording's header's (every later one's must match).
    pub obs_dim: usize,
    /// Actions, from the same place.
    pub n_actions: usize,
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

    /// Whether files `a` and `b` are one actor's same recording: the same
    /// header (actor, run seed, creation time), and the transitions of one
    /// the first of the other's (a copy, or a copy made while it grew). Two
    /// actors of one index started in the same second write the same header
    /// but not the same transitions.
    pub fn same_recording(&self, a: usize, b: usize) -> bool {
        let (fa, fb) = (&self.files[a], &self.files[b]);
        let (wa, wb) = (&self.words[fa.words.clone()], &self.words[fb.words.clone()]);
        let n = wa.len().min(wb.len());
        fa.header == fb.header && wa[..n] == wb[..n]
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
/// A built-in environment's recordings must have its sizes. A `gym:`
/// environment's sizes are what its actors found in Gymnasium: the first
/// recording's header gives them, and every other recording must agree.
///
/// # Errors
/// See [`OfflineError`].
pub fn load(files: &[PathBuf], env: Option<&EnvName>, skip_corrupt: bool) -> Result<Loaded, OfflineError> {
    let mut loaded: Option<Loaded> = None;
    for path in files {
        let mut reader = RecordingReader::open(path)?;
        let header = reader.header();
        let found: EnvName =
            header.env.parse().map_err(|_| OfflineError::UnknownEnv { path: path.clone(), env: header.env.clone() })?;
        let recorded = (usize::from(header.obs_dim), usize::from(header.n_actions));
        match (env, &loaded) {
            // Compared as names (a built-in's in any case), as --env parses them.
            (Some(e), _) if found != *e => {
                let (path, found, expected) = (path.clone(), header.env.clone(), e.to_string());
                return Err(protocol::recording::RecordingError::WrongEnv { path, found, expected }.into());
            }
            (None, Some(first)) if found != first.env => {
                return Err(OfflineError::MixedEnvs {
                    path: path.clone(),
                    found: found.to_string(),
                    first: first.env.to_string(),
                });
            }
            _ => {}
        }
        let (obs_dim, n_actions) = match (&loaded, found.builtin()) {
            (_, Some(id)) => rlcore::env::spec(id),
            (Some(first), None) => (first.obs_dim, first.n_actions),
            (None, None) => recorded,
        };
        reader.expect_shape((obs_dim, n_actions))?;
        let loaded = loaded.get_or_insert_with(|| Loaded {
            env: found,
            obs_dim,
            n_actions,
            words: Vec::new(),
            files: Vec::new(),
        });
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
            words: loaded.words.len()..loaded.words.len(),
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
        report.words.end = loaded.words.len();
        loaded.files.push(report);
    }
    Ok(loaded.unwrap_or_else(|| {
        let env = env.cloned().unwrap_or(EnvName::Builtin(rlcore::env::EnvId::AcrobotV1));
        let (obs_dim, n_actions) = env.builtin().map_or((1, 1), rlcore::env::spec);
        Loaded { env, obs_dim, n_actions, words: Vec::new(), files: Vec::new() }
    }))
}
