//! `launcher bench --only batched`: does a learner's throughput grow with
//! actors? The per-transition TD(0)-A2C against the batched A2C and PPO on
//! the same network (64×64), each run as a user would type it for a fixed
//! time: `launcher --actors N --algo A --preset tuned --hidden 64,64
//! --episodes 1000000 --max-seconds T`, with N = 0 (one process), 1, 2 and
//! 4. A row gives the transitions the learner consumed per second of its
//! clock (the summary's `env_steps / wall_s`) and its updates per second.
//!
//! Then A2C and PPO end to end ([`mod@super::end_to_end`]): wall seconds
//! and env steps to the 100-episode mean of −100 with 0, 1 and 2 actors
//! (`--preset tuned`; with actors every rollout holds `--actors × --envs`
//! environments, corrected by V-trace for the weights they were played
//! with).

use crate::bench::end_to_end::Case;
use anyhow::{Context, Result};
use learner::config::Preset;
use protocol::AlgoId;
use std::time::Duration;

/// The agents compared: one per-transition, two batched.
const AGENTS: [AlgoId; 3] = [AlgoId::TdA2c, AlgoId::A2c, AlgoId::Ppo];

/// Actor processes of the throughput rows.
const ACTORS: [usize; 4] = [0, 1, 2, 4];

/// What one fixed-time run consumed.
struct Throughput {
    transitions_per_s: f64,
    updates_per_s: f64,
}

/// One run of `algo` with `actors` actors for `seconds`.
fn throughput(algo: AlgoId, actors: usize, seconds: f64, dir: &std::path::Path) -> Result<Throughput> {
    let metrics = dir.join(format!("tp-{}-{actors}.jsonl", algo.as_str()));
    let args: Vec<String> = [
        "--actors",
        &actors.to_string(),
        "--algo",
        algo.as_str(),
        "--preset",
        "tuned",
        "--hidden",
        "64,64",
        "--seed",
        "1",
        "--episodes",
        "1000000",
        "--max-seconds",
        &seconds.to_string(),
        "-q",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let summary = super::run_self(&args, &metrics)?;
    let wall = summary["wall_s"].as_f64().filter(|&w| w > 0.0).context("summary without wall_s")?;
    let steps = summary["env_steps"].as_f64().context("summary without env_steps")?;
    let updates = summary["updates"].as_f64().context("summary without updates")?;
    Ok(Throughput { transitions_per_s: steps / wall, updates_per_s: updates / wall })
}

/// Print the throughput table, then the end-to-end rows of A2C and PPO.
///
/// # Errors
/// A run failed to start, failed, or wrote no summary.
pub fn run(quick: bool) -> Result<()> {
    let seconds = if quick { 2.0 } else { 6.0 };
    let dir = std::env::temp_dir().join(format!("rl-bench-batched-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    println!();
    println!(
        "learner throughput: transitions consumed per second of the learner's clock, {seconds:.0} s per run, \
         --preset tuned --hidden 64,64, seed 1 (0 actors: one process)"
    );
    print!("{:<8}", "agent");
    for a in ACTORS {
        print!("  {:>22}", format!("{a} actors"));
    }
    println!("  (transitions/s, updates/s)");
    for algo in AGENTS {
        print!("{:<8}", algo.as_str());
        let mut one = None;
        for actors in ACTORS {
            let t = throughput(algo, actors, seconds, &dir)?;
            let growth = match (actors, one) {
                (1, _) => {
                    one = Some(t.transitions_per_s);
                    String::new()
                }
                (a, Some(o)) if a > 1 => format!(" {:.1}×", t.transitions_per_s / o),
                _ => String::new(),
            };
            print!("  {:>22}", format!("{:.0} k, {:.0}{growth}", t.transitions_per_s / 1e3, t.updates_per_s));
            eprintln!("bench: throughput {} with {actors} actors done", algo.as_str());
        }
        println!();
    }
    println!("×: transitions/s over the same agent's with 1 actor. 2 cores: the learner and the actors share them.");
    let _ = std::fs::remove_dir_all(&dir);

    let (episodes, budget) = if quick { (1500, Duration::from_secs(15)) } else { (3000, Duration::from_secs(45)) };
    let mut cases = Vec::new();
    for algo in [AlgoId::A2c, AlgoId::Ppo] {
        for actors in [0, 1, 2] {
            cases.push(Case { algo, preset: Preset::Tuned, actors });
        }
    }
    let rows = crate::bench::end_to_end::measure(&cases, episodes, budget)?;
    crate::bench::end_to_end::print(&rows, episodes, budget);
    Ok(())
}
