//! Transport rows of `launcher bench`, measured across processes: this
//! process plays the learner's side (the real inbox, credit grants and
//! weights publisher), and real `actor` processes (the binary beside this
//! one) the other.
//!
//! - Ingest: transitions per second the learner's inbox takes in (checked,
//!   not trained on) from 2 actors stepping Acrobot with a random policy;
//!   beside it, the transport alone — the same actors publishing their
//!   first observations over and over, without stepping.
//! - Python ingest: the same from 1 and from 2 Python actors (`python -m
//!   rl_actor`, Gymnasium's Acrobot-v1 or CartPole-v1, uniform actions
//!   with `--random` or ε-greedy on the DQN network of Table 1 — what the
//!   run spec says — with the weights this process publishes), with the CPU
//!   share of each actor process, beside 1 and 2 Rust actors measured the
//!   same way.
//! - Broadcast: from the learner publishing DQN's weights to the moment the
//!   last of 2 acting actors acts with them (each actor times it against the
//!   publish time in the weights header).
//! - Idle CPU: what an actor held back by credit, and a learner no
//!   transitions reach, use while they wait.

use super::ports::{ACROBOT, BenchEnv, LearnerPorts};
use crate::python::{Python, last_line};
use anyhow::{Context, Result, bail};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Credit granted ahead of consumption in the ingest benchmark: the
/// learner's queue (64 batches of 64) is never overrun.
const INGEST_SLACK: u64 = 2048;

/// The learner's side of a benchmark run, and the actor processes of it.
struct BenchLearner {
    ports: LearnerPorts,
    actors: Vec<Child>,
    /// Whether the actors are Python ones (no JSON report).
    python: bool,
}

/// How the benchmark's actors act.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BenchPolicy {
    /// ε-greedy on DQN's network (the weights the benchmark publishes).
    Dqn,
    /// Uniformly random actions, stepping Acrobot.
    Random,
    /// Random actions, no stepping: the transport alone.
    Synthetic,
}

/// How a benchmark's Python actors act.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PythonPolicy {
    /// `--random`: uniform actions, no network.
    Random,
    /// ε-greedy (ε = 0.1) on the run spec's network, DQN's of Table 1, with
    /// the weights the benchmark publishes: a forward pass per step.
    Dqn,
}

impl PythonPolicy {
    /// How a row names it.
    pub fn label(self) -> &'static str {
        match self {
            PythonPolicy::Random => "random policy",
            PythonPolicy::Dqn => "DQN 256×256 ε-greedy",
        }
    }
}

/// Which actor processes a benchmark starts.
#[derive(Debug, Clone, Copy)]
pub enum BenchActors<'a> {
    /// `actor bench --mode …` (the binary beside this one); Acrobot only.
    Rust(BenchPolicy),
    /// `PY -m rl_actor [--random]`, stepping the Gymnasium env of the run
    /// spec. It waits for a first sound set of weights, which the benchmark
    /// publishes.
    Python(&'a Python, PythonPolicy),
}

/// How long a Python actor may take to import its modules, join and deliver
/// its first transitions.
const PYTHON_START_WITHIN: Duration = Duration::from_secs(60);

/// An ingest measurement.
#[derive(Debug, Clone, Copy)]
pub struct Ingest {
    /// Transitions per second into the learner's inbox.
    pub rate: f64,
    /// Mean share of a core (%) each actor process used meanwhile.
    pub actor_cpu: f64,
    /// Share of a core (%) this process (the learner's side) used meanwhile.
    pub learner_cpu: f64,
}

impl BenchLearner {
    /// Ports for `actors` actors of `envs` environments of `env`, and the
    /// actor processes themselves (random policy or DQN's ε-greedy; Rust or
    /// Python).
    fn start(
        name: &str,
        (actors, envs, batch): (usize, usize, usize),
        env: BenchEnv,
        who: BenchActors,
    ) -> Result<BenchLearner> {
        let ports = LearnerPorts::open(format!("bench{}-{name}", std::process::id()), actors, (envs, batch), env)?;
        let run_id = ports.run.clone();
        let mut children = Vec::new();
        for i in 0..actors {
            let index = i.to_string();
            let mut cmd = match who {
                BenchActors::Rust(policy) => {
                    let mode = match policy {
                        BenchPolicy::Dqn => "behaviour",
                        BenchPolicy::Random => "random",
                        BenchPolicy::Synthetic => "synthetic",
                    };
                    let mut cmd = Command::new(crate::run::sibling("actor")?);
                    cmd.args(["bench", "--run", &run_id, "--index", &index, "--mode", mode]);
                    cmd.stdout(Stdio::piped()).stderr(Stdio::null());
                    cmd
                }
                BenchActors::Python(py, policy) => {
                    let mut cmd = Command::new(&py.program);
                    let envs = envs.to_string();
                    cmd.args(["-m", "rl_actor", "--run", &run_id, "--index", &index, "--envs", &envs]);
                    if policy == PythonPolicy::Random {
                        cmd.arg("--random");
                    }
                    // Its report is a line on stderr, read when it has stopped.
                    cmd.stdout(Stdio::null()).stderr(Stdio::piped());
                    cmd
                }
            };
            cmd.stdin(Stdio::null());
            let program = cmd.get_program().to_string_lossy().into_owned();
            children.push(cmd.spawn().with_context(|| format!("cannot start {program}"))?);
        }
        Ok(BenchLearner { ports, actors: children, python: matches!(who, BenchActors::Python(..)) })
    }

