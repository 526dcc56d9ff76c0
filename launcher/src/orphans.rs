//! No child outlives the launcher that started it: every process the
//! launcher starts (a run's learner and actors, the runs of `launcher
//! experiment` and `launcher bench`) gets SIGHUP as its parent-death signal,
//! set between fork and exec with `prctl(PR_SET_PDEATHSIG)`. So a launcher
//! killed with SIGKILL (the OOM killer, a job's time limit), which it
//! cannot act on, still ends what it started: a learner ends as on Ctrl-C
//! (`learner::shutdown`: summary, checkpoint and `--save` written), an actor
//! or a child launcher at once, whose own children then get the same.
//!
//! The kernel sends the signal when the *thread* that started the child
//! ends: a child is started from a thread that outlives it (the
//! supervisor's one runtime thread, or the thread that waits for it).

use std::os::unix::process::CommandExt;

/// Make `command`'s process get SIGHUP when this thread ends; a process
/// whose launcher is already gone by the time it starts is not run.
pub fn end_with_this_thread(command: &mut std::process::Command) -> &mut std::process::Command {
    let launcher = std::process::id();
    // SAFETY: the closure runs in the child between fork and exec, and calls
    // only prctl(2), getppid(2) and raise(3), which are async-signal-safe;
    // it allocates nothing.
    unsafe {
        command.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGHUP as libc::c_ulong) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The launcher died before the line above: nothing will signal.
            if u32::try_from(libc::getppid()).ok() != Some(launcher) {
                libc::raise(libc::SIGHUP);
            }
            Ok(())
        })
    }
}
