//! Supervision of a distributed run: one learner process and its actor processes.
//!
//! [`run`] starts the learner first, then every actor, each with stdin closed,
//! stdout shared with the launcher and stderr piped back: every stderr line is
//! forwarded to the launcher's stderr as `[name] line`, and the last
//! [`TAIL_LINES`](running::TAIL_LINES) lines of each child are kept so that a failure can be shown
//! with its cause. Each child is put in a process group of its own, so a
//! Ctrl-C at the terminal reaches only the launcher, which then stops the
//! children in the order below; the signals the launcher sends go to the
//! child's whole group, so whatever a child started itself is stopped with it.
//!
//! While the learner runs, an actor that exits is reaped; if it failed (a
//! non-zero exit, or killed by a signal), it is reported with the tail of
//! its stderr and restarted after `backoff`, doubling with each restart of
//! that actor, up to `max_restarts` times; then the run goes on without it,
//! with a message saying so. The restarted actor reconnects to the running
//! learner by itself (same run, same index). Once every actor has been given
//! up on, nothing is left to feed the learner, so it is stopped as on SIGINT
//! below (rather than left waiting for its idle timeout), and the outcome
//! says so ([`Outcome::no_actors_left`]).
//!
//! A hung actor — one the learner has waited on for `actor_timeout` while
//! it could step ([`Stall`]s from the run's watch, [`crate::status`]) — is
//! killed (SIGKILL to its group: a stopped or stuck process ends too) with a
//! message saying why, and is then a failed actor like any other: reported,
//! restarted with backoff, given up on after `max_restarts`. A stall of an
//! actor that has run for less than `actor_timeout` since its (re)start is
//! ignored: the learner's clock for it counts from before the restart. An
//! actor with a [`Child::where_signal`] gets it first, and the SIGKILL
//! [`WHERE_WAIT`] later, so the tail of its stderr in the report says where
//! it hung.
//!
//! Shutdown, which ends every run:
//! - when the learner exits, every actor still running gets SIGTERM, then
//!   `grace` to exit, then SIGKILL; after a learner that succeeded (and so
//!   told its actors to stop) they first get `grace` to exit on their own;
//! - on SIGINT (Ctrl-C) or SIGTERM to the launcher, the learner is stopped
//!   first the same way (SIGTERM, `grace`, SIGKILL), so it can finish its
//!   metrics file, and only then the actors. A second SIGINT or SIGTERM during
//!   a grace period cuts it short: what is still running is killed at once.
//!
//! Every child is reaped before [`run`] returns. A learner that failed (a
//! non-zero exit or a signal) is reported with the tail of its stderr.

use std::io::{self, Write};
use std::path::PathBuf;
use std::process::ExitStatus;
use std::sync::Arc;
use std::time::Duration;

use crate::status::Stall;
use anyhow::Context;
use learner::gym_eval::WHERE_WAIT;
use running::{Running, first_exit, wait_all};
use tokio::signal::unix::{Signal, SignalKind, signal};
use tokio::sync::mpsc::UnboundedReceiver;
use tokio::time::Instant;

mod running;

/// How long to wait, after a child has exited, for the rest of its stderr to
/// arrive (longer only if something the child started still holds the pipe).
const DRAIN: Duration = Duration::from_millis(500);

/// A process to start: `program` with `args`, called `name` in the output.
#[derive(Debug, Clone)]
pub struct Child {
    pub name: String,
    pub program: PathBuf,
    pub args: Vec<String>,
    /// A signal on which it prints where it is (its stack) to stderr: sent
    /// [`WHERE_WAIT`] before it is killed as hung, so that the failure
    /// report shows where it hung (a Python actor's `faulthandler`).
    pub where_signal: Option<libc::c_int>,
}

impl Child {
    /// `program` with `args`, called `name`, with no [`Child::where_signal`].
    pub fn new(name: impl Into<String>, program: impl Into<PathBuf>, args: Vec<String>) -> Self {
        Child { name: name.into(), program: program.into(), args, where_signal: None }
    }
}

