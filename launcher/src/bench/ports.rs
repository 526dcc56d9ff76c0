//! The learner's side of a transport benchmark, shared by the local rows
//! ([`super::transport`], [`super::python_actors`]) and the remote ones
//! ([`super::remote`]): the real inbox, credit grants, weights and spec
//! publishers and the stop of a run named `run`, for actors that act
//! ε-greedy on DQN's network of Table 1 (what `actor bench` and the Python
//! actors build from the spec). Who starts the actors, and where, is the
//! row's business; this is what the learner does meanwhile.

use anyhow::{Result, bail};
use learner::broadcast::WeightsPublisher;
use learner::grants::CreditGrants;
use learner::inbox::TransitionInbox;
use learner::run_spec::SpecPublisher;
use protocol::control::{EVERY_ACTOR, STOP};
use protocol::ipc::{EpisodeFlow, IpcError, RunSpace};
use protocol::spec::{BehaviourPolicy, Head, NetworkShape};
use protocol::{AlgoId, Control, RunSpec, WeightsHeader, unix_ns};
use rlcore::nn::{Init, Mlp};
use rlcore::rng::seeded;
use std::time::{Duration, Instant};

/// The environment a benchmark's actors step, as the run spec names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BenchEnv {
    /// The spec's env name (a Python actor steps its Gymnasium twin).
    pub name: &'static str,
    /// Gymnasium's id, for rows.
    pub gym_id: &'static str,
    /// Observation size.
    pub obs_dim: usize,
    /// Actions.
    pub n_actions: usize,
}

/// Acrobot-v1: built in (Rust actors) and Gymnasium's twin (Python actors).
pub const ACROBOT: BenchEnv = BenchEnv { name: "acrobot-v1", gym_id: "Acrobot-v1", obs_dim: 6, n_actions: 3 };

/// Gymnasium's CartPole-v1 (Python actors only).
pub const CARTPOLE: BenchEnv = BenchEnv { name: "gym:CartPole-v1", gym_id: "CartPole-v1", obs_dim: 4, n_actions: 2 };

/// How often [`LearnerPorts::pump`] looks for actors that connected since.
const CONNECTIONS_EVERY: Duration = Duration::from_millis(50);

/// Removes a benchmark run's shared memory when dropped.
struct SpaceGuard(RunSpace);

impl Drop for SpaceGuard {
    fn drop(&mut self) {
        self.0.remove_leftovers();
    }
}

/// The learner's ports of one benchmark run, and the weights it publishes.
pub struct LearnerPorts {
    /// The run's name (`actor bench --run`, `rl_actor --run`, the bridges').
    pub run: String,
    actors: usize,
    /// What the actors' transitions arrive in.
    pub inbox: TransitionInbox,
    /// Each actor's credit.
    pub grants: CreditGrants,
    weights: WeightsPublisher,
    spec: SpecPublisher,
    _episodes: EpisodeFlow,
    control: iceoryx2::port::publisher::Publisher<iceoryx2::prelude::ipc::Service, Control, ()>,
    /// The spec's network and the weights `publish` sends: its Xavier-normal
    /// start, as a learner's first broadcast.
    layout_hash: u64,
    params: Vec<f32>,
    last_connections: Instant,
    _node: iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
    /// Last, so that it goes after every port (fields drop in order).
    _space: SpaceGuard,
}

impl LearnerPorts {
    /// The ports of run `run` for `actors` actors of `envs` environments of
    /// `env` each, publishing batches of `batch`, and its spec published.
    pub fn open(run: String, actors: usize, (envs, batch): (usize, usize), env: BenchEnv) -> Result<LearnerPorts> {
        let space = RunSpace::for_run(&run)?;
        let node = space.node("learner")?;
        let flows = (0..actors).map(|i| space.transitions(&node, i, actors)).collect::<Result<Vec<_>, _>>()?;
        let inbox = TransitionInbox::new(&flows, envs, env.obs_dim, env.n_actions)?;
        let credit = (0..actors).map(|i| space.credit(&node, i)).collect::<Result<Vec<_>, _>>()?;
        let grants = CreditGrants::new(&credit)?;
        let net = Mlp::new(&[env.obs_dim, 256, 256, env.n_actions], false, 0.0)?;
        let mut params = vec![0.0; net.n_params()];
        net.init_params(&mut params, Init::XavierNormal, &mut seeded(2));
        let weights = WeightsPublisher::new(&space.weights(&node, actors)?, net.n_params())?;
        let control = space
            .control(&node, actors)?
            .samples
            .publisher_builder()
            .create()
            .map_err(|e| IpcError::port("control publisher")(&e))?;
        let episodes = space.episodes(&node, actors)?;
        let shape = NetworkShape {
            sizes: net.sizes(),
            bias: net.has_bias(),
            head: Head::QValues,
            activation: protocol::spec::Activation::Relu,
        };
        let spec =
            RunSpec::new(env.name, AlgoId::Dqn, BehaviourPolicy::EpsilonGreedy, shape, (actors, envs), batch, 1)?;
        let spec = SpecPublisher::publish(&space.spec(&node, actors)?, spec)?;
        Ok(LearnerPorts {
            run,
            actors,
            inbox,
            grants,
            weights,
            spec,
            _episodes: episodes,
            control,
            layout_hash: net.layout_hash(),
            params,
            last_connections: Instant::now(),
            _node: node,
            _space: SpaceGuard(space),
        })
    }

