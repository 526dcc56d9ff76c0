//! The environment ports against Gymnasium: replays of the golden
//! trajectories in `tests/golden/` (written by `scripts/golden_gymnasium.py`),
//! plus reset-distribution, error and `VecEnv` auto-reset tests.
//!
//! `cargo test --release -p rlcore --test golden -- --ignored --nocapture`
//! also runs a rough steps-per-second measurement.

use std::f64::consts::PI;

use rand::Rng as _;
use rlcore::env::{Acrobot, CartPole, Env, EnvError, MountainCar, VecEnv, VecStep, make};
use rlcore::rng::{derive_seed, seeded};
use serde_json::Value;

// ----------------------------------------------------------------------------
// Golden files

struct Golden {
    gymnasium: String,
    episodes: Vec<Episode>,
    /// Every recorded transition: episode steps and single-step probes.
    steps: Vec<Step>,
}

struct Episode {
    name: String,
    start: Vec<f64>,
    complete: bool,
    robust: bool,
    terminated: bool,
    truncated: bool,
    steps: Vec<Step>,
}

#[derive(Clone)]
struct Step {
    s: Vec<f64>,
    a: usize,
    s2: Vec<f64>,
    obs: Vec<f64>,
    r: f64,
    term: bool,
    trunc: bool,
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

fn parse_step(v: &Value) -> Step {
    Step {
        s: floats(&v["s"]),
        a: v["a"].as_u64().expect("action") as usize,
        s2: floats(&v["s2"]),
        obs: floats(&v["obs"]),
        r: v["r"].as_f64().expect("reward"),
        term: v["term"].as_bool().expect("term"),
        trunc: v["trunc"].as_bool().expect("trunc"),
    }
}

fn load(file: &str, env_name: &str) -> Golden {
    let path = format!("{}/tests/golden/{file}", env!("CARGO_MANIFEST_DIR"));
    let text =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e} (run scripts/golden_gymnasium.py)"));
    // Exact decimals: serde_json has `float_roundtrip` (workspace Cargo.toml).
    let mut lines = text.lines().map(|l| serde_json::from_str::<Value>(l).expect("JSON line"));
    let header = lines.next().expect("header line");
    assert_eq!(header["kind"], "header");
    assert_eq!(header["env"], env_name);
    let gymnasium = header["gymnasium"].as_str().expect("version").to_string();
    let mut golden = Golden { gymnasium, episodes: Vec::new(), steps: Vec::new() };
    for v in lines {
        match v["kind"].as_str() {
            Some("episode") => golden.episodes.push(Episode {
                name: v["name"].as_str().expect("name").to_string(),
                start: floats(&v["start"]),
                complete: v["complete"].as_bool().expect("complete"),
                robust: v["robust"].as_bool().expect("robust"),
                terminated: v["terminated"].as_bool().expect("terminated"),
                truncated: v["truncated"].as_bool().expect("truncated"),
                steps: Vec::new(),
            }),
            Some("step") => {
                let step = parse_step(&v);
                let ep = golden.episodes.last_mut().expect("episode line first");
                assert_eq!(v["t"].as_u64(), Some(ep.steps.len() as u64));
                ep.steps.push(step.clone());
                golden.steps.push(step);
            }
            Some("probe") => golden.steps.push(parse_step(&v)),
            other => panic!("unknown line kind {other:?}"),
        }
    }
    golden
}

/// Distance of two angles on the circle.
fn angle_dist(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(2.0 * PI);
    d.min(2.0 * PI - d)
}

/// Largest deviation of state `got` from `want`; `n_angles` leading
/// components are compared modulo 2π.
fn state_dev(got: &[f64], want: &[f64], n_angles: usize) -> f64 {
    assert_eq!(got.len(), want.len());
    got.iter()
        .zip(want)
        .enumerate()
        .map(|(i, (&g, &w))| if i < n_angles { angle_dist(g, w) } else { (g - w).abs() })
        .fold(0.0, f64::max)
}

