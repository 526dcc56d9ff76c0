//! The remote-actor rows of `launcher bench` (`--only remote`): what the
//! bridges (`bridge home` on the learner's host, `bridge away` on a remote
//! one, zenoh with mutual TLS between them) cost against actors on the
//! learner's own host, measured the same way for both in the same run.
//!
//! - Transitions per second into the learner from 2 actors stepping Acrobot
//!   with a random policy (16 envs each, batches of 64; checked, no
//!   training): 2 local actors, then 2 remote ones over the bridges; with
//!   each bridge's CPU seconds per million transitions (`/proc/PID/stat`);
//!   then the transport alone, the same actors not stepping (batches of 256).
//! - Weights publish → acted with (the later of 2 acting actors, DQN's
//!   256×256 network, each actor timing it against the publish time in the
//!   weights header): local actors, remote ones at full loopback speed, and
//!   remote ones with the loopback capped to 1 Gbit/s (`tc … tbf`), beside
//!   that link's floor, the weights' bytes over its bandwidth.
//!
//! Two hosts on one machine, as `tests/tests/remote.rs` makes them: this
//! process starts itself again (`launcher bench --only remote`, with
//! [`INSIDE`] set to its working directory) in a private network namespace
//! whose loopback carries all the traffic and a private mount namespace (its
//! own `/dev/shm` and `/tmp`): there it plays the learner's side (the real
//! inbox, credit grants, weights publisher and spec, as the transport rows
//! do) with its local actors and the learner's bridge; the remote host is a
//! second mount namespace inside the first, with the remote bridge and its
//! actors. Certificates are made with `openssl` as `deploy/two-hosts.md`
//! shows, in a directory beside this binary (every namespace sees it), and
//! removed at the end. It needs root (`unshare`); where that is refused, or
//! `openssl`, `ip` or `tc` is missing, the rows say why and are skipped —
//! never an error of the rest of the bench.

use super::ports::{ACROBOT, LearnerPorts};
use super::transport::{acted_with_latencies_us, cpu_seconds};
use super::{Row, row};
use anyhow::{Context, Result, anyhow, bail};
use protocol::WeightsHeader;
use rlcore::nn::Mlp;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Set (to the working directory) in the process started inside the
/// namespaces: it measures instead of starting itself again.
pub const INSIDE: &str = "RL_BENCH_REMOTE_INSIDE";

/// Set to keep the working directory (the processes' logs) after a run
/// where every row succeeded; it is always kept after a failure.
pub const KEEP: &str = "RL_BENCH_REMOTE_KEEP";

/// Actors per row, local or remote.
const ACTORS: usize = 2;

/// Environments per actor and transitions per batch in the ingest rows (as
/// the transport row "transitions into the learner").
const INGEST_SHAPE: (usize, usize) = (16, 64);

/// The same without stepping (the transport alone), as the transport row
/// "transport alone".
const ALONE_SHAPE: (usize, usize) = (16, 256);

/// Environments per actor and transitions per batch in the weights rows (as
/// the transport row "DQN weights, publish → acted with").
const WEIGHTS_SHAPE: (usize, usize) = (4, 64);

/// The bridges' `--realtime` in the rows that use it.
const REALTIME: u32 = 10;

/// Credit granted ahead of consumption in the ingest rows.
const INGEST_SLACK: u64 = 2048;

/// The port the learner's bridge listens on (in the namespace's own loopback).
const PORT: u16 = 17447;

/// How long a row's actors may take to deliver their first transitions.
const START_WITHIN: Duration = Duration::from_secs(60);

/// The shaping of the capped rows, as the issue gives it.
const TBF: &[&str] =
    &["qdisc", "add", "dev", "lo", "root", "tbf", "rate", "1gbit", "burst", "32kbit", "latency", "50ms"];

/// The capped link's bandwidth, bits per second.
const CAPPED_BPS: f64 = 1e9;

/// The rows: measured in the namespaces, or one row saying why not.
pub fn run(quick: bool) -> Result<()> {
    if let Some(dir) = std::env::var_os(INSIDE) {
        let rows = inside(Path::new(&dir), quick);
        print(&rows);
        if rows.iter().any(|r| r.value == "failed") {
            // The logs the failed rows point at stay.
            let _ = std::fs::write(Path::new(&dir).join("failed"), "");
        }
        return Ok(());
    }
    match outside(quick) {
        // A Ctrl-C ends the benchmark, not just this part of it.
        Err(why) if bridge::signals::requested() => Err(why),
        Err(why) => {
            print(&[row("remote actors", "skipped", format!("{why:#}"))]);
            Ok(())
        }
        Ok(()) => Ok(()),
    }
}

