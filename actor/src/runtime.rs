//! The actor process of a run: K environments stepped as a batch with the
//! behaviour policy on the latest weights from the learner, every transition
//! published in batches, every finished episode reported.
//!
//! ```text
//! wait for the first weights
//! loop:
//!     one batched forward pass over the K observations → K actions (ε-greedy / softmax)
//!     step the K environments; add K transitions (weights version, behaviour probability)
//!     report finished episodes
//!     take newer weights if any (non-blocking); stop on the learner's STOP
//! ```

use crate::adder::TransitionPublisher;
use crate::weights_client::{Poll, WeightsClient};
use protocol::control::{EVERY_ACTOR, STOP};
use protocol::ipc::{IpcError, RunSpace};
use protocol::{AlgoId, EnvId, EpisodeResult, OBS_MAX, TERMINATED, TRUNCATED, Transition};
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
    /// Transitions per published batch.
    pub batch: usize,
    /// How long to wait for the learner's first weights.
    pub first_weights_timeout: Duration,
}

/// Why the actor stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ActorError {
    /// Shared memory failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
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

/// What an actor did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ActorReport {
    /// Environment steps.
    pub env_steps: u64,
    /// Episodes finished.
    pub episodes: u64,
    /// Weight versions taken.
    pub weight_updates: u64,
    /// Weights refused.
    pub weights_rejected: u64,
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
    let mut transitions =
        TransitionPublisher::new(&space.transitions(&node, usize::from(opts.index), opts.actors)?, opts.batch)?;
    let episodes_flow = space.episodes(&node, opts.actors)?;
    let episodes =
        episodes_flow.samples.publisher_builder().create().map_err(|e| IpcError::port("episodes publisher")(&e))?;
    let mut weights =
        WeightsClient::new(&space.weights(&node, opts.actors)?, net.layout_hash(), net.n_params(), opts.algo.code())?;
    let control_flow = space.control(&node, opts.actors)?;
    let control =
        control_flow.samples.subscriber_builder().create().map_err(|e| IpcError::port("control subscriber")(&e))?;
    let stop_requested = || -> Result<bool, IpcError> {
        let mut stop = false;
        while let Some(c) = control.receive().map_err(|e| IpcError::port("receive control")(&e))? {
            stop |= c.command == STOP && (c.actor == EVERY_ACTOR || c.actor == opts.index);
        }
        Ok(stop)
    };

    let mut report = ActorReport::default();
    let deadline = Instant::now() + opts.first_weights_timeout;
    loop {
        match weights.poll()? {
            Poll::Updated(_) => break,
            Poll::Rejected(_) => report.weights_rejected += 1,
            Poll::Unchanged => {}
        }
        if stop_requested()? {
            return Ok(report);
        }
        if Instant::now() >= deadline {
            return Err(ActorError::NoWeights(opts.first_weights_timeout));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    report.weight_updates = 1;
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
    loop {
        let header = weights.header().copied().unwrap_or_default();
        let q = net.forward(weights.params(), &obs, k, &mut ws, Mode::Eval);
        for e in 0..k {
            let values = &q[e * outputs..e * outputs + n_actions];
            (actions[e], probs[e]) = match kind {
                PolicyKind::EpsilonGreedy => epsilon_greedy(values, header.epsilon, &mut rng),
                PolicyKind::Softmax => softmax_sample(values, header.tau, &mut scratch, &mut rng),
            };
        }
        envs.step(&actions, &mut out)?;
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
                transitions.flush()?;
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
        report.env_steps += k as u64;
        obs.copy_from_slice(envs.obs());
        match weights.poll()? {
            Poll::Updated(_) => report.weight_updates += 1,
            Poll::Rejected(_) => report.weights_rejected += 1,
            Poll::Unchanged => {}
        }
        if stop_requested()? {
            transitions.flush()?;
            return Ok(report);
        }
    }
}
