//! `learner`: trains an agent. Until the distributed runtime lands it trains
//! in one process, stepping its own environment, exactly like
//! `launcher --actors 0`.

use anyhow::Context;
use clap::Parser;
use learner::cli::TrainArgs;
use learner::report::Progress;

/// Train one of the report's agents on Acrobot-v1 (or MountainCar-v0) in this process.
#[derive(Parser)]
#[command(name = "learner", version)]
struct Cli {
    #[command(flatten)]
    train: TrainArgs,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    match run(&cli.train) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("learner: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}

fn run(args: &TrainArgs) -> anyhow::Result<()> {
    let cfg = args.resolve()?;
    let mut progress = Progress::new(args.metrics.as_deref()).with_context(|| {
        format!("cannot create metrics file {}", args.metrics.as_deref().unwrap_or_else(|| "".as_ref()).display())
    })?;
    if args.quiet {
        progress = progress.quiet();
    }
    learner::train::run(&cfg, &mut progress)?;
    Ok(())
}
