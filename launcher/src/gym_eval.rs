//! `launcher eval --env gym:<Id>`: a saved policy plays greedily through
//! Gymnasium, driving `python -m rl_actor serve ENV` over its stdin/stdout
//! (the JSON-lines protocol of [`crate::env_driver`], without `state`).
//!
//! The first reset carries the seed (`env.reset(seed=S)`), later ones
//! continue the environment's generator, as Gymnasium's own evaluation loops
//! do. Every answer is awaited at most [`REPLY_WITHIN`], an episode is at most
//! [`MAX_EPISODE_STEPS`] steps, and a server that dies, answers with an error
//! or with something else than the protocol is a clear error; the server is
//! killed when the evaluation ends either way.

use crate::python::{Python, last_line};
use anyhow::{Context, bail};
use learner::env_name::EnvName;
use learner::policy_file::SavedPolicy;
use rlcore::nn::{Mlp, Workspace};
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::Duration;

/// How long one answer of the server may take (the first includes starting
/// Python and importing Gymnasium).
pub const REPLY_WITHIN: Duration = Duration::from_secs(60);

/// The longest episode played before giving up (an environment without a
/// time limit could run forever).
pub const MAX_EPISODE_STEPS: u64 = 1_000_000;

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

/// The server process, killed when dropped.
struct Server {
    child: Child,
    stdin: ChildStdin,
    lines: Receiver<std::io::Result<String>>,
    stderr: Option<std::thread::JoinHandle<String>>,
    what: String,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Server {
    fn start(py: &Python, env: &EnvName, gym_modules: &[String]) -> anyhow::Result<Server> {
        let mut cmd = Command::new(&py.program);
        cmd.args(["-m", "rl_actor", "serve", env.as_str()]);
        for m in gym_modules {
            cmd.args(["--gym-module", m]);
        }
        let mut child = cmd
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .with_context(|| format!("cannot run the Python interpreter {}", py.name()))?;
        let (Some(stdin), Some(stdout), Some(mut stderr)) =
            (child.stdin.take(), child.stdout.take(), child.stderr.take())
        else {
            bail!("cannot talk to {} -m rl_actor serve (no pipes)", py.name());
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
        Ok(Server { child, stdin, lines, stderr: Some(stderr), what: format!("{} -m rl_actor serve {env}", py.name()) })
    }

    /// Why the server stopped answering: its exit and last words.
    fn died(mut self, how: &str) -> anyhow::Error {
        let _ = self.child.kill();
        let status = self.child.wait().map(|s| s.to_string()).unwrap_or_else(|e| e.to_string());
        let words = self.stderr.take().and_then(|h| h.join().ok()).unwrap_or_default();
        anyhow::anyhow!("{}: {how} ({status}; its last message: {})", self.what, last_line(&words))
    }

    fn ask(mut self, request: &str) -> Result<(Server, Reply), anyhow::Error> {
        if writeln!(self.stdin, "{request}").and_then(|()| self.stdin.flush()).is_err() {
            return Err(self.died("it closed its input"));
        }
        let line = match self.lines.recv_timeout(REPLY_WITHIN) {
            Ok(Ok(line)) => line,
            Ok(Err(e)) => return Err(self.died(&format!("cannot read its answer: {e}"))),
            Err(RecvTimeoutError::Timeout) => {
                return Err(self.died(&format!("no answer within {} s", REPLY_WITHIN.as_secs())));
            }
            Err(RecvTimeoutError::Disconnected) => return Err(self.died("it ended without answering")),
        };
        match serde_json::from_str::<Reply>(&line) {
            Ok(Reply { error: Some(e), .. }) => Err(anyhow::anyhow!("{}: {e} (asked {request})", self.what)),
            Ok(r) => Ok((self, r)),
            Err(e) => Err(anyhow::anyhow!("{}: answered {line:?} to {request}, not the protocol: {e}", self.what)),
        }
    }
}

/// The observation of `reply` as `f32`s, checked to be `obs_dim` finite values.
fn observation(reply: &Reply, obs_dim: usize, into: &mut [f32]) -> anyhow::Result<()> {
    let Some(obs) = &reply.obs else { bail!("an answer without \"obs\"") };
    if obs.len() != obs_dim {
        bail!("an observation of {} values, the policy takes {obs_dim}", obs.len());
    }
    for (x, v) in into.iter_mut().zip(obs) {
        match v {
            Some(v) if v.is_finite() => *x = *v as f32,
            _ => bail!("a non-finite observation value"),
        }
    }
    Ok(())
}

/// Returns of `episodes` greedy episodes of `policy` (whose network is `net`)
/// in Gymnasium's `env`, the first reset seeded with `seed`.
///
/// # Errors
/// The server cannot start, dies, answers outside the protocol, or an
/// episode runs past [`MAX_EPISODE_STEPS`].
pub fn evaluate(
    py: &Python,
    env: &EnvName,
    gym_modules: &[String],
    policy: &SavedPolicy,
    net: &Mlp,
    episodes: usize,
    seed: u64,
) -> anyhow::Result<Vec<f64>> {
    let obs_dim = net.sizes()[0];
    let mut server = Server::start(py, env, gym_modules)?;
    let what = server.what.clone();
    let bad = |e: anyhow::Error| anyhow::anyhow!("{what}: {e}");
    let mut obs = vec![0.0f32; obs_dim];
    let mut ws = Workspace::default();
    let mut returns = Vec::with_capacity(episodes);
    for episode in 0..episodes {
        let reset =
            if episode == 0 { format!("{{\"cmd\":\"reset\",\"seed\":{seed}}}") } else { "{\"cmd\":\"reset\"}".into() };
        let (s, reply) = server.ask(&reset)?;
        server = s;
        observation(&reply, obs_dim, &mut obs).map_err(bad)?;
        let mut ret = 0.0;
        let mut steps = 0u64;
        loop {
            let action = policy.greedy(net, &obs, &mut ws);
            let (s, reply) = server.ask(&format!("{{\"cmd\":\"step\",\"action\":{action}}}"))?;
            server = s;
            observation(&reply, obs_dim, &mut obs).map_err(bad)?;
            let (Some(Some(reward)), Some(terminated), Some(truncated)) =
                (reply.reward, reply.terminated, reply.truncated)
            else {
                return Err(bad(anyhow::anyhow!("a step's answer without a finite reward, terminated and truncated")));
            };
            ret += reward;
            steps += 1;
            if terminated || truncated {
                break;
            }
            if steps >= MAX_EPISODE_STEPS {
                return Err(bad(anyhow::anyhow!(
                    "episode {} ran {MAX_EPISODE_STEPS} steps without ending: does the environment have a time limit?",
                    episode + 1
                )));
            }
        }
        returns.push(ret);
    }
    Ok(returns)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;
    use std::path::PathBuf;

    /// A stand-in interpreter: a shell script that ignores its arguments.
    fn fake_python(name: &str, script: &str) -> (Python, PathBuf) {
        let dir = std::env::temp_dir().join(format!("rl-gym-eval-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("python");
        std::fs::write(&path, format!("#!/bin/sh\n{script}\n")).unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
        (Python { program: path, source: "--python" }, dir)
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

    fn play(name: &str, script: &str, episodes: usize) -> (anyhow::Result<Vec<f64>>, PathBuf) {
        let (py, dir) = fake_python(name, script);
        let (p, net) = policy();
        // A script just written may be held open for writing by a child another
        // test thread forked meanwhile (ETXTBSY): try again.
        for _ in 0..100 {
            let r = evaluate(&py, &"gym:Fake-v0".parse().unwrap(), &[], &p, &net, episodes, 3);
            if !matches!(&r, Err(e) if format!("{e:#}").contains("Text file busy")) {
                return (r, dir);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        panic!("{} stayed busy", py.program.display());
    }

    #[test]
    fn episodes_are_played_over_the_protocol() {
        // Resets answer obs [0, 1]; the greedy action (1) is echoed back as
        // the reward; every second step ends the episode.
        let script = r#"n=0
while read -r line; do
  case "$line" in
    *reset*) echo '{"obs":[0.0,1.0]}' ;;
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
            ("short", "read -r line; echo '{\"obs\":[0.0]}'", "an observation of 1 values, the policy takes 2"),
            ("nan", "read -r line; echo '{\"obs\":[null,1.0]}'", "a non-finite observation value"),
        ];
        for (name, script, expected) in cases {
            let (returns, dir) = play(name, script, 1);
            let err = format!("{:#}", returns.unwrap_err());
            assert!(err.contains(expected), "{name}: {err}");
            assert!(err.contains("-m rl_actor serve gym:Fake-v0"), "{name}: {err}");
            std::fs::remove_dir_all(dir).unwrap();
        }
    }
}
