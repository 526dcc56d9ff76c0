//! `launcher bench`: how fast each stage runs on this machine, as a table of
//! figures (never pass/fail). Every rate is measured in this run, and ratios
//! are against baselines measured in the same run.
//!
//! - Environment: Acrobot-v1 steps per second, one environment and a batch of
//!   64 with random actions, on one core.
//! - Networks: DQN forward passes (batch 1 and 32) and full training updates
//!   (256×256 and 512×512 hidden, batch 32, and `--preset tuned`'s 64×64,
//!   batch 64: online and target forward, backward, Adam), with their FLOP
//!   rate as a fraction of nalgebra's (matrixmultiply's) rate on a
//!   512×512×512 product, the core's practical matrix-multiply peak.
//! - Transport: transitions per second the learner takes in from two actors
//!   over iceoryx2, and the latency of a DQN weight broadcast.
//! - Python actors ([`python_actors`]): Gymnasium's own steps per second on
//!   CartPole-v1 and Acrobot-v1, and a Python actor's transitions per second
//!   on each with the random policy and with DQN's network, as ratios to
//!   them; 2 Python actors against one, and 1 and 2 Rust actors for scale;
//!   skipped, with the reason, when the interpreter (`--python`,
//!   `$RL_PYTHON`, else `python3`) lacks rl_actor or its dependencies.
//! - Replay memory: bytes per stored Acrobot transition.
//! - End to end ([`mod@end_to_end`]): wall seconds and env steps
//!   until the 100-episode mean reaches −100, per agent and preset, in one
//!   process and with two actors.
//! - Batched actor-critics ([`batched`], `--only batched`): the learner's
//!   consumed transitions per second with 0, 1, 2 and 4 actors, TD(0)-A2C
//!   against A2C and PPO on one network; A2C and PPO end to end with 0, 1
//!   and 2 actors.
//! - Remote actors ([`remote`], `--only remote`): transitions per second
//!   into the learner from 2 actors on another host over the bridges, beside
//!   2 local ones, with the bridges' CPU per million transitions; weights
//!   publish → acted with by remote actors, at loopback speed and capped to
//!   1 Gbit/s; two hosts simulated with namespaces (root only; skipped with
//!   the reason elsewhere).
//! - Actors and learning ([`actors`], `--only actors`): seeds at the goal,
//!   env steps and seconds to it, one process against two actors, with and
//!   without V-trace.

mod actors;
mod batched;
mod end_to_end;
mod ports;
mod python_actors;
mod remote;
mod transport;

use crate::bench::transport::BenchPolicy;
use anyhow::Result;
use learner::agents::{Agent, Step};
use learner::config::Config;
use learner::replay::ReplayBuffer;
use nalgebra::DMatrix;
use protocol::AlgoId;
use rand::Rng as _;
use rlcore::env::{Acrobot, Env, VecEnv, VecStep};
use rlcore::nn::{Init, Mlp, Mode, Workspace};
use rlcore::rng::seeded;
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Run `f(iterations)` with growing iteration counts until one call takes at
/// least `budget`; returns iterations per second of that call.
fn rate(budget: Duration, mut f: impl FnMut(u64)) -> f64 {
    let mut n = 1u64;
    loop {
        let t = Instant::now();
        f(n);
        let dt = t.elapsed();
        if dt >= budget {
            return n as f64 / dt.as_secs_f64();
        }
        let scale = (budget.as_secs_f64() / dt.as_secs_f64().max(1e-6)).min(100.0);
        n = ((n as f64 * scale * 1.2) as u64).max(n + 1);
    }
}

struct Row {
    what: String,
    value: String,
    note: String,
}

fn row(what: impl Into<String>, value: impl Into<String>, note: impl Into<String>) -> Row {
    Row { what: what.into(), value: value.into(), note: note.into() }
}

/// Acrobot steps per second: one environment, then a batch of `k`; with
/// the one environment's rate.
fn env_rows(budget: Duration) -> (Vec<Row>, f64) {
    let mut rows = Vec::new();
    let mut env = Acrobot::new();
    let mut rng = seeded(1);
    let mut obs = [0.0f32; 6];
    env.reset(&mut rng, &mut obs);
    let single = rate(budget, |n| {
        for _ in 0..n {
            let a = rng.random_range(0..3usize);
            match env.step(a, &mut obs) {
                Ok(out) if out.done() => env.reset(&mut rng, &mut obs),
                _ => {}
            }
        }
        black_box(&obs);
    });
    rows.push(row("Acrobot-v1, 1 env", format!("{:.2} M steps/s", single / 1e6), "random actions, one core"));
    let k = 64;
    let mut envs = VecEnv::new((0..k).map(|_| Acrobot::new()).collect(), 1);
    envs.reset_all();
    let mut actions = vec![0usize; k];
    let mut out = vec![VecStep::default(); k];
    let batched = rate(budget, |n| {
        for _ in 0..n {
            for a in &mut actions {
                *a = rng.random_range(0..3);
            }
            if envs.step(&actions, &mut out).is_err() {
                return;
            }
        }
        black_box(envs.obs());
    }) * k as f64;
    rows.push(row(
        format!("Acrobot-v1, VecEnv of {k}"),
        format!("{:.2} M steps/s", batched / 1e6),
        "random actions, one core",
    ));
    (rows, single)
}

