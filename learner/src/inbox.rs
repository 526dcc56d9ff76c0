//! The learner's side of the transitions flows: wait for a wake-up, take
//! the batches that arrived from every actor in turn (or from one actor, in
//! lockstep), check each transition, and hand on every one as an
//! [`Arrival`]: accepted, or rejected with its reason (counted here; the
//! caller logs the first of each reason and never trains on it).
//!
//! Each actor has a service of its own because an iceoryx2 subscriber always
//! serves its first publisher first: with one shared service, an actor
//! faster than the learner would starve the others.

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use protocol::check::{Rejection, Rejections, check_origin, check_transition};
use protocol::ipc::{IpcError, TransitionFlow};
use protocol::{Batch, TransitionRef, TransitionWord};
use std::time::Duration;

/// What became of one received transition.
#[derive(Debug, Clone, Copy)]
pub enum Arrival<'a> {
    /// It passed every check.
    Accepted(TransitionRef<'a>),
    /// It was refused; `first` the first time this reason was seen.
    Rejected {
        /// The transition (untrusted: only its `actor`/`env` were checked, and only if `why` is not `Origin`).
        t: TransitionRef<'a>,
        /// Why.
        why: Rejection,
        /// First rejection for this reason.
        first: bool,
    },
}

/// Receives and checks transitions from every actor.
pub struct TransitionInbox {
    subscribers: Vec<Subscriber<ipc::Service, [TransitionWord], ()>>,
    next: usize,
    listener: Listener<ipc::Service>,
    obs_dim: usize,
    n_actions: usize,
    envs: usize,
    consumed: Vec<u64>,
    rejections: Rejections,
}

impl TransitionInbox {
    /// An inbox on the flows of every actor (`flows[i]` is actor `i`'s, with
    /// `envs` environments) for an environment with `obs_dim` observations
    /// and `n_actions` actions.
    ///
    /// # Errors
    /// iceoryx2 refused a port, or there is no flow.
    pub fn new(flows: &[TransitionFlow], envs: usize, obs_dim: usize, n_actions: usize) -> Result<Self, IpcError> {
        let first = flows.first().ok_or(IpcError::Port { what: "transitions inbox", reason: "no actors".into() })?;
        let subscribers = flows
            .iter()
            .map(|f| f.samples.subscriber_builder().create().map_err(|e| IpcError::port("transitions subscriber")(&e)))
            .collect::<Result<Vec<_>, _>>()?;
        let listener =
            first.wakeup.listener_builder().create().map_err(|e| IpcError::port("transitions listener")(&e))?;
        Ok(TransitionInbox {
            consumed: vec![0; subscribers.len()],
            subscribers,
            next: 0,
            listener,
            obs_dim,
            n_actions,
            envs,
            rejections: Rejections::default(),
        })
    }

    /// Block until an actor signals (or `timeout` passes, or a signal
    /// arrives) without spinning; returns the number of wake-ups received.
    ///
    /// # Errors
    /// The wait failed.
    pub fn wait(&self, timeout: Duration) -> Result<u64, IpcError> {
        match self.listener.timed_wait(|_| {}, timeout) {
            Ok(n) => Ok(n),
            // A signal (SIGTERM, Ctrl-C): the caller looks at its stop flag.
            Err(ListenerWaitError::InterruptSignal) => Ok(0),
            Err(e) => Err(IpcError::port("wait for transitions")(&e)),
        }
    }

    /// Take one batch from actor `actor`, if one has arrived, handing every
    /// transition of it to `f`; returns its length. A batch that is not a
    /// whole number of the run's transitions (a peer with another
    /// observation size or layout) is refused whole: counted once as
    /// [`Rejection::BatchLength`], named in the log the first time, and
    /// its whole transitions' worth of credit consumed.
    ///
    /// # Errors
    /// Receiving failed.
    pub fn take(&mut self, actor: usize, mut f: impl FnMut(Arrival<'_>)) -> Result<Option<usize>, IpcError> {
        let Some(subscriber) = self.subscribers.get(actor) else { return Ok(None) };
        let Some(sample) = subscriber.receive().map_err(|e| IpcError::port("receive transitions")(&e))? else {
            return Ok(None);
        };
        let batch = match Batch::new(sample.payload(), self.obs_dim) {
            Ok(batch) => batch,
            Err(e) => {
                if self.rejections.record(Rejection::BatchLength) {
                    tracing::warn!(actor, "transitions refused: {e} (a foreign or wrong-version peer?)");
                }
                let whole = (e.words / e.stride) as u64;
                self.consumed[actor] += whole;
                return Ok(Some(whole as usize));
            }
        };
        for t in batch.iter() {
            match check_transition(&t, self.obs_dim, self.n_actions).and_then(|()| check_origin(&t, actor, self.envs)) {
                Ok(()) => f(Arrival::Accepted(t)),
                Err(why) => f(Arrival::Rejected { t, why, first: self.rejections.record(why) }),
            }
        }
        self.consumed[actor] += batch.len() as u64;
        Ok(Some(batch.len()))
    }

    /// Take up to `max_batches` batches that have arrived, one from each
    /// actor in turn (bounded, so that a learner slower than its actors still
    /// gets to its other work); returns how many batches were taken.
    ///
    /// # Errors
    /// Receiving failed.
    pub fn drain(&mut self, max_batches: usize, mut f: impl FnMut(Arrival<'_>)) -> Result<usize, IpcError> {
        let (mut taken, mut idle) = (0, 0);
        while taken < max_batches && idle < self.subscribers.len() {
            let actor = self.next;
            self.next = (self.next + 1) % self.subscribers.len();
            match self.take(actor, &mut f)? {
                Some(_) => (taken, idle) = (taken + 1, 0),
                None => idle += 1,
            }
        }
        Ok(taken)
    }

    /// Environments per actor.
    pub fn envs(&self) -> usize {
        self.envs
    }

    /// Transitions taken from actor `actor`, valid or not.
    pub fn consumed(&self, actor: usize) -> u64 {
        self.consumed.get(actor).copied().unwrap_or(0)
    }

    /// Whether some actor has not sent anything yet (the run is starting).
    pub fn joining(&self) -> bool {
        self.consumed.contains(&0)
    }

    /// Transitions received from every actor, valid or not.
    pub fn received(&self) -> u64 {
        self.consumed.iter().sum()
    }

    /// What was rejected, by reason.
    pub fn rejections(&self) -> &Rejections {
        &self.rejections
    }
}
