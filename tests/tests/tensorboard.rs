//! `--tensorboard DIR`: a run's scalars as TensorBoard event files, read back
//! here by a decoder of the record format and of the few protobuf fields
//! (written from TensorFlow's `event.proto` and `summary.proto`, not from the
//! writer), and compared with the metrics file, in one process and with
//! actors, and across a crash and `--resume`.

use integration_tests::{bin, scratch};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

/// A protobuf varint at `*at`.
fn varint(b: &[u8], at: &mut usize) -> u64 {
    let (mut v, mut shift) = (0u64, 0);
    loop {
        let byte = b[*at];
        *at += 1;
        v |= u64::from(byte & 0x7f) << shift;
        if byte < 0x80 {
            return v;
        }
        shift += 7;
    }
}

/// The fields of a protobuf message: (number, wire type, bytes of a
/// length-delimited or fixed field, or the varint).
fn fields(b: &[u8]) -> Vec<(u64, u64, Vec<u8>, u64)> {
    let mut out = Vec::new();
    let mut at = 0;
    while at < b.len() {
        let key = varint(b, &mut at);
        let (number, wire) = (key >> 3, key & 7);
        match wire {
            0 => {
                let v = varint(b, &mut at);
                out.push((number, wire, Vec::new(), v));
            }
            1 => {
                out.push((number, wire, b[at..at + 8].to_vec(), 0));
                at += 8;
            }
            2 => {
                let n = varint(b, &mut at) as usize;
                out.push((number, wire, b[at..at + n].to_vec(), 0));
                at += n;
            }
            5 => {
                out.push((number, wire, b[at..at + 4].to_vec(), 0));
                at += 4;
            }
            w => panic!("wire type {w}"),
        }
    }
    out
}

/// CRC-32C, bit by bit (the slow textbook form), masked as TensorFlow does.
fn masked_crc(b: &[u8]) -> u32 {
    let mut c = !0u32;
    for &byte in b {
        c ^= u32::from(byte);
        for _ in 0..8 {
            c = if c & 1 != 0 { (c >> 1) ^ 0x82F6_3B78 } else { c >> 1 };
        }
    }
    (!c).rotate_right(15).wrapping_add(0xa282_ead8)
}

/// What one event file holds: its file version, the steps of its SessionLog
/// STARTs, and every scalar as tag → [(step, value)].
#[derive(Default)]
struct Events {
    version: Option<String>,
    starts: Vec<u64>,
    scalars: BTreeMap<String, Vec<(u64, f32)>>,
}

fn read_events(path: &Path) -> Events {
    let bytes = std::fs::read(path).unwrap();
    let mut events = Events::default();
    let mut at = 0;
    while at < bytes.len() {
        let len = &bytes[at..at + 8];
        assert_eq!(masked_crc(len).to_le_bytes(), bytes[at + 8..at + 12], "length CRC at {at}");
        let n = u64::from_le_bytes(len.try_into().unwrap()) as usize;
        let data = &bytes[at + 12..at + 12 + n];
        assert_eq!(masked_crc(data).to_le_bytes(), bytes[at + 12 + n..at + 16 + n], "data CRC at {at}");
        at += 16 + n;
        let event = fields(data);
        let step = event.iter().find(|f| f.0 == 2).map_or(0, |f| f.3);
        for (number, _, body, _) in &event {
            match number {
                3 => events.version = Some(String::from_utf8(body.clone()).unwrap()),
                7 => {
                    assert!(fields(body).iter().any(|f| f.0 == 1 && f.3 == 1), "a SessionLog START");
                    events.starts.push(step);
                }
                5 => {
                    for value in fields(body).iter().filter(|f| f.0 == 1) {
                        let v = fields(&value.2);
                        let tag = String::from_utf8(v.iter().find(|f| f.0 == 1).unwrap().2.clone()).unwrap();
                        let x = f32::from_le_bytes(v.iter().find(|f| f.0 == 2).unwrap().2[..4].try_into().unwrap());
                        events.scalars.entry(tag).or_default().push((step, x));
                    }
                }
                _ => {}
            }
        }
    }
    events
}

/// The event files in `dir`, oldest first.
fn event_files(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut files: Vec<_> = std::fs::read_dir(dir).unwrap().flatten().map(|e| e.path()).collect();
    files.sort();
    assert!(files.iter().all(|f| f.file_name().unwrap().to_string_lossy().starts_with("events.out.tfevents.")));
    files
}

/// (env steps, return) of every episode line of a metrics file.
fn episodes(metrics: &Path) -> Vec<(u64, f32)> {
    std::fs::read_to_string(metrics)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v.get("episode").is_some())
        .map(|v| (v["env_steps"].as_u64().unwrap(), v["return"].as_f64().unwrap() as f32))
        .collect()
}

fn launcher(args: &[&str], tb: &Path, metrics: &Path) {
    let out = Command::new(bin("launcher"))
        .args(args)
        .arg("--tensorboard")
        .arg(tb)
        .arg("--metrics")
        .arg(metrics)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn every_episode_and_evaluation_is_a_scalar_at_its_env_steps_in_one_process_and_with_actors() {
    let dir = scratch("tensorboard");
    for (name, actors) in [("one", "0"), ("actors", "1")] {
        let (tb, metrics) = (dir.join(name), dir.join(format!("{name}.jsonl")));
        let args =
            ["--actors", actors, "--algo", "dqn", "--preset", "tuned", "--episodes", "40", "--eval-every", "20", "-q"];
        launcher(&args, &tb, &metrics);
        let files = event_files(&tb);
        assert_eq!(files.len(), 1, "{files:?}");
        let events = read_events(&files[0]);
        assert_eq!(events.version.as_deref(), Some("brain.Event:2"));
        assert!(events.starts.is_empty(), "a fresh run starts no session");
        assert_eq!(events.scalars["episode/return"], episodes(&metrics), "{name}");
        let eps = &events.scalars["train/epsilon"];
        assert_eq!(eps.len(), 40);
        assert!(eps.windows(2).all(|w| w[1].1 <= w[0].1 && w[1].0 > w[0].0), "ε decays along env steps: {eps:?}");
        let evals = &events.scalars["eval/mean_reward"];
        assert_eq!(evals.len(), 2, "{name}: {:?}", events.scalars.keys());
        for tag in ["rollout/ep_rew_mean", "rollout/ema", "episode/length", "train/learning_rate", "train/n_updates"] {
            assert_eq!(events.scalars[tag].len(), 40, "{name}: {tag}");
        }
    }
}

#[test]
fn a_resumed_run_starts_a_session_just_after_its_checkpoint() {
    let dir = scratch("tensorboard-resume");
    let (tb, metrics, ck) = (dir.join("tb"), dir.join("m.jsonl"), dir.join("ck"));
    let ck = ck.display().to_string();
    let run = ["--actors", "0", "--algo", "dqn", "--preset", "tuned", "--checkpoint-dir", &ck, "-q"];
    launcher(&[&run[..], &["--episodes", "20"]].concat(), &tb, &metrics);
    launcher(&[&run[..], &["--episodes", "30", "--resume"]].concat(), &tb, &metrics);
    let files = event_files(&tb);
    assert_eq!(files.len(), 2, "{files:?}");
    let (first, second) = (read_events(&files[0]), read_events(&files[1]));
    let at = first.scalars["episode/return"].last().unwrap().0;
    // TensorBoard drops what an earlier file has at the START's step or later.
    assert_eq!(second.starts, [at + 1]);
    let mut both = first.scalars["episode/return"].clone();
    both.extend(&second.scalars["episode/return"]);
    assert_eq!(both, episodes(&metrics));
}
