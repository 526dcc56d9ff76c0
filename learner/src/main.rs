//! `learner`: trains an agent. With `--run` it is the learner of a run
//! (started by `launcher --actors N`), fed by actor processes over shared
//! memory; without it, it trains in one process, stepping its own
//! environment, exactly like `launcher --actors 0`.

use clap::Parser;
use learner::cli::TrainArgs;

/// Train one of the report's agents on Acrobot-v1 (or MountainCar-v0): fed by actors (--run) or in this process.
#[derive(Parser)]
#[command(name = "learner", version)]
struct Cli {
    /// Be the learner of run ID, fed by --actors actor processes.
    #[arg(long, value_name = "ID")]
    run: Option<String>,
    /// Actor processes of the run.
    #[arg(long, default_value_t = 1)]
    actors: usize,
    #[command(flatten)]
    dist: learner::cli::RunArgs,
    /// Fail when no actor has sent a transition for this many seconds.
    #[arg(long, default_value_t = 60.0)]
    idle_timeout: f64,
    /// More log output (-v info, -vv debug); RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count)]
    verbose: u8,
    #[command(flatten)]
    train: TrainArgs,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    protocol::logging::init(cli.verbose);
    learner::shutdown::install();
    match run(&cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("learner: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}

fn run(cli: &Cli) -> anyhow::Result<()> {
    let args: &TrainArgs = &cli.train;
    let cfg = args.resolve()?;
    let mut progress = args.progress()?;
    match &cli.run {
        Some(run) => {
            let idle = std::time::Duration::try_from_secs_f64(cli.idle_timeout)
                .map_err(|_| anyhow::anyhow!("--idle-timeout must be a positive number of seconds"))?;
            let opts = cli.dist.options(run, cli.actors, cfg.algo, idle);
            learner::distributed::run(&cfg, &opts, &mut progress)?;
        }
        None => {
            learner::train::run(&cfg, &mut progress)?;
        }
    }
    Ok(())
}