/// Spacing of `f32`s at the magnitude of `x`.
fn f32_ulp(x: f64) -> f64 {
    let a = (x as f32).abs();
    f64::from(f32::from_bits(a.to_bits() + 1) - a)
}

fn assert_obs_close(got: &[f32], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (g, &w) in got.iter().zip(want) {
        let tol = f32_ulp(w).max(1e-12);
        assert!((f64::from(*g) - w).abs() <= tol, "{what}: obs {got:?} vs {want:?}");
    }
}

/// Replay every recorded transition from its recorded start; returns the
/// largest state deviation and how many were bit-identical.
fn replay_steps<E: Env>(env: &mut E, golden: &Golden, n_angles: usize) -> (f64, usize) {
    let mut obs = vec![0.0f32; env.obs_dim()];
    let mut max_dev: f64 = 0.0;
    let mut exact = 0;
    for (k, st) in golden.steps.iter().enumerate() {
        env.reset_to(&st.s, &mut obs).expect("recorded state is valid");
        let out = env.step(st.a, &mut obs).expect("step");
        let dev = state_dev(env.state(), &st.s2, n_angles);
        assert!(
            dev <= 1e-10,
            "transition {k}: from {:?} action {}: got {:?}, Gymnasium {:?}",
            st.s,
            st.a,
            env.state(),
            st.s2
        );
        if env.state() == st.s2.as_slice() {
            exact += 1;
        }
        max_dev = max_dev.max(dev);
        assert_obs_close(&obs, &st.obs, &format!("transition {k}"));
        assert_eq!(out.reward, st.r, "transition {k}: reward");
        assert_eq!(out.terminated, st.term, "transition {k}: terminated");
        assert!(!out.truncated, "a first step never truncates");
    }
    (max_dev, exact)
}

/// Follow every robust episode from its start with the recorded actions.
/// Returns the number of complete episodes followed and the largest
/// deviation seen.
fn follow_episodes<E: Env>(env: &mut E, golden: &Golden, n_angles: usize) -> (usize, f64) {
    let mut obs = vec![0.0f32; env.obs_dim()];
    let mut followed = 0;
    let mut max_dev: f64 = 0.0;
    for ep in golden.episodes.iter().filter(|e| e.robust) {
        env.reset_to(&ep.start, &mut obs).expect("start");
        let mut last = None;
        for (t, st) in ep.steps.iter().enumerate() {
            let out = env.step(st.a, &mut obs).expect("step within the episode");
            let dev = state_dev(env.state(), &st.s2, n_angles);
            assert!(dev <= 1e-6, "{} step {t}: drifted by {dev}", ep.name);
            max_dev = max_dev.max(dev);
            assert_eq!(out.reward, st.r, "{} step {t}: reward", ep.name);
            assert_eq!(out.terminated, st.term, "{} step {t}: terminated", ep.name);
            assert_eq!(out.truncated, st.trunc, "{} step {t}: truncated", ep.name);
            last = Some(out);
        }
        if ep.complete {
            let last = last.expect("a complete episode has a step");
            assert_eq!(last.terminated, ep.terminated, "{}", ep.name);
            assert_eq!(last.truncated, ep.truncated, "{}", ep.name);
            assert_eq!(env.step(0, &mut obs), Err(EnvError::EpisodeOver), "{}", ep.name);
            followed += 1;
        }
    }
    (followed, max_dev)
}

