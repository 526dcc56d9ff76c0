//! The binaries as a user runs them: training in one process, the metrics
//! file and its reproducibility, configuration errors, the environment driver.

use integration_tests::{assert_refused, bin, metrics_without_wall_time, scratch};
use std::io::Write;
use std::process::{Command, Stdio};

fn launcher() -> Command {
    Command::new(bin("launcher"))
}

/// Same seed and config: the same metrics file, byte for byte once the wall
/// times are removed; another seed: a different one.
#[test]
fn single_process_runs_are_reproducible() {
    let dir = scratch("repro");
    let run = |name: &str, seed: &str| {
        let path = dir.join(name);
        let status = launcher()
            .args(["--actors", "0", "--algo", "dqn", "--hidden", "64,64", "--episodes", "12", "--seed", seed, "-q"])
            .arg("--metrics")
            .arg(&path)
            .status()
            .unwrap();
        assert!(status.success());
        metrics_without_wall_time(&path)
    };
    let (a, b, c) = (run("a.jsonl", "5"), run("b.jsonl", "5"), run("c.jsonl", "6"));
    assert_eq!(a.len(), 13, "12 episodes and a summary");
    assert_eq!(a, b);
    assert_ne!(a, c);
    let first: serde_json::Value = serde_json::from_str(&a[0]).unwrap();
    for key in ["episode", "return", "length", "ema", "mean100", "env_steps"] {
        assert!(first.get(key).is_some(), "episode line lacks {key}: {first}");
    }
    let summary: serde_json::Value = serde_json::from_str(&a[12]).unwrap();
    assert_eq!(summary["summary"]["episodes"], 12);
    assert!(summary["summary"]["ema_reached"].get("-100").is_some());
}

#[test]
fn every_algorithm_runs_from_the_command_line() {
    for algo in ["q", "sarsa", "dqn", "dqn-sarsa", "reinforce", "mc-a2c", "td-a2c", "td-lambda-a2c"] {
        let out =
            launcher().args(["--algo", algo, "--hidden", "16,16", "--episodes", "2", "--seed", "3"]).output().unwrap();
        assert!(out.status.success(), "{algo}: {}", String::from_utf8_lossy(&out.stderr));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(&format!("done: {algo} on acrobot-v1 seed 3: 2 episodes")), "{stderr}");
    }
    let out = Command::new(bin("learner"))
        .args(["--algo", "q", "--env", "mountaincar-v0", "--episodes", "1"])
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("200 env steps"));
}

/// `--preset report-code` runs each agent as the report's code did, from the
/// command line; its keys are flags, and one that does nothing for the
/// algorithm is an error naming its key.
#[test]
fn the_report_code_preset_runs_and_its_flags_are_refused_where_unused() {
    for algo in ["td-a2c", "mc-a2c", "dqn"] {
        let out = launcher()
            .args(["--algo", algo, "--preset", "report-code", "--episodes", "2", "--seed", "3"])
            .output()
            .unwrap();
        assert!(out.status.success(), "{algo}: {}", String::from_utf8_lossy(&out.stderr));
    }
    for (algo, flag) in [("mc-a2c", "--discount-actor-loss"), ("dqn", "--critic-full-gradient")] {
        assert_refused(
            "launcher",
            &["--algo", algo, flag, "true", "--episodes", "1"],
            &format!("{flag} does nothing with --algo {algo}"),
        );
    }
}