/// What [`run`] starts and how long it lets each child take to stop.
#[derive(Debug, Clone)]
pub struct Plan {
    pub learner: Child,
    pub actors: Vec<Child>,
    /// Time given to a child between SIGTERM and SIGKILL.
    pub grace: Duration,
    /// Restarts allowed per actor, and for the learner.
    pub max_restarts: u32,
    /// How to restart a learner that failed: from its last checkpoint
    /// (`None`: a failed learner ends the run).
    pub learner_resume: Option<Child>,
    /// Delay before an actor's first restart (doubled for each further one).
    pub backoff: Duration,
    /// Kill (then restart) an actor the learner has waited on this long
    /// while it could step (`None`: never).
    pub actor_timeout: Option<Duration>,
}

/// How every child ended.
#[derive(Debug)]
pub struct Outcome {
    pub learner_status: ExitStatus,
    /// In the order of [`Plan::actors`]; `None` if the status could not be
    /// read (the OS error was printed).
    pub actor_statuses: Vec<(String, Option<ExitStatus>)>,
    /// Restarts, per actor, in the same order.
    pub restarts: Vec<u32>,
    /// Actors given up on (failed beyond `max_restarts`; a hung one's last
    /// status is the launcher's SIGKILL), in the same order.
    pub given_up: Vec<bool>,
    /// Restarts of the learner.
    pub learner_restarts: u32,
    /// The learner was killed by the launcher itself: it did not end within
    /// the grace after SIGTERM (so it wrote no summary).
    pub learner_killed: bool,
    /// Every actor failed beyond `max_restarts`, and the learner was stopped
    /// for it.
    pub no_actors_left: bool,
}

/// Runs `plan` to the end (see the module documentation) on a current-thread
/// tokio runtime of its own, blocking the calling thread.
///
/// Errors if the runtime cannot be built, if a child cannot be started (the
/// children already started are stopped first), or if the learner's exit
/// status cannot be read.
pub fn run(plan: Plan, stalls: Option<UnboundedReceiver<Stall>>) -> anyhow::Result<Outcome> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("cannot build the tokio runtime that supervises the run")?;
    runtime.block_on(async {
        let sink = stderr_sink();
        let stop = StopRequests::from_signals(&sink);
        supervise(plan, stop, stalls, sink).await
    })
}

/// Where forwarded lines and the launcher's own messages go.
type Sink = Arc<dyn Fn(&str) + Send + Sync>;

fn stderr_sink() -> Sink {
    Arc::new(|text: &str| {
        // Nothing useful can be done if the launcher's own stderr is gone.
        let _ = writeln!(io::stderr().lock(), "{text}");
    })
}

/// SIGTERM to every running child, up to `grace` (or the next stop request)
/// for them to exit, SIGKILL to the rest, then reaps all of them.
async fn stop(children: &mut [Running], grace: Duration, stop: &mut StopRequests, sink: &Sink) {
    for child in children.iter().filter(|child| child.is_running()) {
        child.signal(libc::SIGTERM, sink);
    }
    tokio::select! {
        () = wait_all(children, sink) => {}
        () = tokio::time::sleep(grace) => {}
        why = stop.next() => sink(&format!("launcher: {why} again; killing what is still running")),
    }
    for child in children.iter_mut().filter(|child| child.is_running()) {
        child.signal(libc::SIGKILL, sink);
        child.killed = true;
        // In case the signal above could not be sent; an error here means
        // the child is already gone, which wait_all will confirm.
        let _ = child.process.start_kill();
    }
    wait_all(children, sink).await;
    let deadline = Instant::now() + DRAIN;
    for child in children.iter_mut() {
        child.drain(deadline).await;
    }
}

/// The launcher's own SIGINT and SIGTERM, and in tests a stop at a set time.
struct StopRequests {
    interrupt: Option<Signal>,
    terminate: Option<Signal>,
    at: Option<Instant>,
}

impl StopRequests {
    /// Installs the handlers (before any child starts, so no request is lost);
    /// a signal whose handler cannot be installed is reported and ignored.
    fn from_signals(sink: &Sink) -> Self {
        let install = |kind: SignalKind, name: &str| match signal(kind) {
            Ok(signal) => Some(signal),
            Err(e) => {
                sink(&format!("launcher: cannot handle {name}, it will not stop the run in order: {e}"));
                None
            }
        };
        Self {
            interrupt: install(SignalKind::interrupt(), "SIGINT"),
            terminate: install(SignalKind::terminate(), "SIGTERM"),
            at: None,
        }
    }

    /// Resolves at the next request, with its name.
    async fn next(&mut self) -> &'static str {
        tokio::select! {
            () = next_signal(&mut self.interrupt) => "SIGINT",
            () = next_signal(&mut self.terminate) => "SIGTERM",
            () = at(&mut self.at) => "stop request",
        }
    }
}

