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
//! each episode that ends: the session's bookkeeping (crate::session); fresh weights if re-initialised
//! until the session stops (episodes, until_ema, until_mean100, max_seconds, a signal);
//! then publish STOP, wake the actors, and finish the session (checkpoint, --save, summary)
//! ```
//!
//! In lockstep every actor plays each round with the same weights and the
//! learner consumes the round in actor order, so a seed gives the same
//! metrics file (wall times aside) on every run.
//!
//! Who waits for whom: the learner times what it spends in the agent
//! (learning: each step it is fed, with the updates that step triggers)
//! against its wall clock — its duty cycle; near 100 % the actors wait for
//! the learner, far below it the learner waits for the actors — and keeps
//! the policy lag of each actor's episodes apart ([`Load`]). Both go to the
//! observer every [`LOAD_EVERY`] and at the end. How long it has been
//! waiting on each actor that could step goes out with its status
//! ([`crate::silence`]), for the launcher's watch on hung actors.

use crate::agents::{self, Feed};
use crate::broadcast::WeightsPublisher;
use crate::checkpoint::{Checkpoint, Checkpointing};
use crate::config::Config;
use crate::grants::CreditGrants;
use crate::inbox::{Arrival, TransitionInbox};
use crate::metrics::{DistributedStats, Summary};
use crate::session::{EpisodeEnd, Observer, Outputs, Session, TrainError};
use crate::silence::{SilenceClock, can_step};
use crate::streams::{EpisodeStreams, Finished};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use protocol::control::{EVERY_ACTOR, STOP};
use protocol::ipc::{IpcError, RunSpace};
use protocol::{AlgoId, Control, Silence, Status, WeightsHeader, unix_ns};
use std::time::{Duration, Instant};

/// Transition batches taken per pass of the asynchronous loop before
/// grants, broadcasts and the stop rules are looked at.
const DRAIN_BATCHES: usize = 8;

/// How often the learner publishes its [`Status`].
const STATUS_EVERY: Duration = Duration::from_millis(500);

/// How often the learner reports its [`Load`] to the observer.
pub const LOAD_EVERY: Duration = Duration::from_secs(5);

/// How often the learner refreshes its publishers' connections once every
/// actor has sent something. A new subscriber gets the run spec, the latest
/// weights and its grant only then (iceoryx2 hands a publisher's history to
/// a subscriber on the publisher's next send or connection update), and an
/// actor needs two such rounds to start: the spec, then the weights of the
/// network the spec describes.
const CONNECTIONS_EVERY: Duration = Duration::from_millis(200);

/// The same, and the longest idle wait, while some actor has sent nothing
/// yet: a starting run's actors then begin stepping within milliseconds
/// rather than after two [`CONNECTIONS_EVERY`] (measured: one A2C actor's
/// first step came about 450 ms after the learner's first weights).
const JOINING_EVERY: Duration = Duration::from_millis(10);

/// The longest idle wait of a running learner (an arrival wakes it sooner).
const IDLE_WAIT: Duration = Duration::from_millis(50);

/// The policy lag of one actor's episodes, in updates (weights versions
/// behind the learner when the learner took the episode's last step).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ActorLag {
    /// Episodes of this actor so far.
    pub episodes: u64,
    /// Sum of their lags.
    pub sum: u64,
    /// The largest.
    pub max: u64,
    /// The last episode's.
    pub last: u64,
}

impl ActorLag {
    /// Mean lag (0 before the first episode).
    pub fn mean(&self) -> f64 {
        if self.episodes == 0 { 0.0 } else { self.sum as f64 / self.episodes as f64 }
    }
}

