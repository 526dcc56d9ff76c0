//! Any subset of a [`Config`]: the layer a TOML file (`--config FILE`) or
//! the command line sets, and the check that a flag given is one the run
//! uses.

use super::{Config, ConfigError, Loss, Preset};
use crate::env_name::EnvName;
use protocol::AlgoId;
use rlcore::nn::Init;
use rlcore::policy::PolicyKind;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Any subset of a [`Config`]: what a TOML file or the command line sets.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, clap::Args)]
#[serde(deny_unknown_fields)]
pub struct Overrides {
    /// Algorithm: q, sarsa, dqn, dqn-sarsa, reinforce, mc-a2c, td-a2c.
    #[arg(long)]
    pub algo: Option<AlgoId>,
    /// Defaults to start from: table1 (the report's Table 1), tuned (settings that reach a 100-episode mean of -100 in few env steps; for dqn on CartPole-v1 a mean of 475, on MountainCar-v0 -110; see docs/performance.md and docs/results.md) or report-code (each agent as the report's own code ran it; docs/results.md) [default: table1].
    #[arg(long)]
    pub preset: Option<Preset>,
    /// Environment: acrobot-v1, mountaincar-v0, cartpole-v1, or gym:ID (any Gymnasium id, stepped by Python actors; see the README) [default: acrobot-v1].
    #[arg(long)]
    pub env: Option<EnvName>,
    /// Observation size of a gym: environment: the launcher's key (from the environment itself), not a user's.
    #[arg(skip)]
    pub obs_dim: Option<usize>,
    /// Action count of a gym: environment: the launcher's key, not a user's.
    #[arg(skip)]
    pub n_actions: Option<usize>,
    /// Seed of every random stream of the run [default: 1].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Number of training episodes [default: 1000].
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Stop once the EMA of returns reaches this (e.g. -75).
    #[arg(long, allow_hyphen_values = true)]
    pub until_ema: Option<f64>,
    /// Stop once the mean return of the last 100 episodes reaches this (e.g. -100).
    #[arg(long, allow_hyphen_values = true)]
    pub until_mean100: Option<f64>,
    /// EMA smoothing factor α in ema ← (1−α)·ema + α·return [default: 0.05].
    #[arg(long)]
    pub ema_alpha: Option<f64>,
    /// Re-initialise if, this many episodes after an initialisation, the EMA is below --reinit-below [default: 150].
    #[arg(long)]
    pub reinit_after: Option<usize>,
    /// EMA under which nothing counts as learned [default: -490].
    #[arg(long, allow_hyphen_values = true)]
    pub reinit_below: Option<f64>,
    /// Hidden layer widths, comma separated (e.g. 256,256) [default: Table 1].
    #[arg(long, value_delimiter = ',')]
    pub hidden: Option<Vec<usize>>,
    /// Biases in the linear layers (true/false) [default: false for value agents, true for policy agents; true on gym: envs].
    #[arg(long)]
    pub bias: Option<bool>,
    /// Dropout probability after each hidden layer [default: 0].
    #[arg(long)]
    pub dropout: Option<f32>,
    /// Weight init: xavier-normal or kaiming-normal [default: xavier-normal].
    #[arg(long)]
    pub init: Option<Init>,
    /// Adam learning rate α [default: 1e-4 value agents, 1e-3 policy agents].
    #[arg(long)]
    pub lr: Option<f32>,
    /// Learning-rate decay per episode γ_α [default: 0.999 for q/sarsa, else 1].
    #[arg(long)]
    pub lr_decay: Option<f32>,
    /// Discount factor γ [default: 0.99].
    #[arg(long)]
    pub gamma: Option<f32>,
    /// Value loss: mse or huber [default: mse].
    #[arg(long)]
    pub loss: Option<Loss>,
    /// Clip the gradient's global norm to this [default: no clipping].
    #[arg(long)]
    pub max_grad_norm: Option<f32>,
    /// Behaviour policy: epsilon-greedy or softmax [default: epsilon-greedy value agents, softmax policy agents].
    #[arg(long)]
    pub policy: Option<PolicyKind>,
    /// ε of ε-greedy [default: 0.3].
    #[arg(long)]
    pub epsilon: Option<f32>,
    /// ε decay per episode after --epsilon-decay-start γ_ε [default: 0.995].
    #[arg(long)]
    pub epsilon_decay: Option<f32>,
    /// Episode after which ε decays [default: 400].
    #[arg(long)]
    pub epsilon_decay_start: Option<usize>,
    /// The floor ε decays to [default: 0].
    #[arg(long)]
    pub epsilon_min: Option<f32>,
    /// Softmax temperature τ [default: 1].
    #[arg(long)]
    pub tau: Option<f32>,
    /// Replay memory capacity [default: 10000].
    #[arg(long)]
    pub memory_size: Option<usize>,
    /// Mini-batch size [default: 32].
    #[arg(long)]
    pub batch_size: Option<usize>,
    /// C, updates with a constant target network; 1 = no target network [default: 200].
    #[arg(long)]
    pub target_period: Option<usize>,
    /// Transitions in memory before the first update [default: 32].
    #[arg(long)]
    pub learning_starts: Option<usize>,
    /// DQN mini-batch updates per transition stored; 0.25 = one every 4 [default: 1].
    #[arg(long)]
    pub updates_per_step: Option<f32>,
    /// One network with policy and value heads instead of two [default: two networks].
    #[arg(long, num_args = 0..=1, default_missing_value = "true")]
    pub shared_net: Option<bool>,
    /// Weight of the value loss with --shared-net [default: 1].
    #[arg(long)]
    pub value_coef: Option<f32>,
    /// Standardise each episode's returns, for reinforce and mc-a2c (true/false) [default: true for reinforce].
    #[arg(long)]
    pub normalize_returns: Option<bool>,
    /// Hidden layers of --hidden the critic uses, from the first (mc-a2c, td-a2c) [default: all; report-code: 1].
    #[arg(long)]
    pub critic_layers: Option<usize>,
    /// td-a2c: multiply the actor's loss by I = γ^t (true/false) [default: false; report-code: true].
    #[arg(long)]
    pub discount_actor_loss: Option<bool>,
    /// td-a2c: the critic's gradient flows through V(s') of its target too, not semi-gradient (true/false) [default: false; report-code: true].
    #[arg(long)]
    pub critic_full_gradient: Option<bool>,
    /// A re-initialisation keeps Adam's moments and learning rate (true/false) [default: false; report-code: true].
    #[arg(long)]
    pub reinit_keeps_adam: Option<bool>,
    /// Treat the time limit as terminal: no bootstrap on truncation, as old Gym's done (true/false) [default: false; report-code: true].
    #[arg(long)]
    pub time_limit_terminal: Option<bool>,
}

