//! [`Config::validate`]: every key's range, and each key only with the agent,
//! policy or environment that reads it.

use super::{Config, ConfigError};
use protocol::AlgoId;
use rlcore::policy::PolicyKind;

/// This machine's physical memory in bytes (infinite if it cannot be told).
fn physical_memory() -> f64 {
    // SAFETY: sysconf reads a system constant; it has no preconditions.
    let (pages, page) = unsafe { (libc::sysconf(libc::_SC_PHYS_PAGES), libc::sysconf(libc::_SC_PAGESIZE)) };
    if pages > 0 && page > 0 { pages as f64 * page as f64 } else { f64::INFINITY }
}

/// `Ok` if `ok`, else the error that names `key`, its `value` and what was
/// `expected`: the one shape of every refusal here.
fn check(ok: bool, key: &'static str, value: String, expected: &'static str) -> Result<(), ConfigError> {
    if ok { Ok(()) } else { Err(ConfigError::Invalid { key, value, expected }) }
}

impl Config {
    /// Check every value's range.
    ///
    /// # Errors
    /// The first out-of-range value, by key.
    pub fn validate(&self) -> Result<(), ConfigError> {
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
        check(
            (0.0..=protocol::spec::LADDER_MAX).contains(&self.epsilon_ladder),
            "epsilon_ladder",
            self.epsilon_ladder.to_string(),
            "from 0 to 100",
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
        check(
            self.algo != AlgoId::Ppo || self.minibatch <= self.n_steps * self.n_envs,
            "minibatch",
            self.minibatch.to_string(),
            "at most a rollout, n_steps × n_envs steps (a larger one would be the whole rollout)",
        )?;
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
        self.validate_future_work_keys()?;
        self.validate_footprint()
    }

    /// What the run's networks and replay memory would take, refused when it
    /// is more than the machine's physical memory (a clear error now, not an
    /// aborted allocation later). Counted, roughly from above: every network
    /// parameter eight times over (online, target, gradient, Adam's two
    /// moments, an average, a second network of an actor-critic, a copy in
    /// flight), 4 bytes each; and for the replaying agents a transition of
    /// `2 · obs_dim + 8` values per memory slot. A `gym:` environment whose
    /// sizes are not known yet passes (the launcher validates again with them).
    fn validate_footprint(&self) -> Result<(), ConfigError> {
        let (obs_dim, n_actions) = match (self.env.builtin(), self.obs_dim, self.n_actions) {
            (Some(id), ..) => rlcore::env::spec(id),
            (None, Some(o), Some(n)) => (o, n),
            _ => return Ok(()),
        };
        let outputs = n_actions * self.quantiles.max(1) + 1;
        let sizes = self.layer_sizes(obs_dim, outputs);
        let params: f64 = sizes.windows(2).map(|w| (w[0] as f64 + 1.0) * w[1] as f64).sum();
        let networks = params * 8.0 * 4.0;
        let replays = matches!(self.algo, AlgoId::Dqn | AlgoId::DqnSarsa);
        let replay = if replays { self.memory_size as f64 * (2.0 * obs_dim as f64 + 8.0) * 4.0 } else { 0.0 };
        let have = physical_memory();
        if networks + replay <= have {
            return Ok(());
        }
        let gib = |b: f64| b / f64::from(1u32 << 30);
        let (key, value) = if replay > networks {
            ("memory_size", self.memory_size.to_string())
        } else {
            ("hidden", format!("{:?}", self.hidden))
        };
        Err(ConfigError::TooLarge { key, value, need_gib: gib(networks + replay), have_gib: gib(have) })
    }

    /// τ's decay and VDBE: their ranges, and each only with the behaviour
    /// policy it schedules (a value agent's softmax, a value agent's ε-greedy).
    fn validate_exploration_keys(&self) -> Result<(), ConfigError> {
        let value_agent = !self.algo.is_policy_gradient();
        let d = self.tau_decay;
        check(d > 0.0 && d <= 1.0, "tau_decay", d.to_string(), "in (0, 1]")?;
        check(self.tau_min >= 0.0 && self.tau_min <= self.tau, "tau_min", self.tau_min.to_string(), "from 0 to tau")?;
        check(
            d == 1.0 || (value_agent && self.policy == PolicyKind::Softmax),
            "tau_decay",
            d.to_string(),
            "1 (no decay): τ decays only for a value agent's softmax behaviour policy (q, sarsa, dqn, dqn-sarsa with policy = softmax)",
        )?;
        if let Some(sigma) = self.vdbe_sigma {
            check(sigma > 0.0 && sigma.is_finite(), "vdbe_sigma", sigma.to_string(), "a positive number")?;
            check(
                value_agent && self.policy == PolicyKind::EpsilonGreedy,
                "vdbe_sigma",
                sigma.to_string(),
                "unset: VDBE adapts ε, so only a value agent's ε-greedy behaviour policy (q, sarsa, dqn, dqn-sarsa) has one",
            )?;
        }
        Ok(())
    }

    /// TD(λ)-A2C's λ and the weight penalties (the report's future work).
    fn validate_future_work_keys(&self) -> Result<(), ConfigError> {
        check((0.0..=1.0).contains(&self.lambda), "lambda", self.lambda.to_string(), "in [0, 1]")?;
        for (key, c) in [("l1", self.l1), ("l2", self.l2)] {
            if let Some(c) = c {
                check(
                    c > 0.0 && c.is_finite(),
                    key,
                    c.to_string(),
                    "a positive number (leave the key out for no penalty)",
                )?;
            }
        }
        check(
            !(self.algo == AlgoId::TdLambdaA2c && self.shared_net),
            "shared_net",
            "true".into(),
            "false with td-lambda-a2c: its actor and critic carry a trace each, over a network each",
        )
    }

    /// The keys of the report's code against the agent they change: each
    /// does something only where its doc says.
    fn validate_report_code_keys(&self) -> Result<(), ConfigError> {
        let separate_critic = matches!(self.algo, AlgoId::McA2c | AlgoId::TdA2c) && !self.shared_net;
        if let Some(n) = self.critic_layers {
            check(
                separate_critic,
                "critic_layers",
                n.to_string(),
                "unset: only mc-a2c and td-a2c without shared_net have a critic network of their own",
            )?;
            check(
                (1..=self.hidden.len()).contains(&n),
                "critic_layers",
                n.to_string(),
                "from 1 to the number of hidden layers",
            )?;
        }
        let td = self.algo == AlgoId::TdA2c;
        check(
            !self.discount_actor_loss || td,
            "discount_actor_loss",
            "true".into(),
            "false: only td-a2c steps its actor once per step t",
        )?;
        check(
            !self.critic_full_gradient || (td && separate_critic),
            "critic_full_gradient",
            "true".into(),
            "false: only td-a2c with a critic network of its own (no shared_net) bootstraps its critic",
        )?;
        check(
            !(self.critic_full_gradient && self.vtrace),
            "critic_full_gradient",
            "true".into(),
            "false with vtrace: V-trace's target is not differentiated through V(s') (report-code sets vtrace = false)",
        )?;
        check(
            !self.normalize_returns || matches!(self.algo, AlgoId::Reinforce | AlgoId::McA2c),
            "normalize_returns",
            "true".into(),
            "false: only reinforce and mc-a2c learn from episode returns",
        )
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
            if let Some(n) = self.n_actions {
                check(
                    (1..=protocol::ACTIONS_MAX).contains(&n),
                    "n_actions",
                    n.to_string(),
                    "from 1 to 256 discrete actions (protocol::ACTIONS_MAX)",
                )?;
            }
        } else {
            for (key, v) in [("obs_dim", self.obs_dim), ("n_actions", self.n_actions)] {
                check(
                    v.is_none(),
                    key,
                    v.unwrap_or_default().to_string(),
                    "unset: a built-in environment has its own sizes (only the launcher sets this key, for gym: environments)",
                )?;
            }
        }
        Ok(())
    }
}
