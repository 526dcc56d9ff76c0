//! One training session: the bookkeeping both training loops share — the
//! single-process loop ([`crate::train`]) and the learner of a run with
//! actors ([`crate::distributed`]) — so that a stopping rule, a metric or a
//! checkpoint field is one edit, as Sample Factory's serial and parallel
//! runners share one runner.
//!
//! A loop feeds the agent however its steps arrive, calls
//! [`Session::count_step`] for every environment step it learns from, and
//! [`Session::end_episode`] when an episode ends, which does, in order:
//!
//! ```text
//! agent.end_episode(episode)                  (ε and α schedules)
//! lag ← learner's updates − weights version the episode was played with   (actors only)
//! ema, mean100 ← tracker.record(return);  observer.episode(record)        (metrics file, progress)
//! re-initialise if, reinit_after episodes after the last initialisation, ema < reinit_below
//! stop if ema ≥ until_ema (after ⌈1/α⌉ episodes), mean100 ≥ until_mean100 (after 100), episode = episodes,
//!      the clock ≥ max_seconds, or SIGINT/SIGTERM
//! every eval_every episodes: eval_episodes greedy episodes → observer.eval; the best kept as FILE.best
//! checkpoint every checkpoint_every updates (unless stopping: the end writes one)
//! ```
//!
//! and [`Session::finish`] ends the run: the last checkpoint, the policy
//! (`--save FILE`, atomically), the summary.