impl Overrides {
    /// The first key set here that does nothing in a run of `cfg` (the
    /// resolved configuration), as an error naming its flag. Applied to the
    /// command line's layer: a flag that does nothing is never ignored. (A
    /// config file may hold keys for several algorithms.)
    ///
    /// # Errors
    /// A key this run does not use.
    pub fn refuse_unused(&self, cfg: &Config) -> Result<(), ConfigError> {
        let algo = cfg.algo;
        let dqn = matches!(algo, AlgoId::Dqn | AlgoId::DqnSarsa);
        let pg = algo.is_policy_gradient();
        let critic = matches!(algo, AlgoId::McA2c | AlgoId::TdA2c);
        let epsilon_greedy = !pg && cfg.policy == PolicyKind::EpsilonGreedy;
        let separate_critic = critic && !cfg.shared_net;
        let checks: [(bool, bool, &'static str, &'static str); 19] = [
            (self.memory_size.is_some(), dqn, "memory-size", "only the DQNs have a replay memory"),
            (self.batch_size.is_some(), dqn, "batch-size", "only the DQNs learn from mini-batches"),
            (self.target_period.is_some(), dqn, "target-period", "only the DQNs have a target network"),
            (self.learning_starts.is_some(), dqn, "learning-starts", "only the DQNs wait for a replay memory"),
            (self.updates_per_step.is_some(), dqn, "updates-per-step", "only the DQNs replay"),
            (self.shared_net.is_some(), critic, "shared-net", "only mc-a2c and td-a2c have a critic to share"),
            (
                self.value_coef.is_some(),
                critic && cfg.shared_net,
                "value-coef",
                "it weighs the value head of --shared-net",
            ),
            (
                self.normalize_returns.is_some(),
                matches!(algo, AlgoId::Reinforce | AlgoId::McA2c),
                "normalize-returns",
                "only REINFORCE and MC-A2C learn from episode returns",
            ),
            (
                self.critic_layers.is_some(),
                separate_critic,
                "critic-layers",
                "only mc-a2c and td-a2c without --shared-net have a critic network",
            ),
            (
                self.discount_actor_loss.is_some(),
                algo == AlgoId::TdA2c,
                "discount-actor-loss",
                "only td-a2c steps its actor once per step t",
            ),
            (
                self.critic_full_gradient.is_some(),
                algo == AlgoId::TdA2c && separate_critic,
                "critic-full-gradient",
                "only td-a2c with a critic network bootstraps its critic",
            ),
            (self.policy.is_some(), !pg, "policy", "the policy agents always sample their softmax policy"),
            (self.epsilon.is_some(), epsilon_greedy, "epsilon", "the behaviour policy is not ε-greedy"),
            (self.epsilon_decay.is_some(), epsilon_greedy, "epsilon-decay", "the behaviour policy is not ε-greedy"),
            (
                self.epsilon_decay_start.is_some(),
                epsilon_greedy,
                "epsilon-decay-start",
                "the behaviour policy is not ε-greedy",
            ),
            (self.epsilon_min.is_some(), epsilon_greedy, "epsilon-min", "the behaviour policy is not ε-greedy"),
            (self.tau.is_some(), !epsilon_greedy, "tau", "the behaviour policy is ε-greedy, not softmax"),
            (self.loss.is_some(), algo != AlgoId::Reinforce, "loss", "REINFORCE fits no value"),
            (
                self.time_limit_terminal.is_some(),
                algo != AlgoId::Reinforce,
                "time-limit-terminal",
                "REINFORCE never bootstraps, so a time limit always ends its returns",
            ),
        ];
        match checks.iter().find(|(given, used, ..)| *given && !*used) {
            Some((_, _, flag, why)) => Err(ConfigError::Unused { flag, algo, why }),
            None => Ok(()),
        }
    }

    /// Read a TOML file of overrides.
    ///
    /// # Errors
    /// The file cannot be read, is not TOML, or has an unknown key or a value
    /// of the wrong type; the message names the file and the key.
    pub fn from_toml_file(path: &Path) -> Result<Overrides, ConfigError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ConfigError::Read { path: path.display().to_string(), reason: e.to_string() })?;
        toml::from_str(&text)
            .map_err(|e| ConfigError::Parse { path: path.display().to_string(), reason: e.to_string() })
    }
}
