//! A stop request by signal: the binaries call [`install`] once, and the
//! training loops check [`requested`] after every episode (and every pass of
//! the distributed loop, and every update when learning from recordings), so
//! SIGINT or SIGTERM ends a run cleanly: the
//! summary line is written and actors are told to stop. A second signal
//! falls back to the default action and ends the process at once.
//!
//! SIGHUP is the same request, from a launcher that died: the launcher
//! starts its children with it as their parent-death signal, so a launcher
//! killed with SIGKILL (which it cannot act on) still has its learner write
//! its summary, checkpoint and `--save`. The learner's stderr was the dead
//! launcher's pipe, where a write would fail (and `eprintln!` panic), so the
//! handler first points stderr at `/dev/null`. A further SIGHUP changes
//! nothing (the kernel sends one each time it passes the orphan on, once per
//! thread the launcher had).

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// `/dev/null`, opened by [`install`], for SIGHUP's handler (-1: not open).
static DEV_NULL: AtomicI32 = AtomicI32::new(-1);

extern "C" fn on_signal(signal: libc::c_int) {
    REQUESTED.store(true, Ordering::Relaxed);
    if signal == libc::SIGHUP {
        let null = DEV_NULL.load(Ordering::Relaxed);
        if null >= 0 {
            // SAFETY: dup2(2) is async-signal-safe; both descriptors are ours.
            unsafe { libc::dup2(null, libc::STDERR_FILENO) };
        }
        // Not a second request: a parent-death signal comes once for each
        // thread of the dead launcher the child is passed on to.
        return;
    }
    // SAFETY: restoring the default disposition is async-signal-safe.
    unsafe {
        libc::signal(signal, libc::SIG_DFL);
    }
}

/// Catch SIGINT, SIGTERM and SIGHUP as stop requests (Unix).
pub fn install() {
    // SAFETY: open(2) of a constant path; the descriptor is kept for the
    // process's life. The handler only stores to atomics, duplicates a
    // descriptor and resets its own disposition, all async-signal-safe.
    unsafe {
        let null = libc::open(c"/dev/null".as_ptr(), libc::O_WRONLY | libc::O_CLOEXEC);
        DEV_NULL.store(null, Ordering::Relaxed);
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGHUP, on_signal as *const () as libc::sighandler_t);
    }
}

/// A stop was requested.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}
