//! `launcher --env gym:<Id>`: runs whose actors are Python processes
//! (`python -m rl_actor`, the package in `python/`) stepping Gymnasium
//! environments, supervised by the launcher like Rust actors; mixed runs;
//! `launcher eval` through Gymnasium; and the clear errors where a gym env
//! cannot work or the interpreter lacks something.
//!
//! The tests that run Python take the interpreter from `$RL_PYTHON` and are
//! skipped (saying why) when it is not set, unless `RL_REQUIRE_PYTHON=1`
//! (as `.ci/run` sets, after `pip install -e python/` into `target/pyenv`).

use integration_tests::{bin, child_of, launch, metrics_without_wall_time, python_or_skip, scratch};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// `launcher ARGS` with `RL_PYTHON` set to `python` (if any).
fn launcher(args: &[&str], python: Option<&Path>) -> Output {
    let mut cmd = Command::new(bin("launcher"));
    cmd.args(args);
    match python {
        Some(p) => cmd.env("RL_PYTHON", p),
        None => cmd.env_remove("RL_PYTHON"),
    };
    cmd.output().expect("run the launcher")
}

/// `launcher ARGS` with `RL_PYTHON` set to `python` and `PYTHONPATH` to
/// `modules`, where a test wrote the modules its `--gym-module`s name.
fn launcher_with_modules(args: &[&str], python: &Path, modules: &Path) -> Output {
    let mut cmd = Command::new(bin("launcher"));
    cmd.args(args).env("RL_PYTHON", python).env("PYTHONPATH", modules);
    cmd.output().expect("run the launcher")
}

/// The launcher failed with exit code 2 and a message containing every one of `needles`.
fn fails_saying(out: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "expected a clear error, got {:?}: {stderr}", out.status);
    for n in needles {
        assert!(stderr.contains(n), "expected {n:?} in: {stderr}");
    }
}

/// `launcher eval --weights save --episodes N --seed S --json` and `extra`
/// with `python`: its one JSON line, checked to name `env` and `episodes`
/// episodes.
fn eval_json(save: &str, env: &str, episodes: u64, seed: u64, extra: &[&str], python: &Path) -> serde_json::Value {
    let (n, seed) = (episodes.to_string(), seed.to_string());
    let args = [&["eval", "--weights", save, "--episodes", &n, "--seed", &seed, "--json"], extra].concat();
    let out = launcher(&args, Some(python));
    assert!(out.status.success(), "eval failed: {}", String::from_utf8_lossy(&out.stderr));
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON line");
    assert_eq!((line["env"].as_str(), line["episodes"].as_u64()), (Some(env), Some(episodes)), "{line}");
    line
}

/// A launcher run with `args` and `--save` in a new scratch directory
/// `name`: the saved policy's path, then what [`launch`] returns.
fn train_and_save(name: &str, args: &[&str]) -> (String, Vec<serde_json::Value>, serde_json::Value, String) {
    let dir = scratch(name);
    let save = dir.join("policy.rlp").display().to_string();
    let (episodes, summary, stderr) =
        launch(&dir, "m.jsonl", &args.iter().copied().chain(["--save", &save]).collect::<Vec<_>>());
    (save, episodes, summary, stderr)
}

/// Episodes of the metrics file `path` so far.
fn lines_of(path: &Path) -> usize {
    std::fs::read_to_string(path).map(|t| t.lines().count()).unwrap_or(0)
}

