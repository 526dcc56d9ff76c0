//! The [`Actor`] in Acme's sense: it holds the behaviour network built from
//! the run spec, the behaviour policy and the weights client, and turns a
//! batch of observations into actions — `select_actions(obs) -> (actions,
//! probs)` — with the latest weights it took ([`Actor::update`]). It knows
//! nothing about environments, credit or publishing.
//!
//! ```text
//! outputs = net.forward(weights, obs)        one batched pass over K observations
//! per environment e: values = outputs[e][..n_actions]   (a value head's V(s) is not read)
//!   ε-greedy: argmax with prob 1 − ε, else uniform;  p = 1 − ε + ε/n (greedy), ε/n (other)
//!   softmax:  a ~ softmax(values / τ);               p = π(a)
//! ```

use crate::weights_client::{Poll, WeightsClient};
use protocol::WeightsHeader;
use protocol::ipc::{IpcError, WeightsFlow};
use protocol::spec::{BehaviourPolicy, ValidSpec};
use rand::Rng as _;
use rlcore::nn::{Mlp, Mode, NnError, Workspace};
use rlcore::policy::{epsilon_greedy, softmax_sample};
use rlcore::rng::Rng;

/// How an [`Actor`] chooses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Choosing {
    /// The run's behaviour policy on the learner's weights (production).
    Behaviour,
    /// Uniformly random actions, probability `1/n` each; needs no weights
    /// (transport benchmarks).
    UniformRandom,
}

/// Chooses actions for a batch of environments with the learner's weights.
pub struct Actor {
    net: Mlp,
    policy: BehaviourPolicy,
    choosing: Choosing,
    n_actions: usize,
    weights: WeightsClient,
    rng: Rng,
    ws: Workspace,
    scratch: Vec<f32>,
    actions: Vec<usize>,
    probs: Vec<f32>,
    /// Per environment, the power of the broadcast ε it acts with (the
    /// spec's ε ladder; all 1 without one).
    eps_exponent: Vec<f32>,
    /// Per environment, the broadcast ε `eps_of` to that power.
    eps: Vec<f32>,
    /// The broadcast ε that `eps` was computed from (NaN before the first).
    eps_of: f32,
}

impl Actor {
    /// An actor for environments `0..k` of actor `index` of the run `spec`
    /// describes, taking weights from `flow`, drawing its choices from `rng`.
    ///
    /// # Errors
    /// The spec's network cannot be built, or iceoryx2 refused the weights port.
    pub fn new(
        spec: &ValidSpec<'_>,
        flow: &WeightsFlow,
        (index, k): (usize, usize),
        rng: Rng,
        choosing: Choosing,
    ) -> Result<Actor, ActorBuildError> {
        let activation = match spec.activation {
            protocol::spec::Activation::Relu => rlcore::nn::Activation::Relu,
            protocol::spec::Activation::Tanh => rlcore::nn::Activation::Tanh,
        };
        let net = Mlp::new(&spec.sizes, spec.bias, 0.0)?.with_activation(activation);
        let weights = WeightsClient::new(flow, net.layout_hash(), net.n_params(), spec.algo.code())?;
        Ok(Actor {
            net,
            policy: spec.policy,
            choosing,
            n_actions: spec.n_actions,
            weights,
            rng,
            ws: Workspace::default(),
            scratch: vec![0.0; spec.n_actions],
            actions: vec![0; k],
            probs: vec![0.0; k],
            eps_exponent: (0..k).map(|e| spec.stream_epsilon_exponent(index, e)).collect(),
            eps: vec![0.0; k],
            eps_of: f32::NAN,
        })
    }

    /// Whether the actor can act: it has weights, or needs none.
    pub fn ready(&self) -> bool {
        self.choosing == Choosing::UniformRandom || self.weights.header().is_some()
    }

    /// Take newer weights if any arrived (non-blocking).
    ///
    /// # Errors
    /// Receiving failed.
    pub fn update(&mut self) -> Result<Poll, IpcError> {
        self.weights.poll()
    }

    /// Header of the weights acted with, once any arrived.
    pub fn weights(&self) -> Option<&WeightsHeader> {
        self.weights.header()
    }

    /// Sequence number of the weights acted with (0 before any).
    pub fn sequence(&self) -> u64 {
        self.weights.sequence()
    }

    /// The network acted with.
    pub fn net(&self) -> &Mlp {
        &self.net
    }

