//! Recordings and the learner standalone, through the real binaries: actors
//! record with `--record`, `learner inspect` reads the files,
//! `learner --from-recording` trains a DQN on them with no actors, and
//! `launcher eval` plays the saved policy. Damaged and foreign files get one
//! clear line naming the file, never a panic. The learner tells the truth:
//! only whole episodes count, foreign records are rejected and counted, and
//! too few transitions for a mini-batch are an error, not "1000 updates".

use integration_tests::{bin, scratch};
use learner::offline::load;
use protocol::check::Rejection;
use protocol::recording::{RecordingHeader, RecordingWriter};
use protocol::{AlgoId, OwnedTransition, TERMINATED, TransitionHeader};
use rlcore::env::EnvId;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn learner(args: &[&str], files: &[PathBuf]) -> Output {
    Command::new(bin("learner")).args(args).args(files).output().unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Measured: a lockstep DQN run of 300 episodes (42.5 k transitions, its
/// episodes' mean return −139) is enough for 30 000 offline updates to give
/// a greedy policy of −80.5 ± 16.8 over 100 episodes (20 000 gave −94.8).
/// Lockstep makes the recording, and so the whole test, the same on every
/// run.
#[test]
fn a_recorded_dqn_run_teaches_an_offline_dqn() {
    let dir = scratch("offline-learn");
    let rec = dir.join("rec");
    let out = Command::new(bin("launcher"))
        .args(["--actors", "2", "--algo", "dqn", "--episodes", "300", "--seed", "1", "--lockstep", "8", "-q"])
        .arg("--record")
        .arg(&rec)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let files = vec![rec.join("actor-0.tdat"), rec.join("actor-1.tdat")];

    let inspect = learner(&["inspect"], &files);
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(inspect.status.success(), "{}", stderr(&inspect));
    assert_eq!(text.matches("acrobot-v1 (6 observations, 3 actions), algo dqn, seed 1").count(), 2, "{text}");
    assert_eq!(text.matches("no damage").count(), 2, "{text}");
    let episodes: u64 = text
        .lines()
        .filter_map(|l| l.split(", ").find(|p| p.ends_with(" episodes"))?.split(' ').next()?.parse::<u64>().ok())
        .sum();
    assert!((300..=310).contains(&episodes), "episodes in the recordings: {episodes}\n{text}");

    let policy = dir.join("dqn.rlp");
    let train = Command::new(bin("learner"))
        .args(["--algo", "dqn", "--seed", "1", "--updates", "30000", "--eval-episodes", "0", "-q", "--save"])
        .arg(&policy)
        .arg("--from-recording")
        .args(&files)
        .output()
        .unwrap();
    assert!(train.status.success(), "{}", stderr(&train));

    let eval = Command::new(bin("launcher"))
        .args(["eval", "--episodes", "100", "--seed", "5", "--json", "--weights"])
        .arg(&policy)
        .output()
        .unwrap();
    assert!(eval.status.success(), "{}", stderr(&eval));
    let v: serde_json::Value = serde_json::from_slice(&eval.stdout).unwrap();
    assert!(v["mean"].as_f64().unwrap() >= -100.0, "offline DQN's greedy policy: {v}");
    assert_eq!(v["episodes"], 100);
}

/// A small valid recording of `env`, with `episodes` episodes of 10 steps.
fn write_recording(path: &Path, env: EnvId, episodes: usize, poison: impl Fn(usize, &mut OwnedTransition)) {
    let (obs_dim, n_actions) = if env == EnvId::AcrobotV1 { (6, 3) } else { (2, 3) };
    let mut w =
        RecordingWriter::create(path, &RecordingHeader::new(env.as_str(), (obs_dim, n_actions), AlgoId::Dqn, 1, 0))
            .unwrap();
    for e in 0..episodes {
        let batch: Vec<OwnedTransition> = (0..10)
            .map(|i| {
                let h = TransitionHeader {
                    action: (i % 3) as u32,
                    reward: -1.0,
                    flags: if i == 9 { TERMINATED } else { 0 },
                    ..Default::default()
                };
                let mut t = OwnedTransition::zeros(h, obs_dim);
                t.obs[0] = i as f32 / 10.0;
                t.next_obs[0] = (i + 1) as f32 / 10.0;
                poison(e * 10 + i, &mut t);
                t
            })
            .collect();
        w.append(&OwnedTransition::batch(&batch)).unwrap();
    }
}

fn offline(files: &[PathBuf], extra: &[&str]) -> Output {
    learn(files, &[&["--updates", "50"], extra].concat())
}

/// `learner --from-recording FILES` with a small network, one evaluation episode and `extra`.
fn learn(files: &[PathBuf], extra: &[&str]) -> Output {
    Command::new(bin("learner"))
        .args(["--algo", "dqn", "--hidden", "16", "--eval-episodes", "1", "-q"])
        .args(extra)
        .arg("--from-recording")
        .args(files)
        .output()
        .unwrap()
}

/// Wrong magic, unknown version, another environment, a truncated header:
/// exit code ≠ 0 and one line naming the file and the reason.
#[test]
fn foreign_and_broken_files_are_refused_with_the_reason() {
    let dir = scratch("offline-bad");
    let good = dir.join("good.tdat");
    write_recording(&good, EnvId::AcrobotV1, 3, |_, _| {});
    let bytes = std::fs::read(&good).unwrap();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("magic.tdat", b"GIF89a not a recording at all".to_vec(), "wrong magic bytes"),
        ("version.tdat", [&bytes[..6], &[9, 0], &bytes[8..]].concat(), "format version 9"),
        ("short.tdat", bytes[..12].to_vec(), "truncated header"),
        ("empty.tdat", Vec::new(), "truncated header"),
    ];
    for (name, data, reason) in cases {
        let path = dir.join(name);
        std::fs::write(&path, data).unwrap();
        let out = offline(std::slice::from_ref(&path), &[]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(&path.display().to_string()) && err.contains(reason), "{name}: {err}");
        assert_eq!(err.lines().count(), 1, "{name}: one line: {err}");
    }
    let car = dir.join("car.tdat");
    write_recording(&car, EnvId::MountainCarV0, 2, |_, _| {});
    let err = stderr(&offline(&[car], &[]));
    assert!(err.contains("car.tdat: a recording of mountaincar-v0, not acrobot-v1"), "{err}");
    let missing = dir.join("missing.tdat");
    assert!(stderr(&offline(&[missing], &[])).contains("missing.tdat: No such file"));
}

/// A corrupt chunk in the middle is an error naming the file and byte
/// offset; with --skip-corrupt it is skipped, reported, and the rest used. A
/// torn tail (a writer killed mid-chunk) keeps every whole chunk. NaN and
/// out-of-range actions in a recording are rejected and counted.
#[test]
fn damage_is_found_named_and_skipped_on_request() {
    let dir = scratch("offline-damage");
    let path = dir.join("r.tdat");
    write_recording(&path, EnvId::AcrobotV1, 5, |_, _| {});
    let mut bytes = std::fs::read(&path).unwrap();
    let header = 16 + u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize;
    let chunk = (bytes.len() - header) / 5;
    bytes[header + 2 * chunk + 50] ^= 0x55;
    std::fs::write(&path, &bytes).unwrap();

    let out = offline(std::slice::from_ref(&path), &[]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("corrupt chunk at byte offset {}", header + 2 * chunk)), "{err}");
    let out = offline(std::slice::from_ref(&path), &["--skip-corrupt"]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains(&format!("corrupt chunk at offset {}: {chunk} bytes skipped", header + 2 * chunk)), "{err}");
    assert!(err.contains(" 40 transitions"), "four chunks of ten used: {err}");

    let torn = dir.join("torn.tdat");
    std::fs::write(&torn, &std::fs::read(&path).unwrap()[..bytes.len() - chunk / 2]).unwrap();
    let inspect = learner(&["inspect"], &[torn]);
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(inspect.status.success());
    assert!(text.contains("3 chunks, 30 transitions"), "{text}");
    assert!(text.contains("torn tail") && text.contains("corrupt chunk"), "{text}");

    let poisoned = dir.join("poisoned.tdat");
    // Four episodes: the 37 that pass are more than a mini-batch (32).
    write_recording(&poisoned, EnvId::AcrobotV1, 4, |i, t| match i {
        3 => t.header.reward = f32::NAN,
        7 => t.next_obs[2] = f32::INFINITY,
        15 => t.header.action = 3,
        _ => {}
    });
    let out = offline(&[poisoned], &[]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("3 transitions rejected") && err.contains(" 37 transitions"), "{err}");
}