#[test]
fn acrobot_single_steps_match_gymnasium() {
    let golden = load("acrobot_v1.jsonl", "Acrobot-v1");
    assert!(golden.steps.len() > 2000);
    let (max_dev, exact) = replay_steps(&mut Acrobot::new(), &golden, 2);
    eprintln!(
        "Acrobot-v1 vs gymnasium {}: {} transitions, {exact} bit-identical, max deviation {max_dev:e}",
        golden.gymnasium,
        golden.steps.len()
    );
    // The recorded data covers what it should.
    assert!(golden.steps.iter().any(|s| s.term && s.r == 0.0));
    let wrapped = |s: &Step| s.s2[0].abs() > 3.0 && (s.s2[0] - s.s[0]).abs() > PI;
    assert!(golden.steps.iter().any(wrapped), "no wrapping transition");
    assert!(golden.steps.iter().any(|s| s.s2[2].abs() == 4.0 * PI), "no θ̇1 clipping");
    assert!(golden.steps.iter().any(|s| s.s2[3].abs() == 9.0 * PI), "no θ̇2 clipping");
}

#[test]
fn mountaincar_single_steps_match_gymnasium() {
    let golden = load("mountaincar_v0.jsonl", "MountainCar-v0");
    assert!(golden.steps.len() > 2000);
    let (max_dev, exact) = replay_steps(&mut MountainCar::new(), &golden, 0);
    eprintln!(
        "MountainCar-v0 vs gymnasium {}: {} transitions, {exact} bit-identical, max deviation {max_dev:e}",
        golden.gymnasium,
        golden.steps.len()
    );
    assert!(golden.steps.iter().any(|s| s.term && s.r == -1.0));
    assert!(golden.steps.iter().any(|s| s.s2 == [-1.2, 0.0] && s.s[0] > -1.2), "no left-wall stop");
}

#[test]
fn acrobot_whole_episodes_follow_gymnasium() {
    let golden = load("acrobot_v1.jsonl", "Acrobot-v1");
    let (followed, max_dev) = follow_episodes(&mut Acrobot::new(), &golden, 2);
    eprintln!("Acrobot-v1: followed {followed} complete episodes, max deviation {max_dev:e}");
    let robust_complete =
        |f: &dyn Fn(&Episode) -> bool| golden.episodes.iter().filter(|e| e.robust && e.complete && f(e)).count();
    assert!(robust_complete(&|e| e.truncated && !e.terminated && e.steps.len() == 500) >= 3);
    assert!(robust_complete(&|e| e.terminated && e.steps.len() > 50 && e.steps.last().unwrap().r == 0.0) >= 2);
}

#[test]
fn mountaincar_whole_episodes_follow_gymnasium() {
    let golden = load("mountaincar_v0.jsonl", "MountainCar-v0");
    let (followed, max_dev) = follow_episodes(&mut MountainCar::new(), &golden, 0);
    eprintln!("MountainCar-v0: followed {followed} complete episodes, max deviation {max_dev:e}");
    let n = |f: &dyn Fn(&Episode) -> bool| golden.episodes.iter().filter(|e| e.complete && f(e)).count();
    assert!(n(&|e| e.truncated && e.steps.len() == 200) >= 3);
    assert!(n(&|e| e.terminated && e.steps.len() > 50 && e.steps.last().unwrap().r == -1.0) >= 3);
}

#[test]
fn cartpole_single_steps_match_gymnasium() {
    let golden = load("cartpole_v1.jsonl", "CartPole-v1");
    assert!(golden.steps.len() > 2000);
    let (max_dev, exact) = replay_steps(&mut CartPole::new(), &golden, 0);
    eprintln!(
        "CartPole-v1 vs gymnasium {}: {} transitions, {exact} bit-identical, max deviation {max_dev:e}",
        golden.gymnasium,
        golden.steps.len()
    );
    // Both ways of ending, on both sides, are in the data.
    assert!(golden.steps.iter().any(|s| s.term && s.r == 1.0));
    assert!(golden.steps.iter().any(|s| s.term && s.s2[0] > 2.4 && s.s2[2].abs() <= 0.21));
    assert!(golden.steps.iter().any(|s| s.term && s.s2[0] < -2.4 && s.s2[2].abs() <= 0.21));
    assert!(golden.steps.iter().any(|s| s.term && s.s2[2] > 0.21 && s.s2[0].abs() <= 2.4));
    assert!(golden.steps.iter().any(|s| s.term && s.s2[2] < -0.21 && s.s2[0].abs() <= 2.4));
}

