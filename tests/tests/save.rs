//! What a training run keeps: `--save FILE` in every mode writes a policy
//! that `launcher eval` plays, atomically (a killed run leaves no
//! half-written file); `--eval-every` writes evaluation lines, reproducibly,
//! and keeps the best policy as `FILE.best`; a flag that does nothing in a
//! mode is refused, naming it.

use integration_tests::{bin, metrics_without_wall_time, scratch};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// `launcher eval --json` on `policy`: its mean return over 5 episodes.
fn eval_mean(policy: &Path) -> f64 {
    let out = Command::new(bin("launcher"))
        .args(["eval", "--episodes", "5", "--json", "--weights"])
        .arg(policy)
        .output()
        .expect("run launcher eval");
    assert!(out.status.success(), "eval of {}: {}", policy.display(), String::from_utf8_lossy(&out.stderr));
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON line");
    let mean = line["mean"].as_f64().expect("a mean");
    assert!((-500.0..=0.0).contains(&mean), "{line}");
    mean
}

/// Files in `dir` other than `keep`: temporary files a writer left behind.
fn strays(dir: &Path, keep: &[&str]) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect()
}

#[test]
fn every_training_mode_saves_a_playable_policy() {
    let dir = scratch("save-modes");
    let short = ["--algo", "dqn", "--hidden", "32,32", "--episodes", "6", "--seed", "2", "-q"];
    let modes: [(&str, &str, &[&str]); 3] = [
        ("launcher", "one.rlp", &["--actors", "0"]),
        ("launcher", "actors.rlp", &["--actors", "2"]),
        ("learner", "learner.rlp", &[]),
    ];
    for (program, file, mode) in modes {
        let path = dir.join(file);
        let out = Command::new(bin(program)).args(mode).args(short).arg("--save").arg(&path).output().unwrap();
        assert!(out.status.success(), "{program} {mode:?}: {}", String::from_utf8_lossy(&out.stderr));
        eval_mean(&path);
        let exported = dir.join(format!("{file}.safetensors"));
        let out = Command::new(bin("learner"))
            .args(["export", "--policy"])
            .arg(&path)
            .arg("--out")
            .arg(&exported)
            .output()
            .unwrap();
        assert!(out.status.success(), "export: {}", String::from_utf8_lossy(&out.stderr));
        assert!(std::fs::metadata(&exported).unwrap().len() > 32 * 32 * 4);
    }
    assert!(strays(&dir, &["one.rlp", "actors.rlp", "learner.rlp"]).iter().all(|n| n.ends_with(".safetensors")));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// SIGKILL mid-run: the policy is written only at the end, through a
/// temporary file and a rename, so nothing (or, with `--eval-every`, only
/// whole `.best` files) is left under the policy's name.
#[test]
fn a_killed_run_leaves_no_half_written_policy() {
    let dir = scratch("save-killed");
    let path = dir.join("p.rlp");
    let metrics = dir.join("m.jsonl");
    let mut child = Command::new(bin("launcher"))
        .args(["--actors", "0", "--algo", "dqn", "--hidden", "64,64", "--episodes", "100000", "-q"])
        .args(["--eval-every", "2", "--eval-episodes", "2", "--save"])
        .arg(&path)
        .arg("--metrics")
        .arg(&metrics)
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    let evals = || std::fs::read_to_string(&metrics).map(|t| t.matches("\"eval\"").count()).unwrap_or(0);
    while evals() < 3 {
        assert!(Instant::now() < deadline, "no evaluation lines within 60 s");
        std::thread::sleep(Duration::from_millis(50));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!path.exists(), "a killed run saved no final policy");
    let best = dir.join("p.rlp.best");
    assert!(best.exists(), "the best evaluated policy so far was kept");
    eval_mean(&best);
    assert_eq!(strays(&dir, &["p.rlp.best", "m.jsonl"]), Vec::<String>::new(), "no temporary files left");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Evaluation lines come every N episodes with the env steps so far, and a
/// run with them is as reproducible as one without; the best mean is the
/// one kept.
#[test]
fn periodic_evaluation_is_reproducible_and_keeps_the_best() {
    let dir = scratch("save-eval");
    let run = |name: &str| {
        let metrics = dir.join(format!("{name}.jsonl"));
        let save = dir.join(format!("{name}.rlp"));
        let out = Command::new(bin("launcher"))
            .args(["--actors", "0", "--algo", "td-a2c", "--preset", "tuned", "--episodes", "60", "--seed", "4", "-q"])
            .args(["--eval-every", "10", "--eval-episodes", "3", "--save"])
            .arg(&save)
            .arg("--metrics")
            .arg(&metrics)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        metrics_without_wall_time(&metrics)
    };
    let (a, b) = (run("a"), run("b"));
    assert_eq!(a, b, "same seed and config, same metrics file");
    let evals: Vec<serde_json::Value> = a
        .iter()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter_map(|v| v.get("eval").cloned())
        .collect();
    assert_eq!(evals.iter().map(|e| e["episode"].as_u64().unwrap()).collect::<Vec<_>>(), [10, 20, 30, 40, 50, 60]);
    let means: Vec<f64> = evals.iter().map(|e| e["mean"].as_f64().unwrap()).collect();
    for (i, e) in evals.iter().enumerate() {
        assert_eq!(e["episodes"], 3);
        let best_so_far = means[..i].iter().all(|&m| means[i] > m);
        assert_eq!(e["best"].as_bool(), Some(best_so_far), "{e}");
    }
    // FILE.best is the policy of the best evaluation: the final policy (the
    // one evaluated last, TD(0)-A2C updating at every step in between) only
    // if the last evaluation was the best.
    let (best, last) = (std::fs::read(dir.join("a.rlp.best")).unwrap(), std::fs::read(dir.join("a.rlp")).unwrap());
    assert_eq!(best == last, evals[evals.len() - 1]["best"] == true);
    eval_mean(&dir.join("a.rlp.best"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Given in a mode where it does nothing, a flag is an error that names it.
#[test]
fn a_flag_that_does_nothing_is_refused() {
    let cases: [(&str, &[&str], &str); 8] = [
        ("learner", &["--from-recording", "x.tdat", "--episodes", "5"], "--episodes"),
        ("learner", &["--from-recording", "x.tdat", "--metrics", "m.jsonl"], "--metrics"),
        ("learner", &["--from-recording", "x.tdat", "--lockstep", "4"], "--lockstep"),
        ("learner", &["--updates", "100"], "--updates"),
        ("learner", &["--skip-corrupt"], "--skip-corrupt"),
        ("learner", &["--eval-episodes", "5"], "--eval-every"),
        ("launcher", &["--actors", "0", "--envs", "2"], "--envs"),
        ("launcher", &["--actors", "0", "--broadcast-every", "5"], "--broadcast-every"),
    ];
    for (program, args, named) in cases {
        let out = Command::new(bin(program)).args(args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{program} {args:?}: {stderr}");
        assert!(stderr.contains(named) && !stderr.contains("panicked"), "{program} {args:?}: {stderr}");
    }
}
