//! Actors on another host, over the bridge (zenoh with mutual TLS), with two
//! "hosts" simulated on this machine: the test makes a private network
//! namespace (`unshare -n`, its own loopback: no traffic leaves it), and in
//! it one private mount namespace per host with its own tmpfs on `/dev/shm`
//! and `/tmp`, so iceoryx2 cannot cross between the hosts and only the
//! bridges' TLS link can. Needs root (CI runs as root); elsewhere each test
//! says why it is skipped. Certificates are made with `openssl` as
//! `deploy/two-hosts.md` shows. Everything a test reads afterwards lives
//! under `target/` (each host's `/tmp` is private and gone at the end), and
//! every process is bounded in time.

use integration_tests::{bin, read_metrics};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Whether this machine lets the test make namespaces; `None` with the
/// reason when it does not.
fn namespaces_or_skip(test: &str) -> Option<()> {
    let ok = Command::new("unshare")
        .args(["-n", "-m", "--propagation", "private", "true"])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        eprintln!(
            "{test}: skipped: `unshare -n -m` was refused (needs root, as CI runs): the two-host tests need private network and mount namespaces"
        );
        return None;
    }
    if Command::new("openssl").arg("version").stdout(Stdio::null()).status().is_err() {
        eprintln!("{test}: skipped: openssl is not installed (the test makes its certificates with it)");
        return None;
    }
    Some(())
}

/// The launcher, with the bridge built beside it (the shared helper builds
/// every binary of the workspace).
fn launcher() -> PathBuf {
    bin("launcher")
}

