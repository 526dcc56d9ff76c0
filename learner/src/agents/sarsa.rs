//! Semi-gradient SARSA (Rummery & Niranjan, 1994; Sutton & Barto 2018,
//! §10.1): after every step the next action `a'` is drawn from the behaviour
//! policy, used in the target and then actually taken,
//!
//! ```text
//! a' ~ π(· | s')
//! y = r + γ · (1 − terminated) · Q(s', a')
//! θ ← θ − α ∇θ ½(Q(s, a; θ) − y)²
//! ```
//!
//! When the episode is truncated, `a'` is drawn for the target only (the next
//! episode starts from a reset). Fed by actors, `a'` is the action the actor
//! actually took next in that environment ([`Step::next_action`]).

use super::value::ValueCore;
use super::{Agent, Core, Feed, Step, td_target};
use crate::config::Config;
use rlcore::nn::NnError;

/// The semi-gradient SARSA agent.
pub struct Sarsa {
    core: ValueCore,
    /// `a'`, chosen in the last update, to be taken next.
    next_action: Option<usize>,
}

impl Sarsa {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        Ok(Sarsa { core: ValueCore::new(cfg, obs_dim, n_actions)?, next_action: None })
    }
}

impl Agent for Sarsa {
    fn core(&self) -> &dyn Core {
        &self.core
    }

    fn core_mut(&mut self) -> &mut dyn Core {
        &mut self.core
    }

    /// The `a'` chosen by the last update, else the behaviour policy's.
    fn act(&mut self, obs: &[f32]) -> usize {
        match self.next_action.take() {
            Some(a) => a,
            None => self.core.act(obs),
        }
    }

    fn observe(&mut self, t: &Step<'_>) {
        let q_next_a = if t.terminated {
            self.next_action = None;
            0.0
        } else {
            let core = &mut self.core;
            let q_next = core.q.values(t.next_obs, 1);
            let a_next = match t.next_action {
                Some(a) if a < q_next.len() => a,
                _ => core.explore.select(q_next, &mut core.rngs.act),
            };
            self.next_action = (!t.truncated && t.next_action.is_none()).then_some(a_next);
            q_next[a_next]
        };
        let y = td_target(t.reward, self.core.gamma, t.terminated, q_next_a);
        self.core.fit_one(t.obs, t.action, y);
    }

    fn end_episode(&mut self, episode: usize) {
        self.next_action = None;
        self.core.end_episode(episode);
    }

    fn feed(&self) -> Feed {
        Feed::StepsWithNextAction
    }
}
