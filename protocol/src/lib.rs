//! The contract between the processes of a run: what every actor, learner and
//! launcher must agree on to talk to each other.
//!
//! - Identifiers: [`AlgoId`], one-byte wire codes that parse from and print
//!   as the command-line spellings (`dqn`, `td-a2c`, ...). Environments go
//!   by their names (`acrobot-v1`), as strings.
//! - Messages, as `#[repr(C)]` zero-copy types with fixed iceoryx2 type
//!   names, never serialised: transitions (a [`TransitionHeader`] and the
//!   observations, published as slices of [`TransitionWord`]s, viewed as
//!   [`TransitionRef`]s through [`Batch`]),
//!   [`EpisodeResult`], [`WeightsHeader`] (the user header of an `[f32]`
//!   weights sample), [`Control`], [`Credit`] (the learner's flow control of
//!   one actor) and [`Status`] (the learner's view of the run).
//! - [`spec`]: the [`RunSpec`] the learner publishes at start — the
//!   environment, the behaviour network, the policy, environments per actor —
//!   so an actor needs only the run id and its index.
//! - [`Services`]: the service names of a run, which carry its id.
//! - [`ipc`]: the run's own iceoryx2 configuration, and removing what it left.
//! - [`recording`]: the `.tdat` file of recorded transitions, its writer
//!   and its damage-tolerant reader.
//! - [`framed`]: the frame (magic, length, CRC32, body) of every file
//!   written, and the atomic whole-file writer.
//! - [`check`]: what a receiver verifies before using a message, and the
//!   count of what it rejected.
//!
//! `protocol/README.md` gives every byte layout, so that a peer written in
//! another language can join a run.
//!
//! ```
//! use protocol::AlgoId;
//! assert_eq!("td-a2c".parse::<AlgoId>().unwrap(), AlgoId::TdA2c);
//! assert_eq!(AlgoId::TdA2c.code(), 7);
//! ```
#![deny(missing_docs)]

pub mod check;
pub mod control;
mod credit;
mod episode;
pub mod framed;
mod ids;
pub mod ipc;
pub mod recording;
mod services;
pub mod spec;
mod status;
mod transition;
mod weights;

pub use control::Control;
pub use credit::Credit;
pub use episode::EpisodeResult;
pub use ids::{AlgoId, UnknownId};
pub use services::{InvalidRunId, Services};
pub use spec::RunSpec;
pub use status::{Silence, Status};
pub use transition::{
    ACTIONS_MAX, Batch, BatchLengthError, HEADER_WORDS, OBS_MAX, OwnedTransition, TERMINATED, TRUNCATED,
    TransitionHeader, TransitionRef, TransitionWord, stride_words, write_transition,
};
pub use weights::{WeightsHeader, unix_ns};
