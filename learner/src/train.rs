//! The single-process training loop, exactly as the report ran it: one
//! environment, one agent, synchronously, step after step.
//!
//! ```text
//! until the session stops:
//!     s ← env.reset()
//!     until the episode ends:
//!         a ← agent.act(s);  s', r, terminated, truncated ← env.step(a)
//!         agent.observe(s, a, r, s', terminated, truncated);  s ← s'
//!     session.end_episode(return, length)     (schedules, EMA, metrics, the report's rules, checkpoints)
//! session.finish()                            (last checkpoint, --save, summary)
//! ```
//!
//! The environment draws from `derive_seed(seed, "env", 0)`, the agent from
//! its own streams, so a seed and a config fix every number of the run.
//!
//! The batched agents (`a2c`, `ppo`) learn from rollouts of many
//! environments: for them the loop steps `n_envs` environments in turn
//! (environment `i` drawing from `derive_seed(seed, "env", i)`), each step
//! tagged with its environment ([`Step::stream`]):
//!
//! ```text
//! every environment i: s_i ← env_i.reset()
//! until the session stops:
//!     for i = 0 … n_envs−1:  a_i ← agent.act(s_i)
//!     for i = 0 … n_envs−1:  s'_i, r_i, … ← env_i.step(a_i);  agent.observe(s_i, a_i, r_i, s'_i, …, stream i)
//!                            if the episode ended: session.end_episode(…);  s_i ← env_i.reset()  else s_i ← s'_i
//! ```
//!
//! A checkpoint keeps each environment's stream; a resumed batched run
//! starts a new episode in every environment from it (the agent's networks,
//! optimisers and random streams continue exactly).

use crate::agents::{self, Step};
use crate::checkpoint::{Checkpoint, Checkpointing};
use crate::config::Config;
use crate::metrics::Summary;
use crate::session::{EpisodeEnd, Session};
use rlcore::rng::{derive_seed, seeded};
use rlcore::state::{get_rng, put_rng};

pub use crate::session::{Observer, Outputs, Rules, TrainError};

/// Train `cfg.algo` on `cfg.env` in this process; reports every episode to
/// `observer` and returns the summary.
///
/// # Errors
/// See [`TrainError`].
pub fn run(cfg: &Config, observer: &mut dyn Observer) -> Result<Summary, TrainError> {
    run_with(cfg, observer, &Outputs::default(), None, None)
}

/// [`run`], keeping `outputs` (the policy, periodic evaluations),
/// checkpointing as `ckpt` says, and continuing from `resumed` if given (the
/// agent, the environment's stream, the counters, the EMA and the rules
/// exactly as they were: the rest of the run is the one it would have been).
///
/// # Errors
/// See [`TrainError`].
pub fn run_with(
    cfg: &Config,
    observer: &mut dyn Observer,
    outputs: &Outputs,
    ckpt: Option<&Checkpointing>,
    resumed: Option<Checkpoint>,
) -> Result<Summary, TrainError> {
    rlcore::nn::flush_denormals();
    if cfg.algo.is_batched() {
        return run_batched(cfg, observer, outputs, ckpt, resumed);
    }
    let mut env = rlcore::env::make(cfg.builtin_env()?);
    let (obs_dim, n_actions) = (env.obs_dim(), env.n_actions());
    let agent = agents::make(cfg, obs_dim, n_actions)?;
    let mut session = Session::new(cfg, agent, n_actions, observer, outputs, ckpt);
    let mut env_rng = seeded(derive_seed(cfg.seed, "env", 0));
    if let Some(c) = resumed {
        env_rng = get_rng(&session.resume(c)?, "env.rng")?;
    }
    let (mut obs, mut next_obs) = (vec![0.0f32; obs_dim], vec![0.0f32; obs_dim]);

    while session.stopped().is_none() && session.episodes() < cfg.episodes {
        env.reset(&mut env_rng, &mut obs);
        let (mut ret, mut length) = (0.0f64, 0u32);
        loop {
            let action = session.agent.act(&obs);
            let out = env.step(action, &mut next_obs)?;
            ret += out.reward;
            length += 1;
            session.count_step();
            session.agent.observe(&Step {
                obs: &obs,
                action,
                reward: out.reward as f32,
                next_obs: &next_obs,
                terminated: out.terminated,
                truncated: out.truncated,
                next_action: None,
                stream: 0,
                behaviour_prob: None,
                cut: false,
            });
            if out.done() {
                break;
            }
            std::mem::swap(&mut obs, &mut next_obs);
        }
        session.end_episode(EpisodeEnd { ret, length, played_by: None }, &|s| put_rng(s, "env.rng", &env_rng))?;
    }
    session.finish(&|s| put_rng(s, "env.rng", &env_rng), None)
}

