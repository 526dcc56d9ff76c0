//! Logs of every binary of a run (launcher, learner, actor), iceoryx2's own included, through
//! `tracing`: the level comes from `RUST_LOG` (e.g. `RUST_LOG=debug`,
//! `RUST_LOG=iceoryx2_bb_loggers=warn`), else from `-v` (none: warnings,
//! `-v`: info, `-vv`: debug, `-vvv`: trace). Progress lines are not logs;
//! they go to stderr as they are.

#![deny(missing_docs)]

use iceoryx2::prelude::{LogLevel, set_log_level};
use tracing_subscriber::EnvFilter;

/// Install the `tracing` subscriber (stderr) for this process.
pub fn init(verbose: u8) {
    let default = match verbose {
        0 => "warn",
        1 => "info",
        2 => "debug",
        _ => "trace",
    };
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default));
    // iceoryx2 filters before forwarding: let through what tracing may want.
    set_log_level(match verbose {
        0 => LogLevel::Warn,
        1 => LogLevel::Info,
        2 => LogLevel::Debug,
        _ => LogLevel::Trace,
    });
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(ansi)
        .with_target(true)
        .try_init();
}
