//! Every hyperparameter of a training run in one serde struct, with the
//! report's Table 1 as the per-algorithm defaults.
//!
//! A run's [`Config`] is built in three layers, later ones winning:
//!
//! 1. the preset's defaults for the algorithm: [`Config::defaults`] (Table 1
//!    of the report, `--preset table1`, the default) or [`Config::tuned`]
//!    (`--preset tuned`, settings found here to reach a 100-episode mean of
//!    −100 in few env steps; for DQN on `gym:CartPole-v1`,
//!    [`Config::tuned_for`]'s, which reach 475, and on MountainCar-v0 −110),
//!    or [`Config::report_code`] (`--preset report-code`, each agent as the
//!    report's own code ran it, which differs from Table 1);
//! 2. a TOML file (`--config FILE`) holding any subset of the keys of
//!    [`Overrides`] (snake_case, e.g. `target_period = 200`);
//! 3. command-line flags (the same names, kebab-case: `--target-period 200`).
//!
//! Unknown keys and out-of-range values are errors that name the key.
//!
//! One default depends on the environment: on a `gym:` environment the
//! networks have biases unless a layer sets `bias`. Table 1's value agents
//! have none, which Acrobot's observations (cosines near 1) make up for; a
//! network without biases is positively homogeneous (Q(c·s) = c·Q(s)), so on
//! observations that centre on 0, as CartPole's do, it cannot learn values
//! of 10 to 500 (measured: DQN stays below a random policy there).
//!
//! ```
//! use learner::config::{Config, Overrides};
//! use protocol::AlgoId;
//! let file: Overrides = toml::from_str("algo = \"dqn\"\nbatch_size = 64").unwrap();
//! let cfg = Config::resolve(&[&file]).unwrap();
//! assert_eq!((cfg.algo, cfg.batch_size, cfg.target_period), (AlgoId::Dqn, 64, 200));
//! ```

mod overrides;
mod presets;
mod validate;

pub use overrides::Overrides;
pub use presets::Preset;

use crate::env_name::EnvName;
use protocol::AlgoId;
use rlcore::env::EnvId;
use rlcore::nn::{Activation, Init};
use rlcore::policy::PolicyKind;
use serde::{Deserialize, Serialize};
/// Which regression loss the value targets use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Loss {
    /// Mean squared error (PyTorch's `MSELoss`).
    Mse,
    /// Huber loss with δ = 1 (PyTorch's `HuberLoss`, `SmoothL1Loss`).
    Huber,
}

