//! Offline DQN: the replay memory filled with every accepted transition of
//! the recordings, then a fixed number of mini-batch updates, a greedy
//! evaluation and the saved policy.
//!
//! The transitions reach the agent as a run's would, through
//! [`EpisodeStreams`]: each environment of each actor is its own stream, so
//! `--n-step` windows never mix environments, and a step that does not
//! continue its environment's last one cuts its stream ([`crate::agents::Step::cut`]).

use super::{FileReport, OfflineError, load};
use crate::agents::Agent;
use crate::agents::Feed;
use crate::agents::dqn::Dqn;
use crate::config::Config;
use crate::gym_eval::{GymServe, Served};
use crate::policy_file::SavedPolicy;
use crate::progress::ProgressBar;
use crate::streams::EpisodeStreams;
use protocol::AlgoId;
use std::path::PathBuf;
use std::time::Instant;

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
    /// Where a `gym:` environment's evaluation episodes are played
    /// (`python -m rl_actor serve`); needed only to evaluate one.
    pub gym: Option<GymServe>,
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
    /// A signal (SIGINT, SIGTERM) stopped the updates before all were made;
    /// the policy was saved as it was, and not evaluated.
    pub interrupted: bool,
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
    let loaded = load(&opts.files, Some(&cfg.env), opts.skip_corrupt)?;
    // One actor's recording given twice (by two names, or copied) would
    // have every transition learned twice.
    for i in 0..loaded.files.len() {
        if let Some(j) = (0..i).find(|&j| loaded.same_recording(j, i)) {
            let (first, again) = (loaded.files[j].path.clone(), loaded.files[i].path.clone());
            return Err(OfflineError::SameRecording { first, again });
        }
    }
    let (obs_dim, n_actions) = (loaded.obs_dim, loaded.n_actions);
    let mut cfg = cfg.clone();
    if cfg.env.is_gym() {
        // The sizes its actors found in Gymnasium, checked as the launcher checks them.
        (cfg.obs_dim, cfg.n_actions) = (Some(obs_dim), Some(n_actions));
        cfg.validate()?;
    }
    // What gates an update is Dqn::learn_step's: a mini-batch of distinct
    // stored transitions (the memory is grown below to hold them all).
    if loaded.len() < cfg.batch_size {
        let rejected = loaded.files.iter().map(|f| f.rejected.total()).sum();
        return Err(OfflineError::TooFew { have: loaded.len(), need: cfg.batch_size, rejected });
    }
    cfg.memory_size = cfg.memory_size.max(loaded.len());
    // A gym: env's evaluation is played by a server started now, so that an
    // interpreter, module or environment that cannot serve it, or sizes
    // that are not the recordings', are found before the updates.
    let mut served = match (&cfg.env, &opts.gym) {
        (env, None) if env.is_gym() && opts.eval_episodes > 0 => return Err(OfflineError::NoServer(env.to_string())),
        (env, Some(serve)) if env.is_gym() && opts.eval_episodes > 0 => {
            let mut served = Served::start(serve, env)?;
            let not_theirs =
                |why: String| OfflineError::NotTheRecordings { env: env.to_string(), obs_dim, n_actions, why };
            if let Some(why) = served.misfit(obs_dim, n_actions)? {
                return Err(not_theirs(why));
            }
            Some(served)
        }
        _ => None,
    };
    let mut dqn = Dqn::new(&cfg, obs_dim, n_actions)?;
    let (actors, envs) =
        loaded.transitions().fold((1, 1), |(a, e), t| (a.max(usize::from(t.actor) + 1), e.max(usize::from(t.env) + 1)));
    if actors * envs > super::MAX_STREAMS {
        return Err(OfflineError::TooManyStreams { actor: actors - 1, env: envs - 1, actors, envs });
    }
    let mut streams = EpisodeStreams::new(Feed::Steps, actors, envs, obs_dim);
    for t in loaded.transitions() {
        streams.push(&t, |s| dqn.remember(s));
    }
    let asked = opts.updates.unwrap_or(loaded.len() as u64);
    let start = Instant::now();
    let before = dqn.stats().updates;
    let mut bar = ProgressBar::new(asked, opts.progress);
    let mut interrupted = false;
    for u in 1..=asked {
        if !dqn.learn_step() {
            break;
        }
        bar.tick(u);
        if crate::shutdown::requested() {
            interrupted = u < asked;
            break;
        }
    }
    bar.finish();
    let updates = dqn.stats().updates - before;
    if updates != asked && !interrupted {
        return Err(OfflineError::UpdatesMissing { made: updates, asked });
    }
    let train_s = start.elapsed().as_secs_f64();
    let saved = SavedPolicy::of(&dqn, cfg.algo, cfg.env.as_str(), n_actions);
    // Saved before it is evaluated: an evaluation that fails loses nothing.
    if let Some(path) = &opts.save {
        saved.save(path)?;
    }
    let net = saved.network()?;
    let eval_returns = match (cfg.env.builtin(), &mut served) {
        _ if interrupted => Vec::new(),
        (Some(env), _) => saved.evaluate(&net, env, opts.eval_episodes, cfg.seed)?,
        (None, Some(served)) => served.play(&saved, &net, opts.eval_episodes, cfg.seed)?,
        (None, None) => Vec::new(),
    };
    let transitions = loaded.len();
    Ok(OfflineReport { files: loaded.files, transitions, updates, eval_returns, train_s, interrupted })
}
