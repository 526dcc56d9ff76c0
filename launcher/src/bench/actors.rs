//! `launcher bench --only actors`: do actors hurt learning? The
//! per-transition and per-episode agents with `--preset tuned` (Q-learning,
//! SARSA, DQN, REINFORCE, MC-A2C, TD(0)-A2C, TD(λ)-A2C), in one process
//! against two actors (the defaults: V-trace, MC-A2C's trust region
//! `pg_clip`, one environment per actor for REINFORCE and TD(λ)-A2C,
//! REINFORCE's broadcast after every update), and for the policy agents two
//! actors with `--vtrace false`. Each row runs a few seeds as a
//! user would type it — `launcher --actors N --algo A --preset tuned --seed S
//! --until-mean100 -100 --episodes 1000 --max-seconds T [--vtrace false]` —
//! and gives the seeds that reached the goal, the median env steps and
//! learner seconds of those, and the env steps as a ratio to one process.
//!
//! Runs with actors are asynchronous: the same seed does not repeat, and a
//! few seeds are a small sample (docs/performance.md has the table on ten).

use anyhow::Result;
use protocol::AlgoId;
use std::path::Path;

/// The agents compared.
const AGENTS: [AlgoId; 7] =
    [AlgoId::Q, AlgoId::Sarsa, AlgoId::Dqn, AlgoId::Reinforce, AlgoId::McA2c, AlgoId::TdA2c, AlgoId::TdLambdaA2c];

/// The goal: a 100-episode mean return of −100.
const GOAL: &str = "-100";

/// One way to run an agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// `--actors 0`.
    OneProcess,
    /// `--actors 2`, V-trace on (the default).
    Actors,
    /// `--actors 2 --vtrace false`.
    ActorsNoVtrace,
}

impl Mode {
    fn label(self) -> &'static str {
        match self {
            Mode::OneProcess => "one process",
            Mode::Actors => "2 actors",
            Mode::ActorsNoVtrace => "2 actors, --vtrace false",
        }
    }

    fn flags(self) -> &'static [&'static str] {
        match self {
            Mode::OneProcess => &["--actors", "0"],
            Mode::Actors => &["--actors", "2"],
            Mode::ActorsNoVtrace => &["--actors", "2", "--vtrace", "false"],
        }
    }
}

/// The modes of `algo`: V-trace is the policy agents' only.
fn modes(algo: AlgoId) -> &'static [Mode] {
    if algo.is_policy_gradient() {
        &[Mode::OneProcess, Mode::Actors, Mode::ActorsNoVtrace]
    } else {
        &[Mode::OneProcess, Mode::Actors]
    }
}

/// The command line of one run (without `--metrics` and `-q`).
fn arguments(algo: AlgoId, mode: Mode, seed: &str, seconds: u64) -> Vec<String> {
    let seconds = seconds.to_string();
    let flags = ["--algo", algo.as_str(), "--preset", "tuned", "--seed", seed, "--until-mean100", GOAL];
    let limits = ["--episodes", "1000", "--max-seconds", &seconds];
    mode.flags().iter().chain(&flags).chain(&limits).map(|s| (*s).to_string()).collect()
}

/// Learner seconds and env steps to the goal of one run, if it got there.
fn run_once(algo: AlgoId, mode: Mode, seed: u64, seconds: u64, dir: &Path) -> Result<Option<(f64, u64)>> {
    let metrics = dir.join(format!("{}-{mode:?}-{seed}.jsonl", algo.as_str()));
    let mut args = arguments(algo, mode, &seed.to_string(), seconds);
    args.push("-q".into());
    let summary = super::run_self(&args, &metrics)?;
    let goal = &summary["mean100_reached"][GOAL];
    Ok(goal["wall_s"].as_f64().zip(goal["env_steps"].as_u64()))
}

/// The median of the values given (an even count: the mean of the middle two).
fn median(mut v: Vec<f64>) -> Option<f64> {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(v[n / 2]),
        _ => Some((v[n / 2 - 1] + v[n / 2]) / 2.0),
    }
}

/// One row: the seeds that reached the goal and their medians.
struct Row {
    reached: usize,
    env_steps: Option<f64>,
    wall_s: Option<f64>,
}