impl std::str::FromStr for Loss {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "mse" => Ok(Loss::Mse),
            "huber" | "smooth-l1" => Ok(Loss::Huber),
            _ => Err(format!("unknown loss '{s}' (expected mse or huber)")),
        }
    }
}
/// The complete, validated configuration of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Config {
    // --- Run ---
    /// The learning algorithm.
    pub algo: AlgoId,
    /// The environment: built in, or `gym:<Id>` (stepped by Python actors).
    pub env: EnvName,
    /// Observation size of a `gym:` environment, which only Gymnasium knows:
    /// set by the launcher from `python -m rl_actor describe`, never by a user.
    #[serde(default)]
    pub obs_dim: Option<usize>,
    /// Action count of a `gym:` environment (like `obs_dim`, the launcher's).
    #[serde(default)]
    pub n_actions: Option<usize>,
    /// Seed of every random stream of the run (environments, initial weights,
    /// action selection, dropout, replay sampling).
    pub seed: u64,
    /// Stop after this many episodes.
    pub episodes: usize,
    /// Stop early once the EMA of returns reaches this value.
    pub until_ema: Option<f64>,
    /// Stop early once the mean return of the last 100 episodes (a full
    /// window) reaches this value: the benchmark's goal, as Stable-Baselines3
    /// and rl-zoo report `ep_rew_mean`.
    #[serde(default)]
    pub until_mean100: Option<f64>,
    /// Smoothing factor α of the EMA of returns: `ema ← (1−α)·ema + α·G`,
    /// starting at the first return; its milestones and `until_ema` count
    /// from its ⌈1/α⌉-th episode (`metrics::ReturnTracker::ema_settled`).
    pub ema_alpha: f64,
    /// Re-initialise the weights when, this many episodes after the last
    /// (re-)initialisation, the EMA is still below `reinit_below`.
    pub reinit_after: usize,
    /// The EMA below which nothing counts as learned.
    pub reinit_below: f64,

    // --- Network ---
    /// Widths of the hidden layers.
    pub hidden: Vec<usize>,
    /// Whether the linear layers have biases.
    pub bias: bool,
    /// Dropout probability after each hidden layer (training passes only).
    pub dropout: f32,
    /// Weight initialisation.
    pub init: Init,
    /// The nonlinearity after every hidden layer of every network (ReLU, as
    /// the report's; tanh, as Stable-Baselines3's actor-critic policies).
    #[serde(default)]
    pub activation: Activation,

    // --- Learning rule ---
    /// Adam's learning rate α.
    pub lr: f32,
    /// Multiply the learning rate by this after every episode (γ_α).
    pub lr_decay: f32,
    /// Discount factor γ.
    pub gamma: f32,
    /// Loss of the value targets.
    pub loss: Loss,
    /// Clip the gradient's global L2 norm to this (none by default).
    pub max_grad_norm: Option<f32>,

    // --- Exploration ---
    /// Behaviour policy.
    pub policy: PolicyKind,
    /// ε of ε-greedy at the start.
    pub epsilon: f32,
    /// Multiply ε by this after every episode past `epsilon_decay_start` (γ_ε).
    pub epsilon_decay: f32,
    /// The episode after which ε starts to decay.
    pub epsilon_decay_start: usize,
    /// The floor ε decays to (0: none, Table 1).
    #[serde(default)]
    pub epsilon_min: f32,
    /// α of Ape-X's ε ladder with actors (Horgan et al., 2018): environment
    /// stream `i` of the run's `N` acts with `ε^(1 + α·i/(N − 1))`, so one
    /// stream keeps the schedule's ε and the others explore less (Ape-X: 7
    /// over fixed ε = 0.4). 0: every stream acts with ε. The run spec carries
    /// it to the actors, which apply it; one process has one stream.
    #[serde(default)]
    pub epsilon_ladder: f32,
    /// Softmax temperature τ.
    pub tau: f32,

    // --- Replay (DQN) ---
    /// Capacity of the replay memory, in transitions.
    pub memory_size: usize,
    /// Transitions per mini-batch.
    pub batch_size: usize,
    /// C: updates for which the target network is held constant (1 = no target network).
    pub target_period: usize,
    /// Transitions in memory before the first update (at least one mini-batch is
    /// always waited for).
    pub learning_starts: usize,
    /// Mini-batch updates per transition stored (Reverb's samples-per-insert
    /// ratio, divided by the batch size); fractions accumulate, so 0.25 is one
    /// update every 4 transitions. DQN only: the other agents learn from each
    /// step (or episode) exactly once.
    pub updates_per_step: f32,

    // --- A stronger DQN (each off by default) ---
    /// Double DQN (van Hasselt et al., 2016): the target's action is the
    /// online network's argmax, valued by the target network.
    #[serde(default)]
    pub double: bool,
    /// Dueling heads (Wang et al., 2016): `Q = V + A − mean A`.
    #[serde(default)]
    pub dueling: bool,
    /// n of n-step returns (1 = one-step targets), at most 255.
    #[serde(default = "one_step")]
    pub n_step: usize,
    /// Proportional prioritized replay (Schaul et al., 2016).
    #[serde(default)]
    pub prioritized: bool,
    /// Priority exponent α of prioritized replay.
    #[serde(default = "per_alpha")]
    pub per_alpha: f32,
    /// Importance-sampling exponent β at the start, annealed linearly to 1.
    #[serde(default = "per_beta")]
    pub per_beta: f32,
    /// Transitions stored over which β anneals to 1.
    #[serde(default = "per_beta_steps")]
    pub per_beta_steps: usize,
    /// ε added to |δ| in a priority, so no transition's is 0.
    #[serde(default = "per_eps")]
    pub per_eps: f32,

    // --- Policy gradient ---
    /// One network with a policy head and a value head instead of two networks.
    pub shared_net: bool,
    /// Weight of the value loss in the shared network's total loss.
    pub value_coef: f32,
    /// Standardise the returns of an episode before the update (REINFORCE,
    /// and MC-A2C, whose critic then fits the standardised returns).
    pub normalize_returns: bool,

    // --- Batched actor-critic (a2c, ppo; Stable-Baselines3's names) ---
    /// Environments a batched agent steps together in one process (SB3's
    /// `n_envs`). With actors the rollout's environments are the actors'
    /// (`--actors × --envs`) and the learner sets this key to their number.
    pub n_envs: usize,
    /// Steps of each environment per rollout (SB3's `n_steps`).
    pub n_steps: usize,
    /// Weight of the entropy bonus (SB3's `ent_coef`).
    pub ent_coef: f32,
    /// λ of GAE(λ) (SB3's `gae_lambda`; PPO).
    pub gae_lambda: f32,
    /// ε of PPO's clipped surrogate (SB3's `clip_range`).
    pub clip: f32,
    /// Passes over each rollout (SB3's `n_epochs`; PPO).
    pub epochs: usize,
    /// Steps per PPO minibatch (SB3's PPO `batch_size`).
    pub minibatch: usize,
    /// Standardise the advantages of each (mini)batch (SB3's
    /// `normalize_advantage`).
    pub normalize_advantage: bool,
    // --- Off-policy correction (policy agents with actors) ---
    /// Correct for the policy lag of a run with actors with V-trace
    /// (Espeholt et al. 2018): truncated importance weights from the
    /// behaviour probability every transition carries. One process has no
    /// lag and nothing to correct.
    #[serde(default = "yes")]
    pub vtrace: bool,
    /// ρ̄: V-trace's truncation of the importance weight `ρ_t` of the value
    /// targets' TD errors and of the policy gradient.
    #[serde(default = "one")]
    pub vtrace_rho_bar: f32,
    /// c̄: V-trace's truncation of the trace coefficients `c_t` (MC-A2C, A2C,
    /// PPO).
    #[serde(default = "one")]
    pub vtrace_c_bar: f32,
    // --- The report's code (`--preset report-code`); each off by default ---
    /// Hidden layers of `hidden` the separate critic uses, from the first
    /// (`None`: all). The report's code builds two and uses one.
    #[serde(default)]
    pub critic_layers: Option<usize>,
    /// TD(0)-A2C: multiply the actor's loss by `I = γ^t`, `t` the step of the
    /// episode (Sutton & Barto's box; the report's code).
    #[serde(default)]
    pub discount_actor_loss: bool,
    /// TD(0)-A2C: the critic's loss is differentiated through `V(s')` of
    /// its target too (the full gradient, not the semi-gradient), as the
    /// report's code does.
    #[serde(default)]
    pub critic_full_gradient: bool,
    /// A re-initialisation draws fresh weights but keeps Adam's moments,
    /// step count and learning rate (the report's code), instead of a fresh
    /// optimiser.
    #[serde(default)]
    pub reinit_keeps_adam: bool,
    /// Treat the time limit as terminal: a truncated step's target does not
    /// bootstrap (old Gym's `done`, which the report's code learned from).
    #[serde(default)]
    pub time_limit_terminal: bool,
    // --- Actors that never hurt learning ---
    /// ε of the Monte-Carlo agents' trust region with actors (REINFORCE,
    /// MC-A2C): a step an actor played whose action the learner's policy has
    /// since made more than `1 + ε` times as likely (advantage > 0), or less
    /// than `1 − ε` times (advantage < 0), adds no gradient (PPO's clip).
    /// 0: no trust region. Steps without a behaviour probability (one
    /// process) are never clipped.
    #[serde(default)]
    pub pg_clip: f32,
    // --- The stronger DQN's final policy; each off by default ---
    /// τ of the target network's update every C updates,
    /// `θ⁻ ← τ θ + (1 − τ) θ⁻` (SB3's `tau`): 1 is DQN's hard copy.
    #[serde(default = "one")]
    pub target_tau: f32,
    /// β of the saved policy's exponential moving average of the online
    /// weights, `θ̄ ← θ̄ + β (θ − θ̄)` after every update (0: off, the saved
    /// policy is the online network).
    #[serde(default)]
    pub policy_ema: f32,
    /// N of QR-DQN (Dabney et al., 2018): the Q-network learns N quantiles
    /// of the return per action by quantile regression (0: off, DQN's
    /// expected-value regression). dqn only, not with `dueling`.
    #[serde(default)]
    pub quantiles: usize,
    // --- Exploration schedules (the report's future work: τ and VDBE); each off by default ---
    /// Multiply the softmax temperature τ by this after every episode (1:
    /// constant τ). Value agents with `policy = softmax` only.
    #[serde(default = "one")]
    pub tau_decay: f32,
    /// The floor τ decays to.
    #[serde(default)]
    pub tau_min: f32,
    /// σ of Value-Difference Based Exploration (Tokic, 2010): ε adapted after
    /// every update from the value difference α·TD instead of decayed per
    /// episode (`None`: off). Value agents with `policy = epsilon-greedy` only.
    #[serde(default)]
    pub vdbe_sigma: Option<f32>,
    // --- The report's future work: TD(λ)-A2C, L1/L2 regularisation (each off by default) ---
    /// λ of TD(λ)-A2C's eligibility traces, for actor and critic alike
    /// (Sutton & Barto's `λ^θ = λ^w`): 0 is TD(0)-A2C, 1 the Monte-Carlo limit.
    #[serde(default = "td_lambda")]
    pub lambda: f32,
    /// `C₁` of an L1 penalty `C₁·Σ|w|` on the weights (not the biases) of
    /// every network the agent steps (none by default).
    #[serde(default)]
    pub l1: Option<f32>,
    /// `C₂` of an L2 penalty `(C₂/2)·Σw²` on the weights (not the biases) of
    /// every network the agent steps, PyTorch's `weight_decay` (none by default).
    #[serde(default)]
    pub l2: Option<f32>,
    // --- REINFORCE's batch of episodes (issue 13's last goal rows) ---
    /// REINFORCE: episodes per update. The returns of the whole batch are
    /// standardised together (with `normalize_returns`) and one step is
    /// taken on the mean over all its steps; 1 is one update per episode.
    #[serde(default = "one_step")]
    pub batch_episodes: usize,
}

