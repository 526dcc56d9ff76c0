//! The learner of a run with actor processes: it receives transitions from
//! every actor over shared memory, feeds them to the agent as if it stepped
//! each environment itself ([`EpisodeStreams`]), keeps the run's metrics,
//! broadcasts its weights, paces the actors with credit, and tells them to
//! stop when the run is over.
//!
//! ```text
//! publish weights; grant every actor max_ahead transitions
//! asynchronous:                                   --lockstep S (R = S · envs per actor and round):
//!   loop:                                           for round v = 0, 1, ...:
//!     take the batches that arrived, actor by actor   for actor i = 0..N: take its R transitions, in order
//!     for each valid transition: feed the agent        publish weights (sequence v+1)
//!        (DQN: replay + updates_per_step updates)      grant every actor R more, to be played with them
//!     every broadcast_every updates: publish weights
//!     grant each actor up to consumed + max_ahead
//!     nothing arrived: block on the wake-up event
//! each episode that ends: end_episode (ε, α); metrics; re-init rule; goal
//! until episodes, until_ema, until_mean100 or max_seconds; then publish STOP and wake the actors
//! ```
//!
//! In lockstep every actor plays each round with the same weights and the
//! learner consumes the round in actor order, so a seed gives the same
//! metrics file (wall times aside) on every run.

use crate::agents::{self, Agent, Feed};
use crate::broadcast::WeightsPublisher;
use crate::checkpoint::{Checkpoint, Checkpointing};
use crate::config::Config;
use crate::grants::CreditGrants;
use crate::inbox::{Arrival, TransitionInbox};
use crate::metrics::{DistributedStats, EpisodeRecord, Milestone, ReturnTracker, StopReason, Summary};
use crate::streams::{EpisodeStreams, Finished};
use crate::train::{Observer, Rules, TrainError};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use protocol::control::{EVERY_ACTOR, STOP};
use protocol::ipc::{IpcError, RunSpace};
use protocol::{AlgoId, Control, Status, WeightsHeader, unix_ns};
use std::time::{Duration, Instant};

/// Transition batches taken per pass of the asynchronous loop before
/// grants, broadcasts and the stop rules are looked at.
const DRAIN_BATCHES: usize = 8;

/// How often the learner publishes its [`Status`].
const STATUS_EVERY: Duration = Duration::from_millis(500);

/// How the learner takes part in a run.
#[derive(Debug, Clone)]
pub struct LearnerOptions {
    /// The run id every process of the run shares.
    pub run: String,
    /// Actor processes of the run.
    pub actors: usize,
    /// Environments each actor steps.
    pub envs: usize,
    /// Updates between weight broadcasts (asynchronous runs).
    pub broadcast_every: u64,
    /// Transitions an actor may publish beyond what the learner consumed
    /// (asynchronous runs).
    pub max_ahead: u64,
    /// `Some(S)`: lockstep rounds of S steps per environment.
    pub lockstep: Option<u64>,
    /// Stop after this many seconds, if set.
    pub max_seconds: Option<f64>,
    /// Give up when no transition has arrived for this long (dead actors).
    pub idle_timeout: Duration,
}

/// The default of `--max-ahead` for `algo`. DQN learns off-policy from
/// replay and can take some slack: 32 ahead with weights every 25 updates
/// (mean lag ≈ 44) reached an EMA of −100 in fewer episodes on three seeds
/// of three than 256 with 100 (lag ≈ 300). The other agents learn from each
/// step as it comes, with the policy that chose it: on TD(0)-A2C a lag of
/// about 30 updates made the policy collapse on two seeds of three, while 8
/// ahead (lag ≈ 9) learned on all.
pub fn default_max_ahead(algo: AlgoId) -> u64 {
    match algo {
        AlgoId::Dqn | AlgoId::DqnSarsa => 32,
        _ => 8,
    }
}

