//! The launcher's watch on a run: a thread that reads the run over shared
//! memory — the learner's [`Status`], every actor's episode results and the
//! learner's [`Silence`] of each actor — and does two things with it.
//!
//! **The status line** (unless `--quiet`), one every few seconds:
//!
//! ```text
//! launcher: 12.0 s  episodes 123 (61 + 62)  ema -180.2  mean100 -190.5  8.1 k steps/s  3.2 k updates/s  lag 120 (behind: 96 + 130)  rejected 0
//! ```
//!
//! `lag` is the learner's mean policy lag over the run; `behind` says, per
//! actor index, how many weights versions (updates) the learner is now past
//! the weights that actor played its latest episode with. (The learner's
//! duty cycle is in its own lines: `[learner] learner: duty cycle …`.) While
//! the learner has waited more than [`SHOWN_SILENCE`] on an actor that could
//! step, the line ends with `waiting on actor 1 (12.0 s)`.
//!
//! **Hung actors** (`--actor-timeout T`): each time the learner says it has
//! waited at least `T` on an actor of this host, that actor goes to the
//! supervisor as a [`Stall`] (which kills and restarts it,
//! [`crate::supervise`]). On the learner's host an actor of another host is
//! only named, once per silence, since its host's launcher is the one that
//! can restart it (`launcher join` watches its own actors the same way: the
//! bridges carry the learner's silence to it). A learner whose status has
//! not come for `T` is named too, once per silence (it may be evaluating,
//! writing a big checkpoint, or hung; it is restarted only when it exits).
//!
//! It waits on a timer (100 ms), never spins, and only reads; if it cannot
//! open the run's services it says so once and the run goes on without it.

use protocol::ipc::RunSpace;
use protocol::{EpisodeResult, Silence, Status};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tokio::sync::mpsc::{UnboundedReceiver, UnboundedSender};

/// The least silence the status line shows (a healthy actor's are
/// milliseconds: the time to step one batch).
pub const SHOWN_SILENCE: Duration = Duration::from_secs(2);

/// The learner has waited `silent` on an actor of this host, which could step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stall {
    /// The actor's place among this host's actors (its index in the run
    /// less the first index of this host).
    pub actor: usize,
    /// How long.
    pub silent: Duration,
}

/// Which stalls to report: actors of indices in `local` (this host's)
/// silent for at least `after`.
pub struct StallRule {
    /// `--actor-timeout`.
    pub after: Duration,
    /// The run's indices of this host's actors.
    pub local: std::ops::Range<usize>,
    /// Name the actors of other hosts silent that long (on the learner's host).
    pub name_others: bool,
}

/// A [`StallRule`] and the supervisor's end of the stalls it finds.
struct StallWatch {
    rule: StallRule,
    to: UnboundedSender<Stall>,
}

/// The running watcher; [`Watch::stop`] ends it.
pub struct Watch {
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

impl Watch {
    /// Watch run `run` of `actors` actors, printing a status line every
    /// `line_every` (none if `None`) and finding stalls by `stalls`; returns
    /// the watch (none if it has nothing to do) and where its stalls arrive
    /// (for [`crate::supervise::run`]).
    pub fn start(
        run: &str,
        actors: usize,
        line_every: Option<Duration>,
        stalls: Option<StallRule>,
    ) -> (Option<Watch>, Option<UnboundedReceiver<Stall>>) {
        let (watch, from) = match stalls {
            Some(rule) => {
                let (to, from) = tokio::sync::mpsc::unbounded_channel();
                (Some(StallWatch { rule, to }), Some(from))
            }
            None => (None, None),
        };
        let any = line_every.is_some() || watch.is_some();
        (any.then(|| Watch::spawn(run, actors, line_every, watch)), from)
    }

    fn spawn(run: &str, actors: usize, line_every: Option<Duration>, stalls: Option<StallWatch>) -> Watch {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let run = run.to_string();
        let handle = std::thread::Builder::new()
            .name("watch".into())
            .spawn(move || {
                if let Err(e) = watch(&run, actors, line_every, stalls.as_ref(), &flag) {
                    eprintln!("launcher: no status lines and no watch on hung actors ({e})");
                }
            })
            .ok();
        Watch { stop, handle }
    }

