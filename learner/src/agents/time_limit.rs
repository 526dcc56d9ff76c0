//! Old Gym's `done`: an agent that learns from a time limit as if it were a
//! terminal state (`time_limit_terminal`, the report's code).
//!
//! Gymnasium tells a terminal state (`terminated`, value 0) from the end of
//! the time limit (`truncated`, a state with a value); the agents here
//! bootstrap through truncation. Gym before 0.26, which the report's code
//! ran on, set one `done` for both, so its agents took the 500-step limit
//! of Acrobot-v1 (200 of MountainCar-v0) for a terminal state. [`TimeLimitTerminal`]
//! wraps any agent and hands it each truncated step as terminated.

use super::{Agent, AgentStats, Core, Feed, Step};
use rlcore::nn::Mlp;
use rlcore::state::{State, StateError};

/// An agent that sees the time limit as terminal.
pub struct TimeLimitTerminal {
    inner: Box<dyn Agent>,
}

impl TimeLimitTerminal {
    /// Wrap `inner`.
    pub fn new(inner: Box<dyn Agent>) -> Self {
        TimeLimitTerminal { inner }
    }
}

impl Agent for TimeLimitTerminal {
    fn core(&self) -> &dyn Core {
        self.inner.core()
    }

    fn core_mut(&mut self) -> &mut dyn Core {
        self.inner.core_mut()
    }

    /// The step, with `terminated` set when it was truncated.
    fn observe(&mut self, t: &Step<'_>) {
        self.inner.observe(&Step { terminated: t.terminated || t.truncated, ..*t });
    }

    fn act(&mut self, obs: &[f32]) -> usize {
        self.inner.act(obs)
    }

    fn greedy(&mut self, obs: &[f32]) -> usize {
        self.inner.greedy(obs)
    }

    fn end_episode(&mut self, episode: usize) {
        self.inner.end_episode(episode);
    }

    fn reinitialise(&mut self) {
        self.inner.reinitialise();
    }

    fn stats(&self) -> AgentStats {
        self.inner.stats()
    }

    fn behaviour_net(&self) -> (&Mlp, &[f32]) {
        self.inner.behaviour_net()
    }

    fn policy_net(&self) -> (&Mlp, &[f32]) {
        self.inner.policy_net()
    }

    fn feed(&self) -> Feed {
        self.inner.feed()
    }

    fn save(&self, s: &mut State, replay: bool) {
        self.inner.save(s, replay);
    }

    fn load(&mut self, s: &State) -> Result<(), StateError> {
        self.inner.load(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agents::make;
    use crate::config::Config;
    use protocol::AlgoId;

    /// Through [`make`] with `time_limit_terminal`, MC-A2C's truncated
    /// episode gets no tail value (its first update's critic target is the
    /// plain return), as a terminated one; without the key it bootstraps.
    /// Seen through the checkpointed critic: the two agents' critics differ
    /// after the same truncated episode unless the key is on.
    #[test]
    fn a_truncated_step_is_learnt_from_as_terminal_only_when_asked() {
        let obs = [0.1f32; 6];
        let next = [0.7f32, -0.2, 0.4, 0.9, 1.5, -2.0];
        let critic_after = |time_limit_terminal: bool, terminated: bool| {
            let mut cfg = Config::defaults(AlgoId::McA2c);
            cfg.hidden = vec![8];
            cfg.time_limit_terminal = time_limit_terminal;
            let mut agent = make(&cfg, 6, 3).unwrap();
            agent.observe(&Step { terminated, truncated: !terminated, ..Step::new(&obs, 0, -1.0, &next) });
            let mut s = State::default();
            agent.save(&mut s, false);
            s.get_f32s("agent.ac.critic.params").unwrap().to_vec()
        };
        assert_eq!(critic_after(true, false), critic_after(false, true), "truncation learnt as termination");
        assert_ne!(critic_after(false, false), critic_after(false, true), "truncation bootstraps by default");
    }
}
