//! The learner role: the replay memory, every agent of the report, the
//! training loop and the run's metrics.
//!
//! - [`config`]: every hyperparameter in one struct, Table 1 as defaults;
//!   [`cli`] the flags that set them.
//! - [`agents`]: Q-learning, SARSA, DQN, REINFORCE, MC-A2C, TD(0)-A2C.
//! - [`replay`]: DQN's replay memory.
//! - [`inbox`]: transitions arriving from actors over shared memory, checked;
//!   [`streams`] follows each actor's environments so every agent is fed as
//!   if it stepped one; [`broadcast`] publishes the weights back; [`grants`]
//!   paces the actors; [`run_spec`] tells them what to build to act.
//! - [`train`]: the single-process loop (`launcher --actors 0`);
//!   [`distributed`] the learner of a run with actor processes; both keep
//!   their books in one [`session::Session`] (metrics, the report's rules,
//!   periodic evaluation, checkpoints, the saved policy).
//! - [`offline`]: learning from recorded transitions with no actors, and
//!   inspecting recordings; [`policy_file`] the trained policy on disk;
//!   [`export`] the same as `safetensors` for PyTorch.
//! - [`metrics`]: EMA, 100-episode mean, the metrics file.
//! - [`report`]: observers that write the metrics file and progress lines.
//! - [`shutdown`]: SIGINT/SIGTERM as a clean stop request.
//! - [`checkpoint`]: the run's state on disk, to resume it.
//!
//! ```no_run
//! use learner::{config::{Config, Overrides}, report::Progress, train};
//! let flags = Overrides { algo: Some(protocol::AlgoId::Dqn), episodes: Some(300), ..Default::default() };
//! let cfg = Config::resolve(&[&flags]).unwrap();
//! let summary = train::run(&cfg, &mut Progress::new(None, None).unwrap()).unwrap();
//! println!("best EMA {}", summary.best_ema);
//! ```
#![warn(missing_docs)]

pub mod agents;
pub mod broadcast;
pub mod checkpoint;
pub mod cli;
pub mod config;
pub mod distributed;
pub mod env_name;
pub mod export;
pub mod grants;
pub mod gym_eval;
pub mod inbox;
pub mod metrics;
pub mod n_step;
pub mod offline;
pub mod policy_file;
mod progress;
pub mod replay;
pub mod report;
pub mod run_spec;
pub mod session;
pub mod shutdown;
pub mod silence;
pub mod streams;
pub mod sum_tree;
pub mod tensorboard;
pub mod train;
