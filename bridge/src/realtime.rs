//! Real-time scheduling for the threads a weights set crosses
//! (`bridge home|away --realtime PRIO`).
//!
//! A bridge relays; it computes nothing. On a host whose cores the actors
//! (or the learner) keep busy, each thread a weights set crosses waits for a
//! core to be handed over, and on its way there are four: the learner's
//! bridge's learner → link thread and zenoh's transmit thread (`tx-N`) on
//! one host, zenoh's receive threads (`rx-N`) and the remote bridge's link →
//! actors loop on the other. Under `SCHED_FIFO` each of those runs the
//! moment it wakes, ahead of every normal thread. Measured on 2 cores
//! (docs/performance.md, "Remote actors"): the remote weights' p50 came
//! 0.2–0.3 ms closer to the local one.
//!
//! Only those threads: with the whole process under `SCHED_FIFO` (its
//! transitions threads too) every batch preempted an actor the moment it
//! arrived, the batches crossed one by one instead of in frames, and the
//! remote transitions fell from 1.5 to 0.5 M/s. The threads of the other
//! direction keep the normal scheduler, and batch.
//!
//! The threads block (in a wait set, a channel or zenoh's runtime) whenever
//! there is nothing to carry, so they cannot starve the host; Linux keeps 5 %
//! of every second for normal threads in any case (`sched_rt_runtime_us`).
//! Setting the policy needs root, `CAP_SYS_NICE`, or an `RLIMIT_RTPRIO` of at
//! least the priority (systemd's `LimitRTPRIO=`, as `deploy/rl-bridge.service`
//! sets it); [`Realtime::new`] finds out at start, so a refusal is an error
//! before the bridge carries anything, never a silent fallback.

/// Why `--realtime` cannot be honoured.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RealtimeError {
    /// Outside `SCHED_FIFO`'s priorities.
    #[error("--realtime {0}: a SCHED_FIFO priority is 1-99 (10 is plenty: it only has to be above the normal threads)")]
    Range(u32),
    /// The kernel refused.
    #[error(
        "--realtime {priority}: the kernel refused SCHED_FIFO ({reason}); it needs root, CAP_SYS_NICE, or an RLIMIT_RTPRIO of at least {priority} (systemd: LimitRTPRIO={priority}; a shell: ulimit -r {priority})"
    )]
    Refused {
        /// The priority asked for.
        priority: u32,
        /// The kernel's answer.
        reason: String,
    },
}

/// Which of zenoh's thread pools carries a host's share of the weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pool {
    /// The learner's host sends them: zenoh's transmit threads.
    Transmit,
    /// A remote host receives them: zenoh's receive threads.
    Receive,
}

impl Pool {
    /// The prefix of the pool's thread names (zenoh names them `tx-0`, `rx-1`, …).
    fn prefix(self) -> &'static str {
        match self {
            Pool::Transmit => "tx-",
            Pool::Receive => "rx-",
        }
    }
}

/// A `SCHED_FIFO` priority the kernel lets this process use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Realtime {
    priority: u32,
}

impl Realtime {
    /// `priority`, checked against the range and tried on a short-lived
    /// thread (so no thread of the bridge changes yet).
    ///
    /// # Errors
    /// Out of range, or the kernel refused it.
    pub fn new(priority: u32) -> Result<Realtime, RealtimeError> {
        if !(1..=99).contains(&priority) {
            return Err(RealtimeError::Range(priority));
        }
        let rt = Realtime { priority };
        let tried = std::thread::Builder::new()
            .name("realtime-check".into())
            .spawn(move || rt.set(0))
            .map_err(|e| RealtimeError::Refused { priority, reason: format!("cannot start a thread: {e}") })?
            .join()
            .unwrap_or_else(|_| Err("the check panicked".into()));
        tried.map(|()| rt).map_err(|reason| RealtimeError::Refused { priority, reason })
    }

    /// The priority.
    pub fn priority(self) -> u32 {
        self.priority
    }