/// Measured on this machine (2 cores): `--preset tuned` DQN on CartPole
/// (`Config::tuned_for`'s settings, with biases, the gym default), 2 Python
/// actors in `--lockstep 8` (deterministic: the same metrics run after run):
/// the 100-episode mean reaches 475 at episode 507 (124.5 k env steps,
/// 44–70 s on 2 busy cores) on seed 1; 450 and 385 episodes on seeds 2 and
/// 3. The budget is 1000 episodes (about twice the measured 507) and 300 s;
/// the saved policy then plays 500 in each of 10 greedy episodes of seed 5.
#[test]
fn dqn_learns_cartpole_with_two_python_actors_and_eval_plays_it_through_gymnasium() {
    let Some(py) = python_or_skip("dqn_learns_cartpole") else { return };
    let args = ["--actors", "2", "--env", "gym:CartPole-v1", "--algo", "dqn", "--preset", "tuned", "--seed", "1"];
    let (save_s, episodes, summary, stderr) = train_and_save(
        "gym-cartpole",
        &[&args[..], &["--lockstep", "8", "--until-mean100", "475", "--episodes", "1000", "--max-seconds", "300"]]
            .concat(),
    );
    assert_eq!(summary["env"], "gym:CartPole-v1", "{summary}");
    assert_eq!(summary["stopped"], "until-mean100", "goal not reached: {summary}\n{stderr}");
    assert!(stderr.contains("gym:CartPole-v1 (Gymnasium's CartPole-v1): 4 observations, 2 actions"), "{stderr}");
    assert!(stderr.contains("learner and 2 Python actors"), "{stderr}");
    assert!(episodes.iter().any(|e| e["actor"] == 0) && episodes.iter().any(|e| e["actor"] == 1));

    let line = eval_json(&save_s, "gym:CartPole-v1", 10, 5, &[], &py);
    // A return is the episode's length: 1 to 500; a learned policy balances far longer than a random one (~22).
    let (mean, min, max) =
        (line["mean"].as_f64().unwrap(), line["min"].as_f64().unwrap(), line["max"].as_f64().unwrap());
    // Measured: 500 in each of the 10 greedy episodes.
    assert!(min >= 1.0 && max <= 500.0 && mean >= 475.0, "greedy returns {line}");
    // The same policy and seed play the same episodes (Gymnasium seeded by the first reset).
    assert_eq!(eval_json(&save_s, "gym:CartPole-v1", 10, 5, &[], &py)["mean"], line["mean"]);

    // A CartPole policy is not an Acrobot one.
    let out = launcher(&["eval", "--weights", &save_s, "--env", "acrobot-v1"], Some(&py));
    fails_saying(&out, &["a policy for gym:CartPole-v1, not acrobot-v1"]);
}

/// An env whose observation space is not a 1-D Box: FrozenLake-v1's
/// `Discrete(16)` reaches the learner one-hot, 16 values, in training and in
/// `launcher eval`. Measured (`--lockstep 8`, seed 2, 1500 episodes, 12 s):
/// the last 500 training episodes reach the goal in 64.6 % of them (a
/// random policy: about 1.5 %; the slippery lake's optimum about 74–82 %), and
/// the saved policy in 57 of 100 greedy episodes. The final greedy policy of
/// other seeds can be much worse (0 of 100 seen), so only the training is
/// held to a figure: at least 30 %.
#[test]
fn a_discrete_observation_reaches_the_learner_one_hot_and_frozen_lake_is_learned() {
    let Some(py) = python_or_skip("a_discrete_observation") else { return };
    let args = ["--actors", "1", "--env", "gym:FrozenLake-v1", "--algo", "dqn", "--preset", "tuned", "--seed", "2"];
    let (save_s, episodes, summary, stderr) =
        train_and_save("gym-frozen-lake", &[&args[..], &["--lockstep", "8", "--episodes", "1500"]].concat());
    assert_eq!(summary["episodes"], 1500, "{summary}\n{stderr}");
    assert!(stderr.contains("gym:FrozenLake-v1 (Gymnasium's FrozenLake-v1): 16 observations (Discrete(16) flattened), 4 actions, 100-step limit"), "{stderr}");
    let last: Vec<f64> = episodes[episodes.len() - 500..].iter().map(|e| e["return"].as_f64().unwrap()).collect();
    assert!(last.iter().all(|&r| r == 0.0 || r == 1.0), "a FrozenLake return is 0 or 1");
    let share = last.iter().sum::<f64>() / 500.0;
    assert!(share >= 0.3, "the last 500 episodes reached the goal in {:.1} %", 100.0 * share);
    let line = eval_json(&save_s, "gym:FrozenLake-v1", 100, 77, &[], &py);
    assert!((0.0..=1.0).contains(&line["mean"].as_f64().unwrap()), "{line}");
}

