//! Observers of a run: the metrics file, a TensorBoard event file
//! (`--tensorboard`, [`crate::tensorboard`]) and a compact progress line on
//! stderr (at most one every two seconds, and one at the end); with actors,
//! the learner's load (duty cycle, lag per actor) every few seconds and at
//! the end.

use crate::agents::AgentStats;
use crate::distributed::Load;
use crate::metrics::{EpisodeRecord, EvalRecord, MetricsWriter, Summary};
use crate::session::{Observer, Outputs, best_path};
use crate::tensorboard::EventWriter;
use std::path::Path;
use std::time::{Duration, Instant};

/// Writes the metrics file (when given) and prints progress to stderr.
pub struct Progress {
    metrics: Option<MetricsWriter>,
    tensorboard: Option<EventWriter>,
    /// Env steps of the last episode (the x of the load's scalars).
    env_steps: u64,
    last_print: Option<Instant>,
    every: Duration,
    quiet: bool,
    summary_only: bool,
}

impl Progress {
    /// Report to `metrics` (a JSON-lines file, created now; or, when resuming
    /// after `episodes` episodes, cut back to their lines and appended to)
    /// and to stderr.
    ///
    /// # Errors
    /// The metrics file cannot be created.
    pub fn new(metrics: Option<&Path>, resuming_after: Option<usize>) -> std::io::Result<Self> {
        let metrics = match resuming_after {
            Some(episodes) => metrics.map(|p| MetricsWriter::resume(p, episodes)).transpose()?,
            None => metrics.map(MetricsWriter::create).transpose()?,
        };
        Ok(Progress {
            metrics,
            tensorboard: None,
            env_steps: 0,
            last_print: None,
            every: Duration::from_secs(2),
            quiet: false,
            summary_only: false,
        })
    }

    /// Also write a TensorBoard event file in `dir`, for a run that resumes
    /// after `resumed_at` env steps if given.
    ///
    /// # Errors
    /// The file cannot be made.
    pub fn tensorboard(mut self, dir: &Path, resumed_at: Option<u64>) -> std::io::Result<Self> {
        self.tensorboard = Some(EventWriter::create(dir, resumed_at)?);
        Ok(self)
    }

    /// Print only the final summary line on stderr.
    pub fn summary_only(mut self) -> Self {
        self.summary_only = true;
        self
    }

    /// Print nothing on stderr.
    pub fn quiet(mut self) -> Self {
        self.quiet = true;
        self
    }
}

impl Observer for Progress {
    fn episode(&mut self, r: &EpisodeRecord, agent: &AgentStats) -> std::io::Result<()> {
        if let Some(m) = &mut self.metrics {
            m.line(r)?;
        }
        self.env_steps = r.env_steps;
        if let Some(tb) = &mut self.tensorboard {
            let epsilon = agent.epsilon.map(|e| ("train/epsilon", e));
            let values = [
                ("rollout/ep_rew_mean", r.mean100 as f32),
                ("rollout/ema", r.ema as f32),
                ("episode/return", r.ret as f32),
                ("episode/length", r.length as f32),
                ("train/learning_rate", agent.lr),
                ("train/n_updates", agent.updates as f32),
                epsilon.unwrap_or_default(),
            ];
            tb.scalars(r.env_steps, &values[..if epsilon.is_some() { 7 } else { 6 }])?;
        }
        if !self.quiet && !self.summary_only && self.last_print.is_none_or(|t| t.elapsed() >= self.every) {
            self.last_print = Some(Instant::now());
            let eps = agent.epsilon.map(|e| format!("  ε {e:.3}")).unwrap_or_default();
            eprintln!(
                "episode {:>5}  return {:>6.0}  ema {:>7.1}  mean100 {:>7.1}  env steps {:>8}  updates {:>8}{eps}  {:>6.1} s",
                r.episode, r.ret, r.ema, r.mean100, r.env_steps, agent.updates, r.wall_s
            );
        }
        Ok(())
    }

    fn eval(&mut self, r: &EvalRecord) -> std::io::Result<()> {
        if let Some(m) = &mut self.metrics {
            m.eval(r)?;
        }
        if let Some(tb) = &mut self.tensorboard {
            tb.scalars(r.env_steps, &[("eval/mean_reward", r.mean as f32), ("eval/std_reward", r.std as f32)])?;
        }
        if !self.quiet && !self.summary_only {
            eprintln!(
                "eval after episode {} ({} env steps): greedy return {:.1} ± {:.1} over {} episodes{}",
                r.episode,
                r.env_steps,
                r.mean,
                r.std,
                r.episodes,
                if r.best { " (best so far)" } else { "" }
            );
        }
        Ok(())
    }

