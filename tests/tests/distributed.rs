//! `launcher --actors 2`: a learner and two actor processes over shared
//! memory learn Acrobot-v1, weights flow to the actors, and the run leaves
//! nothing behind in /dev/shm or the process table.

use integration_tests::{bin, child_of, cpu_seconds, launch, metrics_without_wall_time, scratch, shm_segments};
use std::process::Command;

/// The run id the launcher announces on stderr (`launcher: run <id>: ...`).
fn run_id(stderr: &str) -> String {
    stderr
        .lines()
        .find_map(|l| l.strip_prefix("launcher: run ").and_then(|rest| rest.split(':').next()))
        .expect("the launcher names its run")
        .to_string()
}

/// Processes whose command line mentions `needle`.
fn processes_mentioning(needle: &str) -> Vec<String> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
        if let Ok(cmd) = std::fs::read(entry.path().join("cmdline")) {
            let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
            if cmd.contains(needle) {
                found.push(cmd);
            }
        }
    }
    found
}

/// Measured: EMA −100 after 473 episodes (58.7 k env steps, 18 s) on seed 1;
/// budget 800 episodes.
#[test]
fn dqn_with_two_actors_reaches_an_ema_of_minus_100_and_cleans_up() {
    let dir = scratch("dist-dqn");
    let metrics = dir.join("m.jsonl");
    let out = Command::new(bin("launcher"))
        .args(["--actors", "2", "--algo", "dqn", "--seed", "1", "--episodes", "800", "--until-ema", "-100"])
        .args(["--max-seconds", "240", "-q", "--metrics"])
        .arg(&metrics)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let lines: Vec<serde_json::Value> =
        std::fs::read_to_string(&metrics).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let summary = &lines.last().unwrap()["summary"];
    assert!(!summary["ema_reached"]["-100"].is_null(), "EMA -100 not reached: {summary}");
    let dist = &summary["distributed"];
    assert_eq!(dist["actors"], 2);
    assert_eq!(dist["transitions_rejected"], 0);
    assert!(dist["broadcasts"].as_u64().unwrap() > 100, "{dist}");
    assert!(dist["lag_max"].as_u64().unwrap() < 50_000, "lag unbounded: {dist}");

    // Both actors played, and each acted with ever newer weights.
    let episodes = &lines[..lines.len() - 1];
    for actor in 0..2u64 {
        let versions: Vec<u64> =
            episodes.iter().filter(|e| e["actor"] == actor).map(|e| e["weights_version"].as_u64().unwrap()).collect();
        assert!(versions.len() > 50, "actor {actor} played {} episodes", versions.len());
        assert!(versions.windows(2).all(|w| w[0] <= w[1]), "actor {actor}'s weights went back in time");
        assert!(versions.last().unwrap() > &versions[0], "actor {actor} never got new weights");
    }

    let id = run_id(&stderr);
    let prefix = format!("rl_{id}_");
    let left: Vec<_> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(&prefix))
        .collect();
    assert!(left.is_empty(), "shared memory left behind: {left:?}");
    assert!(!std::env::temp_dir().join(format!("rl-iceoryx2-{id}")).exists());
    assert!(processes_mentioning(&format!("--run {id}")).is_empty(), "processes of the run still alive");
}

/// Lines of a metrics file being written (0 before it exists).
fn lines_of(path: &std::path::Path) -> usize {
    std::fs::read_to_string(path).map(|m| m.lines().count()).unwrap_or(0)
}

