//! The defaults a run starts from, per algorithm: Table 1 of the report
//! (`--preset table1`) and the settings tuned here (`--preset tuned`), with
//! CartPole's own for DQN and MC-A2C on `cartpole-v1` and `gym:CartPole-v1`.

use super::{Config, Loss};
use crate::env_name::EnvName;
use protocol::AlgoId;
use rlcore::env::EnvId;
use rlcore::nn::{Activation, Init};
use rlcore::policy::PolicyKind;
use serde::{Deserialize, Serialize};

/// Where a run's defaults come from, before the file and the flags.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// Table 1 of the report ([`Config::defaults`]).
    #[default]
    Table1,
    /// Settings tuned here for the benchmark's goal ([`Config::tuned`]).
    Tuned,
    /// DQN only: the tuned preset plus the parts of a stronger DQN that
    /// helped ([`Config::tuned_plus`]).
    TunedPlus,
    /// Each agent as the report's own code ran it ([`Config::report_code`]).
    ReportCode,
}

impl Preset {
    /// The name `--preset` takes.
    pub fn as_str(self) -> &'static str {
        match self {
            Preset::Table1 => "table1",
            Preset::Tuned => "tuned",
            Preset::TunedPlus => "tuned-plus",
            Preset::ReportCode => "report-code",
        }
    }
}

impl std::str::FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "table1" | "table-1" => Ok(Preset::Table1),
            "tuned" => Ok(Preset::Tuned),
            "tuned-plus" => Ok(Preset::TunedPlus),
            "report-code" => Ok(Preset::ReportCode),
            _ => Err(format!("unknown preset '{s}' (expected table1, tuned, tuned-plus or report-code)")),
        }
    }
}
impl Config {
    /// Table 1 of the report for `algo` on Acrobot-v1.
    pub fn defaults(algo: AlgoId) -> Config {
        let base = Config {
            algo,
            env: EnvName::Builtin(EnvId::AcrobotV1),
            obs_dim: None,
            n_actions: None,
            seed: 1,
            episodes: 1000,
            until_ema: None,
            until_mean100: None,
            ema_alpha: 0.05,
            reinit_after: 150,
            reinit_below: -490.0,
            hidden: vec![32],
            bias: false,
            dropout: 0.0,
            init: Init::XavierNormal,
            activation: Activation::Relu,
            lr: 1e-4,
            lr_decay: 1.0,
            gamma: 0.99,
            loss: Loss::Mse,
            max_grad_norm: None,
            policy: PolicyKind::EpsilonGreedy,
            epsilon: 0.3,
            epsilon_decay: 0.995,
            epsilon_decay_start: 400,
            epsilon_min: 0.0,
            epsilon_ladder: 0.0,
            tau: 1.0,
            memory_size: 10_000,
            batch_size: 32,
            target_period: 200,
            learning_starts: 32,
            updates_per_step: 1.0,
            double: false,
            dueling: false,
            n_step: 1,
            prioritized: false,
            per_alpha: 0.6,
            per_beta: 0.4,
            per_beta_steps: 100_000,
            per_eps: 1e-6,
            shared_net: false,
            value_coef: 1.0,
            normalize_returns: false,
            n_envs: 1,
            n_steps: 5,
            ent_coef: 0.0,
            gae_lambda: 1.0,
            clip: 0.2,
            epochs: 10,
            minibatch: 64,
            normalize_advantage: false,
            vtrace: true,
            vtrace_rho_bar: 1.0,
            vtrace_c_bar: 1.0,
            critic_layers: None,
            discount_actor_loss: false,
            critic_full_gradient: false,
            reinit_keeps_adam: false,
            time_limit_terminal: false,
            // Actors that never hurt learning
            pg_clip: if algo == AlgoId::McA2c { 0.2 } else { 0.0 },
            // The stronger DQN's final policy
            target_tau: 1.0,
            policy_ema: 0.0,
            // QR-DQN: off
            quantiles: 0,
            // Exploration schedules (τ decay, VDBE): off
            tau_decay: 1.0,
            tau_min: 0.0,
            vdbe_sigma: None,
            // The report's future work: TD(λ)-A2C, L1/L2 regularisation.
            lambda: 0.9,
            l1: None,
            l2: None,
            // REINFORCE's batch of episodes: one episode per update.
            batch_episodes: 1,
        };
        // Stable-Baselines3's defaults for A2C and PPO (its MlpPolicy: two
        // networks of 64×64, one loss `L_π + vf_coef·L_V − ent_coef·H`,
        // gradients clipped to a norm of 0.5), on 4 environments (the
        // actors' `--envs` default). SB3's A2C steps RMSprop; Adam here. SB3's
        // hidden layers are tanh, these ReLU, as every Table 1 network
        // (measured with these settings on seeds 211–220, tanh changes
        // nothing: A2C 54.4 k env steps against 52.3 k, PPO 93.1 k against
        // 101.1 k); `--preset tuned` takes tanh, where it halves A2C's.
        let batched = Config {
            hidden: vec![64, 64],
            bias: true,
            policy: PolicyKind::Softmax,
            max_grad_norm: Some(0.5),
            value_coef: 0.5,
            n_envs: 4,
            ..base.clone()
        };
        match algo {
            AlgoId::Q | AlgoId::Sarsa => Config { lr_decay: 0.999, ..base },
            AlgoId::Dqn | AlgoId::DqnSarsa => Config { hidden: vec![256, 256], ..base },
            AlgoId::Reinforce | AlgoId::McA2c | AlgoId::TdA2c => Config {
                hidden: vec![512, 512],
                bias: true,
                lr: 1e-3,
                policy: PolicyKind::Softmax,
                normalize_returns: algo == AlgoId::Reinforce,
                ..base
            },
            AlgoId::A2c => Config { lr: 7e-4, n_steps: 5, gae_lambda: 1.0, ..batched },
            AlgoId::Ppo => Config {
                lr: 3e-4,
                n_steps: 2048,
                minibatch: 64,
                epochs: 10,
                gae_lambda: 0.95,
                clip: 0.2,
                normalize_advantage: true,
                ..batched
            },
            // TD(λ)-A2C: TD(0)-A2C's Table 1 (the report has no TD(λ)).
            AlgoId::TdLambdaA2c => Config { algo, ..Config::defaults(AlgoId::TdA2c) },
        }
    }

