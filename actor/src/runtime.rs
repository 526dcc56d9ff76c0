//! The actor process of a run, as wiring: it joins the run from its id and
//! index alone ([`Session::join`]: wait for the learner's [`RunSpec`], check
//! it, open the run's services with the spec's limits), builds an
//! [`Actor`] from the spec, and plays ([`play`]): K environments stepped as a
//! batch, every transition published in batches, every finished episode
//! reported, never more steps than the learner's credit allows.
//!
//! ```text
//! wait for the run spec; check it (version, sizes, layout hash; --envs = the learner's)
//! wait for the first weights
//! loop:
//!     while the credit does not cover K more transitions (or, in lockstep, the
//!           round's weights have not arrived): publish what is batched, block on the wake-up event
//!     (actions, probs) = actor.select_actions(obs)
//!     step the K environments; add K transitions (weights version, behaviour probability)
//!     report finished episodes
//!     actor.update() (newer weights, non-blocking); stop on the learner's STOP
//! ```

use crate::actor::{Actor, ActorBuildError, Choosing};
use crate::adder::TransitionPublisher;
use crate::credit::CreditClient;
use crate::weights_client::Poll;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use protocol::control::{EVERY_ACTOR, STOP};
use protocol::ipc::{IpcError, RunSpace, WeightsFlow};
use protocol::recording::{RecordingHeader, RecordingWriter};
use protocol::spec::SpecError;
use protocol::{Control, EpisodeResult, OBS_MAX, RunSpec, TERMINATED, TRUNCATED, TransitionHeader, unix_ns};
use rlcore::env::EnvId;
use rlcore::env::{VecEnv, VecStep, make};
use rlcore::rng::{derive_seed, seeded};
use std::time::{Duration, Instant};

/// Who an actor is in a run; everything else comes from the run spec.
#[derive(Debug, Clone)]
pub struct ActorOptions {
    /// The run id.
    pub run: String,
    /// This actor's index.
    pub index: u16,
    /// Environments stepped as a batch: must be the learner's (the spec's),
    /// which is the default.
    pub envs: Option<usize>,
    /// The seed this actor's streams derive from (with its index); the
    /// run's seed (the spec's) by default.
    pub seed: Option<u64>,
    /// Also write every published transition to `<dir>/actor-<index>.tdat`.
    pub record: Option<std::path::PathBuf>,
    /// How long to wait for the learner's run spec.
    pub spec_timeout: Duration,
    /// How long to wait for the learner's first weights.
    pub first_weights_timeout: Duration,
    /// How long the run may have no learner (nor a bridge standing for one)
    /// alive while this actor waits for credit before it gives up: long
    /// enough for a launcher to restart a failed learner.
    pub learner_timeout: Duration,
}

