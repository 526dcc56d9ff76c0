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

/// The final policy's flags (dqngoal): `--policy-ema` changes the saved
/// policy and nothing of training (the metrics are the same byte for byte);
/// a run resumed from a checkpoint saves the same averaged policy as the
/// whole run; `--target-tau` changes training.
#[test]
fn the_averaged_policy_is_saved_resumed_exactly_and_changes_no_training() {
    let dir = scratch("dqn-plus-policy-ema");
    let save = |name: &str| dir.join(name).display().to_string();
    let ema = ["--policy-ema", "0.01", "--target-tau", "0.5"];
    let (whole, plain) = (save("whole.policy"), save("plain.policy"));
    one_process(&dir, "whole.jsonl", "30", &[&ema[..], &["--save", &whole]].concat());
    one_process(&dir, "plain.jsonl", "30", &["--target-tau", "0.5", "--save", &plain]);
    let metrics = metrics_without_wall_time(&dir.join("whole.jsonl"));
    assert_eq!(metrics, metrics_without_wall_time(&dir.join("plain.jsonl")), "the average changed training");
    let (w, p) = (std::fs::read(&whole).unwrap(), std::fs::read(&plain).unwrap());
    assert_eq!(w.len(), p.len(), "the same plain Q-network's shape");
    assert_ne!(w, p, "the saved policy is not the online network");

    one_process(&dir, "hard.jsonl", "30", &[]);
    assert_ne!(metrics, metrics_without_wall_time(&dir.join("hard.jsonl")), "--target-tau changed nothing");

    let (ckpt, parts) = (save("ckpt"), save("parts.policy"));
    one_process(
        &dir,
        "parts.jsonl",
        "15",
        &[&ema[..], &["--checkpoint-dir", &ckpt, "--checkpoint-every", "1000"]].concat(),
    );
    one_process(
        &dir,
        "parts.jsonl",
        "30",
        &[&ema[..], &["--checkpoint-dir", &ckpt, "--resume", "--save", &parts]].concat(),
    );
    assert_eq!(metrics, metrics_without_wall_time(&dir.join("parts.jsonl")), "the resumed run differs");
    assert_eq!(w, std::fs::read(&parts).unwrap(), "the resumed run saved another average");

    let out = Command::new(bin("launcher"))
        .args(["eval", "--weights", &whole, "--episodes", "3", "--seed", "5", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("\"mean\""), "launcher eval plays the averaged policy");
}