    /// Settings tuned on this machine for the benchmark's goal: a 100-episode
    /// mean return of −100 on Acrobot-v1 in as few env steps as we found
    /// (`launcher bench` measures them; the sweep is in docs/performance.md).
    /// Every change from Table 1 is listed here:
    ///
    /// - Q-learning and SARSA: one hidden layer of 64, Huber loss, α = 10⁻³
    ///   decayed by 0.99 per episode, ε = 0.1 decayed by 0.95 per episode
    ///   from the first. Q-learning reaches the goal on about two seeds in
    ///   three within 10 k steps; SARSA rarely does.
    /// - DQN: 64×64, Huber loss, α = 10⁻³, mini-batches of 64, a memory of
    ///   50 000 filled with 1000 transitions before the first update, C = 250,
    ///   ε decayed by 0.95 per episode from the first.
    /// - REINFORCE: one hidden layer of 64, α = 5·10⁻³, one update per batch
    ///   of 4 episodes whose returns are standardised together
    ///   (`batch_episodes`). One episode's standardised returns cannot tell
    ///   a short episode from a long one on Acrobot (every reward is −1), and
    ///   with one episode per update it reached the goal on 1 of seeds 1–6
    ///   (its 100-episode mean hovered at −100 to −170). Swept on seeds 1–6,
    ///   one process: batches of 2, 4, 8 × α = 5·10⁻³, 10⁻², 2·10⁻² reached
    ///   it on 3 to 6 of 6; 4 at 5·10⁻³ on 6 of 6 with the fewest env steps
    ///   of those (median 67.5 k), and with 2 actors on 6 of 6 (77.5 k, with
    ///   a broadcast after every update). Without a batch, α 10⁻³–10⁻²
    ///   decayed by 1–0.995 per episode, γ 0.95–0.999, 32, 128 or 64×64
    ///   units, a gradient clip or raw returns reached it on 0 to 4 of 6.
    /// - MC-A2C: one hidden layer of 128, α = 10⁻².
    /// - TD(0)-A2C: one hidden layer of 64 (Table 1's α = 10⁻³).
    /// - A2C and PPO: rl-baselines3-zoo's Acrobot-v1 entries (hyperparams/
    ///   a2c.yml, ppo.yml): 16 environments; PPO with rollouts of 256 steps,
    ///   GAE λ = 0.94 and 4 epochs. (rl-zoo also normalises observations,
    ///   which this project does not.) Both with tanh hidden layers, SB3's
    ///   default: on seeds 211–220 in one process that took A2C from a
    ///   median of 87.4 k env steps to 43.2 k and PPO from 103.2 k to 68.9 k
    ///   (and PPO on CartPole from 88.3 k to 67.4 k).
    pub fn tuned(algo: AlgoId) -> Config {
        let base = Config::defaults(algo);
        let value_agent = Config {
            hidden: vec![64],
            loss: Loss::Huber,
            lr: 1e-3,
            lr_decay: 0.99,
            epsilon: 0.1,
            epsilon_decay: 0.95,
            epsilon_decay_start: 0,
            ..base.clone()
        };
        match algo {
            AlgoId::Q | AlgoId::Sarsa => value_agent,
            AlgoId::Dqn | AlgoId::DqnSarsa => Config {
                hidden: vec![64, 64],
                lr_decay: 1.0,
                epsilon: 0.3,
                batch_size: 64,
                memory_size: 50_000,
                learning_starts: 1000,
                target_period: 250,
                ..value_agent
            },
            AlgoId::Reinforce => Config { hidden: vec![64], lr: 5e-3, batch_episodes: 4, ..base },
            AlgoId::McA2c => Config { hidden: vec![128], lr: 1e-2, ..base },
            AlgoId::TdA2c => Config { hidden: vec![64], ..base },
            AlgoId::A2c => Config { n_envs: 16, activation: Activation::Tanh, ..base },
            AlgoId::Ppo => {
                Config { n_envs: 16, n_steps: 256, gae_lambda: 0.94, epochs: 4, activation: Activation::Tanh, ..base }
            }
            // TD(λ)-A2C: TD(0)-A2C's (not tuned for λ).
            AlgoId::TdLambdaA2c => Config { hidden: vec![64], ..base },
        }
    }