/// Block until a metrics file being written has `n` lines (at most 120 s).
fn wait_for_lines(path: &std::path::Path, n: usize) {
    let start = std::time::Instant::now();
    while lines_of(path) < n {
        assert!(start.elapsed().as_secs() < 120, "fewer than {n} episodes within 120 s");
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
}

/// Start `launcher ARGS --metrics METRICS` with its stderr piped.
fn spawn_launcher(args: &[&str], metrics: &std::path::Path) -> std::process::Child {
    Command::new(bin("launcher"))
        .args(args)
        .arg("--metrics")
        .arg(metrics)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// Send `signal` (`-KILL`, `-STOP`, ...) to the process `pid`.
fn signal(signal: &str, pid: u32) {
    assert!(Command::new("kill").args([signal, &pid.to_string()]).status().unwrap().success(), "kill {signal} {pid}");
}

/// Wait for a launcher run to end, and check it succeeded and nothing of it
/// is left in /dev/shm or the process table; returns its episode lines, its
/// summary and its stderr.
fn ended_leaving_nothing(
    launcher: std::process::Child,
    metrics: &std::path::Path,
) -> (Vec<serde_json::Value>, serde_json::Value, String) {
    let out = launcher.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{stderr}");
    let mut episodes: Vec<serde_json::Value> =
        std::fs::read_to_string(metrics).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let summary = episodes.pop().unwrap()["summary"].clone();
    assert!(segments_of(&stderr).is_empty(), "shared memory left behind");
    assert!(processes_mentioning(&format!("--run {}", run_id(&stderr))).is_empty(), "processes left behind");
    (episodes, summary, stderr)
}

/// [`ended_leaving_nothing`], and its EMA reached −100; returns its episode
/// lines and its stderr.
fn reached_its_goal_leaving_nothing(
    launcher: std::process::Child,
    metrics: &std::path::Path,
) -> (Vec<serde_json::Value>, String) {
    let (episodes, summary, stderr) = ended_leaving_nothing(launcher, metrics);
    assert!(!summary["ema_reached"]["-100"].is_null(), "EMA -100 not reached: {summary}");
    (episodes, stderr)
}

/// Shared memory of the run whose launcher printed `stderr`, still present.
fn segments_of(stderr: &str) -> Vec<String> {
    shm_segments(&run_id(stderr))
}

/// A run that ends well leaves nothing for the launcher to remove, with its
/// status line on (the launcher's own reader among the run's processes).
/// The launcher used to say "1 shared-memory segments removed" here: it
/// counted iceoryx2's management segment, which its status line had made
/// and still held.
#[test]
fn a_clean_run_has_no_leftovers_to_remove() {
    let dir = scratch("dist-clean-end");
    let out = Command::new(bin("launcher"))
        .args(["--actors", "2", "--algo", "dqn", "--hidden", "64,64", "--episodes", "100", "--seed", "3", "--metrics"])
        .arg(dir.join("m.jsonl"))
        .args(["--status-every", "0.5"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("launcher: run r") && stderr.contains(" ema "), "no status line: {stderr}");
    assert!(stderr.contains("0 actor restarts; 0 shared-memory segments removed"), "{stderr}");
    assert!(segments_of(&stderr).is_empty(), "shared memory left behind");
}

/// Ctrl-C stops the learner first: its metrics file still ends with a
/// summary, the actors are stopped, and nothing is left behind.
#[test]
fn ctrl_c_ends_a_run_cleanly() {
    let dir = scratch("dist-sigint");
    let metrics = dir.join("m.jsonl");
    let child = Command::new(bin("launcher"))
        .args(["--actors", "2", "--algo", "dqn", "--hidden", "64,64", "-q", "--metrics"])
        .arg(&metrics)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until episodes are being recorded.
    wait_for_lines(&metrics, 5);
    let status = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let last = std::fs::read_to_string(&metrics).unwrap().lines().last().unwrap().to_string();
    let summary: serde_json::Value = serde_json::from_str(&last).unwrap();
    assert_eq!(summary["summary"]["stopped"], "signal", "{stderr}");
    assert!(segments_of(&stderr).is_empty(), "shared memory left behind");
    assert!(processes_mentioning(&format!("--run {}", run_id(&stderr))).is_empty());
}

/// Two runs on one machine at the same time: each learns from its own
/// actors only (it receives no more transitions than its own actors stepped,
/// and every episode line's actor is one of its own two).
#[test]
fn two_runs_at_once_do_not_interfere() {
    let dir = scratch("dist-two");
    let spawn = |name: &str, seed: &str| {
        Command::new(bin("launcher"))
            .args(["--actors", "2", "--algo", "q", "--episodes", "60", "--seed", seed, "-q", "--metrics"])
            .arg(dir.join(name))
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn("a.jsonl", "1"), spawn("b.jsonl", "2"));
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    for (name, out) in [("a.jsonl", &a), ("b.jsonl", &b)] {
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{name}: {stderr}");
        let text = std::fs::read_to_string(dir.join(name)).unwrap();
        let lines: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        let summary = &lines.last().unwrap()["summary"];
        assert_eq!(summary["episodes"], 60, "{name}");
        assert_eq!(summary["distributed"]["transitions_rejected"], 0);
        assert!(lines[..60].iter().all(|e| e["actor"] == 0 || e["actor"] == 1));
        // The learner received no more than its own actors stepped.
        let stepped: u64 = stderr
            .lines()
            .filter_map(|l| {
                l.split(": ").nth(1)?.split(' ').next()?.parse::<u64>().ok().filter(|_| l.contains("env steps"))
            })
            .sum();
        let received = summary["distributed"]["transitions_received"].as_u64().unwrap();
        assert!(received > 0 && received <= stepped, "{name}: received {received}, its actors stepped {stepped}");
        assert!(segments_of(&stderr).is_empty(), "{name}: shared memory left behind");
    }
    assert_ne!(run_id(&String::from_utf8_lossy(&a.stderr)), run_id(&String::from_utf8_lossy(&b.stderr)));
}

/// A peer that publishes garbage into a live run: transitions with a NaN
/// and with an action out of range (to the learner, posing as actor 1),
/// weights for another network (to actor 0). Each is rejected and counted,
/// and the run goes on.
#[test]
fn bad_messages_from_a_peer_are_rejected_and_counted() {
    use iceoryx2::service::port_factory::PortFactory as _;
    use protocol::ipc::RunSpace;
    use protocol::{OwnedTransition, TransitionHeader, WeightsHeader};

    let dir = scratch("dist-bad");
    let metrics = dir.join("m.jsonl");
    let id = format!("t{}-bad", std::process::id());
    let learner = Command::new(bin("learner"))
        .args(["--run", &id, "--actors", "2", "--algo", "dqn", "--hidden", "64,64", "--episodes", "30", "-q"])
        .args(["--idle-timeout", "20"])
        .arg("--metrics")
        .arg(&metrics)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let actor = Command::new(bin("actor"))
        .args(["--run", &id, "--index", "0"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let space = RunSpace::for_run(&id).unwrap();
    {
        let node = space.node("intruder").unwrap();
        let flow = space.transitions(&node, 1, 2).unwrap();
        let publisher = flow.samples.publisher_builder().initial_max_slice_len(2 * 10).create().unwrap();
        let nan = OwnedTransition::zeros(TransitionHeader { reward: f32::NAN, actor: 1, ..Default::default() }, 6);
        let bad_action = OwnedTransition::zeros(TransitionHeader { action: 9, actor: 1, ..Default::default() }, 6);
        let batch = OwnedTransition::batch(&[nan, bad_action]);
        // Until the learner's subscriber is there.
        let start = std::time::Instant::now();
        while flow.samples.dynamic_config().number_of_subscribers() == 0 {
            assert!(start.elapsed().as_secs() < 30, "the learner never subscribed");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
        let reached = publisher.loan_slice_uninit(batch.len()).unwrap().write_from_slice(&batch).send().unwrap();
        assert_eq!(reached, 1, "the learner did not get the injected batch");
        flow.wakeup.notifier_builder().create().unwrap().notify().unwrap();

        let weights = space.weights(&node, 2).unwrap();
        // Until actor 0 (which first waits for the run spec) subscribes to the weights.
        while weights.samples.dynamic_config().number_of_subscribers() == 0 {
            assert!(start.elapsed().as_secs() < 30, "actor 0 never subscribed to the weights");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let wpub = weights.samples.publisher_builder().initial_max_slice_len(4).create().unwrap();
        let mut w = wpub.loan_slice_uninit(4).unwrap();
        *w.user_header_mut() =
            WeightsHeader { sequence: u64::MAX / 2, layout_hash: 1, n_params: 4, algo: 3, ..Default::default() };
        w.write_from_slice(&[0.0; 4]).send().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(500));
    }
    let learner = learner.wait_with_output().unwrap();
    let actor = actor.wait_with_output().unwrap();
    space.remove_leftovers();
    let (lerr, aerr) = (String::from_utf8_lossy(&learner.stderr), String::from_utf8_lossy(&actor.stderr));
    assert!(learner.status.success(), "learner: {lerr}\nactor: {aerr}");
    let last = std::fs::read_to_string(&metrics).unwrap().lines().last().unwrap().to_string();
    let summary: serde_json::Value = serde_json::from_str(&last).unwrap();
    assert_eq!(summary["summary"]["distributed"]["transitions_rejected"], 2, "{lerr}");
    assert_eq!(summary["summary"]["episodes"], 30, "the run went on");
    assert_eq!(lerr.matches("rejected a transition").count(), 2, "logged once per reason: {lerr}");
    assert!(aerr.contains(" 1 refused"), "actor 0 did not refuse the foreign weights: {aerr}");
}

/// `--lockstep`: two runs with one seed, at the same time (so with different
/// timings), write the same metrics file, wall times aside; both actors
/// play, and every round's episodes were played with one weights version
/// per actor.
#[test]
fn lockstep_runs_repeat_exactly() {
    let dir = scratch("dist-lockstep");
    let args =
        ["--actors", "2", "--algo", "dqn", "--hidden", "64,64", "--episodes", "60", "--seed", "3", "--lockstep", "8"];
    let spawn = |name: &str| {
        Command::new(bin("launcher"))
            .args(args)
            .args(["-q", "--metrics"])
            .arg(dir.join(name))
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn("a.jsonl"), spawn("b.jsonl"));
    for out in [a.wait_with_output().unwrap(), b.wait_with_output().unwrap()] {
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let (a, b) = (metrics_without_wall_time(&dir.join("a.jsonl")), metrics_without_wall_time(&dir.join("b.jsonl")));
    assert_eq!(a.len(), 61);
    assert_eq!(a, b, "lockstep runs differ");
    let c = launch(&dir, "c.jsonl", &args).1;
    assert_eq!(c["distributed"]["lockstep"], 8);
    assert_eq!(c["updates"], serde_json::from_str::<serde_json::Value>(&a[60]).unwrap()["summary"]["updates"]);
    let actors: std::collections::BTreeSet<String> =
        a[..60].iter().map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["actor"].to_string()).collect();
    assert_eq!(actors.len(), 2, "both actors played: {actors:?}");
}

/// Every algorithm of the single-process mode runs with actors, each fed as
/// it must be: the Monte-Carlo agents one update per whole episode, SARSA,
/// TD(0)-A2C and TD(λ)-A2C (traces per environment) one update per step.
#[test]
fn every_algorithm_runs_with_actors() {
    let dir = scratch("dist-algos");
    for algo in ["q", "sarsa", "dqn-sarsa", "reinforce", "mc-a2c", "td-a2c", "td-lambda-a2c"] {
        let (episodes, summary, stderr) = launch(
            &dir,
            &format!("{algo}.jsonl"),
            &["--actors", "2", "--algo", algo, "--hidden", "32", "--episodes", "12"],
        );
        assert_eq!(episodes.len(), 12, "{algo}: {stderr}");
        assert_eq!(summary["distributed"]["transitions_rejected"], 0, "{algo}");
        let (updates, steps) = (summary["updates"].as_u64().unwrap(), summary["env_steps"].as_u64().unwrap());
        match algo {
            // One update per finished episode, made of that episode's steps only.
            "reinforce" | "mc-a2c" => assert_eq!(updates, 12, "{algo}"),
            // One per step, except the (at most 8) steps still waiting for their a'.
            "sarsa" => assert!(updates <= steps && updates + 8 >= steps, "{algo}: {updates} updates, {steps} steps"),
            "q" | "td-a2c" | "td-lambda-a2c" => assert_eq!(updates, steps, "{algo}"),
            _ => assert!(updates > 0, "{algo}"),
        }
        assert!(episodes.iter().all(|e| e["actor"] == 0 || e["actor"] == 1), "{algo}");
    }
}

/// An actor that steps more environments than its credit spans (16, with
/// `--max-ahead 8`: 4 batches of 4 per step) is never left waiting for a
/// grant: four asynchronous A2C runs play all their 400 episodes. Before
/// the learner granted whenever less than a step was left, 8 of 12 such runs
/// stalled for good, after 56 to 396 episodes; each of these takes about a
/// second, and `--max-seconds` bounds a stalled one.
#[test]
fn an_actor_with_more_environments_than_credit_never_stalls() {
    let dir = scratch("dist-credit-stall");
    for seed in ["461", "462", "471", "472"] {
        let (episodes, summary, stderr) = launch(
            &dir,
            &format!("a2c-{seed}.jsonl"),
            &[
                "--actors",
                "1",
                "--envs",
                "16",
                "--max-ahead",
                "8",
                "--algo",
                "a2c",
                "--preset",
                "tuned",
                "--seed",
                seed,
                "--episodes",
                "400",
                "--max-seconds",
                "30",
            ],
        );
        assert_eq!(summary["stopped"], "episodes", "seed {seed} stalled: {summary}\n{stderr}");
        assert_eq!(episodes.len(), 400, "seed {seed}");
    }
}

/// Nobody spins: a learner that no transitions reach, and an actor held
/// back by a slow learner (8 updates of a 512×512 network per transition),
/// each use under 5 % of a core while they wait.
#[test]
fn waiting_processes_do_not_spin() {
    let id = format!("t{}-idle", std::process::id());
    let learner = Command::new(bin("learner"))
        .args(["--run", &id, "--actors", "1", "--algo", "dqn", "--quiet", "--idle-timeout", "30"])
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(700));
    let (pid, before) = (learner.id(), cpu_seconds(learner.id()));
    std::thread::sleep(std::time::Duration::from_secs(2));
    let idle_learner = (cpu_seconds(pid) - before) / 2.0;
    let _ = Command::new("kill").args(["-TERM", &pid.to_string()]).status();
    let _ = learner.wait_with_output();

    let id = format!("t{}-held", std::process::id());
    let mut slow = Command::new(bin("learner"))
        .args(["--run", &id, "--actors", "1", "--algo", "dqn", "--hidden", "512,512", "--updates-per-step", "8"])
        .args(["--learning-starts", "32", "--quiet", "--idle-timeout", "30"])
        .spawn()
        .unwrap();
    let mut actor = Command::new(bin("actor"))
        .args(["--run", &id, "--index", "0"])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let (pid, before) = (actor.id(), cpu_seconds(actor.id()));
    std::thread::sleep(std::time::Duration::from_secs(2));
    let held_actor = (cpu_seconds(pid) - before) / 2.0;
    let _ = Command::new("kill").args(["-TERM", &slow.id().to_string()]).status();
    let _ = slow.wait();
    let _ = actor.kill();
    let _ = actor.wait();
    for run in [format!("t{}-idle", std::process::id()), id] {
        protocol::ipc::RunSpace::for_run(&run).unwrap().remove_leftovers();
    }
    assert!(idle_learner < 0.05, "an idle learner used {:.1} % of a core", 100.0 * idle_learner);
    assert!(held_actor < 0.05, "a held-back actor used {:.1} % of a core", 100.0 * held_actor);
}

/// TD(0)-A2C with 2 actors, in lockstep so that the outcome is the same on
/// every run (asynchronous TD(0)-A2C learns too, but whether a seed's policy
/// collapses first depends on timing). Measured, with V-trace (the default
/// with actors): EMA −100 at episode 55 (6.2 k env steps, 0.8 s) on seed 2;
/// budget 150 episodes. (Table 1's 128×128 TD(0)-A2C in lockstep 2 is a
/// coin toss per seed either way: with V-trace 1 of seeds 1–7 within 150
/// episodes, seed 2; without it 3, seeds 3, 6 and 7.)
#[test]
fn td_a2c_with_two_actors_reaches_an_ema_of_minus_100() {
    let dir = scratch("dist-td-a2c");
    let (episodes, summary, stderr) = launch(
        &dir,
        "m.jsonl",
        &["--actors", "2", "--algo", "td-a2c", "--hidden", "128,128", "--seed", "2", "--lockstep", "2"]
            .into_iter()
            .chain(["--episodes", "150", "--until-ema", "-100", "--max-seconds", "120"])
            .collect::<Vec<_>>(),
    );
    assert!(!summary["ema_reached"]["-100"].is_null(), "EMA -100 not reached: {summary}\n{stderr}");
    let dist = &summary["distributed"];
    assert!(dist["lag_max"].as_u64().unwrap() <= 2 * 2 * 4, "lockstep lag beyond one round: {dist}");
    assert!(episodes.iter().any(|e| e["actor"] == 0) && episodes.iter().any(|e| e["actor"] == 1));
}

/// An actor killed with SIGKILL mid-run: the learner keeps training, the
/// launcher restarts the actor, which reconnects to the running learner by
/// itself and plays again, and the run still reaches an EMA of −100 and
/// leaves nothing behind.
#[test]
fn a_killed_actor_is_restarted_and_the_run_reaches_its_goal() {
    let dir = scratch("dist-kill-actor");
    let metrics = dir.join("m.jsonl");
    let args = ["--actors", "2", "--algo", "dqn", "--seed", "1", "--episodes", "1500", "--until-ema", "-100"];
    let launcher =
        spawn_launcher(&[&args[..], &["--restart-backoff", "0.5", "--max-seconds", "240", "-q"]].concat(), &metrics);
    wait_for_lines(&metrics, 60);
    signal("-KILL", child_of(launcher.id(), "--index 0").expect("actor 0 is running"));
    let killed_at = lines_of(&metrics);

    let (episodes, stderr) = reached_its_goal_leaving_nothing(launcher, &metrics);
    assert!(stderr.contains("actor actor-0 exited with signal: 9"), "{stderr}");
    assert!(stderr.contains("launcher: restarting actor-0 in 0.5 s (restart 1 of at most 3)"), "{stderr}");
    assert!(stderr.contains("1 actor restarts"), "{stderr}");
    let replayed = episodes[killed_at + 20..].iter().filter(|e| e["actor"] == 0).count();
    assert!(replayed > 10, "the restarted actor 0 played {replayed} episodes");
    // The episode actor 0 was in the middle of is dropped, not joined to the
    // restarted actor's first one: no reported episode is longer than
    // Acrobot's limit of 500 steps.
    let longest = episodes.iter().filter_map(|e| e["length"].as_u64()).max();
    assert!(longest.is_some_and(|l| l <= 500), "longest episode {longest:?}");
}

/// An actor stopped with SIGSTOP mid-run (to the learner a hung environment
/// looks the same: the actor could step and sends nothing) holds up a
/// lockstep run, whose every round waits for it. After `--actor-timeout`
/// the launcher kills it and restarts it (with `-q` too: the watch does not
/// need the status line), the restarted actor rejoins and plays, and the run
/// ends; the other actor, which the rounds held back meanwhile, is not taken
/// for hung.
#[test]
fn a_stopped_actor_is_killed_after_its_timeout_and_the_lockstep_run_goes_on() {
    let dir = scratch("dist-stopped-actor");
    let metrics = dir.join("m.jsonl");
    let args = ["--actors", "2", "--algo", "dqn", "--seed", "1", "--episodes", "200", "--lockstep", "8"];
    let more = ["--actor-timeout", "4", "--restart-backoff", "0.5", "--max-seconds", "120", "-q"];
    let launcher = spawn_launcher(&[&args[..], &more[..]].concat(), &metrics);
    wait_for_lines(&metrics, 40);
    signal("-STOP", child_of(launcher.id(), "--index 1").expect("actor 1 is running"));
    let stopped_at = lines_of(&metrics);

    let (episodes, summary, stderr) = ended_leaving_nothing(launcher, &metrics);
    let hung: Vec<&str> = stderr.lines().filter(|l| l.contains("has sent nothing")).collect();
    assert_eq!(hung.len(), 1, "{stderr}");
    assert!(hung[0].starts_with("launcher: actor-1 has sent nothing for 4."), "{stderr}");
    assert!(hung[0].ends_with("while it could step (a hung environment, or a stopped process; a slow one needs a larger --actor-timeout than 4.0 s); killing it"), "{stderr}");
    assert!(stderr.contains("actor actor-1 exited with signal: 9"), "{stderr}");
    assert!(stderr.contains("launcher: restarting actor-1 in 0.5 s (restart 1 of at most 3)"), "{stderr}");
    assert!(stderr.contains("1 actor restarts"), "{stderr}");
    assert_eq!(summary["episodes"], 200, "{summary}");
    let replayed = episodes[stopped_at + 10..].iter().filter(|e| e["actor"] == 1).count();
    assert!(replayed > 10, "the restarted actor 1 played {replayed} episodes");
}

/// A learner stopped (SIGSTOP) for longer than `--actor-timeout` is named,
/// once; its actors, which it held back meanwhile, are not taken for hung;
/// continued (SIGCONT), it finishes the run.
#[test]
fn a_stopped_learner_is_named_and_its_actors_are_left_alone() {
    let dir = scratch("dist-stopped-learner");
    let metrics = dir.join("m.jsonl");
    let args = ["--actors", "2", "--algo", "dqn", "--seed", "1", "--episodes", "150", "--actor-timeout", "2", "-q"];
    let launcher = spawn_launcher(&args, &metrics);
    wait_for_lines(&metrics, 30);
    let learner = child_of(launcher.id(), "learner").expect("the learner is running");
    signal("-STOP", learner);
    std::thread::sleep(std::time::Duration::from_millis(3_500));
    signal("-CONT", learner);
    let (_, summary, stderr) = ended_leaving_nothing(launcher, &metrics);
    assert_eq!(summary["episodes"], 150, "{summary}");
    let named: Vec<&str> = stderr.lines().filter(|l| l.contains("the learner has published nothing")).collect();
    assert_eq!(named.len(), 1, "{stderr}");
    assert!(named[0].starts_with("launcher: the learner has published nothing for 2."), "{stderr}");
    assert!(!stderr.contains("has sent nothing"), "an actor was taken for hung: {stderr}");
}

/// Whether process `pid` runs (a zombie, which only its reaper can remove,
/// does not).
fn running(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .is_ok_and(|stat| stat.rsplit_once(") ").is_some_and(|(_, rest)| !rest.starts_with('Z')))
}

/// The launcher killed with SIGKILL, which it cannot act on: its learner and
/// actors do not run on as orphans. The learner ends as on Ctrl-C (its
/// parent-death signal), writing its summary and its `--save`, which plays.
#[test]
fn a_killed_launcher_takes_its_run_with_it_and_its_learner_saves_the_policy() {
    let dir = scratch("dist-kill-launcher");
    let (metrics, save) = (dir.join("m.jsonl"), dir.join("p.rlp"));
    let save_s = save.display().to_string();
    let mut launcher =
        spawn_launcher(&["--actors", "2", "--algo", "dqn", "--episodes", "100000", "--save", &save_s, "-q"], &metrics);
    wait_for_lines(&metrics, 30);
    let learner = child_of(launcher.id(), "learner").expect("the learner is running");
    let children: Vec<u32> = std::iter::once(learner)
        .chain((0..2).filter_map(|i| child_of(launcher.id(), &format!("--index {i}"))))
        .collect();
    assert_eq!(children.len(), 3, "learner and 2 actors");
    let cmdline =
        String::from_utf8_lossy(&std::fs::read(format!("/proc/{learner}/cmdline")).unwrap()).replace('\0', " ");
    let run =
        cmdline.split("--run ").nth(1).and_then(|r| r.split(' ').next()).expect("the learner's --run").to_string();
    launcher.kill().unwrap();
    launcher.wait().unwrap();
    let start = std::time::Instant::now();
    while children.iter().any(|&pid| running(pid)) {
        assert!(start.elapsed().as_secs() < 20, "still running 20 s after the launcher died: {children:?}");
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    assert!(processes_mentioning(&format!("--run {run}")).iter().all(|c| c.is_empty()), "processes left behind");
    let text = std::fs::read_to_string(&metrics).unwrap();
    let summary: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(summary["summary"]["stopped"], "signal", "{summary}");
    let out = Command::new(bin("launcher"))
        .args(["eval", "--weights", &save_s, "--episodes", "3", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// The learner killed with SIGKILL mid-run: the launcher restarts it from
/// its last checkpoint, the actors (never restarted) reconnect to it by
/// themselves, and training reaches its goal; the metrics file numbers the
/// episodes 1, 2, ... without a gap or a repeat; nothing is left behind.
#[test]
fn a_killed_learner_resumes_from_its_checkpoint_and_the_run_reaches_its_goal() {
    let dir = scratch("dist-kill-learner");
    let metrics = dir.join("m.jsonl");
    let args = ["--actors", "2", "--algo", "dqn", "--seed", "1", "--episodes", "1500", "--until-ema", "-100"];
    let more = ["--checkpoint-every", "3000", "--restart-backoff", "0.5", "--max-seconds", "300", "-q"];
    let launcher = spawn_launcher(&[&args[..], &more[..]].concat(), &metrics);
    wait_for_lines(&metrics, 150);
    let victim = child_of(launcher.id(), "learner").expect("the learner is running");
    let actors_before: Vec<u32> = (0..2).filter_map(|i| child_of(launcher.id(), &format!("--index {i}"))).collect();
    signal("-KILL", victim);
    std::thread::sleep(std::time::Duration::from_secs(3));
    let actors_after: Vec<u32> = (0..2).filter_map(|i| child_of(launcher.id(), &format!("--index {i}"))).collect();
    assert_eq!(actors_before, actors_after, "the actors were not restarted");

    let (episodes, stderr) = reached_its_goal_leaving_nothing(launcher, &metrics);
    assert!(stderr.contains("launcher: restarting the learner from its last checkpoint"), "{stderr}");
    assert!(stderr.contains("resuming from"), "{stderr}");
    assert!(stderr.contains("(1 restarts)"), "{stderr}");
    let numbers: Vec<u64> = episodes.iter().map(|e| e["episode"].as_u64().unwrap()).collect();
    assert!(numbers.iter().enumerate().all(|(i, &n)| n == i as u64 + 1), "episodes not numbered 1, 2, ...");
}

/// What a run whose launcher died left in /dev/shm is removed when the next
/// run starts.
#[test]
fn leftovers_of_dead_runs_are_removed_at_start() {
    let mut dead = Command::new("true").spawn().unwrap();
    let pid = dead.id();
    dead.wait().unwrap();
    let leftover = std::path::PathBuf::from(format!("/dev/shm/rl_r{pid}-1_leftover"));
    std::fs::write(&leftover, b"left by a killed run").unwrap();
    let dir = scratch("dist-dead-runs");
    let (_, summary, stderr) =
        launch(&dir, "m.jsonl", &["--actors", "1", "--algo", "q", "--hidden", "16", "--episodes", "3"]);
    assert_eq!(summary["episodes"], 3);
    assert!(!leftover.exists(), "the dead run's segment is still there: {stderr}");
    assert!(stderr.contains(&format!("r{pid}-1")), "{stderr}");
}
