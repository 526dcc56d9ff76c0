//! What the learner tells its actors about the run: the [`RunSpec`] built
//! from the configuration, the learner's options and the agent's behaviour
//! network, published once at start on `rl/<run>/spec` (history 1, so an actor
//! that joins later gets it too); and, when a learner started without a
//! launcher ends, removing what its run left in shared memory.

use crate::config::Config;
use crate::distributed::LearnerOptions;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use protocol::RunSpec;
use protocol::ipc::{IpcError, RunSpace, SpecFlow};
use protocol::spec::{Activation, BehaviourPolicy, Head, NetworkShape, SpecError};
use rlcore::nn::Mlp;
use rlcore::policy::PolicyKind;
use std::time::Duration;

/// Transitions per batch an actor should publish: half of what its credit
/// (or lockstep round) spans, so a grant covers a few batches; at most 64.
pub fn actor_batch(opts: &LearnerOptions) -> usize {
    let span = match opts.lockstep {
        Some(s) => s.max(1) * opts.envs as u64,
        None => opts.max_ahead,
    };
    (span / 2).clamp(1, 64) as usize
}

/// The spec of the run `cfg` and `opts` describe, whose actors act with `net`
/// (the agent's behaviour network: the Q-network, or the policy network) in
/// an environment of `n_actions` actions ([`Config::env_shape`]).
///
/// # Errors
/// The network or the counts do not fit a [`RunSpec`].
pub fn build(cfg: &Config, opts: &LearnerOptions, net: &Mlp, n_actions: usize) -> Result<RunSpec, SpecError> {
    let (policy, head) = if cfg.algo.is_policy_gradient() {
        let head = if net.output_dim() == n_actions + 1 { Head::LogitsAndValue } else { Head::Logits };
        (BehaviourPolicy::Softmax, head)
    } else {
        let policy = match cfg.policy {
            PolicyKind::EpsilonGreedy => BehaviourPolicy::EpsilonGreedy,
            PolicyKind::Softmax => BehaviourPolicy::Softmax,
        };
        (policy, Head::QValues)
    };
    let activation = match net.activation() {
        rlcore::nn::Activation::Relu => Activation::Relu,
        rlcore::nn::Activation::Tanh => Activation::Tanh,
    };
    let shape = NetworkShape { sizes: net.sizes(), bias: net.has_bias(), head, activation };
    RunSpec::new(cfg.env.as_str(), cfg.algo, policy, shape, (opts.actors, opts.envs), actor_batch(opts), cfg.seed)?
        .with_epsilon_ladder(cfg.epsilon_ladder)
}

/// The spec's publisher: sends the spec once, then keeps it reachable for
/// actors that join later.
pub struct SpecPublisher {
    publisher: Publisher<ipc::Service, RunSpec, ()>,
}

impl SpecPublisher {
    /// Publish `spec` on `flow`.
    ///
    /// # Errors
    /// iceoryx2 refused the port or the send.
    pub fn publish(flow: &SpecFlow, spec: RunSpec) -> Result<Self, IpcError> {
        let publisher = flow.samples.publisher_builder().create().map_err(|e| IpcError::port("spec publisher")(&e))?;
        publisher.send_copy(spec).map_err(|e| IpcError::port("send the run spec")(&e))?;
        Ok(SpecPublisher { publisher })
    }

    /// Deliver the spec to subscribers that joined since (cheap).
    ///
    /// # Errors
    /// iceoryx2 could not update its connections.
    pub fn update_connections(&self) -> Result<(), IpcError> {
        self.publisher.update_connections().map_err(|e| IpcError::port("spec connections")(&e))
    }
}

/// How long a learner that ended waits for its actors to leave before
/// removing the run.
const ACTORS_LEAVE_WITHIN: Duration = Duration::from_secs(5);

/// Owns the run's space and, when dropped (after every port and node of the
/// learner, since it is made first), removes the run's leftovers — the
/// `…global_mgmt` segment and the root directory iceoryx2 keeps — if no other
/// process of the run is alive: a learner started by hand leaves nothing.
/// After [`RunCleanup::ended`] it first waits (up to 5 s) for the actors it
/// told to stop. A live node that is not an actor (the launcher's status
/// line) means a launcher owns the run and removes it itself; a learner that
/// crashed removes nothing, so its successor finds the actors' services.
pub struct RunCleanup {
    space: RunSpace,
    ended: bool,
}

impl RunCleanup {
    /// Take charge of `space`.
    pub fn new(space: RunSpace) -> Self {
        RunCleanup { space, ended: false }
    }

    /// The run's space.
    pub fn space(&self) -> &RunSpace {
        &self.space
    }

    /// The run ended and the actors were told to stop: wait for them.
    pub fn ended(&mut self) {
        self.ended = true;
    }
}

impl Drop for RunCleanup {
    fn drop(&mut self) {
        let wait = if self.ended { ACTORS_LEAVE_WITHIN } else { Duration::ZERO };
        let kept = self.space.remove_when_unused(wait, |node| node.starts_with("actor-"));
        if kept.is_empty() {
            tracing::debug!("no other process of the run is left: its shared memory is removed");
        } else {
            tracing::debug!(alive = ?kept, "the run's shared memory stays (other processes of it are alive)");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::AlgoId;

    fn options(lockstep: Option<u64>) -> LearnerOptions {
        LearnerOptions {
            run: "t".into(),
            actors: 2,
            envs: 4,
            broadcast_every: 25,
            max_ahead: 32,
            lockstep,
            idle_timeout: Duration::from_secs(1),
        }
    }

    #[test]
    fn the_spec_describes_the_agents_behaviour_network() {
        for algo in
            [AlgoId::Q, AlgoId::Sarsa, AlgoId::Dqn, AlgoId::DqnSarsa, AlgoId::Reinforce, AlgoId::McA2c, AlgoId::TdA2c]
        {
            for shared_net in [false, true] {
                let mut cfg = Config::defaults(algo);
                cfg.shared_net = shared_net && matches!(algo, AlgoId::McA2c | AlgoId::TdA2c);
                let agent = crate::agents::make(&cfg, 6, 3).unwrap();
                let net = agent.behaviour_net().0;
                let spec = build(&cfg, &options(None), net, 3).unwrap();
                let v = spec.validate().unwrap();
                assert_eq!(v.sizes, net.sizes(), "{algo}");
                assert_eq!(spec.layout_hash, net.layout_hash(), "{algo}");
                assert_eq!(spec.n_params as usize, net.n_params(), "{algo}");
                assert_eq!((v.algo, v.n_actions, v.envs_per_actor, v.actors, v.batch), (algo, 3, 4, 2, 16));
                let head = match (algo.is_policy_gradient(), cfg.shared_net) {
                    (false, _) => Head::QValues,
                    (true, false) => Head::Logits,
                    (true, true) => Head::LogitsAndValue,
                };
                assert_eq!(v.head, head, "{algo}");
                let softmax = algo.is_policy_gradient() || cfg.policy == PolicyKind::Softmax;
                assert_eq!(v.policy == BehaviourPolicy::Softmax, softmax, "{algo}");
            }
        }
    }

    #[test]
    fn the_batch_is_half_the_credit_or_round() {
        assert_eq!(actor_batch(&options(None)), 16);
        assert_eq!(actor_batch(&options(Some(8))), 16);
        assert_eq!(actor_batch(&LearnerOptions { max_ahead: 1000, ..options(None) }), 64);
        assert_eq!(actor_batch(&LearnerOptions { max_ahead: 1, ..options(None) }), 1);
    }
}
