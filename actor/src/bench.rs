//! Benchmark-only ways of taking part in a run (`actor bench`, used by
//! `launcher bench`'s transport rows), kept out of the production loop: the
//! same session and loop with uniformly random actions, or the transport
//! alone — the first observations published over and over, never stepping.

use crate::actor::Choosing;
use crate::runtime::{ActorError, ActorOptions, ActorReport, Session, finish, play};
use protocol::TransitionHeader;
use rlcore::env::{VecEnv, make};
use rlcore::rng::derive_seed;

/// How a benchmark actor acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchMode {
    /// The run's behaviour policy on the learner's weights (as in production).
    Behaviour,
    /// Uniformly random actions, stepping the environments; needs no weights.
    Random,
    /// Uniformly random actions, no stepping: the transport alone.
    Synthetic,
}

/// Join the run as `opts` says and act as `mode` says until the learner's STOP.
///
/// # Errors
/// See [`ActorError`].
pub fn run(opts: &ActorOptions, mode: BenchMode) -> Result<ActorReport, ActorError> {
    let mut session = Session::join(opts)?;
    match mode {
        BenchMode::Behaviour => {
            let actor = session.actor(Choosing::Behaviour)?;
            play(&mut session, actor, opts.first_weights_timeout)
        }
        BenchMode::Random => {
            let actor = session.actor(Choosing::UniformRandom)?;
            play(&mut session, actor, opts.first_weights_timeout)
        }
        BenchMode::Synthetic => synthetic(&mut session),
    }
}

/// Publish K transitions of the first observations per "step", within the
/// learner's credit, until it says stop.
fn synthetic(session: &mut Session) -> Result<ActorReport, ActorError> {
    let mut actor = session.actor(Choosing::UniformRandom)?;
    let (k, index) = (session.envs, session.index);
    let obs_dim = session.spec.obs_dim as usize;
    let mut envs =
        VecEnv::new((0..k).map(|_| make(session.env)).collect(), derive_seed(session.seed, "actor", u64::from(index)));
    envs.reset_all();
    let obs = envs.obs().to_vec();
    let mut report = ActorReport::default();
    let mut added = 0u64;
    loop {
        if !session.wait_for_credit(&mut actor, &mut added, &mut report)? {
            return finish(&session.transitions, report);
        }
        let (actions, probs) = actor.select_actions(&obs);
        for e in 0..k {
            let header = TransitionHeader {
                behaviour_prob: probs[e],
                action: actions[e] as u32,
                actor: index,
                env: e as u16,
                ..TransitionHeader::default()
            };
            let span = e * obs_dim..(e + 1) * obs_dim;
            session.transitions.add(&header, &obs[span.clone()], &obs[span])?;
        }
        added += k as u64;
        report.env_steps += k as u64;
        if session.stop.requested()? {
            session.transitions.flush()?;
            return finish(&session.transitions, report);
        }
    }
}
