//! SIGINT and SIGTERM end a bridge in order: the handler only sets a flag
//! that the bridge's loops look at between waits (every wait is bounded).

use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Install the handlers for SIGINT and SIGTERM (idempotent).
pub fn install() {
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
        libc::signal(libc::SIGINT, handler);
        libc::signal(libc::SIGTERM, handler);
    }
}

/// Whether a stop was asked for (a signal, or [`request`]).
pub fn requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// Ask every loop of this process to stop.
pub fn request() {
    STOP.store(true, Ordering::SeqCst);
}
