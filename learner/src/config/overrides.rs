//! Any subset of a [`Config`]: the layer a TOML file (`--config FILE`) or
//! the command line sets, and the check that a flag given is one the run
//! uses.

use super::{Config, ConfigError, Loss, Preset};
use crate::env_name::EnvName;
use protocol::AlgoId;
use rlcore::nn::{Activation, Init};
use rlcore::policy::PolicyKind;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Any subset of a [`Config`]: what a TOML file or the command line sets.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, clap::Args)]
#[serde(deny_unknown_fields)]
pub struct Overrides {
    /// Algorithm: q, sarsa, dqn, dqn-sarsa, reinforce, mc-a2c, td-a2c, a2c, ppo, td-lambda-a2c.
    #[arg(long)]
    pub algo: Option<AlgoId>,
    /// Defaults to start from: table1 (the report's Table 1), tuned (settings that reach a 100-episode mean of -100 in few env steps; for dqn on CartPole-v1 a mean of 475, on MountainCar-v0 -110; see docs/performance.md and docs/results.md), for dqn tuned-plus (tuned with 3-step returns, double DQN and dueling heads), or report-code (each of the report's agents as its own code ran it; docs/results.md) [default: table1].
    #[arg(long)]
    pub preset: Option<Preset>,
    /// Environment: acrobot-v1, mountaincar-v0, cartpole-v1, or gym:ID (any Gymnasium id, stepped by Python actors; see the README); after commas, gym:ID,action-bins=K plays a continuous action space as K values per dimension (gym:Pendulum-v1,action-bins=5) and KEY=VALUE is a keyword argument of gymnasium.make (gym:FrozenLake-v1,is_slippery=false) [default: acrobot-v1].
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
    /// Stop once the EMA of returns reaches this (e.g. -75), counted from the ⌈1/α⌉-th episode (20 by default).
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
    /// Nonlinearity after every hidden layer: relu or tanh (SB3's for its actor-critic policies) [default: relu].
    #[arg(long)]
    pub activation: Option<Activation>,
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
    /// With actors, Ape-X's ε ladder: stream i of the run's N environments acts with ε^(1 + α·i/(N−1)), α from 0 to 100 [default: 0, every stream with ε].
    #[arg(long, value_name = "ALPHA")]
    pub epsilon_ladder: Option<f32>,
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
    /// Double DQN: the target's action from the online network, its value from the target network [default: false].
    #[arg(long, num_args = 0..=1, default_missing_value = "true")]
    pub double: Option<bool>,
    /// Dueling heads Q = V + A − mean A (actors get the folded plain Q layer) [default: false].
    #[arg(long, num_args = 0..=1, default_missing_value = "true")]
    pub dueling: Option<bool>,
    /// DQN n-step returns, 1 to 255 (1 = one-step targets) [default: 1].
    #[arg(long)]
    pub n_step: Option<usize>,
    /// Proportional prioritized replay over a sum tree [default: false].
    #[arg(long, num_args = 0..=1, default_missing_value = "true")]
    pub prioritized: Option<bool>,
    /// Priority exponent α with --prioritized [default: 0.6].
    #[arg(long)]
    pub per_alpha: Option<f32>,
    /// Importance-sampling exponent β at the start with --prioritized, annealed to 1 [default: 0.4].
    #[arg(long)]
    pub per_beta: Option<f32>,
    /// Transitions stored over which β anneals to 1 with --prioritized [default: 100000].
    #[arg(long)]
    pub per_beta_steps: Option<usize>,
    /// ε added to |δ| in each priority with --prioritized [default: 1e-6].
    #[arg(long)]
    pub per_eps: Option<f32>,
    /// One network with policy and value heads instead of two [default: two networks].
    #[arg(long, num_args = 0..=1, default_missing_value = "true")]
    pub shared_net: Option<bool>,
    /// Weight of the value loss with --shared-net [default: 1].
    #[arg(long)]
    pub value_coef: Option<f32>,
    /// Standardise each episode's returns, for reinforce and mc-a2c (true/false) [default: true for reinforce].
    #[arg(long)]
    pub normalize_returns: Option<bool>,
    /// Environments a2c and ppo step together in this process (SB3's n_envs; with actors their --actors × --envs) [default: 4; tuned 16].
    #[arg(long)]
    pub n_envs: Option<usize>,
    /// Steps of each environment per a2c/ppo rollout (SB3's n_steps) [default: 5 for a2c, 2048 for ppo; tuned ppo 256].
    #[arg(long)]
    pub n_steps: Option<usize>,
    /// Weight of the entropy bonus of a2c/ppo (SB3's ent_coef) [default: 0].
    #[arg(long)]
    pub ent_coef: Option<f32>,
    /// λ of PPO's GAE(λ) (SB3's gae_lambda) [default: 0.95; tuned 0.94].
    #[arg(long)]
    pub gae_lambda: Option<f32>,
    /// ε of PPO's clipped surrogate (SB3's clip_range) [default: 0.2].
    #[arg(long)]
    pub clip: Option<f32>,
    /// PPO's passes over each rollout (SB3's n_epochs) [default: 10; tuned 4].
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Steps per PPO minibatch (SB3's PPO batch_size) [default: 64].
    #[arg(long)]
    pub minibatch: Option<usize>,
    /// Standardise the advantages of each a2c batch or ppo minibatch (true/false) [default: false for a2c, true for ppo].
    #[arg(long)]
    pub normalize_advantage: Option<bool>,
    /// Correct the policy agents' updates for policy lag with V-trace (true/false); runs with actors only [default: true]. REINFORCE's actors need it; ppo, lagging a few updates, reached the goal in about a tenth fewer env steps without it on 100 seeds (a2c too, within the noise; docs/performance.md).
    #[arg(long)]
    pub vtrace: Option<bool>,
    /// V-trace's ρ̄, the truncation of the importance weights π/μ [default: 1].
    #[arg(long)]
    pub vtrace_rho_bar: Option<f32>,
    /// V-trace's c̄, the truncation of the trace coefficients (mc-a2c, a2c, ppo) [default: 1].
    #[arg(long)]
    pub vtrace_c_bar: Option<f32>,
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
    // --- Actors that never hurt learning ---
    /// reinforce, mc-a2c with actors: PPO's clip ε on each actor's step (no gradient where π/μ left [1 − ε, 1 + ε] in the advantage's direction); 0: none [default: 0.2 for mc-a2c, 0 for reinforce].
    #[arg(long)]
    pub pg_clip: Option<f32>,
    // --- The stronger DQN's final policy ---
    /// DQN: τ of the target update every --target-period updates, θ⁻ ← τθ + (1−τ)θ⁻ (SB3's tau) [default: 1, a hard copy].
    #[arg(long)]
    pub target_tau: Option<f32>,
    /// DQN: the saved policy (--save, --eval-every) is an exponential moving average of the online weights, θ̄ ← θ̄ + β(θ − θ̄) per update, with this β [default: 0, the online weights].
    #[arg(long)]
    pub policy_ema: Option<f32>,
    // --- QR-DQN (issue 14) ---
    /// dqn: QR-DQN (Dabney et al., 2018), N quantiles of the return per action learnt by quantile regression (quantile Huber loss, κ = 1); acts on their mean; not with --dueling [default: 0, off].
    #[arg(long)]
    pub quantiles: Option<usize>,
    // --- Exploration schedules (the report's future work: τ and VDBE) ---
    /// Multiply the softmax temperature τ by this after every episode; value agents with --policy softmax [default: 1, constant].
    #[arg(long)]
    pub tau_decay: Option<f32>,
    /// The floor τ decays to with --tau-decay [default: 0].
    #[arg(long)]
    pub tau_min: Option<f32>,
    /// VDBE (Tokic, 2010): adapt ε after every update from the value difference α·TD, with inverse sensitivity σ, in place of ε's decay; value agents with ε-greedy [default: off].
    #[arg(long)]
    pub vdbe_sigma: Option<f32>,
    // --- The report's future work: TD(λ)-A2C, L1/L2 regularisation ---
    /// td-lambda-a2c: λ of the eligibility traces of actor and critic, from 0 (TD(0)-A2C) to 1 (the Monte-Carlo limit) [default: 0.9].
    #[arg(long)]
    pub lambda: Option<f32>,
    /// C₁ of an L1 penalty C₁·Σ|w| on every network's weights (not biases), in place of dropout; > 0 [default: none].
    #[arg(long)]
    pub l1: Option<f32>,
    /// C₂ of an L2 penalty (C₂/2)·Σw² on every network's weights (not biases), PyTorch's weight_decay; > 0 [default: none].
    #[arg(long)]
    pub l2: Option<f32>,
    // --- REINFORCE's batch of episodes (issue 13's last goal rows) ---
    /// reinforce: episodes per update; their returns are standardised together and one step is taken on the mean over all their steps [default: 1; tuned: 4].
    #[arg(long)]
    pub batch_episodes: Option<usize>,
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
        let critic = matches!(algo, AlgoId::McA2c | AlgoId::TdA2c | AlgoId::A2c | AlgoId::Ppo);
        let batched = algo.is_batched();
        let ppo = algo == AlgoId::Ppo;
        let epsilon_greedy = !pg && cfg.policy == PolicyKind::EpsilonGreedy;
        let per = cfg.prioritized;
        let separate_critic = critic && !cfg.shared_net;
        let checks: [(bool, bool, &'static str, &'static str); 56] = [
            (self.memory_size.is_some(), dqn, "memory-size", "only the DQNs have a replay memory"),
            (self.batch_size.is_some(), dqn, "batch-size", "only the DQNs learn from mini-batches"),
            (self.target_period.is_some(), dqn, "target-period", "only the DQNs have a target network"),
            (self.learning_starts.is_some(), dqn, "learning-starts", "only the DQNs wait for a replay memory"),
            (self.updates_per_step.is_some(), dqn, "updates-per-step", "only the DQNs replay"),
            (
                self.double.is_some(),
                algo == AlgoId::Dqn,
                "double",
                "only dqn's target takes a max (dqn-sarsa samples a')",
            ),
            (
                self.double == Some(true),
                cfg.target_period > 1,
                "double",
                "with --target-period 1 the online network is the target network, so double DQN is DQN",
            ),
            (self.dueling.is_some(), dqn, "dueling", "only the DQNs have dueling heads"),
            (self.n_step.is_some(), dqn, "n-step", "only the DQNs store n-step transitions"),
            (self.prioritized.is_some(), dqn, "prioritized", "only the DQNs have a replay memory"),
            (self.per_alpha.is_some(), dqn && per, "per-alpha", "replay is not --prioritized"),
            (self.per_beta.is_some(), dqn && per, "per-beta", "replay is not --prioritized"),
            (self.per_beta_steps.is_some(), dqn && per, "per-beta-steps", "replay is not --prioritized"),
            (self.per_eps.is_some(), dqn && per, "per-eps", "replay is not --prioritized"),
            (self.shared_net.is_some(), critic, "shared-net", "only the actor-critics have a critic to share"),
            (
                self.value_coef.is_some(),
                (critic && cfg.shared_net) || batched,
                "value-coef",
                "it weighs the value head of --shared-net",
            ),
            (self.n_envs.is_some(), batched, "n-envs", "only a2c and ppo learn from rollouts of many environments"),
            (self.n_steps.is_some(), batched, "n-steps", "only a2c and ppo learn from n-step rollouts"),
            (self.ent_coef.is_some(), batched, "ent-coef", "only a2c and ppo have an entropy bonus"),
            (self.normalize_advantage.is_some(), batched, "normalize-advantage", "only a2c and ppo batch advantages"),
            (self.gae_lambda.is_some(), ppo, "gae-lambda", "only ppo estimates advantages with GAE(λ)"),
            (self.clip.is_some(), ppo, "clip", "only ppo clips its surrogate objective"),
            (self.epochs.is_some(), ppo, "epochs", "only ppo passes over a rollout more than once"),
            (self.minibatch.is_some(), ppo, "minibatch", "only ppo splits a rollout into minibatches"),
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
            (self.epsilon_ladder.is_some(), epsilon_greedy, "epsilon-ladder", "the behaviour policy is not ε-greedy"),
            (self.tau.is_some(), !epsilon_greedy, "tau", "the behaviour policy is ε-greedy, not softmax"),
            (
                self.loss.is_some(),
                algo != AlgoId::Reinforce && !batched,
                "loss",
                "REINFORCE fits no value, and a2c and ppo fit theirs by squared error",
            ),
            (
                self.vtrace.is_some(),
                pg,
                "vtrace",
                "only the policy agents correct for the behaviour policy (the value agents learn off-policy)",
            ),
            (
                self.vtrace_rho_bar.is_some(),
                pg,
                "vtrace-rho-bar",
                "only the policy agents correct for the behaviour policy",
            ),
            (
                self.vtrace_c_bar.is_some(),
                matches!(algo, AlgoId::McA2c | AlgoId::A2c | AlgoId::Ppo),
                "vtrace-c-bar",
                "only mc-a2c's, a2c's and ppo's value targets have traces to cut (td-a2c looks one step ahead, REINFORCE has no critic)",
            ),
            (self.vtrace_rho_bar.is_some(), cfg.vtrace, "vtrace-rho-bar", "V-trace is off (--vtrace false)"),
            (self.vtrace_c_bar.is_some(), cfg.vtrace, "vtrace-c-bar", "V-trace is off (--vtrace false)"),
            (
                self.time_limit_terminal.is_some(),
                algo != AlgoId::Reinforce,
                "time-limit-terminal",
                "REINFORCE never bootstraps, so a time limit always ends its returns",
            ),
            // Actors that never hurt learning
            (
                self.pg_clip.is_some(),
                matches!(algo, AlgoId::Reinforce | AlgoId::McA2c),
                "pg-clip",
                "only reinforce's and mc-a2c's Monte-Carlo updates have this trust region (ppo has --clip)",
            ),
            // The stronger DQN's final policy
            (self.target_tau.is_some(), dqn, "target-tau", "only the DQNs have a target network"),
            (
                self.target_tau.is_some(),
                cfg.target_period > 1,
                "target-tau",
                "with --target-period 1 there is no target network to update",
            ),
            (self.policy_ema.is_some(), dqn, "policy-ema", "only the DQNs average their weights"),
            // Exploration schedules (τ decay, VDBE)
            (
                self.tau_decay.is_some(),
                !pg && cfg.policy == PolicyKind::Softmax,
                "tau-decay",
                "τ decays only for a value agent's softmax behaviour policy (--policy softmax)",
            ),
            (
                self.tau_min.is_some(),
                !pg && cfg.policy == PolicyKind::Softmax,
                "tau-min",
                "τ decays only for a value agent's softmax (--policy softmax)",
            ),
            (self.tau_min.is_some(), cfg.tau_decay < 1.0, "tau-min", "τ does not decay (give --tau-decay F < 1)"),
            (
                self.vdbe_sigma.is_some(),
                epsilon_greedy,
                "vdbe-sigma",
                "VDBE adapts ε, and only a value agent's ε-greedy behaviour policy has one",
            ),
            (
                self.epsilon_decay.is_some(),
                cfg.vdbe_sigma.is_none(),
                "epsilon-decay",
                "--vdbe-sigma adapts ε in place of its decay",
            ),
            (
                self.epsilon_decay_start.is_some(),
                cfg.vdbe_sigma.is_none(),
                "epsilon-decay-start",
                "--vdbe-sigma adapts ε in place of its decay",
            ),
            (
                self.epsilon_min.is_some(),
                cfg.vdbe_sigma.is_none(),
                "epsilon-min",
                "--vdbe-sigma adapts ε in place of its decay",
            ),
            // The report's future work: TD(λ)-A2C (--l1 and --l2 apply to every agent).
            (self.lambda.is_some(), algo == AlgoId::TdLambdaA2c, "lambda", "only td-lambda-a2c has eligibility traces"),
            // REINFORCE's batch of episodes
            (
                self.batch_episodes.is_some(),
                algo == AlgoId::Reinforce,
                "batch-episodes",
                "only reinforce batches whole episodes (mc-a2c steps once per episode against its critic)",
            ),
            (self.quantiles.is_some(), algo == AlgoId::Dqn, "quantiles", "only dqn has quantile heads (QR-DQN)"),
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