    /// The periodic line only with progress lines; the last one unless quiet
    /// (a learner under the launcher prints it beside its summary).
    fn load(&mut self, load: &Load, last: bool) -> std::io::Result<()> {
        if let Some(tb) = self.tensorboard.as_mut().filter(|_| !last) {
            let lag = load.per_actor.iter().map(|a| a.sum).sum::<u64>() as f64
                / load.per_actor.iter().map(|a| a.episodes).sum::<u64>().max(1) as f64;
            tb.scalars(
                self.env_steps,
                &[("learner/duty_cycle", load.duty_cycle as f32), ("learner/lag_mean", lag as f32)],
            )?;
        }
        if !self.quiet && (last || !self.summary_only) {
            eprintln!("{}", load_line(load, last));
        }
        Ok(())
    }

    fn summary(&mut self, s: &Summary) -> std::io::Result<()> {
        if let Some(m) = &mut self.metrics {
            m.summary(s)?;
        }

        if !self.quiet {
            let reached = |m: &std::collections::BTreeMap<String, Option<crate::metrics::Milestone>>| {
                m.iter()
                    .map(|(t, m)| match m {
                        Some(m) => format!("{t} at episode {} ({} steps, {:.1} s)", m.episode, m.env_steps, m.wall_s),
                        None => format!("{t} not reached"),
                    })
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            eprintln!(
                "done: {} on {} seed {}: {} episodes, {} env steps, {:.1} s; best ema {:.1}; ema {}; mean100 {}",
                s.algo,
                s.env,
                s.seed,
                s.episodes,
                s.env_steps,
                s.wall_s,
                s.best_ema,
                reached(&s.ema_reached),
                reached(&s.mean100_reached)
            );
        }
        Ok(())
    }
}

/// The learner's load as one line: its duty cycle (over the last period, or
/// the whole run when `last`) and each actor's lag.
pub fn load_line(load: &Load, last: bool) -> String {
    let over = if last {
        format!("{:.1} of {:.1} s in the agent", load.busy_s, load.wall_s)
    } else {
        format!("over the last {} s", crate::distributed::LOAD_EVERY.as_secs())
    };
    let lags = load
        .per_actor
        .iter()
        .enumerate()
        .map(|(i, a)| format!("actor {i} {}/{:.1}/{}", a.last, a.mean(), a.max))
        .collect::<Vec<_>>()
        .join(", ");
    let uncorrected = match load.without_behaviour {
        0 => String::new(),
        n => format!("; {n} steps without a valid behaviour probability (learned uncorrected)"),
    };
    format!(
        "learner: duty cycle {:.0} % ({over}); lag in updates behind, last/mean/max: {lags}{uncorrected}",
        100.0 * load.duty_cycle
    )
}

/// Say on stderr where the run's policy went (`--save`), and its best one
/// (`--eval-every` with `--save`).
pub fn saved(outputs: &Outputs) {
    let Some(save) = &outputs.save else { return };
    let best = best_path(save);
    let best = if outputs.eval.is_some() && best.exists() {
        format!("; the best evaluated one as {}", best.display())
    } else {
        String::new()
    };
    eprintln!(
        "saved the final policy to {}{best}; play it with `launcher eval --weights {}`",
        save.display(),
        save.display()
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distributed::ActorLag;

    #[test]
    fn the_load_line_names_the_duty_cycle_and_each_actors_lag() {
        let load = Load {
            wall_s: 10.0,
            busy_s: 9.0,
            duty_cycle: 0.9,
            per_actor: vec![ActorLag { episodes: 2, sum: 5, max: 4, last: 1 }, ActorLag::default()],
            without_behaviour: 0,
        };
        assert_eq!(
            load_line(&load, true),
            "learner: duty cycle 90 % (9.0 of 10.0 s in the agent); lag in updates behind, last/mean/max: \
             actor 0 1/2.5/4, actor 1 0/0.0/0"
        );
        assert!(load_line(&load, false).contains("(over the last 5 s)"));
        let odd = Load { without_behaviour: 3, ..load };
        assert!(
            load_line(&odd, true).ends_with("; 3 steps without a valid behaviour probability (learned uncorrected)")
        );
    }
}