/// A continuous action space played through `action-bins`: Pendulum-v1's
/// torque in [−2, 2] as 5 values (−2, −1, 0, 1, 2), the tuned DQN, nothing
/// tuned for Pendulum. Measured (`--lockstep 8`, 100 episodes = 20 k env
/// steps, 4 s): on seeds 1–5 the first 20 episodes' mean return is −1165 to
/// −1386 and the last 20's −115 to −219; `launcher eval` of the saved policy,
/// 20 greedy episodes of seed 77: −161 to −211 (seed 2, tested: −1165, −115,
/// −161). A torque table that played anything else — one value, the wrong
/// bounds — would not swing the pendulum up.
#[test]
fn a_continuous_action_space_is_binned_and_pendulum_is_learned() {
    let Some(py) = python_or_skip("a_continuous_action_space") else { return };
    let env = "gym:Pendulum-v1,action-bins=5";
    let args = ["--actors", "1", "--env", env, "--algo", "dqn", "--preset", "tuned", "--seed", "2"];
    let (save_s, episodes, summary, stderr) =
        train_and_save("gym-pendulum", &[&args[..], &["--lockstep", "8", "--episodes", "100"]].concat());
    assert_eq!(summary["episodes"], 100, "{summary}\n{stderr}");
    assert!(
        stderr.contains(
            "gym:Pendulum-v1,action-bins=5 (Gymnasium's Pendulum-v1): 3 observations, 5 actions (Box(-2.0, 2.0, (1,), float32) as 5 values per dimension), 200-step limit"
        ),
        "{stderr}"
    );
    let returns: Vec<f64> = episodes.iter().map(|e| e["return"].as_f64().unwrap()).collect();
    let mean = |r: &[f64]| r.iter().sum::<f64>() / r.len() as f64;
    let (first, last) = (mean(&returns[..20]), mean(&returns[returns.len() - 20..]));
    assert!(first < -800.0 && last > -400.0, "the first 20 episodes' mean {first:.1}, the last 20's {last:.1}");
    let line = eval_json(&save_s, env, 20, 77, &[], &py);
    assert!(line["mean"].as_f64().unwrap() > -400.0, "{line}");
    // The same id with other options: the first 50 steps of the same episodes
    // (every step costs something, so the return is higher).
    let short = "gym:Pendulum-v1,action-bins=5,max_episode_steps=50";
    let part = eval_json(&save_s, short, 20, 77, &["--env", short], &py);
    assert!(part["mean"].as_f64() > line["mean"].as_f64(), "50 steps {part}, 200 steps {line}");
    let out = launcher(&["eval", "--weights", &save_s, "--env", "gym:Pendulum-v1"], Some(&py));
    fails_saying(&out, &["is continuous: give its name the option action-bins=K"]);
    // 7 torques would take the policy's 5 indices with other meanings.
    let out = launcher(&["eval", "--weights", &save_s, "--env", "gym:Pendulum-v1,action-bins=7"], Some(&py));
    fails_saying(&out, &["a policy of 3 observations and 5 actions does not fit: it takes action 5 too"]);
}

/// Measured: the tuned DQN with one Rust actor on acrobot-v1 and one Python
/// actor on Gymnasium's Acrobot-v1 reaches an EMA of -100 after 156
/// episodes (25 k env steps, 2 s), 79 and 77 episodes from each; budget 600.
#[test]
fn a_mixed_run_learns_from_a_rust_and_a_python_actor() {
    let Some(_py) = python_or_skip("a_mixed_run_learns") else { return };
    let dir = scratch("gym-mixed");
    let (episodes, summary, stderr) = launch(
        &dir,
        "m.jsonl",
        &["--actors", "2", "--python-actors", "1", "--env", "acrobot-v1", "--algo", "dqn", "--preset", "tuned"]
            .into_iter()
            .chain(["--seed", "1", "--until-ema", "-100", "--episodes", "600", "--max-seconds", "120"])
            .collect::<Vec<_>>(),
    );
    assert_eq!(summary["stopped"], "until-ema", "EMA -100 not reached: {summary}\n{stderr}");
    assert!(stderr.contains("learner and 2 actors (1 Rust, 1 Python)"), "{stderr}");
    let from = |a: u64| episodes.iter().filter(|e| e["actor"] == a).count();
    assert!(from(0) >= 20 && from(1) >= 20, "episodes from the Rust actor {}, the Python actor {}", from(0), from(1));
    assert!(stderr.contains("0 of 2 actors ended with an error"), "{stderr}");
}

/// Only Python actors step a `gym:` env, so without `--actors` a run has
/// one (the 5 episodes of a random-ish CartPole DQN take a few seconds).
/// The name's `max_episode_steps=6` reaches `gymnasium.make`: no episode is
/// longer (a random CartPole episode lasts about 20 steps).
#[test]
fn a_gym_env_without_actors_given_runs_one_python_actor() {
    let Some(_py) = python_or_skip("a_gym_env_without_actors_given") else { return };
    let dir = scratch("gym-default-actors");
    let env = "gym:CartPole-v1,max_episode_steps=6";
    let (episodes, summary, stderr) =
        launch(&dir, "m.jsonl", &["--env", env, "--algo", "dqn", "--episodes", "5", "--seed", "3"]);
    assert!(stderr.contains("learner and 1 Python actor ("), "{stderr}");
    assert_eq!(summary["episodes"], 5, "{summary}");
    assert!(episodes.iter().all(|e| e["actor"] == 0), "{episodes:?}");
    let lengths: Vec<u64> = episodes.iter().map(|e| e["length"].as_u64().unwrap()).collect();
    assert!(lengths.iter().all(|&l| l <= 6) && lengths.contains(&6), "{lengths:?}");
}

