//! The actor process of a run: K environments stepped as a batch with the
//! behaviour policy on the latest weights from the learner, every transition
//! published in batches, every finished episode reported, and never more
//! steps than the learner's credit allows.
//!
//! ```text
//! wait for the first weights
//! loop:
//!     while the credit does not cover K more transitions (or, in lockstep, the
//!           round's weights have not arrived): publish what is batched, block on the wake-up event
//!     one batched forward pass over the K observations → K actions (ε-greedy / softmax)
//!     step the K environments; add K transitions (weights version, behaviour probability)
//!     report finished episodes
//!     take newer weights if any (non-blocking); stop on the learner's STOP
//! ```

use crate::adder::TransitionPublisher;
use crate::credit::CreditClient;
use crate::weights_client::{Poll, WeightsClient};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use protocol::control::{EVERY_ACTOR, STOP};
use protocol::ipc::{IpcError, RunSpace};
use protocol::recording::{RecordingHeader, RecordingWriter};
use protocol::{AlgoId, Control, EpisodeResult, OBS_MAX, TERMINATED, TRUNCATED, Transition, unix_ns};
use rand::Rng as _;
use rlcore::env::EnvId;
use rlcore::env::{VecEnv, VecStep, make};
use rlcore::nn::{Mlp, Mode, NnError, Workspace};
use rlcore::policy::{PolicyKind, epsilon_greedy, softmax_sample};
use rlcore::rng::{derive_seed, seeded};
use std::time::{Duration, Instant};

/// How an actor takes part in a run (the launcher passes the learner's
/// network shape and policy so both sides build the same network).
#[derive(Debug, Clone)]
pub struct ActorOptions {
    /// The run id.
    pub run: String,
    /// This actor's index.
    pub index: u16,
    /// Actor processes in the run.
    pub actors: usize,
    /// The environment.
    pub env: EnvId,
    /// Environments stepped as a batch.
    pub envs: usize,
    /// The run seed (this actor's streams derive from it and its index).
    pub seed: u64,
    /// The learner's algorithm.
    pub algo: AlgoId,
    /// Hidden widths of the behaviour network.
    pub hidden: Vec<usize>,
    /// Whether its layers have biases.
    pub bias: bool,
    /// Whether the policy network has a value head too (`--shared-net`).
    pub shared_net: bool,
    /// The behaviour policy (value agents; policy agents always sample).
    pub policy: PolicyKind,
    /// Act uniformly at random and never wait for weights (transport
    /// benchmarks).
    pub random: bool,
    /// With `random`: do not step the environments either; publish the
    /// first observations over and over (the transport alone, for
    /// benchmarks).
    pub synthetic: bool,
    /// Transitions per published batch.
    pub batch: usize,
    /// Also write every published transition to `<dir>/actor-<index>.tdat`.
    pub record: Option<std::path::PathBuf>,
    /// How long to wait for the learner's first weights.
    pub first_weights_timeout: Duration,
}