fn row(outcomes: &[Option<(f64, u64)>]) -> Row {
    let got: Vec<(f64, u64)> = outcomes.iter().flatten().copied().collect();
    Row {
        reached: got.len(),
        env_steps: median(got.iter().map(|g| g.1 as f64).collect()),
        wall_s: median(got.iter().map(|g| g.0).collect()),
    }
}

/// Print the table.
///
/// # Errors
/// A run failed to start, failed, or wrote no summary.
pub fn run(quick: bool) -> Result<()> {
    let (seeds, seconds): (&[u64], u64) = if quick { (&[1, 2, 3], 10) } else { (&[1, 2, 3, 4, 5], 30) };
    let dir = std::env::temp_dir().join(format!("rl-bench-actors-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    println!();
    println!(
        "actors and learning: until the 100-episode mean return first reaches {GOAL}, --preset tuned, seeds {seeds:?}, \
         runs capped at 1000 episodes and {seconds} s (medians over the seeds that reached it)"
    );
    println!(
        "{:<13} {:<26} {:>7}  {:>9}  {:>9}  {:>12}  command (seed S)",
        "agent", "run", "reached", "env steps", "to goal", "× one proc."
    );
    for algo in AGENTS {
        let mut one_process = None;
        for &mode in modes(algo) {
            let outcomes = seeds.iter().map(|&s| run_once(algo, mode, s, seconds, &dir)).collect::<Result<Vec<_>>>()?;
            let r = row(&outcomes);
            if mode == Mode::OneProcess {
                one_process = r.env_steps;
            }
            let ratio = match (mode, r.env_steps, one_process) {
                (Mode::OneProcess, ..) => String::new(),
                (_, Some(s), Some(o)) => format!("{:.2}×", s / o),
                _ => "—".into(),
            };
            println!(
                "{:<13} {:<26} {:>7}  {:>9}  {:>9}  {:>12}  launcher {}",
                algo.as_str(),
                mode.label(),
                format!("{}/{}", r.reached, seeds.len()),
                r.env_steps.map_or("—".into(), |s| format!("{:.1} k", s / 1e3)),
                r.wall_s.map_or("—".into(), |w| format!("{w:.2} s")),
                ratio,
                arguments(algo, mode, "S", seconds).join(" ")
            );
            eprintln!("bench: actors {} {} done", algo.as_str(), mode.label());
        }
    }
    println!(
        "× one proc.: median env steps over one process's. Runs with actors are asynchronous (a seed does not repeat); \
         to goal: the learner's seconds, which depend on the machine's load."
    );
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_takes_the_middle_and_an_even_count_averages_two() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![4.0, 1.0]), Some(2.5));
        assert_eq!(median(Vec::new()), None);
    }

    #[test]
    fn a_row_counts_only_the_seeds_that_reached_the_goal() {
        let r = row(&[Some((1.0, 100)), None, Some((3.0, 300))]);
        assert_eq!((r.reached, r.env_steps, r.wall_s), (2, Some(200.0), Some(2.0)));
        assert_eq!(row(&[None, None]).env_steps, None);
    }

    #[test]
    fn the_rows_run_what_a_user_would_type() {
        let args = arguments(AlgoId::McA2c, Mode::ActorsNoVtrace, "S", 30).join(" ");
        assert_eq!(
            args,
            "--actors 2 --vtrace false --algo mc-a2c --preset tuned --seed S --until-mean100 -100 \
             --episodes 1000 --max-seconds 30"
        );
        for algo in [AlgoId::Dqn, AlgoId::Q, AlgoId::Sarsa] {
            assert!(!modes(algo).contains(&Mode::ActorsNoVtrace), "--vtrace is refused for {algo:?}");
        }
        for algo in [AlgoId::Reinforce, AlgoId::TdLambdaA2c] {
            assert!(modes(algo).contains(&Mode::ActorsNoVtrace), "{algo:?}");
        }
        assert!(AGENTS.contains(&AlgoId::TdLambdaA2c) && AGENTS.contains(&AlgoId::Sarsa));
    }
}