    /// Publish weights `sequence` (ε = 0.1).
    pub fn publish(&mut self, sequence: u64) -> Result<()> {
        let header = WeightsHeader {
            version: sequence,
            sequence,
            published_ns: unix_ns(),
            layout_hash: self.layout_hash,
            n_params: self.params.len() as u32,
            epsilon: 0.1,
            tau: 1.0,
            algo: AlgoId::Dqn.code(),
            _pad: [0; 3],
        };
        self.weights.publish(header, &self.params)?;
        Ok(())
    }

    /// Let actors that connected since hear the latest grant, weights and spec.
    pub fn update_connections(&mut self) -> Result<()> {
        self.grants.update_connections()?;
        self.weights.update_connections()?;
        self.spec.update_connections()?;
        self.last_connections = Instant::now();
        Ok(())
    }

    /// Consume what arrived; keep every actor `slack` ahead; returns
    /// transitions taken.
    pub fn pump(&mut self, slack: u64) -> Result<u64> {
        if self.last_connections.elapsed() >= CONNECTIONS_EVERY {
            self.update_connections()?;
        }
        let before = self.inbox.received();
        self.inbox.drain(64, |_| {})?;
        self.grants.top_up_all(&self.inbox, slack)?;
        Ok(self.inbox.received() - before)
    }

    /// [`pump`](Self::pump) until every actor has delivered, asking `alive`
    /// (which fails if a process of the row has ended) between tries.
    ///
    /// # Errors
    /// From `alive`, or an actor delivered nothing within `within`.
    pub fn wait_for_every_actor(
        &mut self,
        slack: u64,
        within: Duration,
        mut alive: impl FnMut() -> Result<()>,
    ) -> Result<()> {
        let started = Instant::now();
        while (0..self.actors).any(|i| self.inbox.consumed(i) == 0) {
            alive()?;
            if started.elapsed() > within {
                bail!("an actor delivered nothing within {} s", within.as_secs());
            }
            if self.pump(slack)? == 0 {
                self.inbox.wait(Duration::from_millis(5))?;
            }
        }
        Ok(())
    }

    /// [`pump`](Self::pump) for `window`, waiting for the inbox whenever
    /// nothing arrived; returns transitions taken.
    pub fn pump_for(&mut self, window: Duration, slack: u64) -> Result<u64> {
        let (start, mut n) = (Instant::now(), 0);
        while start.elapsed() < window {
            let got = self.pump(slack)?;
            n += got;
            if got == 0 {
                self.inbox.wait(Duration::from_millis(5))?;
            }
        }
        Ok(n)
    }

    /// Fail if the inbox refused any transition (an ingest row counts only
    /// sound ones).
    pub fn refuse_rejections(&self) -> Result<()> {
        let rejected = self.inbox.rejections().total();
        if rejected > 0 {
            bail!("the inbox rejected {rejected} of {} transitions", self.inbox.received());
        }
        Ok(())
    }

    /// The weights rows' loop: weights 1 for 300 ms, then sets `2 ..= rounds
    /// + 1`, `gap` apart, pumping with `slack` meanwhile.
    pub fn broadcast_rounds(&mut self, rounds: usize, gap: Duration, slack: u64) -> Result<()> {
        let warm = Instant::now() + Duration::from_millis(300);
        while Instant::now() < warm {
            self.pump(slack)?;
            std::thread::sleep(Duration::from_millis(1));
        }
        for sequence in 2..rounds as u64 + 2 {
            self.publish(sequence)?;
            let next = Instant::now() + gap;
            while Instant::now() < next {
                self.pump(slack)?;
                std::thread::sleep(Duration::from_micros(200));
            }
        }
        Ok(())
    }

    /// Tell every actor to stop, and wake those that wait for credit.
    pub fn stop(&mut self) -> Result<()> {
        let stop = Control { sequence: 1, command: STOP, actor: EVERY_ACTOR, _pad: [0; 2] };
        self.control.send_copy(stop).map_err(|e| IpcError::port("send stop")(&e))?;
        self.grants.wake_all()?;
        Ok(())
    }
}
