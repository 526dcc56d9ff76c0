//! A stop request by signal: the binaries call [`install`] once, and the
//! training loops check [`requested`] after every episode (and every pass of
//! the distributed loop, and every update when learning from recordings), so
//! SIGINT or SIGTERM ends a run cleanly: the
//! summary line is written and actors are told to stop. A second signal
//! falls back to the default action and ends the process at once.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(signal: libc::c_int) {
    REQUESTED.store(true, Ordering::Relaxed);
    // SAFETY: restoring the default disposition is async-signal-safe.
    unsafe {
        libc::signal(signal, libc::SIG_DFL);
    }
}

/// Catch SIGINT and SIGTERM as stop requests (Unix).
pub fn install() {
    // SAFETY: the handler only stores to an atomic and resets its own
    // disposition, both async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
}

/// A stop was requested.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}
