//! `launcher --actors 2`: a learner and two actor processes over shared
//! memory learn Acrobot-v1, weights flow to the actors, and the run leaves
//! nothing behind in /dev/shm or the process table.

use integration_tests::{bin, scratch};
use std::process::Command;

/// The run id the launcher announces on stderr (`launcher: run <id>: ...`).
fn run_id(stderr: &str) -> String {
    stderr
        .lines()
        .find_map(|l| l.strip_prefix("launcher: run ").and_then(|rest| rest.split(':').next()))
        .expect("the launcher names its run")
        .to_string()
}

/// Processes whose command line mentions `needle`.
fn processes_mentioning(needle: &str) -> Vec<String> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
        if let Ok(cmd) = std::fs::read(entry.path().join("cmdline")) {
            let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
            if cmd.contains(needle) {
                found.push(cmd);
            }
        }
    }
    found
}

/// Measured: EMA −100 after 473 episodes (58.7 k env steps, 18 s) on seed 1;
/// budget 800 episodes.
#[test]
fn dqn_with_two_actors_reaches_an_ema_of_minus_100_and_cleans_up() {
    let dir = scratch("dist-dqn");
    let metrics = dir.join("m.jsonl");
    let out = Command::new(bin("launcher"))
        .args(["--actors", "2", "--algo", "dqn", "--seed", "1", "--episodes", "800", "--until-ema", "-100"])
        .args(["--max-seconds", "240", "-q", "--metrics"])
        .arg(&metrics)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let lines: Vec<serde_json::Value> =
        std::fs::read_to_string(&metrics).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let summary = &lines.last().unwrap()["summary"];
    assert!(!summary["ema_reached"]["-100"].is_null(), "EMA -100 not reached: {summary}");
    let dist = &summary["distributed"];
    assert_eq!(dist["actors"], 2);
    assert_eq!(dist["transitions_rejected"], 0);
    assert!(dist["broadcasts"].as_u64().unwrap() > 100, "{dist}");
    assert!(dist["lag_max"].as_u64().unwrap() < 50_000, "lag unbounded: {dist}");

    // Both actors played, and each acted with ever newer weights.
    let episodes = &lines[..lines.len() - 1];
    for actor in 0..2u64 {
        let versions: Vec<u64> =
            episodes.iter().filter(|e| e["actor"] == actor).map(|e| e["weights_version"].as_u64().unwrap()).collect();
        assert!(versions.len() > 50, "actor {actor} played {} episodes", versions.len());
        assert!(versions.windows(2).all(|w| w[0] <= w[1]), "actor {actor}'s weights went back in time");
        assert!(versions.last().unwrap() > &versions[0], "actor {actor} never got new weights");
    }

    let id = run_id(&stderr);
    let prefix = format!("rl_{id}_");
    let left: Vec<_> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(&prefix))
        .collect();
    assert!(left.is_empty(), "shared memory left behind: {left:?}");
    assert!(!std::env::temp_dir().join(format!("rl-iceoryx2-{id}")).exists());
    assert!(processes_mentioning(&format!("--run {id}")).is_empty(), "processes of the run still alive");
}
