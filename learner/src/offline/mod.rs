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
//! evaluate the greedy policy (a gym: env through `python -m rl_actor serve`); save it (--save)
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
//!
//! Files: [`load`] reads and checks recordings (and is what `learner
//! inspect` reports from), [`train`] learns from what it loaded.

mod load;
mod train;

pub use load::{FileReport, Loaded, load};
pub use train::{OfflineOptions, OfflineReport, train};

use crate::policy_file::PolicyFileError;
use protocol::AlgoId;
use protocol::recording::RecordingError;
use rlcore::env::EnvError;
use rlcore::nn::NnError;
use std::path::PathBuf;

/// The most (actor, env) streams learning from recordings follows: far more
/// than any run has (actors × environments of at most 4096 each), far less
/// than a damaged or forged header's 65536 × 65536.
pub const MAX_STREAMS: usize = 1 << 20;

/// Why offline learning or inspection failed.
#[derive(Debug, thiserror::Error)]
pub enum OfflineError {
    /// A recording is unreadable, or its header does not fit its environment.
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// The recordings name actors and environments so far apart that
    /// following each (actor, env)'s episodes would take more than
    /// [`MAX_STREAMS`] streams: not what actors write.
    #[error(
        "the recordings name actor {actor} and environment {env}: following ({actors} actors × {envs} environments) \
         streams is more than {MAX_STREAMS}; these are not recordings an actor wrote"
    )]
    TooManyStreams {
        /// The highest actor index.
        actor: usize,
        /// The highest environment index.
        env: usize,
        /// Actors followed (the highest index + 1).
        actors: usize,
        /// Environments followed per actor.
        envs: usize,
    },
    /// Two of the recordings are one actor's same recording.
    #[error(
        "{again} is the recording {first} is (the same actor, run seed and creation time, and the same transitions as \
         far as the shorter goes): its transitions would be learned twice; give it once"
    )]
    SameRecording {
        /// The first name it was given by.
        first: PathBuf,
        /// The second.
        again: PathBuf,
    },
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
        "the recordings hold {have} valid transitions ({rejected} rejected; `learner inspect` says why), and a \
         mini-batch update needs at least {need} (batch_size); no update can be made"
    )]
    TooFew {
        /// Accepted transitions.
        have: usize,
        /// The mini-batch size.
        need: usize,
        /// Transitions the checks rejected.
        rejected: u64,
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
    #[error("cannot build the network")]
    Network(#[from] NnError),
    /// Evaluation failed.
    #[error("evaluation")]
    Env(#[from] EnvError),
    /// The policy could not be saved.
    #[error(transparent)]
    Save(#[from] PolicyFileError),
    /// The sizes a `gym:` environment's recordings give are not a run's.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// A `gym:` environment's evaluation episodes failed.
    #[error("evaluating the learned policy")]
    Serve(#[from] crate::gym_eval::ServeError),
    /// The served `gym:` environment is not the one the recordings are of.
    #[error(
        "the recordings say {env} has {obs_dim} observations and {n_actions} actions (their header), and Gymnasium's \
         does not: {why}"
    )]
    NotTheRecordings {
        /// The environment.
        env: String,
        /// The recordings' observation size.
        obs_dim: usize,
        /// Their action count.
        n_actions: usize,
        /// What the served environment does instead.
        why: String,
    },
    /// A `gym:` environment's evaluation has no Python to play it.
    #[error("{0} is evaluated through Gymnasium, and no interpreter was given for it")]
    NoServer(String),
}

#[cfg(test)]
mod tests;
