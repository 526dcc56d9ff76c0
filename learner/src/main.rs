//! `learner`: trains an agent. With `--run` it is the learner of a run
//! (started by `launcher --actors N`), fed by actor processes over shared
//! memory; without it, it trains in one process, stepping its own
//! environment, exactly like `launcher --actors 0`.

use clap::{CommandFactory, FromArgMatches, Parser};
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
    /// Learn from recorded transitions (.tdat files a Rust or Python actor writes with --record), with no actors (dqn, dqn-sarsa); give --env as recorded (a gym: env takes its sizes from the files and is evaluated through Python: --python, --gym-module).
    #[arg(long, value_name = "FILE", num_args = 1.., conflicts_with = "run")]
    from_recording: Vec<PathBuf>,
    /// Mini-batch updates when learning from recordings [default: one per recorded transition].
    #[arg(long)]
    updates: Option<u64>,
    /// Skip corrupt chunks of a recording (counted and reported) instead of failing.
    #[arg(long)]
    skip_corrupt: bool,
    /// Actor processes of the run.
    #[arg(long, default_value_t = 1)]
    actors: usize,
    #[command(flatten)]
    dist: learner::cli::RunArgs,
    /// Fail when no actor has sent a transition for this many seconds.
    #[arg(long, default_value_t = 60.0)]
    idle_timeout: f64,
    /// The Python interpreter that serves a gym: env to --eval-every, or to the evaluation after --from-recording (python -m rl_actor serve; the launcher passes its own) [default: $RL_PYTHON, else python3 on PATH].
    #[arg(long, value_name = "PATH")]
    python: Option<PathBuf>,
    /// A Python module to import before gymnasium.make in that server, registering your own environments (repeatable).
    #[arg(long, value_name = "M")]
    gym_module: Vec<String>,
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
    let matches = learner::cli::negative_values(Cli::command()).get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    logging::init(cli.verbose);
    learner::shutdown::install();
    match run(&cli, &matches) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("learner: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}

/// How the learner was asked to train.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// `--from-recording`: recorded transitions, no actors.
    Offline,
    /// `--run ID`: fed by actor processes.
    WithActors,
    /// Neither: stepping its own environment.
    OneProcess,
}

