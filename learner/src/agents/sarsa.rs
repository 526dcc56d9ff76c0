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
//! actually took next in that environment ([`Transition::next_action`]).

use super::value::ValueAgent;
use super::{Agent, AgentStats, Transition, td_target};
use crate::config::Config;
use rlcore::nn::{Mlp, NnError};

/// The semi-gradient SARSA agent.
pub struct Sarsa {
    base: ValueAgent,
    /// `a'`, chosen in the last update, to be taken next.
    next_action: Option<usize>,
}

impl Sarsa {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        Ok(Sarsa { base: ValueAgent::new(cfg, obs_dim, n_actions)?, next_action: None })
    }
}

impl Agent for Sarsa {
    fn act(&mut self, obs: &[f32]) -> usize {
        match self.next_action.take() {
            Some(a) => a,
            None => self.base.act(obs),
        }
    }

    fn greedy(&mut self, obs: &[f32]) -> usize {
        self.base.greedy(obs)
    }

    fn observe(&mut self, t: &Transition<'_>) {
        let q_next_a = if t.terminated {
            self.next_action = None;
            0.0
        } else {
            let base = &mut self.base;
            let q_next = base.q.values(t.next_obs, 1);
            let a_next = match t.next_action {
                Some(a) if a < q_next.len() => a,
                _ => base.explore.select(q_next, &mut base.streams.act),
            };
            self.next_action = (!t.truncated && t.next_action.is_none()).then_some(a_next);
            q_next[a_next]
        };
        let y = td_target(t.reward, self.base.gamma, t.terminated, q_next_a);
        self.base.fit_one(t.obs, t.action, y);
    }

    fn end_episode(&mut self, episode: usize) {
        self.next_action = None;
        self.base.end_episode(episode);
    }

    fn reinitialise(&mut self) {
        self.base.reinitialise();
    }

    fn stats(&self) -> AgentStats {
        self.base.stats()
    }

    fn behaviour_net(&self) -> (&Mlp, &[f32]) {
        self.base.behaviour_net()
    }

    fn save(&self, s: &mut rlcore::state::State, _replay: bool) {
        self.base.save(s);
    }

    fn load(&mut self, s: &rlcore::state::State) -> Result<(), rlcore::state::StateError> {
        self.base.load(s)
    }

    fn feed(&self) -> super::Feed {
        super::Feed::StepsWithNextAction
    }
}
