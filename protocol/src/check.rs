//! What a receiver checks before it uses a message, and the count of what it
//! rejected. A peer can send anything; nothing it sends may crash the
//! receiver or be trained on unchecked.

use crate::transition::{OBS_MAX, TransitionHeader, TransitionRef};
use crate::weights::WeightsHeader;

/// Why a message was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, thiserror::Error)]
pub enum Rejection {
    /// A NaN or an infinity in an observation or the reward.
    #[error("non-finite value")]
    NonFinite,
    /// The action is not one of the environment's.
    #[error("action out of range")]
    ActionOutOfRange,
    /// The observation length is not the environment's.
    #[error("wrong observation size")]
    ObsSize,
    /// The weights were made for another network.
    #[error("wrong layout hash")]
    LayoutHash,
    /// The weights' parameter count is not the network's (or not the payload's length).
    #[error("wrong parameter count")]
    ParamCount,
    /// The weights come from another algorithm.
    #[error("wrong algorithm")]
    Algorithm,
    /// A transition names another actor than the flow it came on, or an
    /// environment index the actor does not have.
    #[error("wrong actor or environment index")]
    Origin,
    /// A transitions batch is not a whole number of the run's transitions
    /// (a peer with another observation size or layout version).
    #[error("batch length not a whole number of transitions")]
    BatchLength,
}

impl Rejection {
    /// Every reason, in a fixed order (the index of [`Rejections`]' counters).
    pub const ALL: [Rejection; 8] = [
        Rejection::NonFinite,
        Rejection::ActionOutOfRange,
        Rejection::ObsSize,
        Rejection::LayoutHash,
        Rejection::ParamCount,
        Rejection::Algorithm,
        Rejection::Origin,
        Rejection::BatchLength,
    ];

    fn index(self) -> usize {
        Rejection::ALL.iter().position(|&r| r == self).unwrap_or(0)
    }
}

/// Check a received transition for an environment with `obs_dim`
/// observations and `n_actions` actions.
///
/// # Errors
/// The first problem found.
pub fn check_transition(t: &TransitionRef<'_>, obs_dim: usize, n_actions: usize) -> Result<(), Rejection> {
    if usize::from(t.obs_len) != obs_dim || t.obs.len() != obs_dim || obs_dim > OBS_MAX {
        return Err(Rejection::ObsSize);
    }
    if t.action as usize >= n_actions {
        return Err(Rejection::ActionOutOfRange);
    }
    let finite = t.obs.iter().chain(t.next_obs).all(|v| v.is_finite()) && t.reward.is_finite();
    if !finite {
        return Err(Rejection::NonFinite);
    }
    Ok(())
}

/// Check that a transition that came on actor `actor`'s flow says so, and
/// names one of its `envs` environments.
///
/// # Errors
/// [`Rejection::Origin`].
pub fn check_origin(t: &TransitionHeader, actor: usize, envs: usize) -> Result<(), Rejection> {
    if usize::from(t.actor) == actor && usize::from(t.env) < envs { Ok(()) } else { Err(Rejection::Origin) }
}

/// The number of environments of one actor, as a recording shows it, and
/// the origin check that follows from it.
///
/// A recording's header names its actor but not how many environments the
/// actor stepped. An actor steps its K environments in rounds (environment
/// 0, 1, …, K − 1, then 0 again), so a recording read from its start
/// begins with one record of each environment in order: the first round,
/// the longest prefix whose `env` is its own position. K is its length. Until
/// the round closes every record of it is accepted; after, a record naming
/// environment K or beyond is [`Rejection::Origin`], as is one naming
/// another actor. A recording whose start (or first round) was lost to
/// damage has no known K: only its actor is checked ([`EnvCount::lost`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EnvCount {
    actor: usize,
    state: Round,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Round {
    /// The first round so far: this many environments, in order.
    Open(usize),
    /// The first round ended: the actor had this many environments.
    Closed(usize),
    /// The first round was not seen whole.
    Unknown,
}

impl EnvCount {
    /// The check of a recording of actor `actor`, read from its start.
    pub fn new(actor: u16) -> Self {
        EnvCount { actor: usize::from(actor), state: Round::Open(0) }
    }

