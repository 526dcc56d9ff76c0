//! The Python rows of `launcher bench`: how close a Python actor comes to
//! the speed of the Gymnasium environment it steps, and what a second one
//! adds.
//!
//! For Gymnasium's CartPole-v1 and Acrobot-v1, in this order and each
//! measured just before its actor rows (the machine's load drifts):
//! Gymnasium's own steps per second (`python -m rl_actor gym-speed`:
//! `gym.make`, one env, `action_space.sample()`), then the transitions per
//! second the learner's inbox takes in from one Python actor of
//! [`PY_ENVS`] envs with the random policy (`--random`) and with DQN's
//! network of Table 1 (256×256, ε-greedy, a forward pass per step), each
//! with its ratio to Gymnasium's own. Then 2 Python actors on Acrobot with
//! the random policy, against one; and 1 and 2 Rust actors measured the
//! same way (built-in Acrobot, random policy) for scale.
//!
//! The interpreter is found as a run finds it (`--python`, `$RL_PYTHON`,
//! `python3`); when it cannot run the actors, or a measurement fails, the
//! rows say "skipped" with the reason, never an error of the bench.

use super::ports::{ACROBOT, BenchEnv, CARTPOLE};
use super::transport::{BenchActors, BenchPolicy, Ingest, PythonPolicy, ingest};
use super::{Row, row};
use crate::python::{Python, last_line};
use anyhow::{Context, Result, bail};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Environments per actor in these rows, Python and Rust. Per step, a
/// Python actor's loop polls credit, weights and stop, draws K actions (one
/// forward pass for DQN), checks the K results as one block and writes them
/// into the batch: work that 16 envs share (at 4, CartPole's actor made 0.7×
/// Gymnasium's own speed; at 16, 0.9×, measured with the real loop and fake
/// ports).
pub const PY_ENVS: usize = 16;

/// Transitions per published batch.
const BATCH: usize = 64;

/// How long `gym-speed` may take beyond its seconds (importing Gymnasium).
const GYM_SPEED_START_WITHIN: Duration = Duration::from_secs(60);

/// Gymnasium's own steps per second in one env.
#[derive(Debug, Clone, serde::Deserialize)]
struct GymSpeed {
    /// Steps per second.
    steps_per_s: f64,
    /// Steps per CPU second of its process (`None`: no CPU time measured).
    steps_per_cpu_s: Option<f64>,
    /// Gymnasium's version.
    gymnasium: String,
}

