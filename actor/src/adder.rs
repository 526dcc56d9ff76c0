//! The actor's adder (Acme's term): collects the transitions the actor's
//! environments produce into batches and publishes each full batch as one
//! `[TransitionWord]` sample (`protocol::transition`'s layout, the run's
//! observation size), then wakes the learner. The batch buffer is allocated
//! once; adding a transition writes it in place.
//!
//! Delivery is lossless (iceoryx2's `RetryUntilDelivered`); the learner's
//! credit keeps the queue from filling. With a recording attached, each
//! batch is also appended to it, as one chunk, before it is published.

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use protocol::ipc::{IpcError, TransitionFlow};
use protocol::recording::{RecordingError, RecordingWriter};
use protocol::{TransitionHeader, TransitionWord, stride_words, write_transition};

/// Batches and publishes transitions.
pub struct TransitionPublisher {
    publisher: Publisher<ipc::Service, [TransitionWord], ()>,
    notifier: Notifier<ipc::Service>,
    /// Whole transitions of `stride` words each.
    batch: Vec<TransitionWord>,
    stride: usize,
    batch_size: usize,
    published: u64,
    recording: Option<RecordingWriter>,
}

/// Why a batch could not be handed on.
#[derive(Debug, thiserror::Error)]
pub enum AdderError {
    /// Publishing failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// Writing the recording failed.
    #[error(transparent)]
    Recording(#[from] RecordingError),
}

impl TransitionPublisher {
    /// A publisher on `flow` sending batches of `batch_size` transitions of
    /// `obs_dim` observations.
    ///
    /// # Errors
    /// iceoryx2 refused a port.
    pub fn new(flow: &TransitionFlow, batch_size: usize, obs_dim: usize) -> Result<Self, IpcError> {
        let (batch_size, stride) = (batch_size.max(1), stride_words(obs_dim));
        let publisher = flow
            .samples
            .publisher_builder()
            .initial_max_slice_len(batch_size * stride)
            .create()
            .map_err(|e| IpcError::port("transitions publisher")(&e))?;
        let notifier =
            flow.wakeup.notifier_builder().create().map_err(|e| IpcError::port("transitions notifier")(&e))?;
        Ok(TransitionPublisher {
            publisher,
            notifier,
            batch: Vec::with_capacity(batch_size * stride),
            stride,
            batch_size,
            published: 0,
            recording: None,
        })
    }

    /// Also append every batch to `recording`.
    pub fn record_to(&mut self, recording: RecordingWriter) {
        self.recording = Some(recording);
    }

    /// The recording, if any (to sync it at the end).
    pub fn recording(&self) -> Option<&RecordingWriter> {
        self.recording.as_ref()
    }

    /// Add one transition (`obs` and `next_obs` of the run's observation
    /// size; `header.obs_len` is set from it); publishes when the batch is full.
    ///
    /// # Errors
    /// Sending failed.
    ///
    /// # Panics
    /// If `obs` or `next_obs` is not of the size the publisher was made for.
    pub fn add(&mut self, header: &TransitionHeader, obs: &[f32], next_obs: &[f32]) -> Result<(), AdderError> {
        let start = self.batch.len();
        self.batch.resize(start + self.stride, TransitionWord::default());
        write_transition(&mut self.batch[start..], header, obs, next_obs);
        if self.batch.len() >= self.batch_size * self.stride { self.flush() } else { Ok(()) }
    }

    /// Publish whatever is batched (nothing if empty; recorded first, if
    /// recording) and wake the learner.
    ///
    /// # Errors
    /// Sending failed.
    pub fn flush(&mut self) -> Result<(), AdderError> {
        if self.batch.is_empty() {
            return Ok(());
        }
        if let Some(r) = &mut self.recording {
            r.append(&self.batch)?;
        }
        let sample = self
            .publisher
            .loan_slice_uninit(self.batch.len())
            .map_err(|e| IpcError::port("loan a transitions sample")(&e))?
            .write_from_slice(&self.batch);
        sample.send().map_err(|e| IpcError::port("send transitions")(&e))?;
        self.notifier.notify().map_err(|e| IpcError::port("notify the learner")(&e))?;
        self.published += (self.batch.len() / self.stride) as u64;
        self.batch.clear();
        Ok(())
    }

    /// Transitions published so far.
    pub fn published(&self) -> u64 {
        self.published
    }
}