/// Flags that do nothing in some mode, and why: given in that mode they are
/// an error naming the flag, never ignored.
const MEANINGLESS: &[(&str, &str, &[Mode], &str)] = &[
    (
        "updates",
        "--updates",
        &[Mode::WithActors, Mode::OneProcess],
        "it counts updates of learning from recordings (--from-recording)",
    ),
    (
        "skip_corrupt",
        "--skip-corrupt",
        &[Mode::WithActors, Mode::OneProcess],
        "it applies to recordings (--from-recording)",
    ),
    ("episodes", "--episodes", &[Mode::Offline], "learning from recordings plays no episodes; set --updates"),
    ("until_ema", "--until-ema", &[Mode::Offline], "learning from recordings plays no episodes to average"),
    ("until_mean100", "--until-mean100", &[Mode::Offline], "learning from recordings plays no episodes to average"),
    ("ema_alpha", "--ema-alpha", &[Mode::Offline], "learning from recordings plays no episodes to average"),
    (
        "reinit_after",
        "--reinit-after",
        &[Mode::Offline],
        "the re-initialisation rule watches episodes, and learning from recordings plays none",
    ),
    (
        "reinit_below",
        "--reinit-below",
        &[Mode::Offline],
        "the re-initialisation rule watches episodes, and learning from recordings plays none",
    ),
    ("metrics", "--metrics", &[Mode::Offline], "learning from recordings writes no per-episode metrics"),
    ("tensorboard", "--tensorboard", &[Mode::Offline], "learning from recordings writes no per-episode metrics"),
    (
        "eval_every",
        "--eval-every",
        &[Mode::Offline],
        "learning from recordings evaluates once at the end (--eval-episodes)",
    ),
    ("max_seconds", "--max-seconds", &[Mode::Offline], "learning from recordings runs --updates updates"),
    ("checkpoint_dir", "--checkpoint-dir", &[Mode::Offline], "learning from recordings does not checkpoint"),
    ("checkpoint_every", "--checkpoint-every", &[Mode::Offline], "learning from recordings does not checkpoint"),
    ("checkpoint_keep", "--checkpoint-keep", &[Mode::Offline], "learning from recordings does not checkpoint"),
    (
        "checkpoint_no_replay",
        "--checkpoint-no-replay",
        &[Mode::Offline],
        "learning from recordings does not checkpoint",
    ),
    ("resume", "--resume", &[Mode::Offline], "learning from recordings does not checkpoint"),
    ("actors", "--actors", &[Mode::Offline, Mode::OneProcess], "only a learner of a run (--run ID) has actors"),
    ("epsilon", "--epsilon", &[Mode::Offline], "learning from recordings never acts, and its evaluation is greedy"),
    (
        "epsilon_decay",
        "--epsilon-decay",
        &[Mode::Offline],
        "learning from recordings never acts, and its evaluation is greedy",
    ),
    (
        "epsilon_min",
        "--epsilon-min",
        &[Mode::Offline],
        "learning from recordings never acts, and its evaluation is greedy",
    ),
    (
        "epsilon_decay_start",
        "--epsilon-decay-start",
        &[Mode::Offline],
        "learning from recordings never acts, and its evaluation is greedy",
    ),
    (
        "vdbe_sigma",
        "--vdbe-sigma",
        &[Mode::Offline],
        "learning from recordings never acts, and its evaluation is greedy",
    ),
    ("policy", "--policy", &[Mode::Offline], "learning from recordings never acts, and its evaluation is greedy"),
    ("lr_decay", "--lr-decay", &[Mode::Offline], "α decays per episode, and learning from recordings plays none"),
    (
        "updates_per_step",
        "--updates-per-step",
        &[Mode::Offline],
        "learning from recordings takes no steps; set the number of updates with --updates",
    ),
    (
        "learning_starts",
        "--learning-starts",
        &[Mode::Offline],
        "learning from recordings holds every recorded transition before its first update",
    ),
    (
        "memory_size",
        "--memory-size",
        &[Mode::Offline],
        "learning from recordings holds every recorded transition (the memory is made that large)",
    ),
    (
        "n_envs",
        "--n-envs",
        &[Mode::Offline, Mode::WithActors],
        "with actors a2c and ppo learn from the actors' environments (--actors × --envs)",
    ),
    (
        "envs",
        "--envs",
        &[Mode::Offline, Mode::OneProcess],
        "only a learner of a run (--run ID) has actors with environments",
    ),
    (
        "broadcast_every",
        "--broadcast-every",
        &[Mode::Offline, Mode::OneProcess],
        "only a learner of a run (--run ID) broadcasts weights",
    ),
    ("max_ahead", "--max-ahead", &[Mode::Offline, Mode::OneProcess], "only a learner of a run (--run ID) paces actors"),
    (
        "lockstep",
        "--lockstep",
        &[Mode::Offline, Mode::OneProcess],
        "only a learner of a run (--run ID) has actors to keep in step",
    ),
    (
        "epsilon_ladder",
        "--epsilon-ladder",
        &[Mode::Offline, Mode::OneProcess],
        "only actors act, and only they have environment streams to give each its own ε",
    ),
    (
        "vtrace",
        "--vtrace",
        &[Mode::Offline, Mode::OneProcess],
        "only steps played by actors (with older weights) have a policy lag to correct",
    ),
    (
        "vtrace_rho_bar",
        "--vtrace-rho-bar",
        &[Mode::Offline, Mode::OneProcess],
        "only steps played by actors (with older weights) have a policy lag to correct",
    ),
    (
        "vtrace_c_bar",
        "--vtrace-c-bar",
        &[Mode::Offline, Mode::OneProcess],
        "only steps played by actors (with older weights) have a policy lag to correct",
    ),
    // Actors that never hurt learning
    (
        "pg_clip",
        "--pg-clip",
        &[Mode::OneProcess],
        "only steps played by actors (with older weights) can leave the trust region",
    ),
    (
        "idle_timeout",
        "--idle-timeout",
        &[Mode::Offline, Mode::OneProcess],
        "only a learner of a run (--run ID) waits for actors",
    ),
    (
        "python",
        "--python",
        &[Mode::OneProcess],
        "it serves a gym: env's evaluations, and this process cannot train on a gym: env (--run ID or --from-recording can)",
    ),
    (
        "gym_module",
        "--gym-module",
        &[Mode::OneProcess],
        "it serves a gym: env's evaluations, and this process cannot train on a gym: env (--run ID or --from-recording can)",
    ),
];

