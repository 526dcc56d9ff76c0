//! The actor's adder (Acme's term): collects the transitions the actor's
//! environments produce into batches and publishes each full batch as one
//! `[Transition]` sample, then wakes the learner.
//!
//! Delivery is lossless: when the learner's queue is full, `flush` waits
//! (iceoryx2's `RetryUntilDelivered`), which is what holds a fast actor back.

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use protocol::Transition;
use protocol::ipc::{IpcError, TransitionFlow};

/// Batches and publishes transitions.
pub struct TransitionPublisher {
    publisher: Publisher<ipc::Service, [Transition], ()>,
    notifier: Notifier<ipc::Service>,
    batch: Vec<Transition>,
    batch_size: usize,
    published: u64,
}

impl TransitionPublisher {
    /// A publisher on `flow` sending batches of `batch_size` transitions.
    ///
    /// # Errors
    /// iceoryx2 refused a port.
    pub fn new(flow: &TransitionFlow, batch_size: usize) -> Result<Self, IpcError> {
        let batch_size = batch_size.max(1);
        let publisher = flow
            .samples
            .publisher_builder()
            .initial_max_slice_len(batch_size)
            .create()
            .map_err(|e| IpcError::port("transitions publisher")(&e))?;
        let notifier =
            flow.wakeup.notifier_builder().create().map_err(|e| IpcError::port("transitions notifier")(&e))?;
        Ok(TransitionPublisher { publisher, notifier, batch: Vec::with_capacity(batch_size), batch_size, published: 0 })
    }

    /// Add one transition; publishes when the batch is full.
    ///
    /// # Errors
    /// Sending failed.
    pub fn add(&mut self, t: Transition) -> Result<(), IpcError> {
        self.batch.push(t);
        if self.batch.len() >= self.batch_size { self.flush() } else { Ok(()) }
    }

    /// Publish whatever is batched (nothing if empty) and wake the learner.
    ///
    /// # Errors
    /// Sending failed.
    pub fn flush(&mut self) -> Result<(), IpcError> {
        if self.batch.is_empty() {
            return Ok(());
        }
        let sample = self
            .publisher
            .loan_slice_uninit(self.batch.len())
            .map_err(|e| IpcError::port("loan a transitions sample")(&e))?
            .write_from_slice(&self.batch);
        sample.send().map_err(|e| IpcError::port("send transitions")(&e))?;
        self.notifier.notify().map_err(|e| IpcError::port("notify the learner")(&e))?;
        self.published += self.batch.len() as u64;
        self.batch.clear();
        Ok(())
    }

    /// Transitions published so far.
    pub fn published(&self) -> u64 {
        self.published
    }
}