    /// `--preset tuned` on CartPole-v1 (the built-in `cartpole-v1` and
    /// `gym:CartPole-v1` alike): settings that reach a 100-episode mean of
    /// 475 (the goal Gymnasium sets for CartPole-v1), for DQN and MC-A2C;
    /// `None` for the other algorithms and environments, whose tuned preset
    /// is [`Config::tuned`] (on CartPole, TD(0)-A2C reaches 475 with it too,
    /// in more env steps: docs/performance.md).
    ///
    /// **REINFORCE**: the Acrobot preset with one episode per update
    /// (`batch_episodes = 1`). Acrobot's batch of 4 is there because every
    /// reward is −1; on CartPole one episode per update reached 475 after
    /// 173.5 k / 81.1 k / 72.2 k env steps on seeds 1 / 2 / 3, a batch of 4
    /// after 122.0 k / 131.4 k / 114.6 k.
    ///
    /// **MC-A2C**, the fastest agent here on CartPole (`launcher --actors 0
    /// --env cartpole-v1 --algo mc-a2c --preset tuned --until-mean100 475`:
    /// about 0.1 s): the Acrobot preset already reaches 475, after 69.9 k /
    /// 70.9 k / 54.8 k env steps on seeds 1 / 2 / 3; changed from it:
    ///
    /// - one hidden layer of 64 instead of 128, and α = 1.5·10⁻² instead of
    ///   10⁻²: 54.0 k / 53.9 k / 56.7 k env steps on seeds 1–3 (a sweep of
    ///   64, 128, 256 or 64×64 and α from 3·10⁻³ to 3·10⁻², γ 0.98–0.995 on
    ///   those seeds; γ stays 0.99), and 58.8 k / 54.4 k / 51.8 k on seeds
    ///   11 / 12 / 13 that the sweep did not use. The floor is 47.5 k (100
    ///   episodes of at least 475 steps).
    ///
    /// Kept from Table 1 and the Acrobot preset: biases, Adam without
    /// learning-rate decay, softmax with τ = 1, two networks, one update per
    /// episode on its mean loss.
    ///
    /// **DQN** (found on `gym:CartPole-v1` from rl-zoo's DQN for CartPole-v1).
    /// The Acrobot preset peaks near 400–460 on CartPole and falls back;
    /// every change from it, and why (the sweep is in docs/performance.md):
    ///
    /// - 256×256 hidden (rl-zoo's net): the Acrobot preset's 64×64 with α
    ///   decayed reached 475 on 2 of 3 seeds only, after 656–1122 episodes;
    /// - a memory of 100 000 (rl-zoo's), so early failures stay in the
    ///   batches once the policy balances for 500 steps;
    /// - 0.5 updates per env step (rl-zoo's 128 gradient steps per 256 env
    ///   steps) and C = 128: rl-zoo syncs the target every 10 env steps, but
    ///   during collection, so each burst of 128 updates has one target;
    ///   C = 10 updates diverged here (mean 15 over 1500 episodes);
    /// - ε = 1 decayed by 0.97 per episode from the first (ε < 0.04 after
    ///   106 episodes, about rl-zoo's 8000 steps of exploration);
    /// - α = 10⁻³ decayed by 0.997 per episode: rl-zoo's α = 2.3·10⁻³
    ///   without decay peaked at a mean of 359 on seed 1, α = 10⁻³ without
    ///   decay at 382, and both fall back, as the Acrobot preset does; the
    ///   decay keeps the policy it reaches;
    /// - biases (the gym default, set here so that the built-in
    ///   `cartpole-v1` has them too).
    ///
    /// Kept from the Acrobot preset: Huber loss, mini-batches of 64, 1000
    /// transitions before the first update, γ = 0.99. Measured in
    /// `--lockstep 8` with 2 Python actors: 475 after 507 / 450 / 385
    /// episodes on seeds 1 / 2 / 3 and 384 / 648 / 431 on seeds 11 / 12 / 13
    /// that no search used. In one process on the built-in `cartpole-v1` it
    /// is slow (about 1200 updates/s of a 256×256 network: 400 k env steps
    /// take 170 s) and seed 1 peaked at a mean of 456 in 3000 episodes.
    ///
    /// **A2C and PPO**: rl-baselines3-zoo's CartPole-v1 entries (hyperparams/
    /// a2c.yml, ppo.yml), with the Acrobot preset's tanh hidden layers (with
    /// ReLU, ours and SB3's A2C alike stalled at a 100-episode mean of
    /// 138–294 on some seeds): A2C on 8 environments; PPO on 8 with rollouts of
    /// 32 steps, minibatches of 256, 20 epochs, GAE λ = 0.8, γ = 0.98 and
    /// α = 10⁻³ (rl-zoo anneals α and ε linearly to 0 over its budget; they
    /// stay constant here).
    pub fn tuned_for(algo: AlgoId, env: &EnvName) -> Option<Config> {
        if env.gym_id() == "MountainCar-v0" {
            return (algo == AlgoId::Dqn).then(Config::tuned_mountain_car_dqn);
        }
        if env.gym_id() != "CartPole-v1" {
            return None;
        }
        match algo {
            AlgoId::Dqn => Some(Config {
                hidden: vec![256, 256],
                memory_size: 100_000,
                updates_per_step: 0.5,
                target_period: 128,
                epsilon: 1.0,
                epsilon_decay: 0.97,
                epsilon_decay_start: 0,
                lr: 1e-3,
                lr_decay: 0.997,
                bias: true,
                ..Config::tuned(algo)
            }),
            AlgoId::McA2c => Some(Config { hidden: vec![64], lr: 1.5e-2, ..Config::tuned(algo) }),
            AlgoId::Reinforce => Some(Config { batch_episodes: 1, ..Config::tuned(algo) }),
            AlgoId::A2c => Some(Config { n_envs: 8, ..Config::tuned(algo) }),
            AlgoId::Ppo => Some(Config {
                n_envs: 8,
                n_steps: 32,
                minibatch: 256,
                gae_lambda: 0.8,
                gamma: 0.98,
                epochs: 20,
                lr: 1e-3,
                ..Config::tuned(algo)
            }),
            _ => None,
        }
    }

