//! The learner's side of flow control: it grants each actor how many
//! transitions it may have published in all ([`protocol::Credit`]) and wakes
//! it. An actor never runs more than its grant ahead of what the learner has
//! consumed, so a learner slower than its actors sets the pace, nothing
//! queues up stale, and no one spins in a full queue.

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use protocol::Credit;
use protocol::ipc::{CreditFlow, IpcError};

/// Grants to every actor of a run.
pub struct CreditGrants {
    publishers: Vec<Publisher<ipc::Service, Credit, ()>>,
    notifiers: Vec<Notifier<ipc::Service>>,
    granted: Vec<u64>,
}

impl CreditGrants {
    /// Grants on the credit flows of every actor (`flows[i]` is actor `i`'s);
    /// nothing is granted yet.
    ///
    /// # Errors
    /// iceoryx2 refused a port.
    pub fn new(flows: &[CreditFlow]) -> Result<Self, IpcError> {
        let publishers = flows
            .iter()
            .map(|f| f.samples.publisher_builder().create().map_err(|e| IpcError::port("credit publisher")(&e)))
            .collect::<Result<Vec<_>, _>>()?;
        let notifiers = flows
            .iter()
            .map(|f| f.wakeup.notifier_builder().create().map_err(|e| IpcError::port("credit notifier")(&e)))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(CreditGrants { granted: vec![0; publishers.len()], publishers, notifiers })
    }

    /// Let actor `actor`, from which `consumed` transitions were taken, publish
    /// up to `allowance` transitions in all, acting with weights of sequence
    /// `min_sequence` or newer; wakes it.
    ///
    /// # Errors
    /// Sending failed.
    pub fn grant(&mut self, actor: usize, allowance: u64, min_sequence: u64, consumed: u64) -> Result<(), IpcError> {
        let (Some(p), Some(n)) = (self.publishers.get(actor), self.notifiers.get(actor)) else { return Ok(()) };
        p.send_copy(Credit { allowance, min_sequence, consumed }).map_err(|e| IpcError::port("send credit")(&e))?;
        n.notify().map_err(|e| IpcError::port("wake an actor")(&e))?;
        self.granted[actor] = allowance;
        Ok(())
    }

    /// The allowance last granted to `actor`.
    pub fn granted(&self, actor: usize) -> u64 {
        self.granted.get(actor).copied().unwrap_or(0)
    }

    /// Deliver the latest grant to actors that connected since it was sent
    /// (iceoryx2 hands history to a new subscriber only on the publisher's
    /// next send or connection update), and wake them to look.
    ///
    /// # Errors
    /// iceoryx2 could not update its connections.
    pub fn update_connections(&self) -> Result<(), IpcError> {
        for p in &self.publishers {
            p.update_connections().map_err(|e| IpcError::port("credit connections")(&e))?;
        }
        self.wake_all()
    }

    /// Wake every actor (e.g. to see a stop) without a new grant.
    ///
    /// # Errors
    /// Notifying failed.
    pub fn wake_all(&self) -> Result<(), IpcError> {
        for n in &self.notifiers {
            n.notify().map_err(|e| IpcError::port("wake an actor")(&e))?;
        }
        Ok(())
    }
}
