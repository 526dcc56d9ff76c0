//! The learner's side of the transitions flow: wait for a wake-up, drain
//! every batch that arrived, check each transition, and hand on the good
//! ones; the rejected are counted by reason (and logged once per reason by
//! the caller) and never trained on.

use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use protocol::Transition;
use protocol::check::{Rejection, Rejections, check_transition};
use protocol::ipc::{IpcError, TransitionFlow};
use std::time::Duration;

/// Receives and checks transitions from every actor.
pub struct TransitionInbox {
    subscriber: Subscriber<ipc::Service, [Transition], ()>,
    listener: Listener<ipc::Service>,
    obs_dim: usize,
    n_actions: usize,
    received: u64,
    rejections: Rejections,
}

impl TransitionInbox {
    /// An inbox on `flow` for an environment with `obs_dim` observations
    /// and `n_actions` actions.
    ///
    /// # Errors
    /// iceoryx2 refused a port.
    pub fn new(flow: &TransitionFlow, obs_dim: usize, n_actions: usize) -> Result<Self, IpcError> {
        let subscriber =
            flow.samples.subscriber_builder().create().map_err(|e| IpcError::port("transitions subscriber")(&e))?;
        let listener =
            flow.wakeup.listener_builder().create().map_err(|e| IpcError::port("transitions listener")(&e))?;
        Ok(TransitionInbox { subscriber, listener, obs_dim, n_actions, received: 0, rejections: Rejections::default() })
    }

    /// Block until an actor signals (or `timeout` passes) without spinning;
    /// returns the number of wake-ups received.
    ///
    /// # Errors
    /// The wait failed (e.g. interrupted).
    pub fn wait(&self, timeout: Duration) -> Result<u64, IpcError> {
        self.listener.timed_wait(|_| {}, timeout).map_err(|e| IpcError::port("wait for transitions")(&e))
    }

    /// Hand every valid transition that has arrived to `f`, in arrival order;
    /// returns how many were handed on. `on_first_rejection` is called once
    /// per reason, the first time it is seen.
    ///
    /// # Errors
    /// Receiving failed.
    pub fn drain(
        &mut self,
        mut f: impl FnMut(&Transition),
        mut on_first_rejection: impl FnMut(Rejection, &Transition),
    ) -> Result<u64, IpcError> {
        let mut accepted = 0;
        while let Some(sample) = self.subscriber.receive().map_err(|e| IpcError::port("receive transitions")(&e))? {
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