    /// The defaults of `preset` for `algo` (on Acrobot-v1's tuned preset).
    pub fn preset(algo: AlgoId, preset: Preset) -> Config {
        match preset {
            Preset::Table1 => Config::defaults(algo),
            Preset::Tuned => Config::tuned(algo),
            Preset::TunedPlus => Config::tuned_plus(algo),
            Preset::ReportCode => Config::report_code(algo),
        }
    }

    /// The defaults of `preset` for `algo` on `env`: as [`Config::preset`],
    /// except where [`Config::tuned_for`] has settings for the environment.
    pub fn preset_for(algo: AlgoId, preset: Preset, env: &EnvName) -> Config {
        match preset {
            Preset::Tuned => Config::tuned_for(algo, env).unwrap_or_else(|| Config::tuned(algo)),
            Preset::Table1 => Config::defaults(algo),
            Preset::TunedPlus => Config::tuned_plus(algo),
            Preset::ReportCode => Config::report_code_for(algo, env),
        }
    }
}

/// The stronger DQN's preset, kept apart from the presets above.
impl Config {
    /// `--preset tuned-plus` (DQN only; the name says what it is: the tuned
    /// preset plus the stronger DQN's parts that helped): [`Config::tuned`]'s
    /// DQN with every change below, swept on seeds 1–6 only (the sweep and
    /// the measurement on seeds 41–50 are in docs/performance.md):
    ///
    /// - 3-step returns: the largest gain, the median env steps to a
    ///   100-episode mean of −100 on seeds 1–6 fall from 30.4 k to 18.6 k;
    /// - dueling heads and double DQN: 16.1 k with both;
    /// - α decayed by 0.998 per episode: the same steps to the goal, and a
    ///   steadier final policy (greedy mean −80.0 on seeds 1–3 at 100 k env
    ///   steps, against −85.4 without; 0.995 gave −85.6);
    /// - mini-batches of 128 instead of 64: greedy mean −76.9 on seeds 1–3.
    ///
    /// Prioritized replay is not in it: with the others it gained no env
    /// steps to the goal on seeds 1–6 (16.5 k) and costs a sum-tree
    /// update per sampled transition.
    ///
    /// Not in it either (the final-policy goal of −70; docs/performance.md):
    /// `--policy-ema` (the saved policy an average of the online weights)
    /// gained nothing on seeds 1–2 (β = 10⁻⁴: greedy means −79.2, −81.7;
    /// 10⁻³: −79.3, −79.8; without: −77.3, −81.7), nor did an ε floor of
    /// 0.01 (−82.2, −84.2), 128 × 128 (−81.4, −79.0) or soft target
    /// updates `--target-period 2 --target-tau 0.01` (−78.5, −79.6).
    /// Measured unchanged on seeds 141–150. For another algorithm it is the tuned preset, and
    /// [`Config::resolve`] refuses it.
    pub fn tuned_plus(algo: AlgoId) -> Config {
        let tuned = Config::tuned(algo);
        if algo != AlgoId::Dqn {
            return tuned;
        }
        Config { n_step: 3, dueling: true, double: true, lr_decay: 0.998, batch_size: 128, ..tuned }
    }
}