/// `PY -m rl_actor gym-speed ENV --seconds S`, killed if it takes a minute
/// longer than `seconds`.
fn gym_speed(py: &Python, env: BenchEnv, seconds: f64) -> Result<GymSpeed> {
    let what = format!("{} -m rl_actor gym-speed {}", py.name(), env.name);
    let mut child = Command::new(&py.program)
        .args(["-m", "rl_actor", "gym-speed", env.name, "--seconds", &seconds.to_string()])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("cannot start {what}"))?;
    // The output is a line or two: it fits the pipes, so waiting before reading cannot block the child.
    let within = Duration::from_secs_f64(seconds) + GYM_SPEED_START_WITHIN;
    let started = Instant::now();
    while child.try_wait()?.is_none() {
        if started.elapsed() >= within {
            let _ = child.kill();
            let _ = child.wait();
            bail!("{what} did not finish within {:.0} s", within.as_secs_f64());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output()?;
    if !out.status.success() {
        bail!("{what} failed ({}): {}", out.status, last_line(&String::from_utf8_lossy(&out.stderr)));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("");
    let speed: GymSpeed =
        serde_json::from_str(line).with_context(|| format!("{what} printed {line:?}, not the JSON line expected"))?;
    if !(speed.steps_per_s.is_finite() && speed.steps_per_s > 0.0) {
        bail!("{what} gave {} steps/s", speed.steps_per_s);
    }
    Ok(speed)
}

/// `rate` (per second, a process using `cpu_share` % of a core) as a
/// ratio to Gymnasium's own speed, per second and per CPU second.
fn versus_gym(rate: f64, cpu_share: f64, gym: &GymSpeed) -> String {
    let per_cpu = match gym.steps_per_cpu_s {
        Some(g) if cpu_share > 0.0 => format!(" (per CPU second {:.2}×)", rate / (cpu_share / 100.0) / g),
        _ => String::new(),
    };
    format!("{:.2}× Gymnasium's own{per_cpu}", rate / gym.steps_per_s)
}

fn figure(m: &Ingest) -> String {
    match m.rate {
        r if r >= 1e6 => format!("{:.2} M transitions/s", r / 1e6),
        r => format!("{:.1} k transitions/s", r / 1e3),
    }
}

fn py_actors(n: usize) -> String {
    format!("{n} Python actor{}", if n == 1 { "" } else { "s" })
}

/// The rows; `rust_env_rate` is the built-in Acrobot's steps per second in
/// one env (this run's), for the Gymnasium Acrobot row's comparison.
///
/// # Errors
/// The Rust actors' measurement failed (the Python side's failures are
/// rows).
pub fn rows(window: Duration, python: Option<&Path>, rust_env_rate: f64) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    let mut rust = Vec::new();
    for n in [1, 2] {
        let m = ingest(window, (n, PY_ENVS, BATCH), ACROBOT, BenchActors::Rust(BenchPolicy::Random))?;
        rows.push(row(
            format!("ingest: {n} Rust actor{}", if n == 1 { "" } else { "s" }),
            figure(&m),
            format!(
                "Acrobot-v1, K = {PY_ENVS} each, random policy, batches of {BATCH}; actors {:.0} %, learner {:.0} % \
                 of a core",
                m.actor_cpu, m.learner_cpu
            ),
        ));
        rust.push(m.rate);
    }
    let py = Python::find(python);
    if let Err(e) = python_rows(&mut rows, window, &py, &rust, rust_env_rate) {
        rows.push(row("Python actors", "skipped", format!("{e:#}")));
    }
    Ok(rows)
}

/// The Python rows, appended as they are measured.
fn python_rows(rows: &mut Vec<Row>, window: Duration, py: &Python, rust: &[f64], rust_env_rate: f64) -> Result<()> {
    py.check()?;
    let mut one_acrobot = None;
    for env in [CARTPOLE, ACROBOT] {
        let gym = gym_speed(py, env, window.as_secs_f64())?;
        let versus_rust = if env == ACROBOT {
            format!("; the Rust env is {:.0}× faster", rust_env_rate / gym.steps_per_s)
        } else {
            String::new()
        };
        let per_cpu = gym.steps_per_cpu_s.map(|r| format!(", {:.1} k per CPU second", r / 1e3)).unwrap_or_default();
        rows.push(row(
            format!("Gymnasium {} {}, 1 env (Python)", gym.gymnasium, env.gym_id),
            format!("{:.1} k steps/s", gym.steps_per_s / 1e3),
            format!("gym.make, action_space.sample() (python -m rl_actor gym-speed), this run{per_cpu}{versus_rust}"),
        ));
        for policy in [PythonPolicy::Random, PythonPolicy::Dqn] {
            let m = ingest(window, (1, PY_ENVS, BATCH), env, BenchActors::Python(py, policy))?;
            let versus_rust = if (env, policy) == (ACROBOT, PythonPolicy::Random) {
                one_acrobot = Some(m.rate);
                format!("; {:.3}× 1 Rust actor", m.rate / rust[0])
            } else {
                String::new()
            };
            rows.push(row(
                format!("Python actor, {}, {}, K = {PY_ENVS}", env.gym_id, policy.label()),
                figure(&m),
                format!(
                    "{}{versus_rust}; actor {:.0} %, learner {:.0} % of a core",
                    versus_gym(m.rate, m.actor_cpu, &gym),
                    m.actor_cpu,
                    m.learner_cpu
                ),
            ));
        }
    }
    let one = one_acrobot.context("no 1-actor Acrobot figure")?;
    let m = ingest(window, (2, PY_ENVS, BATCH), ACROBOT, BenchActors::Python(py, PythonPolicy::Random))?;
    rows.push(row(
        format!("ingest: {}, Acrobot-v1, random policy, K = {PY_ENVS} each", py_actors(2)),
        figure(&m),
        format!(
            "{:.2}× {}; {:.3}× 2 Rust actors; actors {:.0} % each, learner {:.0} % of a core ({})",
            m.rate / one,
            py_actors(1),
            m.rate / rust[1],
            m.actor_cpu,
            m.learner_cpu,
            py.name()
        ),
    ));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// An executable script standing in for the interpreter (`gym-speed` answers `body`).
    struct FakePython(PathBuf);

    impl FakePython {
        fn new(name: &str, body: &str) -> FakePython {
            let dir = std::env::temp_dir().join(format!("rl-bench-python-{}-{name}", std::process::id()));
            std::fs::create_dir_all(&dir).unwrap();
            let path = dir.join("python");
            std::fs::write(&path, format!("#!/bin/sh\n{body}\n")).unwrap();
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
            FakePython(path)
        }

        fn speed(&self) -> Result<GymSpeed> {
            let py = Python { program: self.0.clone(), source: "--python" };
            // Just written, it may be held open by a child another test thread forked (ETXTBSY).
            for _ in 0..100 {
                match gym_speed(&py, CARTPOLE, 0.1) {
                    Err(e) if format!("{e:#}").contains("Text file busy") => {
                        std::thread::sleep(Duration::from_millis(10))
                    }
                    r => return r,
                }
            }
            gym_speed(&py, CARTPOLE, 0.1)
        }
    }

    impl Drop for FakePython {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(self.0.parent().unwrap());
        }
    }

    #[test]
    fn gym_speed_reads_the_last_json_line_and_is_asked_for_the_env() {
        let fake = FakePython::new(
            "good",
            r#"[ "$*" = "-m rl_actor gym-speed gym:CartPole-v1 --seconds 0.1" ] || { echo "args: $*" >&2; exit 3; }
echo 'a warning'
echo '{"env": "gym:CartPole-v1", "gymnasium": "1.4.0", "steps_per_s": 81000.5, "steps_per_cpu_s": null}'"#,
        );
        let s = fake.speed().unwrap();
        assert_eq!((s.steps_per_s, s.steps_per_cpu_s, s.gymnasium.as_str()), (81000.5, None, "1.4.0"));
    }

    #[test]
    fn a_failing_or_garbled_gym_speed_is_an_error_saying_so() {
        let fake = FakePython::new("fails", "echo 'Traceback ...' >&2; echo 'EnvError: no such env' >&2; exit 2");
        let err = format!("{:#}", fake.speed().unwrap_err());
        assert!(err.contains("-m rl_actor gym-speed gym:CartPole-v1 failed (exit status: 2): EnvError: no such env"));
        let fake = FakePython::new("garbled", "echo 'not json'");
        let err = format!("{:#}", fake.speed().unwrap_err());
        assert!(err.contains(r#"printed "not json", not the JSON line expected"#), "{err}");
        let fake = FakePython::new("zero", r#"echo '{"gymnasium": "1.4.0", "steps_per_s": 0.0}'"#);
        let err = format!("{:#}", fake.speed().unwrap_err());
        assert!(err.ends_with("gave 0 steps/s"), "{err}");
    }

    #[test]
    fn a_missing_interpreter_skips_the_python_rows_with_the_reason() {
        let py = Python { program: "/nonexistent/python9".into(), source: "$RL_PYTHON" };
        let mut rows = Vec::new();
        let err = python_rows(&mut rows, Duration::from_millis(100), &py, &[1.0, 1.0], 1.0).unwrap_err();
        assert!(format!("{err:#}").starts_with("cannot run the Python interpreter /nonexistent/python9"), "{err:#}");
        assert!(rows.is_empty());
    }

    /// With `$RL_PYTHON` (an interpreter with rl_actor): Gymnasium's own
    /// speed, and a DQN-acting Python actor on CartPole delivering through
    /// the real inbox with nothing rejected (4 observations, 2 actions).
    #[test]
    fn a_real_python_actor_acts_with_the_dqn_network_on_cartpole() {
        let Some(program) = std::env::var_os(crate::python::PYTHON_VAR).filter(|v| !v.is_empty()) else {
            eprintln!("skipped: {} is not set", crate::python::PYTHON_VAR);
            return;
        };
        let py = Python { program: program.into(), source: "$RL_PYTHON" };
        let gym = gym_speed(&py, CARTPOLE, 0.2).unwrap();
        assert!(gym.steps_per_s > 1000.0 && gym.steps_per_cpu_s.is_some_and(|r| r > 1000.0), "{gym:?}");
        let m =
            ingest(Duration::from_millis(300), (1, 4, BATCH), CARTPOLE, BenchActors::Python(&py, PythonPolicy::Dqn))
                .unwrap();
        assert!(m.rate > 0.0 && m.actor_cpu > 0.0, "{m:?}");
    }

    #[test]
    fn ratios_to_gymnasium_per_second_and_per_cpu_second() {
        let gym = GymSpeed { steps_per_s: 100.0, steps_per_cpu_s: Some(200.0), gymnasium: "1".into() };
        // 80/s at 50 % of a core is 160 per CPU second: 0.8× per CPU second.
        assert_eq!(versus_gym(80.0, 50.0, &gym), "0.80× Gymnasium's own (per CPU second 0.80×)");
        let gym = GymSpeed { steps_per_cpu_s: None, ..gym };
        assert_eq!(versus_gym(80.0, 50.0, &gym), "0.80× Gymnasium's own");
    }
}