    /// Put the calling thread, and every thread of `pool` that exists now,
    /// under `SCHED_FIFO`. Idempotent, and cheap (a look at `/proc/self/task`):
    /// call it again later, as zenoh starts its pools' threads when it first
    /// needs them. Returns how many threads are now real-time; a thread that
    /// ended meanwhile is skipped.
    pub fn raise(self, pool: Pool) -> usize {
        let mut raised = usize::from(self.set(0).is_ok());
        let Ok(tasks) = std::fs::read_dir("/proc/self/task") else { return raised };
        for task in tasks.flatten() {
            let comm = std::fs::read_to_string(task.path().join("comm")).unwrap_or_default();
            if !comm.starts_with(pool.prefix()) {
                continue;
            }
            if let Some(tid) = task.file_name().to_str().and_then(|t| t.parse::<libc::pid_t>().ok())
                && self.set(tid).is_ok()
            {
                raised += 1;
            }
        }
        raised
    }

    /// Raise the calling thread and `pool` now, and (by
    /// [`Raised::again`]) the pool's threads zenoh starts later.
    pub fn keep(self, pool: Pool) -> Raised {
        let mut r = Raised { rt: self, pool, threads: 0 };
        r.again();
        r
    }

    /// `SCHED_FIFO` at this priority for thread `tid` (0: the caller).
    fn set(self, tid: libc::pid_t) -> Result<(), String> {
        let param = libc::sched_param { sched_priority: self.priority as libc::c_int };
        // SAFETY: sched_setscheduler reads `param` and touches no other memory of ours.
        if unsafe { libc::sched_setscheduler(tid, libc::SCHED_FIFO, &param) } == 0 {
            Ok(())
        } else {
            Err(std::io::Error::last_os_error().to_string())
        }
    }
}

/// The threads of one direction kept under `SCHED_FIFO` ([`Realtime::keep`]).
#[derive(Debug)]
pub struct Raised {
    rt: Realtime,
    pool: Pool,
    threads: usize,
}

impl Raised {
    /// Raise the calling thread and the pool's threads again (call it now
    /// and then: zenoh starts its transmit thread with the first link); logs
    /// when more threads are real-time than before.
    pub fn again(&mut self) {
        let n = self.rt.raise(self.pool);
        if n > self.threads {
            tracing::info!(threads = n, priority = self.rt.priority, pool = ?self.pool, "the weights' threads run under SCHED_FIFO");
        }
        self.threads = self.threads.max(n);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_priority_outside_1_to_99_is_refused_by_name() {
        assert_eq!(Realtime::new(0), Err(RealtimeError::Range(0)));
        assert_eq!(Realtime::new(100), Err(RealtimeError::Range(100)));
        assert!(RealtimeError::Range(0).to_string().contains("1-99"));
    }

    /// Root (as CI runs) may; anyone else without CAP_SYS_NICE or an
    /// RLIMIT_RTPRIO may not, and is told what would allow it.
    #[test]
    fn the_kernel_decides_and_a_raised_thread_is_fifo() {
        match Realtime::new(5) {
            Ok(rt) => {
                let t = std::thread::spawn(move || {
                    let n = rt.raise(Pool::Transmit);
                    // SAFETY: sched_getscheduler takes a tid and touches no memory.
                    (n, unsafe { libc::sched_getscheduler(0) })
                });
                let (n, policy) = t.join().expect("the thread ran");
                assert!(n >= 1, "the calling thread at least");
                assert_eq!(policy, libc::SCHED_FIFO);
                // SAFETY: as above.
                assert_ne!(unsafe { libc::sched_getscheduler(0) }, libc::SCHED_FIFO, "the test's thread is untouched");
            }
            Err(e) => {
                let why = e.to_string();
                assert!(why.contains("CAP_SYS_NICE") && why.contains("LimitRTPRIO=5"), "{why}");
            }
        }
    }
}