impl Config {
    /// `--preset tuned` for DQN on MountainCar-v0 (built in or `gym:`):
    /// settings searched on seeds 1–3 to reach a 100-episode mean of −110
    /// (Gymnasium's threshold), measured on seeds 11–20 that the search did
    /// not use (docs/results.md, "MountainCar-v0", has the sweep and the
    /// table): it reached −110 on 9 of them, a median of 137.4 k env steps
    /// (seed 14 peaked at −110.48 in 2500 episodes), and on all of seeds
    /// 21–30, a median of 167.8 k. Changed from the Acrobot preset ([`Config::tuned`]), and why:
    ///
    /// - prioritized replay (sum-tree, α = 0.6, β from 0.4) and 5-step
    ///   returns: the reward says nothing until the car first reaches the
    ///   flag; prioritized replay replays those rare transitions and the
    ///   n-step target carries their value back five steps per update. With
    ///   both (and γ = 0.99, α = 10⁻³) seed 1 found the flag at episode 147
    ///   and seed 2 at 237, where 1-step uniform replay found it on seed 1 in
    ///   none of 2500 episodes, and 5-step returns alone (with double DQN) not
    ///   either; 3-step returns with prioritized replay at γ = 0.98,
    ///   α = 2·10⁻³ found it on seed 3 only (−110 after 169.4 k env steps);
    /// - γ = 0.99 and α = 10⁻³ decayed by 0.9995 per episode;
    /// - biases: MountainCar's observations (position about −0.5, velocity
    ///   within ±0.07) do not centre on 0;
    /// - ε = 1 decayed by 0.99 per episode from the first, to a floor of
    ///   0.01 (`epsilon_min`): without a floor ε reaches 0 and the policy
    ///   stops finding the flag; a floor of 0.05 held the 100-episode mean
    ///   above −110 (best −120.9 on seed 1 in 2500 episodes);
    /// - fresh weights if the EMA of returns is still below −199.9 (no
    ///   return above −200 for about the last 60 episodes) 300 episodes
    ///   after an initialisation (`reinit_after`, `reinit_below`): the flag
    ///   is found in the first few hundred episodes or not at all (seeds 3,
    ///   11, 13 to 17 and 19: never in 2500 episodes without it), and new
    ///   weights give ε-greedy, by then at its floor, another greedy policy
    ///   to find it with (seed 3: found at episode 344, −110 at 111.3 k env
    ///   steps);
    /// - C = 500.
    ///
    /// Tried and left out (seed 1, which never found the flag without
    /// prioritized replay): ε decayed by 0.95 to 0.02, ε starting at 0.1,
    /// ε by 0.995 to 0.1, and 10-step double DQN.
    ///
    /// Kept from the Acrobot preset: 64×64, Huber loss, mini-batches of 64,
    /// a memory of 50 000 with 1000 transitions before the first update,
    /// one update per env step, and the 200-step limit bootstrapped from
    /// (`time_limit_terminal` false). rl-zoo's DQN hyperparameters for
    /// MountainCar-v0 (256×256, α = 4·10⁻³, 8 updates per 16 env steps, ...)
    /// did not find the flag here (docs/results.md).
    pub fn tuned_mountain_car_dqn() -> Config {
        Config {
            bias: true,
            epsilon: 1.0,
            epsilon_decay: 0.99,
            epsilon_decay_start: 0,
            epsilon_min: 0.01,
            lr: 1e-3,
            lr_decay: 0.9995,
            gamma: 0.99,
            target_period: 500,
            n_step: 5,
            prioritized: true,
            reinit_after: 300,
            reinit_below: -199.9,
            ..Config::tuned(AlgoId::Dqn)
        }
    }
}