    /// One action per environment for the `k × obs_dim` observations `obs`,
    /// and the probability the behaviour policy gave each.
    pub fn select_actions(&mut self, obs: &[f32]) -> (&[usize], &[f32]) {
        let k = self.actions.len();
        let n = self.n_actions;
        match self.choosing {
            Choosing::UniformRandom => {
                for (a, p) in self.actions.iter_mut().zip(&mut self.probs) {
                    (*a, *p) = (self.rng.random_range(0..n), 1.0 / n as f32);
                }
            }
            Choosing::Behaviour => {
                let header = self.weights.header().copied().unwrap_or_default();
                if header.epsilon.to_bits() != self.eps_of.to_bits() {
                    self.eps_of = header.epsilon;
                    for (eps, &x) in self.eps.iter_mut().zip(&self.eps_exponent) {
                        *eps = if x == 1.0 { header.epsilon } else { header.epsilon.powf(x) };
                    }
                }
                let outputs = self.net.output_dim();
                let out = self.net.forward(self.weights.params(), obs, k, &mut self.ws, Mode::Eval);
                for e in 0..k {
                    let values = &out[e * outputs..e * outputs + n];
                    (self.actions[e], self.probs[e]) = match self.policy {
                        BehaviourPolicy::EpsilonGreedy => epsilon_greedy(values, self.eps[e], &mut self.rng),
                        BehaviourPolicy::Softmax => {
                            softmax_sample(values, header.tau, &mut self.scratch, &mut self.rng)
                        }
                    };
                }
            }
        }
        (&self.actions, &self.probs)
    }
}

