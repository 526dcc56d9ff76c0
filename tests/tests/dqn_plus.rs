//! The stronger DQN end to end: `--double --dueling --n-step 3 --prioritized`
//! together, through the binaries. One process repeats exactly and resumes
//! exactly from a checkpoint (n-step windows, sum tree and β's step count
//! restored); `--lockstep` with two actors of four environments each (so
//! eight interleaved n-step streams, and actors acting on the dueling
//! network folded into a plain Q layer) repeats exactly.

use integration_tests::{bin, launch, metrics_without_wall_time, scratch};
use std::process::Command;

const PLUS: [&str; 6] = ["--double", "--dueling", "--n-step", "3", "--prioritized", "--per-beta-steps=3000"];

fn one_process(dir: &std::path::Path, metrics: &str, episodes: &str, extra: &[&str]) -> String {
    let out = Command::new(bin("launcher"))
        .args(["--actors", "0", "--algo", "dqn", "--hidden", "32,32", "--seed", "7", "-q", "--episodes", episodes])
        .args(PLUS)
        .arg("--metrics")
        .arg(dir.join(metrics))
        .args(extra)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn every_flag_at_once_repeats_and_resumes_exactly_in_one_process() {
    let dir = scratch("dqn-plus-resume");
    one_process(&dir, "whole.jsonl", "30", &[]);
    one_process(&dir, "again.jsonl", "30", &[]);
    let whole = metrics_without_wall_time(&dir.join("whole.jsonl"));
    assert_eq!(whole.len(), 31);
    assert_eq!(whole, metrics_without_wall_time(&dir.join("again.jsonl")), "the same run differs");
    let plain = dir.join("plain.jsonl");
    let out = Command::new(bin("launcher"))
        .args(["--actors", "0", "--algo", "dqn", "--hidden", "32,32", "--seed", "7", "-q", "--episodes", "30"])
        .arg("--metrics")
        .arg(&plain)
        .output()
        .unwrap();
    assert!(out.status.success());
    assert_ne!(whole, metrics_without_wall_time(&plain), "the flags changed nothing");

    let ckpt = dir.join("ckpt").display().to_string();
    one_process(&dir, "parts.jsonl", "15", &["--checkpoint-dir", &ckpt, "--checkpoint-every", "1000"]);
    let said = one_process(&dir, "parts.jsonl", "30", &["--checkpoint-dir", &ckpt, "--resume"]);
    assert!(said.contains("resuming from") && said.contains("(episode 15,"), "{said}");
    assert_eq!(whole, metrics_without_wall_time(&dir.join("parts.jsonl")), "the resumed run differs");
}

#[test]
fn every_flag_at_once_repeats_exactly_in_lockstep_with_actors() {
    let dir = scratch("dqn-plus-lockstep");
    let mut args = vec!["--actors", "2", "--algo", "dqn", "--hidden", "32,32", "--episodes", "40", "--seed", "3"];
    args.extend(["--lockstep", "8"]);
    args.extend(PLUS);
    let (a, sa, err) = launch(&dir, "a.jsonl", &args);
    assert_eq!(a.len(), 40, "{err}");
    assert_eq!(sa["distributed"]["transitions_rejected"], 0, "{err}");
    assert!(sa["updates"].as_u64().unwrap() > 0, "{err}");
    launch(&dir, "b.jsonl", &args);
    assert_eq!(
        metrics_without_wall_time(&dir.join("a.jsonl")),
        metrics_without_wall_time(&dir.join("b.jsonl")),
        "lockstep runs differ"
    );
}