impl Config {
    /// `--preset report-code`: each agent as the report's own code ran it
    /// (the public repository `michibinder/Acrobot-agents`), where that code
    /// differs from Table 1. Every difference is a key of its own, off in the
    /// other presets:
    ///
    /// - the policy agents' networks have two hidden layers of 128
    ///   (`train_agents_nnp.py`, which trains Figure 2's agents, sets
    ///   `HIDDEN_DIM = 128`), and Figure 2's DQN two of 128 too
    ///   (`HIDDEN_DIM_QNET = 128`), with biases (its `DQN_Network`);
    /// - the critic's forward pass uses the first hidden layer only
    ///   (`networks.py` builds a second and skips it): `critic_layers = 1`;
    /// - the critics' loss is Huber (`smooth_l1_loss`);
    /// - TD(0)-A2C multiplies its actor loss by `I = γ^t`
    ///   (`discount_actor_loss`) and differentiates its critic's loss through
    ///   `V(s')` of the target too (`critic_full_gradient`);
    /// - MC-A2C standardises each episode's returns, as REINFORCE does, and
    ///   its critic fits the standardised returns (`normalize_returns`);
    /// - a re-initialisation redraws the weights but keeps Adam's moments
    ///   (`reinit_keeps_adam`: the code re-applies its init to the networks,
    ///   not to the optimiser);
    /// - old Gym's `done` is true at the 500-step limit, which the code
    ///   learned from as terminal (`time_limit_terminal`).
    ///
    /// Two differences need no key: the code zeroes the biases at every
    /// initialisation, as every network here does, and it steps actor and
    /// critic with one Adam over both networks, which is per parameter the
    /// same as one Adam each at the same α (Adam's moments and step count
    /// are per parameter; a test in `agents::policy_gradient` pins it).
    pub fn report_code(algo: AlgoId) -> Config {
        let base = Config {
            reinit_keeps_adam: true,
            time_limit_terminal: algo != AlgoId::Reinforce,
            // The code corrects nothing for policy lag (it has no actors).
            vtrace: false,
            ..Config::defaults(algo)
        };
        let two_128 = vec![128, 128];
        match algo {
            // No batched actor-critic in the report's code: `Config::resolve`
            // refuses the preset for them.
            AlgoId::Q | AlgoId::Sarsa | AlgoId::A2c | AlgoId::Ppo => base,
            AlgoId::Dqn | AlgoId::DqnSarsa => Config { hidden: two_128, bias: true, ..base },
            AlgoId::Reinforce => Config { hidden: two_128, ..base },
            AlgoId::McA2c => {
                Config { hidden: two_128, critic_layers: Some(1), loss: Loss::Huber, normalize_returns: true, ..base }
            }
            AlgoId::TdA2c => Config {
                hidden: two_128,
                critic_layers: Some(1),
                loss: Loss::Huber,
                discount_actor_loss: true,
                critic_full_gradient: true,
                ..base
            },
            // The report's code has no TD(λ)-A2C: `Config::resolve` refuses it.
            AlgoId::TdLambdaA2c => base,
        }
    }