/// The default of `--broadcast-every` for `algo` (see [`default_max_ahead`]):
/// the on-policy agents need the learner's current policy (TD(0)-A2C did
/// not learn with 100).
pub fn default_broadcast_every(algo: AlgoId) -> u64 {
    match algo {
        AlgoId::Dqn | AlgoId::DqnSarsa => 25,
        _ => 4,
    }
}

/// Why a distributed run failed.
#[derive(Debug, thiserror::Error)]
pub enum DistributedError {
    /// The agent or reporting failed.
    #[error(transparent)]
    Train(#[from] TrainError),
    /// Shared memory failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// No actor sent anything for too long.
    #[error("no transitions from any actor for {0:?}; are the actors running?")]
    Idle(Duration),
    /// The options cannot work.
    #[error("{0}")]
    Options(String),
}

/// The state of one run: the agent, what it is fed, the metrics, the weights.
struct Learning<'a> {
    cfg: &'a Config,
    agent: Box<dyn Agent>,
    streams: EpisodeStreams,
    weights: WeightsPublisher,
    observer: &'a mut dyn Observer,
    tracker: ReturnTracker,
    rules: Rules,
    start: Instant,
    lockstep: bool,
    broadcast_every: u64,
    /// Update count of the weights last broadcast.
    version: u64,
    episode: usize,
    env_steps: u64,
    lag: (u64, u64, u64),
    stopped: Option<StopReason>,
    error: Option<DistributedError>,
    ckpt: Option<&'a Checkpointing>,
    /// Update count at the last checkpoint.
    saved_at: u64,
    /// Weights sequence numbers start here: the learner's start time in µs
    /// since the epoch, so that a restarted learner's weights are newer than
    /// any its predecessor published (it published far fewer than one per µs).
    sequence_base: u64,
}

