//! `actor`: steps a batch of environments. Until the distributed runtime
//! lands it runs standalone with a uniformly random behaviour policy and
//! prints what its episodes returned and how fast it stepped.

use anyhow::Result;
use clap::Parser;
use protocol::EnvId;
use std::time::Instant;

/// Step K environments with random actions and report episodes and steps/s.
#[derive(Parser)]
#[command(name = "actor", version)]
struct Cli {
    /// acrobot-v1 or mountaincar-v0.
    #[arg(long, default_value = "acrobot-v1")]
    env: EnvId,
    /// Environments stepped as a batch.
    #[arg(long, default_value_t = 16)]
    envs: usize,
    /// Steps of each environment.
    #[arg(long, default_value_t = 10_000)]
    steps: u64,
    /// Seed of the environments' and the policy's random streams.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("actor: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    anyhow::ensure!(cli.envs > 0, "--envs must be at least 1");
    let mut lp = actor::EnvLoop::new(cli.env, cli.envs, cli.seed);
    let mut rng = rlcore::rng::seeded(rlcore::rng::derive_seed(cli.seed, "agent", 0));
    let start = Instant::now();
    let stats = lp.run_random(cli.steps, &mut rng)?;
    let secs = start.elapsed().as_secs_f64();
    println!(
        "{} x{}: {} env steps in {:.3} s ({:.2} M steps/s); {} episodes, mean return {:.1}, mean length {:.1}",
        cli.env,
        cli.envs,
        stats.env_steps,
        secs,
        stats.env_steps as f64 / secs / 1e6,
        stats.episodes,
        stats.mean_return(),
        stats.length_sum as f64 / stats.episodes.max(1) as f64,
    );
    Ok(())
}