#[test]
fn cartpole_whole_episodes_follow_gymnasium() {
    let golden = load("cartpole_v1.jsonl", "CartPole-v1");
    let (followed, max_dev) = follow_episodes(&mut CartPole::new(), &golden, 0);
    eprintln!("CartPole-v1: followed {followed} complete robust episodes, max deviation {max_dev:e}");
    assert!(followed >= 20);
    // Under replayed actions the pole is unstable (1e-9 grows past 1e-6 in
    // ~90 steps), so the long episodes are not robust; the port still
    // follows them, balanced for 500 steps or drifting off the track, to
    // float32 rounding of every observation: its arithmetic is Gymnasium's.
    let mut obs = [0.0f32; 4];
    let mut env = CartPole::new();
    let long: Vec<&Episode> = golden.episodes.iter().filter(|e| e.complete && e.steps.len() >= 150).collect();
    assert!(long.iter().filter(|e| e.truncated).count() >= 3 && long.iter().any(|e| e.terminated));
    for ep in long {
        env.reset_to(&ep.start, &mut obs).expect("start");
        for (t, st) in ep.steps.iter().enumerate() {
            let out = env.step(st.a, &mut obs).expect("step within the episode");
            assert_obs_close(&obs, &st.obs, &format!("{} step {t}", ep.name));
            assert_eq!((out.terminated, out.truncated), (st.term, st.trunc), "{} step {t}", ep.name);
        }
        assert_eq!(env.step(0, &mut obs), Err(EnvError::EpisodeOver), "{}", ep.name);
    }
}

// ----------------------------------------------------------------------------
// Resets and errors

#[test]
fn acrobot_reset_is_uniform_small_and_f32_rounded() {
    let mut env = Acrobot::new();
    let mut rng = seeded(11);
    let mut obs = [0.0f32; 6];
    let bound = f64::from(0.1f32);
    let mut sum = [0.0; 4];
    let mut extreme = [0.0f64; 4];
    let n = 20_000;
    for _ in 0..n {
        env.reset(&mut rng, &mut obs);
        for (i, &x) in env.state().iter().enumerate() {
            assert!(x.abs() <= bound, "{x}");
            assert_eq!(f64::from(x as f32), x, "not f32-rounded: {x}");
            sum[i] += x;
            extreme[i] = extreme[i].max(x.abs());
        }
        let s = env.state();
        assert_eq!(obs[0], s[0].cos() as f32);
        assert_eq!(obs[3], s[1].sin() as f32);
        assert_eq!(obs[4], s[2] as f32);
    }
    for i in 0..4 {
        assert!((sum[i] / n as f64).abs() < 0.003, "mean of component {i}");
        assert!(extreme[i] > 0.099, "component {i} does not fill the range");
    }
}

#[test]
fn mountaincar_reset_distribution() {
    let mut env = MountainCar::new();
    let mut rng = seeded(12);
    let mut obs = [0.0f32; 2];
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for _ in 0..10_000 {
        env.reset(&mut rng, &mut obs);
        let [p, v] = [env.state()[0], env.state()[1]];
        assert!((-0.6..-0.4).contains(&p) && v == 0.0);
        assert_eq!(obs, [p as f32, 0.0]);
        lo = lo.min(p);
        hi = hi.max(p);
    }
    assert!(lo < -0.599 && hi > -0.401);
}

#[test]
fn cartpole_reset_is_uniform_small_and_kept_in_f64() {
    let mut env = CartPole::new();
    let mut rng = seeded(13);
    let mut obs = [0.0f32; 4];
    let mut sum = [0.0; 4];
    let mut extreme = [0.0f64; 4];
    let mut rounded = 0;
    let n = 20_000;
    for _ in 0..n {
        env.reset(&mut rng, &mut obs);
        for (i, &x) in env.state().iter().enumerate() {
            assert!((-0.05..0.05).contains(&x), "{x}");
            rounded += usize::from(f64::from(x as f32) == x);
            sum[i] += x;
            extreme[i] = extreme[i].max(x.abs());
            assert_eq!(obs[i], x as f32);
        }
    }
    assert!(rounded < 10, "{rounded} start values are f32 already: rounded like Acrobot's?");
    for i in 0..4 {
        assert!((sum[i] / n as f64).abs() < 0.0015, "mean of component {i}");
        assert!(extreme[i] > 0.0499, "component {i} does not fill the range");
    }
}

