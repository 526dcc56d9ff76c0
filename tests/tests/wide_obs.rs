//! Observations of 100 values (the test-only `probe-100` environment, whose
//! every value is recomputable) go through a real run byte for byte: the
//! Rust actor records what it publishes, the learner replays what it took.
//! The recording's transitions are the recomputed ones, bit for bit, and the
//! learner's replay memory (read back from its final checkpoint) holds them
//! in the order they were taken, bit for bit. A Python actor stepping a
//! Gymnasium env of 100 values (registered by a module of the test's own)
//! trains the learner with nothing rejected, and its replay holds the
//! values the env gave, bit for bit.

use integration_tests::{bin, launch, python_or_skip, read_metrics, scratch};
use learner::checkpoint::CheckpointDir;
use protocol::recording::RecordingReader;
use protocol::{Batch, OwnedTransition, TERMINATED, TransitionHeader, TransitionWord, stride_words};
use rlcore::env::probe::{PROBE_OBS, probe_length, probe_obs};
use std::process::Command;

/// What the actor must have published for a recorded transition: the
/// observations recomputed from the key and step it carries (`obs[0]`,
/// `obs[1]`), the flags and reward the probe gives, the recorded choice
/// (action, its probability, weights version) and origin.
fn recomputed(t: &protocol::TransitionRef<'_>) -> Vec<TransitionWord> {
    let (key, step) = (t.obs[0] as u32, t.obs[1] as u32);
    let mut want = OwnedTransition::zeros(
        TransitionHeader {
            weights_version: t.weights_version,
            reward: -1.0,
            behaviour_prob: t.behaviour_prob,
            action: t.action,
            actor: 0,
            env: t.env,
            flags: if step + 1 == probe_length(key) { TERMINATED } else { 0 },
            ..Default::default()
        },
        PROBE_OBS,
    );
    probe_obs(key, step, &mut want.obs);
    probe_obs(key, step + 1, &mut want.next_obs);
    let mut words = Vec::new();
    want.append_to(&mut words);
    words
}

#[test]
fn a_100_value_observation_crosses_actor_replay_and_recording_byte_exact() {
    let dir = scratch("wide-obs");
    let (rec, ckpt) = (dir.join("rec"), dir.join("ckpt"));
    let (rec_s, ckpt_s) = (rec.to_string_lossy().into_owned(), ckpt.to_string_lossy().into_owned());
    let (_, summary, stderr) = launch(
        &dir,
        "m.jsonl",
        &[
            "--actors",
            "1",
            "--envs",
            "3",
            "--env",
            "probe-100",
            "--algo",
            "dqn",
            "--hidden",
            "16",
            "--seed",
            "5",
            "--episodes",
            "40",
            "--max-seconds",
            "120",
            "--record",
            &rec_s,
            "--checkpoint-dir",
            &ckpt_s,
        ],
    );
    assert_eq!(summary["distributed"]["transitions_rejected"], 0, "{summary} {stderr}");

    // The recording: every transition is the recomputed one, byte for byte,
    // and each environment's steps follow each other.
    let mut reader = RecordingReader::open(&rec.join("actor-0.tdat")).unwrap();
    assert_eq!((reader.header().env.as_str(), reader.obs_dim(), reader.header().n_actions), ("probe-100", 100, 4));
    let mut recorded: Vec<TransitionWord> = Vec::new();
    while let Some(chunk) = reader.next_chunk(false).unwrap() {
        recorded.extend_from_slice(&chunk);
    }
    assert!(reader.damage().is_empty());
    let batch = Batch::new(&recorded, PROBE_OBS).unwrap();
    assert!(batch.len() >= 40 * 10, "40 episodes of 10 steps or more: {} recorded", batch.len());
    let mut next_step = [None::<(f32, f32)>; 3];
    for (i, t) in batch.iter().enumerate() {
        let (key, step) = (t.obs[0], t.obs[1]);
        assert!(
            t.words() == recomputed(&t),
            "transition {i} (env {}, key {key}, step {step}) is not the recomputed one",
            t.env
        );
        let env = usize::from(t.env);
        if let Some(expected) = next_step[env] {
            assert_eq!((t.obs[0], t.obs[1]), expected, "transition {i} does not follow env {env}'s last");
        } else {
            assert_eq!(t.obs[1], 0.0, "env {env} starts an episode");
        }
        next_step[env] = if t.done() { None } else { Some((t.obs[0], t.obs[1] + 1.0)) };
    }

    // `learner inspect` reads it as the learner's offline reader does: every record accepted.
    let inspect = Command::new(bin("learner")).arg("inspect").arg(rec.join("actor-0.tdat")).output().unwrap();
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(inspect.status.success(), "{}", String::from_utf8_lossy(&inspect.stderr));
    assert!(text.contains("probe-100 (100 observations, 4 actions)"), "{text}");
    assert!(text.contains(&format!("{} transitions (0 rejected)", batch.len())), "{text}");
    assert!(text.contains("0 discontinuities; environments: 3"), "{text}");

    // The learner's replay memory, saved in its final checkpoint: the
    // recorded transitions it took, in order, bit for bit.
    let newest = std::fs::read_dir(&ckpt).unwrap().flatten().map(|e| e.path()).max().expect("a checkpoint");
    let state = CheckpointDir::read(&newest).unwrap().state;
    let len = state.get_u64("agent.replay.len").unwrap() as usize;
    assert!(len >= 40 * 10 && len <= batch.len(), "the replay holds {len} of {} recorded", batch.len());
    assert_eq!(state.get_u64("agent.replay.next").unwrap() as usize, len, "the ring did not wrap");
    let d = PROBE_OBS;
    let (obs, next_obs) =
        (state.get_f32s("agent.replay.obs").unwrap(), state.get_f32s("agent.replay.next_obs").unwrap());
    let (actions, rewards) =
        (state.get_bytes("agent.replay.actions").unwrap(), state.get_f32s("agent.replay.rewards").unwrap());
    let terminated = state.get_bytes("agent.replay.terminated").unwrap();
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for (i, t) in batch.iter().take(len).enumerate() {
        assert_eq!(bits(&obs[i * d..(i + 1) * d]), bits(t.obs), "replay obs {i}");
        assert_eq!(bits(&next_obs[i * d..(i + 1) * d]), bits(t.next_obs), "replay next_obs {i}");
        assert_eq!((u32::from(actions[i]), rewards[i].to_bits()), (t.action, t.reward.to_bits()), "replay {i}");
        assert_eq!(terminated[i] == 1, t.terminated(), "replay terminated {i}");
    }
    assert_eq!(stride_words(d) * 8, 832, "a 100-value transition is 832 bytes on the wire");
}

