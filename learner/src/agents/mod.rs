//! Every agent of the report, one file each, behind one small interface.
//!
//! | agent | file | learns from | network |
//! |---|---|---|---|
//! | semi-gradient Q-learning | [`q_learning`] | every step | Q, one hidden layer |
//! | semi-gradient SARSA | [`sarsa`] | every step | Q, one hidden layer |
//! | DQN (and its SARSA-target variant) | [`dqn`] | replayed mini-batches | Q + target Q |
//! | REINFORCE | [`reinforce`] | whole episodes | policy |
//! | MC advantage actor-critic | [`mc_a2c`] | whole episodes | policy + value |
//! | TD(0) advantage actor-critic | [`td_a2c`] | every step | policy + value |
//! | A2C (batched, n-step) | [`a2c`] | rollouts of every environment | policy + value |
//! | PPO (clipped surrogate, GAE) | [`ppo`] | rollouts of every environment, several epochs | policy + value |
//! | TD(λ) advantage actor-critic | [`td_lambda_a2c`] | every step, through eligibility traces | policy + value |
//!
//! Each agent's file holds what it computes (its targets, returns,
//! advantages) in the order of its algorithm box. The pieces below them are
//! shared: [`model::Model`] (a network with its optimiser),
//! [`exploration::Exploration`] (ε-greedy or softmax with Table 1's
//! schedule), and the two [`Core`]s an agent is built on:
//! [`value::ValueCore`] (a Q-network and its regression step) and
//! [`policy_gradient::PolicyCore`] (a policy, an optional critic, and the
//! policy-gradient step). An agent implements [`Agent`] by naming its core
//! ([`Agent::core`]) and writing [`Agent::observe`]; the rest of [`Agent`]
//! forwards to the core unless the agent overrides it.
//!
//! # Bootstrapping and time limits
//! A terminal state has value 0, so targets never bootstrap through
//! `terminated`. A truncated episode (the 500-step limit) did not end in a
//! terminal state: its last transition still bootstraps from `s'` in every
//! agent with a value function (all but REINFORCE, which has none and ends
//! its returns there). With `time_limit_terminal` (the report's code, old
//! Gym's `done`) [`make`] wraps the agent in [`time_limit::TimeLimitTerminal`],
//! which hands it every truncated step as terminal.

pub mod a2c;
pub mod dqn;
pub mod exploration;
pub mod mc_a2c;
pub mod model;
pub mod policy_gradient;
pub mod ppo;
pub mod q_learning;
pub mod reinforce;
pub mod rollout;
pub mod sarsa;
pub mod td_a2c;
pub mod td_lambda_a2c;
pub mod time_limit;
pub mod value;
pub mod vdbe;
pub mod vtrace;

use crate::config::Config;
use protocol::AlgoId;
use rlcore::nn::{Mlp, NnError};
use rlcore::rng::{Rng, derive_seed, seeded};
use rlcore::state::{State, StateError, get_rng, put_rng};

/// One environment step as an agent sees it: `(s, a, r, s')` and how the
/// episode stands after it. (The wire's `protocol::TransitionRef` is a view
/// of what an actor publishes; `learner::streams::step` turns one into a `Step`.)
#[derive(Debug, Clone, Copy)]
pub struct Step<'a> {
    /// Observation `s` the action was chosen on.
    pub obs: &'a [f32],
    /// Action `a`.
    pub action: usize,
    /// Reward `r`.
    pub reward: f32,
    /// Observation `s'` after the step (the final one if the episode ended).
    pub next_obs: &'a [f32],
    /// `s'` is terminal: its value is 0.
    pub terminated: bool,
    /// The episode hit its time limit at `s'` (which still has a value).
    pub truncated: bool,
    /// `a'`, the action actually taken at `s'`, when the step comes from a
    /// recorded stream (an actor's): SARSA's target uses it. `None` when the
    /// agent itself will choose the next action (one process), or the
    /// episode ended.
    pub next_action: Option<usize>,
    /// Which environment of the run the step comes from: `actor × envs +
    /// env` with actors, the environment's index in one process (0 with one
    /// environment). The batched agents ([`a2c`], [`ppo`]) keep each
    /// environment's rollout apart by it; the others do not read it.
    pub stream: usize,
    /// `μ(a|s)`, the probability the behaviour policy gave `a` when an actor
    /// chose it (the wire's `behaviour_prob`); `None` in one process, where
    /// the agent's own policy chose it.
    pub behaviour_prob: Option<f32>,
    /// The step's `s` is not the last `s'` its stream gave: the episode
    /// before it was cut off and its end will never come (its actor
    /// restarted mid-episode). State an agent keeps per stream (an n-step
    /// window, eligibility traces) ends there and starts afresh with this
    /// step. Set by [`crate::streams::EpisodeStreams`], which alone compares
    /// the states; always false in one process.
    pub cut: bool,
}