/// A fresh directory under target/ (visible from every host's namespace).
fn workdir(test: &str) -> PathBuf {
    let profile = launcher().parent().expect("target/<profile>").to_path_buf();
    let dir = profile.join("remote-tests").join(format!("{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create the test's directory");
    dir
}

/// A CA and, for each of `hosts`, `DIR/<host>/{ca,cert,key}.pem` signed by it
/// (the commands of deploy/two-hosts.md).
fn certificates(dir: &Path, ca: &str, hosts: &[&str]) {
    let script = format!(
        r#"set -e
cd '{dir}'
openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -days 30 -subj "/CN={ca}" \
  -addext basicConstraints=critical,CA:TRUE -addext keyUsage=critical,keyCertSign,cRLSign \
  -keyout {ca}.key -out {ca}.pem
for host in {hosts}; do
  mkdir -p $host
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -subj "/CN=$host" -keyout $host/key.pem -out $host/req.csr
  printf 'subjectAltName=DNS:localhost,IP:127.0.0.1\nextendedKeyUsage=serverAuth,clientAuth\n' > $host/ext.cnf
  openssl x509 -req -in $host/req.csr -CA {ca}.pem -CAkey {ca}.key -CAcreateserial -days 30 -extfile $host/ext.cnf -out $host/cert.pem
  cp {ca}.pem $host/ca.pem
done
"#,
        dir = dir.display(),
        hosts = hosts.join(" ")
    );
    let out = Command::new("sh").arg("-c").arg(&script).output().expect("run openssl");
    assert!(out.status.success(), "openssl failed: {}", String::from_utf8_lossy(&out.stderr));
}

/// A process on a simulated host (whose mount namespace has a fresh tmpfs on
/// /dev/shm and /tmp): its stderr goes to `DIR/<name>.log`, its exit code to
/// `DIR/<name>.rc`, its pid to `DIR/<name>.pid`; what is left in the host's
/// `/dev/shm` once all of its processes ended goes to `DIR/<host>.shm`.
struct HostProcess {
    name: &'static str,
    line: String,
}

/// The network namespace with its hosts' processes, started together.
struct Hosts {
    dir: PathBuf,
    child: Child,
}

impl Hosts {
    /// Start each host's processes, every host in a mount namespace of its
    /// own, all in one private network namespace; the whole is killed after
    /// `limit`.
    fn start(dir: &Path, hosts: &[(&str, Vec<HostProcess>)], limit: Duration) -> Hosts {
        let d = dir.display();
        let mut script = String::from("set -u\nip link set lo up\n");
        for (host, processes) in hosts {
            let mut text = format!("mount -t tmpfs tmpfs /dev/shm && mount -t tmpfs tmpfs /tmp || exit 1\ncd {d}\n");
            for p in processes {
                let n = p.name;
                text.push_str(&format!(
                    "( {line} 2> {n}.log & pid=$!; echo $pid > {n}.pid; wait $pid; echo $? > {n}.rc ) &\n",
                    line = p.line
                ));
            }
            text.push_str(&format!("wait\nls -A /dev/shm > {host}.shm\n"));
            std::fs::write(dir.join(format!("{host}.sh")), text).expect("write a host's script");
            script.push_str(&format!("unshare -m --propagation private sh {d}/{host}.sh &\n"));
        }
        script.push_str("wait\n");
        std::fs::write(dir.join("hosts.sh"), &script).expect("write the script");
        let child = Command::new("timeout")
            .args(["-s", "KILL", &limit.as_secs().to_string(), "unshare", "-n", "sh"])
            .arg(dir.join("hosts.sh"))
            .stdin(Stdio::null())
            .spawn()
            .expect("start unshare");
        Hosts { dir: dir.to_path_buf(), child }
    }

    /// Wait for every process to end (the time limit bounds it).
    fn wait(&mut self) {
        let status = self.child.wait().expect("wait for the hosts");
        assert!(status.success(), "the hosts' script ended with {status} (killed at the time limit?)");
    }

    fn rc(&self, name: &str) -> String {
        std::fs::read_to_string(self.dir.join(format!("{name}.rc"))).unwrap_or_default().trim().to_string()
    }

    fn log(&self, name: &str) -> String {
        std::fs::read_to_string(self.dir.join(format!("{name}.log"))).unwrap_or_default()
    }

    fn shm_left(&self, name: &str) -> String {
        std::fs::read_to_string(self.dir.join(format!("{name}.shm"))).expect("the host's /dev/shm listing")
    }
}

fn learner_host(
    name: &'static str,
    launcher: &Path,
    port: u16,
    local: usize,
    remote: usize,
    extra: &str,
) -> HostProcess {
    HostProcess {
        name,
        line: format!(
            "{l} --actors {local} --remote-actors {remote} --listen tls/127.0.0.1:{port} --tls learner \
             --algo dqn --seed 1 -q -v --metrics {name}.jsonl {extra}",
            l = launcher.display()
        ),
    }
}

fn remote_host(name: &'static str, launcher: &Path, port: u16, actors: usize, tls: &str, extra: &str) -> HostProcess {
    HostProcess {
        name,
        line: format!(
            "{l} join --connect tls/127.0.0.1:{port} --tls {tls} --actors {actors} --host {name} {extra}",
            l = launcher.display()
        ),
    }
}

/// The actor indices the episodes of a metrics file came from.
fn actors_of(episodes: &[serde_json::Value]) -> BTreeSet<u64> {
    episodes.iter().filter_map(|e| e["actor"].as_u64()).collect()
}

fn port(offset: u16) -> u16 {
    // Each test has its own network namespace: any port is free; vary anyway.
    17_000 + offset
}

/// The two goal tests' stop: the 100-episode mean, the benchmark's goal. With
/// 32 environments the first episodes to end are often remote ones that
/// started late, played by trained weights (seen, before the EMA's warm-up: a
/// run stopped at episode 1, return -90); 100 episodes average that out where
/// the EMA's 20 may not.
const GOAL: &str = "--episodes 1500 --until-mean100 -100 --max-seconds 200";

#[test]
fn dqn_with_two_local_and_two_remote_actors_reaches_the_goal() {
    if namespaces_or_skip("dqn_with_two_local_and_two_remote_actors_reaches_the_goal").is_none() {
        return;
    }
    let l = launcher();
    let dir = workdir("goal");
    certificates(&dir, "ca", &["learner", "worker"]);
    let mut hosts = Hosts::start(
        &dir,
        &[
            // Both bridges with --bridge-realtime (the tests run as root), so
            // the weights' threads run under SCHED_FIFO; the other tests use
            // the default scheduling.
            ("learner-host", vec![learner_host("home", &l, port(1), 2, 2, &format!("{GOAL} --bridge-realtime 10"))]),
            ("remote-host", vec![remote_host("worker", &l, port(1), 2, "worker", "-v --bridge-realtime 10")]),
        ],
        Duration::from_secs(280),
    );
    hosts.wait();
    assert_eq!(hosts.rc("home"), "0", "learner's host: {}", hosts.log("home"));
    assert_eq!(hosts.rc("worker"), "0", "remote host: {}", hosts.log("worker"));
    let (episodes, summary) = read_metrics(&dir.join("home.jsonl"));
    assert!(!summary["mean100_reached"]["-100"].is_null(), "mean100 -100 not reached: {summary}");
    assert_eq!(summary["distributed"]["actors"], 4);
    assert_eq!(summary["distributed"]["transitions_rejected"], 0);
    assert_eq!(actors_of(&episodes), BTreeSet::from([0, 1, 2, 3]), "episodes from every actor, local and remote");
    assert!(hosts.log("worker").contains("joined run"), "{}", hosts.log("worker"));
    for host in ["home", "worker"] {
        assert!(hosts.log(host).contains("the weights' threads run under SCHED_FIFO"), "{}", hosts.log(host));
    }
    for host in ["learner-host", "remote-host"] {
        assert_eq!(hosts.shm_left(host).trim(), "", "{host}'s /dev/shm is not empty");
    }
}

#[test]
fn a_peer_without_the_runs_certificates_is_refused_and_a_second_run_does_not_cross() {
    if namespaces_or_skip("a_peer_without_the_runs_certificates_is_refused_and_a_second_run_does_not_cross").is_none() {
        return;
    }
    let l = launcher();
    let dir = workdir("refused");
    certificates(&dir, "ca", &["learner", "worker"]);
    // An intruder's certificate, signed by a CA of its own.
    certificates(&dir, "other-ca", &["intruder"]);
    let bridge = l.with_file_name("bridge");
    let short = "--episodes 40 --max-seconds 100";
    let mut hosts = Hosts::start(
        &dir,
        &[
            (
                "learner-host",
                vec![learner_host("run-a", &l, port(2), 1, 1, short), learner_host("run-b", &l, port(3), 1, 1, short)],
            ),
            (
                "remote-host",
                vec![
                    remote_host("worker", &l, port(2), 1, "worker", ""),
                    remote_host("worker2", &l, port(3), 1, "worker", ""),
                ],
            ),
            (
                "third-host",
                vec![
                    HostProcess {
                        name: "intruder",
                        line: format!(
                            "{b} away --connect tls/127.0.0.1:{p} --tls intruder --actors 1 --host intruder --silence 8",
                            b = bridge.display(),
                            p = port(2)
                        ),
                    },
                    // The worker's good certificate, but asking run A's endpoint for a run that is not there.
                    HostProcess {
                        name: "wrong-run",
                        line: format!(
                            "{b} away --connect tls/127.0.0.1:{p} --tls worker --actors 1 --host lost --run no-such-run --silence 8",
                            b = bridge.display(),
                            p = port(2)
                        ),
                    },
                ],
            ),
        ],
        Duration::from_secs(200),
    );
    hosts.wait();
    for run in ["run-a", "run-b", "worker", "worker2"] {
        assert_eq!(hosts.rc(run), "0", "{run}: {}", hosts.log(run));
    }
    for host in ["learner-host", "remote-host", "third-host"] {
        assert_eq!(hosts.shm_left(host).trim(), "", "{host}'s /dev/shm is not empty");
    }
    assert_ne!(hosts.rc("intruder"), "0", "the intruder joined: {}", hosts.log("intruder"));
    // Depending on which side gives up first, zenoh logs the handshake's failure or the peer's alert.
    let refusal = ["Can not accept TLS connection", "fatal alert"];
    assert!(
        refusal.iter().any(|r| hosts.log("run-a").contains(r)),
        "run A's bridge did not log the refusal: {}",
        hosts.log("run-a")
    );
    assert!(!hosts.log("run-a").contains("host=intruder"), "{}", hosts.log("run-a"));
    assert_ne!(hosts.rc("wrong-run"), "0");
    assert!(hosts.log("wrong-run").contains("no join within"), "{}", hosts.log("wrong-run"));
    // Each run got exactly its own remote host, and only its own traffic.
    for (run, worker) in [("run-a", "worker"), ("run-b", "worker2")] {
        let (episodes, summary) = read_metrics(&dir.join(format!("{run}.jsonl")));
        assert_eq!(actors_of(&episodes), BTreeSet::from([0, 1]), "{run}: {summary}");
        assert_eq!(summary["distributed"]["transitions_rejected"], 0, "{run}");
        assert!(hosts.log(run).contains(&format!("host={worker} first=1")), "{run}: {}", hosts.log(run));
        let other = if worker == "worker" { "worker2" } else { "worker" };
        assert!(!hosts.log(run).contains(&format!("host={other} ")), "{run} saw {other}: {}", hosts.log(run));
        assert!(hosts.log(run).contains("refused=0"), "{run}: {}", hosts.log(run));
    }
}

fn lines_of(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .filter(|v: &serde_json::Value| v.get("episode").is_some())
        .collect()
}

#[test]
fn the_remote_bridge_killed_mid_run_comes_back_and_the_run_reaches_its_goal() {
    if namespaces_or_skip("the_remote_bridge_killed_mid_run_comes_back_and_the_run_reaches_its_goal").is_none() {
        return;
    }
    let l = launcher();
    let dir = workdir("killed");
    certificates(&dir, "ca", &["learner", "worker"]);
    let mut hosts = Hosts::start(
        &dir,
        &[
            ("learner-host", vec![learner_host("home", &l, port(4), 2, 2, GOAL)]),
            ("remote-host", vec![remote_host("worker", &l, port(4), 2, "worker", "--restart-backoff 0.5")]),
        ],
        Duration::from_secs(280),
    );
    let metrics = dir.join("home.jsonl");
    let deadline = Instant::now() + Duration::from_secs(120);
    // Once the remote actors have finished episodes, kill their host's bridge.
    let killed_at = loop {
        assert!(Instant::now() < deadline, "no remote episodes within 120 s: {}", hosts.log("home"));
        let episodes = lines_of(&metrics);
        if episodes.iter().filter(|e| e["actor"].as_u64().is_some_and(|a| a >= 2)).count() >= 10 {
            let join: u32 = std::fs::read_to_string(dir.join("worker.pid")).unwrap().trim().parse().unwrap();
            let bridge = *children_named(join, "bridge").first().expect("the remote host's bridge");
            // SAFETY: kill(2) on a pid this test started (a child of its own launcher).
            assert_eq!(unsafe { libc_kill(bridge as i32, 9) }, 0);
            break episodes.len();
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    hosts.wait();
    assert_eq!(hosts.rc("home"), "0", "learner's host: {}", hosts.log("home"));
    assert_eq!(hosts.rc("worker"), "0", "remote host: {}", hosts.log("worker"));
    assert!(hosts.log("worker").contains("restarting it and its actors"), "{}", hosts.log("worker"));
    let (episodes, summary) = read_metrics(&metrics);
    assert!(!summary["mean100_reached"]["-100"].is_null(), "mean100 -100 not reached: {summary}");
    let after = actors_of(&episodes[killed_at..]);
    assert!(after.contains(&2) && after.contains(&3), "the remote actors' episodes did not resume: {after:?}");
    for host in ["learner-host", "remote-host"] {
        assert_eq!(hosts.shm_left(host).trim(), "", "{host}'s /dev/shm is not empty");
    }
}

/// A remote actor stopped with SIGSTOP: the bridges carry the learner's
/// silence of it to its host, whose launcher kills and restarts it after its
/// `--actor-timeout`; the learner's host names it (it cannot restart it); the
/// restarted actor plays again and the run ends well.
#[test]
fn a_stopped_remote_actor_is_restarted_by_its_hosts_launcher() {
    if namespaces_or_skip("a_stopped_remote_actor_is_restarted_by_its_hosts_launcher").is_none() {
        return;
    }
    let l = launcher();
    let dir = workdir("stopped");
    certificates(&dir, "ca", &["learner", "worker"]);
    let (home, worker) =
        ("--episodes 400 --max-seconds 200 --actor-timeout 5", "--actor-timeout 5 --restart-backoff 0.5");
    let mut hosts = Hosts::start(
        &dir,
        &[
            ("learner-host", vec![learner_host("home", &l, port(6), 1, 2, home)]),
            ("remote-host", vec![remote_host("worker", &l, port(6), 2, "worker", worker)]),
        ],
        Duration::from_secs(280),
    );
    let metrics = dir.join("home.jsonl");
    let deadline = Instant::now() + Duration::from_secs(120);
    let stopped_at = loop {
        assert!(Instant::now() < deadline, "no remote episodes within 120 s: {}", hosts.log("home"));
        let episodes = lines_of(&metrics);
        if episodes.iter().filter(|e| e["actor"] == 2).count() >= 10 {
            let join: u32 = std::fs::read_to_string(dir.join("worker.pid")).unwrap().trim().parse().unwrap();
            let actor = integration_tests::child_of(join, "--index 2").expect("remote actor 2");
            // SAFETY: kill(2) on a pid this test started (a child of its own launcher).
            assert_eq!(unsafe { libc_kill(actor as i32, 19) }, 0, "SIGSTOP");
            break episodes.len();
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    hosts.wait();
    let (home_log, worker_log) = (hosts.log("home"), hosts.log("worker"));
    assert_eq!(hosts.rc("home"), "0", "learner's host: {home_log}");
    assert_eq!(hosts.rc("worker"), "0", "remote host: {worker_log}");
    assert!(worker_log.contains("launcher: actor-2 has sent nothing for 5."), "{worker_log}");
    assert!(worker_log.contains("launcher: restarting actor-2 in 0.5 s (restart 1 of at most 3)"), "{worker_log}");
    assert!(!worker_log.contains("actor-1 has sent nothing"), "{worker_log}");
    assert!(home_log.contains("launcher: actor 2 (on another host) has sent nothing for 5."), "{home_log}");
    assert!(!home_log.contains("launcher: actor-0 has sent nothing"), "{home_log}");
    let (episodes, summary) = read_metrics(&metrics);
    assert_eq!(summary["episodes"], 400, "{summary}");
    let replayed = episodes[stopped_at + 10..].iter().filter(|e| e["actor"] == 2).count();
    assert!(replayed > 5, "the restarted remote actor 2 played {replayed} episodes");
    for host in ["learner-host", "remote-host"] {
        assert_eq!(hosts.shm_left(host).trim(), "", "{host}'s /dev/shm is not empty");
    }
}

/// Every process now: pid, parent pid, command.
fn processes() -> Vec<(u32, u32, String)> {
    let Ok(dir) = std::fs::read_dir("/proc") else { return Vec::new() };
    dir.flatten()
        .filter_map(|e| {
            let pid: u32 = e.file_name().to_str()?.parse().ok()?;
            let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
            let (comm, rest) = stat.split_once(" (")?.1.rsplit_once(") ")?;
            let ppid: u32 = rest.split_whitespace().nth(1)?.parse().ok()?;
            Some((pid, ppid, comm.to_string()))
        })
        .collect()
}

/// The pids of the children of `parent` whose command is `name`.
fn children_named(parent: u32, name: &str) -> Vec<u32> {
    processes().into_iter().filter(|(_, ppid, comm)| *ppid == parent && comm == name).map(|(pid, ..)| pid).collect()
}

/// The pids of `root`'s children, their children, and so on.
fn descendants(root: u32) -> Vec<u32> {
    let all = processes();
    let mut found = vec![root];
    let mut i = 0;
    while i < found.len() {
        let parent = found[i];
        found.extend(all.iter().filter(|(_, ppid, _)| *ppid == parent).map(|(pid, ..)| *pid));
        i += 1;
    }
    found.split_off(1)
}

#[test]
fn a_ctrl_c_stops_the_remote_benchmark_and_leaves_nothing_behind() {
    let test = "a_ctrl_c_stops_the_remote_benchmark_and_leaves_nothing_behind";
    if namespaces_or_skip(test).is_none() {
        return;
    }
    if Command::new("tc").arg("-V").stdout(Stdio::null()).status().is_err() {
        eprintln!("{test}: skipped: tc is not installed (the benchmark caps a link with it)");
        return;
    }
    let l = launcher();
    let mut bench = Command::new(&l)
        .args(["bench", "--only", "remote", "--quick"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start launcher bench");
    // The measurement is under way once `timeout` runs the namespaces'
    // launcher and that one has its bridges and actors.
    let deadline = Instant::now() + Duration::from_secs(60);
    let inside = loop {
        let under = descendants(bench.id());
        if under.len() >= 4 {
            break under;
        }
        assert!(Instant::now() < deadline, "the benchmark started no measurement within 60 s");
        std::thread::sleep(Duration::from_millis(100));
    };
    std::thread::sleep(Duration::from_secs(1));
    let inside: BTreeSet<u32> = inside.into_iter().chain(descendants(bench.id())).collect();
    // SAFETY: kill(2) on this test's own child.
    assert_eq!(unsafe { libc_kill(bench.id() as i32, 2) }, 0, "SIGINT to the benchmark");
    let t0 = Instant::now();
    let status = loop {
        if let Some(status) = bench.try_wait().expect("wait for the benchmark") {
            break status;
        }
        if t0.elapsed() > Duration::from_secs(30) {
            let _ = bench.kill();
            panic!("the benchmark did not end within 30 s of its SIGINT");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut bench.stderr.take().expect("stderr"), &mut stderr).expect("read stderr");
    assert!(!status.success(), "an interrupted benchmark exits with an error: {stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    let dir = l.with_file_name(format!("remote-bench-{}", bench.id()));
    assert!(!dir.exists(), "{} is left", dir.display());
    let alive = || -> Vec<String> {
        inside
            .iter()
            .filter_map(|p| std::fs::read_to_string(format!("/proc/{p}/stat")).ok())
            .filter(|stat| stat.rsplit_once(") ").is_some_and(|(_, rest)| !rest.starts_with('Z')))
            .collect()
    };
    let t1 = Instant::now();
    while !alive().is_empty() && t1.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(100));
    }
    eprintln!("{test}: the measurement's processes ended {:.1} s after the launcher", t1.elapsed().as_secs_f64());
    assert!(alive().is_empty(), "processes of the measurement left 10 s after the launcher ended: {:?}", alive());
}

/// Run `iptables ARGS` in the network namespace of process `pid`.
fn iptables_in(pid: u32, args: &str) {
    let net = format!("--net=/proc/{pid}/ns/net");
    let out = Command::new("nsenter")
        .arg(&net)
        .arg("iptables")
        .args(args.split_whitespace())
        .output()
        .expect("run nsenter iptables");
    assert!(out.status.success(), "iptables {args}: {}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn a_cut_link_holds_the_remote_actors_back_and_the_run_goes_on() {
    let test = "a_cut_link_holds_the_remote_actors_back_and_the_run_goes_on";
    if namespaces_or_skip(test).is_none() {
        return;
    }
    for (tool, arg) in [("iptables", "-V"), ("nsenter", "-V")] {
        if Command::new(tool).arg(arg).stdout(Stdio::null()).stderr(Stdio::null()).status().is_err() {
            eprintln!("{test}: skipped: {tool} is not installed (.ci/run installs iptables; nsenter is util-linux's)");
            return;
        }
    }
    let l = launcher();
    let dir = workdir("cut");
    certificates(&dir, "ca", &["learner", "worker"]);
    let p = port(5);
    // A fixed number of episodes rather than --until-ema: the run must outlast
    // the cut (DQN can reach -100 within 30 s), and still reach the EMA.
    let goal = "--episodes 1200 --max-seconds 230";
    let mut hosts = Hosts::start(
        &dir,
        &[
            ("learner-host", vec![learner_host("home", &l, p, 2, 2, goal)]),
            // Silent six times as long as the cut: the remote bridge's session must come back by
            // itself, not by the silence restarting the bridge. (Before the vendored TLS link
            // bounded its flush on close, the learner's side kept the cut session as closed and
            // refused the reopened one, "close message (reason GENERIC)" in answer to its
            // OpenSyn, until the bridge gave up: 2 of 4 CI runs on 2026-12-25.)
            ("remote-host", vec![remote_host("worker", &l, p, 2, "worker", "--silence 90")]),
        ],
        Duration::from_secs(290),
    );
    let metrics = dir.join("home.jsonl");
    let remote = |e: &serde_json::Value| e["actor"].as_u64().is_some_and(|a| a >= 2);
    let deadline = Instant::now() + Duration::from_secs(120);
    while lines_of(&metrics).iter().filter(|e| remote(e)).count() < 2 {
        assert!(Instant::now() < deadline, "no remote episodes within 120 s: {}", hosts.log("home"));
        std::thread::sleep(Duration::from_millis(200));
    }
    let pid_of = |name: &str| -> u32 {
        std::fs::read_to_string(dir.join(format!("{name}.pid"))).unwrap().trim().parse().unwrap()
    };
    let (home, join) = (pid_of("home"), pid_of("worker"));
    let actors = children_named(join, "actor");
    assert_eq!(actors.len(), 2, "the remote host's actors");
    // Cut: every packet to and from the learner's bridge's port is dropped,
    // for 15 s: longer than the bridge's report of a gone host (10 s of silence).
    let rules = [format!("INPUT -p tcp --dport {p} -j DROP"), format!("INPUT -p tcp --sport {p} -j DROP")];
    for r in &rules {
        iptables_in(home, &format!("-I {r}"));
    }
    let cut_at = lines_of(&metrics);
    std::thread::sleep(Duration::from_secs(3));
    // Once what was in flight has drained, the remote actors wait on their credit.
    let (t0, cpu0) = (Instant::now(), actors.iter().map(|&a| integration_tests::cpu_seconds(a)).collect::<Vec<_>>());
    let before_window = lines_of(&metrics).len();
    std::thread::sleep(Duration::from_secs(12));
    let window = t0.elapsed().as_secs_f64();
    let shares: Vec<f64> =
        actors.iter().zip(&cpu0).map(|(&a, c0)| (integration_tests::cpu_seconds(a) - c0) / window).collect();
    let during = lines_of(&metrics);
    for r in &rules {
        iptables_in(home, &format!("-D {r}"));
    }
    let restored_at = lines_of(&metrics).len();
    hosts.wait();
    assert_eq!(hosts.rc("home"), "0", "learner's host: {}", hosts.log("home"));
    assert_eq!(hosts.rc("worker"), "0", "remote host: {}", hosts.log("worker"));
    for (a, share) in actors.iter().zip(&shares) {
        assert!(*share < 0.10, "remote actor {a} used {:.0} % of a core while the link was cut", 100.0 * share);
    }
    let local_during = during[cut_at.len()..].iter().filter(|e| !remote(e)).count();
    assert!(local_during >= 3, "the learner got {local_during} local episodes while the link was cut");
    let remote_during = during[before_window..].iter().filter(|e| remote(e)).count();
    assert_eq!(remote_during, 0, "remote episodes arrived while the link was cut");
    let log = hosts.log("home");
    let gone = log.find("remote host gone").unwrap_or_else(|| panic!("no report of the gone host: {log}"));
    assert!(
        log[gone..].lines().next().is_some_and(|l| l.contains("host=worker") && l.contains("actors 2..4")),
        "{log}"
    );
    assert!(log[gone..].contains("remote host back"), "no report of the host's return: {log}");
    let worker = hosts.log("worker");
    assert!(
        !worker.contains("nothing from the learner's host"),
        "the remote bridge gave up, not reconnected: {worker}"
    );
    let (episodes, summary) = read_metrics(&metrics);
    assert!(!summary["ema_reached"]["-100"].is_null(), "EMA -100 not reached: {summary}");
    let after = actors_of(
        &episodes[restored_at.min(episodes.len())..].iter().filter(|e| remote(e)).cloned().collect::<Vec<_>>(),
    );
    assert!(after.contains(&2) && after.contains(&3), "the remote actors' episodes did not resume: {after:?}");
    for host in ["learner-host", "remote-host"] {
        assert_eq!(hosts.shm_left(host).trim(), "", "{host}'s /dev/shm is not empty");
    }
}

unsafe extern "C" {
    #[link_name = "kill"]
    fn libc_kill(pid: i32, sig: i32) -> i32;
}
