//! End-to-end rows of `launcher bench`: wall seconds and env steps until the
//! 100-episode mean return first reaches −100 on Acrobot-v1, per agent and
//! preset, with `--actors 0` (one process) and `--actors 2` (a learner and
//! two actor processes over iceoryx2); the median of seeds 1, 2 and 3.
//!
//! Each run is this launcher again, as a user would type it:
//! `launcher --actors N --algo A --preset P --seed S --until-mean100 -100
//! --episodes E --metrics F -q`. Its time is the learner's clock when the
//! goal was reached (the metrics file's milestone); the whole command's wall
//! time, process start-up included, is shown beside it. A run that misses the
//! goal within its episodes, or is stopped (SIGINT) at its time budget, has
//! no time: a median exists only when at least two of the three runs got
//! there.
//!
//! The peers are constants, not measured in this run (Stable-Baselines3 needs
//! PyTorch, a few GB): the figures of docs/performance.md ("The peers"),
//! measured on this machine kind by `scripts/sb3_peers.py` (Stable-Baselines3
//! with rl-zoo's Acrobot-v1 settings, one PyTorch thread). A test keeps
//! [`SB3_A2C`] and [`SB3_DQN`] equal to that page's figures.

use anyhow::{Context, Result};
use learner::config::Preset;
use protocol::AlgoId;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The goal: the 100-episode mean return of SB3's and rl-zoo's reports.
const GOAL: &str = "-100";

/// Seeds of every case; the row is their median.
const SEEDS: [u64; 3] = [1, 2, 3];

/// A peer's figures to the goal, as docs/performance.md gives them.
#[derive(Debug, Clone, Copy)]
pub struct Peer {
    /// Name as printed.
    pub name: &'static str,
    /// Seconds to the goal: the median over seeds of the process's CPU
    /// seconds, each seed's fewer of two runs (single-threaded, so about
    /// its wall time on an otherwise idle core).
    pub seconds: f64,
    /// Env steps to the goal: the median over seeds.
    pub env_steps: u64,
    /// The fewest and most env steps to the goal over the seeds.
    pub env_steps_range: (u64, u64),
}

impl Peer {
    /// "SB3 A2C 4.0 s / 36.6 k env steps (36.4–44.4 k)": the summary that
    /// `launcher bench` prints and docs/performance.md quotes.
    pub fn summary(&self) -> String {
        let k = |n: u64| n as f64 / 1e3;
        format!(
            "{} {:.1} s / {:.1} k env steps ({:.1}–{:.1} k)",
            self.name,
            self.seconds,
            k(self.env_steps),
            k(self.env_steps_range.0),
            k(self.env_steps_range.1)
        )
    }
}

/// Stable-Baselines3 A2C with rl-zoo's settings (16 envs), seeds 1–3: the
/// best peer in time, the one the table's ratios are to.
pub const SB3_A2C: Peer = Peer { name: "SB3 A2C", seconds: 4.0, env_steps: 36_624, env_steps_range: (36_416, 44_448) };

/// Stable-Baselines3 DQN with rl-zoo's settings (one env, one gradient step
/// per env step), seeds 1–3.
pub const SB3_DQN: Peer = Peer { name: "SB3 DQN", seconds: 99.8, env_steps: 32_211, env_steps_range: (25_322, 33_911) };

/// The line under the table that names the peers and where their figures come from.
fn peers_line() -> String {
    format!(
        "Peers (constants from docs/performance.md, measured by scripts/sb3_peers.py on this machine kind, \
         not in this run; seconds are CPU seconds to the goal): {}; {}.",
        SB3_A2C.summary(),
        SB3_DQN.summary()
    )
}

/// One line of the table: an agent, its preset, and how many actors.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    /// The agent.
    pub algo: AlgoId,
    /// Table 1 or tuned.
    pub preset: Preset,
    /// Actor processes (0: one process).
    pub actors: usize,
}

/// What one run gave.
#[derive(Debug, Clone, Copy)]
struct Outcome {
    /// Learner seconds and env steps when the goal was reached.
    reached: Option<(f64, u64)>,
    /// Seconds of the whole command.
    command_s: f64,
}

/// The agents of the report, in its order.
pub const AGENTS: [AlgoId; 6] =
    [AlgoId::Q, AlgoId::Sarsa, AlgoId::Dqn, AlgoId::Reinforce, AlgoId::McA2c, AlgoId::TdA2c];