fn print(rows: &[Row]) {
    let w0 = rows.iter().map(|r| r.what.chars().count()).max().unwrap_or(0);
    let w1 = rows.iter().map(|r| r.value.chars().count()).max().unwrap_or(0);
    println!("{:<w0$}  {:<w1$}  note", "remote actors (two hosts on this machine)", "figure");
    for r in rows {
        println!("{:<w0$}  {:<w1$}  {}", r.what, r.value, r.note);
    }
}

/// Check what the rows need, make the certificates, and start this binary
/// again inside the namespaces (it prints the rows).
fn outside(quick: bool) -> Result<()> {
    let exe = std::env::current_exe().context("cannot find the launcher's own path")?;
    for bin in ["bridge", "actor"] {
        crate::run::sibling(bin)?;
    }
    let namespaces = Command::new("unshare")
        .args(["-n", "-m", "--propagation", "private", "true"])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !namespaces {
        bail!(
            "`unshare -n -m` was refused (needs root): two hosts on one machine need private network and mount namespaces"
        );
    }
    for (tool, arg) in [("openssl", "version"), ("ip", "-V"), ("tc", "-V")] {
        if Command::new(tool).arg(arg).stdout(Stdio::null()).stderr(Stdio::null()).status().is_err() {
            bail!(
                "{tool} is not installed (certificates need openssl, the namespace's loopback ip, the capped link tc)"
            );
        }
    }
    let dir = exe.with_file_name(format!("remote-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let result = (|| {
        certificates(&dir)?;
        let mut cmd = Command::new("timeout");
        cmd.args(["-s", "KILL", if quick { "240" } else { "600" }, "unshare", "-n", "-m", "--propagation", "private"]);
        cmd.args([
            "sh",
            "-c",
            "ip link set lo up && mount -t tmpfs tmpfs /dev/shm && mount -t tmpfs tmpfs /tmp && exec \"$0\" \"$@\"",
        ]);
        cmd.arg(&exe).args(["bench", "--only", "remote"]);
        if quick {
            cmd.arg("--quick");
        }
        let status = wait_or_stop(cmd.env(INSIDE, &dir).stdin(Stdio::null()).spawn().context("cannot start unshare")?);
        let Some(status) = status else {
            let _ = std::fs::remove_dir_all(&dir);
            bail!("interrupted: the measurement inside the namespaces was stopped, and {} removed", dir.display());
        };
        if !status.success() {
            bail!("the measurement inside the namespaces failed ({status}); its logs were in {}", dir.display());
        }
        Ok(())
    })();
    if result.is_ok() && !dir.join("failed").exists() && std::env::var_os(KEEP).is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    result
}

/// Wait for the measurement (`timeout` and what it runs); `None` if SIGINT
/// or SIGTERM came first. `timeout` runs it in a process group of its own,
/// which a Ctrl-C at the terminal does not reach: it is handed on as a
/// SIGTERM to `timeout`, which sends it to that whole group (the inner
/// launcher, its bridges and actors), and waited for (15 s, then killed).
fn wait_or_stop(mut child: Child) -> Option<std::process::ExitStatus> {
    bridge::signals::install();
    let status = wait_or_stop_with_handlers(&mut child);
    // SAFETY: restoring the default dispositions (the rest of the benchmark
    // ends at a Ctrl-C, as before this part).
    unsafe {
        libc::signal(libc::SIGINT, libc::SIG_DFL);
        libc::signal(libc::SIGTERM, libc::SIG_DFL);
    }
    status
}