/// [`run_with`] for the batched agents: `cfg.n_envs` environments stepped in
/// turn (the module doc's second box).
fn run_batched(
    cfg: &Config,
    observer: &mut dyn Observer,
    outputs: &Outputs,
    ckpt: Option<&Checkpointing>,
    resumed: Option<Checkpoint>,
) -> Result<Summary, TrainError> {
    let id = cfg.builtin_env()?;
    let k = cfg.n_envs;
    let mut envs: Vec<_> = (0..k).map(|_| rlcore::env::make(id)).collect();
    let (obs_dim, n_actions) = (envs[0].obs_dim(), envs[0].n_actions());
    let agent = agents::make(cfg, obs_dim, n_actions)?;
    let mut session = Session::new(cfg, agent, n_actions, observer, outputs, ckpt);
    let mut rngs: Vec<_> = (0..k).map(|i| seeded(derive_seed(cfg.seed, "env", i as u64))).collect();
    if let Some(c) = resumed {
        let state = session.resume(c)?;
        for (i, rng) in rngs.iter_mut().enumerate() {
            *rng = get_rng(&state, &format!("env.{i}.rng"))?;
        }
    }
    let (mut obs, mut next_obs) = (vec![0.0f32; k * obs_dim], vec![0.0f32; obs_dim]);
    let mut episodes = vec![(0.0f64, 0u32); k];
    let mut actions = vec![0usize; k];
    for (i, env) in envs.iter_mut().enumerate() {
        env.reset(&mut rngs[i], &mut obs[i * obs_dim..(i + 1) * obs_dim]);
    }
    let save_rngs = |rngs: &[rlcore::rng::Rng], s: &mut rlcore::state::State| {
        for (i, rng) in rngs.iter().enumerate() {
            put_rng(s, &format!("env.{i}.rng"), rng);
        }
    };

    'run: while session.stopped().is_none() && session.episodes() < cfg.episodes {
        for (i, a) in actions.iter_mut().enumerate() {
            *a = session.agent.act(&obs[i * obs_dim..(i + 1) * obs_dim]);
        }
        for (i, env) in envs.iter_mut().enumerate() {
            let s = &mut obs[i * obs_dim..(i + 1) * obs_dim];
            let out = env.step(actions[i], &mut next_obs)?;
            let (ret, length) = &mut episodes[i];
            *ret += out.reward;
            *length += 1;
            session.count_step();
            session.agent.observe(&Step {
                obs: s,
                action: actions[i],
                reward: out.reward as f32,
                next_obs: &next_obs,
                terminated: out.terminated,
                truncated: out.truncated,
                next_action: None,
                stream: i,
                behaviour_prob: None,
                cut: false,
            });
            if out.done() {
                let end = EpisodeEnd { ret: *ret, length: *length, played_by: None };
                episodes[i] = (0.0, 0);
                env.reset(&mut rngs[i], s);
                session.end_episode(end, &|st| save_rngs(&rngs, st))?;
                if session.stopped().is_some() || session.episodes() >= cfg.episodes {
                    break 'run;
                }
            } else {
                s.copy_from_slice(&next_obs);
            }
        }
    }
    session.finish(&|st| save_rngs(&rngs, st), None)
}