/// What serves a `gym:` env's evaluation episodes (`--eval-every`'s, or
/// the one after `--from-recording`), if `evaluates` one: `--python` (else
/// `$RL_PYTHON`, else `python3`) with `--gym-module`; neither flag does
/// anything otherwise (`none` says why).
fn gym_serve(cli: &Cli, evaluates: bool, none: &str) -> anyhow::Result<Option<learner::gym_eval::GymServe>> {
    if !evaluates {
        if let Some(flag) = [(cli.python.is_some(), "--python"), (!cli.gym_module.is_empty(), "--gym-module")]
            .into_iter()
            .find_map(|(given, flag)| given.then_some(flag))
        {
            anyhow::bail!("{flag} does nothing here: it serves a gym: env's evaluation episodes, and {none}");
        }
        return Ok(None);
    }
    Ok(Some(learner::gym_eval::GymServe::find(cli.python.as_deref(), &cli.gym_module)))
}

/// The first flag given on the command line that does nothing in `mode`.
fn refuse_meaningless(matches: &clap::ArgMatches, mode: Mode) -> anyhow::Result<()> {
    let named = match mode {
        Mode::Offline => "with --from-recording",
        Mode::WithActors => "with --run",
        Mode::OneProcess => "in a single-process run (no --run, no --from-recording)",
    };
    match MEANINGLESS.iter().find(|(id, _, modes, _)| modes.contains(&mode) && learner::cli::given(matches, id)) {
        Some((_, flag, _, why)) => anyhow::bail!("{flag} does nothing {named}: {why}"),
        None => Ok(()),
    }
}

