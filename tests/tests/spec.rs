//! The run spec, end to end, with no launcher: a learner started by hand
//! publishes it; a foreign peer that knows only `protocol/README.md` decodes
//! it from raw bytes and finds the learner's network in it; and an actor told
//! only the run id and its index takes part in every algorithm's run, after
//! which the learner leaves nothing of the run behind.

use iceoryx2::prelude::*;
use integration_tests::{bin, scratch, shm_segments};
use learner::config::Config;
use protocol::ipc::RunSpace;
use protocol::{AlgoId, WeightsHeader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The spec as a peer in another language declares it: 176 opaque bytes,
/// alignment 8, under the README's type name.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("rl::RunSpec")]
#[repr(C)]
#[repr(align(8))]
struct RawSpec {
    bytes: [u8; 176],
}

fn u32_at(b: &[u8], off: usize) -> u32 {
    u32::from_le_bytes(b[off..off + 4].try_into().unwrap())
}

fn u64_at(b: &[u8], off: usize) -> u64 {
    u64::from_le_bytes(b[off..off + 8].try_into().unwrap())
}

/// The README's `layout_hash`: FNV-1a 64 over, as u64 little-endian each,
/// the number of sizes, every size, then the bias flag.
fn readme_layout_hash(sizes: &[u64], bias: bool) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for v in std::iter::once(sizes.len() as u64).chain(sizes.iter().copied()).chain([u64::from(bias)]) {
        for byte in v.to_le_bytes() {
            h = (h ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// Wait (bounded) for the child to end; kill it if it does not.
fn wait_bounded(child: &mut Child, within: Duration) -> std::process::ExitStatus {
    let deadline = Instant::now() + within;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if Instant::now() >= deadline {
            let _ = child.kill();
            return child.wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_foreign_peer_reads_the_spec_by_the_readmes_offsets() {
    let cases: [(&str, &[&str]); 2] = [("dqn", &["--epsilon-ladder", "3"]), ("td-a2c", &["--shared-net"])];
    for (algo, extra) in cases {
        let run = format!("t{}-spec-{algo}", std::process::id());
        let mut learner = Command::new(bin("learner"))
            .args(["--run", &run, "--actors", "3", "--envs", "5", "--algo", algo, "--seed", "42", "--quiet"])
            .args(extra)
            .args(["--idle-timeout", "30"])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let space = RunSpace::for_run(&run).unwrap();
        let (b, header, payload_len) = {
            let node = space.node("foreign").unwrap();
            let name: ServiceName = format!("rl/{run}/spec").as_str().try_into().unwrap();
            let deadline = Instant::now() + Duration::from_secs(30);
            let spec_svc = loop {
                match node.service_builder(&name).publish_subscribe::<RawSpec>().open() {
                    Ok(s) => break s,
                    Err(e) => assert!(Instant::now() < deadline, "no spec service: {e:?}"),
                }
                std::thread::sleep(Duration::from_millis(20));
            };
            let spec_sub = spec_svc.subscriber_builder().create().unwrap();
            let weights_svc = space.weights(&node, 3).unwrap();
            let weights_sub = weights_svc.samples.subscriber_builder().create().unwrap();
            let (mut spec, mut weights) = (None, None);
            while spec.is_none() || weights.is_none() {
                assert!(Instant::now() < deadline, "no spec or weights from the learner");
                if let Some(s) = spec_sub.receive().unwrap() {
                    spec = Some(s.payload().bytes);
                }
                if let Some(w) = weights_sub.receive().unwrap() {
                    let h: WeightsHeader = *w.user_header();
                    weights = Some((h, w.payload().len()));
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            let (h, len) = weights.unwrap();
            (spec.unwrap(), h, len)
        };
        let _ = Command::new("kill").args(["-TERM", &learner.id().to_string()]).status();
        let status = wait_bounded(&mut learner, Duration::from_secs(30));
        assert!(status.success(), "{algo}: the learner failed");

        // Decoded by the README's table only.
        assert_eq!(u32_at(&b, 0), 3, "{algo}: spec version");
        assert_eq!(b[4], algo.parse::<AlgoId>().unwrap().code(), "{algo}");
        let env_len = b[8..72].iter().position(|&c| c == 0).expect("a NUL-terminated name");
        assert_eq!(&b[8..8 + env_len], b"acrobot-v1");
        let (obs_dim, n_actions) = (u32_at(&b, 72) as u64, u32_at(&b, 76) as u64);
        assert_eq!((obs_dim, n_actions), (6, 3));
        let n_sizes = usize::from(b[80]);
        let sizes: Vec<u64> = (0..n_sizes).map(|i| u64::from(u32_at(&b, 88 + 4 * i))).collect();
        assert!((n_sizes..15).all(|i| u32_at(&b, 88 + 4 * i) == 0), "{algo}: unused sizes are 0");
        let ladder = f32::from_le_bytes(b[148..152].try_into().unwrap());
        assert_eq!(ladder, if algo == "dqn" { 3.0 } else { 0.0 }, "{algo}: the ε ladder's α");
        assert_eq!(u16::from_le_bytes([b[82], b[83]]), 3, "{algo}: actors");
        assert_eq!(u32_at(&b, 84), 5, "{algo}: environments per actor = the learner's --envs");
        assert_eq!(u64_at(&b, 160), 42, "{algo}: seed");
        assert_eq!(b[6], 1, "{algo}: ReLU hidden layers, linear output");
        let bias = b[7] == 1;

        // The learner's network: Table 1's layer sizes and its weights.
        let mut cfg = Config::defaults(algo.parse().unwrap());
        cfg.shared_net = extra.contains(&"--shared-net");
        let head_outputs = if cfg.shared_net { 4 } else { 3 };
        let table1: Vec<u64> = cfg.layer_sizes(6, head_outputs).into_iter().map(|s| s as u64).collect();
        assert_eq!(sizes, table1, "{algo}: layer sizes");
        assert_eq!(bias, cfg.bias, "{algo}: bias flag");
        let (policy, head) = (b[5], b[81]);
        if algo == "dqn" {
            assert_eq!((policy, head), (1, 1), "dqn: ε-greedy over Q-values");
        } else {
            assert_eq!((policy, head), (2, 3), "td-a2c --shared-net: softmax over logits, then V(s)");
        }
        let hash = readme_layout_hash(&sizes, bias);
        assert_eq!(u64_at(&b, 168), hash, "{algo}: the spec's layout hash is the README's encoding");
        assert_eq!(header.layout_hash, hash, "{algo}: the weights carry the same layout hash");
        let params: u64 = sizes.windows(2).map(|w| w[0] * w[1] + if bias { w[1] } else { 0 }).sum();
        assert_eq!(u64::from(u32_at(&b, 156)), params, "{algo}: n_params");
        assert_eq!((u64::from(header.n_params), payload_len as u64), (params, params), "{algo}: weights length");
        assert!(u32_at(&b, 152) >= 1, "{algo}: a batch size");
        space.remove_leftovers();
    }
}

#[test]
fn an_actor_told_only_its_run_and_index_joins_a_learner_started_by_hand() {
    let dir = scratch("spec-by-hand");
    for algo in ["q", "sarsa", "dqn", "dqn-sarsa", "reinforce", "mc-a2c", "td-a2c"] {
        let run = format!("t{}-hand-{algo}", std::process::id());
        let metrics = dir.join(format!("{algo}.jsonl"));
        let mut learner = Command::new(bin("learner"))
            .args(["--run", &run, "--actors", "1", "--algo", algo, "--hidden", "32", "--episodes", "6", "--quiet"])
            .args(["--idle-timeout", "30", "--metrics"])
            .arg(&metrics)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut actor =
            Command::new(bin("actor")).args(["--run", &run, "--index", "0"]).stderr(Stdio::piped()).spawn().unwrap();
        let status = wait_bounded(&mut learner, Duration::from_secs(120));
        let actor_status = wait_bounded(&mut actor, Duration::from_secs(30));
        let read = |c: &mut Child| {
            let mut s = String::new();
            std::io::Read::read_to_string(c.stderr.as_mut().unwrap(), &mut s).unwrap();
            s
        };
        let (lerr, aerr) = (read(&mut learner), read(&mut actor));
        assert!(status.success(), "{algo}: learner failed: {lerr}\nactor: {aerr}");
        assert!(actor_status.success(), "{algo}: actor failed: {aerr}");
        let lines: Vec<serde_json::Value> =
            std::fs::read_to_string(&metrics).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        let summary = &lines.last().unwrap()["summary"];
        assert_eq!(summary["episodes"], 6, "{algo}: {lerr}");
        assert!(lines[..6].iter().all(|e| e["actor"] == 0), "{algo}: every episode from actor 0");
        assert_eq!(summary["distributed"]["transitions_rejected"], 0, "{algo}: rejections");
        assert!(summary["distributed"]["transitions_received"].as_u64().unwrap() > 0, "{algo}");
        assert!(aerr.contains(" 0 refused"), "{algo}: the actor refused weights: {aerr}");
        assert_eq!(shm_segments(&run), Vec::<String>::new(), "{algo}: the learner left shared memory");
        assert!(!std::env::temp_dir().join(format!("rl-iceoryx2-{run}")).exists(), "{algo}: root directory left");
    }
}

/// A second actor of an index already in the run is refused (it would
/// interleave one stream's episodes), and an actor whose learner was killed
/// without a STOP gives up after `--learner-timeout` instead of waiting for
/// credit forever.
#[test]
fn an_index_is_one_actor_and_an_actor_without_a_learner_gives_up() {
    let dir = scratch("spec-gone");
    let run = format!("t{}-gone", std::process::id());
    let metrics = dir.join("m.jsonl");
    let mut learner = Command::new(bin("learner"))
        .args(["--run", &run, "--actors", "1", "--algo", "dqn", "--hidden", "32", "--episodes", "100000", "--quiet"])
        .args(["--idle-timeout", "60", "--metrics"])
        .arg(&metrics)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut actor = Command::new(bin("actor"))
        .args(["--run", &run, "--index", "0", "--learner-timeout", "2"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let joined = Instant::now();
    while std::fs::read_to_string(&metrics).map_or(0, |t| t.lines().count()) < 3 {
        assert!(joined.elapsed() < Duration::from_secs(60), "no episodes from the actor");
        std::thread::sleep(Duration::from_millis(50));
    }
    let twin = Command::new(bin("actor")).args(["--run", &run, "--index", "0"]).output().unwrap();
    let said = String::from_utf8_lossy(&twin.stderr);
    assert_eq!(twin.status.code(), Some(2), "{said}");
    assert!(said.contains("has another actor with --index 0 alive"), "{said}");

    learner.kill().unwrap();
    learner.wait().unwrap();
    let killed = Instant::now();
    let status = wait_bounded(&mut actor, Duration::from_secs(30));
    let mut aerr = String::new();
    std::io::Read::read_to_string(actor.stderr.as_mut().unwrap(), &mut aerr).unwrap();
    assert_eq!(status.code(), Some(2), "{aerr}");
    assert!(aerr.contains(&format!("run '{run}' has had no learner for")), "{aerr}");
    assert!(killed.elapsed() < Duration::from_secs(20), "gave up after {:?}", killed.elapsed());
    RunSpace::for_run(&run).unwrap().remove_leftovers();
}
