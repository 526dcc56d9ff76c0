//! Actors on other hosts, the launcher's side (the `bridge` crate does the
//! carrying):
//!
//! - `launcher --actors 2 --remote-actors 4 --listen tls/0.0.0.0:7447 --tls DIR ...`
//!   runs the learner for 6 actor indices, local actors 0 and 1, and a
//!   `bridge home` child (supervised and restarted like an actor) that waits
//!   for remote hosts and gives them indices 2..6;
//! - `launcher join --connect tls/HOST:7447 --tls DIR --actors 4` asks the
//!   learner's bridge for 4 seats (the run id, the indices and the spec come
//!   back), then runs `bridge away` and the 4 actors under the supervisor,
//!   the bridge in the learner's place. When the bridge fails (killed, or the
//!   learner's host silent too long) its actors are stopped and everything of
//!   this host is started again: restarted actors count credit afresh from the
//!   learner's grants, so what was in flight when the bridge died cannot hold
//!   them back. When the run ends, this host's shared memory is removed.
//!
//! `--remote-actors` with `--lockstep` is refused (by the argument parser,
//! naming both flags): the link carries weights as latest values (zenoh's
//! `CongestionControl::Drop`, sent again only when a host joins), so a
//! remote actor could miss a round's weights and a lockstep run could not
//! be the same as a local one.

use crate::run::sibling;
use crate::status::{StallRule, Watch};
use crate::supervise::{self, Child, Plan};
use anyhow::bail;
use bridge::link::{Link, Side};
use bridge::realtime::Realtime;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The flags of a run that takes remote actors.
#[derive(clap::Args, Debug, Clone)]
pub struct RemoteArgs {
    /// Actors on other hosts this run waits for (they join with `launcher join`); the learner's run has --actors + K indices. Not with --lockstep: the link carries only the newest weights, so a round's weights cannot be guaranteed to every remote actor.
    #[arg(long, value_name = "K", conflicts_with = "lockstep")]
    pub remote_actors: Option<usize>,
    /// Where the bridge listens for remote hosts: tls/ADDR:PORT (e.g. tls/0.0.0.0:7447) [needs --remote-actors].
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Option<String>,
    /// Directory with the TLS credentials ca.pem, cert.pem, key.pem (deploy/two-hosts.md) [needs --listen].
    #[arg(long, value_name = "DIR")]
    pub tls: Option<PathBuf>,
    /// Run the bridge's threads that send the weights under SCHED_FIFO at this priority (1-99; needs root, CAP_SYS_NICE or `ulimit -r`): a set reaches remote hosts sooner when the cores are busy [needs --listen].
    #[arg(long, value_name = "PRIO")]
    pub bridge_realtime: Option<u32>,
}

/// A checked `--remote-actors` / `--listen` / `--tls`.
#[derive(Debug, Clone)]
pub struct Remote {
    /// Remote actor indices.
    pub count: usize,
    /// The link.
    pub link: Link,
    /// The bridge's `--realtime`.
    pub realtime: Option<Realtime>,
}

impl RemoteArgs {
    /// The remote side of the run, if any.
    ///
    /// # Errors
    /// One flag without the others, a non-TLS endpoint, or missing credentials.
    pub fn resolve(&self) -> anyhow::Result<Option<Remote>> {
        if self.bridge_realtime.is_some() && self.listen.is_none() {
            bail!("--bridge-realtime does nothing without --remote-actors and --listen (no bridge runs)");
        }
        match (self.remote_actors, &self.listen, &self.tls) {
            (None, None, None) => Ok(None),
            (Some(0), ..) => bail!("--remote-actors must be at least 1"),
            (Some(count), Some(listen), Some(tls)) => Ok(Some(Remote {
                count,
                link: Link::new(Side::Listen(listen.clone()), tls)?,
                realtime: self.bridge_realtime.map(Realtime::new).transpose()?,
            })),
            (Some(_), None, _) => bail!("--remote-actors needs --listen tls/ADDR:PORT for the remote hosts to reach"),
            (Some(_), Some(_), None) => {
                bail!("--listen needs --tls DIR: remote hosts join only with certificates (deploy/two-hosts.md)")
            }
            (None, Some(_), _) => bail!("--listen does nothing without --remote-actors K"),
            (None, None, Some(_)) => bail!("--tls does nothing without --remote-actors and --listen"),
        }
    }
}

impl Remote {
    /// The `bridge home` child for run `id` whose local actors are `0..first`.
    pub fn home_child(&self, id: &str, first: usize, verbose: Option<&str>) -> anyhow::Result<Child> {
        let Side::Listen(listen) = &self.link.side else { bail!("the learner's bridge listens") };
        let mut args = vec!["home".to_string(), "--run".into(), id.into(), "--first".into(), first.to_string()];
        args.extend(["--count".into(), self.count.to_string(), "--listen".into(), listen.clone()]);
        args.extend(["--tls".into(), self.link.tls.display().to_string()]);
        args.extend(
            self.realtime.map(|rt| ["--realtime".to_string(), rt.priority().to_string()]).into_iter().flatten(),
        );
        args.extend(verbose.map(str::to_string));
        Ok(Child::new("bridge", sibling("bridge")?, args))
    }
}