/// The Gymnasium env's observation after `t` steps of the episode with
/// `key`: `[key, t, ±(j + t/64) for j in 2..100]`, every value exact in f32.
fn gym_probe_obs(key: f32, t: f32) -> Vec<f32> {
    let mut v = vec![key, t];
    v.extend((2..100).map(|j| if j % 2 == 1 { -(j as f32 + t / 64.0) } else { j as f32 + t / 64.0 }));
    v
}

const GYM_PROBE: &str = "\
import gymnasium, numpy as np
class Probe(gymnasium.Env):
    observation_space = gymnasium.spaces.Box(-1e3, 1e3, (100,), np.float32)
    action_space = gymnasium.spaces.Discrete(3)
    def _obs(self):
        j = np.arange(100, dtype=np.float32)
        v = (j + np.float32(self.t) / np.float32(64)) * np.where(j % 2 == 1, -1, 1).astype(np.float32)
        v[0], v[1] = self.key, self.t
        return v.astype(np.float32)
    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.key, self.t = int(self.np_random.integers(0, 500)), 0
        return self._obs(), {}
    def step(self, action):
        self.t += 1
        return self._obs(), -1.0, self.t >= 12, False, {}
gymnasium.register(id='Probe100-v0', entry_point=Probe)
";

#[test]
fn a_python_actor_on_a_100_value_gym_env_trains_with_nothing_rejected() {
    let Some(py) = python_or_skip("a_python_actor_on_a_100_value_gym_env") else { return };
    let dir = scratch("wide-obs-gym");
    std::fs::write(dir.join("probe_envs.py"), GYM_PROBE).unwrap();
    let (ckpt, metrics) = (dir.join("ckpt"), dir.join("m.jsonl"));
    let out = Command::new(bin("launcher"))
        .args(["--actors", "1", "--env", "gym:Probe100-v0", "--gym-module", "probe_envs", "--algo", "dqn"])
        .args(["--hidden", "16", "--episodes", "20", "--max-seconds", "120", "-q", "--checkpoint-dir"])
        .arg(&ckpt)
        .arg("--metrics")
        .arg(&metrics)
        .env("RL_PYTHON", &py)
        .env("PYTHONPATH", &dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("100 observations, 3 actions"), "{stderr}");
    let (_, summary) = read_metrics(&metrics);
    assert_eq!((summary["episodes"].as_u64(), summary["env"].as_str()), (Some(20), Some("gym:Probe100-v0")));
    assert_eq!(summary["distributed"]["transitions_rejected"], 0, "{summary}");

    // Every stored transition is the env's, bit for bit.
    let newest = std::fs::read_dir(&ckpt).unwrap().flatten().map(|e| e.path()).max().expect("a checkpoint");
    let state = CheckpointDir::read(&newest).unwrap().state;
    let len = state.get_u64("agent.replay.len").unwrap() as usize;
    assert!(len >= 20 * 12, "{len} transitions replayed");
    let (obs, next_obs) =
        (state.get_f32s("agent.replay.obs").unwrap(), state.get_f32s("agent.replay.next_obs").unwrap());
    let terminated = state.get_bytes("agent.replay.terminated").unwrap();
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for i in 0..len {
        let s = &obs[i * 100..(i + 1) * 100];
        let (key, t) = (s[0], s[1]);
        assert_eq!(bits(s), bits(&gym_probe_obs(key, t)), "replay obs {i}");
        assert_eq!(bits(&next_obs[i * 100..(i + 1) * 100]), bits(&gym_probe_obs(key, t + 1.0)), "replay next_obs {i}");
        assert_eq!(terminated[i] == 1, t + 1.0 >= 12.0, "replay terminated {i}");
    }
}