async fn next_signal(signal: &mut Option<Signal>) {
    if let Some(s) = signal.as_mut()
        && s.recv().await.is_some()
    {
        return;
    }
    // No handler, or no more signals can arrive on it.
    *signal = None;
    std::future::pending().await
}

async fn at(when: &mut Option<Instant>) {
    match *when {
        Some(instant) => {
            tokio::time::sleep_until(instant).await;
            *when = None;
        }
        None => std::future::pending().await,
    }
}

async fn supervise(
    plan: Plan,
    mut requests: StopRequests,
    mut stalls: Option<UnboundedReceiver<Stall>>,
    sink: Sink,
) -> anyhow::Result<Outcome> {
    let mut learner = [Running::spawn(&plan.learner, &sink)?];
    let mut actors = Vec::with_capacity(plan.actors.len());
    for actor in &plan.actors {
        match Running::spawn(actor, &sink) {
            Ok(running) => actors.push(running),
            Err(e) => {
                stop(&mut learner, plan.grace, &mut requests, &sink).await;
                stop(&mut actors, plan.grace, &mut requests, &sink).await;
                return Err(e);
            }
        }
    }

    let mut restarts = vec![0u32; actors.len()];
    let mut pending: Vec<Option<Instant>> = vec![None; actors.len()];
    let mut kill_at: Vec<Option<Instant>> = vec![None; actors.len()];
    let mut learner_restarts = 0u32;
    let mut given_up = vec![false; actors.len()];
    let mut no_actors_left = false;
    let learner_exited = loop {
        tokio::select! {
            waited = learner[0].process.wait() => {
                learner[0].record(waited, &sink);
                learner[0].drain(Instant::now() + DRAIN).await;
                let failed = learner[0].status().is_none_or(|status| !status.success());
                let Some(resume) = plan.learner_resume.as_ref().filter(|_| failed && learner_restarts < plan.max_restarts) else {
                    break true;
                };
                if let Some(status) = learner[0].status() {
                    sink(&learner[0].failure_report("learner", &status));
                }
                let delay = plan.backoff * 2u32.saturating_pow(learner_restarts);
                learner_restarts += 1;
                sink(&format!(
                    "launcher: restarting the learner from its last checkpoint in {:.1} s (restart {learner_restarts} of at most {}); the actors keep running",
                    delay.as_secs_f64(), plan.max_restarts
                ));
                tokio::select! {
                    () = tokio::time::sleep(delay) => {}
                    why = requests.next() => {
                        sink(&format!("launcher: {why}; stopping the actors"));
                        break true;
                    }
                }
                learner[0] = Running::spawn(resume, &sink)?;
            }
            (i, waited) = first_exit(&mut actors) => {
                kill_at[i] = None;
                let actor = &mut actors[i];
                actor.record(waited, &sink);
                actor.drain(Instant::now() + DRAIN).await;
                if let Some(status) = actor.status().filter(|status| !status.success()) {
                    sink(&actor.failure_report("actor", &status));
                    if restarts[i] < plan.max_restarts {
                        let delay = plan.backoff * 2u32.saturating_pow(restarts[i]);
                        sink(&format!(
                            "launcher: restarting {} in {:.1} s (restart {} of at most {})",
                            actor.name, delay.as_secs_f64(), restarts[i] + 1, plan.max_restarts
                        ));
                        pending[i] = Some(Instant::now() + delay);
                    } else {
                        given_up[i] = true;
                        if given_up.iter().all(|&g| g) {
                            sink(&format!(
                                "launcher: {} failed after {} restarts; giving up on it (--max-restarts {}); no actor is left, so the learner is stopped",
                                actor.name, restarts[i], plan.max_restarts
                            ));
                            no_actors_left = true;
                            break false;
                        }
                        sink(&format!(
                            "launcher: {} failed after {} restarts; giving up on it (--max-restarts {}), the run goes on without it",
                            actor.name, restarts[i], plan.max_restarts
                        ));
                    }
                }
            }
            stall = next_stall(&mut stalls) => {
                if let (Some(after), Some(actor)) = (plan.actor_timeout, actors.get_mut(stall.actor))
                    && actor.is_running()
                    && !actor.killed
                    && actor.started.elapsed() >= after
                {
                    sink(&format!(
                        "launcher: {} has sent nothing for {:.1} s while it could step (a hung environment, or a stopped \
                         process; a slow one needs a larger --actor-timeout than {:.1} s); killing it",
                        actor.name, stall.silent.as_secs_f64(), after.as_secs_f64()
                    ));
                    actor.killed = true;
                    match plan.actors[stall.actor].where_signal {
                        Some(sig) => {
                            actor.signal_alone(sig, &sink);
                            kill_at[stall.actor] = Some(Instant::now() + WHERE_WAIT);
                        }
                        None => actor.signal(libc::SIGKILL, &sink),
                    }
                }
            }
            i = next_due(&kill_at) => {
                kill_at[i] = None;
                if actors[i].is_running() {
                    actors[i].signal(libc::SIGKILL, &sink);
                }
            }
            i = next_due(&pending) => {
                pending[i] = None;
                restarts[i] += 1;
                match Running::spawn(&plan.actors[i], &sink) {
                    Ok(running) => actors[i] = running,
                    Err(e) => sink(&format!("launcher: {e:#}")),
                }
            }
            why = requests.next() => {
                sink(&format!("launcher: {why}; stopping the learner, then the actors"));
                break false;
            }
        }
    };
    if !learner_exited {
        stop(&mut learner, plan.grace, &mut requests, &sink).await;
    }
    let [learner] = learner;
    if let Some(status) = learner.status().filter(|status| !status.success()) {
        sink(&learner.failure_report("learner", &status));
    }
    if learner.status().is_some_and(|status| status.success()) {
        // A learner that finished told its actors to stop: let them finish
        // (and report) on their own before any signal.
        tokio::select! {
            () = wait_all(&mut actors, &sink) => {}
            () = tokio::time::sleep(plan.grace) => {}
            why = requests.next() => sink(&format!("launcher: {why}; stopping the actors")),
        }
    }
    stop(&mut actors, plan.grace, &mut requests, &sink).await;

    let learner_status = learner.status().with_context(|| format!("the exit status of {} is unknown", learner.name))?;
    Ok(Outcome {
        learner_status,
        actor_statuses: actors.iter().map(|actor| (actor.name.clone(), actor.status())).collect(),
        restarts,
        given_up,
        learner_restarts,
        learner_killed: learner.killed,
        no_actors_left,
    })
}