/// One environment's episodes of `len` steps (return −`len` each), written
/// in chunks of `per_chunk` records so that chunks and episodes do not
/// line up; returns each chunk's byte offset.
fn write_unaligned(path: &Path, header: &RecordingHeader, episodes: usize, len: usize, per_chunk: usize) -> Vec<usize> {
    let records: Vec<OwnedTransition> = (0..episodes * len)
        .map(|i| {
            let h = TransitionHeader {
                action: 1,
                reward: -1.0,
                actor: header.actor,
                flags: if i % len == len - 1 { TERMINATED } else { 0 },
                ..Default::default()
            };
            let mut t = OwnedTransition::zeros(h, usize::from(header.obs_dim));
            (t.obs[0], t.next_obs[0]) = (i as f32, i as f32 + 1.0);
            t
        })
        .collect();
    let mut w = RecordingWriter::create(path, header).unwrap();
    let mut offsets = Vec::new();
    for chunk in records.chunks(per_chunk) {
        offsets.push(std::fs::metadata(path).unwrap().len() as usize);
        w.append(&OwnedTransition::batch(chunk)).unwrap();
    }
    offsets
}

fn acrobot(actor: u16) -> RecordingHeader {
    RecordingHeader::new("acrobot-v1", (6, 3), AlgoId::Dqn, 1, actor)
}

