//! The message types cross iceoryx2 as declared: a `[Transition]` batch and
//! a weights sample with its header, in an isolated iceoryx2 configuration
//! (own prefix and root path) that is removed afterwards.

use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use protocol::{Services, TRUNCATED, Transition, WeightsHeader};

/// A configuration no other test or run shares.
fn isolated_config(tag: &str) -> (Config, std::path::PathBuf, String) {
    let prefix = format!("rlt{}{tag}_", std::process::id());
    let root = std::env::temp_dir().join(format!("rl-iox-{}-{tag}/", std::process::id()));
    std::fs::create_dir_all(&root).unwrap();
    let mut cfg = Config::default();
    cfg.global.prefix = FileName::new(prefix.as_bytes()).unwrap();
    cfg.global.set_root_path(&Path::new(root.to_str().unwrap().as_bytes()).unwrap());
    (cfg, root, prefix)
}

fn remove_leftovers(root: &std::path::Path, prefix: &str) {
    let _ = std::fs::remove_dir_all(root);
    if let Ok(dir) = std::fs::read_dir("/dev/shm") {
        for e in dir.flatten() {
            if e.file_name().to_string_lossy().starts_with(prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

#[test]
fn transitions_and_weights_round_trip() {
    let (cfg, root, prefix) = isolated_config("rt");
    {
        let node = NodeBuilder::new().config(&cfg).create::<ipc::Service>().unwrap();
        let names = Services::for_run("test").unwrap();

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
    }
    remove_leftovers(&root, &prefix);
}