/// GFLOP/s of nalgebra's (matrixmultiply's) 512³ product: the reference peak.
fn matmul_peak(budget: Duration) -> f64 {
    let n = 512;
    let a = DMatrix::<f32>::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f32 * 0.1);
    let b = DMatrix::<f32>::from_fn(n, n, |i, j| ((i * 5 + j) % 13) as f32 * 0.1);
    let mut c = DMatrix::<f32>::zeros(n, n);
    let per_sec = rate(budget, |iters| {
        for _ in 0..iters {
            c.gemm(1.0, &a, &b, 0.0);
        }
        black_box(&c);
    });
    per_sec * 2.0 * (n * n * n) as f64 / 1e9
}

/// FLOPs of one DQN update: online and target forward, weight gradients of
/// every layer, input gradients of all but the first.
fn dqn_update_flops(sizes: &[usize], batch: usize) -> f64 {
    let macs: Vec<f64> = sizes.windows(2).map(|w| (w[0] * w[1]) as f64).collect();
    let total: f64 = macs.iter().sum();
    2.0 * batch as f64 * (3.0 * total + (total - macs[0]))
}

fn network_rows(budget: Duration, peak: f64) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    rlcore::nn::flush_denormals();
    let net = Mlp::new(&[6, 256, 256, 3], false, 0.0)?;
    let mut params = vec![0.0; net.n_params()];
    net.init_params(&mut params, Init::XavierNormal, &mut seeded(2));
    let mut ws = Workspace::default();
    for batch in [1usize, 32] {
        let x = vec![0.1f32; 6 * batch];
        let per_sec = rate(budget, |n| {
            for _ in 0..n {
                black_box(net.forward(&params, &x, batch, &mut ws, Mode::Eval));
            }
        });
        rows.push(row(
            format!("DQN forward 256×256, batch {batch}"),
            format!("{:.0} k passes/s", per_sec / 1e3),
            format!("{:.2} M observations/s", per_sec * batch as f64 / 1e6),
        ));
    }
    let table1 = |hidden: usize| Config { hidden: vec![hidden, hidden], ..Config::defaults(AlgoId::Dqn) };
    let cases = [("", table1(256)), ("", table1(512)), (" (--preset tuned)", Config::tuned(AlgoId::Dqn))];
    for (label, cfg) in cases {
        let (hidden, batch) = (cfg.hidden.clone(), cfg.batch_size);
        let mut agent = learner::agents::dqn::Dqn::new(&cfg, 6, 3)?;
        let mut rng = seeded(3);
        let mut obs = [0.0f32; 6];
        let mut next = [0.0f32; 6];
        let mut feed = |agent: &mut learner::agents::dqn::Dqn, n: u64| {
            for _ in 0..n {
                for v in obs.iter_mut().chain(next.iter_mut()) {
                    *v = rng.random_range(-1.0..1.0);
                }
                let action = rng.random_range(0..3);
                agent.observe(&Step::new(&obs, action, -1.0, &next));
            }
        };
        feed(&mut agent, (cfg.learning_starts.max(cfg.batch_size) + 200) as u64);
        let per_sec = rate(budget, |n| feed(&mut agent, n));
        let sizes: Vec<usize> = std::iter::once(6).chain(hidden.iter().copied()).chain([3]).collect();
        let gflops = per_sec * dqn_update_flops(&sizes, batch) / 1e9;
        let shape = hidden.iter().map(usize::to_string).collect::<Vec<_>>().join("×");
        rows.push(row(
            format!("DQN update {shape}, batch {batch}{label}"),
            format!("{per_sec:.0} updates/s"),
            format!("{gflops:.1} GFLOP/s = {:.0} % of the matmul peak", 100.0 * gflops / peak),
        ));
    }
    Ok(rows)
}

/// Which parts of the benchmark to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Part {
    /// Environment, networks, transport, replay.
    Stages,
    /// Wall time and env steps to the goal, per agent.
    EndToEnd,
    /// The batched actor-critics: learner throughput with 0–4 actors, and
    /// A2C and PPO end to end with 0–2 actors.
    Batched,
    /// Actors on another host over the bridges, against local ones (needs
    /// root for the namespaces that simulate the two hosts).
    Remote,
    /// One process against two actors, with and without V-trace.
    Actors,
}