    /// Records were lost (a skipped chunk): if the first round was still
    /// open, K can no longer be known.
    pub fn lost(&mut self) {
        if let Round::Open(_) = self.state {
            self.state = Round::Unknown;
        }
    }

    /// The actor's environments, once known (the first round ended).
    pub fn envs(&self) -> Option<usize> {
        match self.state {
            Round::Closed(k) => Some(k),
            Round::Open(_) | Round::Unknown => None,
        }
    }

    /// The environments seen in the first round so far, or its length once
    /// ended; `None` if it was lost.
    pub fn seen(&self) -> Option<usize> {
        match self.state {
            Round::Open(k) | Round::Closed(k) => Some(k),
            Round::Unknown => None,
        }
    }

    /// Check the next record read.
    ///
    /// # Errors
    /// [`Rejection::Origin`]: another actor, or an environment the actor
    /// does not have.
    pub fn check(&mut self, t: &TransitionHeader) -> Result<(), Rejection> {
        if usize::from(t.actor) != self.actor {
            return Err(Rejection::Origin);
        }
        let env = usize::from(t.env);
        match self.state {
            Round::Open(k) if env == k => {
                self.state = Round::Open(k + 1);
                Ok(())
            }
            Round::Open(k) => {
                self.state = Round::Closed(k);
                check_origin(t, self.actor, k)
            }
            Round::Closed(k) => check_origin(t, self.actor, k),
            Round::Unknown => Ok(()),
        }
    }
}

/// Check a received weights sample against the network the receiver runs.
///
/// # Errors
/// The first problem found.
pub fn check_weights(
    header: &WeightsHeader,
    payload: &[f32],
    layout_hash: u64,
    n_params: usize,
    algo: u8,
) -> Result<(), Rejection> {
    if header.algo != algo {
        return Err(Rejection::Algorithm);
    }
    if header.layout_hash != layout_hash {
        return Err(Rejection::LayoutHash);
    }
    if header.n_params as usize != n_params || payload.len() != n_params {
        return Err(Rejection::ParamCount);
    }
    if !payload.iter().all(|v| v.is_finite()) || !header.epsilon.is_finite() || !header.tau.is_finite() {
        return Err(Rejection::NonFinite);
    }
    Ok(())
}

/// Counts of rejected messages by reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Rejections {
    counts: [u64; Rejection::ALL.len()],
}

impl Rejections {
    /// Count one; `true` the first time this reason is seen (log it then, once).
    pub fn record(&mut self, why: Rejection) -> bool {
        let c = &mut self.counts[why.index()];
        *c += 1;
        *c == 1
    }

    /// Messages rejected for this reason.
    pub fn count(&self, why: Rejection) -> u64 {
        self.counts[why.index()]
    }

    /// Messages rejected in all.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::transition::{Batch, OwnedTransition, TransitionWord};

    fn good() -> OwnedTransition {
        OwnedTransition::zeros(TransitionHeader { action: 2, reward: -1.0, ..Default::default() }, 6)
    }

    /// Check `t` as the learner does: through the words it is published as.
    fn check(t: &OwnedTransition, obs_dim: usize, n_actions: usize) -> Result<(), Rejection> {
        let mut words: Vec<TransitionWord> = Vec::new();
        t.append_to(&mut words);
        let batch = Batch::new(&words, t.obs.len()).map_err(|_| Rejection::BatchLength)?;
        batch.iter().try_for_each(|v| check_transition(&v, obs_dim, n_actions))
    }

    #[test]
    fn transitions_are_checked() {
        assert_eq!(check(&good(), 6, 3), Ok(()));
        let mut bad_action = good();
        bad_action.header.action = 3;
        assert_eq!(check(&bad_action, 6, 3), Err(Rejection::ActionOutOfRange));
        let short = OwnedTransition::zeros(good().header, 2);
        assert_eq!(check(&short, 6, 3), Err(Rejection::ObsSize));
        let mut nan = good();
        nan.next_obs[5] = f32::NAN;
        assert_eq!(check(&nan, 6, 3), Err(Rejection::NonFinite));
        let mut inf = good();
        inf.header.reward = f32::INFINITY;
        assert_eq!(check(&inf, 6, 3), Err(Rejection::NonFinite));
        let from = TransitionHeader { actor: 1, env: 3, ..good().header };
        assert_eq!(check_origin(&from, 1, 4), Ok(()));
        assert_eq!(check_origin(&from, 0, 4), Err(Rejection::Origin));
        assert_eq!(check_origin(&from, 1, 3), Err(Rejection::Origin));
    }

