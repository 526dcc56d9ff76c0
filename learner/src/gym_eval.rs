//! Greedy episodes of a saved policy in a Gymnasium environment: the
//! `gym:` side of `launcher eval` and of a run's `--eval-every`, driving
//! `python -m rl_actor serve ENV` over its stdin/stdout (the JSON-lines
//! protocol of `launcher env`, without `state`).
//!
//! An evaluation's first reset carries its seed (`env.reset(seed=S)`), later
//! ones continue the environment's generator, as Gymnasium's own evaluation
//! loops do; so every evaluation of a run starts from the same states, as
//! the built-in environments' evaluations do. A [`Served`] environment is
//! started once and kept for a run's evaluations (importing Gymnasium takes
//! about a second). Every answer is awaited at most [`REPLY_WITHIN`], an
//! episode is at most [`MAX_EPISODE_STEPS`] steps, and a server that dies,
//! answers with an error or with something else than the protocol is a
//! [`ServeError`] naming it; the server is killed when dropped. One that
//! does not answer in time is asked where it is first (SIGUSR1, on which
//! `rl_actor` prints its stack), and the error names the line it hung at.

use crate::env_name::EnvName;
use crate::policy_file::SavedPolicy;
use rlcore::nn::{Mlp, Workspace};
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::Duration;

/// How long one answer of the server may take (the first includes starting
/// Python and importing Gymnasium).
pub const REPLY_WITHIN: Duration = Duration::from_secs(60);

/// The signal on which `rl_actor` (an actor or a server) prints every
/// thread's Python stack to stderr (`faulthandler`; its `WHERE_SIGNAL`).
pub const PYTHON_WHERE_SIGNAL: libc::c_int = libc::SIGUSR1;

/// How long a Python process sent [`PYTHON_WHERE_SIGNAL`] is given to print
/// its stack before it is killed.
pub const WHERE_WAIT: Duration = Duration::from_millis(300);

/// The longest episode played before giving up (an environment without a
/// time limit could run forever).
pub const MAX_EPISODE_STEPS: u64 = 1_000_000;

/// Where a `gym:` environment is served from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GymServe {
    /// The Python interpreter (with `rl_actor` and Gymnasium installed).
    pub python: PathBuf,
    /// How messages name it: the path, and where it came from.
    pub python_name: String,
    /// Modules imported before `gymnasium.make` (`--gym-module`).
    pub modules: Vec<String>,
    /// How long one answer may take ([`REPLY_WITHIN`]).
    pub reply_within: Duration,
}

/// The environment variable naming the interpreter when `--python` is not given.
pub const PYTHON_VAR: &str = "RL_PYTHON";

/// The Python interpreter to use: `flag` (`--python`), else `$RL_PYTHON` if
/// set and not empty, else `python3`; with where it came from.
pub fn find_python(flag: Option<&Path>) -> (PathBuf, &'static str) {
    match (flag, std::env::var_os(PYTHON_VAR).filter(|v| !v.is_empty())) {
        (Some(p), _) => (p.to_path_buf(), "--python"),
        (None, Some(v)) => (PathBuf::from(v), "$RL_PYTHON"),
        (None, None) => (PathBuf::from("python3"), "python3 on PATH"),
    }
}

impl GymServe {
    /// The interpreter [`find_python`] gives for `flag`, importing `modules`.
    pub fn find(flag: Option<&Path>, modules: &[String]) -> GymServe {
        let (python, source) = find_python(flag);
        let python_name = format!("{} ({source})", python.display());
        GymServe { python, python_name, modules: modules.to_vec(), reply_within: REPLY_WITHIN }
    }
}

/// The served environment failed: who (`python -m rl_actor serve ENV`) and why.
#[derive(Debug, thiserror::Error)]
#[error("{what}: {why}")]
pub struct ServeError {
    what: String,
    why: String,
}

/// One answer of the server.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Reply {
    obs: Option<Vec<Option<f64>>>,
    reward: Option<Option<f64>>,
    terminated: Option<bool>,
    truncated: Option<bool>,
    error: Option<String>,
}

