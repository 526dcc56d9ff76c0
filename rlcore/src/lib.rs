//! What the actor and the learner both need: the environments, the neural
//! networks with their optimiser, the behaviour policies and the seeded
//! random-number generator that makes every run reproducible.
//!
//! - [`env`](mod@env): Gymnasium's Acrobot-v1, MountainCar-v0 and CartPole-v1, ported exactly, and
//!   [`env::VecEnv`], a batch of environments with auto-reset.
//! - [`nn`]: multilayer perceptrons whose parameters live in one flat `f32`
//!   buffer ([`nn::Mlp`]), losses, and Adam ([`nn::Adam`]).
//! - [`policy`]: ε-greedy and softmax action selection.
//! - [`rng`]: the named generator ([`rng::Rng`], ChaCha8) and seed derivation.
//! - [`state`]: named persistent state (networks, optimisers, random streams) for checkpoints.
//! - [`stats`]: mean ± standard deviation.
#![warn(missing_docs)]

pub mod env;
pub mod nn;
pub mod policy;
pub mod rng;
pub mod state;
pub mod stats;
