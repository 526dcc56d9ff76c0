//! The zenoh key expressions of one run. Every key starts with `rl/<run>/`,
//! so a bridge subscribes only to its own run's traffic; the frames' run tag
//! ([`crate::frame::RunTag`]) is the second check.
//!
//! | key | from → to | what |
//! |---|---|---|
//! | `rl/RUN/join` | queryable of the learner's bridge | a remote host asks for its actor indices |
//! | `rl/RUN/down/spec`, `…/weights`, `…/control`, `…/status` | learner's host → every remote host | latest values (weights once per host) |
//! | `rl/RUN/down/credit/I` | learner's host → the host of actor I | the learner's grants |
//! | `rl/RUN/down/ack/I` | learner's host → the host of actor I | batches of I it has (they are sent again until then) |
//! | `rl/RUN/up/transitions/I` | actor I's host → learner's host | batches, lossless |
//! | `rl/RUN/up/episodes` | remote hosts → learner's host | episode results |
//! | `rl/RUN/host/H` | liveliness token of remote host H | who is connected |

/// The key expressions of run `run` (a valid run id: `[a-z0-9_-]{1,32}`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    run: String,
}

impl Keys {
    /// The keys of `run`.
    pub fn new(run: &str) -> Keys {
        Keys { run: run.to_string() }
    }

    /// The learner's bridge answers joins here.
    pub fn join(&self) -> String {
        format!("rl/{}/join", self.run)
    }

    /// Any run's join (a remote host that was not told the run id).
    pub fn any_join() -> &'static str {
        "rl/*/join"
    }

    /// Everything from the learner's host.
    pub fn down_all(&self) -> String {
        format!("rl/{}/down/**", self.run)
    }

    /// One learner → actors flow (`spec`, `weights`, `control`, `status`).
    pub fn down(&self, flow: &str) -> String {
        format!("rl/{}/down/{flow}", self.run)
    }

    /// Actor `i`'s credit.
    pub fn credit(&self, i: usize) -> String {
        format!("rl/{}/down/credit/{i}", self.run)
    }

    /// The learner's host's acknowledgement of actor `i`'s batches.
    pub fn ack(&self, i: usize) -> String {
        format!("rl/{}/down/ack/{i}", self.run)
    }

    /// Everything from the remote hosts.
    pub fn up_all(&self) -> String {
        format!("rl/{}/up/**", self.run)
    }

    /// Actor `i`'s transitions.
    pub fn transitions(&self, i: usize) -> String {
        format!("rl/{}/up/transitions/{i}", self.run)
    }

    /// Episode results of the remote hosts.
    pub fn episodes(&self) -> String {
        format!("rl/{}/up/episodes", self.run)
    }

    /// Liveliness of remote host `host`.
    pub fn host(&self, host: &str) -> String {
        format!("rl/{}/host/{host}", self.run)
    }

    /// Liveliness of every remote host.
    pub fn hosts(&self) -> String {
        format!("rl/{}/host/*", self.run)
    }
}

/// Whether `host` can name a host in keys: 1–64 characters of `A-Z a-z 0-9 . _ -`.
pub fn valid_host(host: &str) -> bool {
    !host.is_empty()
        && host.len() <= 64
        && host.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'.' || b == b'_' || b == b'-')
}

/// This machine's host name if it can name a host in keys, else `host`.
pub fn hostname() -> String {
    let name = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default().trim().to_string();
    if valid_host(&name) { name } else { "host".to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_carry_the_run() {
        let k = Keys::new("r1-2");
        assert_eq!(k.credit(3), "rl/r1-2/down/credit/3");
        assert_eq!(k.transitions(0), "rl/r1-2/up/transitions/0");
        assert!(k.down_all().starts_with("rl/r1-2/"));
        assert_ne!(Keys::new("r1-3").join(), k.join());
        assert!(valid_host("node-2.lan"));
        assert!(!valid_host("a/b") && !valid_host("") && !valid_host("*"));
    }
}
