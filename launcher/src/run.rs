//! `launcher --actors N`: plan a run with a learner and N actor processes,
//! supervise it, and remove its shared memory afterwards.
//!
//! The launcher resolves the configuration once (Table 1, `--config`,
//! flags) and writes it to `<tmp>/rl-run-<id>/config.toml` for the learner
//! (`<tmp>` is the system's temporary directory). An actor is told only who
//! it is (`--run`, `--index`, and `--record`, `-v`): the learner's run spec
//! gives it the environment, network, policy, environments and seed. The
//! binaries are found beside the launcher's own.
//!
//! With Python actors (`--env gym:<Id>`, or `--python-actors K` beside Rust
//! ones), the last K actors are `PY -m rl_actor --run ID --index I
//! [--gym-module M]... [-v]`, supervised and restarted exactly as the Rust
//! ones are.

use crate::status::{StallRule, Watch};
use crate::supervise::{self, Child, Plan};
use anyhow::{Context, bail};
use learner::cli::RunArgs;
use learner::config::Config;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The Python actors of a run.
pub struct PythonActors {
    /// Their interpreter (checked).
    pub python: crate::python::Python,
    /// How many: the last ones of the run's actors.
    pub count: usize,
    /// `--gym-module`s, passed on.
    pub gym_modules: Vec<String>,
}

/// What the command line adds for a run with actors.
pub struct RunFlags<'a> {
    /// The Python actors, if any.
    pub python: Option<PythonActors>,
    /// Actor processes on this host.
    pub actors: usize,
    /// Actors on other hosts, through a bridge (`--remote-actors`, `--listen`).
    pub remote: Option<crate::remote::Remote>,
    /// Where the actors record, if they do.
    pub record: Option<&'a Path>,
    /// Checkpointing of the learner.
    pub checkpoints: &'a learner::cli::CheckpointArgs,
    /// Environments, broadcasts, credit, lockstep.
    pub dist: &'a RunArgs,
    /// Time between status lines.
    pub status_every: Duration,
    /// Restarts allowed per failed actor.
    pub max_restarts: u32,
    /// Delay before an actor's first restart.
    pub restart_backoff: Duration,
    /// Kill and restart a local actor the learner has waited on this long
    /// while it could step (`None`: never).
    pub actor_timeout: Option<Duration>,
    /// The user's metrics file.
    pub metrics: Option<&'a Path>,
    /// The learner's flags for what the run keeps and how long it runs
    /// (`--save`, `--eval-every`, `--eval-episodes`, `--max-seconds`), passed on as they are.
    pub keep: Vec<String>,
    /// No progress lines.
    pub quiet: bool,
    /// `-v` count, passed on.
    pub verbose: u8,
}

/// A run id unique on this machine: `r<pid>-<seconds>`.
fn new_run_id() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    format!("r{}-{}", std::process::id(), secs % 1_000_000)
}

/// Remove what runs whose launcher died (killed, or the machine lost power)
/// left in `/dev/shm` and the temporary directory: their run ids are
/// `r<pid>-<seconds>`, and a run is dead when no launcher has that pid and
/// none of its iceoryx2 nodes is alive. The second condition keeps a run
/// this host joined (`launcher join`): its id names the launcher on the
/// learner's host, which no pid here is, while its bridge and actors run.
/// Returns the runs cleaned.
pub(crate) fn clean_dead_runs() -> Vec<String> {
    let alive = |pid: u32| {
        std::fs::read(format!("/proc/{pid}/cmdline")).is_ok_and(|cmd| {
            String::from_utf8_lossy(&cmd).split('\0').next().is_some_and(|exe| exe.ends_with("launcher"))
        })
    };
    let mut runs: Vec<String> = std::fs::read_dir("/dev/shm")
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let run = name.strip_prefix("rl_")?.split('_').next()?.to_string();
            let pid: u32 = run.strip_prefix('r')?.split('-').next()?.parse().ok()?;
            (pid != std::process::id() && !alive(pid)).then_some(run)
        })
        .collect();
    runs.sort();
    runs.dedup();
    // A run with a live node is in use (joined from another host, or a
    // launcher this check cannot see): left alone.
    runs.retain(|run| {
        protocol::ipc::RunSpace::for_run(run).and_then(|s| s.alive_nodes()).is_ok_and(|nodes| nodes.is_empty())
    });
    for run in &runs {
        if let Ok(space) = protocol::ipc::RunSpace::for_run(run) {
            space.remove_leftovers();
        }
        let _ = std::fs::remove_dir_all(std::env::temp_dir().join(format!("rl-run-{run}")));
    }
    runs
}

/// A binary that sits beside this one.
pub(crate) fn sibling(name: &str) -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().context("cannot find the launcher's own path")?;
    let path = exe.with_file_name(name);
    if !path.is_file() {
        bail!("cannot find the {name} binary at {} (build every binary: cargo build --release)", path.display());
    }
    Ok(path)
}

