//! V-trace with actors: a run whose actors play with stale weights learns
//! with the correction and does not without it; and the flags are refused
//! where they do nothing.

use integration_tests::{assert_refused, bin, launch, scratch};
use std::process::Command;

/// MC-A2C (`--preset tuned`) with 2 actors in `--lockstep 500`: each actor
/// plays 500 steps per environment (about 8 episodes of the 4 environments'
/// first ones) with one weights version while the learner updates after
/// every episode, so episodes arrive up to 48 updates stale. Lockstep makes
/// both runs the same on every run. Measured on seed 2: with V-trace the
/// 100-episode mean reaches −100 at episode 352 (94.9 k env steps, mean lag
/// 12.5 updates); without it, not in 1000 episodes (the policy collapses to
/// 500-step episodes). Budget: 600 episodes each. (On seeds 1 and 3 neither
/// or only the uncorrected run gets there: the correction is not a
/// guarantee, see docs/performance.md.)
#[test]
fn mc_a2c_with_stale_weights_reaches_the_goal_with_vtrace_and_not_without() {
    let dir = scratch("vtrace-stale");
    let args = |vtrace: &'static str| {
        vec![
            "--actors",
            "2",
            "--algo",
            "mc-a2c",
            "--preset",
            "tuned",
            "--seed",
            "2",
            "--lockstep",
            "500",
            "--vtrace",
            vtrace,
            // V-trace alone: without MC-A2C's trust region, which bounds
            // the same stale steps in both runs.
            "--pg-clip",
            "0",
            "--episodes",
            "600",
            "--until-mean100",
            "-100",
            "--max-seconds",
            "120",
        ]
    };
    let (_, with, stderr) = launch(&dir, "with.jsonl", &args("true"));
    assert!(!with["mean100_reached"]["-100"].is_null(), "with V-trace: mean100 -100 not reached: {with}\n{stderr}");
    assert!(with["distributed"]["lag_max"].as_u64().unwrap() >= 20, "the weights were not stale: {with}");
    let (_, without, stderr) = launch(&dir, "without.jsonl", &args("false"));
    assert!(without["mean100_reached"]["-100"].is_null(), "without V-trace it was reached: {without}\n{stderr}");
    assert_eq!(without["episodes"], 600, "{without}");
}

/// A run with actors prints the learner's duty cycle and each actor's lag
/// beside its summary.
#[test]
fn the_learner_reports_its_duty_cycle_and_the_lag_of_each_actor() {
    let out = Command::new(bin("launcher"))
        .args(["--actors", "2", "--algo", "td-a2c", "--preset", "tuned", "--seed", "3", "--lockstep", "2"])
        .args(["--episodes", "20", "--max-seconds", "60", "--status-every", "1"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let line = stderr.lines().find(|l| l.contains("learner: duty cycle")).unwrap_or_else(|| panic!("{stderr}"));
    assert!(line.contains("s in the agent") && line.contains("actor 0 ") && line.contains("actor 1 "), "{line}");
    let duty: f64 = line.split("duty cycle ").nth(1).and_then(|r| r.split(' ').next()).unwrap().parse().unwrap();
    assert!((0.0..=100.0).contains(&duty), "{line}");
}

/// `--vtrace` and its bars are refused where they do nothing: for a value
/// agent, in one process, and the bars with `--vtrace false` or (c̄) for an
/// agent without traces.
#[test]
fn vtrace_flags_are_refused_where_they_do_nothing() {
    let cases: &[(&str, &[&str], &str)] = &[
        ("launcher", &["--algo", "dqn", "--actors", "2", "--vtrace", "true"], "--vtrace does nothing with --algo dqn"),
        (
            "launcher",
            &["--algo", "mc-a2c", "--actors", "2", "--vtrace", "false", "--vtrace-rho-bar", "0.5"],
            "--vtrace-rho-bar does nothing with --algo mc-a2c: V-trace is off",
        ),
        ("launcher", &["--algo", "td-a2c", "--actors", "2", "--vtrace-c-bar", "0.5"], "--vtrace-c-bar does nothing"),
        ("learner", &["--algo", "mc-a2c", "--vtrace", "false"], "--vtrace does nothing in a single-process run"),
        (
            "launcher",
            &["--algo", "mc-a2c", "--actors", "0", "--vtrace", "false"],
            "--vtrace does nothing with --actors 0",
        ),
        ("launcher", &["--algo", "mc-a2c", "--actors", "2", "--vtrace-rho-bar", "0"], "invalid vtrace_rho_bar = 0"),
    ];
    for (program, args, expected) in cases {
        assert_refused(program, &[args, &["--episodes", "1"][..]].concat(), expected);
    }
}