/// Print the benchmark tables; `quick` shortens every measurement and runs
/// only the tuned presets end to end; `only` picks one part.
///
/// # Errors
/// A network could not be built, or a run failed.
pub fn run(quick: bool, only: Option<Part>, python: Option<&std::path::Path>) -> Result<()> {
    if only.is_none() || only == Some(Part::Stages) {
        stages(quick, python)?;
    }
    if only.is_none() || only == Some(Part::EndToEnd) {
        end_to_end(quick)?;
    }
    if only.is_none() || only == Some(Part::Batched) {
        batched::run(quick)?;
    }
    if only.is_none() || only == Some(Part::Remote) {
        remote::run(quick)?;
    }
    if only.is_none() || only == Some(Part::Actors) {
        actors::run(quick)?;
    }
    Ok(())
}

/// Run this launcher with `args` and `--metrics metrics`, its output
/// discarded, and return the metrics file's summary line (the file removed).
fn run_self(args: &[String], metrics: &std::path::Path) -> Result<serde_json::Value> {
    use anyhow::Context;
    let exe = std::env::current_exe().context("cannot find the launcher's own path")?;
    let start = Instant::now();
    let status = std::process::Command::new(exe)
        .args(args)
        .arg("--metrics")
        .arg(metrics)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .context("cannot start a benchmark run")?;
    if !status.success() {
        anyhow::bail!("`launcher {}` failed ({status}) after {:.1} s", args.join(" "), start.elapsed().as_secs_f64());
    }
    let summary =
        crate::experiment::summary_of(metrics).with_context(|| format!("{}: no summary line", metrics.display()))?;
    let _ = std::fs::remove_file(metrics);
    Ok(summary)
}

/// The end-to-end table: tuned presets (and with the full bench, Table 1)
/// of every agent, with `--actors 0` and `--actors 2`.
fn end_to_end(quick: bool) -> Result<()> {
    use crate::bench::end_to_end::{AGENTS, Case};
    use learner::config::Preset;
    let presets: &[Preset] = if quick { &[Preset::Tuned] } else { &[Preset::Tuned, Preset::Table1] };
    let (episodes, budget) = if quick { (600, Duration::from_secs(10)) } else { (1000, Duration::from_secs(45)) };
    let mut cases = Vec::new();
    for &preset in presets {
        for algo in AGENTS {
            for actors in [0, 2] {
                cases.push(Case { algo, preset, actors });
            }
        }
    }
    let rows = crate::bench::end_to_end::measure(&cases, episodes, budget)?;
    crate::bench::end_to_end::print(&rows, episodes, budget);
    Ok(())
}

/// The table of stages.
fn stages(quick: bool, python: Option<&std::path::Path>) -> Result<()> {
    let budget = if quick { Duration::from_millis(300) } else { Duration::from_secs(2) };
    let (mut rows, env_rate) = env_rows(budget);
    let peak = matmul_peak(budget);
    rows.push(row("matmul 512×512×512 (nalgebra)", format!("{peak:.1} GFLOP/s"), "reference peak of this core"));
    rows.extend(network_rows(budget, peak)?);
    let window = budget.max(Duration::from_secs(1));
    let ingest = crate::bench::transport::ingest_processes(window, 16, 64, BenchPolicy::Random)?;
    rows.push(row(
        "transport: transitions into the learner",
        format!("{:.1} M transitions/s", ingest / 1e6),
        "2 actor processes stepping 16 Acrobot envs each, random policy, batches of 64; checked, no training",
    ));
    let alone = crate::bench::transport::ingest_processes(window, 16, 256, BenchPolicy::Synthetic)?;
    rows.push(row(
        "transport alone",
        format!("{:.1} M transitions/s", alone / 1e6),
        format!("the same 2 processes without stepping, batches of 256 ({:.1}× the above)", alone / ingest),
    ));
    rows.extend(python_actors::rows(window, python, env_rate)?);
    let dqn_params = Mlp::new(&[6, 256, 256, 3], false, 0.0)?.n_params();
    let (p50, p99) = crate::bench::transport::broadcast_latency(if quick { 100 } else { 400 })?;
    rows.push(row(
        "transport: DQN weights, publish → acted with",
        format!("p50 {p50:.0} µs, p99 {p99:.0} µs"),
        format!("{dqn_params} f32, until the later of 2 acting actor processes acts with them"),
    ));
    let (held, delivered) =
        crate::bench::transport::held_back_actor_cpu(Duration::from_secs(if quick { 1 } else { 3 }))?;
    rows.push(row(
        "idle: actor held back by credit",
        format!("{held:.1} % of a core"),
        format!("4 transitions granted every 100 ms; it delivered {delivered}"),
    ));
    let rb = ReplayBuffer::new(1_000_000, 6);
    rows.push(row(
        "replay memory, Acrobot",
        format!("{} bytes/transition", rb.bytes_per_transition()),
        "at 1 M capacity",
    ));

    let w0 = rows.iter().map(|r| r.what.chars().count()).max().unwrap_or(0);
    let w1 = rows.iter().map(|r| r.value.chars().count()).max().unwrap_or(0);
    println!("{:<w0$}  {:<w1$}  note", "stage", "figure");
    for r in &rows {
        println!("{:<w0$}  {:<w1$}  {}", r.what, r.value, r.note);
    }
    Ok(())
}
