//! The learner of a run with actor processes: it receives transitions from
//! every actor over shared memory, trains on them in arrival order, keeps
//! the run's metrics from the actors' episode results, broadcasts its
//! weights every `broadcast_every` updates, and tells the actors to stop
//! when the run is over.
//!
//! ```text
//! loop:
//!     wait for a wake-up from any actor (blocking, at most 50 ms)
//!     for each valid transition that arrived: agent.observe(t)    (DQN: replay + one update)
//!     every broadcast_every updates: publish (version = updates, ε, τ, weights)
//!     for each episode result: agent.end_episode(n); metrics; re-init rule; goal
//! until episodes, until_ema or max_seconds; then publish STOP
//! ```
//!
//! Supported agents: those that learn from single steps (`q`, `dqn`,
//! `dqn-sarsa`, `td-a2c`). The Monte-Carlo agents and SARSA keep per-episode
//! state that interleaved streams from many environments would mix; they run
//! in one process only for now.

use crate::agents::{self, Agent, Transition};
use crate::broadcast::WeightsPublisher;
use crate::config::Config;
use crate::inbox::TransitionInbox;
use crate::metrics::{DistributedStats, EpisodeRecord, Milestone, ReturnTracker, StopReason, Summary};
use crate::train::{Observer, Rules, TrainError};
use protocol::control::{EVERY_ACTOR, STOP};
use protocol::ipc::{IpcError, RunSpace};
use protocol::{AlgoId, Control, WeightsHeader};
use std::time::{Duration, Instant};

/// Transition batches taken per pass of the loop before episode results,
/// broadcasts and the stop rules are looked at.
const DRAIN_BATCHES: usize = 8;

/// How the learner takes part in a run.
#[derive(Debug, Clone)]
pub struct LearnerOptions {
    /// The run id every process of the run shares.
    pub run: String,
    /// Actor processes of the run.
    pub actors: usize,
    /// Updates between weight broadcasts.
    pub broadcast_every: u64,
    /// Stop after this many seconds, if set.
    pub max_seconds: Option<f64>,
    /// Give up when no transition has arrived for this long (dead actors).
    pub idle_timeout: Duration,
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
    /// The algorithm cannot learn from interleaved actors yet.
    #[error("--algo {0} does not run with actors yet (its episodes would interleave); use --actors 0")]
    Unsupported(AlgoId),
}

/// Whether `algo` can learn from actors.
///
/// # Errors
/// [`DistributedError::Unsupported`] for SARSA and the Monte-Carlo agents.
pub fn supported(algo: AlgoId) -> Result<(), DistributedError> {
    match algo {
        AlgoId::Sarsa | AlgoId::Reinforce | AlgoId::McA2c => Err(DistributedError::Unsupported(algo)),
        _ => Ok(()),
    }
}

