//! The built-in `cartpole-v1` end to end: `--preset tuned` MC-A2C reaches
//! CartPole's goal (a 100-episode mean of 475) in one process, as
//! docs/performance.md measures against Stable-Baselines3; the run is
//! reproducible; the summary's milestones are CartPole's; the saved policy
//! plays on the built-in env and, through Python, on its Gymnasium twin.
//!
//! The Python part takes the interpreter from `$RL_PYTHON` and is skipped
//! (saying why) when it is not set, unless `RL_REQUIRE_PYTHON=1`.

use integration_tests::{bin, launch, metrics_without_wall_time, python_or_skip, scratch};
use std::path::Path;
use std::process::{Command, Output};

/// `launcher eval --weights W ARGS --json`, with `RL_PYTHON` set to `python` (if any).
fn eval(weights: &Path, args: &[&str], python: Option<&Path>) -> serde_json::Value {
    let mut cmd = Command::new(bin("launcher"));
    cmd.args(["eval", "--weights"]).arg(weights).args(args).arg("--json");
    match python {
        Some(p) => cmd.env("RL_PYTHON", p),
        None => cmd.env_remove("RL_PYTHON"),
    };
    let out: Output = cmd.output().expect("run the launcher");
    assert!(out.status.success(), "eval {args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("one JSON line")
}

/// `launcher` arguments: `algo` with `--preset tuned` on the built-in
/// `cartpole-v1` in one process, seed 1, until a 100-episode mean of 475 or
/// `episodes`.
fn tuned_to_475<'a>(algo: &'a str, episodes: &'a str) -> [&'a str; 14] {
    #[rustfmt::skip]
    let args = [
        "--actors", "0", "--env", "cartpole-v1", "--preset", "tuned", "--seed", "1",
        "--algo", algo, "--until-mean100", "475", "--episodes", episodes,
    ];
    args
}

/// Measured on this machine: seed 1 reaches 475 at episode 205 after
/// 54 000 env steps, in about 0.1 s; SB3's fastest agent (PPO with rl-zoo's
/// settings) needs about 66 k. The budget is 600 episodes; the goal must
/// come within 1.5× SB3 PPO's 59.3 k env steps (the bar).
#[test]
fn tuned_mc_a2c_reaches_475_on_the_built_in_cartpole_in_one_process() {
    let dir = scratch("cartpole-mc-a2c");
    let save = dir.join("cartpole.rlp");
    let save_s = save.display().to_string();
    let args = tuned_to_475("mc-a2c", "600");
    let with_save: Vec<&str> = args.iter().copied().chain(["--save", &save_s]).collect();
    let (episodes, summary, stderr) = launch(&dir, "a.jsonl", &with_save);
    assert_eq!((summary["env"].as_str(), summary["stopped"].as_str()), (Some("cartpole-v1"), Some("until-mean100")));
    let steps = summary["env_steps"].as_u64().unwrap();
    assert!((47_500..=89_000).contains(&steps), "goal after {steps} env steps: {summary}\n{stderr}");
    // A CartPole return is the episode's length, 1 to 500.
    for e in &episodes {
        assert_eq!(e["return"].as_f64(), e["length"].as_f64());
        assert!((1.0..=500.0).contains(&e["return"].as_f64().unwrap()), "{e}");
    }
    // The milestones are CartPole's: the goal (475, reached by the stopping
    // episode) and CartPole-v0's 195 before it.
    let n = summary["episodes"].as_u64();
    assert_eq!(summary["mean100_reached"]["475"]["episode"].as_u64(), n, "{summary}");
    let at_195 = summary["mean100_reached"]["195"]["episode"].as_u64().expect("195 reached");
    assert!(at_195 >= 100 && Some(at_195) < n, "{summary}");
    assert!(summary["mean100_reached"].get("-100").is_none(), "{summary}");

    // One process is reproducible: the same metrics again, wall times aside.
    let (_, again, _) = launch(&dir, "b.jsonl", &args);
    assert_eq!(again["env_steps"], summary["env_steps"]);
    assert_eq!(metrics_without_wall_time(&dir.join("a.jsonl")), metrics_without_wall_time(&dir.join("b.jsonl")));

    // Measured: 500 in each of 10 greedy episodes of seed 5.
    let line = eval(&save, &["--episodes", "10", "--seed", "5"], None);
    assert_eq!(line["env"], "cartpole-v1");
    assert!(line["mean"].as_f64().unwrap() >= 475.0 && line["max"].as_f64().unwrap() <= 500.0, "{line}");

    // Its Gymnasium twin is CartPole-v1, stepped by Python (measured: 500 each).
    let Some(py) = python_or_skip("cartpole_policy_on_its_twin") else { return };
    let line = eval(&save, &["--env", "gym:CartPole-v1", "--episodes", "10", "--seed", "5"], Some(&py));
    assert_eq!(line["env"], "gym:CartPole-v1");
    assert!(line["mean"].as_f64().unwrap() >= 475.0 && line["max"].as_f64().unwrap() <= 500.0, "{line}");
}

/// The tuned batched A2C on CartPole has tanh hidden layers (SB3's default;
/// with ReLU it stalls below 300 on some seeds). Measured on this machine:
/// seed 1 reaches 475 after 119 005 env steps in about 1 s (SB3's A2C with
/// rl-zoo's settings: 138 680). The saved policy keeps its activation: played
/// by `launcher eval` it scores as it trained (measured: 500 in each of 10
/// greedy episodes of seed 5), and its PyTorch export names `tanh`.
#[test]
fn tuned_a2c_with_tanh_reaches_475_and_its_saved_policy_plays_as_tanh() {
    let dir = scratch("cartpole-a2c-tanh");
    let save = dir.join("a2c.rlp");
    let save_s = save.display().to_string();
    let args: Vec<&str> = tuned_to_475("a2c", "1500").into_iter().chain(["--save", &save_s]).collect();
    let (_, summary, stderr) = launch(&dir, "a.jsonl", &args);
    assert_eq!(summary["stopped"].as_str(), Some("until-mean100"), "{summary}\n{stderr}");
    let steps = summary["env_steps"].as_u64().unwrap();
    assert!(steps <= 200_000, "goal after {steps} env steps: {summary}\n{stderr}");
    let line = eval(&save, &["--episodes", "10", "--seed", "5"], None);
    assert!(line["mean"].as_f64().unwrap() >= 475.0, "{line}");
    let exported = dir.join("a2c.safetensors");
    let out = Command::new(bin("learner")).args(["export", "--policy"]).arg(&save).arg("--out").arg(&exported).output();
    let out = out.unwrap();
    assert!(out.status.success(), "export: {}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(&exported).unwrap();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    assert_eq!(header["__metadata__"]["activation"], "tanh");
}
