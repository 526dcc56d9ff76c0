//! The spec service over real shared memory: a spec published before an
//! actor subscribes still reaches it (history 1, delivered when the
//! publisher updates its connections); an actor that only opens fails, with
//! the run named, when no learner created it; and a run is removed once no
//! process of it is alive, but not while one that is no actor lives.

use iceoryx2::port::update_connections::UpdateConnections;
use protocol::ipc::{IpcError, RunSpace};
use protocol::spec::{BehaviourPolicy, Head, NetworkShape};
use protocol::{AlgoId, RunSpec};
use std::time::{Duration, Instant};

fn spec() -> RunSpec {
    let shape = NetworkShape {
        sizes: &[6, 64, 64, 3],
        bias: false,
        head: Head::QValues,
        activation: protocol::spec::Activation::Relu,
    };
    RunSpec::new("acrobot-v1", AlgoId::Dqn, BehaviourPolicy::EpsilonGreedy, shape, (2, 4), 16, 9).unwrap()
}

#[test]
fn a_late_actor_gets_the_spec_and_without_a_learner_is_told_so() {
    let run = format!("t{}-specsvc", std::process::id());
    let space = RunSpace::for_run(&run).unwrap();
    {
        let actor = space.node("actor-0").unwrap();
        let started = Instant::now();
        match space.open_spec(&actor, Duration::from_millis(100)) {
            Err(e @ IpcError::NoLearner { .. }) => assert!(e.to_string().contains(&format!("rl/{run}/spec")), "{e}"),
            Err(e) => panic!("another error: {e}"),
            Ok(_) => panic!("opened a spec no learner created"),
        }
        assert!(started.elapsed() < Duration::from_secs(2), "the wait is bounded");

        let learner = space.node("learner").unwrap();
        let flow = space.spec(&learner, 2).unwrap();
        let publisher = flow.samples.publisher_builder().create().unwrap();
        publisher.send_copy(spec()).unwrap();

        let opened = space.open_spec(&actor, Duration::from_secs(5)).unwrap();
        let subscriber = opened.samples.subscriber_builder().create().unwrap();
        publisher.update_connections().unwrap();
        let got = *subscriber.receive().unwrap().expect("the spec, from history").payload();
        assert_eq!(got, spec());
        assert_eq!(got.validate().unwrap().sizes, [6, 64, 64, 3]);
    }
    space.remove_leftovers();
}

#[test]
fn a_run_is_removed_only_once_nothing_of_it_is_alive() {
    let space = RunSpace::for_run(&format!("t{}-unused", std::process::id())).unwrap();
    let watcher = space.node("launcher").unwrap();
    let learner = space.node("learner").unwrap();
    let flow = space.spec(&learner, 1).unwrap();
    // A service's port factory keeps its node alive: both go.
    drop(flow);
    drop(learner);
    // A live node that is no actor: the run stays, at once (no waiting for it).
    let started = Instant::now();
    let kept = space.remove_when_unused(Duration::from_secs(3), |n| n.starts_with("actor-"));
    assert_eq!(kept, ["launcher"]);
    assert!(started.elapsed() < Duration::from_secs(1), "waited for a node that is no actor");
    assert!(!space.segments().is_empty(), "removed while the launcher lives");
    drop(watcher);
    assert!(space.remove_when_unused(Duration::from_secs(3), |n| n.starts_with("actor-")).is_empty());
    assert!(space.segments().is_empty(), "left: {:?}", space.segments());
    let root = std::env::temp_dir().join(format!("rl-iceoryx2-t{}-unused", std::process::id()));
    assert!(!root.exists(), "the root directory stays");
}