/// `--updates 1000` with fewer transitions than a mini-batch: an error
/// saying how many there are and how many are needed, no "1000 updates",
/// and no policy saved. With just enough, the updates asked for are made.
#[test]
fn fewer_transitions_than_a_mini_batch_is_an_error() {
    let dir = scratch("offline-few");
    let batch = learner::config::Config::defaults(AlgoId::Dqn).batch_size;
    let path = dir.join("few.tdat");
    write_unaligned(&path, &acrobot(0), 1, batch - 1, 8);
    let policy = dir.join("p.rlp");
    let save = ["--updates", "1000", "--save", policy.to_str().unwrap()];
    let out = learn(std::slice::from_ref(&path), &save);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("hold {} valid transitions", batch - 1)), "{err}");
    assert!(err.contains(&format!("needs at least {batch}")), "{err}");
    assert!(!err.contains("1000 updates") && !policy.exists(), "{err}");

    write_unaligned(&path, &acrobot(0), 1, batch, 8);
    let out = learn(std::slice::from_ref(&path), &save);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains(&format!("{batch} transitions, 1000 updates")), "{err}");
    assert!(policy.exists());
}

/// Ten episodes of ten steps in chunks of seven; chunk 5 (records 35–41)
/// is corrupt, cutting episode 3 (records 30–39, its end lost with the
/// chunk) and episode 4 (40–49). Eight whole episodes remain, each of
/// return −10; one broken episode ends in what is left (3 and 4 merge).
#[test]
fn a_damaged_recording_counts_only_the_whole_episodes_left() {
    let dir = scratch("offline-whole");
    let path = dir.join("r.tdat");
    let offsets = write_unaligned(&path, &acrobot(0), 10, 10, 7);
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[offsets[5] + 40] ^= 0x21;
    std::fs::write(&path, &bytes).unwrap();

    let inspect = learner(&["inspect"], std::slice::from_ref(&path));
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(inspect.status.success(), "{}", stderr(&inspect));
    assert!(text.contains("14 chunks, 93 transitions (0 rejected), 8 episodes, mean return -10.0"), "{text}");
    assert!(text.contains(&format!("corrupt chunk at offset {}", offsets[5])), "{text}");

    let f = load(std::slice::from_ref(&path), None, true).unwrap().files.remove(0);
    assert_eq!((f.episodes, f.episodes_broken, f.unfinished, f.return_sum), (8, 1, 0, -80.0));
    // Undamaged, all ten are whole.
    write_unaligned(&path, &acrobot(0), 10, 10, 7);
    let f = load(std::slice::from_ref(&path), None, false).unwrap().files.remove(0);
    assert_eq!((f.episodes, f.episodes_broken), (10, 0));
}