    #[test]
    fn an_obs_len_that_is_not_the_stride_is_refused() {
        // A peer that writes d = 6 in the header but sends 100-value strides
        // (or the reverse) is refused, whichever way round.
        let mut words = Vec::new();
        good().append_to(&mut words);
        words[3].bits = (words[3].bits & !0xffff) | 100; // obs_len, bytes 24..26
        let batch = Batch::new(&words, 6).unwrap();
        assert_eq!(batch.iter().map(|t| check_transition(&t, 6, 3)).collect::<Vec<_>>(), [Err(Rejection::ObsSize)]);
        let big = OwnedTransition::zeros(good().header, 100);
        assert_eq!(check(&big, 6, 3), Err(Rejection::ObsSize));
        // A batch of another length than a whole number of strides.
        let mut ragged = Vec::new();
        good().append_to(&mut ragged);
        ragged.pop();
        assert!(Batch::new(&ragged, 6).is_err());
    }

    fn from(actor: u16, env: u16) -> TransitionHeader {
        TransitionHeader { actor, env, ..good().header }
    }

    #[test]
    fn a_recordings_environments_are_its_first_round() {
        let mut c = EnvCount::new(2);
        for env in [0, 1, 2] {
            assert_eq!(c.check(&from(2, env)), Ok(()));
        }
        assert_eq!((c.envs(), c.seen()), (None, Some(3)));
        assert_eq!(c.check(&from(2, 0)), Ok(()));
        assert_eq!(c.envs(), Some(3));
        assert_eq!(c.check(&from(2, 2)), Ok(()));
        assert_eq!(c.check(&from(2, 3)), Err(Rejection::Origin));
        assert_eq!(c.check(&from(1, 0)), Err(Rejection::Origin));
        c.lost();
        assert_eq!(c.check(&from(2, 9)), Err(Rejection::Origin), "a known K stays known");
        // One environment: the round closes at the second record.
        let mut one = EnvCount::new(0);
        assert_eq!((one.check(&from(0, 0)), one.check(&from(0, 0)), one.envs()), (Ok(()), Ok(()), Some(1)));
        assert_eq!(one.check(&from(0, 1)), Err(Rejection::Origin));
        // A first round cut by damage: only the actor is checked.
        let mut cut = EnvCount::new(0);
        assert_eq!(cut.check(&from(0, 0)), Ok(()));
        cut.lost();
        assert_eq!((cut.check(&from(0, 7)), cut.envs(), cut.seen()), (Ok(()), None, None));
        assert_eq!(cut.check(&from(3, 0)), Err(Rejection::Origin));
    }

    #[test]
    fn weights_are_checked() {
        let h = WeightsHeader { version: 3, layout_hash: 77, n_params: 2, algo: 3, ..Default::default() };
        assert_eq!(check_weights(&h, &[0.5, 1.0], 77, 2, 3), Ok(()));
        assert_eq!(check_weights(&h, &[0.5, 1.0], 78, 2, 3), Err(Rejection::LayoutHash));
        assert_eq!(check_weights(&h, &[0.5], 77, 2, 3), Err(Rejection::ParamCount));
        assert_eq!(check_weights(&h, &[0.5, f32::NAN], 77, 2, 3), Err(Rejection::NonFinite));
        assert_eq!(check_weights(&h, &[0.5, 1.0], 77, 2, 4), Err(Rejection::Algorithm));
    }

    #[test]
    fn rejections_count_and_say_when_to_log() {
        let mut r = Rejections::default();
        assert!(r.record(Rejection::NonFinite));
        assert!(!r.record(Rejection::NonFinite));
        assert!(r.record(Rejection::LayoutHash));
        assert_eq!((r.count(Rejection::NonFinite), r.total()), (2, 3));
    }
}
