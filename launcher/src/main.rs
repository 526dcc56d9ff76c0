//! `launcher`: starts a training run, drives an environment for other tools,
//! or benchmarks the stages.
//!
//! - `launcher --actors 2 --algo dqn [flags]`: a learner and two actor
//!   processes over shared memory.
//! - `launcher --actors 0 --algo dqn [flags]`: train in this process.
//! - `launcher --actors 2 --env gym:CartPole-v1 --algo dqn`: a learner and two
//!   Python actors (`python -m rl_actor`) stepping Gymnasium environments.
//! - `launcher env --env acrobot-v1`: JSON-lines environment driver.
//! - `launcher --actors 2 --remote-actors 4 --listen tls/0.0.0.0:7447 --tls DIR`: and 4 actors
//!   on other hosts, which join with `launcher join --connect tls/HOST:7447 --tls DIR --actors 4`.
//! - `launcher bench [--quick] [--only stages|end-to-end]`: the benchmark tables.

mod bench;
mod env_driver;
mod experiment;
mod figure;
mod orphans;
mod python;
mod remote;
mod run;
mod status;
mod supervise;

use anyhow::bail;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use learner::cli::TrainArgs;
use learner::env_name::{EnvName, gym_twin};
use rlcore::env::EnvId;
use std::path::PathBuf;

/// Train the report's agents on Acrobot-v1: `launcher --actors 0 --algo dqn`.
///
/// Defaults are Table 1 of the report for the chosen algorithm; every
/// hyperparameter can be set in a TOML file (--config) or by its flag.
#[derive(Parser)]
#[command(name = "launcher", version, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Actor processes; 0 steps the environment and trains in this process, as the report did [default: 0; with --env gym:ID, which only Python actors step, 1].
    #[arg(long)]
    actors: Option<usize>,
    #[command(flatten)]
    dist: learner::cli::RunArgs,
    #[command(flatten)]
    remote: remote::RemoteArgs,
    /// Every actor also writes what it publishes to `DIR/actor-<i>.tdat` (see protocol::recording).
    #[arg(long, value_name = "DIR")]
    record: Option<std::path::PathBuf>,
    /// Times a failed actor, or the learner (from its last checkpoint), is restarted, each after twice the last delay; then an actor is given up on, a learner ends the run.
    #[arg(long, default_value_t = 3)]
    max_restarts: u32,
    /// Seconds before a failed actor's first restart.
    #[arg(long, default_value_t = 1.0)]
    restart_backoff: f64,
    /// Seconds between the launcher's status lines in a run with actors.
    #[arg(long, default_value_t = 5.0)]
    status_every: f64,
    /// Seconds the learner may wait on an actor that could step and sends nothing (a hung environment, a stopped process) before the launcher kills it and restarts it as a failed actor (--max-restarts); 0 never does. An actor on another host is only named. A healthy actor is silent for the time it takes to step one batch: raise this for an environment slower than that.
    #[arg(long, default_value_t = 60.0, value_name = "SECONDS")]
    actor_timeout: f64,
    /// Of the --actors, the last K are Python actors (python -m rl_actor) stepping Gymnasium's twin of the built-in env [default: 0; with --env gym:ID, all of them].
    #[arg(long, value_name = "K")]
    python_actors: Option<usize>,
    /// The Python interpreter of the Python actors [default: $RL_PYTHON, else python3 on PATH].
    #[arg(long, value_name = "PATH")]
    python: Option<PathBuf>,
    /// A Python module to import before gymnasium.make, registering your own environments (repeatable).
    #[arg(long, value_name = "M")]
    gym_module: Vec<String>,
    /// More log output (-v info, -vv debug), passed on to the learner and actors; RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    #[command(flatten)]
    train: TrainArgs,
}

