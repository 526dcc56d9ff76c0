//! `learner`: trains an agent. With `--run` it is the learner of a run
//! (started by `launcher --actors N`), fed by actor processes over shared
//! memory; without it, it trains in one process, stepping its own
//! environment, exactly like `launcher --actors 0`.

use clap::Parser;
use learner::cli::TrainArgs;
use std::path::PathBuf;

/// Train one of the report's agents on Acrobot-v1 (or MountainCar-v0): fed by actors (--run) or in this process.
#[derive(Parser)]
#[command(name = "learner", version, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Be the learner of run ID, fed by --actors actor processes.
    #[arg(long, value_name = "ID")]
    run: Option<String>,
    /// Learn from recorded transitions (.tdat files an actor writes with --record), with no actors (dqn, dqn-sarsa).
    #[arg(long, value_name = "FILE", num_args = 1.., conflicts_with = "run")]
    from_recording: Vec<PathBuf>,
    /// Mini-batch updates when learning from recordings [default: one per recorded transition].
    #[arg(long)]
    updates: Option<u64>,
    /// Save the trained policy to FILE (for `launcher eval --weights FILE`).
    #[arg(long, value_name = "FILE")]
    save: Option<PathBuf>,
    /// Skip corrupt chunks of a recording (counted and reported) instead of failing.
    #[arg(long)]
    skip_corrupt: bool,
    /// Greedy evaluation episodes after learning from recordings.
    #[arg(long, default_value_t = 100)]
    eval_episodes: usize,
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

#[derive(clap::Subcommand)]
enum Command {
    /// Say what recordings hold: header, chunks, transitions, episodes, mean return, any damage.
    Inspect {
        /// The .tdat files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Write a saved policy (--save FILE) as safetensors, for PyTorch (tensor names in learner/src/export.rs).
    Export {
        /// The policy file.
        #[arg(long, value_name = "FILE")]
        policy: PathBuf,
        /// The .safetensors file to write.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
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
    match &cli.command {
        Some(Command::Inspect { files }) => return inspect(files),
        Some(Command::Export { policy, out }) => {
            let saved = learner::policy_file::SavedPolicy::load(policy)?;
            let bytes = learner::export::to_safetensors(&saved)?;
            std::fs::write(out, bytes).map_err(|e| anyhow::anyhow!("cannot write {}: {e}", out.display()))?;
            eprintln!(
                "learner: wrote {} ({} parameters, {} layers)",
                out.display(),
                saved.params.len(),
                saved.layer_sizes.len() - 1
            );
            return Ok(());
        }
        None => {}
    }
    let args: &TrainArgs = &cli.train;
    if !cli.from_recording.is_empty() {
        let cfg = args.resolve()?;
        let opts = learner::offline::OfflineOptions {
            files: cli.from_recording.clone(),
            updates: cli.updates,
            skip_corrupt: cli.skip_corrupt,
            save: cli.save.clone(),
            eval_episodes: cli.eval_episodes,
            progress: !args.quiet,
        };
        let r = learner::offline::train(&cfg, &opts)?;
        for f in &r.files {
            for d in &f.damage {
                eprintln!("learner: {}: {d}", f.path.display());
            }
            if f.rejected.total() > 0 {
                eprintln!("learner: {}: {} transitions rejected", f.path.display(), f.rejected.total());
            }
        }
        let eval = if r.eval_returns.is_empty() {
            "not evaluated".to_string()
        } else {
            let (mean, std) = mean_std(&r.eval_returns);
            format!("greedy return {mean:.1} ± {std:.1} over {} episodes", r.eval_returns.len())
        };
        eprintln!(
            "done: {} from {} recordings: {} transitions, {} updates in {:.1} s; {eval}{}",
            cfg.algo,
            r.files.len(),
            r.transitions,
            r.updates,
            r.train_s,
            cli.save.as_ref().map(|p| format!("; saved to {}", p.display())).unwrap_or_default()
        );
        return Ok(());
    }
    let cfg = args.resolve()?;
    let (checkpointing, resumed) = args.checkpoints.open(&cfg)?;
    let mut progress = args.progress(resumed.as_ref().map(|c| c.episode))?;
    match &cli.run {
        Some(run) => {
            let idle = std::time::Duration::try_from_secs_f64(cli.idle_timeout)
                .map_err(|_| anyhow::anyhow!("--idle-timeout must be a positive number of seconds"))?;
            let opts = cli.dist.options(run, cli.actors, cfg.algo, idle);
            learner::distributed::run_with(&cfg, &opts, &mut progress, checkpointing.as_ref(), resumed)?;
        }
        None => {
            learner::train::run_with(&cfg, &mut progress, checkpointing.as_ref(), resumed)?;
        }
    }
    Ok(())
}

/// Mean and (population) standard deviation.
fn mean_std(xs: &[f64]) -> (f64, f64) {
    let n = xs.len().max(1) as f64;
    let mean = xs.iter().sum::<f64>() / n;
    (mean, (xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n).sqrt())
}

/// `learner inspect FILE...`: one block per file.
fn inspect(files: &[PathBuf]) -> anyhow::Result<()> {
    for path in files {
        let loaded = learner::offline::load(std::slice::from_ref(path), None, true)?;
        for f in &loaded.files {
            let h = &f.header;
            println!(
                "{}: {} ({} observations, {} actions), algo {}, seed {}, actor {}, created at unix time {} s",
                f.path.display(),
                h.env,
                h.obs_dim,
                h.n_actions,
                h.algo,
                h.seed,
                h.actor,
                h.created_unix_s
            );
            println!(
                "  {} chunks, {} transitions ({} rejected), {} episodes, mean return {:.1}",
                f.chunks,
                f.transitions,
                f.rejected.total(),
                f.episodes,
                f.mean_return()
            );
            if f.damage.is_empty() {
                println!("  no damage");
            }
            for d in &f.damage {
                println!("  damage: {d}");
            }
        }
    }
    Ok(())
}
