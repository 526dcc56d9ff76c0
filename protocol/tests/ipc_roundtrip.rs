//! The message types cross iceoryx2 as declared: a `[Transition]` batch and
//! a weights sample with its header, in a run's own iceoryx2 space, which is
//! removed afterwards without a trace.

use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use protocol::ipc::RunSpace;
use protocol::{TRUNCATED, Transition, WeightsHeader};

#[test]
fn transitions_and_weights_round_trip() {
    let space = RunSpace::for_run(&format!("t{}-roundtrip", std::process::id())).unwrap();
    {
        let node = space.node("roundtrip").unwrap();
        let names = space.services();

        let svc = node
            .service_builder(&names.transitions.as_str().try_into().unwrap())
            .publish_subscribe::<[Transition]>()
            .subscriber_max_buffer_size(16)
            .open_or_create()
            .unwrap();
        let publisher = svc.publisher_builder().initial_max_slice_len(64).create().unwrap();
        let subscriber = svc.subscriber_builder().create().unwrap();
        let batch: Vec<Transition> = (0..64u32)
            .map(|i| Transition {
                action: i % 3,
                obs_len: 6,
                flags: if i == 63 { TRUNCATED } else { 0 },
                weights_version: 5,
                ..Default::default()
            })
            .collect();
        let sample = publisher.loan_slice_uninit(batch.len()).unwrap().write_from_slice(&batch);
        assert_eq!(sample.send().unwrap(), 1);
        let got = subscriber.receive().unwrap().expect("a batch");
        assert_eq!(got.payload(), batch.as_slice());
        assert!(got.payload()[63].truncated());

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