/// A record naming another actor than its file's header, or an environment
/// the actor does not have (its first round showed one), is rejected and
/// counted as the live inbox counts it.
#[test]
fn records_of_a_foreign_actor_or_environment_are_rejected_and_counted() {
    let dir = scratch("offline-foreign");
    let path = dir.join("r.tdat");
    let header = acrobot(2);
    let mut records: Vec<OwnedTransition> = (0..40)
        .map(|i| {
            let h = TransitionHeader {
                reward: -1.0,
                actor: 2,
                flags: if i % 10 == 9 { TERMINATED } else { 0 },
                ..Default::default()
            };
            let mut t = OwnedTransition::zeros(h, 6);
            (t.obs[0], t.next_obs[0]) = (i as f32, i as f32 + 1.0);
            t
        })
        .collect();
    let mut foreign = records[12].clone();
    foreign.header.actor = 0;
    records.insert(13, foreign);
    let mut beyond = records[24].clone();
    beyond.header.env = 1;
    records.insert(25, beyond);
    let mut w = RecordingWriter::create(&path, &header).unwrap();
    for chunk in records.chunks(8) {
        w.append(&OwnedTransition::batch(chunk)).unwrap();
    }
    drop(w);
    let out = learn(std::slice::from_ref(&path), &["--updates", "5"]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("2 transitions rejected") && err.contains(" 40 transitions"), "{err}");
    let f = load(std::slice::from_ref(&path), None, false).unwrap().files.remove(0);
    assert_eq!((f.rejected.count(Rejection::Origin), f.rejected.total(), f.envs), (2, 2, Some(1)));
    // The foreign records are in no episode: the actor's own four are whole.
    assert_eq!((f.episodes, f.episodes_broken), (4, 0));
}

/// A header whose observation size is not its environment's: an error
/// naming the file and both values.
#[test]
fn a_header_with_the_wrong_observation_size_is_refused() {
    let dir = scratch("offline-shape");
    let path = dir.join("shape.tdat");
    let header = RecordingHeader::new("acrobot-v1", (4, 3), AlgoId::Dqn, 1, 0);
    write_unaligned(&path, &header, 5, 10, 8);
    for out in [offline(std::slice::from_ref(&path), &[]), learner(&["inspect"], std::slice::from_ref(&path))] {
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains(&format!("{}: the header says 4 observations, but acrobot-v1 has 6", path.display())),
            "{err}"
        );
        assert_eq!(err.lines().count(), 1, "{err}");
    }
}

/// What an actor really records holds together: every episode that ends is
/// whole (steps of each environment in time order, nothing rejected), and
/// its environments are learned from the first round.
#[test]
fn a_real_recording_is_whole() {
    let dir = scratch("offline-real");
    let rec = dir.join("rec");
    let out = Command::new(bin("launcher"))
        .args(["--actors", "1", "--envs", "3", "--algo", "dqn", "--episodes", "12", "--seed", "4", "-q"])
        .arg("--record")
        .arg(&rec)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let f = load(&[rec.join("actor-0.tdat")], None, false).unwrap().files.remove(0);
    assert!(f.damage.is_empty(), "{f:?}");
    assert_eq!((f.rejected.total(), f.discontinuities, f.episodes_broken, f.envs), (0, 0, 0, Some(3)), "{f:?}");
    assert!(f.episodes >= 12 && f.unfinished <= 3, "{f:?}");
}