/// `launcher join`'s options.
#[derive(clap::Args, Debug, Clone)]
pub struct JoinArgs {
    /// The learner's host: tls/HOST:PORT (its launcher's --listen).
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: String,
    /// Directory with the TLS credentials ca.pem, cert.pem, key.pem (deploy/two-hosts.md).
    #[arg(long, value_name = "DIR")]
    pub tls: PathBuf,
    /// Actors on this host; their indices, environment, network and seed come from the run.
    #[arg(long)]
    pub actors: usize,
    /// The run to join [default: the one run answering at --connect].
    #[arg(long, value_name = "ID")]
    pub run: Option<String>,
    /// This host's name in the run, unique among its hosts [default: the hostname]; a host that joins again under its name gets its indices back.
    #[arg(long, value_name = "NAME")]
    pub host: Option<String>,
    /// Times this host's bridge (with its actors) or an actor is restarted after a failure, each after twice the last delay.
    #[arg(long, default_value_t = 3)]
    pub max_restarts: u32,
    /// Seconds before the first restart.
    #[arg(long, default_value_t = 1.0)]
    pub restart_backoff: f64,
    /// Seconds to keep trying to join, and of silence from the learner's host before the bridge gives up (and is restarted).
    #[arg(long, default_value_t = 30.0)]
    pub silence: f64,
    /// Seconds the learner may wait on an actor of this host that could step and sends nothing (a hung environment, a stopped process) before this launcher kills it and restarts it (--max-restarts); 0 never does. The bridges carry the learner's waits here.
    #[arg(long, default_value_t = 60.0, value_name = "SECONDS")]
    pub actor_timeout: f64,
    /// Run the bridge's threads that receive the weights under SCHED_FIFO at this priority (1-99; needs root, CAP_SYS_NICE or `ulimit -r`): a set reaches this host's actors sooner when its cores are busy.
    #[arg(long, value_name = "PRIO")]
    pub bridge_realtime: Option<u32>,
}

/// `launcher join`: see the module documentation.
///
/// # Errors
/// Bad flags, the join was refused or timed out, or the bridge failed more
/// than --max-restarts times.
pub fn join(args: &JoinArgs, verbose: u8) -> anyhow::Result<()> {
    if args.actors == 0 {
        bail!("--actors must be at least 1 on a joining host");
    }
    let Ok(backoff) = Duration::try_from_secs_f64(args.restart_backoff) else {
        bail!("--restart-backoff must be a number of seconds ≥ 0");
    };
    let Some(silence) = Duration::try_from_secs_f64(args.silence).ok().filter(|d| !d.is_zero()) else {
        bail!("--silence must be a positive number of seconds");
    };
    let Ok(actor_timeout) = Duration::try_from_secs_f64(args.actor_timeout) else {
        bail!("--actor-timeout must be a number of seconds ≥ 0 (0: never)");
    };
    let actor_timeout = (!actor_timeout.is_zero()).then_some(actor_timeout);
    let link = Link::new(Side::Connect(args.connect.clone()), &args.tls)?;
    args.bridge_realtime.map(Realtime::new).transpose()?;
    let (bridge_bin, actor_bin) = (sibling("bridge")?, sibling("actor")?);
    let host = args.host.clone().unwrap_or_else(bridge::keys::hostname);
    if !bridge::keys::valid_host(&host) {
        bail!("--host {host}: use 1-64 characters of A-Z a-z 0-9 . _ -");
    }
    let opts =
        bridge::away::AwayOptions { run: args.run.clone(), host: host.clone(), actors: args.actors, link, silence };
    let verbose = (verbose > 0).then(|| format!("-{}", "v".repeat(usize::from(verbose))));
    let mut failures = 0u32;
    loop {
        let joined = {
            let session = bridge::away::connect(&opts)?;
            bridge::away::join(&session, &opts)?
        };
        let (first, end) = (joined.first, joined.first + joined.count);
        eprintln!(
            "launcher: joined run {} as host {host}: actors {first}..{end} of {}",
            joined.run, joined.spec.actors
        );
        let mut plan = plan(args, &opts, &joined, (&bridge_bin, &actor_bin), verbose.as_deref(), backoff);
        plan.actor_timeout = actor_timeout;
        // The bridge brings the learner's silence of every actor here.
        let local = joined.first..joined.first + joined.count;
        let rule = actor_timeout.map(|after| StallRule { after, local, name_others: false });
        let (watch, stalls) = Watch::start(&joined.run, usize::from(joined.spec.actors), None, rule);
        let outcome = supervise::run(plan, stalls);
        if let Some(w) = watch {
            w.stop();
        }
        let removed = protocol::ipc::RunSpace::for_run(&joined.run).map(|s| s.remove_leftovers()).unwrap_or(0);
        let outcome = outcome?;
        if outcome.learner_status.success() {
            eprintln!("launcher: run {} ended on this host; {removed} shared-memory segments removed", joined.run);
            return Ok(());
        }
        failures += 1;
        if failures > args.max_restarts {
            bail!(
                "this host's bridge failed {failures} times ({}); giving up (--max-restarts {})",
                outcome.learner_status,
                args.max_restarts
            );
        }
        let delay = backoff * 2u32.saturating_pow(failures - 1);
        eprintln!(
            "launcher: this host's bridge failed ({}); restarting it and its actors in {:.1} s (restart {failures} of at most {})",
            outcome.learner_status,
            delay.as_secs_f64(),
            args.max_restarts
        );
        std::thread::sleep(delay);
    }
}