/// The next stall from the run's watch; never if there is no watch or it
/// has ended.
async fn next_stall(stalls: &mut Option<UnboundedReceiver<Stall>>) -> Stall {
    if let Some(rx) = stalls.as_mut()
        && let Some(stall) = rx.recv().await
    {
        return stall;
    }
    *stalls = None;
    std::future::pending().await
}

/// Resolves when the earliest of `pending` (a restart or a kill, per actor)
/// is due, with its actor's index; never if none is pending.
async fn next_due(pending: &[Option<Instant>]) -> usize {
    let due = pending.iter().enumerate().filter_map(|(i, at)| at.map(|at| (i, at))).min_by_key(|&(_, at)| at);
    match due {
        Some((i, at)) => {
            tokio::time::sleep_until(at).await;
            i
        }
        None => std::future::pending().await,
    }
}

#[cfg(test)]
mod tests {
    use std::os::unix::process::ExitStatusExt;
    use std::sync::Mutex;
    use std::time::Instant as StdInstant;

    use super::*;

    /// A plan of `learner` and `actors`: a grace of 0.3 s, no restarts, no
    /// watch on hung actors.
    fn plan(learner: Child, actors: Vec<Child>) -> Plan {
        let grace = Duration::from_millis(300);
        Plan {
            learner,
            actors,
            grace,
            max_restarts: 0,
            learner_resume: None,
            backoff: Duration::ZERO,
            actor_timeout: None,
        }
    }

    fn sh(name: &str, script: &str) -> Child {
        Child::new(name, "/bin/sh", vec!["-c".into(), script.into()])
    }

    /// A sink that keeps everything, and the list it fills.
    fn capture() -> (Sink, Arc<Mutex<Vec<String>>>) {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let kept = seen.clone();
        (Arc::new(move |text: &str| kept.lock().unwrap().push(text.to_owned())), seen)
    }

    fn supervise_now(plan: Plan, stop_after: Option<Duration>) -> (anyhow::Result<Outcome>, Vec<String>) {
        supervise_with_stalls(plan, stop_after, None)
    }

