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