/// Who waits for whom in a run with actors.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Load {
    /// Seconds of the run so far.
    pub wall_s: f64,
    /// Seconds of them spent in the agent (learning).
    pub busy_s: f64,
    /// `busy_s / wall_s` over the last report period ([`LOAD_EVERY`]; the
    /// whole run in the last report).
    pub duty_cycle: f64,
    /// The lag of each actor's episodes, by actor index.
    pub per_actor: Vec<ActorLag>,
    /// Steps that came without a valid behaviour probability (learned from
    /// uncorrected).
    pub without_behaviour: u64,
}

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
/// not learn with 100). REINFORCE updates once per batch of episodes (tuned:
/// 4), so 4 updates between broadcasts would have the actors play 16
/// episodes with one weights version: it broadcasts after every update
/// (seeds 1–6, 2 actors, tuned: median 77.5 k env steps to the goal with 1,
/// 103 k with 4; docs/performance.md).
pub fn default_broadcast_every(algo: AlgoId) -> u64 {
    match algo {
        AlgoId::Dqn | AlgoId::DqnSarsa => 25,
        AlgoId::Reinforce => 1,
        _ => 4,
    }
}

/// The default of `--envs` for `algo` in a run of `actors` actors whose
/// configuration steps `n_envs` environments in one process: 8 for DQN and
/// DQN-SARSA, 1 for REINFORCE and TD(λ)-A2C, `n_envs / actors` (rounded
/// down, at least 1) for A2C, 4 for the others.
///
/// A2C learns once per rollout of every environment of the run, so the
/// rollout's size is part of the algorithm: with actors it holds
/// `actors × envs` environments, and A2C's cost with actors was mostly that
/// its rollout was not one process's. With the tuned 16 in one process, two
/// actors of 4 took 1.31× and 1.14× one process's env steps to the goal,
/// two of 8 (the rollout of one process) 1.09× and 0.96× (seeds 501–600,
/// 621–720), and lockstep rounds of two actors of 8, which play one
/// process's loop, 1.04×; one process with 8 took 1.17×. So actors share
/// one process's environments out between them, as Sample Factory and
/// RLlib size a train batch. PPO keeps 4 per actor: it learns from
/// rollouts of 4 environments in fewer env steps than from 16, in one
/// process as with actors (docs/performance.md, "Batched actor-critics").
///
/// DQN's cost with actors is the policy lag counted in each environment
/// stream's own steps: the mean lag of about 44 updates is shared by
/// actors × envs streams, so one actor with one environment (every step 44
/// updates stale) took 1.24–1.39× one process's env steps to the goal, and
/// 2 actors × 4 environments 1.08× and 1.11× (seeds 261–360, two runs).
/// With 8 environments each (16 streams) 1.00× and 1.04× on the same seeds,
/// the least wall time of the variants tried there (`--max-ahead 8`, the
/// other way to cut the lag, 1.02–1.03× with more waiting on credit;
/// docs/performance.md, "DQN").
///
/// A Monte-Carlo agent learns once per episode, and the
/// episodes in flight (actors × envs) are played by about the same weights
/// and end close together: REINFORCE, which has no critic and (tuned)
/// standardised returns, reaches the goal with actors only with few
/// episodes in flight (docs/performance.md, "REINFORCE" under "With two
/// actors"). TD(λ)-A2C keeps 1: when it was fed whole episodes, 4
/// environments per actor took 2.3× one process's env steps on seeds 1–6;
/// fed step by step with traces per environment (as now) 4 took 1.11× and
/// 0.99× on seeds 181–190 and 171–180, within the noise of 1's. MC-A2C
/// keeps 4 (its trust region, `pg_clip`, bounds what those episodes do).
pub fn default_envs(algo: AlgoId, n_envs: usize, actors: usize) -> usize {
    match algo {
        AlgoId::Dqn | AlgoId::DqnSarsa => 8,
        AlgoId::Reinforce | AlgoId::TdLambdaA2c => 1,
        AlgoId::A2c => (n_envs / actors.max(1)).max(1),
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

/// The learner of a run: its session (agent, metrics, rules), what feeds
/// the agent, and the weights it broadcasts.
struct FedLearner<'a> {
    session: Session<'a>,
    streams: EpisodeStreams,
    weights: WeightsPublisher,
    lockstep: bool,
    broadcast_every: u64,
    /// Update count of the weights last broadcast.
    version: u64,
    error: Option<DistributedError>,
    /// Weights sequence numbers start here: the learner's start time in µs
    /// since the epoch, so that a restarted learner's weights are newer than
    /// any its predecessor published (it published far fewer than one per µs).
    sequence_base: u64,
    /// Time spent in the agent, and the lag of each actor's episodes.
    load: Load,
}

/// A learner with actors keeps nothing of its own in a checkpoint.
fn no_extra_state(_: &mut rlcore::state::State) {}

impl FedLearner<'_> {
    /// Publish the current weights; returns their sequence number.
    fn broadcast(&mut self) -> Result<u64, IpcError> {
        let (net, params) = self.session.agent.behaviour_net();
        let stats = self.session.agent.stats();
        let header = WeightsHeader {
            version: stats.updates,
            sequence: self.sequence_base + self.weights.published() + 1,
            published_ns: unix_ns(),
            layout_hash: net.layout_hash(),
            n_params: params.len() as u32,
            epsilon: stats.epsilon.unwrap_or(0.0),
            tau: stats.tau.unwrap_or(self.session.config().tau),
            algo: self.session.config().algo.code(),
            _pad: [0; 3],
        };
        self.weights.publish(header, params)?;
        self.version = stats.updates;
        Ok(header.sequence)
    }

    /// Take one received transition.
    fn consume(&mut self, arrival: Arrival<'_>) {
        if self.session.stopped().is_some() || self.error.is_some() {
            return;
        }
        match arrival {
            Arrival::Accepted(t) => {
                self.session.count_step();
                let agent = &mut self.session.agent;
                let learning = Instant::now();
                let finished = self.streams.push(&t, |step| agent.observe(step));
                self.load.busy_s += learning.elapsed().as_secs_f64();
                if !self.lockstep
                    && self.session.agent.stats().updates >= self.version + self.broadcast_every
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

    /// An episode ended: the session's bookkeeping, and fresh weights out at
    /// once if they were re-initialised.
    fn episode_ended(&mut self, f: Finished) -> Result<(), DistributedError> {
        if let Some(a) = self.load.per_actor.get_mut(usize::from(f.actor)) {
            let lag = self.session.agent.stats().updates.saturating_sub(f.weights_version);
            *a = ActorLag { episodes: a.episodes + 1, sum: a.sum + lag, max: a.max.max(lag), last: lag };
        }
        let end = EpisodeEnd { ret: f.ret, length: f.length, played_by: Some((f.actor, f.weights_version)) };
        if self.session.end_episode(end, &no_extra_state)? && !self.lockstep {
            self.broadcast()?;
        }
        Ok(())
    }

    fn status(&self, inbox: &TransitionInbox) -> Status {
        let (ema, mean100) = self.session.returns();
        Status {
            elapsed_s: self.session.elapsed_s(),
            episodes: self.session.episodes() as u64,
            env_steps: self.session.env_steps(),
            updates: self.session.agent.stats().updates,
            ema,
            mean100,
            rejected: inbox.rejections().total(),
            lag_avg: self.session.lag().1,
        }
    }

    /// The load now, with the duty cycle since `since` (wall and busy
    /// seconds then).
    fn load(&self, since: (f64, f64)) -> Load {
        let wall_s = self.session.elapsed_s();
        let (dt, busy) = (wall_s - since.0, self.load.busy_s - since.1);
        Load {
            wall_s,
            duty_cycle: if dt > 0.0 { (busy / dt).min(1.0) } else { 0.0 },
            without_behaviour: self.streams.without_behaviour(),
            ..self.load.clone()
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
    run_with(cfg, opts, observer, &Outputs::default(), None, None)
}

/// The ε ladder spreads ε over a run's `streams` environments (actors ×
/// envs): with one it would do nothing. The launcher asks before it starts
/// the learner (which a refusal would only restart), the learner again.
///
/// # Errors
/// `--epsilon-ladder` with a single environment, named.
pub fn refuse_a_lone_ladder(cfg: &Config, streams: usize) -> Result<(), String> {
    if cfg.epsilon_ladder > 0.0 && streams < 2 {
        return Err(format!(
            "--epsilon-ladder {} spreads ε over the run's actors × envs environments, and this run has one",
            cfg.epsilon_ladder
        ));
    }
    Ok(())
}

/// [`run`], keeping `outputs` (the policy, periodic evaluations, the time
/// limit), checkpointing as `ckpt` says, and continuing from `resumed` if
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
    outputs: &Outputs,
    ckpt: Option<&Checkpointing>,
    resumed: Option<Checkpoint>,
) -> Result<Summary, DistributedError> {
    if opts.actors == 0 || opts.envs == 0 {
        return Err(DistributedError::Options("a run needs at least one actor with at least one environment".into()));
    }
    refuse_a_lone_ladder(cfg, opts.actors * opts.envs).map_err(DistributedError::Options)?;
    rlcore::nn::flush_denormals();
    let (obs_dim, n_actions) = cfg.env_shape().map_err(|e| DistributedError::Options(e.to_string()))?;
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
    let silence_flow = space.silence(&node)?;
    let silence: Publisher<ipc::Service, [Silence], ()> = silence_flow
        .samples
        .publisher_builder()
        .initial_max_slice_len(opts.actors)
        .create()
        .map_err(|e| IpcError::port("silence publisher")(&e))?;
    let (mut clock, mut silences) = (SilenceClock::new(opts.actors), Vec::with_capacity(opts.actors));
    // Every service exists now (episodes too, for actors and watchers): the spec goes last.
    let _episodes = space.episodes(&node, opts.actors)?;
    let spec = crate::run_spec::build(cfg, opts, agent.behaviour_net().0, n_actions)
        .map_err(|e| DistributedError::Options(e.to_string()))?;
    let spec = crate::run_spec::SpecPublisher::publish(&space.spec(&node, opts.actors)?, spec)?;

    let mut streams = EpisodeStreams::new(feed, opts.actors, opts.envs, obs_dim);
    if resumed.is_some() {
        streams.break_all();
    }
    let mut run = FedLearner {
        session: Session::new(cfg, agent, n_actions, observer, outputs, ckpt),
        streams,
        weights,
        lockstep: opts.lockstep.is_some(),
        broadcast_every: opts.broadcast_every.max(1),
        version: 0,
        error: None,
        sequence_base: unix_ns() / 1_000,
        load: Load { per_actor: vec![ActorLag::default(); opts.actors], ..Load::default() },
    };
    if let Some(c) = resumed {
        run.session.resume(c)?;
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
    let mut last_load = (Instant::now(), (0.0, 0.0));
    let mut idle = |inbox: &TransitionInbox, received: bool| -> Result<(), DistributedError> {
        if received {
            last_arrival = Instant::now();
            Ok(())
        } else if last_arrival.elapsed() >= opts.idle_timeout {
            Err(DistributedError::Idle(opts.idle_timeout))
        } else {
            inbox.wait(if inbox.joining() { JOINING_EVERY } else { IDLE_WAIT })?;
            Ok(())
        }
    };
    let mut housekeeping =
        |run: &mut FedLearner<'_>, inbox: &TransitionInbox, grants: &CreditGrants| -> Result<(), DistributedError> {
            run.session.check_clock_and_signals();
            let now = Instant::now();
            for i in 0..opts.actors {
                let consumed = inbox.consumed(i);
                clock.look(i, consumed, can_step(grants.granted(i), consumed, opts.envs as u64), now);
            }
            if last_status.elapsed() >= STATUS_EVERY {
                status.send_copy(run.status(inbox)).map_err(|e| IpcError::port("send status")(&e))?;
                clock.write(now, &mut silences);
                let sample =
                    silence.loan_slice_uninit(silences.len()).map_err(|e| IpcError::port("loan silence")(&e))?;
                sample.write_from_slice(&silences).send().map_err(|e| IpcError::port("send silence")(&e))?;
                last_status = Instant::now();
            }
            if last_load.0.elapsed() >= LOAD_EVERY {
                let load = run.load(last_load.1);
                run.session.observer().load(&load, false).map_err(TrainError::from)?;
                last_load = (Instant::now(), (load.wall_s, load.busy_s));
            }
            let every = if inbox.joining() { JOINING_EVERY } else { CONNECTIONS_EVERY };
            if last_connections.elapsed() >= every {
                run.weights.update_connections()?;
                spec.update_connections()?;
                grants.update_connections()?;
                last_connections = Instant::now();
            }
            Ok(())
        };

    match round {
        None => {
            while run.session.stopped().is_none() {
                let taken = inbox.drain(DRAIN_BATCHES, |a| run.consume(a))?;
                run.failed()?;
                // `top_up_to` raises the slack to one step of every environment.
                grants.top_up_all(&inbox, opts.max_ahead)?;
                if run.session.stopped().is_none() {
                    idle(&inbox, taken > 0)?;
                }
                housekeeping(&mut run, &inbox, &grants)?;
            }
        }
        Some(per_actor) => {
            let mut rounds = 1u64;
            'rounds: while run.session.stopped().is_none() {
                for i in 0..opts.actors {
                    while inbox.consumed(i) < rounds * per_actor {
                        let taken = inbox.take(i, |a| run.consume(a))?;
                        run.failed()?;
                        housekeeping(&mut run, &inbox, &grants)?;
                        if run.session.stopped().is_some() {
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

    let (lag_min, lag_avg, lag_max) = run.session.lag();
    let stats = DistributedStats {
        actors: opts.actors,
        transitions_received: inbox.received(),
        transitions_rejected: inbox.rejections().total(),
        broadcasts: run.weights.published(),
        lag_min,
        lag_avg,
        lag_max,
        episodes_broken: run.streams.broken_episodes(),
        max_ahead: if round.is_some() { 0 } else { opts.max_ahead },
        lockstep: opts.lockstep,
    };
    let load = run.load((0.0, 0.0));
    run.session.observer().load(&load, true).map_err(TrainError::from)?;
    let summary = run.session.finish(&no_extra_state, Some(stats))?;
    cleanup.ended();
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser as _;

    #[derive(clap::Parser)]
    struct Flags {
        #[command(flatten)]
        dist: crate::cli::RunArgs,
    }

    /// REINFORCE and TD(λ)-A2C step one environment per actor unless
    /// `--envs` says otherwise, DQN eight, A2C its share of one process's
    /// environments, the other agents four.
    #[test]
    fn the_default_envs_follow_the_agent_and_a_given_envs_wins() {
        let flags = |args: &[&str]| Flags::parse_from(std::iter::once("t").chain(args.iter().copied())).dist;
        let none = flags(&[]);
        let envs = |algo, n_envs, actors| none.envs(algo, n_envs, actors);
        assert_eq!((envs(AlgoId::Reinforce, 16, 2), envs(AlgoId::McA2c, 16, 2), envs(AlgoId::Dqn, 16, 2)), (1, 4, 8));
        assert_eq!(
            (envs(AlgoId::DqnSarsa, 4, 2), envs(AlgoId::TdLambdaA2c, 4, 2), envs(AlgoId::Ppo, 16, 2)),
            (8, 1, 4)
        );
        // A2C: one process's 16 shared by 1, 2, 3 and 4 actors; never none.
        let a2c: Vec<usize> = [1, 2, 3, 4].iter().map(|&k| envs(AlgoId::A2c, 16, k)).collect();
        assert_eq!(a2c, [16, 8, 5, 4]);
        assert_eq!((envs(AlgoId::A2c, 4, 8), envs(AlgoId::A2c, 8, 0)), (1, 8));
        assert_eq!(default_broadcast_every(AlgoId::Reinforce), 1);
        assert_eq!(default_broadcast_every(AlgoId::McA2c), 4);
        let tuned = |algo| crate::config::Config::tuned(algo);
        assert_eq!(tuned(AlgoId::A2c).n_envs, 16);
        assert_eq!(none.options("r", 2, &tuned(AlgoId::A2c), Duration::from_secs(1)).envs, 8);
        assert_eq!(none.options("r", 2, &tuned(AlgoId::Reinforce), Duration::from_secs(1)).envs, 1);
        let given = flags(&["--envs", "3"]);
        assert_eq!((given.envs(AlgoId::Reinforce, 16, 2), given.envs(AlgoId::A2c, 16, 2)), (3, 3));
    }
}
