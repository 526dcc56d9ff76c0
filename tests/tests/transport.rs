//! The transitions flow over real shared memory: an actor's publisher
//! batches, the learner's inbox wakes, drains in order, and rejects and
//! counts what must not be trained on (a NaN, an action out of range).

use actor::adder::TransitionPublisher;
use learner::inbox::{Arrival, TransitionInbox};
use protocol::check::Rejection;
use protocol::ipc::RunSpace;
use protocol::{TERMINATED, TransitionHeader};
use std::time::Duration;

#[test]
fn batches_arrive_in_order_and_bad_transitions_are_counted_not_used() {
    let space = RunSpace::for_run(&format!("t{}-transport", std::process::id())).unwrap();
    {
        let (actor_node, learner_node) = (space.node("actor-0").unwrap(), space.node("learner").unwrap());
        let mut inbox = TransitionInbox::new(&[space.transitions(&learner_node, 0, 1).unwrap()], 1, 6, 3).unwrap();
        let mut publisher = TransitionPublisher::new(&space.transitions(&actor_node, 0, 1).unwrap(), 64, 6).unwrap();
        // Attach the subscriber before the first batch (iceoryx2 connects lazily).
        assert_eq!(inbox.drain(usize::MAX, |_| {}).unwrap(), 0);

        for i in 0..1000u64 {
            let mut t = TransitionHeader {
                weights_version: i,
                action: (i % 3) as u32,
                reward: -1.0,
                flags: if i % 97 == 0 { TERMINATED } else { 0 },
                ..Default::default()
            };
            if i % 250 == 0 {
                t.action = 7;
            } else if i % 100 == 0 {
                t.reward = f32::NAN;
            }
            let obs = [i as f32; 6];
            publisher.add(&t, &obs, &obs).unwrap();
        }
        publisher.flush().unwrap();
        assert_eq!(publisher.published(), 1000);

        assert!(inbox.wait(Duration::from_secs(5)).unwrap() >= 1, "no wake-up from the actor");
        let mut seen = Vec::new();
        let mut first = Vec::new();
        inbox
            .drain(usize::MAX, |a| match a {
                Arrival::Accepted(t) => seen.push(t.weights_version),
                Arrival::Rejected { t, why, first: true } => first.push((why, t.weights_version)),
                Arrival::Rejected { .. } => {}
            })
            .unwrap();
        assert_eq!(inbox.received(), 1000);
        assert_eq!(seen.len(), 988);
        assert!(seen.windows(2).all(|w| w[0] < w[1]), "arrival order kept");
        assert!(!seen.contains(&100) && !seen.contains(&250));
        assert_eq!(inbox.rejections().count(Rejection::ActionOutOfRange), 4);
        assert_eq!(inbox.rejections().count(Rejection::NonFinite), 8);
        assert_eq!(
            first,
            vec![(Rejection::ActionOutOfRange, 0), (Rejection::NonFinite, 100)],
            "logged once per reason"
        );
    }
    space.remove_leftovers();
    assert!(space.segments().is_empty(), "shared memory left behind");
}

/// A peer whose batches are not whole transitions of the run's observation
/// size (another `obs_dim`, or an old layout) is refused batch by batch,
/// counted once per batch and never handed on; a good batch after it is.
#[test]
fn a_batch_of_another_observation_size_is_refused_whole() {
    use protocol::{OwnedTransition, TransitionWord};

    let space = RunSpace::for_run(&format!("t{}-ragged", std::process::id())).unwrap();
    {
        let (peer_node, learner_node) = (space.node("actor-0").unwrap(), space.node("learner").unwrap());
        let mut inbox = TransitionInbox::new(&[space.transitions(&learner_node, 0, 1).unwrap()], 1, 100, 3).unwrap();
        let flow = space.transitions(&peer_node, 0, 1).unwrap();
        let publisher = flow.samples.publisher_builder().initial_max_slice_len(1000).create().unwrap();
        assert_eq!(inbox.drain(usize::MAX, |_| {}).unwrap(), 0);
        let send = |words: &[TransitionWord]| {
            publisher.loan_slice_uninit(words.len()).unwrap().write_from_slice(words).send().unwrap();
        };
        // Three transitions of 6 values (30 words) where each should be 104 words.
        send(&OwnedTransition::batch(&vec![OwnedTransition::zeros(TransitionHeader::default(), 6); 3]));
        // Two good ones of 100 values.
        send(&OwnedTransition::batch(&vec![OwnedTransition::zeros(TransitionHeader::default(), 100); 2]));
        let mut accepted = 0;
        let taken = inbox
            .drain(usize::MAX, |a| match a {
                Arrival::Accepted(t) => {
                    assert_eq!(t.obs.len(), 100);
                    accepted += 1;
                }
                Arrival::Rejected { why, .. } => panic!("a transition of a refused batch was handed on: {why}"),
            })
            .unwrap();
        assert_eq!((taken, accepted), (2, 2));
        assert_eq!(inbox.rejections().count(Rejection::BatchLength), 1);
        assert_eq!(inbox.rejections().total(), 1);
    }
    space.remove_leftovers();
    assert!(space.segments().is_empty(), "shared memory left behind");
}

/// Weights reach an actor that joins late, newer versions replace older ones,
/// and weights for another network (or with a NaN) are refused, counted, and
/// the actor keeps acting with what it had.
#[test]
fn weights_reach_late_actors_and_bad_weights_are_refused() {
    use actor::weights_client::{Poll, WeightsClient};
    use learner::broadcast::WeightsPublisher;
    use protocol::WeightsHeader;

    let space = RunSpace::for_run(&format!("t{}-weights", std::process::id())).unwrap();
    {
        let (learner_node, actor_node) = (space.node("learner").unwrap(), space.node("actor-0").unwrap());
        let n = 1000;
        let header = |version, layout_hash| WeightsHeader {
            version,
            sequence: version,
            layout_hash,
            n_params: n as u32,
            algo: 3,
            ..Default::default()
        };
        let mut publisher = WeightsPublisher::new(&space.weights(&learner_node, 2).unwrap(), n).unwrap();
        let v1: Vec<f32> = (0..n).map(|i| i as f32).collect();
        publisher.publish(header(1, 42), &v1).unwrap();

        // The actor joins after the publish.
        let mut client = WeightsClient::new(&space.weights(&actor_node, 2).unwrap(), 42, n, 3).unwrap();
        publisher.update_connections().unwrap();
        assert_eq!(client.poll().unwrap(), Poll::Updated(1));
        assert_eq!(client.params(), v1.as_slice());
        assert_eq!(client.poll().unwrap(), Poll::Unchanged);

        publisher.publish(header(2, 99), &v1).unwrap();
        assert_eq!(client.poll().unwrap(), Poll::Rejected(Rejection::LayoutHash));
        let mut nan = v1.clone();
        nan[7] = f32::NAN;
        publisher.publish(header(3, 42), &nan).unwrap();
        assert_eq!(client.poll().unwrap(), Poll::Rejected(Rejection::NonFinite));
        assert_eq!(client.header().map(|h| h.version), Some(1), "kept the last good weights");
        assert_eq!(client.rejections().total(), 2);

        let v4: Vec<f32> = v1.iter().map(|x| x * 2.0).collect();
        publisher.publish(header(4, 42), &v4).unwrap();
        assert_eq!(client.poll().unwrap(), Poll::Updated(4));
        assert_eq!(client.params()[10], 20.0);
        assert_eq!(publisher.published(), 4);
    }
    space.remove_leftovers();
    assert!(space.segments().is_empty(), "shared memory left behind");
}