    /// `--preset report-code` on `env`: [`Config::report_code`], except the
    /// DQN on MountainCar-v0 (built in or `gym:`), which
    /// `train_MountainCar_DQN.py` ran with two hidden layers of 512, biases,
    /// up to 10 000 episodes, and ε = 0.3 decayed by 0.9995 per episode after
    /// episode 700 (its `agents.py` at the commit "MountainCar solved");
    /// Gym's 200-step limit of MountainCar-v0 counted as terminal.
    pub fn report_code_for(algo: AlgoId, env: &EnvName) -> Config {
        let cfg = Config::report_code(algo);
        if env.gym_id() == "MountainCar-v0" && matches!(algo, AlgoId::Dqn | AlgoId::DqnSarsa) {
            return Config {
                hidden: vec![512, 512],
                episodes: 10_000,
                epsilon_decay: 0.9995,
                epsilon_decay_start: 700,
                ..cfg
            };
        }
        cfg
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{ConfigError, Overrides};

    #[test]
    fn cartpole_has_its_own_tuned_dqn_and_mc_a2c_built_in_or_through_gymnasium() {
        for env in ["cartpole-v1", "gym:CartPole-v1"] {
            let env: EnvName = env.parse().unwrap();
            let dqn = Config::preset_for(AlgoId::Dqn, Preset::Tuned, &env);
            assert_eq!((dqn.hidden.clone(), dqn.updates_per_step, dqn.bias), (vec![256, 256], 0.5, true), "{env}");
            let mc = Config::preset_for(AlgoId::McA2c, Preset::Tuned, &env);
            assert_eq!((mc.hidden.clone(), mc.lr, mc.bias), (vec![64], 1.5e-2, true), "{env}");
            dqn.validate().unwrap();
            mc.validate().unwrap();
            // The other agents, and Table 1, are as on Acrobot.
            for algo in [AlgoId::TdA2c, AlgoId::Q] {
                assert_eq!(Config::preset_for(algo, Preset::Tuned, &env), Config::tuned(algo), "{algo:?} on {env}");
            }
            // REINFORCE: Acrobot's preset with one episode per update.
            let re = Config::preset_for(AlgoId::Reinforce, Preset::Tuned, &env);
            assert_eq!(re, Config { batch_episodes: 1, ..Config::tuned(AlgoId::Reinforce) }, "{env}");
            assert_eq!(Config::preset_for(AlgoId::McA2c, Preset::Table1, &env), Config::defaults(AlgoId::McA2c));
        }
        for env in ["acrobot-v1", "gym:Acrobot-v1", "gym:CartPole-v0"] {
            let env: EnvName = env.parse().unwrap();
            assert_eq!(Config::tuned_for(AlgoId::McA2c, &env), None, "{env}");
            assert_eq!(Config::tuned_for(AlgoId::Dqn, &env), None, "{env}");
            assert_eq!(Config::preset_for(AlgoId::Reinforce, Preset::Tuned, &env).batch_episodes, 4, "{env}");
        }
        for env in ["mountaincar-v0", "gym:MountainCar-v0"] {
            let env: EnvName = env.parse().unwrap();
            let dqn = Config::preset_for(AlgoId::Dqn, Preset::Tuned, &env);
            assert_eq!((dqn.bias, dqn.epsilon, dqn.epsilon_min, dqn.lr_decay), (true, 1.0, 0.01, 0.9995), "{env}");
            assert_eq!(
                (dqn.n_step, dqn.prioritized, dqn.gamma, dqn.time_limit_terminal),
                (5, true, 0.99, false),
                "{env}"
            );
            dqn.validate().unwrap();
            assert_eq!(Config::tuned_for(AlgoId::McA2c, &env), None, "{env}");
        }
    }

    #[test]
    fn report_code_runs_each_agent_as_the_reports_code_did() {
        let td = Config::preset(AlgoId::TdA2c, Preset::ReportCode);
        assert_eq!((td.hidden.clone(), td.critic_layers, td.loss), (vec![128, 128], Some(1), Loss::Huber));
        assert!(td.discount_actor_loss && td.critic_full_gradient && td.reinit_keeps_adam && td.time_limit_terminal);
        let mc = Config::report_code(AlgoId::McA2c);
        assert_eq!((mc.hidden.clone(), mc.critic_layers, mc.normalize_returns), (vec![128, 128], Some(1), true));
        assert!(!mc.discount_actor_loss && !mc.critic_full_gradient && mc.time_limit_terminal);
        let re = Config::report_code(AlgoId::Reinforce);
        assert_eq!((re.hidden.clone(), re.normalize_returns, re.time_limit_terminal), (vec![128, 128], true, false));
        let dqn = Config::report_code(AlgoId::Dqn);
        assert_eq!((dqn.hidden.clone(), dqn.bias, dqn.lr, dqn.target_period), (vec![128, 128], true, 1e-4, 200));
        for &algo in AlgoId::ALL {
            Config::report_code(algo).validate().unwrap();
            let t1 = Config::defaults(algo);
            assert!(t1.critic_layers.is_none() && !t1.discount_actor_loss && !t1.critic_full_gradient, "{algo:?}");
            assert!(!t1.reinit_keeps_adam && !t1.time_limit_terminal && t1.epsilon_min == 0.0, "{algo:?}");
        }
        for env in ["mountaincar-v0", "gym:MountainCar-v0"] {
            let env: EnvName = env.parse().unwrap();
            let mc = Config::preset_for(AlgoId::Dqn, Preset::ReportCode, &env);
            assert_eq!(
                (mc.hidden.clone(), mc.episodes, mc.epsilon_decay, mc.epsilon_decay_start),
                (vec![512, 512], 10_000, 0.9995, 700)
            );
            assert_eq!(Config::preset_for(AlgoId::TdA2c, Preset::ReportCode, &env), Config::report_code(AlgoId::TdA2c));
        }
        assert_eq!("report-code".parse::<Preset>(), Ok(Preset::ReportCode));
    }

    #[test]
    fn the_report_code_keys_are_refused_where_they_do_nothing() {
        let bad = [
            (AlgoId::Dqn, "critic_layers = 1"),
            (AlgoId::McA2c, "critic_layers = 3"),
            (AlgoId::McA2c, "shared_net = true\ncritic_layers = 1"),
            (AlgoId::McA2c, "discount_actor_loss = true"),
            (AlgoId::McA2c, "critic_full_gradient = true"),
            (AlgoId::TdA2c, "shared_net = true\ncritic_full_gradient = true"),
            (AlgoId::TdA2c, "normalize_returns = true"),
            (AlgoId::Dqn, "epsilon_min = 0.5"),
        ];
        for (algo, keys) in bad {
            let file: Overrides = toml::from_str(keys).unwrap();
            let algo = Overrides { algo: Some(algo), ..Overrides::default() };
            assert!(Config::resolve(&[&algo, &file]).is_err(), "{keys} accepted");
        }
        let cfg = Config::report_code(AlgoId::McA2c);
        let flag = Overrides { discount_actor_loss: Some(true), ..Overrides::default() };
        assert!(matches!(flag.refuse_unused(&cfg), Err(ConfigError::Unused { flag: "discount-actor-loss", .. })));
        let flag = Overrides { time_limit_terminal: Some(true), ..Overrides::default() };
        assert!(flag.refuse_unused(&Config::defaults(AlgoId::Reinforce)).is_err());
        assert!(flag.refuse_unused(&cfg).is_ok());
    }
}
