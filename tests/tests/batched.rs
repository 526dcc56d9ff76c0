//! The batched actor-critics (`a2c`, `ppo`) end to end with the real
//! binaries: they reach Acrobot-v1's goal (a 100-episode mean return of
//! −100) in one process on a fixed seed within a stated budget, and with two
//! actors in lockstep, where two runs of one seed write the same metrics
//! file; their flags are refused where they do nothing.

use integration_tests::{assert_refused, bin, launch, metrics_without_wall_time, scratch};
use std::process::Command;

/// Env steps when the summary's 100-episode mean first reached −100.
fn steps_to_goal(summary: &serde_json::Value) -> Option<u64> {
    summary["mean100_reached"]["-100"]["env_steps"].as_u64()
}

/// A2C with SB3's defaults (4 environments, 5-step rollouts) and PPO with
/// rl-zoo's Acrobot settings (16 environments, 256-step rollouts, 4 epochs,
/// tanh) reach the goal on seed 1 in one process. Measured: A2C 31.7 k env
/// steps, PPO 93.2 k (127 k with ReLU); the budgets are 60 k and 200 k (in wall time, well under a
/// second and about 2 s on this machine kind); a second run of the seed
/// writes the same metrics file.
#[test]
fn a2c_and_ppo_reach_acrobots_goal_in_one_process() {
    let dir = scratch("batched-one-process");
    for (algo, preset, budget) in [("a2c", "table1", 60_000), ("ppo", "tuned", 200_000)] {
        let (episodes, summary, stderr) = launch(
            &dir,
            &format!("{algo}.jsonl"),
            &["--algo", algo, "--preset", preset, "--seed", "1", "--until-mean100", "-100", "--episodes", "3000"],
        );
        let steps = steps_to_goal(&summary).unwrap_or_else(|| panic!("{algo} missed the goal: {summary}\n{stderr}"));
        assert!(steps <= budget, "{algo}: {steps} env steps to the goal, over the budget of {budget}");
        assert_eq!(summary["stopped"], "until-mean100", "{algo}: {summary}");
        assert_eq!(summary["algo"], algo);
        assert!(summary["updates"].as_u64().unwrap() > 0);
        assert!(episodes.iter().all(|e| e["actor"].is_null()), "{algo}: one process has no actors");
        // The same seed and config give the same metrics file, wall times aside.
        let again = format!("{algo}-again.jsonl");
        launch(
            &dir,
            &again,
            &["--algo", algo, "--preset", preset, "--seed", "1", "--until-mean100", "-100", "--episodes", "3000"],
        );
        assert_eq!(
            metrics_without_wall_time(&dir.join(format!("{algo}.jsonl"))),
            metrics_without_wall_time(&dir.join(again)),
            "{algo}: two runs of one seed differ"
        );
    }
}

/// Two actors in lockstep, with their default environments (A2C: the tuned
/// 16 shared out, 8 each; PPO: 4 each): every rollout holds all the actors'
/// environments' steps (V-trace-corrected for the weights they were played
/// with); two runs of one seed at the same time write the same metrics file,
/// wall times aside, and reach the goal. Measured on seed 2 on a 2-core AMD
/// EPYC with AVX2: A2C 28.5 k env steps, PPO 61.8 k (on an AVX-512 Xeon,
/// with 4 environments per A2C actor: 29.2 k and 59.6 k; with ReLU hidden
/// layers 37.3 k and 61.1 k).
#[test]
fn a2c_and_ppo_with_two_actors_in_lockstep_repeat_exactly_and_reach_the_goal() {
    let dir = scratch("batched-lockstep");
    for (algo, budget) in [("a2c", 80_000), ("ppo", 120_000)] {
        let args = [
            "--actors",
            "2",
            "--lockstep",
            "8",
            "--algo",
            algo,
            "--preset",
            "tuned",
            "--seed",
            "2",
            "--until-mean100",
            "-100",
            "--episodes",
            "3000",
        ];
        let spawn = |name: &str| {
            Command::new(bin("launcher"))
                .args(args)
                .args(["-q", "--metrics"])
                .arg(dir.join(name))
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        };
        let (a, b) = (spawn(&format!("{algo}-a.jsonl")), spawn(&format!("{algo}-b.jsonl")));
        for out in [a.wait_with_output().unwrap(), b.wait_with_output().unwrap()] {
            assert!(out.status.success(), "{algo}: {}", String::from_utf8_lossy(&out.stderr));
        }
        let a = metrics_without_wall_time(&dir.join(format!("{algo}-a.jsonl")));
        let b = metrics_without_wall_time(&dir.join(format!("{algo}-b.jsonl")));
        assert_eq!(a, b, "{algo}: lockstep runs differ");
        let summary: serde_json::Value = serde_json::from_str(a.last().unwrap()).unwrap();
        let summary = &summary["summary"];
        let steps = steps_to_goal(summary).unwrap_or_else(|| panic!("{algo} missed the goal: {summary}"));
        assert!(steps <= budget, "{algo}: {steps} env steps to the goal, over the budget of {budget}");
        assert_eq!(summary["distributed"]["transitions_rejected"], 0, "{algo}");
        let actors: std::collections::BTreeSet<String> = a[..a.len() - 1]
            .iter()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["actor"].to_string())
            .collect();
        assert_eq!(actors.len(), 2, "{algo}: both actors played: {actors:?}");
    }
}

/// A batched agent's flag given where it does nothing is an error naming it.
#[test]
fn the_batched_flags_are_refused_where_they_do_nothing() {
    let refused = |args: &[&str], flag: &str| assert_refused("learner", args, &format!("{flag} does nothing"));
    refused(&["--algo", "a2c", "--gae-lambda", "0.9"], "--gae-lambda");
    refused(&["--algo", "a2c", "--epochs", "3"], "--epochs");
    refused(&["--algo", "td-a2c", "--n-steps", "5"], "--n-steps");
    refused(&["--algo", "dqn", "--ent-coef", "0.01"], "--ent-coef");
    refused(&["--algo", "ppo", "--loss", "huber"], "--loss");
    refused(&["--run", "x", "--algo", "ppo", "--n-envs", "8"], "--n-envs");
    // The launcher refuses it too with actors: the learner sets n_envs = actors × envs.
    assert_refused("launcher", &["--actors", "2", "--algo", "a2c", "--n-envs", "8"], "--n-envs does nothing");
    let out = Command::new(bin("learner"))
        .args(["--algo", "ppo", "--n-envs", "2", "--n-steps", "8", "--minibatch", "4", "--episodes", "2", "-q"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}