#[test]
fn step_errors() {
    for id in [rlcore::env::EnvId::AcrobotV1, rlcore::env::EnvId::MountainCarV0] {
        let mut env = make(id);
        let mut obs = vec![0.0f32; env.obs_dim()];
        assert_eq!(env.step(0, &mut obs), Err(EnvError::NotReset));
        env.reset(&mut seeded(1), &mut obs);
        let before = env.state().to_vec();
        assert_eq!(env.step(3, &mut obs), Err(EnvError::ActionOutOfRange { action: 3, n_actions: 3 }));
        assert!(matches!(env.step(usize::MAX, &mut obs), Err(EnvError::ActionOutOfRange { .. })));
        assert_eq!(env.state(), before.as_slice(), "a refused step changes nothing");
        let limit = env.max_episode_steps();
        for t in 1..=limit {
            let out = env.step(1, &mut obs).expect("within the limit");
            assert!(!out.terminated, "idle episodes do not terminate");
            assert_eq!(out.truncated, t == limit);
        }
        assert_eq!(env.step(1, &mut obs), Err(EnvError::EpisodeOver));
        // reset_to rejects bad states and leaves the env as it was.
        let bad_len = vec![0.0; env.state_dim() + 1];
        assert!(matches!(env.reset_to(&bad_len, &mut obs), Err(EnvError::InvalidState(_))));
        let mut non_finite = vec![0.0; env.state_dim()];
        non_finite[1] = f64::INFINITY;
        assert!(matches!(env.reset_to(&non_finite, &mut obs), Err(EnvError::InvalidState(_))));
        assert_eq!(env.step(1, &mut obs), Err(EnvError::EpisodeOver));
        // A new episode may be stepped again.
        env.reset(&mut seeded(2), &mut obs);
        assert!(env.step(1, &mut obs).is_ok());
    }
    let mut env = Acrobot::new();
    let mut obs = [0.0f32; 6];
    env.reset_to(&[PI, 0.0, 0.0, 0.0], &mut obs).unwrap();
    let out = env.step(1, &mut obs).unwrap();
    assert!(out.terminated && out.reward == 0.0);
    assert_eq!(env.step(1, &mut obs), Err(EnvError::EpisodeOver));
}

// ----------------------------------------------------------------------------
// VecEnv

/// Acrobot action that pumps energy in (terminates in ~100 steps).
fn pump(obs: &[f32]) -> usize {
    if obs[5] > 0.0 { 2 } else { 0 }
}

