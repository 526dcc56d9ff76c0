//! The launcher's status line: a thread that watches the run over shared
//! memory — the learner's [`Status`] and every actor's episode results — and
//! prints one line every few seconds:
//!
//! ```text
//! launcher: 12.0 s  episodes 123 (61 + 62)  ema -180.2  mean100 -190.5  8.1 k steps/s  3.2 k updates/s  lag 120 (behind: 96 + 130)  rejected 0
//! ```
//!
//! `lag` is the learner's mean policy lag over the run; `behind` says, per
//! actor index, how many weights versions (updates) the learner is now past
//! the weights that actor played its latest episode with. (The learner's
//! duty cycle is in its own lines: `[learner] learner: duty cycle …`.)
//!
//! It waits on a timer (100 ms), never spins, and only reads; if it cannot
//! open the run's services it says so once and the run goes on without it.

use protocol::ipc::RunSpace;
use protocol::{EpisodeResult, Status};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The running watcher; [`StatusLine::stop`] ends it.
pub struct StatusLine {
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

impl StatusLine {
    /// Watch run `run` of `actors` actors, printing every `every`.
    pub fn spawn(run: &str, actors: usize, every: Duration) -> StatusLine {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let run = run.to_string();
        let handle = std::thread::Builder::new()
            .name("status".into())
            .spawn(move || {
                if let Err(e) = watch(&run, actors, every, &flag) {
                    eprintln!("launcher: no status lines ({e})");
                }
            })
            .ok();
        StatusLine { stop, handle }
    }

    /// Stop watching (its shared-memory ports are gone when this returns).
    pub fn stop(mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn watch(run: &str, actors: usize, every: Duration, stop: &AtomicBool) -> anyhow::Result<()> {
    let space = RunSpace::for_run(run)?;
    let node = space.node("launcher")?;
    let status = space.status(&node)?.samples.subscriber_builder().create().map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let episodes_flow = space.episodes(&node, actors)?;
    let episodes = episodes_flow.samples.subscriber_builder().create().map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let mut per_actor = vec![0u64; actors];
    let mut versions: Vec<Option<u64>> = vec![None; actors];
    let mut latest: Option<Status> = None;
    let mut previous: Option<Status> = None;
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
        }
        if last_print.elapsed() >= every
            && let Some(s) = latest
        {
            eprintln!("launcher: {}", line(&s, previous.as_ref(), &per_actor, &versions));
            previous = latest;
            last_print = Instant::now();
        }
    }
    Ok(())
}

/// One status line from the learner's latest status (rates against the one
/// before), the episodes each actor reported and the weights version of
/// each actor's latest episode.
fn line(s: &Status, before: Option<&Status>, per_actor: &[u64], versions: &[Option<u64>]) -> String {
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
    format!(
        "{:.1} s  episodes {} ({split})  ema {:.1}  mean100 {:.1}  {steps:.1} k steps/s  {updates:.1} k updates/s  lag {:.0} (behind: {behind})  rejected {}",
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
        let text = line(&b, Some(&a), &[3, 4, 0], &[Some(8_990), Some(8_000), None]);
        assert!(text.contains("episodes 7 (3 + 4 + 0)"), "{text}");
        assert!(text.contains("(behind: 10 + 1000 + -)"), "{text}");
        assert!(text.contains("4.0 k steps/s") && text.contains("2.0 k updates/s"), "{text}");
    }
}