impl<'a> Step<'a> {
    /// A step `(s, a, r, s')` as one process with one environment plays it
    /// mid-episode: not terminal, not truncated, stream 0, no `a'`, no
    /// behaviour probability, not cut. Set the rest with struct update
    /// syntax: `Step { terminated: true, ..Step::new(s, a, r, s2) }`.
    pub fn new(obs: &'a [f32], action: usize, reward: f32, next_obs: &'a [f32]) -> Self {
        Step {
            obs,
            action,
            reward,
            next_obs,
            terminated: false,
            truncated: false,
            next_action: None,
            stream: 0,
            behaviour_prob: None,
            cut: false,
        }
    }

    /// The episode ended with this step.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// The one-step TD target `r + γ · v(s')`, with `v(s') = 0` when `s'` is
/// terminal. A truncated step is not terminal: it bootstraps like any other.
/// Every bootstrapping agent (Q-learning, SARSA, DQN, TD(0)-A2C, and MC-A2C's
/// tail) forms its targets here.
pub fn td_target(reward: f32, gamma: f32, terminated: bool, next_value: f32) -> f32 {
    if terminated { reward } else { reward + gamma * next_value }
}

/// How an agent must be fed when its steps come from many environments at
/// once (a run with actors), so that it sees what it would see stepping one
/// environment itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feed {
    /// Each step on its own, in arrival order (Q-learning, DQN, TD(0)-A2C,
    /// and TD(λ)-A2C, which keeps traces per environment).
    Steps,
    /// Each step once the same environment's next action is known, passed as
    /// [`Step::next_action`] (SARSA).
    StepsWithNextAction,
    /// Whole episodes, each environment's steps in order, when it ends
    /// (the Monte-Carlo agents).
    Episodes,
}

/// What an agent reports about itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentStats {
    /// Gradient steps taken.
    pub updates: u64,
    /// Current ε (ε-greedy behaviour policies only).
    pub epsilon: Option<f32>,
    /// Current learning rate.
    pub lr: f32,
    /// Current softmax temperature τ of a value agent's softmax behaviour
    /// policy (`None`: ε-greedy, or a policy agent, whose τ is the
    /// configured one).
    pub tau: Option<f32>,
}

/// A learning agent: picks actions with its behaviour policy and learns from
/// what they did.
///
/// An agent names the [`Core`] it is built on and writes [`Agent::observe`];
/// every other method has a default (all but [`Agent::feed`] forward to the
/// core) that an agent overrides only where it differs.
pub trait Agent: Send {
    /// The shared core the provided methods forward to.
    fn core(&self) -> &dyn Core;
    /// The shared core, mutably.
    fn core_mut(&mut self) -> &mut dyn Core;
    /// Learn from one step (step-wise agents update here; Monte-Carlo agents
    /// update when the step ends the episode).
    fn observe(&mut self, t: &Step<'_>);
    /// The behaviour policy's action for `obs`.
    fn act(&mut self, obs: &[f32]) -> usize {
        self.core_mut().act(obs)
    }
    /// The greedy (most likely) action for `obs`, for evaluation.
    fn greedy(&mut self, obs: &[f32]) -> usize {
        self.core_mut().greedy(obs)
    }
    /// Episode `episode` (1-based) ended: advance the schedules (ε, α).
    fn end_episode(&mut self, episode: usize) {
        self.core_mut().end_episode(episode);
    }
    /// Draw fresh weights and reset the optimiser (the report's rule for runs
    /// that learn nothing).
    fn reinitialise(&mut self) {
        self.core_mut().reinitialise();
    }
    /// Counters and schedules.
    fn stats(&self) -> AgentStats {
        self.core().stats()
    }
    /// The network the behaviour policy reads and its parameters: what the
    /// learner broadcasts to actors (the Q-network, or the policy network).
    fn behaviour_net(&self) -> (&Mlp, &[f32]) {
        self.core().behaviour_net()
    }
    /// The network a saved policy holds (`--save`, the periodic greedy
    /// evaluation): the behaviour network, unless the agent keeps an average
    /// of its weights for it (DQN's `--policy-ema`).
    fn policy_net(&self) -> (&Mlp, &[f32]) {
        self.behaviour_net()
    }
    /// How interleaved streams of steps must be fed to [`Agent::observe`].
    fn feed(&self) -> Feed {
        Feed::Steps
    }
    /// Store everything needed to continue exactly (networks, optimisers,
    /// schedules, random number generators; DQN's replay memory when
    /// `replay`, which only DQN has) under `agent.`. Called between episodes.
    fn save(&self, s: &mut State, replay: bool) {
        let _ = replay;
        self.core().save(s);
    }
    /// Restore what [`Agent::save`] stored.
    ///
    /// # Errors
    /// A part is missing or does not fit this agent's networks.
    fn load(&mut self, s: &State) -> Result<(), StateError> {
        self.core_mut().load(s)
    }
}

/// What the agents built on one network (and its optimiser) share, and what
/// [`Agent`]'s provided methods forward to: the behaviour policy, the
/// schedules, fresh weights, the counters and the checkpoint parts under
/// `agent.`. Implemented by [`value::ValueCore`] and
/// [`policy_gradient::PolicyCore`].
pub trait Core: Send {
    /// The behaviour policy's action for `obs`.
    fn act(&mut self, obs: &[f32]) -> usize;
    /// The greedy (most likely) action for `obs`.
    fn greedy(&mut self, obs: &[f32]) -> usize;
    /// Advance the schedules after episode `episode` (1-based).
    fn end_episode(&mut self, episode: usize);
    /// Fresh weights and optimisers, drawn from [`Rngs::init`].
    fn reinitialise(&mut self);
    /// Counters and schedules.
    fn stats(&self) -> AgentStats;
    /// The behaviour network and its parameters.
    fn behaviour_net(&self) -> (&Mlp, &[f32]);
    /// Store the networks, optimisers, schedules and random number generators
    /// under `agent.`.
    fn save(&self, s: &mut State);
    /// Restore what [`Core::save`] stored.
    ///
    /// # Errors
    /// A part is missing or of another size.
    fn load(&mut self, s: &State) -> Result<(), StateError>;
}

/// The agent's random number generators: two independent random streams
/// seeded from the run's seed. (Not to be confused with
/// `crate::streams::EpisodeStreams`, the episodes of each environment.)
pub struct Rngs {
    /// Action selection, dropout masks, replay sampling.
    pub act: Rng,
    /// Initial weights, and the weights of each re-initialisation.
    pub init: Rng,
}

impl Rngs {
    /// The generators of a run seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Rngs { act: seeded(derive_seed(seed, "agent", 0)), init: seeded(derive_seed(seed, "init", 0)) }
    }