/// `--eval-every` on a `gym:` env: the learner plays the greedy policy
/// through Gymnasium (`rl_actor serve`, started once), keeps the best one,
/// and in `--lockstep` the metrics file, evaluations included, is the same
/// on every run (wall times aside).
#[test]
fn eval_every_plays_a_gym_env_through_gymnasium_and_repeats_in_lockstep() {
    let Some(_py) = python_or_skip("eval_every_plays_a_gym_env") else { return };
    let dir = scratch("gym-eval-every");
    let run = |name: &str| {
        let save = dir.join(format!("{name}.rlp")).display().to_string();
        let args = ["--actors", "1", "--env", "gym:CartPole-v1", "--algo", "dqn", "--episodes", "20", "--seed", "4"];
        let eval = ["--lockstep", "8", "--eval-every", "10", "--eval-episodes", "2", "--save", &save];
        let (lines, summary, stderr) =
            launch(&dir, &format!("{name}.jsonl"), &args.into_iter().chain(eval).collect::<Vec<_>>());
        assert_eq!(summary["episodes"], 20, "{summary}\n{stderr}");
        assert!(Path::new(&format!("{save}.best")).is_file(), "no best policy: {stderr}");
        lines.into_iter().filter_map(|l| l.get("eval").cloned()).collect::<Vec<_>>()
    };
    let evals = run("a");
    assert_eq!(evals.iter().map(|e| e["episode"].as_u64()).collect::<Vec<_>>(), [Some(10), Some(20)], "{evals:?}");
    for e in &evals {
        // CartPole pays 1 a step, up to its 500-step limit.
        let mean = e["mean"].as_f64().unwrap();
        assert!((1.0..=500.0).contains(&mean) && e["episodes"] == 2, "{e}");
    }
    run("b");
    let (a, b) = (metrics_without_wall_time(&dir.join("a.jsonl")), metrics_without_wall_time(&dir.join("b.jsonl")));
    assert_eq!(a, b, "two lockstep runs with evaluations differ");
}

/// A built-in's policy also plays on its Gymnasium twin, and the returns
/// there are of the same policy (Acrobot: -500 to 0 per episode).
#[test]
fn a_built_in_policy_plays_on_its_gymnasium_twin() {
    let Some(py) = python_or_skip("a_built_in_policy_plays_on_its_twin") else { return };
    let dir = scratch("gym-twin");
    let save = dir.join("acrobot.rlp");
    let save_s = save.display().to_string();
    let (_, summary, _) = launch(
        &dir,
        "m.jsonl",
        &["--actors", "0", "--algo", "dqn", "--preset", "tuned", "--episodes", "60", "--save", &save_s],
    );
    assert_eq!(summary["env"], "acrobot-v1");
    let out =
        launcher(&["eval", "--weights", &save_s, "--env", "gym:Acrobot-v1", "--episodes", "3", "--json"], Some(&py));
    assert!(out.status.success(), "eval failed: {}", String::from_utf8_lossy(&out.stderr));
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON line");
    assert_eq!(line["env"], "gym:Acrobot-v1");
    let (min, max) = (line["min"].as_f64().unwrap(), line["max"].as_f64().unwrap());
    assert!((-500.0..=0.0).contains(&min) && (-500.0..=0.0).contains(&max), "{line}");
    let out = launcher(&["eval", "--weights", &save_s, "--env", "gym:MountainCar-v0"], Some(&py));
    fails_saying(&out, &["a policy for acrobot-v1, not gym:MountainCar-v0", "Gymnasium twin"]);
}