    /// Stop the actors and collect their JSON reports (none from Python
    /// actors, which must exit cleanly instead).
    fn finish(mut self) -> Result<Vec<serde_json::Value>> {
        self.ports.stop()?;
        let deadline = Instant::now() + Duration::from_secs(10);
        let mut reports = Vec::new();
        for mut child in std::mem::take(&mut self.actors) {
            while child.try_wait()?.is_none() {
                self.ports.inbox.drain(usize::MAX, |_| {})?;
                if Instant::now() >= deadline {
                    let _ = child.kill();
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            let out = child.wait_with_output()?;
            if self.python {
                if !out.status.success() {
                    bail!(
                        "a Python actor failed ({}): {}",
                        out.status,
                        last_line(&String::from_utf8_lossy(&out.stderr))
                    );
                }
                continue;
            }
            let text = String::from_utf8_lossy(&out.stdout);
            match text.lines().last().map(serde_json::from_str::<serde_json::Value>) {
                Some(Ok(v)) => reports.push(v),
                _ => bail!("an actor gave no report ({})", out.status),
            }
        }
        Ok(reports)
    }
}

/// Fail if an actor process has ended (it should run until stopped), with
/// its status and, for a Python one, the last line it printed.
fn check_alive(actors: &mut [Child]) -> Result<()> {
    for (i, child) in actors.iter_mut().enumerate() {
        if let Some(status) = child.try_wait()? {
            let mut said = String::new();
            if let Some(mut err) = child.stderr.take() {
                use std::io::Read as _;
                let _ = err.read_to_string(&mut said);
            }
            bail!("actor {i} ended early ({status}): {}", last_line(&said));
        }
    }
    Ok(())
}

impl Drop for BenchLearner {
    fn drop(&mut self) {
        for c in &mut self.actors {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Transitions per second into the learner from 2 actor processes with a
/// random policy and `envs` Acrobot environments each (stepping them, or
/// not: `policy`), publishing batches of `batch`.
pub fn ingest_processes(budget: Duration, envs: usize, batch: usize, policy: BenchPolicy) -> Result<f64> {
    Ok(ingest(budget, (2, envs, batch), ACROBOT, BenchActors::Rust(policy))?.rate)
}

/// Transitions per second into the learner from `actors` actor processes
/// of `envs` environments of `env` each, publishing batches of `batch`,
/// over `budget` after every actor has delivered and 300 ms more; with the
/// CPU share of the actors and of this process meanwhile.
///
/// # Errors
/// The ports or processes could not be made, an actor ended early, or one
/// delivered nothing within a minute.
pub fn ingest(
    budget: Duration,
    (actors, envs, batch): (usize, usize, usize),
    env: BenchEnv,
    who: BenchActors,
) -> Result<Ingest> {
    let mut b = BenchLearner::start(&format!("ingest{actors}"), (actors, envs, batch), env, who)?;
    // A Python actor waits for sound weights before it acts.
    b.ports.publish(1)?;
    b.ports.wait_for_every_actor(INGEST_SLACK, PYTHON_START_WITHIN, || check_alive(&mut b.actors))?;
    b.ports.pump_for(Duration::from_millis(300), INGEST_SLACK)?;
    let pids: Vec<u32> = b.actors.iter().map(Child::id).collect();
    let cpu = |pids: &[u32]| -> Result<(f64, f64)> {
        let actors = pids.iter().map(|&p| cpu_seconds(p)).sum::<Result<f64>>()?;
        Ok((actors, cpu_seconds(std::process::id())?))
    };
    let (a0, l0) = cpu(&pids)?;
    let start = Instant::now();
    let n = b.ports.pump_for(budget, INGEST_SLACK)?;
    let (a1, l1) = cpu(&pids)?;
    let secs = start.elapsed().as_secs_f64();
    check_alive(&mut b.actors)?;
    b.ports.refuse_rejections()?;
    b.finish()?;
    Ok(Ingest {
        rate: n as f64 / secs,
        actor_cpu: 100.0 * (a1 - a0) / secs / actors as f64,
        learner_cpu: 100.0 * (l1 - l0) / secs,
    })
}

/// Latency (p50, p99, µs) from publishing DQN's weights to the moment the
/// later of 2 acting actor processes acts with them, over `rounds`
/// broadcasts 5 ms apart.
pub fn broadcast_latency(rounds: usize) -> Result<(f64, f64)> {
    let mut b = BenchLearner::start("weights", (2, 4, 64), ACROBOT, BenchActors::Rust(BenchPolicy::Dqn))?;
    b.ports.publish(1)?;
    b.ports.broadcast_rounds(rounds, Duration::from_millis(5), 1024)?;
    let reports = b.finish()?;
    let lat = acted_with_latencies_us(&reports);
    let pick = |q: f64| lat.get(((lat.len() as f64 - 1.0) * q) as usize).copied().unwrap_or(f64::NAN);
    Ok((pick(0.5), pick(0.99)))
}

/// From the actors' reports (`actor bench`'s JSON, each with its
/// `weights_latency_ns` pairs of sequence and nanoseconds): per weights
/// version that every actor acted with (the warm-up's first, sequence 1,
/// excluded), the later actor's publish → acted-with latency in µs, sorted.
pub(crate) fn acted_with_latencies_us(reports: &[serde_json::Value]) -> Vec<f64> {
    let mut worst = std::collections::BTreeMap::<u64, (usize, u64)>::new();
    for r in reports {
        for pair in r["weights_latency_ns"].as_array().into_iter().flatten() {
            let (Some(seq), Some(ns)) = (pair[0].as_u64(), pair[1].as_u64()) else { continue };
            let e = worst.entry(seq).or_insert((0, 0));
            *e = (e.0 + 1, e.1.max(ns));
        }
    }
    let mut lat: Vec<f64> = worst
        .iter()
        .filter(|&(&s, &(n, _))| s > 1 && n == reports.len())
        .map(|(_, &(_, ns))| ns as f64 / 1e3)
        .collect();
    lat.sort_by(f64::total_cmp);
    lat
}

/// Share of a core (%) used by an actor process held back by credit (4
/// transitions granted every 100 ms) over `window`, and the transitions it
/// delivered meanwhile.
pub fn held_back_actor_cpu(window: Duration) -> Result<(f64, u64)> {
    let mut b = BenchLearner::start("idle", (1, 4, 4), ACROBOT, BenchActors::Rust(BenchPolicy::Dqn))?;
    b.ports.publish(1)?;
    let connect = Instant::now() + Duration::from_millis(500);
    while Instant::now() < connect {
        b.ports.update_connections()?;
        std::thread::sleep(Duration::from_millis(50));
    }
    let pid = b.actors[0].id();
    let (t0, c0) = (Instant::now(), cpu_seconds(pid)?);
    let mut granted = 0;
    while t0.elapsed() < window {
        granted += 4;
        b.ports.grants.grant(0, granted, 0, b.ports.inbox.consumed(0))?;
        b.ports.inbox.drain(usize::MAX, |_| {})?;
        std::thread::sleep(Duration::from_millis(100));
    }
    let share = 100.0 * (cpu_seconds(pid)? - c0) / t0.elapsed().as_secs_f64();
    b.ports.inbox.wait(Duration::from_millis(50))?;
    b.ports.inbox.drain(usize::MAX, |_| {})?;
    let delivered = b.ports.inbox.received();
    b.finish()?;
    Ok((share, delivered))
}

/// CPU seconds (user + system) process `pid` has used, from `/proc/<pid>/stat`.
pub fn cpu_seconds(pid: u32) -> Result<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat"))?;
    // Fields after the parenthesised command name; utime and stime are the 12th and 13th.
    let rest = stat.rsplit_once(')').map(|(_, r)| r).context("unexpected /proc stat format")?;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11..13).context("short /proc stat")?.iter().filter_map(|f| f.parse::<f64>().ok()).sum();
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    Ok(ticks / hz.max(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::ports::CARTPOLE;

    #[test]
    fn a_python_actor_that_ends_at_once_is_a_clear_error_not_a_wait() {
        // `sh -m rl_actor …` stands in for an interpreter without rl_actor: it exits at once.
        let sh = Python { program: "/bin/sh".into(), source: "--python" };
        let t = Instant::now();
        let who = BenchActors::Python(&sh, PythonPolicy::Random);
        let err = ingest(Duration::from_millis(200), (1, 4, 64), ACROBOT, who).unwrap_err().to_string();
        assert!(err.starts_with("actor 0 ended early (exit status: "), "{err}");
        assert!(err.contains("rl_actor"), "{err}");
        assert!(t.elapsed() < PYTHON_START_WITHIN, "it waited for the start-up bound");
    }

    #[test]
    fn a_missing_interpreter_cannot_start() {
        let py = Python { program: "/nonexistent/python9".into(), source: "$RL_PYTHON" };
        let who = BenchActors::Python(&py, PythonPolicy::Dqn);
        let err = ingest(Duration::from_millis(200), (1, 4, 64), CARTPOLE, who).unwrap_err().to_string();
        assert_eq!(err, "cannot start /nonexistent/python9");
    }
}