fn yes() -> bool {
    true
}

fn one() -> f32 {
    1.0
}
fn one_step() -> usize {
    1
}
fn per_alpha() -> f32 {
    0.6
}
fn per_beta() -> f32 {
    0.4
}
fn per_beta_steps() -> usize {
    100_000
}
fn per_eps() -> f32 {
    1e-6
}
fn td_lambda() -> f32 {
    0.9
}

impl Config {
    /// Defaults for the algorithm and preset the layers name (for each, the
    /// last one naming it wins), with every layer applied in order, then
    /// validated.
    ///
    /// # Errors
    /// No layer names an algorithm, or a value is out of range.
    pub fn resolve(layers: &[&Overrides]) -> Result<Config, ConfigError> {
        let cfg = Config::resolve_unchecked(layers)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// [`Config::resolve`] without [`Config::validate`]: for a caller that
    /// first refuses the flags the algorithm does not use (so that the
    /// error names the flag given, not a default it conflicts with).
    ///
    /// # Errors
    /// No algorithm, or a preset that is not the algorithm's.
    pub fn resolve_unchecked(layers: &[&Overrides]) -> Result<Config, ConfigError> {
        let algo = layers.iter().rev().find_map(|o| o.algo).ok_or(ConfigError::NoAlgorithm)?;
        let preset = layers.iter().rev().find_map(|o| o.preset).unwrap_or_default();
        let env = layers.iter().rev().find_map(|o| o.env.clone()).unwrap_or(EnvName::Builtin(EnvId::AcrobotV1));
        if preset == Preset::TunedPlus && algo != AlgoId::Dqn {
            return Err(ConfigError::Invalid {
                key: "preset",
                value: format!("tuned-plus with algo {algo}"),
                expected: "table1 or tuned: tuned-plus is dqn's (double DQN, dueling heads, n-step returns)",
            });
        }
        if preset == Preset::ReportCode && algo.is_batched() {
            return Err(ConfigError::Invalid {
                key: "preset",
                value: format!("report-code with algo {algo}"),
                expected: "table1 or tuned: the report's code has no batched actor-critic",
            });
        }
        // The report's future work: its code has no TD(λ)-A2C.
        if preset == Preset::ReportCode && algo == AlgoId::TdLambdaA2c {
            return Err(ConfigError::Invalid {
                key: "preset",
                value: format!("report-code with algo {algo}"),
                expected: "table1 or tuned: the report's code has no TD(λ)-A2C (the report names it as future work)",
            });
        }
        let mut cfg = Config::preset_for(algo, preset, &env);
        for o in layers {
            cfg.apply(o);
        }
        if cfg.env.is_gym() && layers.iter().all(|o| o.bias.is_none()) {
            cfg.bias = true;
        }
        Ok(cfg)
    }

    /// Overwrite every field the overrides set.
    pub fn apply(&mut self, o: &Overrides) {
        macro_rules! set {
            ($($f:ident),*) => { $(if let Some(v) = &o.$f { self.$f = v.clone(); })* };
        }
        macro_rules! set_opt {
            ($($f:ident),*) => { $(if let Some(v) = o.$f { self.$f = Some(v); })* };
        }
        set!(
            algo,
            env,
            seed,
            episodes,
            ema_alpha,
            reinit_after,
            reinit_below,
            hidden,
            bias,
            dropout,
            init,
            activation,
            lr,
            lr_decay,
            gamma,
            loss,
            policy,
            epsilon,
            epsilon_decay,
            epsilon_decay_start,
            epsilon_min,
            epsilon_ladder,
            tau,
            memory_size,
            batch_size,
            target_period,
            learning_starts,
            updates_per_step,
            double,
            dueling,
            n_step,
            prioritized,
            per_alpha,
            per_beta,
            per_beta_steps,
            per_eps,
            shared_net,
            value_coef,
            normalize_returns,
            n_envs,
            n_steps,
            ent_coef,
            gae_lambda,
            clip,
            epochs,
            minibatch,
            normalize_advantage,
            vtrace,
            vtrace_rho_bar,
            vtrace_c_bar,
            discount_actor_loss,
            critic_full_gradient,
            reinit_keeps_adam,
            time_limit_terminal,
            // Actors that never hurt learning
            pg_clip,
            // The stronger DQN's final policy
            target_tau,
            policy_ema,
            // QR-DQN
            quantiles,
            // Exploration schedules (τ decay, VDBE)
            tau_decay,
            tau_min
        );
        set_opt!(until_ema, until_mean100, max_grad_norm, obs_dim, n_actions, critic_layers);
        // Exploration schedules (VDBE)
        set_opt!(vdbe_sigma);
        // The report's future work: TD(λ)-A2C, L1/L2 regularisation.
        set!(lambda);
        // REINFORCE's batch of episodes
        set!(batch_episodes);
        set_opt!(l1, l2);
    }

    /// Observation size and action count of the run's environment.
    ///
    /// # Errors
    /// A `gym:` environment whose sizes were not given (a learner not started
    /// by the launcher).
    pub fn env_shape(&self) -> Result<(usize, usize), ConfigError> {
        match (&self.env, self.obs_dim, self.n_actions) {
            (EnvName::Builtin(id), ..) => Ok(rlcore::env::spec(*id)),
            (EnvName::Gym(_), Some(d), Some(n)) => Ok((d, n)),
            (EnvName::Gym(_), ..) => Err(ConfigError::GymShapeUnknown { env: self.env.to_string() }),
        }
    }

    /// The built-in environment this process can step.
    ///
    /// # Errors
    /// A `gym:` environment: only Python actors step those.
    pub fn builtin_env(&self) -> Result<EnvId, ConfigError> {
        self.env.builtin().ok_or_else(|| ConfigError::GymInProcess { env: self.env.to_string() })
    }

    /// Layer sizes of a network from `obs_dim` inputs to `outputs` outputs.
    pub fn layer_sizes(&self, obs_dim: usize, outputs: usize) -> Vec<usize> {
        let mut sizes = Vec::with_capacity(self.hidden.len() + 2);
        sizes.push(obs_dim);
        sizes.extend_from_slice(&self.hidden);
        sizes.push(outputs);
        sizes
    }
}
/// Why a configuration was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// Neither the file nor the flags name an algorithm.
    #[error(
        "no algorithm given: pass --algo (q, sarsa, dqn, dqn-sarsa, reinforce, mc-a2c, td-a2c, a2c, ppo, td-lambda-a2c) or set algo in the config file"
    )]
    NoAlgorithm,
    /// A value is outside its range.
    #[error("invalid {key} = {value}: expected {expected}")]
    Invalid {
        /// The key.
        key: &'static str,
        /// The value given.
        value: String,
        /// What would have been accepted.
        expected: &'static str,
    },
    /// A flag was given that this run does not use.
    #[error("--{flag} does nothing with --algo {algo}: {why}")]
    Unused {
        /// The flag, without its dashes.
        flag: &'static str,
        /// The run's algorithm.
        algo: AlgoId,
        /// Why it does nothing.
        why: &'static str,
    },
    /// The networks and replay memory would not fit this machine's memory.
    #[error(
        "{key} = {value}: the networks and replay memory would take about {need_gib:.1} GiB, more than this machine's \
         {have_gib:.1} GiB of memory"
    )]
    TooLarge {
        /// The key that takes most of it (`memory_size` or `hidden`).
        key: &'static str,
        /// Its value.
        value: String,
        /// What the run would take.
        need_gib: f64,
        /// The machine's physical memory.
        have_gib: f64,
    },
    /// A `gym:` environment's observations do not fit a transition.
    #[error(
        "{env} has {obs_dim} observation values; a transition carries at most {max} (protocol::OBS_MAX)",
        max = protocol::OBS_MAX
    )]
    ObsTooLarge {
        /// The environment.
        env: String,
        /// Its observation size.
        obs_dim: usize,
    },
    /// A `gym:` environment's sizes are not in the configuration.
    #[error(
        "{env}: its observation size and action count are unknown: start the run with `launcher --env {env} --actors N`, \
         which asks Gymnasium for them and gives them to the learner (keys obs_dim and n_actions)"
    )]
    GymShapeUnknown {
        /// The environment.
        env: String,
    },
    /// A `gym:` environment was to be stepped in this process.
    #[error("{env} is stepped by Python actors only, and this process cannot step it: run it with --actors N (N ≥ 1)")]
    GymInProcess {
        /// The environment.
        env: String,
    },
    /// The config file could not be read.
    #[error("cannot read config file {path}: {reason}")]
    Read {
        /// The file.
        path: String,
        /// The I/O error.
        reason: String,
    },
    /// The config file is not valid.
    #[error("invalid config file {path}: {reason}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message (line, column, key).
        reason: String,
    },
}

#[cfg(test)]
mod tests;