#[derive(Subcommand)]
enum Command {
    /// Run actors on this host for a run on another host (started there with --remote-actors and --listen); everything but the endpoint, credentials and actor count comes from the run.
    Join(remote::JoinArgs),
    /// Serve an environment over JSON lines on stdin/stdout (see launcher/src/env_driver.rs).
    Env {
        /// acrobot-v1, mountaincar-v0 or cartpole-v1.
        #[arg(long, default_value = "acrobot-v1")]
        env: EnvId,
    },
    /// Play a saved policy greedily and print its mean ± std return.
    Eval {
        /// A policy file (`learner --save FILE`).
        #[arg(long, value_name = "FILE")]
        weights: std::path::PathBuf,
        /// The environment [default: the one the policy was trained on]; a built-in's policy also plays on its Gymnasium twin (acrobot-v1 on gym:Acrobot-v1), a gym: one on the same id with other options (gym:Pendulum-v1,action-bins=5,g=12.0).
        #[arg(long)]
        env: Option<EnvName>,
        /// The Python interpreter serving a gym: environment [default: $RL_PYTHON, else python3 on PATH].
        #[arg(long, value_name = "PATH")]
        python: Option<PathBuf>,
        /// A Python module to import before gymnasium.make (repeatable).
        #[arg(long, value_name = "M")]
        gym_module: Vec<String>,
        /// Episodes to play (1 to 1000000).
        #[arg(long, default_value_t = 100, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1_000_000))]
        episodes: usize,
        /// Seed of the start states.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Print one JSON line instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Train every configuration of an experiment file several times and draw mean ± std of the EMA (PNG).
    Experiment {
        /// The experiment file (experiments/*.toml).
        #[arg(long, value_name = "FILE")]
        config: std::path::PathBuf,
        /// Runs per configuration (seeds 1, 2, ...) [default: the file's, else 4].
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        runs: Option<u64>,
        /// Episodes per run [default: the file's, else 1000].
        #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
        episodes: Option<usize>,
        /// Where the metrics and the figure go (default: runs/NAME, NAME the file name without .toml).
        #[arg(long, value_name = "DIR")]
        out: Option<std::path::PathBuf>,
    },
    /// Print how fast each stage runs on this machine, then the wall time and env steps each agent takes to a 100-episode mean of -100 (tuned and Table-1 presets, one process and 2 actors, median of 3 seeds).
    Bench {
        /// Shorter measurements, and only the tuned presets end to end (all in about a minute).
        #[arg(long)]
        quick: bool,
        /// Run one part only.
        #[arg(long, value_enum)]
        only: Option<bench::Part>,
        /// The Python interpreter of the Python-actor rows [default: $RL_PYTHON, else python3 on PATH; rows skipped when it lacks rl_actor].
        #[arg(long, value_name = "PATH")]
        python: Option<PathBuf>,
    },
}

fn main() -> std::process::ExitCode {
    let matches = learner::cli::negative_values(Cli::command()).get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    logging::init(cli.verbose);
    match run(cli, &matches) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("launcher: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}

/// Flags that only a run with actors uses: with `--actors 0` they are an
/// error naming the flag, never ignored.
const ACTOR_FLAGS: &[(&str, &str)] = &[
    ("envs", "--envs"),
    ("broadcast_every", "--broadcast-every"),
    ("max_ahead", "--max-ahead"),
    ("lockstep", "--lockstep"),
    ("record", "--record"),
    ("max_restarts", "--max-restarts"),
    ("restart_backoff", "--restart-backoff"),
    ("status_every", "--status-every"),
    ("actor_timeout", "--actor-timeout"),
    ("python_actors", "--python-actors"),
    ("python", "--python"),
    ("gym_module", "--gym-module"),
    ("epsilon_ladder", "--epsilon-ladder"),
    ("vtrace", "--vtrace"),
    ("vtrace_rho_bar", "--vtrace-rho-bar"),
    ("vtrace_c_bar", "--vtrace-c-bar"),
    // Actors that never hurt learning
    ("pg_clip", "--pg-clip"),
];

/// Flags that a run with actors sets itself: given with `--actors` > 0 (or
/// actors on other hosts) they are an error naming the flag, never
/// overridden silently.
const IN_PROCESS_FLAGS: &[(&str, &str, &str)] = &[(
    "n_envs",
    "--n-envs",
    "with actors a2c and ppo learn from the actors' environments, and the learner sets n_envs = actors × --envs",
)];

fn run(cli: Cli, matches: &clap::ArgMatches) -> anyhow::Result<()> {
    match cli.command {
        Some(Command::Env { env }) => {
            let stdin = std::io::stdin();
            env_driver::run(env, stdin.lock(), std::io::stdout().lock())?;
            Ok(())
        }
        Some(Command::Join(args)) => remote::join(&args, cli.verbose),
        Some(Command::Bench { quick, only, python }) => {
            if let Some(part) = only.filter(|p| python.is_some() && *p != bench::Part::Stages) {
                let name =
                    clap::ValueEnum::to_possible_value(&part).map_or_else(String::new, |v| v.get_name().to_string());
                bail!("--python is the interpreter of the stages part's Python-actor rows; --only {name} has none");
            }
            bench::run(quick, only, python.as_deref())
        }
        Some(Command::Eval { weights, env, python, gym_module, episodes, seed, json }) => {
            let python = python.as_deref();
            eval(&weights, env, python, &gym_module, episodes, seed, json)
        }
        Some(Command::Experiment { config, runs, episodes, out }) => {
            let mut exp = experiment::Experiment::load(&config)?;
            exp.runs = runs.unwrap_or(exp.runs);
            exp.episodes = episodes.unwrap_or(exp.episodes);
            let stem =
                config.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "experiment".into());
            let out = out.unwrap_or_else(|| std::path::Path::new("runs").join(&stem));
            let png = experiment::run(&exp, &out, &stem)?;
            eprintln!("experiment: figure {}", png.display());
            Ok(())
        }
        None => train(&cli, matches),
    }
}

fn train(cli: &Cli, matches: &clap::ArgMatches) -> anyhow::Result<()> {
    let args: &TrainArgs = &cli.train;
    let remote = cli.remote.resolve()?;
    let in_process_flags = |actors: usize| {
        if actors > 0 || remote.is_some() {
            return Ok(());
        }
        if let Some((_, flag)) = ACTOR_FLAGS.iter().find(|(id, _)| learner::cli::given(matches, id)) {
            bail!("{flag} does nothing with --actors 0 (training in this process): only a run with actors uses it");
        }
        args.checkpoints.refuse_without_dir(matches).map_err(anyhow::Error::msg)
    };
    // Named before the configuration's own errors where the count is given.
    if let Some(actors) = cli.actors {
        in_process_flags(actors)?;
    }
    let outputs = args.outputs().map_err(anyhow::Error::msg)?;
    let mut cfg = args.resolve()?;
    // Only Python actors step a `gym:` env, so one of them is its default.
    let actors = cli.actors.unwrap_or(if cfg.env.is_gym() && remote.is_none() { 1 } else { 0 });
    in_process_flags(actors)?;
    if (actors > 0 || remote.is_some())
        && let Some((_, flag, why)) = IN_PROCESS_FLAGS.iter().find(|(id, ..)| learner::cli::given(matches, id))
    {
        bail!("{flag} does nothing with --actors {actors}: {why}");
    }
    learner::cli::refuse_gym_in_process(&cfg, actors == 0).map_err(anyhow::Error::msg)?;
    if cfg.obs_dim.is_some() || cfg.n_actions.is_some() {
        bail!(
            "obs_dim and n_actions in {}: only the launcher sets these keys, from the environment itself; remove them",
            args.config.as_deref().unwrap_or(std::path::Path::new("the config file")).display()
        );
    }
    if actors > 0 || remote.is_some() {
        cli.dist.check().map_err(anyhow::Error::msg)?;
        let all = actors + remote.as_ref().map_or(0, |r| r.count);
        learner::distributed::refuse_a_lone_ladder(&cfg, all * cli.dist.envs(cfg.algo, cfg.n_envs, all))
            .map_err(anyhow::Error::msg)?;
        let Some(status_every) =
            std::time::Duration::try_from_secs_f64(cli.status_every).ok().filter(|d| d.as_secs_f64() >= 0.5)
        else {
            bail!("--status-every must be a number of seconds, at least 0.5 (the learner's status comes every 0.5 s)");
        };
        if args.quiet && learner::cli::given(matches, "status_every") {
            bail!("--status-every does nothing with --quiet, which prints no status lines");
        }
        let record = match &cli.record {
            Some(dir) => {
                protocol::recording::recording_dir(dir)?;
                Some(std::fs::canonicalize(dir)?)
            }
            None => None,
        };
        let Ok(restart_backoff) = std::time::Duration::try_from_secs_f64(cli.restart_backoff) else {
            bail!("--restart-backoff must be a number of seconds ≥ 0");
        };
        let Ok(actor_timeout) = std::time::Duration::try_from_secs_f64(cli.actor_timeout) else {
            bail!("--actor-timeout must be a number of seconds ≥ 0 (0: never)");
        };
        let python = python_actors(cli, actors, &mut cfg)?;
        let mut keep = learner_keep_flags(args)?;
        // The learner evaluates a gym: env through the actors' interpreter.
        if let Some(p) = python.as_ref().filter(|_| cfg.env.is_gym() && outputs.eval.is_some()) {
            keep.extend(["--python".to_string(), p.python.program.display().to_string()]);
            for m in &p.gym_modules {
                keep.extend(["--gym-module".to_string(), m.clone()]);
            }
        }
        let flags = run::RunFlags {
            python,
            checkpoints: &args.checkpoints,
            max_restarts: cli.max_restarts,
            restart_backoff,
            actor_timeout: (!actor_timeout.is_zero()).then_some(actor_timeout),
            record: record.as_deref(),
            actors,
            remote,
            dist: &cli.dist,
            status_every,
            metrics: args.metrics.as_deref(),
            keep,
            quiet: args.quiet,
            verbose: cli.verbose,
        };
        run::run(&cfg, &flags)?;
    } else {
        let (checkpointing, resumed) = args.checkpoints.open(&cfg)?;
        let mut progress = args.progress(resumed.as_ref().map(|c| (c.episode, c.env_steps)))?;
        learner::shutdown::install();
        learner::train::run_with(&cfg, &mut progress, &outputs, checkpointing.as_ref(), resumed)?;
    }
    if !args.quiet {
        learner::report::saved(&outputs);
    }
    Ok(())
}

/// The Python actors of a run with actors, if any: how many
/// (`--python-actors`, all of them for a `gym:` env), their interpreter
/// (checked to import what they need) and modules; for a `gym:` env, its
/// sizes asked from Gymnasium and written into `cfg`.
fn python_actors(cli: &Cli, n: usize, cfg: &mut learner::config::Config) -> anyhow::Result<Option<run::PythonActors>> {
    let env = cfg.env.clone();
    let k = cli.python_actors.unwrap_or(if env.is_gym() { n } else { 0 });
    if k > n {
        bail!("--python-actors {k} is more than --actors {n}");
    }
    if env.is_gym() && k < n {
        bail!(
            "--python-actors {k}: {env} is stepped by Python actors only, so all {n} actors are Python actors (leave --python-actors out)"
        );
    }
    if k == 0 && cli.python.is_some() {
        bail!("--python does nothing: this run has no Python actor (give --python-actors K, or --env gym:<Id>)");
    }
    if !env.is_gym() && !cli.gym_module.is_empty() {
        bail!(
            "--gym-module does nothing with --env {env}: its Python actors step Gymnasium's {}, which no module needs to register",
            env.gym_id()
        );
    }
    if k == 0 {
        return Ok(None);
    }
    let py = python::Python::find(cli.python.as_deref());
    py.check()?;
    if env.is_gym() {
        let d = py.describe(&env, &cli.gym_module)?;
        (cfg.obs_dim, cfg.n_actions) = (Some(d.obs_dim), Some(d.n_actions));
        cfg.validate()?;
        eprintln!("launcher: {env} (Gymnasium's {}): {}", d.gym_id, d.line());
    }
    Ok(Some(run::PythonActors { python: py, count: k, gym_modules: cli.gym_module.clone() }))
}

/// `--save`, `--tensorboard`, `--eval-every`, `--eval-episodes` and
/// `--max-seconds` as the learner of a run with actors takes them (the paths
/// made absolute).
fn learner_keep_flags(args: &TrainArgs) -> anyhow::Result<Vec<String>> {
    let mut flags = Vec::new();
    if let Some(save) = &args.save {
        flags.extend(["--save".to_string(), std::path::absolute(save)?.display().to_string()]);
    }
    if let Some(dir) = &args.tensorboard {
        flags.extend(["--tensorboard".to_string(), std::path::absolute(dir)?.display().to_string()]);
    }
    if let Some(n) = args.eval_every {
        flags.extend(["--eval-every".to_string(), n.to_string()]);
    }
    if let Some(m) = args.eval_episodes {
        flags.extend(["--eval-episodes".to_string(), m.to_string()]);
    }
    if let Some(s) = args.max_seconds {
        flags.extend(["--max-seconds".to_string(), s.to_string()]);
    }
    Ok(flags)
}

/// `launcher eval`: the greedy policy of a saved network, over `episodes`,
/// in this process for a built-in env, through Gymnasium for a `gym:` one.
fn eval(
    weights: &std::path::Path,
    env: Option<EnvName>,
    python: Option<&std::path::Path>,
    gym_modules: &[String],
    episodes: usize,
    seed: u64,
    json: bool,
) -> anyhow::Result<()> {
    let policy = learner::policy_file::SavedPolicy::load(weights)?;
    let trained_on: EnvName = policy
        .env
        .parse()
        .map_err(|_| anyhow::anyhow!("{}: unknown environment '{}'", weights.display(), policy.env))?;
    let env = env.unwrap_or_else(|| trained_on.clone());
    // Where else the policy may play: a built-in's on its Gymnasium twin, a
    // gym: one on the same id with other options (other dynamics, another time
    // limit); what does not fit is then refused by the fit probe.
    let also = match (&trained_on, &env) {
        (EnvName::Builtin(id), EnvName::Gym(_)) => env.gym_id() == gym_twin(*id),
        (EnvName::Gym(_), EnvName::Gym(_)) => env.gym_id() == trained_on.gym_id(),
        _ => false,
    };
    if env != trained_on && !also {
        bail!(
            "{}: a policy for {trained_on}, not {env} (a built-in's policy also plays on its Gymnasium twin: acrobot-v1 on gym:Acrobot-v1, mountaincar-v0 on gym:MountainCar-v0, cartpole-v1 on gym:CartPole-v1; a gym: one on the same id with other options)",
            weights.display()
        );
    }
    if !env.is_gym() {
        if python.is_some() {
            bail!("--python does nothing with --env {env}: it is stepped in this process (--python serves gym: envs)");
        }
        if !gym_modules.is_empty() {
            bail!(
                "--gym-module does nothing with --env {env}: it is stepped in this process (--gym-module is for gym: envs)"
            );
        }
    }
    if episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let net = policy.network()?;
    let returns = match env.builtin() {
        Some(id) => policy.evaluate(&net, id, episodes, seed)?,
        None => {
            let py = python::Python::find(python);
            py.check()?;
            learner::gym_eval::evaluate(&py.serve(gym_modules), &env, &policy, &net, episodes, seed)?
        }
    };
    let (mean, std) = rlcore::stats::mean_std(&returns);
    if json {
        let line = serde_json::json!({
            "weights": weights.display().to_string(), "algo": policy.algo, "env": env.to_string(),
            "episodes": episodes, "seed": seed, "mean": mean, "std": std,
            "min": returns.iter().copied().fold(f64::INFINITY, f64::min),
            "max": returns.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        });
        println!("{line}");
    } else {
        println!(
            "{}: {} on {env}, greedy: return {mean:.1} ± {std:.1} over {episodes} episodes (seed {seed})",
            weights.display(),
            policy.algo
        );
    }
    Ok(())
}
