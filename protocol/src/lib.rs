//! The contract between the processes of a run: what every actor, learner and
//! launcher must agree on to talk to each other.
//!
//! Today this crate holds the identifiers that name an environment and an
//! algorithm. They are `#[repr(u8)]` so that the zero-copy messages (transitions,
//! episode results, weights, control) added with the distributed runtime can
//! carry them as single bytes with a documented meaning, and they parse from and
//! print as the command-line spellings (`acrobot-v1`, `dqn`, ...).
//!
//! ```
//! use protocol::{AlgoId, EnvId};
//! assert_eq!("acrobot-v1".parse::<EnvId>().unwrap(), EnvId::AcrobotV1);
//! assert_eq!(AlgoId::TdA2c.to_string(), "td-a2c");
//! ```
#![deny(missing_docs)]

mod ids;

pub use ids::{AlgoId, EnvId, UnknownId};
