//! The bridge: carries one run's iceoryx2 services between a host and zenoh,
//! so that actors on other hosts take part in a run while every process still
//! speaks only iceoryx2 on its own host.
//!
//! ```text
//!  learner's host                                   remote host
//!  learner ─ iceoryx2 ─ home bridge ══ zenoh/TLS ══ away bridge ─ iceoryx2 ─ actors
//!   weights, credit/I, control, status, (spec) ──────────▶ (weights once per host)
//!   ◀──────────────────────── transitions/I batches (lossless), episodes
//! ```
//!
//! - [`home`]: the learner's host (listens; answers joins; the remote indices).
//! - [`away`]: a remote host (connects; joins; plays the learner locally).
//! - [`join`]: how a remote host gets its actor indices.
//! - [`frame`], [`keys`]: what crosses the link, under which key expressions.
//! - [`link`]: the zenoh session, mutual TLS always.
//! - [`plain`]: messages as bytes.
//! - [`realtime`]: `SCHED_FIFO` for the threads the weights cross (`--realtime`).
//! - [`signals`]: stopping in order.
//!
//! `protocol/README.md` ("Actors on other hosts") describes it for users.

pub mod away;
pub mod frame;
pub mod home;
pub mod join;
pub mod keys;
pub mod link;
pub mod plain;
pub mod realtime;
pub mod signals;

/// Why a bridge could not run.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// A wrong combination of options.
    #[error("{0}")]
    Usage(String),
    /// The run's iceoryx2 space.
    #[error(transparent)]
    Ipc(#[from] protocol::ipc::IpcError),
    /// The link's configuration or session.
    #[error(transparent)]
    Link(#[from] link::LinkError),
    /// zenoh failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// iceoryx2 refused a port or an operation.
    #[error("{what}: {reason}")]
    Port {
        /// What was being done.
        what: &'static str,
        /// iceoryx2's reason.
        reason: String,
    },
    /// The run spec is missing or invalid.
    #[error("run spec: {0}")]
    Spec(String),
    /// Joining failed.
    #[error("join: {0}")]
    Join(String),
    /// The learner's host went silent.
    #[error("nothing from the learner's host for {0:?}: the link is down or the run is gone")]
    Silent(std::time::Duration),
}
