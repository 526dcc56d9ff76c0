//! The actor's side of flow control: the learner's latest [`Credit`] grant,
//! and the wake-up event the actor blocks on while it has no credit (or is
//! waiting for the weights of the next lockstep round, or for its first
//! weights). Blocking here, rather than in a full queue, is what keeps an
//! actor that is faster than the learner from spinning.

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use protocol::Credit;
use protocol::ipc::{CreditFlow, IpcError};
use std::time::Duration;

/// The grant an actor works under.
pub struct CreditClient {
    subscriber: Subscriber<ipc::Service, Credit, ()>,
    listener: Listener<ipc::Service>,
    grant: Credit,
    /// The `consumed` of the first grant: where this actor's count starts.
    base: Option<u64>,
    /// A grant's `consumed` went back: a new learner took over.
    new_learner: bool,
}

impl CreditClient {
    /// A client on `flow` (no credit until the learner's first grant).
    ///
    /// # Errors
    /// iceoryx2 refused a port.
    pub fn new(flow: &CreditFlow) -> Result<Self, IpcError> {
        let subscriber =
            flow.samples.subscriber_builder().create().map_err(|e| IpcError::port("credit subscriber")(&e))?;
        let listener = flow.wakeup.listener_builder().create().map_err(|e| IpcError::port("credit listener")(&e))?;
        Ok(CreditClient { subscriber, listener, grant: Credit::default(), base: None, new_learner: false })
    }

    /// Take the latest grant, if one arrived; returns the one in force.
    /// Allowances only grow: an older or smaller grant is ignored.
    ///
    /// # Errors
    /// Receiving failed.
    pub fn poll(&mut self) -> Result<Credit, IpcError> {
        while let Some(sample) = self.subscriber.receive().map_err(|e| IpcError::port("receive credit")(&e))? {
            let c = *sample.payload();
            self.base.get_or_insert(c.consumed);
            if c.consumed < self.grant.consumed {
                // A restarted learner counts from 0: start counting afresh under it.
                (self.grant, self.base, self.new_learner) = (c, Some(c.consumed), true);
            } else if c.allowance >= self.grant.allowance {
                self.grant = c;
            }
        }
        Ok(self.grant)
    }

    /// Whether a new learner took over since the last call (the actor then
    /// counts its transitions from [`CreditClient::base`] again).
    pub fn take_new_learner(&mut self) -> bool {
        std::mem::take(&mut self.new_learner)
    }

    /// Where this actor's count of published transitions starts: the
    /// learner's `consumed` in the first grant it saw (0 before any).
    pub fn base(&self) -> u64 {
        self.base.unwrap_or(0)
    }

    /// Block until the learner wakes this actor, `timeout` passes, or a
    /// signal arrives.
    ///
    /// # Errors
    /// The wait failed.
    pub fn wait(&self, timeout: Duration) -> Result<(), IpcError> {
        match self.listener.timed_wait(|_| {}, timeout) {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(()),
            Err(e) => Err(IpcError::port("wait for credit")(&e)),
        }
    }
}