impl Learning<'_> {
    /// Publish the current weights; returns their sequence number.
    fn broadcast(&mut self) -> Result<u64, IpcError> {
        let (net, params) = self.agent.behaviour_net();
        let stats = self.agent.stats();
        let header = WeightsHeader {
            version: stats.updates,
            sequence: self.sequence_base + self.weights.published() + 1,
            published_ns: unix_ns(),
            layout_hash: net.layout_hash(),
            n_params: params.len() as u32,
            epsilon: stats.epsilon.unwrap_or(0.0),
            tau: self.cfg.tau,
            algo: self.cfg.algo.code(),
            _pad: [0; 3],
        };
        self.weights.publish(header, params)?;
        self.version = stats.updates;
        Ok(header.sequence)
    }

    /// Take one received transition.
    fn consume(&mut self, arrival: Arrival<'_>) {
        if self.stopped.is_some() || self.error.is_some() {
            return;
        }
        match arrival {
            Arrival::Accepted(t) => {
                self.env_steps += 1;
                let agent = &mut self.agent;
                let finished = self.streams.push(t, |step| agent.observe(step));
                if !self.lockstep
                    && self.agent.stats().updates >= self.version + self.broadcast_every
                    && let Err(e) = self.broadcast()
                {
                    self.error = Some(e.into());
                }
                if let Some(f) = finished
                    && let Err(e) = self.episode_ended(f)
                {
                    self.error = Some(e);
                }
            }
            Arrival::Rejected { t, why, first } => {
                if first {
                    tracing::warn!(
                        "rejected a transition from actor {} ({why}); counting further ones silently",
                        t.actor
                    );
                }
                if why != protocol::check::Rejection::Origin {
                    self.streams.reject(t.actor, t.env);
                }
            }
        }
    }

    /// An episode ended: schedules, metrics, the report's rules.
    fn episode_ended(&mut self, f: Finished) -> Result<(), DistributedError> {
        self.episode += 1;
        self.agent.end_episode(self.episode);
        let lag = self.agent.stats().updates.saturating_sub(f.weights_version);
        self.lag = (self.lag.0.min(lag), self.lag.1 + lag, self.lag.2.max(lag));
        let wall_s = self.start.elapsed().as_secs_f64();
        let (ema, mean100) =
            self.tracker.record(f.ret, Milestone { episode: self.episode, env_steps: self.env_steps, wall_s });
        let record = EpisodeRecord {
            episode: self.episode,
            ret: f.ret,
            length: f.length,
            ema,
            mean100,
            env_steps: self.env_steps,
            wall_s,
            actor: Some(f.actor),
            weights_version: Some(f.weights_version),
        };
        self.observer.episode(&record, &self.agent.stats()).map_err(TrainError::from)?;
        if self.rules.reinitialise_now(ema) {
            self.agent.reinitialise();
            if !self.lockstep {
                self.broadcast()?;
            }
        }
        if let Some(goal) = self.rules.reached_goal(&self.tracker) {
            self.stopped = Some(goal);
        } else if self.episode >= self.cfg.episodes {
            self.stopped = Some(StopReason::Episodes);
        }
        if self.ckpt.is_some_and(|c| self.agent.stats().updates >= self.saved_at + c.every) {
            self.checkpoint()?;
        }
        Ok(())
    }

    /// Write a checkpoint, if the run checkpoints.
    fn checkpoint(&mut self) -> Result<(), DistributedError> {
        let Some(ck) = self.ckpt else { return Ok(()) };
        let mut state = rlcore::state::State::default();
        self.agent.save(&mut state, ck.replay);
        let c = Checkpoint {
            config: self.cfg.clone(),
            episode: self.episode,
            env_steps: self.env_steps,
            wall_s: self.start.elapsed().as_secs_f64(),
            lag: self.lag,
            tracker: self.tracker.clone(),
            rules: self.rules.clone(),
            weights_sequence: self.weights.published(),
            state,
        };
        ck.dir.save(&c).map_err(TrainError::from)?;
        self.saved_at = self.agent.stats().updates;
        Ok(())
    }

    /// Stop for the wall-clock limit or a signal, if either applies.
    fn check_clock_and_signals(&mut self, max_seconds: Option<f64>) {
        if self.stopped.is_none() {
            if max_seconds.is_some_and(|m| self.start.elapsed().as_secs_f64() >= m) {
                self.stopped = Some(StopReason::MaxSeconds);
            } else if crate::shutdown::requested() {
                self.stopped = Some(StopReason::Signal);
            }
        }
    }

    fn status(&self, inbox: &TransitionInbox) -> Status {
        let mean_lag = if self.episode == 0 { 0.0 } else { self.lag.1 as f64 / self.episode as f64 };
        let (ema, mean100) = if self.episode == 0 { (f64::NAN, f64::NAN) } else { self.tracker.current() };
        Status {
            elapsed_s: self.start.elapsed().as_secs_f64(),
            episodes: self.episode as u64,
            env_steps: self.env_steps,
            updates: self.agent.stats().updates,
            ema,
            mean100,
            rejected: inbox.rejections().total(),
            lag_avg: mean_lag,
        }
    }

    fn failed(&mut self) -> Result<(), DistributedError> {
        self.error.take().map_or(Ok(()), Err)
    }
}

/// Run the learner until the run's goal; returns the summary.
///
/// # Errors
/// See [`DistributedError`].
pub fn run(cfg: &Config, opts: &LearnerOptions, observer: &mut dyn Observer) -> Result<Summary, DistributedError> {
    run_with(cfg, opts, observer, None, None)
}