    fn supervise_with_stalls(
        plan: Plan,
        stop_after: Option<Duration>,
        stalls: Option<UnboundedReceiver<Stall>>,
    ) -> (anyhow::Result<Outcome>, Vec<String>) {
        let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
        let (sink, seen) = capture();
        let result = runtime.block_on(async {
            let requests =
                StopRequests { interrupt: None, terminate: None, at: stop_after.map(|after| Instant::now() + after) };
            supervise(plan, requests, stalls, sink).await
        });
        let seen = seen.lock().unwrap().clone();
        (result, seen)
    }

    #[test]
    fn learner_exit_stops_a_long_running_actor_within_the_grace() {
        let plan = plan(
            sh("learner", "sleep 0.2"),
            vec![sh("sleeper", "exec sleep 30"), sh("stubborn", "trap '' TERM; sleep 30")],
        );
        let started = StdInstant::now();
        let (result, _) = supervise_now(plan, None);
        let outcome = result.unwrap();
        assert!(started.elapsed() < Duration::from_secs(3), "took {:?}", started.elapsed());
        assert!(outcome.learner_status.success());
        let [(sleeper, sleeper_status), (stubborn, stubborn_status)] = &outcome.actor_statuses[..] else {
            panic!("{:?}", outcome.actor_statuses);
        };
        assert_eq!((sleeper.as_str(), stubborn.as_str()), ("sleeper", "stubborn"));
        // The first one dies of SIGTERM, the one that ignores it of SIGKILL.
        assert_eq!(sleeper_status.unwrap().signal(), Some(libc::SIGTERM));
        assert_eq!(stubborn_status.unwrap().signal(), Some(libc::SIGKILL));
    }

    #[test]
    fn a_failing_actor_is_reported_and_the_learner_runs_to_completion() {
        let plan = plan(
            sh("learner", "sleep 0.3; echo learner-done >&2"),
            vec![sh("bad", "echo hi >&2; echo boom >&2; exit 3"), sh("good", "exit 0")],
        );
        let (result, seen) = supervise_now(plan, None);
        let outcome = result.unwrap();
        assert!(outcome.learner_status.success());
        assert_eq!(outcome.actor_statuses[0].1.unwrap().code(), Some(3));
        assert!(outcome.actor_statuses[1].1.unwrap().success());
        let report = seen
            .iter()
            .position(|text| {
                text == "launcher: actor bad exited with exit status: 3; last lines of its stderr:\n    hi\n    boom"
            })
            .unwrap_or_else(|| panic!("{seen:#?}"));
        let done = seen.iter().position(|text| text == "[learner] learner-done").unwrap();
        assert!(report < done, "{seen:#?}");
        assert!(seen.iter().any(|text| text == "[bad] boom"));
        assert!(!seen.iter().any(|text| text.contains("actor good")), "{seen:#?}");
    }

    #[test]
    fn a_hung_actor_is_killed_and_restarted_but_not_right_after_its_restart() {
        // The watch reports the actor stalled at 0.6 s (it has run 0.6 s,
        // more than the 0.4-s timeout: killed, restarted 0.1 s later), at
        // 0.8 s (restarted at most 0.1 s before: ignored) and at 2.5 s
        // (killed again). A stall of an actor that is not there is ignored.
        let plan = Plan {
            max_restarts: 3,
            backoff: Duration::from_millis(100),
            actor_timeout: Some(Duration::from_millis(400)),
            ..plan(sh("learner", "sleep 4"), vec![sh("hung", "echo up >&2; exec sleep 30")])
        };
        let (to, from) = tokio::sync::mpsc::unbounded_channel();
        let watch = std::thread::spawn(move || {
            let t0 = StdInstant::now();
            for (at_ms, actor) in [(600, 0), (800, 0), (900, 5), (2_500, 0)] {
                std::thread::sleep((t0 + Duration::from_millis(at_ms)).saturating_duration_since(StdInstant::now()));
                to.send(Stall { actor, silent: Duration::from_millis(at_ms) }).unwrap();
            }
            // Dropping the sender ends the watch; the supervisor goes on.
        });
        let (result, seen) = supervise_with_stalls(plan, None, Some(from));
        watch.join().unwrap();
        let outcome = result.unwrap();
        assert!(outcome.learner_status.success(), "{seen:#?}");
        assert_eq!(outcome.restarts, [2], "{seen:#?}");
        assert_eq!(seen.iter().filter(|t| *t == "[hung] up").count(), 3, "{seen:#?}");
        let kills: Vec<_> = seen.iter().filter(|t| t.contains("has sent nothing")).collect();
        assert_eq!(kills.len(), 2, "{seen:#?}");
        assert!(kills[0].starts_with("launcher: hung has sent nothing for 0.6 s while it could step"), "{kills:?}");
        assert!(kills[0].ends_with("a larger --actor-timeout than 0.4 s); killing it"), "{kills:?}");
        assert!(kills[1].starts_with("launcher: hung has sent nothing for 2.5 s"), "{kills:?}");
        assert!(seen.iter().any(|t| t == "launcher: restarting hung in 0.2 s (restart 2 of at most 3)"), "{seen:#?}");
        assert_eq!(outcome.actor_statuses[0].1.unwrap().signal(), Some(libc::SIGTERM), "ended with the run");
    }

