//! REINFORCE, Monte-Carlo policy gradient (Williams, 1992; Sutton & Barto
//! 2018, §13.3): at the end of each episode,
//!
//! ```text
//! G_t = Σ_k γ^k r_{t+k}                         (standardised when normalize_returns)
//! θ ← θ − α ∇θ [−mean_t G_t log π(a_t | s_t; θ)]
//! ```
//!
//! Standardising the returns, as PyTorch's reference REINFORCE example does,
//! is on by default for this agent (a per-episode baseline and scale).

use super::actor_critic::{EpisodeBuffer, PolicyAgent};
use super::{Agent, AgentStats, Transition};
use crate::config::Config;
use rlcore::nn::{Mlp, NnError};

/// The REINFORCE agent.
pub struct Reinforce {
    base: PolicyAgent,
    episode: EpisodeBuffer,
    normalize: bool,
}

impl Reinforce {
    /// A fresh agent.
    ///
    /// # Errors
    /// Invalid network shape.
    pub fn new(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Self, NnError> {
        let base = PolicyAgent::new(cfg, obs_dim, n_actions, false)?;
        Ok(Reinforce { base, episode: EpisodeBuffer::default(), normalize: cfg.normalize_returns })
    }
}

impl Agent for Reinforce {
    fn act(&mut self, obs: &[f32]) -> usize {
        self.base.act(obs)
    }

    fn greedy(&mut self, obs: &[f32]) -> usize {
        self.base.ac.greedy(obs)
    }

    fn observe(&mut self, t: &Transition<'_>) {
        self.episode.push(t.obs, t.action, t.reward);
        if t.done() {
            self.episode.finish(&mut self.base, 0.0, self.normalize);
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