fn run(cli: &Cli, matches: &clap::ArgMatches) -> anyhow::Result<()> {
    match &cli.command {
        Some(Command::Inspect { files }) => return inspect(files),
        Some(Command::Export { policy, out }) => {
            if learner::cli::same_file(policy, out) {
                anyhow::bail!("--out {}: is the --policy file, which it would overwrite", out.display());
            }
            let saved = learner::policy_file::SavedPolicy::load(policy)?;
            let bytes = learner::export::to_safetensors(&saved)?;
            // Atomically, as --save: a failed or killed export leaves no half-written file.
            protocol::framed::write_atomic(out, &bytes)
                .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", out.display()))?;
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
    let mode = match (&cli.run, cli.from_recording.is_empty()) {
        (_, false) => Mode::Offline,
        (Some(_), true) => Mode::WithActors,
        (None, true) => Mode::OneProcess,
    };
    refuse_meaningless(matches, mode)?;
    cli.train.checkpoints.refuse_without_dir(matches).map_err(anyhow::Error::msg)?;
    if mode == Mode::Offline {
        let recordings: Vec<(&str, &std::path::Path)> =
            cli.from_recording.iter().map(|p| ("--from-recording", p.as_path())).collect();
        args.check_outputs(&recordings).map_err(anyhow::Error::msg)?;
        let cfg = args.resolve()?;
        let eval_episodes = args.eval_episodes.unwrap_or(100) as usize;
        let none = if cfg.env.is_gym() { "--eval-episodes 0 plays none" } else { "this run's env is not a gym: one" };
        let gym = gym_serve(cli, cfg.env.is_gym() && eval_episodes > 0, none)?;
        let opts = learner::offline::OfflineOptions {
            files: cli.from_recording.clone(),
            updates: cli.updates,
            skip_corrupt: cli.skip_corrupt,
            save: args.save.clone(),
            eval_episodes,
            progress: !args.quiet,
            gym,
        };
        let r = learner::offline::train(&cfg, &opts).map_err(|e| match &e {
            learner::offline::OfflineError::Recording(protocol::recording::RecordingError::WrongEnv {
                found, ..
            }) => {
                anyhow::anyhow!("{e} (give --env {found} to learn from it)")
            }
            _ => e.into(),
        })?;
        for f in &r.files {
            for d in &f.damage {
                eprintln!("learner: {}: {d}", f.path.display());
            }
            if f.rejected.total() > 0 {
                eprintln!("learner: {}: {} transitions rejected", f.path.display(), f.rejected.total());
            }
        }
        let eval = if r.interrupted {
            "not evaluated: stopped by a signal before the last update".to_string()
        } else if r.eval_returns.is_empty() {
            "not evaluated".to_string()
        } else {
            let (mean, std) = rlcore::stats::mean_std(&r.eval_returns);
            format!("greedy return {mean:.1} ± {std:.1} over {} episodes", r.eval_returns.len())
        };
        eprintln!(
            "done: {} from {} recordings: {} transitions, {} updates{} in {:.1} s; {eval}{}",
            cfg.algo,
            r.files.len(),
            r.transitions,
            r.updates,
            if r.interrupted {
                format!(" of the {} asked for", cli.updates.unwrap_or(r.transitions as u64))
            } else {
                String::new()
            },
            r.train_s,
            args.save.as_ref().map(|p| format!("; saved to {}", p.display())).unwrap_or_default()
        );
        return Ok(());
    }
    let mut outputs = args.outputs().map_err(anyhow::Error::msg)?;
    let mut cfg = args.resolve()?;
    let none = if cfg.env.is_gym() { "this run has no --eval-every" } else { "this run's env is not a gym: one" };
    outputs.gym = gym_serve(cli, cfg.env.is_gym() && outputs.eval.is_some(), none)?;
    // A learner of a run: its options follow the configuration as given
    // (A2C's default --envs shares the configured environments out).
    let opts = match &cli.run {
        Some(run) => {
            let idle = std::time::Duration::try_from_secs_f64(cli.idle_timeout)
                .ok()
                .filter(|d| !d.is_zero())
                .ok_or_else(|| anyhow::anyhow!("--idle-timeout must be a positive number of seconds"))?;
            cli.dist.check().map_err(anyhow::Error::msg)?;
            Some(cli.dist.options(run, cli.actors, &cfg, idle))
        }
        None => None,
    };
    if let Some(o) = &opts
        && cfg.algo.is_batched()
    {
        // With actors a rollout holds every actor's environments.
        cfg.n_envs = o.actors.max(1) * o.envs.max(1);
        cfg.validate()?;
    }
    learner::cli::refuse_gym_in_process(&cfg, mode == Mode::OneProcess).map_err(anyhow::Error::msg)?;
    let (checkpointing, resumed) = args.checkpoints.open(&cfg)?;
    let mut progress = args.progress(resumed.as_ref().map(|c| (c.episode, c.env_steps)))?;
    match &opts {
        Some(opts) => {
            learner::distributed::run_with(&cfg, opts, &mut progress, &outputs, checkpointing.as_ref(), resumed)?;
        }
        None => {
            learner::train::run_with(&cfg, &mut progress, &outputs, checkpointing.as_ref(), resumed)?;
        }
    }
    if !args.quiet && !args.summary_only {
        learner::report::saved(&outputs);
    }
    Ok(())
}

/// `learner inspect FILE...`: one block per file.
/// Report every file; one that cannot be read is said on stderr in its
/// place (the others are still reported) and makes the exit fail.
fn inspect(files: &[PathBuf]) -> anyhow::Result<()> {
    let mut unreadable = 0;
    for path in files {
        let loaded = match learner::offline::load(std::slice::from_ref(path), None, true) {
            Ok(loaded) => loaded,
            Err(e) if files.len() == 1 => return Err(e.into()),
            Err(e) => {
                let (what, name) = (e.to_string(), path.display().to_string());
                eprintln!("learner: {}", if what.contains(&name) { what } else { format!("{name}: {what}") });
                unreadable += 1;
                continue;
            }
        };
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
            let mean = if f.episodes == 0 { "none whole".to_string() } else { format!("{:.1}", f.mean_return()) };
            println!(
                "  {} chunks, {} transitions ({} rejected), {} episodes, mean return {mean}",
                f.chunks,
                f.transitions,
                f.rejected.total(),
                f.episodes,
            );
            let envs = f.envs.map_or_else(|| "unknown (first round lost)".to_string(), |k| k.to_string());
            println!(
                "  not counted: {} broken episodes (a step lost, rejected or out of order), {} unfinished at the end; \
                 {} discontinuities; environments: {envs}",
                f.episodes_broken, f.unfinished, f.discontinuities
            );
            if f.rejected.total() > 0 {
                let reasons: Vec<String> = protocol::check::Rejection::ALL
                    .iter()
                    .filter(|&&why| f.rejected.count(why) > 0)
                    .map(|&why| format!("{} {why}", f.rejected.count(why)))
                    .collect();
                println!("  rejected: {}", reasons.join(", "));
            }
            if f.damage.is_empty() {
                println!("  no damage");
            }
            for d in &f.damage {
                println!("  damage: {d}");
            }
        }
    }
    if unreadable > 0 {
        anyhow::bail!("{unreadable} of {} recordings cannot be read", files.len());
    }
    Ok(())
}