fn wait_or_stop_with_handlers(child: &mut Child) -> Option<std::process::ExitStatus> {
    let mut deadline: Option<Instant> = None;
    loop {
        match child.try_wait() {
            Ok(Some(status)) => return deadline.is_none().then_some(status),
            Ok(None) => {}
            Err(_) => return None,
        }
        if deadline.is_none() && bridge::signals::requested() {
            eprintln!("launcher bench: stopping the measurement inside the namespaces");
            // SAFETY: kill(2) on this process's own child, still unwaited.
            unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
            deadline = Some(Instant::now() + Duration::from_secs(15));
        }
        if deadline.is_some_and(|d| Instant::now() >= d) {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// A CA, and `DIR/learner/` and `DIR/worker/` with `ca.pem`, `cert.pem`,
/// `key.pem` signed by it (deploy/two-hosts.md's commands).
fn certificates(dir: &Path) -> Result<()> {
    let script = r#"set -e
openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -days 2 -subj "/CN=bench-ca" \
  -addext basicConstraints=critical,CA:TRUE -addext keyUsage=critical,keyCertSign,cRLSign \
  -keyout ca.key -out ca.pem
for host in learner worker; do
  mkdir -p $host
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -subj "/CN=$host" -keyout $host/key.pem -out $host/req.csr
  printf 'subjectAltName=DNS:localhost,IP:127.0.0.1\nextendedKeyUsage=serverAuth,clientAuth\n' > $host/ext.cnf
  openssl x509 -req -in $host/req.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 2 -extfile $host/ext.cnf -out $host/cert.pem
  cp ca.pem $host/ca.pem
done
"#;
    let out = Command::new("sh").arg("-c").arg(script).current_dir(dir).output().context("cannot run openssl")?;
    if !out.status.success() {
        bail!("openssl failed: {}", String::from_utf8_lossy(&out.stderr).lines().last().unwrap_or(""));
    }
    Ok(())
}

/// Where a row's actors run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Where {
    /// On the learner's host.
    Local,
    /// On the remote host, over the bridges.
    Remote,
}

/// Every row, measured in the namespaces; a failed measurement is a row
/// saying so.
fn inside(dir: &Path, quick: bool) -> Vec<Row> {
    let mut rows = Vec::new();
    let window = if quick { Duration::from_secs(1) } else { Duration::from_secs(3) };
    let mut local_rate = None;
    let cases = [
        (Where::Local, "random", INGEST_SHAPE, "2 local actors → learner"),
        (Where::Remote, "random", INGEST_SHAPE, "2 remote actors → bridges → learner"),
        (Where::Local, "synthetic", ALONE_SHAPE, "  transport alone, local"),
        (Where::Remote, "synthetic", ALONE_SHAPE, "  transport alone, remote"),
    ];
    for (at, mode, shape, what) in cases {
        match ingest(dir, at, mode, shape, window) {
            Ok(m) => {
                let mut note = if mode == "random" {
                    "random policy, 16 Acrobot envs each, batches of 64; checked, no training".to_string()
                } else {
                    "the same actors without stepping (first observations again), batches of 256".to_string()
                };
                if let (Some(home), Some(away)) = (m.home_cpu_per_m, m.away_cpu_per_m) {
                    note = format!(
                        "bridges' CPU per M transitions: learner's {home:.2} s, remote's {away:.2} s; {:.2}× the local",
                        m.rate / local_rate.unwrap_or(f64::NAN)
                    );
                }
                if at == Where::Local {
                    local_rate = Some(m.rate);
                }
                rows.push(row(what, format!("{:.2} M transitions/s", m.rate / 1e6), note));
            }
            Err(e) => rows.push(row(what, "failed", format!("{e:#}"))),
        }
    }
    let rounds = if quick { 50 } else { 200 };
    let n_params = Mlp::new(&[6, 256, 256, 3], false, 0.0).map_or(0, |n| n.n_params());
    // What crosses the link per broadcast: the frame's header, the weights' header, the parameters.
    let bytes = bridge::frame::HEADER_LEN + size_of::<WeightsHeader>() + 4 * n_params;
    let floor_us = bytes as f64 * 8.0 / CAPPED_BPS * 1e6;
    let mut local_p50 = f64::NAN;
    let cases = [
        (Where::Local, false, None, "weights publish → acted with, local"),
        (Where::Remote, false, None, "weights publish → acted with, remote"),
        (Where::Remote, false, Some(REALTIME), "  … remote, bridges at --realtime 10"),
        (Where::Remote, true, None, "  … remote, loopback capped to 1 Gbit/s"),
        (Where::Remote, true, Some(REALTIME), "  … capped, bridges at --realtime 10"),
    ];
    for (at, capped, realtime, what) in cases {
        if let Some(p) = realtime
            && let Err(e) = bridge::realtime::Realtime::new(p)
        {
            rows.push(row(what, "skipped", e.to_string()));
            continue;
        }
        // Far apart enough that a set is acted with before the next one
        // supersedes it, even with a loaded machine or the capped link.
        let gap = Duration::from_millis(20);
        let measured = (|| {
            if capped {
                // A real link's frames: the bucket (32 kbit = 4000 bytes) must
                // hold a packet, and loopback's are 64 KiB.
                ip(&["link", "set", "lo", "mtu", "1500"])?;
                tc(TBF)?;
            }
            let m = weights_latency(dir, (at, realtime), capped, rounds, gap);
            if capped {
                tc(&["qdisc", "del", "dev", "lo", "root"])?;
                ip(&["link", "set", "lo", "mtu", "65536"])?;
            }
            m
        })();
        match measured {
            Ok(l) => {
                let note = match (at, capped) {
                    (Where::Local, _) => {
                        local_p50 = l.p50;
                        format!("DQN 256×256 ({n_params} f32), the later of 2 acting actors; {} broadcasts", l.n)
                    }
                    (Where::Remote, false) => {
                        format!("p50 {:+.0} µs against the local; {} broadcasts", l.p50 - local_p50, l.n)
                    }
                    (Where::Remote, true) => format!(
                        "floor {floor_us:.0} µs ({bytes} bytes at 1 Gbit/s): p50 = {:.2}× the floor; {} of {rounds} broadcasts acted with",
                        l.p50 / floor_us,
                        l.n
                    ),
                };
                rows.push(row(what, format!("p50 {:.0} µs, p99 {:.0} µs", l.p50, l.p99), note));
            }
            Err(e) => rows.push(row(what, "failed", format!("{e:#}"))),
        }
    }
    rows
}

fn tc(args: &[&str]) -> Result<()> {
    command("tc", args)
}

fn ip(args: &[&str]) -> Result<()> {
    command("ip", args)
}

fn command(program: &str, args: &[&str]) -> Result<()> {
    let out = Command::new(program).args(args).output().with_context(|| format!("cannot run {program}"))?;
    if !out.status.success() {
        bail!("{program} {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim());
    }
    Ok(())
}

/// The learner's side of a row ([`LearnerPorts`]), and the processes of
/// the row: local actors, or the learner's bridge and the remote host.
struct Side {
    ports: LearnerPorts,
    dir: PathBuf,
    /// Local actors, or the learner's bridge then the remote host's `unshare`.
    children: Vec<Child>,
    at: Where,
    /// The bridges' `--realtime`.
    realtime: Option<u32>,
}

impl Side {
    /// Ports for [`ACTORS`] actors of `envs` Acrobot envs publishing batches
    /// of `batch`, the spec published, then the row's processes started;
    /// the actors act as `mode` (`actor bench --mode`).
    fn start(
        dir: &Path,
        name: &str,
        (at, realtime): (Where, Option<u32>),
        shape: (usize, usize),
        mode: &str,
    ) -> Result<Side> {
        let ports = LearnerPorts::open(format!("rb{}-{name}", std::process::id()), ACTORS, shape, ACROBOT)?;
        let mut side = Side { ports, dir: dir.to_path_buf(), children: Vec::new(), at, realtime };
        side.spawn(mode)?;
        Ok(side)
    }

    fn spawn(&mut self, mode: &str) -> Result<()> {
        let (actor, run) = (crate::run::sibling("actor")?, self.ports.run.clone());
        let log = |name: &str| -> Result<std::fs::File> {
            let path = self.dir.join(format!("{run}-{name}.log"));
            std::fs::File::create(&path).with_context(|| format!("cannot create {}", path.display()))
        };
        match self.at {
            Where::Local => {
                for i in 0..ACTORS {
                    let child = Command::new(&actor)
                        .args(["bench", "--run", &run, "--index", &i.to_string(), "--mode", mode])
                        .stdin(Stdio::null())
                        .stdout(std::fs::File::create(self.dir.join(format!("{run}-actor-{i}.json")))?)
                        .stderr(log(&format!("actor-{i}"))?)
                        .spawn()
                        .context("cannot start an actor")?;
                    self.children.push(child);
                }
            }
            Where::Remote => {
                let bridge = crate::run::sibling("bridge")?;
                let listen = format!("tls/127.0.0.1:{PORT}");
                let realtime = self.realtime.map(|p| format!("--realtime {p}")).unwrap_or_default();
                let home = Command::new(&bridge)
                    .args(["home", "--run", &run, "--first", "0", "--count", &ACTORS.to_string()])
                    .args(["--listen", &listen, "--tls"])
                    .arg(self.dir.join("learner"))
                    .args(realtime.split_whitespace())
                    .args(["-v"])
                    .stdin(Stdio::null())
                    .stdout(Stdio::null())
                    .stderr(log("home")?)
                    .spawn()
                    .context("cannot start the learner's bridge")?;
                self.children.push(home);
                // The remote host: its own /dev/shm and /tmp, the remote bridge and the actors.
                let (b, a) = (bridge.display(), actor.display());
                let mut script = format!(
                    "mount -t tmpfs tmpfs /dev/shm && mount -t tmpfs tmpfs /tmp || exit 1\n\
                     cd '{}' || exit 1\n\
                     '{b}' away -v --connect tls/127.0.0.1:{PORT} --tls worker --actors {ACTORS} --run {run} --host worker --silence 20 {realtime} 2> {run}-away.log &\n\
                     echo $! > {run}-away.pid\n",
                    self.dir.display()
                );
                for i in 0..ACTORS {
                    script.push_str(&format!(
                        "'{a}' bench --run {run} --index {i} --mode {mode} > {run}-actor-{i}.json 2> {run}-actor-{i}.log &\n\
                         echo $! >> {run}-actors.pid\n"
                    ));
                }
                script.push_str("wait\n");
                let host = Command::new("unshare")
                    .args(["-m", "--propagation", "private", "sh", "-c", &script])
                    .stdin(Stdio::null())
                    .stdout(Stdio::null())
                    .stderr(log("remote-host")?)
                    .spawn()
                    .context("cannot start the remote host")?;
                self.children.push(host);
            }
        }
        Ok(())
    }

    /// The pids whose CPU a row reads: the learner's bridge and the remote one.
    fn bridges(&self) -> Result<(u32, u32)> {
        let home = self.children.first().map(Child::id).context("no learner's bridge")?;
        let path = self.dir.join(format!("{}-away.pid", self.ports.run));
        let away = std::fs::read_to_string(&path)
            .ok()
            .and_then(|s| s.trim().parse().ok())
            .with_context(|| format!("no pid in {}", path.display()))?;
        Ok((home, away))
    }

    /// Until every actor has delivered (bounded by [`START_WITHIN`]).
    fn wait_for_every_actor(&mut self, slack: u64) -> Result<()> {
        let (children, dir) = (&mut self.children, &self.dir);
        self.ports
            .wait_for_every_actor(slack, START_WITHIN, || check_alive(children, dir))
            .map_err(|e| anyhow!("{e:#}; logs in {}", dir.display()))
    }

    /// Stop the actors (and with them the bridges), wait for every process
    /// (10 s at most, then kill it), and read the actors' JSON reports.
    fn finish(mut self) -> Result<Vec<serde_json::Value>> {
        self.ports.stop()?;
        let deadline = Instant::now() + Duration::from_secs(10);
        let mut clean = true;
        for child in &mut self.children {
            while child.try_wait()?.is_none() {
                self.ports.inbox.drain(usize::MAX, |_| {})?;
                if Instant::now() >= deadline {
                    clean = false;
                    break;
                }
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        if !clean {
            self.kill_all();
            bail!("the row's processes did not stop within 10 s of the stop; logs in {}", self.dir.display());
        }
        let mut reports = Vec::new();
        for i in 0..ACTORS {
            let path = self.dir.join(format!("{}-actor-{i}.json", self.ports.run));
            let text = std::fs::read_to_string(&path).unwrap_or_default();
            match text.lines().last().map(serde_json::from_str::<serde_json::Value>) {
                Some(Ok(v)) => reports.push(v),
                _ => bail!("actor {i} gave no report ({})", path.display()),
            }
        }
        Ok(reports)
    }

    /// Kill every process of the row this side started (the remote host's
    /// by the pids its script wrote).
    fn kill_all(&mut self) {
        for file in ["away.pid", "actors.pid"] {
            let text = std::fs::read_to_string(self.dir.join(format!("{}-{file}", self.ports.run))).unwrap_or_default();
            for pid in text.lines().filter_map(|l| l.trim().parse::<i32>().ok()) {
                // SAFETY: kill(2) on a process the remote host's script (this side's child) started.
                unsafe { libc::kill(pid, libc::SIGKILL) };
            }
        }
        for c in &mut self.children {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Fail if a process of the row has ended.
fn check_alive(children: &mut [Child], dir: &Path) -> Result<()> {
    for child in children {
        if let Some(status) = child.try_wait()? {
            bail!("a process of the row ended early ({status}); logs in {}", dir.display());
        }
    }
    Ok(())
}

impl Drop for Side {
    fn drop(&mut self) {
        if self.children.iter_mut().any(|c| c.try_wait().ok().flatten().is_none()) {
            self.kill_all();
        }
    }
}

/// An ingest row's figures.
struct Ingest {
    /// Transitions per second into the learner's inbox.
    rate: f64,
    /// The learner's bridge's CPU seconds per million transitions (remote rows).
    home_cpu_per_m: Option<f64>,
    /// The remote bridge's.
    away_cpu_per_m: Option<f64>,
}

/// Transitions per second into the learner from [`ACTORS`] actors at `at`
/// acting as `mode` (`random`, or `synthetic`: not stepping) with `shape`
/// (envs, batch), over `window` after every actor delivered and 300 ms more.
fn ingest(dir: &Path, at: Where, mode: &str, shape: (usize, usize), window: Duration) -> Result<Ingest> {
    let name = match at {
        Where::Local => format!("{mode}-local"),
        Where::Remote => format!("{mode}-remote"),
    };
    let mut s = Side::start(dir, &name, (at, None), shape, mode)?;
    s.ports.publish(1)?;
    s.wait_for_every_actor(INGEST_SLACK)?;
    s.ports.pump_for(Duration::from_millis(300), INGEST_SLACK)?;
    let bridges = if at == Where::Remote { Some(s.bridges()?) } else { None };
    let cpu = |b: Option<(u32, u32)>| -> Result<Option<(f64, f64)>> {
        b.map(|(h, a)| Ok((cpu_seconds(h)?, cpu_seconds(a)?))).transpose()
    };
    let c0 = cpu(bridges)?;
    let start = Instant::now();
    let n = s.ports.pump_for(window, INGEST_SLACK)?;
    let c1 = cpu(bridges)?;
    let secs = start.elapsed().as_secs_f64();
    check_alive(&mut s.children, &s.dir)?;
    s.ports.refuse_rejections()?;
    s.finish()?;
    let per_m = |d: f64| d / (n as f64 / 1e6);
    let (home, away) = match (c0, c1) {
        (Some((h0, a0)), Some((h1, a1))) => (Some(per_m(h1 - h0)), Some(per_m(a1 - a0))),
        _ => (None, None),
    };
    Ok(Ingest { rate: n as f64 / secs, home_cpu_per_m: home, away_cpu_per_m: away })
}

/// A weights row's figures (µs).
struct Latency {
    p50: f64,
    p99: f64,
    /// Broadcasts every actor acted with.
    n: usize,
}

/// From publishing DQN's weights to the moment the later of [`ACTORS`]
/// acting actors at `at` acts with them, over `rounds` broadcasts `gap`
/// apart (the transport row's are 5 ms apart; over the link a set can then
/// be superseded before both remote actors act with it, and only the
/// quicker ones would count).
fn weights_latency(
    dir: &Path,
    (at, realtime): (Where, Option<u32>),
    capped: bool,
    rounds: usize,
    gap: Duration,
) -> Result<Latency> {
    let name = match (at, capped, realtime.is_some()) {
        (Where::Local, ..) => "weights-local",
        (Where::Remote, false, false) => "weights-remote",
        (Where::Remote, false, true) => "weights-rt",
        (Where::Remote, true, false) => "weights-capped",
        (Where::Remote, true, true) => "capped-rt",
    };
    let mut s = Side::start(dir, name, (at, realtime), WEIGHTS_SHAPE, "behaviour")?;
    s.ports.publish(1)?;
    s.wait_for_every_actor(1024)?;
    s.ports.broadcast_rounds(rounds, gap, 1024)?;
    check_alive(&mut s.children, &s.dir)?;
    let reports = s.finish()?;
    let lat = acted_with_latencies_us(&reports);
    if lat.is_empty() {
        bail!("no broadcast reached every actor");
    }
    let pick = |q: f64| lat[((lat.len() as f64 - 1.0) * q) as usize];
    Ok(Latency { p50: pick(0.5), p99: pick(0.99), n: lat.len() })
}
