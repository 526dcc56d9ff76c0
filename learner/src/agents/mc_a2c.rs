//! Monte-Carlo advantage actor-critic (REINFORCE with a learned baseline;
//! Sutton & Barto 2018, §13.4): at the end of each episode,
//!
//! ```text
//! G_t = Σ_k γ^k r_{t+k}  (+ γ^{T−t} V(s_T) if the episode was truncated)
//! A_t = G_t − V(s_t; φ)
//! θ ← θ − α ∇θ [−mean_t A_t log π(a_t | s_t; θ)]
//! φ ← φ − α ∇φ mean_t (V(s_t; φ) − G_t)²
//! ```

use super::actor_critic::{EpisodeBuffer, PolicyAgent};
use super::{Agent, AgentStats, Transition};
use crate::config::Config;
use rlcore::nn::{Mlp, NnError};

/// The MC-A2C agent.
pub struct McA2c {
    base: PolicyAgent,
    episode: EpisodeBuffer,
}

impl McA2c {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        Ok(McA2c { base: PolicyAgent::new(cfg, obs_dim, n_actions, true)?, episode: EpisodeBuffer::default() })
    }
}

impl Agent for McA2c {
    fn act(&mut self, obs: &[f32]) -> usize {
        self.base.act(obs)
    }

    fn greedy(&mut self, obs: &[f32]) -> usize {
        self.base.ac.greedy(obs)
    }

    fn observe(&mut self, t: &Transition<'_>) {
        self.episode.push(t.obs, t.action, t.reward);
        if t.done() {
            // G_T: nothing after a terminal state; V(s_T) after a time limit.
            let tail = if t.terminated { 0.0 } else { self.base.ac.value(t.next_obs) };
            self.episode.finish(&mut self.base, tail, false);
        }
    }

    fn end_episode(&mut self, _episode: usize) {
        self.episode.clear();
        self.base.end_episode();
    }

    fn reinitialise(&mut self) {
        self.base.reinitialise();
    }

    fn stats(&self) -> AgentStats {
        self.base.stats()
    }

    fn behaviour_net(&self) -> (&Mlp, &[f32]) {
        self.base.ac.behaviour_net()
    }

    fn save(&self, s: &mut rlcore::state::State, _replay: bool) {
        self.base.save(s);
    }

    fn load(&mut self, s: &rlcore::state::State) -> Result<(), rlcore::state::StateError> {
        self.base.load(s)
    }

    fn feed(&self) -> super::Feed {
        super::Feed::Episodes
    }
}
