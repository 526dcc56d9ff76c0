//! `actor`: steps a batch of environments. With `--run` it is an actor
//! process of a run (started by `launcher --actors N`): it acts with the
//! learner's latest weights and publishes what it sees. Without it, it runs
//! standalone with a uniformly random policy and prints how fast it steps.

use anyhow::Result;
use clap::Parser;
use protocol::AlgoId;
use rlcore::env::EnvId;
use rlcore::policy::PolicyKind;
use std::time::{Duration, Instant};

/// Step K environments: as an actor of a run (--run), or standalone with random actions.
#[derive(Parser)]
#[command(name = "actor", version)]
struct Cli {
    /// Join run ID (as `launcher --actors N` does); without it, step randomly and report speed.
    #[arg(long, value_name = "ID")]
    run: Option<String>,
    /// This actor's index in the run.
    #[arg(long, default_value_t = 0)]
    index: u16,
    /// Actor processes in the run.
    #[arg(long, default_value_t = 1)]
    actors: usize,
    /// acrobot-v1 or mountaincar-v0.
    #[arg(long, default_value = "acrobot-v1")]
    env: EnvId,
    /// Environments stepped as a batch.
    #[arg(long, default_value_t = 4)]
    envs: usize,
    /// Steps of each environment (standalone mode).
    #[arg(long, default_value_t = 10_000)]
    steps: u64,
    /// Seed of the run (the actor's streams derive from it and --index).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The learner's algorithm (run mode).
    #[arg(long, default_value = "dqn")]
    algo: AlgoId,
    /// Hidden widths of the learner's behaviour network, comma separated (run mode).
    #[arg(long, value_delimiter = ',', default_value = "256,256")]
    hidden: Vec<usize>,
    /// Whether its layers have biases: true or false (run mode).
    #[arg(long, default_value_t = false, action = clap::ArgAction::Set)]
    bias: bool,
    /// The learner's policy network has a value head too (run mode).
    #[arg(long)]
    shared_net: bool,
    /// Behaviour policy of a value-based learner: epsilon-greedy or softmax (run mode).
    #[arg(long, default_value = "epsilon-greedy")]
    policy: PolicyKind,
    /// Act uniformly at random and need no weights (run mode; for transport benchmarks).
    #[arg(long)]
    random_policy: bool,
    /// With --random-policy: publish the first observations over and over without stepping (transport benchmark).
    #[arg(long, hide = true)]
    synthetic: bool,
    /// At the end, print what the actor did as one JSON line on stdout, with
    /// every weights publish-to-act latency (run mode; for benchmarks).
    #[arg(long)]
    report_json: bool,
    /// Also write every published transition to `DIR/actor-<index>.tdat` (run mode).
    #[arg(long, value_name = "DIR")]
    record: Option<std::path::PathBuf>,
    /// Transitions per published batch (run mode).
    #[arg(long, default_value_t = 64)]
    batch: usize,
    /// More log output (-v info, -vv debug); RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count)]
    verbose: u8,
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
    anyhow::ensure!(cli.envs > 0, "--envs must be at least 1");
    if let Some(run) = cli.run {
        let opts = actor::runtime::ActorOptions {
            run,
            index: cli.index,
            actors: cli.actors,
            env: cli.env,
            envs: cli.envs,
            seed: cli.seed,
            algo: cli.algo,
            hidden: cli.hidden,
            bias: cli.bias,
            shared_net: cli.shared_net,
            policy: cli.policy,
            random: cli.random_policy,
            synthetic: cli.synthetic,
            record: cli.record,
            batch: cli.batch,
            first_weights_timeout: Duration::from_secs(30),
        };
        let r = actor::runtime::run(&opts)?;
        eprintln!(
            "actor {}: {} env steps, {} episodes, {} weight versions taken, {} refused, {} waits for credit",
            opts.index, r.env_steps, r.episodes, r.weight_updates, r.weights_rejected, r.credit_waits
        );
        if cli.report_json {
            let line = serde_json::json!({
                "actor": opts.index,
                "env_steps": r.env_steps,
                "episodes": r.episodes,
                "weight_updates": r.weight_updates,
                "weights_rejected": r.weights_rejected,
                "credit_waits": r.credit_waits,
                "weights_latency_ns": r.weights_latency_ns,
            });
            println!("{line}");
        }
        return Ok(());
    }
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
