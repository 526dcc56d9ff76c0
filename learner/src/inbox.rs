//! The learner's side of the transitions flows: wait for a wake-up, take
//! the batches that arrived from every actor in turn, check each transition,
//! and hand on the good ones; the rejected are counted by reason (and logged
//! once per reason by the caller) and never trained on.
//!
//! Each actor has a service of its own because an iceoryx2 subscriber always
//! serves its first publisher first: with one shared service, an actor
//! faster than the learner would starve the others.

use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use protocol::Transition;
use protocol::check::{Rejection, Rejections, check_transition};
use protocol::ipc::{IpcError, TransitionFlow};
use std::time::Duration;

/// Receives and checks transitions from every actor.
pub struct TransitionInbox {
    subscribers: Vec<Subscriber<ipc::Service, [Transition], ()>>,
    next: usize,
    listener: Listener<ipc::Service>,
    obs_dim: usize,
    n_actions: usize,
    received: u64,
    rejections: Rejections,
}

impl TransitionInbox {
    /// An inbox on the flows of every actor (`flows[i]` is actor `i`'s) for an
    /// environment with `obs_dim` observations and `n_actions` actions.
    ///
    /// # Errors
    /// iceoryx2 refused a port, or there is no flow.
    pub fn new(flows: &[TransitionFlow], obs_dim: usize, n_actions: usize) -> Result<Self, IpcError> {
        let first = flows.first().ok_or(IpcError::Port { what: "transitions inbox", reason: "no actors".into() })?;
        let subscribers = flows
            .iter()
            .map(|f| f.samples.subscriber_builder().create().map_err(|e| IpcError::port("transitions subscriber")(&e)))
            .collect::<Result<Vec<_>, _>>()?;
        let listener =
            first.wakeup.listener_builder().create().map_err(|e| IpcError::port("transitions listener")(&e))?;
        Ok(TransitionInbox {
            subscribers,
            next: 0,
            listener,
            obs_dim,
            n_actions,
            received: 0,
            rejections: Rejections::default(),
        })
    }

    /// Block until an actor signals (or `timeout` passes) without spinning;
    /// returns the number of wake-ups received.
    ///
    /// # Errors
    /// The wait failed (e.g. interrupted).
    pub fn wait(&self, timeout: Duration) -> Result<u64, IpcError> {
        self.listener.timed_wait(|_| {}, timeout).map_err(|e| IpcError::port("wait for transitions")(&e))
    }

    /// Hand the valid transitions of up to `max_batches` batches that have
    /// arrived to `f`: one batch from each actor in turn, each actor's in
    /// arrival order; returns how many were handed on. (Bounded, so that a
    /// learner slower than its actors still gets to its other work.)
    /// `on_first_rejection` is called once per reason, the first time it is
    /// seen.
    ///
    /// # Errors
    /// Receiving failed.
    pub fn drain(
        &mut self,
        max_batches: usize,
        mut f: impl FnMut(&Transition),
        mut on_first_rejection: impl FnMut(Rejection, &Transition),
    ) -> Result<u64, IpcError> {
        let mut accepted = 0;
        let (mut taken, mut idle) = (0, 0);
        while taken < max_batches && idle < self.subscribers.len() {
            let subscriber = &self.subscribers[self.next];
            self.next = (self.next + 1) % self.subscribers.len();
            let Some(sample) = subscriber.receive().map_err(|e| IpcError::port("receive transitions")(&e))? else {
                idle += 1;
                continue;
            };
            (taken, idle) = (taken + 1, 0);
            for t in sample.payload() {
                self.received += 1;
                match check_transition(t, self.obs_dim, self.n_actions) {
                    Ok(()) => {
                        f(t);
                        accepted += 1;
                    }
                    Err(why) => {
                        if self.rejections.record(why) {
                            on_first_rejection(why, t);
                        }
                    }
                }
            }
        }
        Ok(accepted)
    }

    /// Transitions received, valid or not.
    pub fn received(&self) -> u64 {
        self.received
    }

    /// What was rejected, by reason.
    pub fn rejections(&self) -> &Rejections {
        &self.rejections
    }
}