/// A clear message and exit code 2, never a panic.
#[test]
fn bad_configuration_is_a_clear_error() {
    let dir = scratch("badcfg");
    let cfg = dir.join("bad.toml");
    std::fs::write(&cfg, "algo = \"dqn\"\nlearning_rate = 0.1\n").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--config".into(), cfg.display().to_string()], "unknown field `learning_rate`"),
        (vec!["--algo".into(), "dqn".into(), "--gamma".into(), "1.5".into()], "invalid gamma = 1.5"),
        (vec!["--algo".into(), "trpo".into()], "unknown algorithm 'trpo'"),
        (vec!["--episodes".into(), "3".into()], "no algorithm given"),
        (vec!["--config".into(), "/nonexistent.toml".into()], "cannot read config file /nonexistent.toml"),
        (
            vec!["--algo".into(), "td-a2c".into(), "--updates-per-step".into(), "2".into()],
            "--updates-per-step does nothing with --algo td-a2c",
        ),
        (vec!["--algo".into(), "dqn".into(), "--actors".into(), "2".into(), "--envs".into(), "0".into()], "--envs"),
        (vec!["--algo".into(), "dqn".into(), "--preset".into(), "fast".into()], "unknown preset 'fast'"),
        (vec!["--algo".into(), "dqn".into(), "--until-mean100".into(), "NaN".into()], "invalid until_mean100"),
    ];
    for (args, message) in cases {
        assert_refused("launcher", &args.iter().map(String::as_str).collect::<Vec<_>>(), message);
    }
    // A negative value reaches its flag's own check, in both binaries and in
    // a subcommand, rather than being taken for an unknown flag.
    assert_refused("launcher", &["--algo", "dqn", "--lr", "-1"], "invalid lr = -1: expected a positive number");
    assert_refused("learner", &["--algo", "dqn", "--gamma", "-0.1"], "invalid gamma = -0.1: expected in [0, 1]");
    assert_refused("launcher", &["--algo", "dqn", "--episodes", "-3"], "invalid value '-3' for '--episodes");
    assert_refused("launcher", &["eval", "--weights", "x", "--episodes", "-1"], "invalid value '-1' for '--episodes");
    // Sizes no machine holds are refused up front, not by an aborted
    // allocation; counts have bounds, and 0 is not quietly taken for 1.
    let huge: [(&str, &[&str], &str); 18] = [
        ("launcher", &["--algo", "dqn", "--actors", "1", "--status-every", "0.1"], "at least 0.5"),
        (
            "launcher",
            &["--algo", "dqn", "--actors", "1", "--status-every", "1", "-q"],
            "--status-every does nothing with --quiet",
        ),
        ("launcher", &["--algo", "dqn", "--eval-every", "5", "-q"], "its evaluations would go nowhere"),
        (
            "launcher",
            &["join", "--connect", "tls/127.0.0.1:9", "--tls", "/nonexistent", "--actors", "1", "--silence", "0"],
            "--silence must be a positive number",
        ),
        (
            "learner",
            &["--algo", "dqn", "--memory-size", "18446744073709551615"],
            "memory_size = 18446744073709551615: the networks and replay memory would take about",
        ),
        (
            "learner",
            &["--algo", "dqn", "--hidden", "65536,65536"],
            "hidden = [65536, 65536]: the networks and replay memory",
        ),
        ("launcher", &["eval", "--weights", "x", "--episodes", "18446744073709551615"], "not in 1..=1000000"),
        ("learner", &["--algo", "dqn", "--eval-every", "1", "--eval-episodes", "4294967295"], "not in 0..=1000000"),
        ("actor", &["--envs", "1000000000"], "not in 1..=4096"),
        ("actor", &["--steps", "0"], "invalid value '0' for '--steps"),
        ("launcher", &["--algo", "dqn", "--actors", "1", "--lockstep", "0"], "invalid value '0' for '--lockstep"),
        ("launcher", &["--algo", "dqn", "--actors", "1", "--max-ahead", "0"], "invalid value '0' for '--max-ahead"),
        (
            "learner",
            &["--algo", "dqn", "--checkpoint-keep", "2"],
            "--checkpoint-keep does nothing without --checkpoint-dir",
        ),
        (
            "launcher",
            &["--algo", "dqn", "--checkpoint-every", "5"],
            "--checkpoint-every does nothing without --checkpoint-dir",
        ),
        (
            "launcher",
            &["--algo", "reinforce", "--checkpoint-dir", "/tmp/never-made", "--checkpoint-no-replay"],
            "--checkpoint-no-replay does nothing with --algo reinforce",
        ),
        (
            "learner",
            &["--run", "x", "--algo", "dqn", "--idle-timeout", "0"],
            "--idle-timeout must be a positive number",
        ),
        ("launcher", &["bench", "--only", "end-to-end", "--python", "/usr/bin/python3"], "--only end-to-end has none"),
        (
            "launcher",
            &["--algo", "dqn", "--actors", "1", "--episodes", "1", "--record", "/dev/null"],
            "--record /dev/null: not a directory",
        ),
    ];
    for (program, args, message) in huge {
        assert_refused(program, args, message);
    }
}