#[test]
fn vec_env_auto_reset_reports_finished_episodes() {
    let k = 4;
    let seed = 5;
    let envs: Vec<Box<dyn Env>> = (0..k).map(|_| make(rlcore::env::EnvId::AcrobotV1)).collect();
    let mut venv = VecEnv::new(envs, seed);
    assert_eq!((venv.len(), venv.obs_dim(), venv.n_actions()), (k, 6, 3));
    let mut out = vec![VecStep::default(); k];
    assert_eq!(venv.step(&[0; 4], &mut out), Err(EnvError::NotReset));
    venv.reset_all();
    // Reference: each env separately, with its own stream.
    let mut refs: Vec<(Acrobot, rlcore::rng::Rng, Vec<f32>)> = (0..k)
        .map(|i| {
            let mut rng = seeded(derive_seed(seed, "env", i as u64));
            let mut env = Acrobot::new();
            let mut obs = vec![0.0f32; 6];
            env.reset(&mut rng, &mut obs);
            (env, rng, obs)
        })
        .collect();
    assert_eq!(venv.obs(), refs.iter().flat_map(|r| r.2.clone()).collect::<Vec<_>>());
    let mut finished = 0;
    let mut returns = vec![0.0; k];
    let mut lengths = vec![0u32; k];
    for _ in 0..1500 {
        let actions: Vec<usize> = venv.obs().chunks(6).map(pump).collect();
        venv.step(&actions, &mut out).unwrap();
        for i in 0..k {
            let (env, rng, obs) = &mut refs[i];
            let o = env.step(actions[i], obs).unwrap();
            returns[i] += o.reward;
            lengths[i] += 1;
            assert_eq!(&venv.next_obs()[i * 6..(i + 1) * 6], obs.as_slice());
            assert_eq!(out[i].reward, o.reward);
            assert_eq!((out[i].terminated, out[i].truncated), (o.terminated, o.truncated));
            assert_eq!(out[i].episode_return, returns[i]);
            assert_eq!(out[i].episode_length, lengths[i]);
            if o.done() {
                finished += 1;
                if o.terminated {
                    assert_eq!(out[i].episode_return, -f64::from(out[i].episode_length - 1));
                }
                env.reset(rng, obs);
                returns[i] = 0.0;
                lengths[i] = 0;
            }
            assert_eq!(&venv.obs()[i * 6..(i + 1) * 6], obs.as_slice());
            assert_eq!(venv.envs()[i].state(), env.state());
        }
    }
    assert!(finished >= 20, "only {finished} episodes ended");
}

#[test]
fn vec_env_truncation_and_next_obs() {
    let mut venv = VecEnv::new(vec![MountainCar::new(), MountainCar::new()], 9);
    venv.reset_all();
    let mut out = [VecStep::default(); 2];
    for t in 1..=200 {
        let prev_obs = venv.obs().to_vec();
        venv.step(&[1, 1], &mut out).unwrap();
        assert!(out.iter().all(|o| o.truncated == (t == 200) && !o.terminated));
        if t < 200 {
            assert_eq!(venv.obs(), venv.next_obs());
            assert_ne!(venv.obs(), prev_obs.as_slice());
        }
    }
    assert!(out.iter().all(|o| o.done() && o.episode_return == -200.0 && o.episode_length == 200));
    // next_obs holds the final observations, obs the new episodes' starts.
    assert_ne!(venv.obs(), venv.next_obs());
    for i in 0..2 {
        let s = venv.envs()[i].state();
        assert_eq!(s[1], 0.0);
        assert_eq!(venv.obs()[i * 2], s[0] as f32);
        assert_ne!(venv.next_obs()[i * 2 + 1], 0.0);
    }
    venv.step(&[1, 1], &mut out).unwrap();
    assert!(out.iter().all(|o| o.episode_length == 1 && o.episode_return == -1.0));
}

#[test]
fn vec_env_rejects_bad_actions_before_stepping() {
    let mut venv = VecEnv::new(vec![Acrobot::new(), Acrobot::new(), Acrobot::new()], 1);
    venv.reset_all();
    let obs = venv.obs().to_vec();
    let mut out = [VecStep::default(); 3];
    assert_eq!(venv.step(&[0, 1, 7], &mut out), Err(EnvError::ActionOutOfRange { action: 7, n_actions: 3 }));
    assert_eq!(venv.obs(), obs.as_slice());
    venv.step(&[0, 1, 2], &mut out).unwrap();
    assert!(out.iter().all(|o| o.episode_length == 1));
}

