//! Which actors the learner is waiting on, and for how long: the
//! [`Silence`] it publishes beside its status, so that the launcher can
//! tell a hung actor (an env whose step never returns, a process stopped
//! or stuck in the kernel) from one the learner holds back.
//!
//! An actor is *silent* while it could step and nothing of it arrives: its
//! grant covers a step of all its environments, and the learner takes
//! nothing from it. Its clock starts when it becomes able to step or when
//! the learner last took a batch from it, whichever is later, and reads 0
//! while it cannot step — it waits for credit, or for a lockstep round's
//! weights — so a learner slower than its actors never makes one look hung.
//! A learner busy elsewhere (an evaluation, a checkpoint) neither looks nor
//! publishes meanwhile: a watcher's latest value is then older, never
//! larger.
//!
//! An actor batches what it steps and publishes a batch when it is full or
//! when its grant runs out, so a healthy actor is silent for at most the
//! time it takes to step one batch (`RunSpec::batch` transitions; a slow
//! environment with a large `--max-ahead` can make that long).

use protocol::Silence;
use std::time::{Duration, Instant};

/// The silence of every actor of a run.
#[derive(Debug, Clone)]
pub struct SilenceClock {
    /// Transitions taken from each actor when it was last looked at.
    heard: Vec<u64>,
    /// Since when each actor has been silent; `None` while it cannot step.
    since: Vec<Option<Instant>>,
}

impl SilenceClock {
    /// The clock of `actors` actors, none looked at yet.
    pub fn new(actors: usize) -> Self {
        SilenceClock { heard: vec![0; actors], since: vec![None; actors] }
    }

    /// Look at actor `actor` at `now`: `consumed` transitions have been taken
    /// from it so far, and `able` says whether it could step.
    pub fn look(&mut self, actor: usize, consumed: u64, able: bool, now: Instant) {
        let (Some(heard), Some(since)) = (self.heard.get_mut(actor), self.since.get_mut(actor)) else { return };
        if !able {
            *since = None;
        } else if consumed != *heard || since.is_none() {
            *since = Some(now);
        }
        *heard = consumed;
    }

    /// How long actor `actor` has been silent at `now` (zero while it cannot step).
    pub fn silent_for(&self, actor: usize, now: Instant) -> Duration {
        self.since.get(actor).copied().flatten().map_or(Duration::ZERO, |s| now.saturating_duration_since(s))
    }

    /// Every actor's silence at `now`, in index order, into `out` (cleared first).
    pub fn write(&self, now: Instant, out: &mut Vec<Silence>) {
        out.clear();
        out.extend((0..self.since.len()).map(|i| Silence { ms: self.silent_for(i, now).as_millis() as u64 }));
    }
}

/// Whether an actor of `envs` environments, granted `granted` transitions
/// in all, of which `consumed` were taken, could step: its grant covers a
/// step of all its environments (what an actor waits for, asynchronous or
/// in lockstep).
pub fn can_step(granted: u64, consumed: u64, envs: u64) -> bool {
    granted >= consumed + envs.max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn silence_counts_from_the_last_arrival_while_the_actor_could_step() {
        let t0 = Instant::now();
        let at = |ms| t0 + Duration::from_millis(ms);
        let mut clock = SilenceClock::new(2);
        // Nothing looked at: no one is silent.
        assert_eq!(clock.silent_for(0, at(5_000)), Duration::ZERO);
        clock.look(0, 0, true, at(0));
        clock.look(1, 0, true, at(0));
        // Actor 0 sends at 1 s and 2 s; actor 1 never does.
        clock.look(0, 16, true, at(1_000));
        clock.look(1, 0, true, at(1_000));
        clock.look(0, 32, true, at(2_000));
        clock.look(1, 0, true, at(2_000));
        assert_eq!(clock.silent_for(0, at(2_500)), Duration::from_millis(500));
        assert_eq!(clock.silent_for(1, at(2_500)), Duration::from_millis(2_500));
        let mut out = Vec::new();
        clock.write(at(3_000), &mut out);
        assert_eq!(out, [Silence { ms: 1_000 }, Silence { ms: 3_000 }]);
        // Out of range: nothing, no panic.
        clock.look(7, 1, true, at(3_000));
        assert_eq!(clock.silent_for(7, at(3_000)), Duration::ZERO);
    }

    #[test]
    fn an_actor_held_back_is_never_silent_and_its_clock_restarts_when_let_go() {
        let t0 = Instant::now();
        let at = |ms| t0 + Duration::from_millis(ms);
        let mut clock = SilenceClock::new(1);
        clock.look(0, 0, true, at(0));
        // It waits for credit (or a lockstep round) from 1 s to 60 s.
        clock.look(0, 8, false, at(1_000));
        clock.look(0, 8, false, at(60_000));
        assert_eq!(clock.silent_for(0, at(60_000)), Duration::ZERO);
        // Granted more at 60 s: silent from then, not from its last batch.
        clock.look(0, 8, true, at(60_000));
        clock.look(0, 8, true, at(60_400));
        assert_eq!(clock.silent_for(0, at(60_500)), Duration::from_millis(500));
    }

    #[test]
    fn an_actor_can_step_while_its_grant_covers_all_its_environments() {
        assert!(can_step(40, 32, 8));
        assert!(!can_step(39, 32, 8));
        // A lockstep round fully taken: it waits for the next round's grant.
        assert!(!can_step(64, 64, 8));
        assert!(can_step(1, 0, 0));
    }
}
