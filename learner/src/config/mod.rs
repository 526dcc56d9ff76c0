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

pub use overrides::Overrides;
pub use presets::Preset;

use crate::env_name::EnvName;
use protocol::AlgoId;
use rlcore::env::EnvId;
use rlcore::nn::Init;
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
    /// starting at the first return.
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
        cfg.validate()?;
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
            lr,
            lr_decay,
            gamma,
            loss,
            policy,
            epsilon,
            epsilon_decay,
            epsilon_decay_start,
            epsilon_min,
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

    /// Check every value's range.
    ///
    /// # Errors
    /// The first out-of-range value, by key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        fn check(ok: bool, key: &'static str, value: String, expected: &'static str) -> Result<(), ConfigError> {
            if ok { Ok(()) } else { Err(ConfigError::Invalid { key, value, expected }) }
        }
        let unit = |x: f32| (0.0..=1.0).contains(&x);
        self.validate_env()?;
        check(self.episodes > 0, "episodes", self.episodes.to_string(), "at least 1")?;
        check(self.ema_alpha > 0.0 && self.ema_alpha <= 1.0, "ema_alpha", self.ema_alpha.to_string(), "in (0, 1]")?;
        check(self.reinit_below.is_finite(), "reinit_below", self.reinit_below.to_string(), "a finite number")?;
        for (key, u) in [("until_ema", self.until_ema), ("until_mean100", self.until_mean100)] {
            if let Some(u) = u {
                check(u.is_finite(), key, u.to_string(), "a finite number")?;
            }
        }
        check(
            !self.hidden.is_empty() && !self.hidden.contains(&0) && self.hidden.iter().all(|&h| h <= 65_536),
            "hidden",
            format!("{:?}", self.hidden),
            "one or more widths from 1 to 65536",
        )?;
        check((0.0..1.0).contains(&self.dropout), "dropout", self.dropout.to_string(), "in [0, 1)")?;
        check(self.lr > 0.0 && self.lr.is_finite(), "lr", self.lr.to_string(), "a positive number")?;
        check(self.lr_decay > 0.0 && self.lr_decay <= 1.0, "lr_decay", self.lr_decay.to_string(), "in (0, 1]")?;
        check(unit(self.gamma), "gamma", self.gamma.to_string(), "in [0, 1]")?;
        if let Some(n) = self.max_grad_norm {
            check(n > 0.0 && n.is_finite(), "max_grad_norm", n.to_string(), "a positive number")?;
        }
        check(unit(self.epsilon), "epsilon", self.epsilon.to_string(), "in [0, 1]")?;
        check(unit(self.epsilon_decay), "epsilon_decay", self.epsilon_decay.to_string(), "in [0, 1]")?;
        check(
            (0.0..=self.epsilon).contains(&self.epsilon_min),
            "epsilon_min",
            self.epsilon_min.to_string(),
            "from 0 to epsilon",
        )?;
        check(self.tau > 0.0 && self.tau.is_finite(), "tau", self.tau.to_string(), "a positive number")?;
        check(self.memory_size > 0, "memory_size", self.memory_size.to_string(), "at least 1")?;
        check(
            self.batch_size > 0 && self.batch_size <= self.memory_size,
            "batch_size",
            self.batch_size.to_string(),
            "from 1 to memory_size",
        )?;
        check(self.target_period > 0, "target_period", self.target_period.to_string(), "at least 1")?;
        check(
            self.learning_starts <= self.memory_size,
            "learning_starts",
            self.learning_starts.to_string(),
            "at most memory_size",
        )?;
        let ups = self.updates_per_step;
        check(ups > 0.0 && ups <= 64.0, "updates_per_step", ups.to_string(), "in (0, 64]")?;
        check(
            ups == 1.0 || matches!(self.algo, AlgoId::Dqn | AlgoId::DqnSarsa),
            "updates_per_step",
            ups.to_string(),
            "1 for this algorithm (only dqn and dqn-sarsa replay transitions)",
        )?;
        check((1..=255).contains(&self.n_step), "n_step", self.n_step.to_string(), "from 1 to 255")?;
        check(unit(self.per_alpha), "per_alpha", self.per_alpha.to_string(), "in [0, 1]")?;
        check(unit(self.per_beta), "per_beta", self.per_beta.to_string(), "in [0, 1]")?;
        check(self.per_beta_steps > 0, "per_beta_steps", self.per_beta_steps.to_string(), "at least 1")?;
        check(
            self.per_eps > 0.0 && self.per_eps.is_finite(),
            "per_eps",
            self.per_eps.to_string(),
            "a positive number",
        )?;
        check(self.value_coef >= 0.0 && self.value_coef.is_finite(), "value_coef", self.value_coef.to_string(), "≥ 0")?;
        check((1..=4096).contains(&self.n_envs), "n_envs", self.n_envs.to_string(), "from 1 to 4096")?;
        check((1..=65_536).contains(&self.n_steps), "n_steps", self.n_steps.to_string(), "from 1 to 65536")?;
        check(
            self.n_steps * self.n_envs <= 1 << 20,
            "n_steps",
            self.n_steps.to_string(),
            "at most 1048576 / n_envs (a rollout of n_steps × n_envs steps is held in memory)",
        )?;
        check(self.ent_coef >= 0.0 && self.ent_coef.is_finite(), "ent_coef", self.ent_coef.to_string(), "≥ 0")?;
        check(unit(self.gae_lambda), "gae_lambda", self.gae_lambda.to_string(), "in [0, 1]")?;
        check(self.clip > 0.0 && self.clip.is_finite(), "clip", self.clip.to_string(), "a positive number")?;
        check((1..=1000).contains(&self.epochs), "epochs", self.epochs.to_string(), "from 1 to 1000")?;
        check(self.minibatch > 0, "minibatch", self.minibatch.to_string(), "at least 1")?;
        for (key, bar) in [("vtrace_rho_bar", self.vtrace_rho_bar), ("vtrace_c_bar", self.vtrace_c_bar)] {
            check(bar > 0.0 && bar.is_finite(), key, bar.to_string(), "a positive number")?;
        }
        // Actors that never hurt learning
        check(self.pg_clip >= 0.0 && self.pg_clip.is_finite(), "pg_clip", self.pg_clip.to_string(), "≥ 0 (0: none)")?;
        check(
            (1..=1000).contains(&self.batch_episodes),
            "batch_episodes",
            self.batch_episodes.to_string(),
            "from 1 to 1000",
        )?;
        self.validate_report_code_keys()?;
        // The stronger DQN's final policy
        check(
            self.target_tau > 0.0 && self.target_tau <= 1.0,
            "target_tau",
            self.target_tau.to_string(),
            "in (0, 1] (1: hard copies)",
        )?;
        check((0.0..1.0).contains(&self.policy_ema), "policy_ema", self.policy_ema.to_string(), "in [0, 1) (0: off)")?;
        // QR-DQN
        check(self.quantiles <= 256, "quantiles", self.quantiles.to_string(), "from 0 (off) to 256")?;
        check(
            self.quantiles == 0 || (self.algo == AlgoId::Dqn && !self.dueling),
            "quantiles",
            self.quantiles.to_string(),
            "0 for this configuration (quantile heads are dqn's, and not with dueling heads)",
        )?;
        self.validate_exploration_keys()?;
        self.validate_future_work_keys()
    }

    /// τ's decay and VDBE: their ranges, and each only with the behaviour
    /// policy it schedules (a value agent's softmax, a value agent's ε-greedy).
    fn validate_exploration_keys(&self) -> Result<(), ConfigError> {
        let invalid = |key, value: String, expected| Err(ConfigError::Invalid { key, value, expected });
        let value_agent = !self.algo.is_policy_gradient();
        let d = self.tau_decay;
        if !(d > 0.0 && d <= 1.0) {
            return invalid("tau_decay", d.to_string(), "in (0, 1]");
        }
        if !(self.tau_min >= 0.0 && self.tau_min <= self.tau) {
            return invalid("tau_min", self.tau_min.to_string(), "from 0 to tau");
        }
        if d < 1.0 && !(value_agent && self.policy == PolicyKind::Softmax) {
            return invalid(
                "tau_decay",
                d.to_string(),
                "1 (no decay): τ decays only for a value agent's softmax behaviour policy (q, sarsa, dqn, dqn-sarsa with policy = softmax)",
            );
        }
        if let Some(sigma) = self.vdbe_sigma {
            if !(sigma > 0.0 && sigma.is_finite()) {
                return invalid("vdbe_sigma", sigma.to_string(), "a positive number");
            }
            if !(value_agent && self.policy == PolicyKind::EpsilonGreedy) {
                return invalid(
                    "vdbe_sigma",
                    sigma.to_string(),
                    "unset: VDBE adapts ε, so only a value agent's ε-greedy behaviour policy (q, sarsa, dqn, dqn-sarsa) has one",
                );
            }
        }
        Ok(())
    }

    /// TD(λ)-A2C's λ and the weight penalties (the report's future work).
    fn validate_future_work_keys(&self) -> Result<(), ConfigError> {
        if !(0.0..=1.0).contains(&self.lambda) {
            return Err(ConfigError::Invalid { key: "lambda", value: self.lambda.to_string(), expected: "in [0, 1]" });
        }
        for (key, c) in [("l1", self.l1), ("l2", self.l2)] {
            if let Some(c) = c
                && !(c > 0.0 && c.is_finite())
            {
                return Err(ConfigError::Invalid {
                    key,
                    value: c.to_string(),
                    expected: "a positive number (leave the key out for no penalty)",
                });
            }
        }
        if self.algo == AlgoId::TdLambdaA2c && self.shared_net {
            return Err(ConfigError::Invalid {
                key: "shared_net",
                value: "true".into(),
                expected: "false with td-lambda-a2c: its actor and critic carry a trace each, over a network each",
            });
        }
        Ok(())
    }

    /// The keys of the report's code against the agent they change: each
    /// does something only where its doc says.
    fn validate_report_code_keys(&self) -> Result<(), ConfigError> {
        let separate_critic = matches!(self.algo, AlgoId::McA2c | AlgoId::TdA2c) && !self.shared_net;
        if let Some(n) = self.critic_layers {
            if !separate_critic {
                return Err(ConfigError::Invalid {
                    key: "critic_layers",
                    value: n.to_string(),
                    expected: "unset: only mc-a2c and td-a2c without shared_net have a critic network of their own",
                });
            }
            if !(1..=self.hidden.len()).contains(&n) {
                return Err(ConfigError::Invalid {
                    key: "critic_layers",
                    value: n.to_string(),
                    expected: "from 1 to the number of hidden layers",
                });
            }
        }
        let td = self.algo == AlgoId::TdA2c;
        if self.discount_actor_loss && !td {
            return Err(ConfigError::Invalid {
                key: "discount_actor_loss",
                value: "true".into(),
                expected: "false: only td-a2c steps its actor once per step t",
            });
        }
        if self.critic_full_gradient && !(td && separate_critic) {
            return Err(ConfigError::Invalid {
                key: "critic_full_gradient",
                value: "true".into(),
                expected: "false: only td-a2c with a critic network of its own (no shared_net) bootstraps its critic",
            });
        }
        if self.critic_full_gradient && self.vtrace {
            return Err(ConfigError::Invalid {
                key: "critic_full_gradient",
                value: "true".into(),
                expected: "false with vtrace: V-trace's target is not differentiated through V(s') (report-code sets vtrace = false)",
            });
        }
        if self.normalize_returns && !matches!(self.algo, AlgoId::Reinforce | AlgoId::McA2c) {
            return Err(ConfigError::Invalid {
                key: "normalize_returns",
                value: "true".into(),
                expected: "false: only reinforce and mc-a2c learn from episode returns",
            });
        }
        Ok(())
    }

    /// The environment's sizes against `obs_dim`/`n_actions`: a built-in has
    /// its own (the keys are refused), a `gym:` one's must fit the wire
    /// (1 to [`protocol::OBS_MAX`] observations, 1 to [`protocol::ACTIONS_MAX`] actions).
    fn validate_env(&self) -> Result<(), ConfigError> {
        if self.env.is_gym() {
            if let Some(d) = self.obs_dim
                && !(1..=protocol::OBS_MAX).contains(&d)
            {
                return Err(ConfigError::ObsTooLarge { env: self.env.to_string(), obs_dim: d });
            }
            if let Some(n) = self.n_actions
                && !(1..=protocol::ACTIONS_MAX).contains(&n)
            {
                return Err(ConfigError::Invalid {
                    key: "n_actions",
                    value: n.to_string(),
                    expected: "from 1 to 256 discrete actions (protocol::ACTIONS_MAX)",
                });
            }
        } else {
            for (key, v) in [("obs_dim", self.obs_dim), ("n_actions", self.n_actions)] {
                if let Some(v) = v {
                    return Err(ConfigError::Invalid {
                        key,
                        value: v.to_string(),
                        expected: "unset: a built-in environment has its own sizes (only the launcher sets this key, for gym: environments)",
                    });
                }
            }
        }
        Ok(())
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
mod tests {
    use super::*;

    #[test]
    fn table_one_defaults() {
        let q = Config::defaults(AlgoId::Sarsa);
        assert_eq!((q.lr, q.lr_decay, q.hidden.clone(), q.bias, q.epsilon), (1e-4, 0.999, vec![32], false, 0.3));
        let d = Config::defaults(AlgoId::Dqn);
        assert_eq!((d.hidden.clone(), d.memory_size, d.batch_size, d.target_period), (vec![256, 256], 10_000, 32, 200));
        assert_eq!((d.epsilon_decay, d.epsilon_decay_start, d.gamma), (0.995, 400, 0.99));
        let a = Config::defaults(AlgoId::TdA2c);
        assert_eq!(
            (a.lr, a.hidden.clone(), a.policy, a.tau, a.dropout),
            (1e-3, vec![512, 512], PolicyKind::Softmax, 1.0, 0.0)
        );
        for &algo in AlgoId::ALL {
            Config::defaults(algo).validate().unwrap();
        }
    }

    #[test]
    fn a_preset_sets_the_defaults_and_later_layers_still_win() {
        for &algo in AlgoId::ALL {
            Config::tuned(algo).validate().unwrap();
        }
        let file: Overrides = toml::from_str("algo = \"dqn\"\npreset = \"tuned\"").unwrap();
        let flags = Overrides { batch_size: Some(16), ..Overrides::default() };
        let cfg = Config::resolve(&[&file, &flags]).unwrap();
        assert_eq!((cfg.hidden.clone(), cfg.target_period, cfg.batch_size), (vec![64, 64], 250, 16));
        let table1 = Config::resolve(&[&Overrides { algo: Some(AlgoId::Dqn), ..Overrides::default() }]).unwrap();
        assert_eq!(table1, Config::defaults(AlgoId::Dqn));
        assert!(toml::from_str::<Overrides>("preset = \"fast\"").is_err());
    }

    #[test]
    fn the_tuned_preset_of_dqn_on_cartpole_is_its_own_and_flags_still_win() {
        let file: Overrides = toml::from_str("algo = \"dqn\"\npreset = \"tuned\"\nenv = \"gym:CartPole-v1\"").unwrap();
        let cfg = Config::resolve(&[&file]).unwrap();
        assert_eq!(
            (cfg.hidden.clone(), cfg.target_period, cfg.memory_size, cfg.updates_per_step, cfg.lr_decay, cfg.bias),
            (vec![256, 256], 128, 100_000, 0.5, 0.997, true)
        );
        assert_eq!((cfg.epsilon, cfg.epsilon_decay, cfg.epsilon_decay_start), (1.0, 0.97, 0));
        let flags = Overrides { target_period: Some(250), ..Overrides::default() };
        assert_eq!(Config::resolve(&[&file, &flags]).unwrap().target_period, 250);
        // Another env, another algorithm or Table 1: no CartPole settings.
        let other: Overrides = toml::from_str("algo = \"dqn\"\npreset = \"tuned\"\nenv = \"gym:Acrobot-v1\"").unwrap();
        assert_eq!(Config::resolve(&[&other]).unwrap().hidden, vec![64, 64]);
        let a2c = Overrides { algo: Some(AlgoId::TdA2c), ..Overrides::default() };
        assert_eq!(Config::resolve(&[&file, &a2c]).unwrap().hidden, vec![64]);
        let table1 = Overrides { preset: Some(Preset::Table1), ..Overrides::default() };
        assert_eq!(Config::resolve(&[&file, &table1]).unwrap().target_period, 200);
        Config::tuned_for(AlgoId::Dqn, &"gym:CartPole-v1".parse().unwrap()).unwrap().validate().unwrap();
    }

    #[test]
    fn layers_apply_in_order() {
        let file: Overrides =
            toml::from_str("algo = \"td-a2c\"\nhidden = [32, 32]\nlr = 0.01\nshared_net = true").unwrap();
        let flags = Overrides { lr: Some(0.002), until_ema: Some(-75.0), ..Overrides::default() };
        let cfg = Config::resolve(&[&file, &flags]).unwrap();
        assert_eq!(cfg.algo, AlgoId::TdA2c);
        assert_eq!(cfg.hidden, vec![32, 32]);
        assert_eq!(cfg.lr, 0.002);
        assert!(cfg.shared_net);
        assert_eq!(cfg.until_ema, Some(-75.0));
    }

    #[test]
    fn a_bad_key_or_value_is_a_clear_error() {
        let err = toml::from_str::<Overrides>("algo = \"dqn\"\nlearning_rate = 0.1").unwrap_err().to_string();
        assert!(err.contains("unknown field `learning_rate`"), "{err}");
        let err = toml::from_str::<Overrides>("algo = \"trpo\"").unwrap_err().to_string();
        assert!(err.contains("unknown variant `trpo`"), "{err}");
        let err = toml::from_str::<Overrides>("batch_size = -3").unwrap_err().to_string();
        assert!(err.contains("batch_size"), "{err}");
        let bad = Overrides { algo: Some(AlgoId::Dqn), gamma: Some(1.5), ..Overrides::default() };
        let err = Config::resolve(&[&bad]).unwrap_err();
        assert_eq!(err.to_string(), "invalid gamma = 1.5: expected in [0, 1]");
        assert_eq!(Config::resolve(&[&Overrides::default()]).unwrap_err(), ConfigError::NoAlgorithm);
        let bad = Overrides { algo: Some(AlgoId::Dqn), learning_starts: Some(20_000), ..Overrides::default() };
        assert!(matches!(Config::resolve(&[&bad]), Err(ConfigError::Invalid { key: "learning_starts", .. })));
    }

    #[test]
    fn the_stronger_dqn_flags_are_refused_where_they_do_nothing() {
        let resolve = |o: &Overrides| Config::resolve(&[o]).and_then(|c| o.refuse_unused(&c).map(|()| c));
        let dqn = Overrides { algo: Some(AlgoId::Dqn), ..Overrides::default() };
        let all = Overrides {
            double: Some(true),
            dueling: Some(true),
            n_step: Some(3),
            prioritized: Some(true),
            per_alpha: Some(0.5),
            per_beta: Some(0.6),
            per_beta_steps: Some(5000),
            per_eps: Some(1e-3),
            ..dqn.clone()
        };
        let cfg = resolve(&all).unwrap();
        assert!(cfg.double && cfg.dueling && cfg.prioritized);
        assert_eq!(
            (cfg.n_step, cfg.per_alpha, cfg.per_beta, cfg.per_beta_steps, cfg.per_eps),
            (3, 0.5, 0.6, 5000, 1e-3)
        );
        let err = |o: Overrides| resolve(&o).unwrap_err().to_string();
        let e = err(Overrides { algo: Some(AlgoId::Q), n_step: Some(3), ..Overrides::default() });
        assert!(e.starts_with("--n-step does nothing with --algo q"), "{e}");
        let e = err(Overrides { algo: Some(AlgoId::DqnSarsa), double: Some(true), ..Overrides::default() });
        assert!(e.starts_with("--double does nothing with --algo dqn-sarsa"), "{e}");
        let e = err(Overrides { double: Some(true), target_period: Some(1), ..dqn.clone() });
        assert!(e.contains("--double does nothing") && e.contains("--target-period 1"), "{e}");
        let e = err(Overrides { per_beta: Some(0.5), ..dqn.clone() });
        assert!(e.starts_with("--per-beta does nothing with --algo dqn: replay is not --prioritized"), "{e}");
        let e = err(Overrides { n_step: Some(0), ..dqn.clone() });
        assert_eq!(e, "invalid n_step = 0: expected from 1 to 255");
        let e = err(Overrides { n_step: Some(256), ..dqn.clone() });
        assert_eq!(e, "invalid n_step = 256: expected from 1 to 255");
        let e = err(Overrides { prioritized: Some(true), per_alpha: Some(1.5), ..dqn.clone() });
        assert_eq!(e, "invalid per_alpha = 1.5: expected in [0, 1]");
        let e = err(Overrides { prioritized: Some(true), per_eps: Some(0.0), ..dqn.clone() });
        assert_eq!(e, "invalid per_eps = 0: expected a positive number");
        // A config written before these keys existed still reads, with each off.
        let old = toml::to_string(&Config::defaults(AlgoId::Dqn)).unwrap();
        let old: String = old
            .lines()
            .filter(|l| !l.starts_with("double ") && !l.starts_with("n_step "))
            .collect::<Vec<_>>()
            .join("\n");
        let back: Config = toml::from_str(&old).unwrap();
        assert_eq!((back.double, back.n_step), (false, 1));
    }

    #[test]
    fn tuned_plus_is_the_tuned_dqn_with_the_parts_that_helped_and_dqn_only() {
        let o = Overrides { algo: Some(AlgoId::Dqn), preset: Some(Preset::TunedPlus), ..Overrides::default() };
        let cfg = Config::resolve(&[&o]).unwrap();
        let tuned = Config::tuned(AlgoId::Dqn);
        assert_eq!((cfg.n_step, cfg.double, cfg.dueling, cfg.prioritized), (3, true, true, false));
        assert_eq!((cfg.lr_decay, cfg.batch_size), (0.998, 128));
        let undone = Config { n_step: 1, double: false, dueling: false, lr_decay: 1.0, batch_size: 64, ..cfg.clone() };
        assert_eq!(undone, tuned);
        assert_eq!("tuned-plus".parse::<Preset>(), Ok(Preset::TunedPlus));
        let e = Config::resolve(&[&Overrides { algo: Some(AlgoId::TdA2c), ..o }]).unwrap_err().to_string();
        assert!(e.starts_with("invalid preset = tuned-plus with algo td-a2c"), "{e}");
    }

    #[test]
    fn a_missing_file_names_the_path() {
        let err = Overrides::from_toml_file(std::path::Path::new("/nonexistent/x.toml")).unwrap_err().to_string();
        assert!(err.starts_with("cannot read config file /nonexistent/x.toml"), "{err}");
    }

    #[test]
    fn a_gym_env_takes_its_sizes_from_the_launcher_and_defaults_to_biases() {
        let file: Overrides = toml::from_str("algo = \"dqn\"\nenv = \"gym:CartPole-v1\"").unwrap();
        let cfg = Config::resolve(&[&file]).unwrap();
        assert_eq!((cfg.env.as_str(), cfg.bias), ("gym:CartPole-v1", true));
        let err = cfg.env_shape().unwrap_err().to_string();
        assert!(err.contains("start the run with `launcher --env gym:CartPole-v1 --actors N`"), "{err}");
        assert!(cfg.builtin_env().unwrap_err().to_string().contains("stepped by Python actors only"));
        let no_bias = Overrides { bias: Some(false), ..Overrides::default() };
        assert!(!Config::resolve(&[&file, &no_bias]).unwrap().bias);
        // What the launcher writes after `rl_actor describe`, read back as the learner reads it.
        let described = Config { obs_dim: Some(4), n_actions: Some(2), ..cfg };
        let text = toml::to_string(&described).unwrap();
        let back = Config::resolve(&[&toml::from_str::<Overrides>(&text).unwrap()]).unwrap();
        assert_eq!((back.env_shape(), &back), (Ok((4, 2)), &described));
    }

    #[test]
    fn sizes_that_do_not_fit_are_refused() {
        let gym = |extra: &str| {
            let text = format!("algo = \"dqn\"\nenv = \"gym:Foo-v0\"\n{extra}");
            Config::resolve(&[&toml::from_str::<Overrides>(&text).unwrap()])
        };
        let err = gym("obs_dim = 1025\nn_actions = 2").unwrap_err().to_string();
        assert_eq!(
            err,
            "gym:Foo-v0 has 1025 observation values; a transition carries at most 1024 (protocol::OBS_MAX)"
        );
        assert!(gym("obs_dim = 1024\nn_actions = 256").is_ok(), "the largest a transition carries");
        assert!(matches!(gym("obs_dim = 4\nn_actions = 257"), Err(ConfigError::Invalid { key: "n_actions", .. })));
        assert!(matches!(gym("obs_dim = 0\nn_actions = 2"), Err(ConfigError::ObsTooLarge { obs_dim: 0, .. })));
        assert!(matches!(gym("obs_dim = 4\nn_actions = 0"), Err(ConfigError::Invalid { key: "n_actions", .. })));
        let builtin: Overrides = toml::from_str("algo = \"dqn\"\nobs_dim = 6").unwrap();
        let err = Config::resolve(&[&builtin]).unwrap_err().to_string();
        assert!(err.starts_with("invalid obs_dim = 6: expected unset: a built-in environment"), "{err}");
    }

    // Actors that never hurt learning
    #[test]
    fn pg_clip_is_mc_a2c_s_by_default_and_refused_where_it_does_nothing() {
        let algo = |a: AlgoId| Overrides { algo: Some(a), preset: Some(Preset::Tuned), ..Overrides::default() };
        let resolve = |o: &Overrides| Config::resolve(&[o]).and_then(|c| o.refuse_unused(&c).map(|()| c));
        assert_eq!(resolve(&algo(AlgoId::McA2c)).unwrap().pg_clip, 0.2);
        assert_eq!(resolve(&algo(AlgoId::Reinforce)).unwrap().pg_clip, 0.0);
        let set = |a: AlgoId, eps: f32| resolve(&Overrides { pg_clip: Some(eps), ..algo(a) });
        assert_eq!(set(AlgoId::Reinforce, 0.1).unwrap().pg_clip, 0.1);
        let e = set(AlgoId::TdA2c, 0.1).unwrap_err().to_string();
        assert!(e.starts_with("--pg-clip does nothing with --algo td-a2c"), "{e}");
        let e = set(AlgoId::McA2c, -0.1).unwrap_err().to_string();
        assert_eq!(e, "invalid pg_clip = -0.1: expected ≥ 0 (0: none)");
        assert!(set(AlgoId::McA2c, f32::NAN).is_err());
        // A config written before the key existed still reads, with no trust region.
        let old = toml::to_string(&Config::tuned(AlgoId::McA2c)).unwrap();
        let old: String = old.lines().filter(|l| !l.starts_with("pg_clip ")).collect::<Vec<_>>().join("\n");
        assert_eq!(toml::from_str::<Config>(&old).unwrap().pg_clip, 0.0);
    }

    /// REINFORCE's batch of episodes: 4 in the tuned preset, 1 in Table 1
    /// and the report's code; refused for every other agent and out of
    /// [1, 1000]; a config written before the key existed reads with 1.
    #[test]
    fn batch_episodes_is_tuned_reinforce_s_and_refused_where_it_does_nothing() {
        let algo = |a: AlgoId, p: Preset| Overrides { algo: Some(a), preset: Some(p), ..Overrides::default() };
        let resolve = |o: &Overrides| Config::resolve(&[o]).and_then(|c| o.refuse_unused(&c).map(|()| c));
        assert_eq!(resolve(&algo(AlgoId::Reinforce, Preset::Tuned)).unwrap().batch_episodes, 4);
        for p in [Preset::Table1, Preset::ReportCode] {
            assert_eq!(resolve(&algo(AlgoId::Reinforce, p)).unwrap().batch_episodes, 1, "{p:?}");
        }
        let tuned = Config::tuned(AlgoId::Reinforce);
        assert_eq!((tuned.hidden.clone(), tuned.lr, tuned.normalize_returns), (vec![64], 5e-3, true));
        for &a in AlgoId::ALL {
            assert!(a == AlgoId::Reinforce || Config::tuned(a).batch_episodes == 1, "{a:?}");
        }
        let set = |a: AlgoId, k: usize| resolve(&Overrides { batch_episodes: Some(k), ..algo(a, Preset::Tuned) });
        assert_eq!(set(AlgoId::Reinforce, 8).unwrap().batch_episodes, 8);
        let e = set(AlgoId::McA2c, 4).unwrap_err().to_string();
        assert!(e.starts_with("--batch-episodes does nothing with --algo mc-a2c"), "{e}");
        let e = set(AlgoId::Reinforce, 0).unwrap_err().to_string();
        assert_eq!(e, "invalid batch_episodes = 0: expected from 1 to 1000");
        let old = toml::to_string(&Config::tuned(AlgoId::Reinforce)).unwrap();
        let old: String = old.lines().filter(|l| !l.starts_with("batch_episodes ")).collect::<Vec<_>>().join("\n");
        assert_eq!(toml::from_str::<Config>(&old).unwrap().batch_episodes, 1);
    }

    /// The report's future work: `--lambda` for td-lambda-a2c only and in
    /// [0, 1]; `--l1`/`--l2` for every agent, positive; the report's code has
    /// no TD(λ)-A2C; a config written before these keys reads with them off.
    #[test]
    fn the_td_lambda_and_penalty_keys_are_checked() {
        let resolve = |o: &Overrides| Config::resolve(&[o]).and_then(|c| o.refuse_unused(&c).map(|()| c));
        let tdl = Overrides { algo: Some(AlgoId::TdLambdaA2c), ..Overrides::default() };
        let cfg = resolve(&Overrides { lambda: Some(0.5), l2: Some(1e-3), ..tdl.clone() }).unwrap();
        assert_eq!((cfg.lambda, cfg.l1, cfg.l2, cfg.hidden.clone()), (0.5, None, Some(1e-3), vec![512, 512]));
        assert_eq!(Config::defaults(AlgoId::TdLambdaA2c).lambda, 0.9);
        let err = |o: Overrides| resolve(&o).unwrap_err().to_string();
        let e = err(Overrides { algo: Some(AlgoId::TdA2c), lambda: Some(0.5), ..Overrides::default() });
        assert!(e.starts_with("--lambda does nothing with --algo td-a2c"), "{e}");
        assert_eq!(err(Overrides { lambda: Some(1.5), ..tdl.clone() }), "invalid lambda = 1.5: expected in [0, 1]");
        for algo in [AlgoId::Dqn, AlgoId::Reinforce, AlgoId::Ppo] {
            let o = Overrides { algo: Some(algo), l1: Some(1e-4), l2: Some(1e-3), ..Overrides::default() };
            assert_eq!(resolve(&o).unwrap().l1, Some(1e-4), "{algo}");
        }
        for (l1, l2, key) in [(Some(0.0), None, "l1"), (None, Some(-1e-3), "l2"), (Some(f32::NAN), None, "l1")] {
            let e = err(Overrides { l1, l2, ..tdl.clone() });
            assert!(e.starts_with(&format!("invalid {key} = ")) && e.contains("a positive number"), "{e}");
        }
        let e = err(Overrides { preset: Some(Preset::ReportCode), ..tdl.clone() });
        assert!(e.starts_with("invalid preset = report-code with algo td-lambda-a2c"), "{e}");
        let e = err(Overrides { shared_net: Some(true), ..tdl });
        assert!(e.starts_with("invalid shared_net = true"), "{e}");
        let old = toml::to_string(&Config::defaults(AlgoId::McA2c)).unwrap();
        let old: String = old.lines().filter(|l| !l.starts_with("lambda ")).collect::<Vec<_>>().join("\n");
        let back: Config = toml::from_str(&old).unwrap();
        assert_eq!(back, Config::defaults(AlgoId::McA2c));
    }

    #[test]
    fn a_built_in_config_serialises_as_before() {
        let text = toml::to_string(&Config::defaults(AlgoId::Dqn)).unwrap();
        assert!(text.contains("env = \"acrobot-v1\"") && !text.contains("obs_dim") && !text.contains("n_actions"));
        assert!(!Config::defaults(AlgoId::Dqn).bias);
    }

    // The stronger DQN's final policy
    #[test]
    fn the_final_policy_keys_are_dqns_and_in_range() {
        let resolve = |o: &Overrides| Config::resolve(&[o]).and_then(|c| o.refuse_unused(&c).map(|()| c));
        let dqn = Overrides { algo: Some(AlgoId::Dqn), ..Overrides::default() };
        let cfg = resolve(&dqn).unwrap();
        assert_eq!((cfg.target_tau, cfg.policy_ema), (1.0, 0.0), "off by default");
        let cfg = resolve(&Overrides { target_tau: Some(0.05), policy_ema: Some(1e-4), ..dqn.clone() }).unwrap();
        assert_eq!((cfg.target_tau, cfg.policy_ema), (0.05, 1e-4));
        let err = |o: Overrides| resolve(&o).unwrap_err().to_string();
        let e = err(Overrides { algo: Some(AlgoId::Q), target_tau: Some(0.5), ..Overrides::default() });
        assert!(e.starts_with("--target-tau does nothing with --algo q"), "{e}");
        let e = err(Overrides { algo: Some(AlgoId::TdA2c), policy_ema: Some(0.01), ..Overrides::default() });
        assert!(e.starts_with("--policy-ema does nothing with --algo td-a2c"), "{e}");
        let e = err(Overrides { target_tau: Some(0.5), target_period: Some(1), ..dqn.clone() });
        assert!(e.contains("--target-tau does nothing") && e.contains("--target-period 1"), "{e}");
        assert_eq!(
            err(Overrides { target_tau: Some(0.0), ..dqn.clone() }),
            "invalid target_tau = 0: expected in (0, 1] (1: hard copies)"
        );
        assert!(err(Overrides { target_tau: Some(f32::NAN), ..dqn.clone() }).starts_with("invalid target_tau = NaN"));
        assert_eq!(
            err(Overrides { policy_ema: Some(1.0), ..dqn.clone() }),
            "invalid policy_ema = 1: expected in [0, 1) (0: off)"
        );
        assert!(err(Overrides { policy_ema: Some(-0.1), ..dqn.clone() }).starts_with("invalid policy_ema = -0.1"));
        // A config file written before these keys existed reads with both off.
        let text = toml::to_string(&Config::defaults(AlgoId::Dqn)).unwrap();
        let old: String = text
            .lines()
            .filter(|l| !l.starts_with("target_tau") && !l.starts_with("policy_ema"))
            .map(|l| format!("{l}\n"))
            .collect();
        assert_ne!(old, text);
        let back: Config = toml::from_str(&old).unwrap();
        assert_eq!((back.target_tau, back.policy_ema), (1.0, 0.0));
    }

    // QR-DQN (issue 14)
    #[test]
    fn quantiles_are_dqns_without_dueling_heads_and_an_older_config_reads_without_them() {
        let resolve = |o: &Overrides| Config::resolve(&[o]).and_then(|c| o.refuse_unused(&c).map(|()| c));
        let dqn = Overrides { algo: Some(AlgoId::Dqn), ..Overrides::default() };
        assert_eq!(resolve(&dqn).unwrap().quantiles, 0, "off by default");
        assert_eq!(resolve(&Overrides { quantiles: Some(25), ..dqn.clone() }).unwrap().quantiles, 25);
        let err = |o: Overrides| resolve(&o).unwrap_err().to_string();
        let e = err(Overrides { algo: Some(AlgoId::Sarsa), quantiles: Some(5), ..Overrides::default() });
        assert!(e.contains("quantiles"), "{e}");
        let e = err(Overrides { dueling: Some(true), quantiles: Some(5), ..dqn.clone() });
        assert!(e.contains("not with dueling heads"), "{e}");
        let e = err(Overrides { quantiles: Some(257), ..dqn.clone() });
        assert!(e.starts_with("invalid quantiles = 257"), "{e}");
        let text = toml::to_string(&Config::defaults(AlgoId::Dqn)).unwrap();
        let old: String = text.lines().filter(|l| !l.starts_with("quantiles")).map(|l| format!("{l}\n")).collect();
        assert_ne!(old, text);
        assert_eq!(toml::from_str::<Config>(&old).unwrap().quantiles, 0);
    }

    #[test]
    fn the_exploration_schedules_are_off_by_default_and_an_older_config_still_reads() {
        let cfg = Config::defaults(AlgoId::Sarsa);
        assert_eq!((cfg.tau_decay, cfg.tau_min, cfg.vdbe_sigma), (1.0, 0.0, None));
        let old = toml::to_string(&cfg).unwrap();
        let old: String = old
            .lines()
            .filter(|l| !l.starts_with("tau_decay ") && !l.starts_with("tau_min "))
            .collect::<Vec<_>>()
            .join("\n");
        assert_eq!(toml::from_str::<Config>(&old).unwrap(), cfg);
        let on = |text: &str| Config::resolve(&[&toml::from_str::<Overrides>(text).unwrap()]);
        let cfg = on("algo = \"dqn\"\npolicy = \"softmax\"\ntau = 2.0\ntau_decay = 0.9\ntau_min = 0.2").unwrap();
        assert_eq!((cfg.tau, cfg.tau_decay, cfg.tau_min), (2.0, 0.9, 0.2));
        assert_eq!(on("algo = \"q\"\nvdbe_sigma = 0.5").unwrap().vdbe_sigma, Some(0.5));
        let err = on("algo = \"q\"\npolicy = \"softmax\"\ntau = 1.0\ntau_decay = 0.9\ntau_min = 2.0").unwrap_err();
        assert_eq!(err.to_string(), "invalid tau_min = 2: expected from 0 to tau");
        assert!(matches!(on("algo = \"mc-a2c\"\ntau_decay = 0.9"), Err(ConfigError::Invalid { key: "tau_decay", .. })));
        assert!(matches!(on("algo = \"dqn\"\nvdbe_sigma = -1.0"), Err(ConfigError::Invalid { key: "vdbe_sigma", .. })));
    }
}
