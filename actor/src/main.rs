//! `actor`: steps a batch of environments. With `--run` it is actor
//! `--index` of a run: it reads everything else (environment, network,
//! policy, environments per actor, seed) from the learner's run spec, acts
//! with the learner's latest weights and publishes what it sees. Without it,
//! it runs standalone with a uniformly random policy and prints how fast it
//! steps. `actor bench` (hidden) is the transport benchmark's actor.

use anyhow::{Result, bail};
use clap::Parser;
use rlcore::env::EnvId;
use std::path::PathBuf;
use std::time::Instant;

/// Step K environments: as actor --index of run --run (everything else comes from the learner), or standalone with random actions.
#[derive(Parser)]
#[command(name = "actor", version, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Join run ID (the learner's `--run ID`); without it, step randomly and report speed.
    #[arg(long, value_name = "ID")]
    run: Option<String>,
    /// This actor's index in the run (below the learner's --actors) [run mode; required there].
    #[arg(long)]
    index: Option<u16>,
    /// Environments stepped as a batch (1 to 4096) [run mode: must equal the learner's --envs, its default; standalone: 4].
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=4096))]
    envs: Option<usize>,
    /// Seed (streams derive from it and --index) [run mode: the run's seed by default; standalone: 1].
    #[arg(long)]
    seed: Option<u64>,
    /// Also write every published transition to `DIR/actor-<index>.tdat` [run mode].
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// acrobot-v1, mountaincar-v0 or cartpole-v1 [standalone mode; in a run the learner's spec names it].
    #[arg(long)]
    env: Option<EnvId>,
    /// Give up after this many seconds with no learner of the run alive (killed without telling the actors to stop) [run mode; default 60, time for a launcher to restart a failed learner].
    #[arg(long, value_name = "SECONDS")]
    learner_timeout: Option<f64>,
    /// Steps of each environment [standalone mode; default 10000].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    steps: Option<u64>,
    /// More log output (-v info, -vv debug); RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
}

#[derive(clap::Subcommand)]
enum Command {
    /// Take part in run --run as a benchmark actor and print what it did as one JSON line (for `launcher bench`).
    #[command(hide = true)]
    Bench {
        /// The run id.
        #[arg(long, value_name = "ID")]
        run: String,
        /// This actor's index.
        #[arg(long)]
        index: u16,
        /// How to act.
        #[arg(long, value_enum, default_value = "behaviour")]
        mode: actor::bench::BenchMode,
    },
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
    logging::init(cli.verbose);
    if let Some(Command::Bench { run, index, mode }) = cli.command {
        let r = actor::bench::run(&actor::runtime::ActorOptions::new(&run, index), mode)?;
        let line = serde_json::json!({
            "actor": index,
            "env_steps": r.env_steps,
            "episodes": r.episodes,
            "weight_updates": r.weight_updates,
            "weights_rejected": r.weights_rejected,
            "credit_waits": r.credit_waits,
            "weights_latency_ns": r.weights_latency_ns,
        });
        println!("{line}");
        return Ok(());
    }
    if let Some(run) = cli.run {
        for (flag, given) in [("--env", cli.env.is_some()), ("--steps", cli.steps.is_some())] {
            if given {
                bail!("{flag} is for standalone mode (no --run); in a run the learner's spec says it");
            }
        }
        let Some(index) = cli.index else { bail!("--run needs --index (this actor's index in the run)") };
        let mut opts = actor::runtime::ActorOptions {
            envs: cli.envs,
            seed: cli.seed,
            record: cli.record,
            ..actor::runtime::ActorOptions::new(&run, index)
        };
        if let Some(secs) = cli.learner_timeout {
            opts.learner_timeout = std::time::Duration::try_from_secs_f64(secs)
                .ok()
                .filter(|d| !d.is_zero())
                .ok_or_else(|| anyhow::anyhow!("--learner-timeout must be a positive number of seconds"))?;
        }
        let r = actor::runtime::run(&opts)?;
        eprintln!(
            "actor {index}: {} env steps, {} episodes, {} weight versions taken, {} refused, {} waits for credit",
            r.env_steps, r.episodes, r.weight_updates, r.weights_rejected, r.credit_waits
        );
        return Ok(());
    }
    for (flag, given) in [
        ("--index", cli.index.is_some()),
        ("--record", cli.record.is_some()),
        ("--learner-timeout", cli.learner_timeout.is_some()),
    ] {
        if given {
            bail!("{flag} needs --run (it only means something in a run)");
        }
    }
    let (env, envs, seed) = (cli.env.unwrap_or(EnvId::AcrobotV1), cli.envs.unwrap_or(4), cli.seed.unwrap_or(1));
    let mut lp = actor::EnvLoop::new(env, envs, seed);
    let mut rng = rlcore::rng::seeded(rlcore::rng::derive_seed(seed, "agent", 0));
    let start = Instant::now();
    let stats = lp.run_random(cli.steps.unwrap_or(10_000), &mut rng)?;
    let secs = start.elapsed().as_secs_f64().max(1e-9);
    println!(
        "{env} x{envs}: {} env steps in {secs:.3} s ({:.2} M steps/s); {} episodes, mean return {:.1}, mean length {:.1}",
        stats.env_steps,
        stats.env_steps as f64 / secs / 1e6,
        stats.episodes,
        stats.mean_return(),
        stats.length_sum as f64 / stats.episodes.max(1) as f64,
    );
    Ok(())
}
