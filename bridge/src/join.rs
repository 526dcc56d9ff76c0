//! How a remote host joins a run: it asks the learner's bridge (a zenoh
//! query on `rl/RUN/join`, or `rl/*/join` when it was not told the run id)
//! for seats for its actors, naming itself; the learner's bridge answers with
//! the run id, the first actor index of the host's range and the run spec.
//!
//! The learner's run has `actors` = local + remote indices; the remote ones
//! are `first..first + remote` ([`Seats`]). Hosts get contiguous ranges in
//! the order they join; a host that joins again under the same name (its
//! bridge restarted) gets the same range back, so its actors keep their
//! indices. A request for more seats than are free is refused with a message
//! saying how many are left.

use serde::{Deserialize, Serialize};
use std::ops::Range;

/// What a remote host asks for.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct JoinRequest {
    /// The host's name (unique among the run's hosts).
    pub host: String,
    /// How many actors it runs.
    pub actors: usize,
}

/// What the learner's bridge answers.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct JoinReply {
    /// The run id.
    pub run: String,
    /// The host's first actor index.
    pub first: usize,
    /// Its number of actors.
    pub count: usize,
    /// The run spec's bytes (`protocol::RunSpec`, 176 bytes).
    pub spec: Vec<u8>,
}

/// The remote actor indices of a run and which host holds which.
#[derive(Debug, Clone)]
pub struct Seats {
    remote: Range<usize>,
    hosts: Vec<(String, Range<usize>)>,
}

impl Seats {
    /// Seats `remote` (the run's remote actor indices), none taken.
    pub fn new(remote: Range<usize>) -> Seats {
        Seats { remote, hosts: Vec::new() }
    }

    /// The range of `host` for `actors` actors: the one it had, or the next
    /// free one.
    ///
    /// # Errors
    /// A message for the remote host: a second join under the same name with
    /// another count, zero actors, or more than are free.
    pub fn take(&mut self, host: &str, actors: usize) -> Result<Range<usize>, String> {
        if actors == 0 {
            return Err("a host joins with at least one actor".into());
        }
        if let Some((_, r)) = self.hosts.iter().find(|(h, _)| h == host) {
            if r.len() != actors {
                return Err(format!(
                    "host {host} already holds actor indices {}..{} ({} actors); join with --actors {} or under another --host",
                    r.start,
                    r.end,
                    r.len(),
                    r.len()
                ));
            }
            return Ok(r.clone());
        }
        let next = self.hosts.last().map_or(self.remote.start, |(_, r)| r.end);
        let free = self.remote.end - next;
        if actors > free {
            let taken: Vec<String> = self.hosts.iter().map(|(h, r)| format!("{h}: {}..{}", r.start, r.end)).collect();
            return Err(format!(
                "this run takes {} remote actors and {free} seats are free ({}); join with --actors {free} at most",
                self.remote.len(),
                if taken.is_empty() { "none taken".to_string() } else { taken.join(", ") }
            ));
        }
        let r = next..next + actors;
        self.hosts.push((host.to_string(), r.clone()));
        Ok(r)
    }

    /// The range `host` holds, if any.
    pub fn of(&self, host: &str) -> Option<Range<usize>> {
        self.hosts.iter().find(|(h, _)| h == host).map(|(_, r)| r.clone())
    }

    /// Every host that joined, with its actor indices, in joining order.
    pub fn hosts(&self) -> impl Iterator<Item = (&str, &Range<usize>)> {
        self.hosts.iter().map(|(h, r)| (h.as_str(), r))
    }

    /// Whether actor `i` is a remote one.
    pub fn is_remote(&self, i: usize) -> bool {
        self.remote.contains(&i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hosts_get_contiguous_ranges_and_keep_them() {
        let mut s = Seats::new(2..6);
        assert_eq!(s.take("a", 2), Ok(2..4));
        assert_eq!(s.take("b", 1), Ok(4..5));
        assert_eq!(s.take("a", 2), Ok(2..4), "a restarted host gets its range back");
        assert!(s.take("a", 3).unwrap_err().contains("already holds"));
        let e = s.take("c", 2).unwrap_err();
        assert!(e.contains("1 seats are free") && e.contains("a: 2..4"), "{e}");
        assert_eq!(s.take("c", 1), Ok(5..6));
        assert!(s.take("d", 1).is_err());
        assert!(s.take("e", 0).is_err());
        assert_eq!(s.of("b"), Some(4..5));
        let hosts: Vec<_> = s.hosts().map(|(h, r)| (h.to_string(), r.clone())).collect();
        assert_eq!(hosts, [("a".to_string(), 2..4), ("b".to_string(), 4..5), ("c".to_string(), 5..6)]);
        assert!(s.is_remote(5) && !s.is_remote(1));
    }
}