/// A user's own environment, registered by a module given with
/// `--gym-module`, trains and plays like Gymnasium's own.
#[test]
fn a_users_registered_env_works_with_gym_module() {
    let Some(py) = python_or_skip("a_users_registered_env") else { return };
    let dir = scratch("gym-module");
    std::fs::write(
        dir.join("my_envs.py"),
        "import gymnasium, numpy as np\n\
         gymnasium.register(id='MyCart-v0', entry_point='gymnasium.envs.classic_control:CartPoleEnv', max_episode_steps=50)\n\
         class Wide(gymnasium.Env):\n\
         \x20   observation_space = gymnasium.spaces.Box(-1.0, 1.0, (1025,), np.float32)\n\
         \x20   action_space = gymnasium.spaces.Discrete(2)\n\
         gymnasium.register(id='Wide-v0', entry_point=Wide)\n",
    )
    .unwrap();
    let save = dir.join("mine.rlp").display().to_string();
    let metrics = dir.join("m.jsonl");
    let metrics_s = metrics.display().to_string();
    let train = ["--actors", "1", "--env", "gym:MyCart-v0", "--gym-module", "my_envs", "--algo", "td-a2c"];
    let keep = ["--episodes", "30", "--save", &save, "-q", "--metrics", &metrics_s];
    let out = launcher_with_modules(&[&train[..], &keep[..]].concat(), &py, &dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("(Gymnasium's MyCart-v0): 4 observations, 2 actions, 50-step limit"), "{stderr}");
    let text = std::fs::read_to_string(&metrics).unwrap();
    let summary: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(
        (summary["summary"]["env"].as_str(), summary["summary"]["episodes"].as_u64()),
        (Some("gym:MyCart-v0"), Some(30))
    );
    // Observations wider than a transition carries are refused before anything starts.
    let wide = ["--actors", "1", "--env", "gym:Wide-v0", "--gym-module", "my_envs", "--algo", "dqn"];
    let out = launcher_with_modules(&wide, &py, &dir);
    fails_saying(&out, &["gym:Wide-v0: ", "1025", "1024"]);
    // Without the module, Gymnasium does not know the id; with it, eval plays it (at most 50 steps an episode).
    let out = launcher(&["--actors", "1", "--env", "gym:MyCart-v0", "--algo", "td-a2c"], Some(&py));
    fails_saying(&out, &["gym:MyCart-v0: "]);
    let eval = ["eval", "--weights", &save, "--gym-module", "my_envs", "--episodes", "3", "--json"];
    let out = launcher_with_modules(&eval, &py, &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(line["max"].as_f64().unwrap() <= 50.0 && line["min"].as_f64().unwrap() >= 1.0, "{line}");
}

/// A Python actor killed with SIGKILL is restarted by the launcher like a
/// Rust one, rejoins the running learner and plays again.
#[test]
fn a_killed_python_actor_is_restarted() {
    let Some(py) = python_or_skip("a_killed_python_actor_is_restarted") else { return };
    let dir = scratch("gym-kill");
    let metrics = dir.join("m.jsonl");
    let run = Command::new(bin("launcher"))
        .args(["--actors", "2", "--env", "gym:CartPole-v1", "--algo", "td-a2c", "--preset", "tuned", "--seed", "2"])
        .args(["--episodes", "1000000", "--max-seconds", "25", "--restart-backoff", "0.5", "-q", "--metrics"])
        .arg(&metrics)
        .env("RL_PYTHON", &py)
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the launcher");
    let start = Instant::now();
    while lines_of(&metrics) < 50 {
        assert!(start.elapsed() < Duration::from_secs(60), "no episodes within 60 s");
        std::thread::sleep(Duration::from_millis(50));
    }
    let victim = child_of(run.id(), "--index 0").expect("actor 0 is a child of the launcher");
    let cmdline =
        String::from_utf8_lossy(&std::fs::read(format!("/proc/{victim}/cmdline")).unwrap()).replace('\0', " ");
    assert!(cmdline.contains(" -m rl_actor --run "), "actor 0 is not a Python actor: {cmdline}");
    assert!(Command::new("kill").args(["-KILL", &victim.to_string()]).status().unwrap().success());
    let killed_at = lines_of(&metrics);
    let out = run.wait_with_output().expect("the launcher ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("actor actor-0 exited with signal: 9"), "{stderr}");
    assert!(stderr.contains("launcher: restarting actor-0 in 0.5 s (restart 1 of at most 3)"), "{stderr}");
    assert!(stderr.contains("1 actor restarts"), "{stderr}");
    let text = std::fs::read_to_string(&metrics).unwrap();
    let after: Vec<serde_json::Value> =
        text.lines().skip(killed_at + 20).filter_map(|l| serde_json::from_str(l).ok()).collect();
    let replayed = after.iter().filter(|e| e["actor"] == 0).count();
    assert!(replayed > 10, "the restarted Python actor 0 played {replayed} episodes after the kill");
}

/// An environment whose step never returns: the launcher kills its Python
/// actor after `--actor-timeout`, restarts it, kills it again when it hangs
/// again, and then, with no actor left, stops the run with a message that
/// says so, instead of waiting for ever.
#[test]
fn a_python_env_that_hangs_is_killed_restarted_and_given_up_on() {
    let Some(py) = python_or_skip("a_python_env_that_hangs") else { return };
    let dir = scratch("gym-hangs");
    std::fs::write(
        dir.join("hanging_envs.py"),
        "import time, gymnasium, numpy as np\n\
         class HangsAt20(gymnasium.Env):\n\
         \x20   observation_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), np.float32)\n\
         \x20   action_space = gymnasium.spaces.Discrete(2)\n\
         \x20   t = 0\n\
         \x20   def reset(self, *, seed=None, options=None):\n\
         \x20       return np.zeros(1, np.float32), {}\n\
         \x20   def step(self, action):\n\
         \x20       HangsAt20.t += 1\n\
         \x20       if HangsAt20.t == 20:\n\
         \x20           time.sleep(3600)\n\
         \x20       return np.zeros(1, np.float32), 0.0, False, False, {}\n\
         gymnasium.register(id='HangsAt20-v0', entry_point=HangsAt20, disable_env_checker=True)\n",
    )
    .unwrap();
    let start = Instant::now();
    let run = ["--env", "gym:HangsAt20-v0", "--gym-module", "hanging_envs", "--algo", "dqn", "--envs", "1"];
    let watch = ["--actor-timeout", "4", "--max-restarts", "1", "--restart-backoff", "0.5", "-q"];
    let out = launcher_with_modules(&[&run[..], &watch[..]].concat(), &py, &dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(start.elapsed() < Duration::from_secs(90), "took {:?}: {stderr}", start.elapsed());
    let hung = stderr.lines().filter(|l| l.starts_with("launcher: actor-0 has sent nothing for 4.")).count();
    assert_eq!(hung, 2, "{stderr}");
    assert!(stderr.contains("launcher: restarting actor-0 in 0.5 s (restart 1 of at most 1)"), "{stderr}");
    // Its failure report says where it hung: faulthandler's stack, on the
    // SIGUSR1 the launcher sends before its SIGKILL.
    let report =
        stderr.split("launcher: actor actor-0 exited with signal: 9 (SIGKILL); last lines of its stderr:").nth(1);
    let report = report.and_then(|r| r.split("\nlauncher: ").next()).unwrap_or_default();
    assert!(report.contains("hanging_envs.py\", line 11 in step"), "{stderr}");
    assert!(
        stderr.contains("giving up on it (--max-restarts 1); no actor is left, so the learner is stopped"),
        "{stderr}"
    );
    assert!(stderr.contains("1 of 1 actors ended with an error; 1 actor restarts"), "{stderr}");
    assert!(stderr.contains("every actor failed beyond --max-restarts"), "{stderr}");
}

/// An unknown Gymnasium id is refused before anything starts, with
/// Gymnasium's reason; so is a continuous action space without
/// `action-bins`, saying how to give it, and an option that does nothing.
#[test]
fn an_unknown_gymnasium_id_is_a_clear_error() {
    let Some(py) = python_or_skip("an_unknown_gymnasium_id") else { return };
    let out = launcher(&["--actors", "1", "--env", "gym:NoSuch-v9", "--algo", "dqn"], Some(&py));
    fails_saying(&out, &["gym:NoSuch-v9: ", "NoSuch", "rl_actor describe"]);
    let out = launcher(&["--actors", "1", "--env", "gym:Pendulum-v1", "--algo", "dqn"], Some(&py));
    fails_saying(&out, &["is continuous: give its name the option action-bins=K (gym:Pendulum-v1,action-bins=5)"]);
    let out = launcher(&["--actors", "1", "--env", "gym:CartPole-v1,action-bins=3", "--algo", "dqn"], Some(&py));
    fails_saying(&out, &["gym:CartPole-v1,action-bins=3: action-bins does nothing"]);
}

/// An interpreter that does not exist, or lacks the package, is named with
/// the install line; nothing is started.
#[test]
fn a_missing_interpreter_or_package_is_a_clear_error() {
    let args = ["--actors", "1", "--env", "gym:CartPole-v1", "--algo", "dqn", "--python", "/nonexistent/python3"];
    fails_saying(
        &launcher(&args, None),
        &["cannot run the Python interpreter /nonexistent/python3 (--python)", "--python PATH"],
    );
    let out =
        launcher(&["--actors", "1", "--env", "gym:CartPole-v1", "--algo", "dqn"], Some(Path::new("/nonexistent/py")));
    fails_saying(&out, &["/nonexistent/py ($RL_PYTHON)"]);

    let Some(py) = python_or_skip("a_missing_package") else { return };
    // A bare venv of the same Python: no rl_actor, no gymnasium.
    let dir = scratch("gym-bare-venv");
    let venv = dir.join("bare");
    let made = Command::new(&py).args(["-m", "venv", "--without-pip"]).arg(&venv).status().expect("python -m venv");
    assert!(made.success(), "cannot make a bare venv with {}", py.display());
    let bare = venv.join("bin/python");
    let out = launcher(&["--actors", "1", "--env", "gym:CartPole-v1", "--algo", "dqn"], Some(&bare));
    let bare_s = bare.display().to_string();
    fails_saying(&out, &[&format!("{bare_s} ($RL_PYTHON) has no module 'rl_actor'"), "-m pip install -e python/"]);
    let out = launcher(&["--actors", "2", "--python-actors", "1", "--algo", "dqn", "--python", &bare_s], None);
    fails_saying(&out, &["(--python) has no module 'rl_actor'"]);
}

/// Where a gym env cannot work, and flags that do nothing: errors naming
/// the flag, before any Python runs (no interpreter needed).
#[test]
fn what_cannot_work_with_a_gym_env_is_refused_by_name() {
    let none = None;
    let gym = ["--env", "gym:CartPole-v1", "--algo", "dqn"];
    fn with<'a>(gym: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
        gym.iter().chain(extra).copied().collect()
    }
    fails_saying(
        &launcher(&with(&gym, &["--actors", "0"]), none),
        &["gym:CartPole-v1 is stepped by Python actors only"],
    );
    fails_saying(
        &launcher(&with(&gym, &["--actors", "2", "--python-actors", "1"]), none),
        &["--python-actors 1: gym:CartPole-v1 is stepped by Python actors only"],
    );
    fails_saying(
        &launcher(&["--actors", "2", "--python-actors", "3", "--algo", "dqn"], none),
        &["--python-actors 3 is more than --actors 2"],
    );
    fails_saying(
        &launcher(&["--actors", "2", "--algo", "dqn", "--python", "/usr/bin/python3"], none),
        &["--python does nothing: this run has no Python actor"],
    );
    fails_saying(
        &launcher(&["--actors", "2", "--python-actors", "1", "--algo", "dqn", "--gym-module", "my_pkg"], none),
        &["--gym-module does nothing with --env acrobot-v1"],
    );
    fails_saying(
        &launcher(&["--actors", "0", "--algo", "dqn", "--python-actors", "0"], none),
        &["--python-actors does nothing with --actors 0"],
    );
    let dir = scratch("gym-refusals");
    let bad = launcher(&["--actors", "1", "--env", "gym:", "--algo", "dqn"], none);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown environment 'gym:'"));
    let toml = dir.join("c.toml");
    std::fs::write(&toml, "obs_dim = 4\nn_actions = 2\n").unwrap();
    fails_saying(
        &launcher(&with(&gym, &["--actors", "1", "--config", &toml.display().to_string()]), none),
        &["only the launcher sets these keys"],
    );
}

/// The learner alone: a gym env without the launcher's sizes is refused
/// with what to do.
#[test]
fn the_learner_refuses_a_gym_env_it_cannot_serve() {
    let out = Command::new(bin("learner"))
        .args(["--run", "gymtest-no-sizes", "--actors", "1", "--env", "gym:CartPole-v1", "--algo", "dqn", "-q"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("start the run with `launcher --env gym:CartPole-v1 --actors N`"), "{stderr}");
    let out = Command::new(bin("learner")).args(["--env", "gym:CartPole-v1", "--algo", "dqn"]).output().unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot train in one process"));
    // Its --python serves a gym: env to --eval-every, and only that.
    let out = Command::new(bin("learner"))
        .args(["--run", "gymtest-python", "--actors", "1", "--algo", "dqn", "--python", "/usr/bin/python3"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--python does nothing here: it serves a gym: env's evaluation episodes"), "{stderr}");
}

/// Python actors record as Rust ones do (`--record DIR`, the same `.tdat`
/// format), and the learner alone reads, checks and learns from the
/// recording of a `gym:` env, playing its evaluation through Gymnasium.
#[test]
fn a_gym_run_is_recorded_by_its_python_actors_and_learned_from_offline() {
    let Some(py) = python_or_skip("a_gym_run_is_recorded") else { return };
    let dir = scratch("gym-record");
    let rec = dir.join("rec");
    let rec_s = rec.display().to_string();
    let args = ["--env", "gym:CartPole-v1", "--actors", "1", "--algo", "dqn", "--episodes", "30", "--seed", "2"];
    let (_, summary, stderr) =
        launch(&dir, "m.jsonl", &args.into_iter().chain(["--record", &rec_s]).collect::<Vec<_>>());
    assert_eq!(summary["episodes"], 30, "{summary}\n{stderr}");
    let tdat = rec.join("actor-0.tdat");
    let tdat_s = tdat.display().to_string();

    // What the Python actor published, as the Rust reader sees it: whole
    // episodes whose every step continues the last (s of each record is the
    // s' before it), none rejected, broken or damaged.
    let out = Command::new(bin("learner")).args(["inspect", &tdat_s]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("gym:CartPole-v1 (4 observations, 2 actions), algo dqn, seed 2, actor 0"), "{text}");
    let episodes: u64 =
        text.split(" episodes, mean return").next().and_then(|l| l.rsplit(' ').next()).unwrap().parse().unwrap();
    assert!(episodes >= 30, "the learner counted 30 episodes, the recording holds {episodes}: {text}");
    assert!(text.contains("(0 rejected)") && text.contains("0 broken episodes"), "{text}");
    assert!(text.contains(" 0 discontinuities; environments: ") && text.contains("no damage"), "{text}");

    // Learned from offline, evaluated through Gymnasium, saved for launcher eval.
    let save = dir.join("offline.rlp");
    let save_s = save.display().to_string();
    let offline = |extra: &[&str]| {
        let mut cmd = Command::new(bin("learner"));
        cmd.args(["--from-recording", &tdat_s, "--env", "gym:CartPole-v1", "--algo", "dqn", "--updates", "300", "-q"]);
        cmd.args(extra).env("RL_PYTHON", &py).output().unwrap()
    };
    let out = offline(&["--eval-episodes", "3", "--save", &save_s]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("300 updates") && stderr.contains("over 3 episodes"), "{stderr}");
    let out = launcher(&["eval", "--weights", &save_s, "--episodes", "2", "--json"], Some(&py));
    assert!(out.status.success(), "eval failed: {}", String::from_utf8_lossy(&out.stderr));
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON line");
    assert_eq!(line["env"], "gym:CartPole-v1", "{line}");

    // The recording is of CartPole, not of the default environment; an
    // interpreter for no evaluation does nothing.
    let out = Command::new(bin("learner")).args(["--from-recording", &tdat_s, "--algo", "dqn"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("a recording of gym:CartPole-v1, not acrobot-v1 (give --env gym:CartPole-v1"), "{stderr}");
    assert!(!out.status.success());
    let out = offline(&["--eval-episodes", "0", "--python", "/usr/bin/python3"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--python does nothing here") && stderr.contains("--eval-episodes 0 plays none"),
        "{stderr}"
    );

    // What cannot play the evaluation is found before the updates, not after them.
    let lost = dir.join("lost.rlp");
    let out = Command::new(bin("learner"))
        .args(["--from-recording", &tdat_s, "--env", "gym:CartPole-v1", "--algo", "dqn", "--updates", "200000"])
        .args(["-q", "--eval-episodes", "2", "--python", "/nonexistent/python", "--save", &lost.display().to_string()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && stderr.contains("cannot run the Python interpreter"), "{stderr}");
    assert!(!stderr.contains("200000 updates") && !lost.exists(), "{stderr}");
    // Nor is a recording whose header's sizes are not Gymnasium's CartPole.
    for ((d, n), why) in [((5, 2), "its observations have 4 values"), ((4, 3), "action")] {
        let forged = dir.join(format!("forged-{d}-{n}.tdat"));
        let header = protocol::recording::RecordingHeader::new("gym:CartPole-v1", (d, n), protocol::AlgoId::Dqn, 1, 0);
        let mut w = protocol::recording::RecordingWriter::create(&forged, &header).unwrap();
        let step =
            protocol::OwnedTransition::zeros(protocol::TransitionHeader { reward: 1.0, ..Default::default() }, d);
        w.append(&protocol::OwnedTransition::batch(&vec![step; 100])).unwrap();
        drop(w);
        let out = Command::new(bin("learner"))
            .args(["--from-recording", &forged.display().to_string(), "--env", "gym:CartPole-v1", "--algo", "dqn"])
            .args(["-q", "--eval-episodes", "1"])
            .env("RL_PYTHON", &py)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let says = format!("the recordings say gym:CartPole-v1 has {d} observations and {n} actions (their header)");
        assert!(!out.status.success() && stderr.contains(&says) && stderr.contains(why), "{stderr}");
    }
}
