//! The learner's side of the weights flow: publish the current parameters
//! with their header; the service keeps the latest for actors that join late.
//! Each set is followed by a notification on the flow's event, which wakes a
//! bridge that forwards weights to other hosts the moment there is a set.

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use protocol::WeightsHeader;
use protocol::ipc::{IpcError, WeightsFlow};

/// Publishes weights.
pub struct WeightsPublisher {
    publisher: Publisher<ipc::Service, [f32], WeightsHeader>,
    notifier: Notifier<ipc::Service>,
    published: u64,
}

impl WeightsPublisher {
    /// A publisher on `flow` for buffers of up to `n_params` parameters.
    ///
    /// # Errors
    /// iceoryx2 refused the port.
    pub fn new(flow: &WeightsFlow, n_params: usize) -> Result<Self, IpcError> {
        let publisher = flow
            .samples
            .publisher_builder()
            .initial_max_slice_len(n_params)
            .create()
            .map_err(|e| IpcError::port("weights publisher")(&e))?;
        let notifier =
            flow.published.notifier_builder().create().map_err(|e| IpcError::port("weights notifier")(&e))?;
        Ok(WeightsPublisher { publisher, notifier, published: 0 })
    }

    /// Publish `params` (one copy into shared memory) with `header`, then
    /// notify the flow's event.
    ///
    /// # Errors
    /// Loaning, sending or notifying failed.
    pub fn publish(&mut self, header: WeightsHeader, params: &[f32]) -> Result<(), IpcError> {
        let mut sample =
            self.publisher.loan_slice_uninit(params.len()).map_err(|e| IpcError::port("loan a weights sample")(&e))?;
        *sample.user_header_mut() = header;
        sample.write_from_slice(params).send().map_err(|e| IpcError::port("send weights")(&e))?;
        self.notifier.notify().map_err(|e| IpcError::port("notify weights")(&e))?;
        self.published += 1;
        Ok(())
    }

    /// Deliver the latest weights to subscribers that joined since the last
    /// publish (cheap; call it now and then while not publishing).
    ///
    /// # Errors
    /// iceoryx2 could not update its connections.
    pub fn update_connections(&self) -> Result<(), IpcError> {
        self.publisher.update_connections().map_err(|e| IpcError::port("weights connections")(&e))
    }

    /// Weights published so far.
    pub fn published(&self) -> u64 {
        self.published
    }
}