/// Random-action trajectory of a VecEnv: observations and outcomes.
fn vec_trajectory(seed: u64, k: usize, steps: usize) -> Vec<(Vec<f32>, Vec<f32>, Vec<VecStep>)> {
    let envs: Vec<Acrobot> = (0..k).map(|_| Acrobot::new()).collect();
    let mut venv = VecEnv::new(envs, seed);
    venv.reset_all();
    let mut rng = seeded(derive_seed(seed, "actions", 0));
    let mut out = vec![VecStep::default(); k];
    let mut actions = vec![0usize; k];
    let mut traj = vec![(venv.obs().to_vec(), venv.next_obs().to_vec(), out.clone())];
    for _ in 0..steps {
        for a in &mut actions {
            *a = rng.random_range(0..3);
        }
        venv.step(&actions, &mut out).unwrap();
        traj.push((venv.obs().to_vec(), venv.next_obs().to_vec(), out.clone()));
    }
    traj
}

#[test]
fn vec_env_is_reproducible() {
    let a = vec_trajectory(3, 5, 1200);
    assert!(a == vec_trajectory(3, 5, 1200), "same seed, different trajectories");
    assert!(a != vec_trajectory(4, 5, 1200), "different seeds, same trajectories");
    // The envs of a batch start differently.
    let first = &a[0].0;
    assert_ne!(first[0..6], first[6..12]);
}

#[test]
fn one_env_vec_env_matches_a_single_env() {
    let seed = 42;
    let traj = vec_trajectory(seed, 1, 1600);
    let mut env = Acrobot::new();
    let mut env_rng = seeded(derive_seed(seed, "env", 0));
    let mut act_rng = seeded(derive_seed(seed, "actions", 0));
    let mut obs = [0.0f32; 6];
    env.reset(&mut env_rng, &mut obs);
    assert_eq!(traj[0].0, obs);
    let mut episodes = 0;
    for (vobs, vnext, vout) in &traj[1..] {
        let a: usize = act_rng.random_range(0..3);
        let out = env.step(a, &mut obs).unwrap();
        assert_eq!(vnext.as_slice(), obs);
        assert_eq!(vout[0].reward, out.reward);
        assert_eq!(vout[0].done(), out.done());
        if out.done() {
            env.reset(&mut env_rng, &mut obs);
            episodes += 1;
        }
        assert_eq!(vobs.as_slice(), obs);
    }
    assert!(episodes >= 3);
}

// ----------------------------------------------------------------------------
// Speed (not a test of correctness; run with --ignored --nocapture, release)

fn steps_per_second(k: usize, total_steps: usize) -> f64 {
    let envs: Vec<Acrobot> = (0..k).map(|_| Acrobot::new()).collect();
    let mut venv = VecEnv::new(envs, 0);
    venv.reset_all();
    let mut rng = seeded(1);
    let mut out = vec![VecStep::default(); k];
    let mut actions = vec![0usize; k];
    let rounds = total_steps / k;
    let start = std::time::Instant::now();
    let mut checksum = 0.0;
    for _ in 0..rounds {
        for a in &mut actions {
            *a = rng.random_range(0..3);
        }
        venv.step(&actions, &mut out).unwrap();
        checksum += out[0].reward;
    }
    let secs = start.elapsed().as_secs_f64();
    std::hint::black_box(checksum);
    (rounds * k) as f64 / secs
}

#[test]
#[ignore = "measurement; run in --release with --nocapture"]
fn acrobot_throughput() {
    for k in [1, 64] {
        let rate = steps_per_second(k, 4_000_000);
        eprintln!("Acrobot-v1 VecEnv with {k} envs, random actions: {:.2} M steps/s", rate / 1e6);
    }
    let mut env = Acrobot::new();
    let mut rng = seeded(2);
    let mut obs = [0.0f32; 6];
    env.reset(&mut rng, &mut obs);
    let n = 4_000_000;
    let start = std::time::Instant::now();
    for _ in 0..n {
        let a = rng.random_range(0..3);
        if env.step(a, &mut obs).unwrap().done() {
            env.reset(&mut rng, &mut obs);
        }
    }
    let rate = n as f64 / start.elapsed().as_secs_f64();
    eprintln!("Acrobot-v1 single env (no VecEnv), random actions: {:.2} M steps/s", rate / 1e6);
}