fn plan(
    args: &JoinArgs,
    opts: &bridge::away::AwayOptions,
    joined: &bridge::away::Joined,
    (bridge_bin, actor_bin): (&Path, &Path),
    verbose: Option<&str>,
    backoff: Duration,
) -> Plan {
    let mut bridge_args = vec!["away".to_string(), "--connect".into(), args.connect.clone()];
    bridge_args.extend([
        "--tls".into(),
        opts.link.tls.display().to_string(),
        "--actors".into(),
        args.actors.to_string(),
    ]);
    bridge_args.extend(["--run".into(), joined.run.clone(), "--host".into(), opts.host.clone()]);
    bridge_args.extend(["--silence".into(), args.silence.to_string()]);
    // Checked by join() before anything started.
    bridge_args.extend(args.bridge_realtime.map(|p| ["--realtime".to_string(), p.to_string()]).into_iter().flatten());
    bridge_args.extend(verbose.map(str::to_string));
    let actors = (joined.first..joined.first + joined.count)
        .map(|i| {
            let mut a = vec!["--run".to_string(), joined.run.clone(), "--index".into(), i.to_string()];
            a.extend(verbose.map(str::to_string));
            Child::new(format!("actor-{i}"), actor_bin, a)
        })
        .collect();
    Plan {
        learner: Child::new("bridge", bridge_bin, bridge_args),
        learner_resume: None,
        actors,
        grace: Duration::from_secs(3),
        max_restarts: args.max_restarts,
        backoff,
        actor_timeout: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    /// The two groups of flags as the launcher's command line flattens them.
    #[derive(Parser, Debug)]
    struct Flags {
        #[command(flatten)]
        remote: RemoteArgs,
        #[command(flatten)]
        dist: learner::cli::RunArgs,
    }

    #[test]
    fn remote_actors_with_lockstep_is_an_error_naming_both_flags() {
        let err = Flags::try_parse_from(["launcher", "--remote-actors", "2", "--lockstep", "8"]).unwrap_err();
        assert_eq!(err.kind(), clap::error::ErrorKind::ArgumentConflict);
        let text = err.to_string();
        assert!(text.contains("--remote-actors") && text.contains("--lockstep"), "{text}");
        // Either alone is fine; the bare --lockstep (its default S) conflicts too.
        assert!(Flags::try_parse_from(["launcher", "--lockstep"]).is_ok());
        let f = Flags::try_parse_from(["launcher", "--remote-actors", "2"]).unwrap();
        assert_eq!((f.remote.remote_actors, f.dist.lockstep), (Some(2), None));
        assert!(Flags::try_parse_from(["launcher", "--lockstep", "--remote-actors", "1"]).is_err());
    }

    #[test]
    fn bridge_realtime_without_a_bridge_or_out_of_range_is_an_error() {
        let resolve = |args: &[&str]| {
            let argv = std::iter::once("launcher").chain(args.iter().copied());
            Flags::try_parse_from(argv).unwrap().remote.resolve().map(|r| r.map(|r| r.count))
        };
        let err = resolve(&["--bridge-realtime", "10"]).unwrap_err().to_string();
        assert!(err.contains("--bridge-realtime does nothing without --remote-actors and --listen"), "{err}");
        let dir = std::env::temp_dir().join(format!("rl-bridge-rt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for f in ["ca.pem", "cert.pem", "key.pem"] {
            std::fs::write(dir.join(f), "").unwrap();
        }
        let tls = dir.display().to_string();
        let with = |p: &'static str| {
            resolve(&["--remote-actors", "1", "--listen", "tls/127.0.0.1:7447", "--tls", &tls, "--bridge-realtime", p])
        };
        let err = with("0").unwrap_err().to_string();
        assert!(err.contains("1-99"), "{err}");
        // Root may (as CI runs); anyone else is told what would allow it.
        match with("10") {
            Ok(count) => assert_eq!(count, Some(1)),
            Err(e) => assert!(e.to_string().contains("LimitRTPRIO=10"), "{e}"),
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