/// What learning from recordings cannot do is refused before it starts:
/// a recording given twice (by two names), an output onto an input, a
/// `--save` in no directory, and flags of acting (it never acts).
#[test]
fn what_learning_from_recordings_cannot_do_is_refused_first() {
    let dir = scratch("offline-refused");
    let good = dir.join("good.tdat");
    write_recording(&good, EnvId::AcrobotV1, 3, |_, _| {});
    let copy = dir.join("copy.tdat");
    std::fs::copy(&good, &copy).unwrap();
    let refused = |files: &[PathBuf], extra: &[&str], expected: &str| {
        let out = learn(files, extra);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(expected), "{extra:?}: expected {expected:?} in {}", stderr(&out));
    };
    refused(&[good.clone(), copy.clone()], &[], "is the recording");
    let one = std::slice::from_ref(&good);
    let good_s = good.display().to_string();
    refused(one, &["--save", &good_s], "is the file of --from-recording, which it would overwrite");
    let nowhere = dir.join("no-such-dir").join("p.rlp").display().to_string();
    refused(one, &["--save", &nowhere], "does not exist");
    let flags =
        [&["--epsilon", "0.5"][..], &["--policy", "softmax"], &["--memory-size", "100"], &["--lr-decay", "0.9"]];
    for flag in flags.into_iter().chain([&["--tensorboard", "tb"][..]]) {
        refused(one, flag, &format!("{} does nothing with --from-recording", flag[0]));
    }
    assert!(std::fs::read(&good).unwrap() == std::fs::read(&copy).unwrap(), "an input was written to");
}

/// `learner inspect` reports every file it is given: one that cannot be read
/// is said in its place, the others after it are still reported, and the
/// exit says that not all could be read.
#[test]
fn inspect_reports_every_file_and_fails_for_an_unreadable_one() {
    let dir = scratch("offline-inspect-all");
    let (a, bad, b) = (dir.join("a.tdat"), dir.join("empty.tdat"), dir.join("b.tdat"));
    write_recording(&a, EnvId::AcrobotV1, 2, |_, _| {});
    std::fs::write(&bad, b"").unwrap();
    write_recording(&b, EnvId::AcrobotV1, 3, |_, _| {});
    let out = learner(&["inspect"], &[a.clone(), bad.clone(), b.clone()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(2), "{text}{}", stderr(&out));
    for f in [&a, &b] {
        assert!(text.contains(&format!("{}: acrobot-v1", f.display())), "{} not reported: {text}", f.display());
    }
    let err = stderr(&out);
    assert!(err.contains(&format!("{}", bad.display())) && err.contains("truncated header"), "{err}");
    assert!(err.contains("1 of 3 recordings cannot be read"), "{err}");
}

/// SIGTERM (or Ctrl-C) while the updates run stops them at once: the
/// policy learned so far is saved and the last line says how many of the
/// updates asked for were made (before, the signal waited for all of them).
#[test]
fn a_signal_stops_the_updates_and_keeps_what_was_learned() {
    let dir = scratch("offline-signal");
    let path = dir.join("rec.tdat");
    write_recording(&path, EnvId::AcrobotV1, 20, |_, _| {});
    let policy = dir.join("p.rlp");
    // A billion updates: hours, unless the signal stops them.
    let mut child = Command::new(bin("learner"))
        .args(["--algo", "dqn", "--hidden", "16", "--batch-size", "32", "--updates", "1000000000", "-q", "--save"])
        .arg(&policy)
        .arg("--from-recording")
        .arg(&path)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    assert!(child.try_wait().unwrap().is_none(), "ended before the signal");
    Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while child.try_wait().unwrap().is_none() {
        if std::time::Instant::now() > deadline {
            child.kill().unwrap();
            panic!("still updating 30 s after SIGTERM");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let out = child.wait_with_output().unwrap();
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("updates of the 1000000000 asked for"), "{err}");
    assert!(err.contains("not evaluated: stopped by a signal before the last update"), "{err}");
    assert!(learner::policy_file::SavedPolicy::load(&policy).is_ok(), "{err}");
}
