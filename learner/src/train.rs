//! The single-process training loop, exactly as the report ran it: one
//! environment, one agent, synchronously, step after step.
//!
//! ```text
//! for episode in 1..=episodes:
//!     s ← env.reset()
//!     until the episode ends:
//!         a ← agent.act(s);  s', r, terminated, truncated ← env.step(a)
//!         agent.observe(s, a, r, s', terminated, truncated);  s ← s'
//!     agent.end_episode()                    (ε and α schedules)
//!     ema ← (1−α)·ema + α·return
//!     re-initialise if, reinit_after episodes after the last initialisation, ema < reinit_below
//!     stop if ema ≥ until_ema or the 100-episode mean ≥ until_mean100
//! ```
//!
//! The environment draws from `derive_seed(seed, "env", 0)`, the agent from
//! its own streams, so a seed and a config fix every number of the run.

use crate::agents::{self, Agent, AgentStats, Transition};
use crate::checkpoint::{Checkpoint, CheckpointError, Checkpointing};
use crate::config::Config;
use crate::metrics::{EpisodeRecord, Milestone, ReturnTracker, StopReason, Summary};
use rlcore::env::EnvError;
use rlcore::nn::NnError;
use rlcore::rng::{Rng, derive_seed, seeded};
use rlcore::state::{State, get_rng, put_rng};
use std::time::{Duration, Instant};

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The network could not be built.
    #[error("cannot build the network: {0}")]
    Network(#[from] NnError),
    /// The environment refused a step (a bug: agents only emit valid actions).
    #[error("environment error: {0}")]
    Env(#[from] EnvError),
    /// Reporting failed (e.g. the metrics file could not be written).
    #[error("cannot write metrics: {0}")]
    Report(#[from] std::io::Error),
    /// A checkpoint could not be written.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// A checkpoint does not fit this run.
    #[error("cannot resume: {0}")]
    Resume(#[from] rlcore::state::StateError),
}

/// Receives what a run reports.
pub trait Observer {
    /// An episode ended.
    ///
    /// # Errors
    /// Reporting failed; the run stops with this error.
    fn episode(&mut self, record: &EpisodeRecord, agent: &AgentStats) -> std::io::Result<()>;
    /// The run ended.
    ///
    /// # Errors
    /// Reporting failed.
    fn summary(&mut self, summary: &Summary) -> std::io::Result<()>;
}

/// Train `cfg.algo` on `cfg.env` in this process; reports every episode to
/// `observer` and returns the summary.
///
/// # Errors
/// See [`TrainError`].
pub fn run(cfg: &Config, observer: &mut dyn Observer) -> Result<Summary, TrainError> {
    run_with(cfg, observer, None, None)
}

/// [`run`], checkpointing as `ckpt` says, and continuing from `resumed` if
/// given (the agent, the environment's stream, the counters, the EMA and the
/// rules exactly as they were: the rest of the run is the one it would have
/// been).
///
/// # Errors
/// See [`TrainError`].
pub fn run_with(
    cfg: &Config,
    observer: &mut dyn Observer,
    ckpt: Option<&Checkpointing>,
    resumed: Option<Checkpoint>,
) -> Result<Summary, TrainError> {
    rlcore::nn::flush_denormals();
    let mut env = rlcore::env::make(cfg.env);
    let mut env_rng = seeded(derive_seed(cfg.seed, "env", 0));
    let (obs_dim, n_actions) = (env.obs_dim(), env.n_actions());
    let mut agent = agents::make(cfg, obs_dim, n_actions)?;
    let mut obs = vec![0.0f32; obs_dim];
    let mut next_obs = vec![0.0f32; obs_dim];
    let mut tracker = ReturnTracker::new(cfg.ema_alpha);
    let mut start = Instant::now();
    let mut env_steps = 0u64;
    let mut rules = Rules::new(cfg);
    let mut stopped = StopReason::Episodes;
    let mut episodes = 0;
    if let Some(c) = resumed {
        agent.load(&c.state)?;
        env_rng = get_rng(&c.state, "env.rng")?;
        (tracker, rules, episodes, env_steps) = (c.tracker, c.rules, c.episode, c.env_steps);
        start -= Duration::from_secs_f64(c.wall_s.max(0.0));
    }
    let mut saved_at = agent.stats().updates;
    let save = |agent: &dyn Agent,
                env_rng: &Rng,
                (episode, env_steps): (usize, u64),
                tracker: &ReturnTracker,
                rules: &Rules| {
        let Some(ck) = ckpt else { return Ok(()) };
        let mut state = State::default();
        agent.save(&mut state, ck.replay);
        put_rng(&mut state, "env.rng", env_rng);
        let c = Checkpoint {
            config: cfg.clone(),
            episode,
            env_steps,
            wall_s: start.elapsed().as_secs_f64(),
            lag: (0, 0, 0),
            tracker: tracker.clone(),
            rules: rules.clone(),
            weights_sequence: 0,
            state,
        };
        ck.dir.save(&c).map(|_| ())
    };

    for episode in episodes + 1..=cfg.episodes {
        env.reset(&mut env_rng, &mut obs);
        let (mut ret, mut length) = (0.0f64, 0u32);
        loop {
            let action = agent.act(&obs);
            let out = env.step(action, &mut next_obs)?;
            ret += out.reward;
            length += 1;
            env_steps += 1;
            agent.observe(&Transition {
                obs: &obs,
                action,
                reward: out.reward as f32,
                next_obs: &next_obs,
                terminated: out.terminated,
                truncated: out.truncated,
                next_action: None,
            });
            if out.done() {
                break;
            }
            std::mem::swap(&mut obs, &mut next_obs);
        }
        agent.end_episode(episode);
        episodes = episode;
        let wall_s = start.elapsed().as_secs_f64();
        let (ema, mean100) = tracker.record(ret, Milestone { episode, env_steps, wall_s });
        observer.episode(
            &EpisodeRecord {
                episode,
                ret,
                length,
                ema,
                mean100,
                env_steps,
                wall_s,
                actor: None,
                weights_version: None,
            },
            &agent.stats(),
        )?;

        if rules.reinitialise_now(ema) {
            agent.reinitialise();
        }
        if let Some(goal) = rules.reached_goal(&tracker) {
            stopped = goal;
            break;
        }
        if crate::shutdown::requested() {
            stopped = StopReason::Signal;
            break;
        }
        if ckpt.is_some_and(|c| agent.stats().updates >= saved_at + c.every) {
            save(agent.as_ref(), &env_rng, (episodes, env_steps), &tracker, &rules)?;
            saved_at = agent.stats().updates;
        }
    }
    save(agent.as_ref(), &env_rng, (episodes, env_steps), &tracker, &rules)?;
    let summary = rules.summary(cfg, (episodes, env_steps), agent.stats().updates, stopped, &tracker, start);
    observer.summary(&summary)?;
    Ok(summary)
}

/// The report's rules applied after every episode: re-initialise when,
/// `reinit_after` episodes after the last (re-)initialisation, the EMA is
/// still below `reinit_below` (checked once per initialisation), and stop
/// when the EMA reaches `until_ema` or the 100-episode mean `until_mean100`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Rules {
    reinit_after: usize,
    reinit_below: f64,
    until_ema: Option<f64>,
    #[serde(default)]
    until_mean100: Option<f64>,
    since_init: usize,
    learned: bool,
    /// Re-initialisations so far.
    pub reinitialisations: u32,
}

impl Rules {
    /// The rules of `cfg`, before any episode.
    pub fn new(cfg: &Config) -> Self {
        Rules {
            reinit_after: cfg.reinit_after,
            reinit_below: cfg.reinit_below,
            until_ema: cfg.until_ema,
            until_mean100: cfg.until_mean100,
            since_init: 0,
            learned: false,
            reinitialisations: 0,
        }
    }

    /// An episode ended with this EMA: must the weights be re-initialised?
    pub fn reinitialise_now(&mut self, ema: f64) -> bool {
        self.since_init += 1;
        if self.learned || self.since_init != self.reinit_after {
            return false;
        }
        if ema < self.reinit_below {
            self.reinitialisations += 1;
            self.since_init = 0;
            true
        } else {
            self.learned = true;
            false
        }
    }

    /// Which goal the returns so far reached, if any: `until_ema`, then
    /// `until_mean100`.
    pub fn reached_goal(&self, tracker: &ReturnTracker) -> Option<StopReason> {
        if self.until_ema.is_some_and(|u| tracker.ema() >= u) {
            Some(StopReason::UntilEma)
        } else if self.until_mean100.is_some_and(|u| tracker.full_mean100().is_some_and(|m| m >= u)) {
            Some(StopReason::UntilMean100)
        } else {
            None
        }
    }

    /// The summary of a run of `cfg` that played `(episodes, env_steps)`.
    pub fn summary(
        &self,
        cfg: &Config,
        (episodes, env_steps): (usize, u64),
        updates: u64,
        stopped: StopReason,
        tracker: &ReturnTracker,
        start: Instant,
    ) -> Summary {
        let (algo, env, elapsed) = (cfg.algo.as_str(), cfg.env.as_str(), start.elapsed().as_secs_f64());
        Summary::new(
            algo,
            env,
            cfg.seed,
            episodes,
            env_steps,
            updates,
            self.reinitialisations,
            stopped,
            tracker,
            elapsed,
        )
    }
}
