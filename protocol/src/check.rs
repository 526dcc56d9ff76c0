//! What a receiver checks before it uses a message, and the count of what it
//! rejected. A peer can send anything; nothing it sends may crash the
//! receiver or be trained on unchecked.

use crate::transition::{OBS_MAX, Transition};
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
}

impl Rejection {
    /// Every reason, in a fixed order (the index of [`Rejections`]' counters).
    pub const ALL: [Rejection; 7] = [
        Rejection::NonFinite,
        Rejection::ActionOutOfRange,
        Rejection::ObsSize,
        Rejection::LayoutHash,
        Rejection::ParamCount,
        Rejection::Algorithm,
        Rejection::Origin,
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
pub fn check_transition(t: &Transition, obs_dim: usize, n_actions: usize) -> Result<(), Rejection> {
    if usize::from(t.obs_len) != obs_dim || obs_dim > OBS_MAX {
        return Err(Rejection::ObsSize);
    }
    if t.action as usize >= n_actions {
        return Err(Rejection::ActionOutOfRange);
    }
    let finite = t.obs().iter().chain(t.next_obs()).all(|v| v.is_finite()) && t.reward.is_finite();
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
pub fn check_origin(t: &Transition, actor: usize, envs: usize) -> Result<(), Rejection> {
    if usize::from(t.actor) == actor && usize::from(t.env) < envs { Ok(()) } else { Err(Rejection::Origin) }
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

    fn good() -> Transition {
        Transition { obs_len: 6, action: 2, reward: -1.0, ..Default::default() }
    }

    #[test]
    fn transitions_are_checked() {
        assert_eq!(check_transition(&good(), 6, 3), Ok(()));
        assert_eq!(check_transition(&Transition { action: 3, ..good() }, 6, 3), Err(Rejection::ActionOutOfRange));
        assert_eq!(check_transition(&Transition { obs_len: 2, ..good() }, 6, 3), Err(Rejection::ObsSize));
        let mut nan = good();
        nan.next_obs[5] = f32::NAN;
        assert_eq!(check_transition(&nan, 6, 3), Err(Rejection::NonFinite));
        assert_eq!(check_transition(&Transition { reward: f32::INFINITY, ..good() }, 6, 3), Err(Rejection::NonFinite));
        let from = Transition { actor: 1, env: 3, ..good() };
        assert_eq!(check_origin(&from, 1, 4), Ok(()));
        assert_eq!(check_origin(&from, 0, 4), Err(Rejection::Origin));
        assert_eq!(check_origin(&from, 1, 3), Err(Rejection::Origin));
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