/// A missing file is named once, with its cause once: the errors that carry
/// an I/O error say it in their message and do not repeat it as a source.
#[test]
fn a_missing_file_is_named_with_its_cause_once() {
    let gone = scratch("missing").join("gone");
    let (policy, recording) = (gone.join("p.rlp"), gone.join("r.tdat"));
    let (policy, recording) = (policy.to_str().unwrap(), recording.to_str().unwrap());
    let cases: [(&str, &[&str]); 4] = [
        ("launcher", &["eval", "--weights", policy]),
        ("learner", &["--from-recording", recording, "--algo", "dqn"]),
        ("launcher", &["--algo", "dqn", "--resume", "--checkpoint-dir", "/proc/gone"]),
        // Found only once the run has trained: wrapped in the run's own error.
        ("launcher", &["--algo", "dqn", "--episodes", "1", "-q", "--save", "/proc/p.rlp"]),
    ];
    for (program, args) in cases {
        let out = Command::new(bin(program)).args(args).output().expect("run");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{program} {args:?}: {stderr}");
        assert_eq!(stderr.matches("No such file or directory").count(), 1, "{program} {args:?}: {stderr}");
    }
    let out =
        launcher().args(["--algo", "dqn", "--episodes", "1", "-q", "--metrics", "/dev/full"]).output().expect("run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.starts_with("launcher: cannot write metrics: No space left on device"), "{stderr}");
    assert_eq!(stderr.matches("No space left on device").count(), 1, "{stderr}");
}

/// `launcher env` answers one JSON line per request, agrees with Gymnasium on
/// a recorded step, and survives bad requests.
#[test]
fn environment_driver_speaks_json_lines() {
    let golden =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../rlcore/tests/golden/acrobot_v1.jsonl"))
            .unwrap();
    // The first step Gymnasium recorded.
    let step: serde_json::Value = golden
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .find(|v| v["kind"] == "step")
        .expect("a recorded step");
    let state = step["s"].clone();
    let action = step["a"].as_u64().unwrap();
    let want = step["s2"].clone();

    let mut child =
        launcher().args(["env", "--env", "acrobot-v1"]).stdin(Stdio::piped()).stdout(Stdio::piped()).spawn().unwrap();
    let requests = format!(
        "{{\"cmd\":\"step\",\"action\":1}}\nnot json\n{{\"cmd\":\"reset\",\"state\":{state}}}\n{{\"cmd\":\"step\",\"action\":{action}}}\n{{\"cmd\":\"step\",\"action\":3}}\n{{\"cmd\":\"fly\"}}\n{{\"cmd\":\"reset\",\"seed\":7}}\n"
    );
    child.stdin.take().unwrap().write_all(requests.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let lines: Vec<serde_json::Value> =
        String::from_utf8(out.stdout).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 7, "one answer per request: {lines:?}");
    assert!(lines[0]["error"].as_str().unwrap().contains("reset"));
    assert!(lines[1].get("error").is_some());
    assert_eq!(lines[2]["state"], state);
    assert_eq!(lines[3]["state"], want, "one step must match Gymnasium exactly");
    assert_eq!(lines[3]["reward"], step["r"]);
    assert!(lines[4]["error"].as_str().unwrap().contains("out of range"));
    assert!(lines[5].get("error").is_some());
    assert_eq!(lines[6]["obs"].as_array().unwrap().len(), 6);
}

/// A run stopped and resumed from its checkpoint is the run it would have
/// been: the metrics file of 60 + 60 episodes equals, wall times aside, the
/// one of 120 episodes in one go (weights, target network, Adam, ε, replay
/// memory and every random stream were all restored).
#[test]
fn a_resumed_run_continues_exactly() {
    let dir = scratch("resume");
    let base = ["--actors", "0", "--algo", "dqn", "--hidden", "64,64", "--seed", "4", "-q"];
    let run = |episodes: &str, metrics: &str, extra: &[&str]| {
        let out = launcher()
            .args(base)
            .args(["--episodes", episodes, "--metrics"])
            .arg(dir.join(metrics))
            .args(extra)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    run("120", "whole.jsonl", &[]);
    let ckpt = dir.join("ckpt");
    let ckpt_arg = ckpt.display().to_string();
    run("60", "parts.jsonl", &["--checkpoint-dir", &ckpt_arg, "--checkpoint-every", "2000", "--checkpoint-keep", "2"]);
    let kept = std::fs::read_dir(&ckpt).unwrap().count();
    assert!((1..=2).contains(&kept), "{kept} checkpoints kept");
    let said = run("120", "parts.jsonl", &["--checkpoint-dir", &ckpt_arg, "--resume"]);
    assert!(said.contains("resuming from") && said.contains("(episode 60,"), "{said}");
    let (whole, parts) =
        (metrics_without_wall_time(&dir.join("whole.jsonl")), metrics_without_wall_time(&dir.join("parts.jsonl")));
    assert_eq!(whole.len(), 121);
    assert_eq!(whole, parts, "the resumed run differs");

    // Another configuration in the same directory is refused, naming the key.
    let out = launcher()
        .args(["--actors", "0", "--algo", "dqn", "--hidden", "32", "--episodes", "5", "--resume", "--checkpoint-dir"])
        .arg(&ckpt)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("made with another configuration (hidden = [64,64]"), "{err}");

    // A fresh run (no --resume) into it is refused, in one process and, before
    // any process starts, with actors; the checkpoints stay as they were.
    let before = std::fs::read_dir(&ckpt).unwrap().count();
    for actors in ["0", "2"] {
        assert_refused(
            "launcher",
            &[
                "--actors",
                actors,
                "--algo",
                "dqn",
                "--hidden",
                "64,64",
                "--seed",
                "4",
                "--episodes",
                "5",
                "--checkpoint-dir",
                &ckpt_arg,
            ],
            "holds the checkpoints of an earlier run",
        );
    }
    assert_eq!(std::fs::read_dir(&ckpt).unwrap().count(), before);
}

/// The tuned presets of the benchmark, one process, fixed seeds: TD(0)-A2C
/// reaches a 100-episode mean of −100 within 200 episodes (measured: 107 on
/// seed 2) and DQN within 400 (measured: about 250 on seed 1), and the run
/// stops right there, on `--until-mean100`.
#[test]
fn tuned_presets_reach_the_benchmark_goal_and_stop_there() {
    let dir = scratch("tuned");
    for (algo, seed, within) in [("td-a2c", "2", 200), ("dqn", "1", 400)] {
        let path = dir.join(format!("{algo}.jsonl"));
        let out = launcher()
            .args(["--algo", algo, "--preset", "tuned", "--seed", seed, "--until-mean100", "-100", "-q"])
            .arg("--metrics")
            .arg(&path)
            .output()
            .unwrap();
        assert!(out.status.success(), "{algo}: {}", String::from_utf8_lossy(&out.stderr));
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        let summary = &lines[lines.len() - 1]["summary"];
        assert_eq!(summary["stopped"], "until-mean100", "{algo}: {summary}");
        let episodes = summary["episodes"].as_u64().unwrap();
        assert!((100..=within).contains(&episodes), "{algo}: {episodes} episodes");
        assert_eq!(summary["mean100_reached"]["-100"]["episode"].as_u64(), Some(episodes), "{algo}: {summary}");
        let last = &lines[lines.len() - 2];
        assert!(last["mean100"].as_f64().unwrap() >= -100.0, "{algo}: {last}");
        let before = &lines[lines.len() - 3];
        assert!(before["mean100"].as_f64().unwrap() < -100.0 || episodes == 100, "{algo}: it went on past the goal");
    }
}

/// The report's future work on exploration: τ decaying per episode and VDBE.
/// Each flag changes the run, a run with it repeats exactly (in one process,
/// and with an actor in lockstep, which acts with the decayed τ and VDBE's ε
/// the learner broadcasts), and it is refused where it does nothing.
#[test]
fn the_exploration_schedules_repeat_exactly_and_are_refused_where_unused() {
    let dir = scratch("explore");
    let run = |name: &str, args: &[&str]| {
        let path = dir.join(name);
        let out = launcher()
            .args(["--env", "cartpole-v1", "--episodes", "8", "--seed", "4", "-q"])
            .args(args)
            .arg("--metrics")
            .arg(&path)
            .output()
            .unwrap();
        assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        metrics_without_wall_time(&path)
    };
    // CartPole's episodes end when the pole falls: a change of policy shows in their lengths at once.
    let tau = [
        "--algo",
        "sarsa",
        "--hidden",
        "16",
        "--policy",
        "softmax",
        "--tau",
        "3",
        "--tau-decay",
        "0.5",
        "--tau-min",
        "0.05",
    ];
    let vdbe = ["--algo", "q", "--hidden", "16", "--vdbe-sigma", "1e-4"];
    let vdbe_dqn = ["--algo", "dqn", "--hidden", "16,16", "--vdbe-sigma", "1e-4"];
    for (i, (on, off)) in
        [(&tau[..], &tau[..6]), (&vdbe[..], &vdbe[..2]), (&vdbe_dqn[..], &vdbe_dqn[..4])].into_iter().enumerate()
    {
        let (a, b) = (run(&format!("{i}-a.jsonl"), on), run(&format!("{i}-b.jsonl"), on));
        assert_eq!(a.len(), 9, "8 episodes and a summary");
        assert_eq!(a, b, "{on:?} does not repeat");
        assert_ne!(a, run(&format!("{i}-off.jsonl"), off), "{on:?} changes nothing");
    }
    // With an actor, the actor picks every action (SARSA's a' too) and the learner only learns: the runs
    // differ from the flag's absence only if the actor acts with the broadcast τ or ε.
    for (on, off) in [(&tau[..], &tau[..8]), (&vdbe[..], &vdbe[..4])] {
        let with_actor = |args: &[&'static str]| [&["--actors", "1", "--lockstep", "2"][..], args].concat();
        let (a, b) = (run("actor-a.jsonl", &with_actor(on)), run("actor-b.jsonl", &with_actor(on)));
        assert_eq!(a, b, "{on:?} with an actor in lockstep does not repeat");
        assert_ne!(a, run("actor-off.jsonl", &with_actor(off)), "{on:?} does not reach the actor");
    }
    for (args, message) in [
        (&["--algo", "sarsa", "--tau-decay", "0.9"][..], "--tau-decay does nothing with --algo sarsa"),
        (&["--algo", "td-a2c", "--tau-decay", "0.9"][..], "--tau-decay does nothing with --algo td-a2c"),
        (&["--algo", "sarsa", "--tau-decay", "1"][..], "--tau-decay does nothing with --algo sarsa"),
        (&["--algo", "sarsa", "--policy", "softmax", "--tau-min", "0.1"][..], "--tau-min does nothing"),
        (&["--algo", "q", "--policy", "softmax", "--vdbe-sigma", "1"][..], "--vdbe-sigma does nothing with --algo q"),
        (&["--algo", "reinforce", "--vdbe-sigma", "1"][..], "--vdbe-sigma does nothing with --algo reinforce"),
        (&["--algo", "q", "--vdbe-sigma", "0"][..], "invalid vdbe_sigma = 0: expected a positive number"),
        (&["--algo", "q", "--vdbe-sigma", "1", "--epsilon-decay", "0.9"][..], "--epsilon-decay does nothing"),
    ] {
        assert_refused("launcher", &[args, &["--episodes", "1"][..]].concat(), message);
    }
}

/// Flags of a run with actors that a mode makes meaningless are refused,
/// naming the flag: the pacing flags with `--lockstep` (its rounds pace the
/// run), and the ε ladder in one process, for a softmax agent, or out of
/// range.
#[test]
fn pacing_and_ladder_flags_are_refused_where_they_do_nothing() {
    let cases: &[(&str, &[&str], &str)] = &[
        (
            "launcher",
            &["--algo", "dqn", "--actors", "1", "--envs", "1", "--epsilon-ladder", "50"],
            "--epsilon-ladder 50 spreads ε over the run's actors × envs environments, and this run has one",
        ),
        (
            "launcher",
            &["--algo", "dqn", "--actors", "2", "--lockstep", "4", "--broadcast-every", "5"],
            "--broadcast-every does nothing with --lockstep 4",
        ),
        (
            "launcher",
            &["--algo", "dqn", "--actors", "2", "--lockstep", "--max-ahead", "8"],
            "--max-ahead does nothing with --lockstep 16",
        ),
        (
            "learner",
            &["--algo", "dqn", "--run", "x", "--actors", "1", "--lockstep", "4", "--max-ahead", "8"],
            "--max-ahead does nothing with --lockstep 4",
        ),
        (
            "launcher",
            &["--algo", "dqn", "--actors", "0", "--epsilon-ladder", "3"],
            "--epsilon-ladder does nothing with --actors 0",
        ),
        (
            "launcher",
            &["--algo", "dqn", "--actors", "0", "--actor-timeout", "30"],
            "--actor-timeout does nothing with --actors 0",
        ),
        (
            "launcher",
            &["--algo", "dqn", "--actors", "1", "--actor-timeout", "-1"],
            "--actor-timeout must be a number of seconds ≥ 0 (0: never)",
        ),
        (
            "learner",
            &["--algo", "dqn", "--epsilon-ladder", "3"],
            "--epsilon-ladder does nothing in a single-process run",
        ),
        (
            "launcher",
            &["--algo", "reinforce", "--actors", "2", "--epsilon-ladder", "3"],
            "--epsilon-ladder does nothing with --algo reinforce",
        ),
        ("launcher", &["--algo", "dqn", "--actors", "2", "--epsilon-ladder", "101"], "invalid epsilon_ladder = 101"),
    ];
    for (program, args, expected) in cases {
        assert_refused(program, &[args, &["--episodes", "1"][..]].concat(), expected);
    }
}