/// [`run`], checkpointing as `ckpt` says, and continuing from `resumed` if
/// given. The actors may be the ones the previous learner had (a learner
/// restarted after a crash): the episodes they are in the middle of are not
/// counted, since their beginnings were consumed by the learner that died.
///
/// # Errors
/// See [`DistributedError`].
pub fn run_with(
    cfg: &Config,
    opts: &LearnerOptions,
    observer: &mut dyn Observer,
    ckpt: Option<&Checkpointing>,
    resumed: Option<Checkpoint>,
) -> Result<Summary, DistributedError> {
    if opts.actors == 0 || opts.envs == 0 {
        return Err(DistributedError::Options("a run needs at least one actor with at least one environment".into()));
    }
    rlcore::nn::flush_denormals();
    let (obs_dim, n_actions) = rlcore::env::spec(cfg.env);
    let agent = agents::make(cfg, obs_dim, n_actions).map_err(TrainError::from)?;
    let feed: Feed = agent.feed();

    // Made first, so dropped last: removes the run once nothing of it is alive.
    let mut cleanup = crate::run_spec::RunCleanup::new(RunSpace::for_run(&opts.run)?);
    let space = cleanup.space();
    let node = space.node("learner")?;
    let flows = (0..opts.actors).map(|i| space.transitions(&node, i, opts.actors)).collect::<Result<Vec<_>, _>>()?;
    let mut inbox = TransitionInbox::new(&flows, opts.envs, obs_dim, n_actions)?;
    let credit_flows = (0..opts.actors).map(|i| space.credit(&node, i)).collect::<Result<Vec<_>, _>>()?;
    let mut grants = CreditGrants::new(&credit_flows)?;
    let n_params = agent.behaviour_net().0.n_params();
    let weights = WeightsPublisher::new(&space.weights(&node, opts.actors)?, n_params)?;
    let control_flow = space.control(&node, opts.actors)?;
    let control =
        control_flow.samples.publisher_builder().create().map_err(|e| IpcError::port("control publisher")(&e))?;
    let status_flow = space.status(&node)?;
    let status: Publisher<ipc::Service, Status, ()> =
        status_flow.samples.publisher_builder().create().map_err(|e| IpcError::port("status publisher")(&e))?;
    // Every service exists now (episodes too, for actors and watchers): the spec goes last.
    let _episodes = space.episodes(&node, opts.actors)?;
    let spec = crate::run_spec::build(cfg, opts, agent.behaviour_net().0)
        .map_err(|e| DistributedError::Options(e.to_string()))?;
    let spec = crate::run_spec::SpecPublisher::publish(&space.spec(&node, opts.actors)?, spec)?;

    let mut streams = EpisodeStreams::new(feed, opts.actors, opts.envs);
    if resumed.is_some() {
        streams.break_all();
    }
    let mut run = Learning {
        cfg,
        agent,
        streams,
        weights,
        observer,
        tracker: ReturnTracker::new(cfg.ema_alpha),
        rules: Rules::new(cfg),
        start: Instant::now(),
        lockstep: opts.lockstep.is_some(),
        broadcast_every: opts.broadcast_every.max(1),
        version: 0,
        episode: 0,
        env_steps: 0,
        lag: (u64::MAX, 0, 0),
        stopped: None,
        error: None,
        ckpt,
        saved_at: 0,
        sequence_base: unix_ns() / 1_000,
    };
    if let Some(c) = resumed {
        run.agent.load(&c.state).map_err(TrainError::from)?;
        (run.tracker, run.rules, run.episode, run.env_steps, run.lag) =
            (c.tracker, c.rules, c.episode, c.env_steps, c.lag);
        run.start -= Duration::from_secs_f64(c.wall_s.max(0.0));
        run.saved_at = run.agent.stats().updates;
    }
    let round = opts.lockstep.map(|s| s.max(1) * opts.envs as u64);
    let first_grant = round.unwrap_or(opts.max_ahead.max(opts.envs as u64));
    let sequence = run.broadcast()?;
    for i in 0..opts.actors {
        grants.grant(i, first_grant, sequence, 0)?;
    }
    tracing::info!(run = %opts.run, actors = opts.actors, algo = %cfg.algo, n_params, lockstep = ?opts.lockstep,
        "learner ready; first weights published");

    let mut last_arrival = Instant::now();
    let mut last_status = Instant::now();
    let mut last_connections = Instant::now();
    let mut idle = |inbox: &TransitionInbox, received: bool| -> Result<(), DistributedError> {
        if received {
            last_arrival = Instant::now();
            Ok(())
        } else if last_arrival.elapsed() >= opts.idle_timeout {
            Err(DistributedError::Idle(opts.idle_timeout))
        } else {
            inbox.wait(Duration::from_millis(50))?;
            Ok(())
        }
    };
    let mut housekeeping =
        |run: &mut Learning<'_>, inbox: &TransitionInbox, grants: &CreditGrants| -> Result<(), IpcError> {
            run.check_clock_and_signals(opts.max_seconds);
            if last_status.elapsed() >= STATUS_EVERY {
                status.send_copy(run.status(inbox)).map_err(|e| IpcError::port("send status")(&e))?;
                last_status = Instant::now();
            }
            if last_connections.elapsed() >= Duration::from_millis(200) {
                run.weights.update_connections()?;
                spec.update_connections()?;
                grants.update_connections()?;
                last_connections = Instant::now();
            }
            Ok(())
        };

    match round {
        None => {
            let slack = opts.max_ahead.max(opts.envs as u64);
            while run.stopped.is_none() {
                let taken = inbox.drain(DRAIN_BATCHES, |a| run.consume(a))?;
                run.failed()?;
                for i in 0..opts.actors {
                    let target = inbox.consumed(i) + slack;
                    if target >= grants.granted(i) + slack / 2 {
                        grants.grant(i, target, 0, inbox.consumed(i))?;
                    }
                }
                if run.stopped.is_none() {
                    idle(&inbox, taken > 0)?;
                }
                housekeeping(&mut run, &inbox, &grants)?;
            }
        }
        Some(per_actor) => {
            let mut rounds = 1u64;
            'rounds: while run.stopped.is_none() {
                for i in 0..opts.actors {
                    while inbox.consumed(i) < rounds * per_actor {
                        let taken = inbox.take(i, |a| run.consume(a))?;
                        run.failed()?;
                        housekeeping(&mut run, &inbox, &grants)?;
                        if run.stopped.is_some() {
                            break 'rounds;
                        }
                        idle(&inbox, taken.is_some())?;
                    }
                }
                let sequence = run.broadcast()?;
                rounds += 1;
                for i in 0..opts.actors {
                    grants.grant(i, rounds * per_actor, sequence, inbox.consumed(i))?;
                }
            }
        }
    }

    let stop = Control { sequence: 1, command: STOP, actor: EVERY_ACTOR, _pad: [0; 2] };
    control.send_copy(stop).map_err(|e| IpcError::port("send stop")(&e))?;
    grants.wake_all()?;
    status.send_copy(run.status(&inbox)).map_err(|e| IpcError::port("send status")(&e))?;

    run.checkpoint()?;
    let updates = run.agent.stats().updates;
    let stopped = run.stopped.unwrap_or(StopReason::Episodes);
    let mut summary = run.rules.summary(cfg, (run.episode, run.env_steps), updates, stopped, &run.tracker, run.start);
    let episodes = run.episode;
    summary.distributed = Some(DistributedStats {
        actors: opts.actors,
        transitions_received: inbox.received(),
        transitions_rejected: inbox.rejections().total(),
        broadcasts: run.weights.published(),
        lag_min: if episodes == 0 { 0 } else { run.lag.0 },
        lag_avg: if episodes == 0 { 0.0 } else { run.lag.1 as f64 / episodes as f64 },
        lag_max: run.lag.2,
        episodes_broken: run.streams.broken_episodes(),
        max_ahead: if round.is_some() { 0 } else { opts.max_ahead },
        lockstep: opts.lockstep,
    });
    run.observer.summary(&summary).map_err(TrainError::from)?;
    cleanup.ended();
    Ok(summary)
}