/// The flags of one run of `case` (`seed` as given, "S" for the table).
fn arguments(case: Case, seed: &str, episodes: usize) -> Vec<String> {
    let actors = case.actors.to_string();
    let episodes = episodes.to_string();
    let preset = case.preset.as_str();
    let flags = ["--actors", &actors, "--algo", case.algo.as_str(), "--preset", preset, "--seed", seed];
    let goal = ["--until-mean100", GOAL, "--episodes", &episodes];
    flags.iter().chain(&goal).map(|s| (*s).to_string()).collect()
}

/// The command of a case as the table prints it (seed S).
pub fn command_line(case: Case, episodes: usize) -> String {
    format!("launcher {}", arguments(case, "S", episodes).join(" "))
}

/// Run one seed of a case; stopped with SIGINT (a clean stop, summary
/// written) once `budget` has passed.
fn run_once(case: Case, seed: u64, episodes: usize, budget: Duration, dir: &Path) -> Result<Outcome> {
    let metrics = dir.join(format!("{}-{}-{}-{seed}.jsonl", case.algo.as_str(), case.preset.as_str(), case.actors));
    let exe = std::env::current_exe().context("cannot find the launcher's own path")?;
    let start = Instant::now();
    let mut child = crate::orphans::end_with_this_thread(&mut std::process::Command::new(exe))
        .args(arguments(case, &seed.to_string(), episodes))
        .arg("-q")
        .arg("--metrics")
        .arg(&metrics)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .context("cannot start a benchmark run")?;
    let mut interrupted = false;
    let status = loop {
        if let Some(status) = child.try_wait()? {
            break status;
        }
        let elapsed = start.elapsed();
        if elapsed >= budget && !interrupted {
            if let Some(pid) = child.id().try_into().ok().filter(|&p: &libc::pid_t| p > 0) {
                // SAFETY: kill(2) on our own child's pid has no memory effects.
                unsafe { libc::kill(pid, libc::SIGINT) };
            }
            interrupted = true;
        } else if elapsed >= budget + Duration::from_secs(30) {
            child.kill()?;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let command_s = start.elapsed().as_secs_f64();
    if !status.success() && !interrupted {
        anyhow::bail!("`launcher {}` failed ({status})", arguments(case, &seed.to_string(), episodes).join(" "));
    }
    let summary =
        crate::experiment::summary_of(&metrics).with_context(|| format!("{}: no summary line", metrics.display()))?;
    let _ = std::fs::remove_file(&metrics);
    let goal = &summary["mean100_reached"][GOAL];
    let reached = goal["wall_s"].as_f64().zip(goal["env_steps"].as_u64());
    Ok(Outcome { reached, command_s })
}

/// The median of three, a missing value counting as larger than any.
fn median(v: Vec<Option<f64>>) -> Option<f64> {
    let mut v: Vec<f64> = v.into_iter().map(|x| x.unwrap_or(f64::INFINITY)).collect();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().filter(|m| m.is_finite())
}

/// A row of the end-to-end table.
pub struct Row {
    /// The case.
    pub case: Case,
    /// Median learner seconds to the goal.
    pub wall_s: Option<f64>,
    /// Median env steps to the goal.
    pub env_steps: Option<f64>,
    /// Median seconds of the whole command.
    pub command_s: f64,
    /// Runs (of three) that reached the goal.
    pub reached: usize,
}

/// Measure `cases`, each over three seeds, printing progress to stderr.
///
/// # Errors
/// A run failed to start, failed, or wrote no summary.
pub fn measure(cases: &[Case], episodes: usize, budget: Duration) -> Result<Vec<Row>> {
    let dir: PathBuf = std::env::temp_dir().join(format!("rl-bench-e2e-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let mut rows = Vec::new();
    for (i, &case) in cases.iter().enumerate() {
        let outcomes =
            SEEDS.iter().map(|&seed| run_once(case, seed, episodes, budget, &dir)).collect::<Result<Vec<_>>>()?;
        let row = Row {
            case,
            wall_s: median(outcomes.iter().map(|o| o.reached.map(|r| r.0)).collect()),
            env_steps: median(outcomes.iter().map(|o| o.reached.map(|r| r.1 as f64)).collect()),
            command_s: median(outcomes.iter().map(|o| Some(o.command_s)).collect()).unwrap_or(f64::NAN),
            reached: outcomes.iter().filter(|o| o.reached.is_some()).count(),
        };
        eprintln!("bench: end to end {}/{}: {}", i + 1, cases.len(), command_line(case, episodes));
        rows.push(row);
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(rows)
}

/// A ratio as the table prints it: whole numbers from 10 on, else one decimal.
fn times(ratio: f64) -> String {
    if ratio >= 10.0 { format!("{ratio:.0}×") } else { format!("{ratio:.1}×") }
}

/// Print `rows` as a table, with each row's ratios to the best peer's wall
/// time and env steps (SB3 A2C, [`SB3_A2C`]).
pub fn print(rows: &[Row], episodes: usize, budget: Duration) {
    println!();
    println!(
        "end to end: until the 100-episode mean return first reaches {GOAL} (median of seeds 1, 2, 3; \
         runs capped at {episodes} episodes and {:.0} s)",
        budget.as_secs_f64()
    );
    println!(
        "{:<10} {:<7} {:>6}  {:>9}  {:>9}  {:>7}  {:>9}  {:>8}  {:>8}  {:>8}  command (seed S)",
        "agent", "preset", "actors", "to goal", "env steps", "reached", "command", "speed-up", "steps", "vs tbl 1"
    );
    for r in rows {
        // The same agent and actors with Table 1, measured in this run.
        let table1 = rows
            .iter()
            .find(|t| t.case.preset == Preset::Table1 && t.case.algo == r.case.algo && t.case.actors == r.case.actors)
            .and_then(|t| t.wall_s);
        let vs_table1 = match (r.case.preset, r.wall_s, table1) {
            (Preset::Tuned, Some(w), Some(t)) => times(t / w.max(1e-9)),
            _ => "—".into(),
        };
        let (wall, steps, speedup, step_ratio) = match (r.wall_s, r.env_steps) {
            (Some(w), Some(s)) => (
                format!("{w:.2} s"),
                format!("{:.1} k", s / 1e3),
                times(SB3_A2C.seconds / w.max(1e-9)),
                format!("{:.2}×", s / SB3_A2C.env_steps as f64),
            ),
            _ => ("—".into(), "—".into(), "—".into(), "—".into()),
        };
        println!(
            "{:<10} {:<7} {:>6}  {:>9}  {:>9}  {:>7}  {:>9}  {:>8}  {:>8}  {:>8}  {}",
            r.case.algo.as_str(),
            r.case.preset.as_str(),
            r.case.actors,
            wall,
            steps,
            format!("{}/3", r.reached),
            format!("{:.2} s", r.command_s),
            speedup,
            step_ratio,
            vs_table1,
            command_line(r.case, episodes)
        );
    }
    println!(
        "speed-up: SB3 A2C's {:.1} s over the time to goal; steps: env steps over SB3 A2C's {:.1} k (under 1 = fewer); \
         vs tbl 1: the Table-1 row's time to goal over this one's, both measured in this run.",
        SB3_A2C.seconds,
        SB3_A2C.env_steps as f64 / 1e3
    );
    println!("{}", peers_line());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_of_three_counts_a_miss_as_largest() {
        assert_eq!(median(vec![Some(3.0), Some(1.0), Some(2.0)]), Some(2.0));
        assert_eq!(median(vec![None, Some(5.0), Some(1.0)]), Some(5.0));
        assert_eq!(median(vec![None, None, Some(1.0)]), None);
    }

    #[test]
    fn the_peers_printed_are_those_of_docs_performance_md() {
        let doc = include_str!("../../../docs/performance.md");
        for peer in [SB3_A2C, SB3_DQN] {
            assert!(peer.seconds > 0.0 && peer.env_steps > 0, "{} has no figures", peer.name);
            let (lo, hi) = peer.env_steps_range;
            assert!(lo <= peer.env_steps && peer.env_steps <= hi, "{}: median outside its range", peer.name);
            assert!(doc.contains(&peer.summary()), "docs/performance.md does not say `{}`", peer.summary());
        }
        let line = peers_line();
        assert!(line.contains("docs/performance.md") && line.contains("scripts/sb3_peers.py"));
        assert!(!line.contains("shared/"), "the printed line points outside the repository: {line}");
    }

    #[test]
    fn the_printed_command_is_the_one_run() {
        let case = Case { algo: AlgoId::TdA2c, preset: Preset::Tuned, actors: 2 };
        assert_eq!(
            command_line(case, 1000),
            "launcher --actors 2 --algo td-a2c --preset tuned --seed S --until-mean100 -100 --episodes 1000"
        );
    }
}
