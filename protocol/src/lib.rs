//! The contract between the processes of a run: what every actor, learner and
//! launcher must agree on to talk to each other.
//!
//! - Identifiers: [`EnvId`] and [`AlgoId`], one-byte wire codes that parse
//!   from and print as the command-line spellings (`acrobot-v1`, `dqn`, ...).
//! - Messages, as `#[repr(C)]` zero-copy types with fixed iceoryx2 type
//!   names, never serialised: [`Transition`] (published in slices),
//!   [`EpisodeResult`], [`WeightsHeader`] (the user header of an `[f32]`
//!   weights sample), [`Control`], [`Credit`] (the learner's flow control of
//!   one actor) and [`Status`] (the learner's view of the run).
//! - [`spec`]: the [`RunSpec`] the learner publishes at start — the
//!   environment, the behaviour network, the policy, environments per actor —
//!   so an actor needs only the run id and its index.
//! - [`Services`]: the service names of a run, which carry its id.
//! - [`ipc`]: the run's own iceoryx2 configuration, and removing what it left.
//! - [`logging`]: `tracing` for every process, iceoryx2's logs included.
//! - [`recording`]: the `.tdat` file of recorded transitions, its writer
//!   and its damage-tolerant reader.
//! - [`check`]: what a receiver verifies before using a message, and the
//!   count of what it rejected.
//!
//! `protocol/README.md` gives every byte layout, so that a peer written in
//! another language can join a run.
//!
//! ```
//! use protocol::{AlgoId, EnvId};
//! assert_eq!("acrobot-v1".parse::<EnvId>().unwrap(), EnvId::AcrobotV1);
//! assert_eq!(AlgoId::TdA2c.to_string(), "td-a2c");
//! ```
#![deny(missing_docs)]

pub mod check;
pub mod control;
mod credit;
mod episode;
mod ids;
pub mod ipc;
pub mod logging;
pub mod recording;
mod services;
pub mod spec;
mod status;
mod transition;
mod weights;

pub use control::Control;
pub use credit::Credit;
pub use episode::EpisodeResult;
pub use ids::{AlgoId, EnvId, UnknownId};
pub use services::{InvalidRunId, Services};
pub use spec::RunSpec;
pub use status::Status;
pub use transition::{OBS_MAX, TERMINATED, TRUNCATED, Transition};
pub use weights::{WeightsHeader, unix_ns};
