//! The actor's weights client (Acme's `VariableClient`): between batches it
//! looks, without blocking, for weights newer than the ones it acts with,
//! checks them against its network, and copies them into its own buffer.

use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use protocol::WeightsHeader;
use protocol::check::{Rejection, Rejections, check_weights};
use protocol::ipc::{IpcError, WeightsFlow};

/// Keeps the latest valid weights the learner published.
pub struct WeightsClient {
    subscriber: Subscriber<ipc::Service, [f32], WeightsHeader>,
    layout_hash: u64,
    algo: u8,
    params: Vec<f32>,
    header: Option<WeightsHeader>,
    rejections: Rejections,
}

/// What [`WeightsClient::poll`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Poll {
    /// Nothing new.
    Unchanged,
    /// Newer weights were taken (their version).
    Updated(u64),
    /// Weights arrived but were refused, counted, and the old ones kept.
    Rejected(Rejection),
}

impl WeightsClient {
    /// A client for a network with this layout hash and `n_params`
    /// parameters, of algorithm `algo` (its wire code).
    ///
    /// # Errors
    /// iceoryx2 refused the port.
    pub fn new(flow: &WeightsFlow, layout_hash: u64, n_params: usize, algo: u8) -> Result<Self, IpcError> {
        let subscriber =
            flow.samples.subscriber_builder().create().map_err(|e| IpcError::port("weights subscriber")(&e))?;
        Ok(WeightsClient {
            subscriber,
            layout_hash,
            algo,
            params: vec![0.0; n_params],
            header: None,
            rejections: Rejections::default(),
        })
    }

    /// Take the newest weights that have arrived, if they are newer and valid.
    ///
    /// # Errors
    /// Receiving failed.
    pub fn poll(&mut self) -> Result<Poll, IpcError> {
        let mut outcome = Poll::Unchanged;
        while let Some(sample) = self.subscriber.receive().map_err(|e| IpcError::port("receive weights")(&e))? {
            let header = *sample.user_header();
            if self.header.is_some_and(|h| h.sequence >= header.sequence) {
                continue;
            }
            match check_weights(&header, sample.payload(), self.layout_hash, self.params.len(), self.algo) {
                Ok(()) => {
                    self.params.copy_from_slice(sample.payload());
                    self.header = Some(header);
                    outcome = Poll::Updated(header.version);
                }
                Err(why) => {
                    if self.rejections.record(why) {
                        tracing::warn!("refused weights from the learner ({why}); counting further ones silently");
                    }
                    outcome = Poll::Rejected(why);
                }
            }
        }
        Ok(outcome)
    }

    /// The weights acted with (zeros before the first valid ones).
    pub fn params(&self) -> &[f32] {
        &self.params
    }

    /// Header of the weights acted with, once any arrived.
    pub fn header(&self) -> Option<&WeightsHeader> {
        self.header.as_ref()
    }

    /// Sequence number of the weights acted with (0 before any).
    pub fn sequence(&self) -> u64 {
        self.header.map_or(0, |h| h.sequence)
    }

    /// Weights refused, by reason.
    pub fn rejections(&self) -> &Rejections {
        &self.rejections
    }
}