/// Why the actor stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ActorError {
    /// Shared memory failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// Publishing or recording a batch failed.
    #[error(transparent)]
    Adder(#[from] crate::adder::AdderError),
    /// The recording could not be created.
    #[error(transparent)]
    Recording(#[from] protocol::recording::RecordingError),
    /// The network shape is invalid.
    #[error(transparent)]
    Network(#[from] NnError),
    /// No weights arrived in time.
    #[error("no weights from the learner within {0:?}")]
    NoWeights(Duration),
    /// The environment refused an action (a bug).
    #[error(transparent)]
    Env(#[from] rlcore::env::EnvError),
}

/// Weight publications whose publish-to-act latency an actor keeps.
pub const LATENCY_SAMPLES: usize = 4096;

/// What an actor did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ActorReport {
    /// Environment steps.
    pub env_steps: u64,
    /// Episodes finished.
    pub episodes: u64,
    /// Weight versions taken.
    pub weight_updates: u64,
    /// Weights refused.
    pub weights_rejected: u64,
    /// Times the actor blocked for lack of credit.
    pub credit_waits: u64,
    /// `(sequence, nanoseconds)` from the learner publishing weights to this
    /// actor acting with them, for the first [`LATENCY_SAMPLES`] taken.
    pub weights_latency_ns: Vec<(u64, u64)>,
}

/// The control subscriber, read for a STOP addressed to this actor.
struct StopWatch {
    subscriber: Subscriber<ipc::Service, Control, ()>,
    index: u16,
}

impl StopWatch {
    fn requested(&self) -> Result<bool, IpcError> {
        let mut stop = false;
        while let Some(c) = self.subscriber.receive().map_err(|e| IpcError::port("receive control")(&e))? {
            stop |= c.command == STOP && (c.actor == EVERY_ACTOR || c.actor == self.index);
        }
        Ok(stop)
    }
}

/// Run the actor until the learner says stop.
///
/// # Errors
/// See [`ActorError`].
pub fn run(opts: &ActorOptions) -> Result<ActorReport, ActorError> {
    let (obs_dim, n_actions) = rlcore::env::spec(opts.env);
    let outputs =
        if opts.shared_net && matches!(opts.algo, AlgoId::McA2c | AlgoId::TdA2c) { n_actions + 1 } else { n_actions };
    let mut sizes = vec![obs_dim];
    sizes.extend_from_slice(&opts.hidden);
    sizes.push(outputs);
    let net = Mlp::new(&sizes, opts.bias, 0.0)?;
    let kind = if opts.algo.is_policy_gradient() { PolicyKind::Softmax } else { opts.policy };

    let space = RunSpace::for_run(&opts.run)?;
    let node = space.node(&format!("actor-{}", opts.index))?;
    let index = usize::from(opts.index);
    let mut transitions = TransitionPublisher::new(&space.transitions(&node, index, opts.actors)?, opts.batch)?;
    if let Some(dir) = &opts.record {
        let path = recording_path(dir, opts.index);
        std::fs::create_dir_all(dir)
            .map_err(|source| protocol::recording::RecordingError::Io { path: dir.clone(), source })?;
        let header = RecordingHeader::new(opts.env.as_str(), (obs_dim, n_actions), opts.algo, opts.seed, opts.index);
        transitions.record_to(RecordingWriter::create(&path, &header)?);
        tracing::info!(path = %path.display(), "recording every transition");
    }
    let episodes_flow = space.episodes(&node, opts.actors)?;
    let episodes =
        episodes_flow.samples.publisher_builder().create().map_err(|e| IpcError::port("episodes publisher")(&e))?;
    let mut weights =
        WeightsClient::new(&space.weights(&node, opts.actors)?, net.layout_hash(), net.n_params(), opts.algo.code())?;
    let mut credit = CreditClient::new(&space.credit(&node, index)?)?;
    let control_flow = space.control(&node, opts.actors)?;
    let stop = StopWatch {
        subscriber: control_flow
            .samples
            .subscriber_builder()
            .create()
            .map_err(|e| IpcError::port("control subscriber")(&e))?,
        index: opts.index,
    };

    let mut report = ActorReport { weights_latency_ns: Vec::with_capacity(LATENCY_SAMPLES), ..Default::default() };
    let take_weights = |weights: &mut WeightsClient, report: &mut ActorReport| -> Result<(), IpcError> {
        match weights.poll()? {
            Poll::Updated(_) => {
                report.weight_updates += 1;
                if let Some(h) = weights.header()
                    && report.weights_latency_ns.len() < LATENCY_SAMPLES
                {
                    report.weights_latency_ns.push((h.sequence, unix_ns().saturating_sub(h.published_ns)));
                }
            }
            Poll::Rejected(_) => report.weights_rejected += 1,
            Poll::Unchanged => {}
        }
        Ok(())
    };

    let deadline = Instant::now() + opts.first_weights_timeout;
    while !opts.random && weights.header().is_none() {
        take_weights(&mut weights, &mut report)?;
        if stop.requested()? {
            return Ok(report);
        }
        if Instant::now() >= deadline {
            return Err(ActorError::NoWeights(opts.first_weights_timeout));
        }
        credit.wait(Duration::from_millis(20))?;
    }
    tracing::info!(actor = opts.index, envs = opts.envs, "first weights received; stepping");

    let k = opts.envs.max(1);
    let mut envs =
        VecEnv::new((0..k).map(|_| make(opts.env)).collect(), derive_seed(opts.seed, "actor", u64::from(opts.index)));
    envs.reset_all();
    let mut rng = seeded(derive_seed(opts.seed, "actor-policy", u64::from(opts.index)));
    let mut ws = Workspace::default();
    let mut obs = envs.obs().to_vec();
    let mut actions = vec![0usize; k];
    let mut probs = vec![0.0f32; k];
    let mut scratch = vec![0.0f32; n_actions];
    let mut out = vec![VecStep::default(); k];
    let mut added = 0u64;
    loop {
        // Flow control: step only within the learner's grant, and (lockstep)
        // only with the weights it asked for.
        loop {
            let grant = credit.poll()?;
            if credit.take_new_learner() {
                tracing::info!(actor = opts.index, "a new learner took over; counting credit afresh");
                added = 0;
            }
            if credit.base() + added + k as u64 <= grant.allowance && weights.sequence() >= grant.min_sequence {
                break;
            }
            transitions.flush()?;
            if stop.requested()? {
                return finish(&transitions, report);
            }
            report.credit_waits += 1;
            credit.wait(Duration::from_millis(100))?;
            take_weights(&mut weights, &mut report)?;
        }

        let header = weights.header().copied().unwrap_or_default();
        if opts.random {
            for (a, p) in actions.iter_mut().zip(&mut probs) {
                (*a, *p) = (rng.random_range(0..n_actions), 1.0 / n_actions as f32);
            }
        } else {
            let q = net.forward(weights.params(), &obs, k, &mut ws, Mode::Eval);
            for e in 0..k {
                let values = &q[e * outputs..e * outputs + n_actions];
                (actions[e], probs[e]) = match kind {
                    PolicyKind::EpsilonGreedy => epsilon_greedy(values, header.epsilon, &mut rng),
                    PolicyKind::Softmax => softmax_sample(values, header.tau, &mut scratch, &mut rng),
                };
            }
        }
        if !(opts.random && opts.synthetic) {
            envs.step(&actions, &mut out)?;
        }
        let next = envs.next_obs();
        for (e, step) in out.iter().enumerate() {
            let mut t = Transition {
                weights_version: header.version,
                reward: step.reward as f32,
                behaviour_prob: probs[e],
                action: actions[e] as u32,
                actor: opts.index,
                env: e as u16,
                flags: if step.terminated { TERMINATED } else { 0 } | if step.truncated { TRUNCATED } else { 0 },
                obs_len: obs_dim as u8,
                ..Transition::default()
            };
            t.obs[..obs_dim].copy_from_slice(&obs[e * obs_dim..(e + 1) * obs_dim]);
            t.next_obs[..obs_dim].copy_from_slice(&next[e * obs_dim..(e + 1) * obs_dim]);
            debug_assert!(obs_dim <= OBS_MAX);
            transitions.add(t)?;
            if step.done() {
                report.episodes += 1;
                let r = EpisodeResult {
                    ret: step.episode_return,
                    weights_version: header.version,
                    length: step.episode_length,
                    actor: opts.index,
                    env: e as u16,
                };
                episodes.send_copy(r).map_err(|e| IpcError::port("send episode")(&e))?;
            }
        }
        added += k as u64;
        report.env_steps += k as u64;
        obs.copy_from_slice(envs.obs());
        take_weights(&mut weights, &mut report)?;
        if stop.requested()? {
            transitions.flush()?;
            return finish(&transitions, report);
        }
    }
}

/// Where actor `index` records in `dir`: `actor-<index>.tdat`, or, if that
/// exists (an actor restarted after a crash), `actor-<index>.1.tdat`,
/// `actor-<index>.2.tdat`, ...: a recording is never overwritten.
pub fn recording_path(dir: &std::path::Path, index: u16) -> std::path::PathBuf {
    let first = dir.join(format!("actor-{index}.tdat"));
    if !first.exists() {
        return first;
    }
    (1..).map(|n| dir.join(format!("actor-{index}.{n}.tdat"))).find(|p| !p.exists()).unwrap_or(first)
}

/// The actor stopped: make its recording durable.
fn finish(transitions: &TransitionPublisher, report: ActorReport) -> Result<ActorReport, ActorError> {
    if let Some(r) = transitions.recording() {
        r.sync()?;
    }
    Ok(report)
}
