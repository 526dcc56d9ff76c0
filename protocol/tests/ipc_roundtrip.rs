//! The message types cross iceoryx2 as declared: a `[TransitionWord]` batch and
//! a weights sample with its header, in a run's own iceoryx2 space, which is
//! removed afterwards without a trace.

use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use protocol::ipc::RunSpace;
use protocol::{Batch, OwnedTransition, TRUNCATED, TransitionHeader, TransitionWord, WeightsHeader};

#[test]
fn transitions_and_weights_round_trip() {
    let space = RunSpace::for_run(&format!("t{}-roundtrip", std::process::id())).unwrap();
    {
        let node = space.node("roundtrip").unwrap();
        let names = space.services();

        let svc = node
            .service_builder(&names.transitions.as_str().try_into().unwrap())
            .publish_subscribe::<[TransitionWord]>()
            .subscriber_max_buffer_size(16)
            .open_or_create()
            .unwrap();
        let publisher =
            svc.publisher_builder().initial_max_slice_len(64 * protocol::stride_words(100)).create().unwrap();
        let subscriber = svc.subscriber_builder().create().unwrap();
        let d = 100;
        let ts: Vec<OwnedTransition> = (0..64u32)
            .map(|i| {
                let h = TransitionHeader {
                    action: i % 3,
                    flags: if i == 63 { TRUNCATED } else { 0 },
                    weights_version: 5,
                    ..Default::default()
                };
                let mut t = OwnedTransition::zeros(h, d);
                t.obs.iter_mut().enumerate().for_each(|(j, v)| *v = (i as usize * d + j) as f32);
                t
            })
            .collect();
        let batch = OwnedTransition::batch(&ts);
        let sample = publisher.loan_slice_uninit(batch.len()).unwrap().write_from_slice(&batch);
        assert_eq!(sample.send().unwrap(), 1);
        let got = subscriber.receive().unwrap().expect("a batch");
        assert_eq!(got.payload(), batch.as_slice());
        let back = Batch::new(got.payload(), d).unwrap();
        assert_eq!(back.iter().map(|t| OwnedTransition::of(&t)).collect::<Vec<_>>(), ts);
        assert!(back.iter().nth(63).unwrap().truncated());

        let weights = node
            .service_builder(&names.weights.as_str().try_into().unwrap())
            .publish_subscribe::<[f32]>()
            .user_header::<WeightsHeader>()
            .history_size(1)
            .subscriber_max_buffer_size(1)
            .open_or_create()
            .unwrap();
        let wpub = weights.publisher_builder().initial_max_slice_len(1000).create().unwrap();
        let params: Vec<f32> = (0..1000).map(|i| i as f32 * 0.5).collect();
        let mut w = wpub.loan_slice_uninit(params.len()).unwrap();
        *w.user_header_mut() =
            WeightsHeader { version: 9, layout_hash: 42, n_params: 1000, algo: 3, ..Default::default() };
        w.write_from_slice(&params).send().unwrap();
        // A subscriber that joins late still gets the latest weights (history 1).
        let wsub = weights.subscriber_builder().create().unwrap();
        wpub.update_connections().unwrap();
        let got = wsub.receive().unwrap().expect("the last weights");
        assert_eq!(got.user_header().version, 9);
        assert_eq!(got.payload(), params.as_slice());
        assert!(!space.segments().is_empty(), "the services live in the run's own segments");
    }
    space.remove_leftovers();
    assert_eq!(space.segments(), Vec::<String>::new());
}

#[test]
fn two_runs_do_not_see_each_other() {
    let a = RunSpace::for_run(&format!("t{}-a", std::process::id())).unwrap();
    let b = RunSpace::for_run(&format!("t{}-b", std::process::id())).unwrap();
    {
        let (na, nb) = (a.node("n").unwrap(), b.node("n").unwrap());
        let name: ServiceName = "rl/same/name".try_into().unwrap();
        let sa = na.service_builder(&name).publish_subscribe::<u64>().open_or_create().unwrap();
        let sb = nb.service_builder(&name).publish_subscribe::<u64>().open_or_create().unwrap();
        let (pa, sub_b) = (sa.publisher_builder().create().unwrap(), sb.subscriber_builder().create().unwrap());
        assert_eq!(pa.send_copy(7).unwrap(), 0, "run a's publisher reached run b's subscriber");
        assert!(sub_b.receive().unwrap().is_none());
    }
    a.remove_leftovers();
    b.remove_leftovers();
    assert!(a.segments().is_empty() && b.segments().is_empty());
}