    /// Stop watching (its shared-memory ports are gone when this returns).
    pub fn stop(mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn watch(
    run: &str,
    actors: usize,
    line_every: Option<Duration>,
    stalls: Option<&StallWatch>,
    stop: &AtomicBool,
) -> anyhow::Result<()> {
    let space = RunSpace::for_run(run)?;
    let node = space.node("launcher")?;
    let status = space.status(&node)?.samples.subscriber_builder().create().map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let silence = space.silence(&node)?.samples.subscriber_builder().create().map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let episodes_flow = space.episodes(&node, actors)?;
    let episodes = episodes_flow.samples.subscriber_builder().create().map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let mut per_actor = vec![0u64; actors];
    let mut versions: Vec<Option<u64>> = vec![None; actors];
    let mut silent = vec![Duration::ZERO; actors];
    let mut named = vec![false; actors];
    let mut latest: Option<Status> = None;
    let mut previous: Option<Status> = None;
    // When the learner's status last came (it comes every 0.5 s from its
    // loop), and whether its silence since was said.
    let (mut heard, mut quiet_named): (Option<Instant>, bool) = (None, false);
    let mut last_print = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(100));
        while let Ok(Some(sample)) = episodes.receive() {
            let r: &EpisodeResult = sample.payload();
            if let Some(n) = per_actor.get_mut(usize::from(r.actor)) {
                *n += 1;
            }
            if let Some(v) = versions.get_mut(usize::from(r.actor)) {
                *v = Some(r.weights_version);
            }
        }
        while let Ok(Some(sample)) = status.receive() {
            latest = Some(*sample.payload());
            (heard, quiet_named) = (Some(Instant::now()), false);
        }
        if let (Some(w), Some(at)) = (stalls, heard)
            && !quiet_named
            && at.elapsed() >= w.rule.after
        {
            eprintln!(
                "launcher: the learner has published nothing for {:.1} s (a long evaluation or checkpoint, or it \
                 hangs: the launcher restarts a learner only when it exits)",
                at.elapsed().as_secs_f64()
            );
            quiet_named = true;
        }
        let mut fresh = false;
        while let Ok(Some(sample)) = silence.receive() {
            let payload: &[Silence] = sample.payload();
            for (s, p) in silent.iter_mut().zip(payload) {
                *s = Duration::from_millis(p.ms);
            }
            fresh = true;
        }
        if let Some(w) = stalls.filter(|_| fresh) {
            for (actor, &silent) in silent.iter().enumerate() {
                let over = silent >= w.rule.after;
                if over && w.rule.local.contains(&actor) {
                    // The supervisor is gone only when the run is ending.
                    let _ = w.to.send(Stall { actor: actor - w.rule.local.start, silent });
                } else if over && w.rule.name_others && !named[actor] {
                    eprintln!(
                        "launcher: actor {actor} (on another host) has sent nothing for {:.1} s while it could step \
                         (not joined yet, or hung); its host's launcher restarts a hung one",
                        silent.as_secs_f64()
                    );
                }
                named[actor] = over;
            }
        }
        if let Some(every) = line_every
            && last_print.elapsed() >= every
            && let Some(s) = latest
        {
            eprintln!("launcher: {}", line(&s, previous.as_ref(), &per_actor, &versions, &silent));
            previous = latest;
            last_print = Instant::now();
        }
    }
    Ok(())
}

/// One status line from the learner's latest status (rates against the one
/// before), the episodes each actor reported, the weights version of each
/// actor's latest episode, and how long the learner has waited on each.
fn line(
    s: &Status,
    before: Option<&Status>,
    per_actor: &[u64],
    versions: &[Option<u64>],
    silent: &[Duration],
) -> String {
    let dt = before.map_or(s.elapsed_s, |b| s.elapsed_s - b.elapsed_s).max(1e-9);
    let rate = |now: u64, then: u64| (now.saturating_sub(then)) as f64 / dt / 1e3;
    let steps = rate(s.env_steps, before.map_or(0, |b| b.env_steps));
    let updates = rate(s.updates, before.map_or(0, |b| b.updates));
    let split = per_actor.iter().map(u64::to_string).collect::<Vec<_>>().join(" + ");
    let behind = versions
        .iter()
        .map(|v| v.map_or_else(|| "-".to_string(), |v| s.updates.saturating_sub(v).to_string()))
        .collect::<Vec<_>>()
        .join(" + ");
    let waiting: Vec<String> = silent
        .iter()
        .enumerate()
        .filter(|(_, d)| **d >= SHOWN_SILENCE)
        .map(|(i, d)| format!("{i} ({:.1} s)", d.as_secs_f64()))
        .collect();
    let waiting = match waiting.len() {
        0 => String::new(),
        1 => format!("  waiting on actor {}", waiting[0]),
        _ => format!("  waiting on actors {}", waiting.join(", ")),
    };
    format!(
        "{:.1} s  episodes {} ({split})  ema {:.1}  mean100 {:.1}  {steps:.1} k steps/s  {updates:.1} k updates/s  lag {:.0} (behind: {behind})  rejected {}{waiting}",
        s.elapsed_s, s.episodes, s.ema, s.mean100, s.lag_avg, s.rejected
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_gives_rates_since_the_last_status() {
        let a = Status { elapsed_s: 10.0, env_steps: 10_000, updates: 5_000, ..Status::default() };
        let b = Status { elapsed_s: 12.0, episodes: 7, env_steps: 18_000, updates: 9_000, ema: -150.0, ..a };
        let ms = Duration::from_millis;
        let text = line(&b, Some(&a), &[3, 4, 0], &[Some(8_990), Some(8_000), None], &[ms(3), ms(40), ms(0)]);
        assert!(text.contains("episodes 7 (3 + 4 + 0)"), "{text}");
        assert!(text.contains("(behind: 10 + 1000 + -)"), "{text}");
        assert!(text.contains("4.0 k steps/s") && text.contains("2.0 k updates/s"), "{text}");
        assert!(text.ends_with("rejected 0"), "no actor waited on for long: {text}");
        let text = line(&b, Some(&a), &[3, 4, 0], &[None, None, None], &[ms(3), ms(12_040), ms(0)]);
        assert!(text.ends_with("rejected 0  waiting on actor 1 (12.0 s)"), "{text}");
        let text = line(&b, Some(&a), &[3, 4, 0], &[None, None, None], &[ms(2_000), ms(12_040), ms(0)]);
        assert!(text.ends_with("waiting on actors 0 (2.0 s), 1 (12.0 s)"), "{text}");
    }
}
