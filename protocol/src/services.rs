//! Service names and settings of a run. Every name carries the run id, so
//! two runs on one machine never see each other's messages.

/// The iceoryx2 service names of one run (`rl/<run>/<flow>`); each names a
/// publish-subscribe service and an event service of the same name, which
/// wakes the receivers.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Services {
    /// Actors → learner: transition batches, `[TransitionWord]` slices.
    pub transitions: String,
    /// Actors → learner: `EpisodeResult`s.
    pub episodes: String,
    /// Learner → actors: `[f32]` weights with a `WeightsHeader`.
    pub weights: String,
    /// Learner → actors: the `RunSpec` (what to build to act in the run).
    pub spec: String,
    /// Learner/launcher ↔ actors: `Control`.
    pub control: String,
    /// Learner → anyone watching: `Status`.
    pub status: String,
    /// Learner → the launcher (and anyone watching): `[Silence]`, one per actor.
    pub silence: String,
    /// Learner → actor `i`: `Credit`, as `rl/<run>/credit/<i>`; its event
    /// service wakes the actor (for credit, weights in lockstep, and stop).
    pub credit: String,
}

/// Why a run id was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid run id '{0}': use 1 to 32 characters from a-z, 0-9, '-' and '_'")]
pub struct InvalidRunId(pub String);

impl Services {
    /// The names for run `run`.
    ///
    /// # Errors
    /// A run id that is empty, longer than 32 characters, or has characters
    /// outside `[a-z0-9_-]`.
    pub fn for_run(run: &str) -> Result<Self, InvalidRunId> {
        let ok = !run.is_empty()
            && run.len() <= 32
            && run.bytes().all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-' || b == b'_');
        if !ok {
            return Err(InvalidRunId(run.to_string()));
        }
        let name = |flow: &str| format!("rl/{run}/{flow}");
        Ok(Services {
            transitions: name("transitions"),
            episodes: name("episodes"),
            weights: name("weights"),
            spec: name("spec"),
            control: name("control"),
            status: name("status"),
            silence: name("silence"),
            credit: name("credit"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_carry_the_run_id() {
        let s = Services::for_run("run-7").unwrap();
        assert_eq!(s.transitions, "rl/run-7/transitions");
        assert_eq!(s.spec, "rl/run-7/spec");
        assert_ne!(Services::for_run("run-8").unwrap().weights, s.weights);
        assert!(Services::for_run("").is_err());
        assert!(Services::for_run("a/b").is_err());
        assert!(Services::for_run(&"x".repeat(33)).is_err());
    }
}