/// How long a child has to end after the launcher's SIGTERM before SIGKILL.
const GRACE: Duration = Duration::from_secs(3);

/// Seconds past `--actor-timeout` at which the learner gives up on hearing
/// from any actor (`learner --idle-timeout`): time for a hung actor's
/// restart, and its start, to have worked.
const IDLE_AFTER_TIMEOUT_S: f64 = 60.0;

/// Run `cfg` with actors; returns once every process has ended and the
/// run's shared memory is gone.
///
/// # Errors
/// A binary is missing, a process cannot start, or the learner failed.
pub fn run(cfg: &Config, flags: &RunFlags<'_>) -> anyhow::Result<()> {
    let (learner_bin, actor_bin) = (sibling("learner")?, sibling("actor")?);
    // Before anything starts: a learner refused here would be restarted
    // with --resume, which is the very thing the refusal is about.
    flags.checkpoints.refuse_a_used_dir()?;
    let dead = clean_dead_runs();
    if !dead.is_empty() {
        eprintln!("launcher: removed the shared memory of {} dead runs ({})", dead.len(), dead.join(", "));
    }
    let id = new_run_id();
    let dir = std::env::temp_dir().join(format!("rl-run-{id}"));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let config_path = dir.join("config.toml");
    std::fs::write(&config_path, toml::to_string(cfg).context("cannot write the run's configuration")?)
        .with_context(|| format!("cannot write {}", config_path.display()))?;

    let dist = flags.dist;
    let all_actors = flags.actors + flags.remote.as_ref().map_or(0, |r| r.count);
    let envs = dist.envs(cfg.algo, cfg.n_envs, all_actors);
    let mut learner_args = vec![
        "--run".to_string(),
        id.clone(),
        "--actors".into(),
        all_actors.to_string(),
        "--envs".into(),
        envs.to_string(),
        "--config".into(),
        config_path.display().to_string(),
    ];
    // Without lockstep the pacing is the launcher's defaults (or the user's
    // flags); with it, the rounds pace the run and the learner refuses these.
    if dist.lockstep.is_none() {
        learner_args.extend(["--broadcast-every".into(), dist.broadcast_every(cfg.algo).to_string()]);
        learner_args.extend(["--max-ahead".into(), dist.max_ahead(cfg.algo).to_string()]);
    }
    if let Some(m) = flags.metrics {
        learner_args.extend(["--metrics".into(), m.display().to_string()]);
    }
    learner_args.extend(flags.keep.iter().cloned());
    if let Some(s) = dist.lockstep {
        learner_args.extend(["--lockstep".into(), s.to_string()]);
    }
    // The learner's own give-up (nothing from any actor) comes a minute
    // after the launcher would have restarted a hung actor, not before.
    if let Some(t) = flags.actor_timeout {
        learner_args.extend(["--idle-timeout".into(), (t.as_secs_f64() + IDLE_AFTER_TIMEOUT_S).to_string()]);
    }
    learner_args.push(if flags.quiet { "--quiet" } else { "--summary-only" }.into());
    let verbose = (flags.verbose > 0).then(|| format!("-{}", "v".repeat(usize::from(flags.verbose))));
    learner_args.extend(verbose.clone());
    let first_python = flags.actors - flags.python.as_ref().map_or(0, |p| p.count);
    let mut actors: Vec<Child> = (0..flags.actors)
        .map(|i| {
            if let Some(py) = flags.python.as_ref().filter(|_| i >= first_python) {
                let mut args = vec!["-m".to_string(), "rl_actor".into(), "--run".into(), id.clone()];
                args.extend(["--index".into(), i.to_string()]);
                for m in &py.gym_modules {
                    args.extend(["--gym-module".into(), m.clone()]);
                }
                if let Some(dir) = flags.record {
                    args.extend(["--record".into(), dir.display().to_string()]);
                }
                args.extend(verbose.clone());
                let child = Child::new(format!("actor-{i}"), &py.python.program, args);
                return Child { where_signal: Some(learner::gym_eval::PYTHON_WHERE_SIGNAL), ..child };
            }
            let mut args = vec!["--run".to_string(), id.clone(), "--index".into(), i.to_string()];
            if let Some(dir) = flags.record {
                args.extend(["--record".into(), dir.display().to_string()]);
            }
            args.extend(verbose.clone());
            Child::new(format!("actor-{i}"), &actor_bin, args)
        })
        .collect();
    if let Some(remote) = &flags.remote {
        actors.push(remote.home_child(&id, flags.actors, verbose.as_deref())?);
    }
    // Checkpoints: where the user asked, or in the run's directory, so a
    // learner that dies can always be restarted from its last one.
    let ck = &flags.checkpoints;
    let ckpt_dir = ck.checkpoint_dir.clone().unwrap_or_else(|| dir.join("checkpoints"));
    learner_args.extend([
        "--checkpoint-dir".into(),
        ckpt_dir.display().to_string(),
        "--checkpoint-every".into(),
        ck.checkpoint_every.to_string(),
        "--checkpoint-keep".into(),
        ck.checkpoint_keep.to_string(),
    ]);
    if ck.checkpoint_no_replay {
        learner_args.push("--checkpoint-no-replay".into());
    }
    let mut resume_args = learner_args.clone();
    resume_args.push("--resume".into());
    if ck.resume {
        learner_args.push("--resume".into());
    }
    let plan = Plan {
        learner_resume: Some(Child::new("learner", &learner_bin, resume_args)),
        learner: Child::new("learner", learner_bin, learner_args),
        actors,
        grace: GRACE,
        max_restarts: flags.max_restarts,
        backoff: flags.restart_backoff,
        actor_timeout: flags.actor_timeout,
    };
    let mode = match dist.lockstep {
        Some(s) => format!("lockstep rounds of {s} steps per environment"),
        None => format!("each at most {} transitions ahead of the learner", dist.max_ahead(cfg.algo)),
    };
    let n = flags.actors;
    let plural = if n == 1 { "" } else { "s" };
    let kinds = match flags.python.as_ref().map_or(0, |p| p.count) {
        0 => format!("{n} actor{plural}"),
        k if k == n => format!("{k} Python actor{plural}"),
        k => format!("{n} actors ({} Rust, {k} Python)", n - k),
    };
    eprintln!("launcher: run {id}: learner and {kinds} ({envs} environments each, {mode})");
    if let Some(r) = &flags.remote {
        eprintln!(
            "launcher: run {id}: waiting for {} remote actors (indices {}..{all_actors}) at {:?}",
            r.count, flags.actors, r.link.side
        );
    }
    tracing::info!(run = %id, config = %config_path.display(), "starting the learner and actors");
    let rule = flags.actor_timeout.map(|after| StallRule { after, local: 0..flags.actors, name_others: true });
    let (watch, stalls) = Watch::start(&id, all_actors, (!flags.quiet).then_some(flags.status_every), rule);
    let outcome = supervise::run(plan, stalls);
    if let Some(w) = watch {
        w.stop();
    }
    let space = protocol::ipc::RunSpace::for_run(&id)?;
    let removed = space.remove_leftovers();
    let _ = std::fs::remove_dir_all(&dir);
    let outcome = outcome?;
    // Killed by a signal at the end is how the launcher stops actors; a
    // signal before that (an actor given up on) is a failure.
    let failed_actors: Vec<_> = outcome
        .actor_statuses
        .iter()
        .zip(&outcome.given_up)
        .filter(|((_, s), given_up)| **given_up || s.is_none_or(|s| !s.success() && s.code().is_some()))
        .collect();
    let restarts: u32 = outcome.restarts.iter().sum();
    eprintln!(
        "launcher: run {id} ended: learner {} ({} restarts); {} of {} actors ended with an error; {restarts} actor restarts; {removed} shared-memory segments removed",
        outcome.learner_status,
        outcome.learner_restarts,
        failed_actors.len(),
        outcome.actor_statuses.len()
    );
    if outcome.learner_killed {
        bail!(
            "the learner did not end within {} s of the launcher's SIGTERM and was killed: its summary, final \
             checkpoint and --save were not written",
            GRACE.as_secs_f64()
        );
    }
    if !outcome.learner_status.success() {
        bail!("the learner failed ({})", outcome.learner_status);
    }
    if outcome.no_actors_left {
        bail!(
            "every actor failed beyond --max-restarts, so the learner was stopped (its summary, final checkpoint and \
             --save were written)"
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clean_dead_runs_keeps_a_run_with_a_live_node_and_removes_it_once_dead() {
        // Pid 1 is no launcher, as on a host that joined a run: the id names
        // the launcher on the learner's host.
        let run = format!("r1-{}", std::process::id());
        let space = protocol::ipc::RunSpace::for_run(&run).unwrap();
        let node = space.node("bridge-away").unwrap();
        let _spec = space.spec(&node, 1).unwrap();
        assert!(!space.segments().is_empty(), "the run made nothing in /dev/shm");
        assert!(!clean_dead_runs().contains(&run), "a run with a live node was cleaned");
        assert!(!space.segments().is_empty(), "a run with a live node lost its shared memory");
        drop(_spec);
        drop(node);
        assert!(clean_dead_runs().contains(&run), "a run without live nodes was kept");
        assert!(space.segments().is_empty(), "{:?}", space.segments());
    }
}