impl ActorOptions {
    /// Actor `index` of run `run`, with the spec's environments and seed,
    /// waiting 30 s for the spec and 30 s for the first weights.
    pub fn new(run: &str, index: u16) -> Self {
        ActorOptions {
            run: run.to_string(),
            index,
            envs: None,
            seed: None,
            record: None,
            spec_timeout: Duration::from_secs(30),
            first_weights_timeout: Duration::from_secs(30),
            learner_timeout: Duration::from_secs(60),
        }
    }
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
    /// The actor could not be built from the spec.
    #[error(transparent)]
    Build(#[from] ActorBuildError),
    /// No run spec arrived in time.
    #[error("no run spec from the learner of run '{run}' within {waited:?}; is `learner --run {run}` running?")]
    NoSpec {
        /// The run id.
        run: String,
        /// How long the actor waited.
        waited: Duration,
    },
    /// The learner's spec is damaged or of another version.
    #[error("the run spec of run '{run}' is refused: {why}")]
    BadSpec {
        /// The run id.
        run: String,
        /// What is wrong with it.
        why: SpecError,
    },
    /// The spec is sound but this actor cannot take part as asked.
    #[error("cannot take part in run '{run}': {why}")]
    Mismatch {
        /// The run id.
        run: String,
        /// What does not fit.
        why: String,
    },
    /// No weights arrived in time.
    #[error("no weights from the learner within {0:?}")]
    NoWeights(Duration),
    /// The learner ended without a STOP (killed) and none came back.
    #[error("run '{run}' has had no learner for {waited:?} (it ended without telling the actors to stop): giving up")]
    LearnerGone {
        /// The run id.
        run: String,
        /// How long the actor waited for one.
        waited: Duration,
    },
    /// Another live actor of the run has this index.
    #[error("run '{run}' has another actor with --index {index} alive: each index is one actor")]
    IndexTaken {
        /// The run id.
        run: String,
        /// The index.
        index: u16,
    },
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

impl ActorReport {
    /// Count what [`Actor::update`] found.
    fn took(&mut self, poll: Poll, actor: &Actor) {
        match poll {
            Poll::Updated(_) => {
                self.weight_updates += 1;
                if let Some(h) = actor.weights()
                    && self.weights_latency_ns.len() < LATENCY_SAMPLES
                {
                    self.weights_latency_ns.push((h.sequence, unix_ns().saturating_sub(h.published_ns)));
                }
            }
            Poll::Rejected(_) => self.weights_rejected += 1,
            Poll::Unchanged => {}
        }
    }
}

/// The control subscriber, read for a STOP addressed to this actor.
pub struct StopWatch {
    subscriber: Subscriber<ipc::Service, Control, ()>,
    index: u16,
}

impl StopWatch {
    /// Whether a STOP for this actor (or every actor) has arrived.
    ///
    /// # Errors
    /// Receiving failed.
    pub fn requested(&self) -> Result<bool, IpcError> {
        let mut stop = false;
        while let Some(c) = self.subscriber.receive().map_err(|e| IpcError::port("receive control")(&e))? {
            stop |= c.command == STOP && (c.actor == EVERY_ACTOR || c.actor == self.index);
        }
        Ok(stop)
    }
}

/// An actor's place in a run: the checked spec and the ports it plays through.
/// (Fields drop in order: the node goes last.)
pub struct Session {
    /// The run id.
    pub run: String,
    /// The learner's spec, checked.
    pub spec: RunSpec,
    /// The environment it names.
    pub env: EnvId,
    /// Environments stepped as a batch.
    pub envs: usize,
    /// The seed this actor's streams derive from.
    pub seed: u64,
    /// This actor's index.
    pub index: u16,
    /// Transition batches to the learner (and the recording).
    pub transitions: TransitionPublisher,
    /// Finished episodes.
    pub episodes: Publisher<ipc::Service, EpisodeResult, ()>,
    /// The learner's grants and the wake-up event.
    pub credit: CreditClient,
    /// The learner's STOP.
    pub stop: StopWatch,
    /// The weights service (for [`Session::actor`]).
    pub weights: WeightsFlow,
    /// Whether the run still has a learner.
    watch: LearnerWatch,
    _node: Node<ipc::Service>,
}

/// The nodes that feed an actor: the learner, or on a remote host the
/// bridge that stands for it.
const LEARNER_NODES: &[&str] = &["learner", "bridge-away"];

/// How often a waiting actor looks whether the run has a learner (a listing
/// of the run's nodes: not for every wake-up).
const LOOK_EVERY: Duration = Duration::from_secs(1);

/// Watches, while an actor waits for credit, whether a learner of the run is
/// alive: a learner killed without a STOP would leave the actor waiting
/// forever. One that is gone for longer than the timeout ends the actor.
struct LearnerWatch {
    space: RunSpace,
    timeout: Duration,
    looked: Instant,
    gone_since: Option<Instant>,
}

impl LearnerWatch {
    fn check(&mut self, run: &str) -> Result<(), ActorError> {
        if self.looked.elapsed() < LOOK_EVERY {
            return Ok(());
        }
        self.looked = Instant::now();
        let alive = self.space.alive_nodes()?.iter().any(|n| LEARNER_NODES.contains(&n.as_str()));
        match self.gone_since {
            _ if alive => self.gone_since = None,
            None => self.gone_since = Some(self.looked),
            Some(since) if since.elapsed() >= self.timeout => {
                return Err(ActorError::LearnerGone { run: run.to_string(), waited: since.elapsed() });
            }
            Some(_) => {}
        }
        Ok(())
    }
}

impl Session {
    /// Join run `opts.run` as actor `opts.index`: wait for the learner's spec,
    /// check it, and open the run's services with its limits.
    ///
    /// # Errors
    /// No spec in time, a refused spec, an `--envs` or index that does not
    /// fit the learner's, or a shared-memory failure.
    pub fn join(opts: &ActorOptions) -> Result<Session, ActorError> {
        let space = RunSpace::for_run(&opts.run)?;
        let node = space.node(&format!("actor-{}", opts.index))?;
        let spec = match wait_for_spec(&space, &node, opts) {
            Ok(spec) => spec,
            Err(e) => {
                // No learner came: this actor made the run's space, and
                // removes it unless another of its processes is alive (an
                // actor still waiting, a learner starting late).
                drop(node);
                space.remove_when_unused(Duration::ZERO, |_| false);
                return Err(e);
            }
        };
        let mismatch = |why: String| ActorError::Mismatch { run: opts.run.clone(), why };
        let valid = spec.validate().map_err(|why| ActorError::BadSpec { run: opts.run.clone(), why })?;
        let env: EnvId = valid
            .env
            .parse()
            .map_err(|_| mismatch(format!("its environment '{}' is not one this actor can step", valid.env)))?;
        let (obs_dim, n_actions) = rlcore::env::spec(env);
        if (valid.obs_dim, valid.n_actions) != (obs_dim, n_actions) || obs_dim > OBS_MAX {
            return Err(mismatch(format!(
                "the spec gives {env} {} observations and {} actions, this actor's {env} has {obs_dim} and {n_actions}",
                valid.obs_dim, valid.n_actions
            )));
        }
        let envs = opts.envs.unwrap_or(valid.envs_per_actor);
        if envs != valid.envs_per_actor {
            return Err(mismatch(format!(
                "--envs {envs} differs from the learner's --envs {} (the learner sizes its episode streams, \
                 its checks and its lockstep rounds by it)",
                valid.envs_per_actor
            )));
        }
        if usize::from(opts.index) >= valid.actors {
            return Err(mismatch(format!(
                "--index {} is not below the learner's --actors {}",
                opts.index, valid.actors
            )));
        }
        // Two actors of one index would interleave one stream's episodes.
        let own = format!("actor-{}", opts.index);
        if space.alive_nodes()?.iter().filter(|n| **n == own).count() > 1 {
            return Err(ActorError::IndexTaken { run: opts.run.clone(), index: opts.index });
        }
        let (actors, index, seed) = (valid.actors, usize::from(opts.index), opts.seed.unwrap_or(valid.seed));
        let mut transitions =
            TransitionPublisher::new(&space.transitions(&node, index, actors)?, valid.batch, obs_dim)?;
        if let Some(dir) = &opts.record {
            let path = recording_path(dir, opts.index);
            protocol::recording::recording_dir(dir)?;
            let header = RecordingHeader::new(env.as_str(), (obs_dim, n_actions), valid.algo, seed, opts.index);
            transitions.record_to(RecordingWriter::create(&path, &header)?);
            tracing::info!(path = %path.display(), "recording every transition");
        }
        let episodes = space
            .episodes(&node, actors)?
            .samples
            .publisher_builder()
            .create()
            .map_err(|e| IpcError::port("episodes publisher")(&e))?;
        let weights = space.weights(&node, actors)?;
        let credit = CreditClient::new(&space.credit(&node, index)?)?;
        let stop = StopWatch {
            subscriber: space
                .control(&node, actors)?
                .samples
                .subscriber_builder()
                .create()
                .map_err(|e| IpcError::port("control subscriber")(&e))?,
            index: opts.index,
        };
        tracing::info!(run = %opts.run, actor = opts.index, env = %env, envs, algo = %valid.algo,
            sizes = ?valid.sizes, "joined the run");
        Ok(Session {
            run: opts.run.clone(),
            spec,
            env,
            envs,
            seed,
            index: opts.index,
            transitions,
            episodes,
            credit,
            stop,
            weights,
            watch: LearnerWatch {
                space: space.clone(),
                timeout: opts.learner_timeout,
                looked: Instant::now(),
                gone_since: None,
            },
            _node: node,
        })
    }

    /// An [`Actor`] for this session's environments, choosing as `choosing`
    /// says, its random stream derived from the seed and index.
    ///
    /// # Errors
    /// The spec's network cannot be built or the weights port opened.
    pub fn actor(&self, choosing: Choosing) -> Result<Actor, ActorError> {
        let valid = self.spec.validate().map_err(|why| ActorError::BadSpec { run: self.run.clone(), why })?;
        let rng = seeded(derive_seed(self.seed, "actor-policy", u64::from(self.index)));
        Ok(Actor::new(&valid, &self.weights, (usize::from(self.index), self.envs), rng, choosing)?)
    }
}

/// How often a starting actor looks for the spec and the first weights
/// (the learner refreshes its connections every 10 ms while an actor has
/// sent nothing, so that a run starts within milliseconds).
const JOIN_POLL: Duration = Duration::from_millis(5);

/// The learner's spec: subscribe and wait (on a [`JOIN_POLL`] timer) for the sample.
fn wait_for_spec(space: &RunSpace, node: &Node<ipc::Service>, opts: &ActorOptions) -> Result<RunSpec, ActorError> {
    let no_spec = || ActorError::NoSpec { run: opts.run.clone(), waited: opts.spec_timeout };
    let deadline = Instant::now() + opts.spec_timeout;
    let flow = space.open_spec(node, opts.spec_timeout).map_err(|e| match e {
        IpcError::NoLearner { .. } => no_spec(),
        other => other.into(),
    })?;
    let subscriber = flow.samples.subscriber_builder().create().map_err(|e| IpcError::port("spec subscriber")(&e))?;
    loop {
        if let Some(sample) = subscriber.receive().map_err(|e| IpcError::port("receive the run spec")(&e))? {
            return Ok(*sample.payload());
        }
        if Instant::now() >= deadline {
            return Err(no_spec());
        }
        std::thread::sleep(JOIN_POLL);
    }
}

/// Join the run and play in it until the learner says stop.
///
/// # Errors
/// See [`ActorError`].
pub fn run(opts: &ActorOptions) -> Result<ActorReport, ActorError> {
    let mut session = Session::join(opts)?;
    let actor = session.actor(Choosing::Behaviour)?;
    play(&mut session, actor, opts.first_weights_timeout)
}

impl Session {
    /// Flow control: return once the learner's credit covers the K
    /// transitions of one more step beyond the `added` since its grant's base
    /// and (lockstep) `actor` holds the weights the grant asks for; until
    /// then publish what is batched and block on the wake-up event, never
    /// spinning. `false`: the learner said stop instead.
    ///
    /// # Errors
    /// Shared memory failed.
    pub(crate) fn wait_for_credit(
        &mut self,
        actor: &mut Actor,
        added: &mut u64,
        report: &mut ActorReport,
    ) -> Result<bool, ActorError> {
        loop {
            let grant = self.credit.poll()?;
            if self.credit.take_new_learner() {
                tracing::info!(actor = self.index, "a new learner took over; counting credit afresh");
                *added = 0;
            }
            if self.credit.base() + *added + self.envs as u64 <= grant.allowance
                && actor.sequence() >= grant.min_sequence
            {
                return Ok(true);
            }
            self.transitions.flush()?;
            if self.stop.requested()? {
                return Ok(false);
            }
            report.credit_waits += 1;
            self.watch.check(&self.run)?;
            self.credit.wait(Duration::from_millis(100))?;
            let poll = actor.update()?;
            report.took(poll, actor);
        }
    }
}

/// The production loop: wait for the first weights (unless the actor needs
/// none), then step, publish and report within the learner's credit until
/// it says stop.
///
/// # Errors
/// See [`ActorError`].
pub fn play(
    session: &mut Session,
    mut actor: Actor,
    first_weights_timeout: Duration,
) -> Result<ActorReport, ActorError> {
    let mut report = ActorReport { weights_latency_ns: Vec::with_capacity(LATENCY_SAMPLES), ..Default::default() };
    let deadline = Instant::now() + first_weights_timeout;
    while !actor.ready() {
        let poll = actor.update()?;
        report.took(poll, &actor);
        if session.stop.requested()? {
            return Ok(report);
        }
        if Instant::now() >= deadline {
            return Err(ActorError::NoWeights(first_weights_timeout));
        }
        session.credit.wait(JOIN_POLL)?;
    }
    tracing::info!(actor = session.index, envs = session.envs, "first weights received; stepping");

    let (k, index) = (session.envs, session.index);
    let obs_dim = session.spec.obs_dim as usize;
    let mut envs =
        VecEnv::new((0..k).map(|_| make(session.env)).collect(), derive_seed(session.seed, "actor", u64::from(index)));
    envs.reset_all();
    let mut obs = envs.obs().to_vec();
    let mut out = vec![VecStep::default(); k];
    let mut added = 0u64;
    loop {
        if !session.wait_for_credit(&mut actor, &mut added, &mut report)? {
            return finish(&session.transitions, report);
        }

        let version = actor.weights().map_or(0, |h| h.version);
        let (actions, probs) = actor.select_actions(&obs);
        envs.step(actions, &mut out)?;
        let next = envs.next_obs();
        for (e, step) in out.iter().enumerate() {
            let header = TransitionHeader {
                weights_version: version,
                reward: step.reward as f32,
                behaviour_prob: probs[e],
                action: actions[e] as u32,
                actor: index,
                env: e as u16,
                flags: if step.terminated { TERMINATED } else { 0 } | if step.truncated { TRUNCATED } else { 0 },
                ..TransitionHeader::default()
            };
            let span = e * obs_dim..(e + 1) * obs_dim;
            session.transitions.add(&header, &obs[span.clone()], &next[span])?;
            if step.done() {
                report.episodes += 1;
                let r = EpisodeResult {
                    ret: step.episode_return,
                    weights_version: version,
                    length: step.episode_length,
                    actor: index,
                    env: e as u16,
                };
                session.episodes.send_copy(r).map_err(|e| IpcError::port("send episode")(&e))?;
            }
        }
        added += k as u64;
        report.env_steps += k as u64;
        obs.copy_from_slice(envs.obs());
        let poll = actor.update()?;
        report.took(poll, &actor);
        if session.stop.requested()? {
            session.transitions.flush()?;
            return finish(&session.transitions, report);
        }
    }
}

/// Where actor `index` records in `dir`: `actor-<index>.tdat`, or, if that
/// exists (an actor restarted after a crash), `actor-<index>.1.tdat`,
/// `actor-<index>.2.tdat`, ...: a recording is never overwritten. A name
/// is taken if anything has it, a symbolic link to nowhere included.
pub fn recording_path(dir: &std::path::Path, index: u16) -> std::path::PathBuf {
    let taken = |p: &std::path::Path| p.symlink_metadata().is_ok();
    let first = dir.join(format!("actor-{index}.tdat"));
    if !taken(&first) {
        return first;
    }
    (1..).map(|n| dir.join(format!("actor-{index}.{n}.tdat"))).find(|p| !taken(p)).unwrap_or(first)
}

/// The actor stopped: make its recording durable.
pub(crate) fn finish(transitions: &TransitionPublisher, report: ActorReport) -> Result<ActorReport, ActorError> {
    if let Some(r) = transitions.recording() {
        r.sync()?;
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_a_learner_the_actor_says_which_run_has_no_spec() {
        let run = format!("t{}-nospec", std::process::id());
        let opts = ActorOptions { spec_timeout: Duration::from_millis(200), ..ActorOptions::new(&run, 0) };
        let started = Instant::now();
        let e = run_error(&opts);
        assert!(started.elapsed() < Duration::from_secs(5), "the wait is bounded");
        assert!(matches!(e, ActorError::NoSpec { .. }), "{e}");
        assert!(e.to_string().contains(&run), "{e}");
        // It leaves nothing behind: no shared memory, no files.
        let space = RunSpace::for_run(&run).unwrap();
        assert_eq!(space.segments(), Vec::<String>::new());
        space.remove_leftovers();
    }

    fn run_error(opts: &ActorOptions) -> ActorError {
        match run(opts) {
            Ok(r) => panic!("joined a run with no learner: {r:?}"),
            Err(e) => e,
        }
    }

    /// A name something holds is not reused, even a link to nowhere
    /// (creating the file through it would fail, or write elsewhere).
    #[test]
    fn a_recording_takes_the_first_name_nothing_holds() {
        let dir = std::env::temp_dir().join(format!("rec-names-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(recording_path(&dir, 3), dir.join("actor-3.tdat"));
        std::os::unix::fs::symlink(dir.join("nowhere/x"), dir.join("actor-3.tdat")).unwrap();
        std::fs::write(dir.join("actor-3.1.tdat"), b"").unwrap();
        assert_eq!(recording_path(&dir, 3), dir.join("actor-3.2.tdat"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