/// A running `python -m rl_actor serve ENV`, killed when dropped.
pub struct Served {
    child: Child,
    stdin: ChildStdin,
    lines: Receiver<std::io::Result<String>>,
    stderr: Option<std::thread::JoinHandle<String>>,
    what: String,
    reply_within: Duration,
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The last line of `text` that is not blank (what a failing Python
/// process said last: its exception), or "no message".
pub fn last_line(text: &str) -> String {
    text.lines().rev().map(str::trim).find(|l| !l.is_empty()).unwrap_or("no message").to_string()
}

/// The innermost frame of the last stack `faulthandler` printed in `text`
/// (the line after its "(most recent call first):"), if it printed one.
pub fn hung_at(text: &str) -> Option<String> {
    let (_, after) = text.rsplit_once("(most recent call first):")?;
    after.lines().map(str::trim).find(|l| !l.is_empty()).map(str::to_string)
}

impl Served {
    /// Start serving `env`.
    ///
    /// # Errors
    /// The interpreter cannot be run.
    pub fn start(serve: &GymServe, env: &EnvName) -> Result<Served, ServeError> {
        let what = format!("{} -m rl_actor serve {env}", serve.python_name);
        let mut cmd = Command::new(&serve.python);
        cmd.args(["-m", "rl_actor", "serve", env.as_str()]);
        for m in &serve.modules {
            cmd.args(["--gym-module", m]);
        }
        let spawned = cmd.stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn();
        let mut child = spawned
            .map_err(|e| ServeError { what: what.clone(), why: format!("cannot run the Python interpreter: {e}") })?;
        let (Some(stdin), Some(stdout), Some(mut stderr)) =
            (child.stdin.take(), child.stdout.take(), child.stderr.take())
        else {
            let _ = child.kill();
            let _ = child.wait();
            return Err(ServeError { what, why: "no pipes to talk to it".into() });
        };
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let stderr = std::thread::spawn(move || {
            let mut text = String::new();
            let _ = stderr.read_to_string(&mut text);
            text
        });
        Ok(Served { child, stdin, lines, stderr: Some(stderr), what, reply_within: serve.reply_within })
    }

    fn error(&self, why: impl Into<String>) -> ServeError {
        ServeError { what: self.what.clone(), why: why.into() }
    }

    /// Whether the server still runs (after an error: one it answered, not
    /// its death).
    fn serving(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// Why the server stopped answering: its exit and last words.
    fn died(&mut self, how: &str) -> ServeError {
        let (status, words) = self.reap();
        self.error(format!("{how} ({status}; its last message: {})", last_line(&words)))
    }

    /// The server did not answer in time: asked where it is, then killed.
    fn hung(&mut self) -> ServeError {
        if let Ok(pid) = libc::pid_t::try_from(self.child.id()) {
            // SAFETY: kill(2) takes plain integers; the pid is our child's, not yet reaped.
            unsafe { libc::kill(pid, PYTHON_WHERE_SIGNAL) };
            std::thread::sleep(WHERE_WAIT);
        }
        let (status, words) = self.reap();
        let at = hung_at(&words)
            .map_or_else(|| format!("its last message: {}", last_line(&words)), |f| format!("it hung at {f}"));
        self.error(format!("no answer within {:.1} s ({status}; {at})", self.reply_within.as_secs_f64()))
    }

    /// Kill the server (if it still runs) and wait for it: its exit status
    /// and everything it wrote to stderr.
    fn reap(&mut self) -> (String, String) {
        let _ = self.child.kill();
        let status = self.child.wait().map(|s| s.to_string()).unwrap_or_else(|e| e.to_string());
        let words = self.stderr.take().and_then(|h| h.join().ok()).unwrap_or_default();
        (status, words)
    }

    fn ask(&mut self, request: &str) -> Result<Reply, ServeError> {
        if writeln!(self.stdin, "{request}").and_then(|()| self.stdin.flush()).is_err() {
            return Err(self.died("it closed its input"));
        }
        let line = match self.lines.recv_timeout(self.reply_within) {
            Ok(Ok(line)) => line,
            Ok(Err(e)) => return Err(self.died(&format!("cannot read its answer: {e}"))),
            Err(RecvTimeoutError::Timeout) => return Err(self.hung()),
            Err(RecvTimeoutError::Disconnected) => return Err(self.died("it ended without answering")),
        };
        match serde_json::from_str::<Reply>(&line) {
            Ok(Reply { error: Some(e), .. }) => Err(self.error(format!("{e} (asked {request})"))),
            Ok(r) => Ok(r),
            Err(e) => Err(self.error(format!("answered {line:?} to {request}, not the protocol: {e}"))),
        }
    }

    /// The observation of `reply` as `f32`s, checked to be `into.len()` finite values.
    fn observation(&self, reply: &Reply, into: &mut [f32]) -> Result<(), ServeError> {
        let Some(obs) = &reply.obs else { return Err(self.error("an answer without \"obs\"")) };
        if obs.len() != into.len() {
            return Err(self.error(format!("an observation of {} values, the policy takes {}", obs.len(), into.len())));
        }
        for (x, v) in into.iter_mut().zip(obs) {
            match v {
                Some(v) if v.is_finite() => *x = *v as f32,
                _ => return Err(self.error("a non-finite observation value")),
            }
        }
        Ok(())
    }

    /// Whether the served environment fits a policy of `obs_dim` inputs and
    /// `n_actions` actions: one reset (which also makes the environment, so
    /// one that cannot be made is found before anything depends on it), one
    /// step with the action after the last, then one with the last.
    /// `Some(why)` when it does not fit: its observations have another
    /// length, it took the action after the last (it has more actions), or it
    /// refused the last. (An
    /// evaluation's first reset carries its own seed, so this changes none
    /// of its episodes.)
    ///
    /// # Errors
    /// The server cannot make or reset the environment, or answers a
    /// non-finite observation.
    pub fn misfit(&mut self, obs_dim: usize, n_actions: usize) -> Result<Option<String>, ServeError> {
        let reply = self.ask("{\"cmd\":\"reset\"}")?;
        let len = reply.obs.as_ref().map(Vec::len).ok_or_else(|| self.error("an answer without \"obs\""))?;
        if len != obs_dim {
            return Ok(Some(format!("its observations have {len} values")));
        }
        self.observation(&reply, &mut vec![0.0; obs_dim])?;
        let step = |a: usize| format!("{{\"cmd\":\"step\",\"action\":{a}}}");
        // One action past the policy's must be refused: an env with more
        // actions would take the policy's indices with other meanings (a
        // policy of 5 torques on 7).
        match self.ask(&step(n_actions)) {
            Ok(_) => return Ok(Some(format!("it takes action {n_actions} too: it has more actions"))),
            Err(e) if !self.serving() => return Err(e),
            Err(_) => {}
        }
        let last = n_actions.saturating_sub(1);
        match self.ask(&step(last)) {
            Ok(_) => Ok(None),
            // Refused by a server that serves on; one that died is not a misfit.
            Err(e) if self.serving() => Ok(Some(format!("a step with action {last} was refused: {}", e.why))),
            Err(e) => Err(e),
        }
    }

    /// Returns of `episodes` greedy episodes of `policy` (whose network is
    /// `net`), the first reset seeded with `seed`.
    ///
    /// # Errors
    /// The server dies, answers outside the protocol, or an episode runs past
    /// [`MAX_EPISODE_STEPS`].
    pub fn play(
        &mut self,
        policy: &SavedPolicy,
        net: &Mlp,
        episodes: usize,
        seed: u64,
    ) -> Result<Vec<f64>, ServeError> {
        let mut obs = vec![0.0f32; net.sizes()[0]];
        let mut ws = Workspace::default();
        let mut returns = Vec::with_capacity(episodes);
        for episode in 0..episodes {
            let reset = if episode == 0 {
                format!("{{\"cmd\":\"reset\",\"seed\":{seed}}}")
            } else {
                "{\"cmd\":\"reset\"}".into()
            };
            let reply = self.ask(&reset)?;
            self.observation(&reply, &mut obs)?;
            let mut ret = 0.0;
            let mut steps = 0u64;
            loop {
                let action = policy.greedy(net, &obs, &mut ws);
                let reply = self.ask(&format!("{{\"cmd\":\"step\",\"action\":{action}}}"))?;
                self.observation(&reply, &mut obs)?;
                let (Some(Some(reward)), Some(terminated), Some(truncated)) =
                    (reply.reward, reply.terminated, reply.truncated)
                else {
                    return Err(self.error("a step's answer without a finite reward, terminated and truncated"));
                };
                if !reward.is_finite() {
                    return Err(self.error(format!("a non-finite reward {reward}")));
                }
                ret += reward;
                steps += 1;
                if terminated || truncated {
                    break;
                }
                if steps >= MAX_EPISODE_STEPS {
                    return Err(self.error(format!(
                        "episode {} ran {MAX_EPISODE_STEPS} steps without ending: does the environment have a time limit?",
                        episode + 1
                    )));
                }
            }
            returns.push(ret);
        }
        Ok(returns)
    }
}

/// [`Served::play`] on a server started for it and stopped after.
///
/// # Errors
/// See [`Served::start`] and [`Served::play`].
pub fn evaluate(
    serve: &GymServe,
    env: &EnvName,
    policy: &SavedPolicy,
    net: &Mlp,
    episodes: usize,
    seed: u64,
) -> Result<Vec<f64>, ServeError> {
    let mut served = Served::start(serve, env)?;
    let (obs_dim, n) = (net.sizes()[0], policy.n_actions as usize);
    if let Some(why) = served.misfit(obs_dim, n)? {
        return Err(served.error(format!("a policy of {obs_dim} observations and {n} actions does not fit: {why}")));
    }
    served.play(policy, net, episodes, seed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    /// A stand-in interpreter: a shell script that ignores its arguments.
    fn fake_python(name: &str, script: &str) -> (GymServe, PathBuf) {
        let dir = std::env::temp_dir().join(format!("rl-gym-eval-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("python");
        std::fs::write(&path, format!("#!/bin/sh\n{script}\n")).unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
        let name = format!("{} (--python)", path.display());
        let reply_within = Duration::from_secs(2);
        (GymServe { python: path, python_name: name, modules: vec![], reply_within }, dir)
    }

    fn policy() -> (SavedPolicy, Mlp) {
        let p = SavedPolicy {
            algo: "dqn".into(),
            env: "gym:Fake-v0".into(),
            layer_sizes: vec![2, 2],
            bias: false,
            n_actions: 2,
            params: vec![1.0, 0.0, 0.0, 1.0],
            activation: rlcore::nn::Activation::Relu,
        };
        let net = p.network().unwrap();
        (p, net)
    }

    fn play(name: &str, script: &str, episodes: usize) -> (Result<Vec<f64>, ServeError>, PathBuf) {
        let (serve, dir) = fake_python(name, script);
        let (p, net) = policy();
        // A script just written may be held open for writing by a child another
        // test thread forked meanwhile (ETXTBSY): try again.
        for _ in 0..100 {
            let r = evaluate(&serve, &"gym:Fake-v0".parse().unwrap(), &p, &net, episodes, 3);
            if !matches!(&r, Err(e) if e.to_string().contains("Text file busy")) {
                return (r, dir);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        panic!("{} stayed busy", serve.python.display());
    }

    #[test]
    fn episodes_are_played_over_the_protocol() {
        // Resets answer obs [0, 1]; the greedy action (1) is echoed back as
        // the reward; every second step ends the episode. Only the first
        // reset carries the seed.
        let script = r#"n=0
while read -r line; do
  case "$line" in
    *'"seed":3'*) n=0; echo '{"obs":[0.0,1.0]}' ;;
    *seed*) echo '{"error":"wrong seed"}' ;;
    *reset*) n=0; echo '{"obs":[0.0,1.0]}' ;;
    *'"action":1'*) n=$((n+1)); if [ $((n % 2)) -eq 0 ]; then t=true; else t=false; fi
      echo "{\"obs\":[0.0,1.0],\"reward\":1.0,\"terminated\":$t,\"truncated\":false}" ;;
    *) echo '{"error":"wrong action"}' ;;
  esac
done"#;
        let (returns, dir) = play("ok", script, 3);
        assert_eq!(returns.unwrap(), [2.0, 2.0, 2.0]);
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_dead_or_misbehaving_server_is_a_clear_error() {
        let cases = [
            // Found dead when writing (it closed its input) or reading (it ended without answering).
            (
                "dead",
                "echo 'Traceback: gym:Fake-v0 unknown' >&2; exit 2",
                "exit status: 2; its last message: Traceback: gym:Fake-v0 unknown",
            ),
            ("error", "read -r line; echo '{\"error\":\"no such env\"}'", "no such env"),
            ("garbage", "read -r line; echo 'hello'", "not the protocol"),
            // Dead at the probe's step: an error of the server, not a policy that does not fit.
            ("dies at the step", "read -r line; echo '{\"obs\":[0.0,1.0]}'; read -r line; exit 3", "exit status: 3"),
            ("short", "read -r line; echo '{\"obs\":[0.0]}'", "does not fit: its observations have 1 values"),
            (
                "fewer actions",
                "read -r line; echo '{\"obs\":[0.0,1.0]}'; while read -r line; do echo '{\"error\":\"action 1 not in Discrete(1)\"}'; done",
                "a policy of 2 observations and 2 actions does not fit: a step with action 1 was refused: action 1 not in Discrete(1)",
            ),
            (
                "more actions",
                "read -r line; echo '{\"obs\":[0.0,1.0]}'; while read -r line; do echo '{\"obs\":[0.0,1.0],\"reward\":0.0,\"terminated\":false,\"truncated\":false}'; done",
                "a policy of 2 observations and 2 actions does not fit: it takes action 2 too: it has more actions",
            ),
            ("nan", "read -r line; echo '{\"obs\":[null,1.0]}'", "a non-finite observation value"),
            // Hung: asked where it is (as rl_actor's faulthandler answers SIGUSR1), then killed.
            (
                "hung",
                "trap 'echo \"Current thread 0x1 (most recent call first):\" >&2; echo \"  File \\\"fake_env.py\\\", line 7 in step\" >&2' USR1; read -r line; while :; do sleep 0.05; done",
                "no answer within 2.0 s (signal: 9 (SIGKILL); it hung at File \"fake_env.py\", line 7 in step)",
            ),
        ];
        for (name, script, expected) in cases {
            let (returns, dir) = play(name, script, 1);
            let err = returns.unwrap_err().to_string();
            assert!(err.contains(expected), "{name}: {err}");
            assert!(err.contains("-m rl_actor serve gym:Fake-v0"), "{name}: {err}");
            assert_eq!(
                err.contains("does not fit"),
                ["short", "fewer actions", "more actions"].contains(&name),
                "{name}: {err}"
            );
            std::fs::remove_dir_all(dir).unwrap();
        }
    }

    #[test]
    fn the_last_line_is_the_last_that_is_not_blank() {
        assert_eq!(last_line("a\nValueError: x\n\n  "), "ValueError: x");
        assert_eq!(last_line(""), "no message");
        let stack = "Current thread 0x7f (most recent call first):\n  File \"my_env.py\", line 11 in step\n  \
                     File \"gymnasium/core.py\", line 342 in step\n";
        assert_eq!(hung_at(stack).as_deref(), Some("File \"my_env.py\", line 11 in step"));
        assert_eq!(hung_at("Traceback (most recent call last):\nValueError: x"), None);
    }
}