    #[test]
    fn a_hung_child_with_a_where_signal_says_where_before_it_is_killed() {
        let plan = Plan {
            actor_timeout: Some(Duration::from_millis(200)),
            ..plan(
                sh("learner", "sleep 2"),
                vec![Child {
                    where_signal: Some(libc::SIGUSR1),
                    ..sh("stuck", "trap 'echo here: in the loop >&2' USR1; while :; do sleep 0.05; done")
                }],
            )
        };
        let (to, from) = tokio::sync::mpsc::unbounded_channel();
        let watch = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(400));
            to.send(Stall { actor: 0, silent: Duration::from_secs(1) }).unwrap();
        });
        let started = StdInstant::now();
        let (result, seen) = supervise_with_stalls(plan, None, Some(from));
        watch.join().unwrap();
        let outcome = result.unwrap();
        // Killed WHERE_WAIT after its signal, which it answered.
        assert_eq!(outcome.actor_statuses[0].1.unwrap().signal(), Some(libc::SIGKILL), "{seen:#?}");
        let report = seen.iter().find(|t| t.starts_with("launcher: actor stuck exited with signal: 9")).unwrap();
        assert!(report.ends_with("last lines of its stderr:\n    here: in the loop"), "{report}");
        // Its only life given up on: the learner is stopped, well before its 2 s.
        assert!(outcome.no_actors_left && started.elapsed() < Duration::from_secs(2), "{seen:#?}");
    }

    #[test]
    fn a_failing_actor_is_restarted_with_backoff_until_the_limit() {
        // The actor fails at once, every time; the learner outlives 2 restarts
        // (after 0.1 s, then 0.2 s) but not a third.
        let plan = Plan {
            max_restarts: 2,
            backoff: Duration::from_millis(100),
            ..plan(sh("learner", "sleep 1.2"), vec![sh("flaky", "echo up >&2; exit 4"), sh("steady", "exec sleep 30")])
        };
        let started = StdInstant::now();
        let (result, seen) = supervise_now(plan, None);
        let outcome = result.unwrap();
        assert!(outcome.learner_status.success());
        assert_eq!(outcome.restarts, [2, 0]);
        assert!(!outcome.no_actors_left);
        assert_eq!(seen.iter().filter(|t| *t == "[flaky] up").count(), 3, "{seen:#?}");
        assert!(seen.iter().any(|t| t == "launcher: restarting flaky in 0.1 s (restart 1 of at most 2)"), "{seen:#?}");
        assert!(seen.iter().any(|t| t == "launcher: restarting flaky in 0.2 s (restart 2 of at most 2)"), "{seen:#?}");
        assert!(seen.iter().any(|t| t.starts_with("launcher: flaky failed after 2 restarts; giving up")), "{seen:#?}");
        assert!(started.elapsed() >= Duration::from_millis(1200));
    }

    #[test]
    fn once_every_actor_is_given_up_on_the_learner_is_stopped() {
        // Both actors fail at once; the learner would wait 30 s for them.
        let plan = Plan {
            grace: Duration::from_secs(2),
            max_restarts: 1,
            backoff: Duration::from_millis(50),
            ..plan(
                sh("learner", "trap 'echo stopped >&2; exit 0' TERM; sleep 30 & wait"),
                vec![sh("a", "exit 4"), sh("b", "sleep 0.2; exit 5")],
            )
        };
        let started = StdInstant::now();
        let (result, seen) = supervise_now(plan, None);
        let outcome = result.unwrap();
        assert!(started.elapsed() < Duration::from_secs(10), "took {:?}", started.elapsed());
        assert!(outcome.no_actors_left && outcome.learner_status.success(), "{seen:#?}");
        assert_eq!(outcome.restarts, [1, 1]);
        assert!(seen.iter().any(|t| t.ends_with("no actor is left, so the learner is stopped")), "{seen:#?}");
        assert!(seen.iter().any(|t| t == "[learner] stopped"), "stopped with SIGTERM, as on Ctrl-C: {seen:#?}");
    }

    #[test]
    fn a_failed_learner_is_restarted_with_its_resume_command_while_the_actors_run() {
        let plan = Plan {
            max_restarts: 2,
            learner_resume: Some(sh("learner", "echo resumed >&2; sleep 0.2")),
            backoff: Duration::from_millis(50),
            ..plan(
                sh("learner", "echo crashing >&2; kill -9 $$"),
                vec![sh("actor", "trap 'exit 0' TERM; sleep 30 & wait")],
            )
        };
        let (result, seen) = supervise_now(plan, None);
        let outcome = result.unwrap();
        assert!(outcome.learner_status.success(), "{seen:#?}");
        assert_eq!(outcome.learner_restarts, 1);
        assert!(
            seen.iter().any(|t| t.starts_with("launcher: restarting the learner from its last checkpoint in 0.1 s"))
        );
        assert!(seen.iter().any(|t| t == "[learner] resumed"), "{seen:#?}");
        // The actor was never restarted: it ran through and was stopped at the end.
        assert_eq!(outcome.restarts, [0]);
    }

    #[test]
    fn a_failed_learner_is_reported_and_the_actors_stopped() {
        let plan = plan(sh("learner", "echo diverged >&2; sleep 0.1; exit 7"), vec![sh("sleeper", "exec sleep 30")]);
        let (result, seen) = supervise_now(plan, None);
        let outcome = result.unwrap();
        assert_eq!(outcome.learner_status.code(), Some(7));
        assert!(!outcome.learner_killed, "it ended by itself");
        assert_eq!(outcome.actor_statuses[0].1.unwrap().signal(), Some(libc::SIGTERM));
        let report = "launcher: learner learner exited with exit status: 7; last lines of its stderr:\n    diverged";
        assert!(seen.iter().any(|text| text == report), "{seen:#?}");
    }

    #[test]
    fn a_stop_request_stops_the_learner_before_the_actors() {
        let on_term = |name: &str| format!("trap 'echo {name}-stopping >&2; exit 0' TERM; sleep 30 & wait");
        let plan = Plan {
            grace: Duration::from_millis(500),
            ..plan(sh("learner", &on_term("learner")), vec![sh("actor", &on_term("actor"))])
        };
        let (result, seen) = supervise_now(plan, Some(Duration::from_millis(200)));
        let outcome = result.unwrap();
        assert!(outcome.learner_status.success(), "{seen:#?}");
        assert!(outcome.actor_statuses[0].1.unwrap().success(), "{seen:#?}");
        let learner = seen.iter().position(|text| text == "[learner] learner-stopping").unwrap();
        let actor = seen.iter().position(|text| text == "[actor] actor-stopping").unwrap();
        assert!(learner < actor, "{seen:#?}");
    }

    #[test]
    fn a_learner_that_outlives_its_grace_is_killed_and_said_to_be() {
        let plan = plan(sh("learner", "trap '' TERM; sleep 30"), vec![sh("actor", "exec sleep 30")]);
        let (result, seen) = supervise_now(plan, Some(Duration::from_millis(200)));
        let outcome = result.unwrap();
        assert_eq!(outcome.learner_status.signal(), Some(libc::SIGKILL), "{seen:#?}");
        assert!(outcome.learner_killed, "{seen:#?}");
    }

    #[test]
    fn a_child_that_cannot_start_is_an_error_naming_the_program() {
        let plan = plan(sh("learner", "exec sleep 30"), vec![Child::new("ghost", "/nonexistent/actor", vec![])]);
        let started = StdInstant::now();
        let (result, _) = supervise_now(plan, None);
        let message = result.unwrap_err().to_string();
        assert!(message.contains("/nonexistent/actor"), "{message}");
        assert!(message.contains("No such file or directory"), "{message}");
        // The learner already started was stopped, not waited on for 30 s.
        assert!(started.elapsed() < Duration::from_secs(3));
    }
}