/// Why an [`Actor`] could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ActorBuildError {
    /// The spec's network is not a valid one.
    #[error(transparent)]
    Network(#[from] NnError),
    /// iceoryx2 refused the weights port.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::spec::{Activation, Head, NetworkShape};
    use protocol::{AlgoId, RunSpec};

    #[test]
    fn the_network_takes_the_specs_activation() {
        let space = protocol::ipc::RunSpace::for_run(&format!("t{}-actor-tanh", std::process::id())).unwrap();
        {
            let node = space.node("actor-0").unwrap();
            let flow = space.weights(&node, 2).unwrap();
            for (wire, nn) in
                [(Activation::Relu, rlcore::nn::Activation::Relu), (Activation::Tanh, rlcore::nn::Activation::Tanh)]
            {
                let shape = NetworkShape { sizes: &[2, 4, 3], bias: true, head: Head::Logits, activation: wire };
                let spec =
                    RunSpec::new("acrobot-v1", AlgoId::A2c, BehaviourPolicy::Softmax, shape, (1, 1), 1, 0).unwrap();
                let actor =
                    Actor::new(&spec.validate().unwrap(), &flow, (0, 1), rlcore::rng::seeded(1), Choosing::Behaviour)
                        .unwrap();
                assert_eq!(actor.net().activation(), nn);
            }
        }
        space.remove_leftovers();
    }

    /// An actor on a real weights flow, with weights published by hand.
    fn with_actor(policy: BehaviourPolicy, choosing: Choosing, check: impl FnOnce(&mut Actor, &mut dyn FnMut(f32))) {
        with_ladder_actor(policy, choosing, 0.0, check);
    }

    /// [`with_actor`] in a run whose spec has an ε ladder of α `ladder`
    /// (one actor, two environments: exponents 1 and 1 + α).
    fn with_ladder_actor(
        policy: BehaviourPolicy,
        choosing: Choosing,
        ladder: f32,
        check: impl FnOnce(&mut Actor, &mut dyn FnMut(f32)),
    ) {
        let space =
            protocol::ipc::RunSpace::for_run(&format!("t{}-actor-{}-{ladder}", std::process::id(), policy as u8))
                .unwrap();
        {
            let node = space.node("actor-0").unwrap();
            let shape = NetworkShape { sizes: &[2, 3], bias: true, head: Head::QValues, activation: Activation::Relu };
            let spec = RunSpec::new("acrobot-v1", AlgoId::Dqn, policy, shape, (1, 2), 1, 0)
                .and_then(|s| s.with_epsilon_ladder(ladder))
                .unwrap();
            let valid = spec.validate().unwrap();
            let flow = space.weights(&node, 1).unwrap();
            let publisher = flow.samples.publisher_builder().initial_max_slice_len(9).create().unwrap();
            let mut actor = Actor::new(&valid, &flow, (0, 2), rlcore::rng::seeded(1), choosing).unwrap();
            // W = 0 except W[2][0] = 1 (output 2 copies input 0); biases 0, 0.5, 0.
            let params = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
            let mut sequence = 0;
            let mut publish = |epsilon: f32| {
                sequence += 1;
                let h = WeightsHeader {
                    version: sequence,
                    sequence,
                    layout_hash: spec.layout_hash,
                    n_params: 9,
                    epsilon,
                    tau: 1.0,
                    algo: AlgoId::Dqn.code(),
                    ..Default::default()
                };
                let mut s = publisher.loan_slice_uninit(9).unwrap();
                *s.user_header_mut() = h;
                s.write_from_slice(&params).send().unwrap();
            };
            check(&mut actor, &mut publish);
        }
        space.remove_leftovers();
    }

    #[test]
    fn greedy_actions_follow_the_weights_and_say_their_probability() {
        with_actor(BehaviourPolicy::EpsilonGreedy, Choosing::Behaviour, |actor, publish| {
            assert!(!actor.ready(), "no weights yet");
            publish(0.0);
            assert!(matches!(actor.update().unwrap(), Poll::Updated(1)));
            assert!(actor.ready());
            // obs (5, 0): outputs (0, 0.5, 5) → action 2; obs (-5, 0): (0, 0.5, -5) → action 1.
            let (a, p) = actor.select_actions(&[5.0, 0.0, -5.0, 0.0]);
            assert_eq!((a, p), (&[2, 1][..], &[1.0, 1.0][..]));
            publish(0.3);
            actor.update().unwrap();
            let (_, p) = actor.select_actions(&[5.0, 0.0, -5.0, 0.0]);
            for &p in p {
                assert!((p - (1.0 - 0.3 + 0.1)).abs() < 1e-6 || (p - 0.1).abs() < 1e-6, "{p}");
            }
        });
    }

    #[test]
    fn with_a_ladder_each_environment_acts_with_its_power_of_epsilon() {
        with_ladder_actor(BehaviourPolicy::EpsilonGreedy, Choosing::Behaviour, 1.0, |actor, publish| {
            publish(0.5);
            actor.update().unwrap();
            // Env 0 acts with ε = 0.5, env 1 with 0.5² = 0.25 (3 actions): the
            // probability of the greedy action is 1 − ε + ε/3, of another ε/3.
            let allowed = |eps: f32| [1.0 - eps + eps / 3.0, eps / 3.0];
            let mut explored = [0; 2];
            for _ in 0..4000 {
                let (a, p) = actor.select_actions(&[5.0, 0.0, -5.0, 0.0]);
                let greedy = [2, 1];
                for e in 0..2 {
                    let want = allowed([0.5, 0.25][e]);
                    let i = usize::from(a[e] != greedy[e]);
                    assert!((p[e] - want[i]).abs() < 1e-6, "env {e}: action {} p {}", a[e], p[e]);
                    explored[e] += i;
                }
            }
            // Non-greedy actions: 2/3 of ε's draws, 1333 and 667 of 4000 expected.
            assert!((1200..1470).contains(&explored[0]) && (560..780).contains(&explored[1]), "{explored:?}");
        });
    }

    #[test]
    fn softmax_and_random_actors_give_their_probabilities() {
        with_actor(BehaviourPolicy::Softmax, Choosing::Behaviour, |actor, publish| {
            publish(0.0);
            actor.update().unwrap();
            let (a, p) = actor.select_actions(&[0.0, 0.0, 0.0, 0.0]);
            // outputs (0, 0.5, 0) at τ = 1.
            let z = 2.0 + 0.5f32.exp();
            for (&a, &p) in a.iter().zip(p) {
                let expect = if a == 1 { 0.5f32.exp() / z } else { 1.0 / z };
                assert!((p - expect).abs() < 1e-6, "{a} {p}");
            }
        });
        with_actor(BehaviourPolicy::Softmax, Choosing::UniformRandom, |actor, _| {
            assert!(actor.ready(), "a random actor needs no weights");
            let (a, p) = actor.select_actions(&[0.0; 4]);
            assert!(a.iter().all(|&a| a < 3) && p.iter().all(|&p| (p - 1.0 / 3.0).abs() < 1e-6));
        });
    }
}