use crate::agents::{Agent, AgentStats};
use crate::checkpoint::{Checkpoint, CheckpointError, Checkpointing};
use crate::config::Config;
use crate::metrics::{DistributedStats, EpisodeRecord, EvalRecord, Milestone, ReturnTracker, StopReason, Summary};
use crate::policy_file::{PolicyFileError, SavedPolicy};
use rlcore::env::EnvError;
use rlcore::nn::NnError;
use rlcore::rng::{derive_seed, seeded};
use rlcore::state::{State, StateError};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The network could not be built.
    #[error("cannot build the network")]
    Network(#[from] NnError),
    /// The environment refused a step (a bug: agents only emit valid actions).
    #[error("environment error")]
    Env(#[from] EnvError),
    /// Reporting failed (e.g. the metrics file could not be written).
    #[error("cannot write metrics")]
    Report(#[from] std::io::Error),
    /// A checkpoint could not be written.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// A checkpoint does not fit this run.
    #[error("cannot resume")]
    Resume(#[from] StateError),
    /// The policy (`--save`) could not be written.
    #[error("cannot save the policy")]
    Save(#[from] PolicyFileError),
    /// The environment cannot be stepped here (a `gym:` one in this process),
    /// or its sizes are unknown.
    #[error(transparent)]
    EnvName(#[from] crate::config::ConfigError),
    /// A `gym:` environment could not be evaluated through Gymnasium.
    #[error("--eval-every")]
    Serve(#[from] crate::gym_eval::ServeError),
    /// `--eval-every` on a `gym:` environment with nothing to serve it.
    #[error("--eval-every on {0}: no Python interpreter was given to serve it (the learner's --python)")]
    NoServer(crate::env_name::EnvName),
}

/// Receives what a run reports.
pub trait Observer {
    /// An episode ended.
    ///
    /// # Errors
    /// Reporting failed; the run stops with this error.
    fn episode(&mut self, record: &EpisodeRecord, agent: &AgentStats) -> std::io::Result<()>;
    /// A periodic greedy evaluation (`--eval-every`) ended.
    ///
    /// # Errors
    /// Reporting failed; the run stops with this error.
    fn eval(&mut self, _record: &EvalRecord) -> std::io::Result<()> {
        Ok(())
    }
    /// How busy the learner of a run with actors is and how far behind
    /// each actor plays (every few seconds, and with `last` at the end).
    ///
    /// # Errors
    /// Reporting failed.
    fn load(&mut self, _load: &crate::distributed::Load, _last: bool) -> std::io::Result<()> {
        Ok(())
    }
    /// The run ended.
    ///
    /// # Errors
    /// Reporting failed.
    fn summary(&mut self, summary: &Summary) -> std::io::Result<()>;
}

/// What a training run keeps besides its metrics: the policy, and the
/// periodic greedy evaluation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Outputs {
    /// Save the final policy here (and, with `eval`, the best one as
    /// [`best_path`] of it).
    pub save: Option<PathBuf>,
    /// Evaluate the greedy policy every so many episodes.
    pub eval: Option<EvalEvery>,
    /// Stop after this many seconds of training.
    pub max_seconds: Option<f64>,
    /// What serves a `gym:` environment to `eval` (`python -m rl_actor serve`).
    pub gym: Option<crate::gym_eval::GymServe>,
}

/// `--eval-every N --eval-episodes M`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EvalEvery {
    /// Episodes of training between evaluations (N).
    pub every: usize,
    /// Greedy episodes per evaluation (M).
    pub episodes: usize,
}

/// Where the best policy of a run saved to `save` is kept: `save` with
/// `.best` appended (`dqn.rlp` → `dqn.rlp.best`).
pub fn best_path(save: &Path) -> PathBuf {
    let mut name = save.as_os_str().to_owned();
    name.push(".best");
    PathBuf::from(name)
}

/// The random stream the periodic evaluation's start states come from:
/// purpose `"eval-every"`, apart from every stream of training and from
/// `launcher eval`'s (`"eval"`), so the best policy is not chosen on the
/// start states it is later judged on. Every evaluation of a run plays the
/// same start states, so their means compare.
pub fn eval_seed(seed: u64) -> u64 {
    derive_seed(seed, "eval-every", 0)
}

/// How an episode that ended was played.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeEnd {
    /// Undiscounted return.
    pub ret: f64,
    /// Steps.
    pub length: u32,
    /// The actor that played it and the weights version its last action was
    /// chosen with (runs with actors).
    pub played_by: Option<(u16, u64)>,
}

/// Policy lag of the episodes so far, in updates: min, sum, max.
pub type Lag = (u64, u64, u64);

/// The state of a training run between its steps.
pub struct Session<'a> {
    cfg: &'a Config,
    /// The agent being trained.
    pub agent: Box<dyn Agent>,
    n_actions: usize,
    observer: &'a mut dyn Observer,
    outputs: &'a Outputs,
    tracker: ReturnTracker,
    rules: Rules,
    start: Instant,
    episode: usize,
    env_steps: u64,
    lag: Lag,
    best_eval: Option<f64>,
    /// The `gym:` environment `eval` plays, started at the first evaluation.
    served: Option<crate::gym_eval::Served>,
    ckpt: Option<&'a Checkpointing>,
    /// Update count at the last checkpoint.
    saved_at: u64,
    stopped: Option<StopReason>,
}

impl<'a> Session<'a> {
    /// A session of `cfg` training `agent` (for `n_actions` actions),
    /// reporting to `observer`, keeping `outputs` and checkpointing as
    /// `ckpt` says.
    pub fn new(
        cfg: &'a Config,
        agent: Box<dyn Agent>,
        n_actions: usize,
        observer: &'a mut dyn Observer,
        outputs: &'a Outputs,
        ckpt: Option<&'a Checkpointing>,
    ) -> Self {
        Session {
            cfg,
            agent,
            n_actions,
            observer,
            outputs,
            tracker: ReturnTracker::with_thresholds(cfg.ema_alpha, crate::metrics::thresholds(&cfg.env)),
            rules: Rules::new(cfg),
            start: Instant::now(),
            episode: 0,
            env_steps: 0,
            lag: (u64::MAX, 0, 0),
            best_eval: None,
            served: None,
            ckpt,
            saved_at: 0,
            stopped: None,
        }
    }

    /// Continue from checkpoint `c`: the agent, counters, EMA, rules and
    /// clock exactly as they were. Gives back the checkpoint's state, for
    /// what the loop keeps itself (the environment's stream in one process).
    ///
    /// # Errors
    /// The agent's part of the state does not fit.
    pub fn resume(&mut self, c: Checkpoint) -> Result<State, TrainError> {
        self.agent.load(&c.state)?;
        (self.tracker, self.rules, self.episode, self.env_steps, self.lag, self.best_eval) =
            (c.tracker, c.rules, c.episode, c.env_steps, c.lag, c.best_eval);
        self.tracker.set_thresholds(crate::metrics::thresholds(&self.cfg.env));
        self.start -= Duration::from_secs_f64(c.wall_s.max(0.0));
        self.saved_at = self.agent.stats().updates;
        Ok(c.state)
    }

    /// Where the run reports.
    pub fn observer(&mut self) -> &mut dyn Observer {
        self.observer
    }

    /// The run's configuration.
    pub fn config(&self) -> &Config {
        self.cfg
    }

    /// One more environment step was learned from.
    pub fn count_step(&mut self) {
        self.env_steps += 1;
    }

    /// Episodes finished so far.
    pub fn episodes(&self) -> usize {
        self.episode
    }

    /// Environment steps so far.
    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }

    /// Seconds since the run started (a resumed run continues its clock).
    pub fn elapsed_s(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// The EMA and 100-episode mean (NaN before the first episode).
    pub fn returns(&self) -> (f64, f64) {
        if self.episode == 0 { (f64::NAN, f64::NAN) } else { self.tracker.current() }
    }

    /// Policy lag so far: min, mean, max (zeros before the first episode).
    pub fn lag(&self) -> (u64, f64, u64) {
        if self.episode == 0 { (0, 0.0, 0) } else { (self.lag.0, self.lag.1 as f64 / self.episode as f64, self.lag.2) }
    }

    /// Why the run is stopping, once it is.
    pub fn stopped(&self) -> Option<StopReason> {
        self.stopped
    }

    /// Stop for the wall-clock limit or a signal, if either applies.
    pub fn check_clock_and_signals(&mut self) {
        if self.stopped.is_none() {
            if self.outputs.max_seconds.is_some_and(|m| self.elapsed_s() >= m) {
                self.stopped = Some(StopReason::MaxSeconds);
            } else if crate::shutdown::requested() {
                self.stopped = Some(StopReason::Signal);
            }
        }
    }

    /// An episode ended: schedules, metrics, the report's rules, the
    /// periodic evaluation and checkpoint (the module doc gives the order).
    /// `extra` adds the loop's own state to a checkpoint. Returns whether
    /// the weights were re-initialised.
    ///
    /// # Errors
    /// Reporting, evaluating, saving or checkpointing failed.
    pub fn end_episode(&mut self, e: EpisodeEnd, extra: &dyn Fn(&mut State)) -> Result<bool, TrainError> {
        self.episode += 1;
        let episode = self.episode;
        self.agent.end_episode(episode);
        if let Some((_, version)) = e.played_by {
            let lag = self.agent.stats().updates.saturating_sub(version);
            self.lag = (self.lag.0.min(lag), self.lag.1 + lag, self.lag.2.max(lag));
        }
        let wall_s = self.elapsed_s();
        let (ema, mean100) = self.tracker.record(e.ret, Milestone { episode, env_steps: self.env_steps, wall_s });
        let record = EpisodeRecord {
            episode,
            ret: e.ret,
            length: e.length,
            ema,
            mean100,
            env_steps: self.env_steps,
            wall_s,
            actor: e.played_by.map(|(actor, _)| actor),
            weights_version: e.played_by.map(|(_, version)| version),
        };
        self.observer.episode(&record, &self.agent.stats())?;
        let reinitialised = self.rules.reinitialise_now(ema);
        if reinitialised {
            self.agent.reinitialise();
        }
        if let Some(goal) = self.rules.reached_goal(&self.tracker) {
            self.stopped = Some(goal);
        } else if episode >= self.cfg.episodes {
            self.stopped = Some(StopReason::Episodes);
        } else {
            self.check_clock_and_signals();
        }
        if let Some(ev) = self.outputs.eval
            && episode.is_multiple_of(ev.every.max(1))
        {
            self.evaluate(ev.episodes)?;
        }
        if self.stopped.is_none() && self.ckpt.is_some_and(|c| self.agent.stats().updates >= self.saved_at + c.every) {
            self.checkpoint(extra)?;
        }
        Ok(reinitialised)
    }

    /// The policy as it is now, in the form `--save` writes.
    pub fn policy(&self) -> SavedPolicy {
        SavedPolicy::of(self.agent.as_ref(), self.cfg.algo, self.cfg.env.as_str(), self.n_actions)
    }

    /// Play `episodes` greedy episodes from [`eval_seed`]'s start states,
    /// report them, and keep the best policy so far beside `--save`'s file.
    fn evaluate(&mut self, episodes: usize) -> Result<(), TrainError> {
        let policy = self.policy();
        let net = policy.network()?;
        let seed = eval_seed(self.cfg.seed);
        let returns = if self.cfg.env.is_gym() {
            let mut served = match (self.served.take(), &self.outputs.gym) {
                (Some(served), _) => served,
                (None, Some(serve)) => crate::gym_eval::Served::start(serve, &self.cfg.env)?,
                (None, None) => return Err(TrainError::NoServer(self.cfg.env.clone())),
            };
            let returns = served.play(&policy, &net, episodes, seed)?;
            self.served = Some(served);
            returns
        } else {
            policy.evaluate_from(&net, self.cfg.builtin_env()?, episodes, &mut seeded(seed))?
        };
        let (mean, std) = rlcore::stats::mean_std(&returns);
        let best = self.best_eval.is_none_or(|b| mean > b);
        let record = EvalRecord { episode: self.episode, env_steps: self.env_steps, episodes, mean, std, best };
        self.observer.eval(&record)?;
        if best {
            self.best_eval = Some(mean);
            if let Some(save) = &self.outputs.save {
                policy.save(&best_path(save))?;
            }
        }
        Ok(())
    }

    /// Write a checkpoint, if the run checkpoints; `extra` adds the loop's
    /// own state.
    ///
    /// # Errors
    /// Writing failed.
    pub fn checkpoint(&mut self, extra: &dyn Fn(&mut State)) -> Result<(), TrainError> {
        let Some(ck) = self.ckpt else { return Ok(()) };
        let mut state = State::default();
        self.agent.save(&mut state, ck.replay);
        extra(&mut state);
        let c = Checkpoint {
            config: self.cfg.clone(),
            episode: self.episode,
            env_steps: self.env_steps,
            wall_s: self.elapsed_s(),
            lag: self.lag,
            tracker: self.tracker.clone(),
            rules: self.rules.clone(),
            best_eval: self.best_eval,
            state,
        };
        ck.dir.save(&c)?;
        self.saved_at = self.agent.stats().updates;
        Ok(())
    }

    /// End the run: the last checkpoint, the policy (`--save`), the summary
    /// (with `distributed`'s figures for a run with actors), reported and
    /// returned.
    ///
    /// # Errors
    /// Checkpointing, saving or reporting failed.
    pub fn finish(
        mut self,
        extra: &dyn Fn(&mut State),
        distributed: Option<DistributedStats>,
    ) -> Result<Summary, TrainError> {
        self.checkpoint(extra)?;
        if let Some(save) = &self.outputs.save {
            self.policy().save(save)?;
        }
        let stopped = self.stopped.unwrap_or(StopReason::Episodes);
        let mut summary = Summary::new(
            self.cfg.algo.as_str(),
            self.cfg.env.as_str(),
            self.cfg.seed,
            self.episode,
            self.env_steps,
            self.agent.stats().updates,
            self.rules.reinitialisations,
            stopped,
            &self.tracker,
            self.elapsed_s(),
        );
        summary.distributed = distributed;
        self.observer.summary(&summary)?;
        Ok(summary)
    }
}

/// The report's rules applied after every episode: re-initialise when,
/// `reinit_after` episodes after the last (re-)initialisation, the EMA is
/// still below `reinit_below` (checked once per initialisation), and stop
/// when the EMA reaches `until_ema` (once it has averaged its time
/// constant: [`ReturnTracker::ema_settled`]) or the 100-episode mean
/// `until_mean100` (once it spans 100 episodes).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Rules {
    reinit_after: usize,
    reinit_below: f64,
    until_ema: Option<f64>,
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
        if self.until_ema.is_some_and(|u| tracker.ema_settled() && tracker.ema() >= u) {
            Some(StopReason::UntilEma)
        } else if self.until_mean100.is_some_and(|u| tracker.full_mean100().is_some_and(|m| m >= u)) {
            Some(StopReason::UntilMean100)
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_best_policy_sits_beside_the_saved_one() {
        assert_eq!(best_path(Path::new("runs/dqn.rlp")), PathBuf::from("runs/dqn.rlp.best"));
    }

    #[test]
    fn until_ema_waits_for_the_ema_to_average_its_time_constant() {
        let mut cfg = Config::defaults(protocol::AlgoId::Dqn);
        cfg.until_ema = Some(-100.0);
        let rules = Rules::new(&cfg);
        let mut tracker = ReturnTracker::new(cfg.ema_alpha);
        let at = |episode| Milestone { episode, env_steps: 0, wall_s: 0.0 };
        let mut stopped_at = None;
        for episode in 1..=30 {
            // One lucky short episode first, as the first to end of many environments is.
            tracker.record(if episode == 1 { -70.0 } else { -95.0 }, at(episode));
            if let Some(why) = rules.reached_goal(&tracker) {
                stopped_at = Some((episode, why));
                break;
            }
        }
        assert_eq!(stopped_at, Some((20, StopReason::UntilEma)));
    }

    #[test]
    fn reinitialisation_is_checked_once_per_initialisation() {
        let mut cfg = Config::defaults(protocol::AlgoId::Dqn);
        cfg.reinit_after = 3;
        let mut rules = Rules::new(&cfg);
        let fired: Vec<bool> = (0..7).map(|_| rules.reinitialise_now(-500.0)).collect();
        assert_eq!(fired, [false, false, true, false, false, true, false]);
        assert_eq!(rules.reinitialisations, 2);
        let mut learned = Rules::new(&cfg);
        assert!(!(0..10).any(|_| learned.reinitialise_now(-100.0)), "once past the bar, never again");
    }
}