    /// Store both under `key` (`key.act`, `key.init`).
    pub fn save(&self, s: &mut State, key: &str) {
        put_rng(s, &format!("{key}.act"), &self.act);
        put_rng(s, &format!("{key}.init"), &self.init);
    }

    /// Restore what [`Rngs::save`] stored under `key`.
    ///
    /// # Errors
    /// Either is missing or malformed.
    pub fn load(&mut self, s: &State, key: &str) -> Result<(), StateError> {
        self.act = get_rng(s, &format!("{key}.act"))?;
        self.init = get_rng(s, &format!("{key}.init"))?;
        Ok(())
    }
}

/// The agent `cfg.algo` names, for observations of `obs_dim` and `n_actions`
/// actions.
///
/// # Errors
/// A network of the configured shape cannot be built.
pub fn make(cfg: &Config, obs_dim: usize, n_actions: usize) -> Result<Box<dyn Agent>, NnError> {
    let agent: Box<dyn Agent> = match cfg.algo {
        AlgoId::Q => Box::new(q_learning::QLearning::new(cfg, obs_dim, n_actions)?),
        AlgoId::Sarsa => Box::new(sarsa::Sarsa::new(cfg, obs_dim, n_actions)?),
        AlgoId::Dqn | AlgoId::DqnSarsa => Box::new(dqn::Dqn::new(cfg, obs_dim, n_actions)?),
        AlgoId::Reinforce => Box::new(reinforce::Reinforce::new(cfg, obs_dim, n_actions)?),
        AlgoId::McA2c => Box::new(mc_a2c::McA2c::new(cfg, obs_dim, n_actions)?),
        AlgoId::TdA2c => Box::new(td_a2c::TdA2c::new(cfg, obs_dim, n_actions)?),
        AlgoId::A2c => Box::new(a2c::A2c::new(cfg, obs_dim, n_actions)?),
        AlgoId::Ppo => Box::new(ppo::Ppo::new(cfg, obs_dim, n_actions)?),
        AlgoId::TdLambdaA2c => Box::new(td_lambda_a2c::TdLambdaA2c::new(cfg, obs_dim, n_actions)?),
    };
    Ok(if cfg.time_limit_terminal { Box::new(time_limit::TimeLimitTerminal::new(agent)) } else { agent })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn td_target_drops_the_bootstrap_only_at_termination() {
        assert_eq!(td_target(-1.0, 0.5, false, 4.0), 1.0);
        assert_eq!(td_target(-1.0, 0.5, true, 4.0), -1.0);
    }

    #[test]
    fn every_agent_builds_acts_in_range_and_learns_from_a_step() {
        for &algo in AlgoId::ALL {
            let mut cfg = Config::defaults(algo);
            cfg.hidden = vec![16, 16];
            cfg.learning_starts = 1;
            cfg.batch_size = 1;
            (cfg.n_envs, cfg.n_steps, cfg.minibatch) = (1, 5, 2);
            let mut agent = make(&cfg, 6, 3).unwrap();
            let (obs, next) = ([0.1f32; 6], [0.2f32; 6]);
            for i in 0..5 {
                let a = agent.act(&obs);
                assert!(a < 3, "{algo}: action {a}");
                agent.observe(&Step { truncated: i == 4, ..Step::new(&obs, a, -1.0, &next) });
            }
            agent.end_episode(1);
            assert!(agent.stats().updates > 0, "{algo} never updated");
            assert!(agent.greedy(&obs) < 3);
        }
    }
}