/// Run the learner until the run's goal; returns the summary.
///
/// # Errors
/// See [`DistributedError`].
pub fn run(cfg: &Config, opts: &LearnerOptions, observer: &mut dyn Observer) -> Result<Summary, DistributedError> {
    supported(cfg.algo)?;
    rlcore::nn::flush_denormals();
    let (obs_dim, n_actions) = rlcore::env::spec(cfg.env);
    let mut agent = agents::make(cfg, obs_dim, n_actions).map_err(TrainError::from)?;

    let space = RunSpace::for_run(&opts.run)?;
    let node = space.node("learner")?;
    let flows = (0..opts.actors).map(|i| space.transitions(&node, i, opts.actors)).collect::<Result<Vec<_>, _>>()?;
    let mut inbox = TransitionInbox::new(&flows, obs_dim, n_actions)?;
    let episodes_flow = space.episodes(&node, opts.actors)?;
    let episodes =
        episodes_flow.samples.subscriber_builder().create().map_err(|e| IpcError::port("episodes subscriber")(&e))?;
    let n_params = agent.behaviour_net().0.n_params();
    let mut weights = WeightsPublisher::new(&space.weights(&node, opts.actors)?, n_params)?;
    let control_flow = space.control(&node, opts.actors)?;
    let control =
        control_flow.samples.publisher_builder().create().map_err(|e| IpcError::port("control publisher")(&e))?;

    let broadcast = |agent: &dyn Agent, weights: &mut WeightsPublisher| -> Result<u64, IpcError> {
        let (net, params) = agent.behaviour_net();
        let stats = agent.stats();
        let header = WeightsHeader {
            version: stats.updates,
            layout_hash: net.layout_hash(),
            n_params: params.len() as u32,
            epsilon: stats.epsilon.unwrap_or(0.0),
            tau: cfg.tau,
            algo: cfg.algo.code(),
            _pad: [0; 3],
        };
        weights.publish(header, params)?;
        Ok(stats.updates)
    };
    let mut version = broadcast(agent.as_ref(), &mut weights)?;
    tracing::info!(run = %opts.run, actors = opts.actors, algo = %cfg.algo, n_params, "learner ready; first weights published");

    let start = Instant::now();
    let mut tracker = ReturnTracker::new(cfg.ema_alpha);
    let mut rules = Rules::new(cfg);
    let (mut episode, mut env_steps) = (0usize, 0u64);
    let (mut lag_min, mut lag_sum, mut lag_max) = (u64::MAX, 0u64, 0u64);
    let mut stopped = StopReason::Episodes;
    let mut last_connections = Instant::now();

    let mut last_arrival = Instant::now();
    'run: loop {
        inbox.wait(Duration::from_millis(50))?;
        let before = inbox.received();
        let mut train_err = None;
        inbox.drain(
            DRAIN_BATCHES,
            |t| {
                agent.observe(&Transition {
                    obs: t.obs(),
                    action: t.action as usize,
                    reward: t.reward,
                    next_obs: t.next_obs(),
                    terminated: t.terminated(),
                    truncated: t.truncated(),
                });
                env_steps += 1;
                if train_err.is_none() && agent.stats().updates >= version + opts.broadcast_every {
                    match broadcast(agent.as_ref(), &mut weights) {
                        Ok(v) => version = v,
                        Err(e) => train_err = Some(e),
                    }
                }
            },
            |why, t| {
                eprintln!(
                    "learner: rejected a transition from actor {} ({why}); counting further ones silently",
                    t.actor
                )
            },
        )?;
        if let Some(e) = train_err {
            return Err(e.into());
        }
        if inbox.received() > before {
            last_arrival = Instant::now();
        } else if last_arrival.elapsed() >= opts.idle_timeout {
            return Err(DistributedError::Idle(opts.idle_timeout));
        }
        while let Some(sample) = episodes.receive().map_err(|e| IpcError::port("receive episodes")(&e))? {
            let r = *sample.payload();
            if !r.ret.is_finite() {
                continue;
            }
            episode += 1;
            agent.end_episode(episode);
            let lag = version.saturating_sub(r.weights_version);
            (lag_min, lag_sum, lag_max) = (lag_min.min(lag), lag_sum + lag, lag_max.max(lag));
            let wall_s = start.elapsed().as_secs_f64();
            let (ema, mean100) = tracker.record(r.ret, Milestone { episode, env_steps, wall_s });
            let record = EpisodeRecord {
                episode,
                ret: r.ret,
                length: r.length,
                ema,
                mean100,
                env_steps,
                wall_s,
                actor: Some(r.actor),
                weights_version: Some(r.weights_version),
            };
            observer.episode(&record, &agent.stats()).map_err(TrainError::from)?;
            if rules.reinitialise_now(ema) {
                agent.reinitialise();
                version = broadcast(agent.as_ref(), &mut weights)?;
            }
            if rules.reached_goal(ema) {
                stopped = StopReason::UntilEma;
                break 'run;
            }
            if episode >= cfg.episodes {
                break 'run;
            }
        }
        if opts.max_seconds.is_some_and(|m| start.elapsed().as_secs_f64() >= m) {
            stopped = StopReason::MaxSeconds;
            break;
        }
        if crate::shutdown::requested() {
            stopped = StopReason::Signal;
            break;
        }
        if last_connections.elapsed() >= Duration::from_millis(200) {
            weights.update_connections()?;
            last_connections = Instant::now();
        }
    }
    let stop = Control { sequence: 1, command: STOP, actor: EVERY_ACTOR, _pad: [0; 2] };
    control.send_copy(stop).map_err(|e| IpcError::port("send stop")(&e))?;

    let mut summary = rules.summary(cfg, (episode, env_steps), agent.stats().updates, stopped, &tracker, start);
    summary.distributed = Some(DistributedStats {
        actors: opts.actors,
        transitions_received: inbox.received(),
        transitions_rejected: inbox.rejections().total(),
        broadcasts: weights.published(),
        lag_min: if episode == 0 { 0 } else { lag_min },
        lag_avg: if episode == 0 { 0.0 } else { lag_sum as f64 / episode as f64 },
        lag_max,
    });
    observer.summary(&summary).map_err(TrainError::from)?;
    Ok(summary)
}
