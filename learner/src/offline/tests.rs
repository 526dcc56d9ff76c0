//! Recordings written by hand and read back: what counts, what breaks an
//! episode, what is refused.

use super::*;
use crate::config::Config;
use crate::policy_file::SavedPolicy;
use protocol::check::Rejection;
use protocol::recording::{RecordingHeader, RecordingWriter};
use protocol::{OwnedTransition, TERMINATED, TransitionHeader};
use std::collections::BTreeMap;
use std::path::Path;

/// One planned record: its transition and, if it is a step of an
/// episode, which one (env, episode number).
struct Planned {
    t: OwnedTransition,
    episode: Option<(u16, usize)>,
}

/// Two environments stepped in rounds, episodes of the given lengths per
/// environment, observations continuous within an episode; `extra`
/// records (foreign ones) inserted before the record they are keyed by.
fn plan(lengths: [&[usize]; 2], rounds: usize, extra: &[(usize, OwnedTransition)]) -> Vec<Planned> {
    let mut out = Vec::new();
    let mut pos = [(0usize, 0usize, 0.0f32); 2]; // (episode, step in it, observation)
    for _ in 0..rounds {
        for env in 0..2u16 {
            if let Some((_, t)) = extra.iter().find(|(at, _)| *at == out.len()) {
                out.push(Planned { t: t.clone(), episode: None });
            }
            let (episode, step, x) = &mut pos[usize::from(env)];
            let len = lengths[usize::from(env)][*episode % lengths[usize::from(env)].len()];
            let done = *step + 1 == len;
            let h = TransitionHeader {
                action: 1,
                reward: -1.0,
                env,
                flags: if done { TERMINATED } else { 0 },
                ..Default::default()
            };
            let mut t = OwnedTransition::zeros(h, 6);
            (t.obs[0], t.next_obs[0]) = (*x, *x + 1.0);
            out.push(Planned { t, episode: Some((env, *episode)) });
            (*step, *x) = if done { (0, *x + 1000.0) } else { (*step + 1, *x + 1.0) };
            if done {
                *episode += 1;
            }
        }
    }
    out
}

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("offline-{name}-{}.tdat", std::process::id()))
}

/// Write `records` in chunks of `per_chunk`, corrupting chunk `bad`.
fn write(path: &Path, records: &[Planned], per_chunk: usize, bad: Option<usize>) {
    let header = RecordingHeader::new("acrobot-v1", (6, 3), AlgoId::Dqn, 1, 0);
    let mut w = RecordingWriter::create(path, &header).unwrap();
    let mut offsets = Vec::new();
    let mut at = std::fs::metadata(path).unwrap().len() as usize;
    for chunk in records.chunks(per_chunk) {
        offsets.push(at);
        let ts: Vec<OwnedTransition> = chunk.iter().map(|p| p.t.clone()).collect();
        w.append(&OwnedTransition::batch(&ts)).unwrap();
        at += 12 + 80 * ts.len();
    }
    drop(w);
    if let Some(c) = bad {
        let mut bytes = std::fs::read(path).unwrap();
        bytes[offsets[c] + 30] ^= 0x40;
        std::fs::write(path, bytes).unwrap();
    }
}

/// The episodes that can be known whole: every step read (not in the
/// corrupt chunk) and accepted, and the previous episode of its
/// environment seen to end; and those whose done step was read but that
/// are not whole.
/// Returns (whole, broken, sum of the whole ones' returns).
fn truth(records: &[Planned], per_chunk: usize, bad: Option<usize>, rejected: &[usize]) -> (u64, u64, f64) {
    // Per episode: all steps read and accepted, its done step read, its return.
    let mut eps: BTreeMap<(u16, usize), (bool, bool, f64)> = BTreeMap::new();
    for (i, p) in records.iter().enumerate() {
        let Some(key) = p.episode else { continue };
        let read = bad != Some(i / per_chunk);
        let e = eps.entry(key).or_insert((true, false, 0.0));
        e.0 &= read && !rejected.contains(&i);
        e.1 |= read && p.t.header.done();
        e.2 += f64::from(p.t.header.reward);
    }
    let (mut whole, mut broken, mut sum) = (0, 0, 0.0);
    for (&(env, n), &(all, done, ret)) in &eps {
        let prev_seen_ending = n == 0 || eps.get(&(env, n - 1)).is_some_and(|e| e.1);
        match (all && done && prev_seen_ending, done) {
            (true, _) => (whole, sum) = (whole + 1, sum + ret),
            (false, true) => broken += 1,
            (false, false) => {}
        }
    }
    (whole, broken, sum)
}

#[test]
fn only_whole_episodes_count_after_a_skipped_chunk() {
    let records = plan([&[5, 9, 4, 7], &[8, 3, 6]], 60, &[]);
    let path = temp("skipped");
    for bad in [1, 4, 7] {
        write(&path, &records, 8, Some(bad));
        let f = &load(std::slice::from_ref(&path), None, true).unwrap().files[0];
        let (whole, broken, sum) = truth(&records, 8, Some(bad), &[]);
        assert!(broken > 0, "chunk {bad} cuts an episode");
        assert_eq!((f.episodes, f.episodes_broken, f.return_sum), (whole, broken, sum), "chunk {bad}: {f:?}");
        assert_eq!((f.envs, f.discontinuities, f.rejected.total()), (Some(2), 0, 0));
    }
    // Undamaged: every episode that ends is whole.
    write(&path, &records, 8, None);
    let f = &load(std::slice::from_ref(&path), None, false).unwrap().files[0];
    let (whole, broken, sum) = truth(&records, 8, None, &[]);
    assert_eq!((f.episodes, f.episodes_broken, broken, f.unfinished, f.return_sum), (whole, 0, 0, 2, sum));
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn rejected_and_foreign_records_are_counted_by_reason() {
    let foreign = OwnedTransition::zeros(TransitionHeader { actor: 3, ..Default::default() }, 6);
    let beyond = OwnedTransition::zeros(TransitionHeader { env: 2, ..Default::default() }, 6);
    let mut records = plan([&[6], &[5]], 30, &[(10, foreign), (21, beyond)]);
    // A NaN in env 1's third episode, an action out of range in env 0's fifth.
    let nan = records.iter().position(|p| p.episode == Some((1, 2))).unwrap() + 2;
    records[nan].t.header.reward = f32::NAN;
    let action = records.iter().position(|p| p.episode == Some((0, 4))).unwrap();
    records[action].t.header.action = 3;
    let path = temp("rejected");
    write(&path, &records, 7, None);
    let loaded = load(std::slice::from_ref(&path), None, false).unwrap();
    let f = &loaded.files[0];
    assert_eq!(f.rejected.count(Rejection::Origin), 2);
    assert_eq!(f.rejected.count(Rejection::NonFinite), 1);
    assert_eq!(f.rejected.count(Rejection::ActionOutOfRange), 1);
    assert_eq!(loaded.len(), records.len() - 4);
    let (whole, broken, sum) = truth(&records, 7, None, &[nan, action]);
    assert_eq!((f.episodes, f.episodes_broken, broken, f.return_sum), (whole, 2, 2, sum));
    assert_eq!(f.discontinuities, 0, "foreign records are no step of any episode");
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn out_of_order_steps_break_their_episode() {
    let mut records = plan([&[6], &[6]], 24, &[]);
    // Swap two consecutive steps of env 0's second episode.
    let i = records.iter().position(|p| p.episode == Some((0, 1))).unwrap() + 4;
    records.swap(i, i + 2);
    let path = temp("order");
    write(&path, &records, 10, None);
    let f = load(std::slice::from_ref(&path), None, false).unwrap().files.remove(0);
    assert_eq!((f.episodes, f.episodes_broken), (7, 1));
    assert_eq!(f.discontinuities, 3, "s3 after s1, s2 after s3, s4 after s2");
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn fewer_transitions_than_a_batch_is_an_error_and_nothing_is_saved() {
    let records = plan([&[5], &[5]], 10, &[]);
    let path = temp("few");
    write(&path, &records, 8, None);
    let mut cfg = Config::defaults(AlgoId::Dqn);
    cfg.hidden = vec![8];
    cfg.batch_size = 21;
    let save = temp("few-policy");
    let opts = OfflineOptions {
        files: vec![path.clone()],
        updates: Some(100),
        skip_corrupt: false,
        save: Some(save.clone()),
        eval_episodes: 0,
        progress: false,
        gym: None,
    };
    let err = train(&cfg, &opts).unwrap_err().to_string();
    assert!(err.contains("20 valid transitions") && err.contains("at least 21"), "{err}");
    assert!(!save.exists());
    cfg.batch_size = 20;
    let r = train(&cfg, &opts).unwrap();
    assert_eq!((r.updates, r.transitions), (100, 20));
    assert!(SavedPolicy::load(&save).is_ok());
    let zero = OfflineOptions { updates: Some(0), ..opts };
    assert!(train(&cfg, &zero).unwrap_err().to_string().contains("--updates must be at least 1"));
    std::fs::remove_file(&path).unwrap();
    std::fs::remove_file(&save).unwrap();
}

/// A recording whose first round was lost to damage has no known count of
/// environments, so its records may name any; a forged one naming actor
/// and environment 65535 is refused before 2³² streams are made for it.
#[test]
fn a_recording_naming_absurd_indices_is_refused_not_allocated() {
    let path = temp("absurd");
    let header = RecordingHeader::new("acrobot-v1", (6, 3), AlgoId::Dqn, 1, u16::MAX);
    let mut w = RecordingWriter::create(&path, &header).unwrap();
    let first = std::fs::metadata(&path).unwrap().len() as usize;
    let record = |env: u16| {
        OwnedTransition::zeros(
            TransitionHeader { actor: u16::MAX, env, action: 1, reward: -1.0, ..Default::default() },
            6,
        )
    };
    w.append(&OwnedTransition::batch(&[record(0), record(1)])).unwrap();
    w.append(&OwnedTransition::batch(&vec![record(u16::MAX); 40])).unwrap();
    drop(w);
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[first + 30] ^= 0x40;
    std::fs::write(&path, bytes).unwrap();
    let mut cfg = Config::defaults(AlgoId::Dqn);
    cfg.hidden = vec![8];
    cfg.batch_size = 8;
    let opts = OfflineOptions {
        files: vec![path.clone()],
        updates: Some(10),
        skip_corrupt: true,
        save: None,
        eval_episodes: 0,
        progress: false,
        gym: None,
    };
    let err = train(&cfg, &opts).unwrap_err().to_string();
    assert!(
        err.contains("actor 65535 and environment 65535") && err.contains("not recordings an actor wrote"),
        "{err}"
    );
    std::fs::remove_file(&path).unwrap();
}

/// A `gym:` env's recordings (a Python actor's) give their sizes in the
/// header: the first one's are the run's, every other must agree, and a
/// policy learned from them is saved for that env and those sizes.
#[test]
fn a_gym_recording_gives_its_sizes_and_every_other_must_agree() {
    let gym = |name: &str, d: usize, n: usize, actor: u16, records: usize| {
        let path = temp(name);
        let header = RecordingHeader::new("gym:Pendulum-v9", (d, n), AlgoId::Dqn, 1, actor);
        let mut w = RecordingWriter::create(&path, &header).unwrap();
        let step = |i: usize| {
            let h = TransitionHeader { actor, action: (i % n) as u32, reward: 1.0, ..Default::default() };
            let mut t = OwnedTransition::zeros(h, d);
            (t.obs[0], t.next_obs[0]) = (i as f32, i as f32 + 1.0);
            t
        };
        w.append(&OwnedTransition::batch(&(0..records).map(step).collect::<Vec<_>>())).unwrap();
        path
    };
    let (a, b, wide) = (gym("gym-a", 5, 4, 0, 40), gym("gym-b", 5, 4, 1, 30), gym("gym-wide", 7, 4, 2, 10));
    let loaded = load(&[a.clone(), b.clone()], None, false).unwrap();
    assert_eq!((loaded.env.as_str(), loaded.obs_dim, loaded.n_actions, loaded.len()), ("gym:Pendulum-v9", 5, 4, 70));
    let err = load(&[a.clone(), wide.clone()], None, false).unwrap_err().to_string();
    assert!(err.contains("gym-wide") && err.contains("observations"), "{err}");
    assert!(
        load(std::slice::from_ref(&a), Some(&"acrobot-v1".parse().unwrap()), false)
            .unwrap_err()
            .to_string()
            .contains("gym:Pendulum-v9")
    );

    let mut cfg = Config::defaults(AlgoId::Dqn);
    (cfg.env, cfg.hidden, cfg.batch_size) = ("gym:Pendulum-v9".parse().unwrap(), vec![8], 16);
    let save = temp("gym-policy");
    let opts = OfflineOptions {
        files: vec![a.clone(), b.clone()],
        updates: Some(20),
        skip_corrupt: false,
        save: Some(save.clone()),
        eval_episodes: 0,
        progress: false,
        gym: None,
    };
    let r = train(&cfg, &opts).unwrap();
    assert_eq!((r.updates, r.transitions, r.eval_returns.len()), (20, 70, 0));
    let saved = SavedPolicy::load(&save).unwrap();
    assert_eq!(
        (saved.env.as_str(), saved.layer_sizes.as_slice(), saved.n_actions),
        ("gym:Pendulum-v9", &[5, 8, 4][..], 4)
    );
    // An evaluation needs an interpreter to play it.
    let err = train(&cfg, &OfflineOptions { eval_episodes: 2, ..opts }).unwrap_err().to_string();
    assert!(err.contains("gym:Pendulum-v9 is evaluated through Gymnasium"), "{err}");
    for p in [a, b, wide, save] {
        std::fs::remove_file(p).unwrap();
    }
}

/// One actor's recording given twice (a copy, or a copy made while it
/// grew) is refused; two recordings that only share a header (two actors of
/// one index started in the same second) are both learned from.
#[test]
fn the_same_recording_is_told_by_its_transitions_not_only_its_header() {
    let mut header = RecordingHeader::new("acrobot-v1", (6, 3), AlgoId::Dqn, 1, 0);
    header.created_unix_s = 1_700_000_000;
    let file = |name: &str, first_obs: f32, records: usize| {
        let path = temp(name);
        let mut w = RecordingWriter::create(&path, &header).unwrap();
        let step = |i: usize| {
            let mut t = OwnedTransition::zeros(TransitionHeader { action: 1, reward: -1.0, ..Default::default() }, 6);
            (t.obs[0], t.next_obs[0]) = (first_obs + i as f32, first_obs + i as f32 + 1.0);
            t
        };
        w.append(&OwnedTransition::batch(&(0..records).map(step).collect::<Vec<_>>())).unwrap();
        path
    };
    let (a, other, grown) = (file("same-a", 0.0, 20), file("same-other", 100.0, 20), file("same-grown", 0.0, 30));
    let mut cfg = Config::defaults(AlgoId::Dqn);
    (cfg.hidden, cfg.batch_size) = (vec![8], 8);
    let run = |files: &[&PathBuf]| {
        let opts = OfflineOptions {
            files: files.iter().map(|p| (*p).clone()).collect(),
            updates: Some(5),
            skip_corrupt: false,
            save: None,
            eval_episodes: 0,
            progress: false,
            gym: None,
        };
        train(&cfg, &opts).map(|r| r.transitions).map_err(|e| e.to_string())
    };
    assert_eq!(run(&[&a, &other]), Ok(40), "the same header, other transitions");
    let err = run(&[&a, &grown]).unwrap_err();
    assert!(err.contains("same-grown") && err.contains("give it once"), "{err}");
    let err = run(&[&grown, &a]).unwrap_err();
    assert!(err.contains("is the recording"), "{err}");
    for p in [a, other, grown] {
        std::fs::remove_file(p).unwrap();
    }
}

/// A recording's environment is compared as a name, as `--env` parses one:
/// a built-in's in any case.
#[test]
fn a_recordings_env_is_compared_as_a_name() {
    let path = temp("upper-case");
    let mut w = RecordingWriter::create(&path, &RecordingHeader::new("ACROBOT-V1", (6, 3), AlgoId::Dqn, 1, 0)).unwrap();
    let t = OwnedTransition::zeros(TransitionHeader { action: 1, reward: -1.0, ..Default::default() }, 6);
    w.append(&OwnedTransition::batch(&[t])).unwrap();
    drop(w);
    let acrobot: crate::env_name::EnvName = "acrobot-v1".parse().unwrap();
    let loaded = load(std::slice::from_ref(&path), Some(&acrobot), false).unwrap();
    assert_eq!((&loaded.env, loaded.len()), (&acrobot, 1));
    let err = load(std::slice::from_ref(&path), Some(&"cartpole-v1".parse().unwrap()), false).unwrap_err();
    assert!(err.to_string().contains("a recording of ACROBOT-V1, not cartpole-v1"), "{err}");
    std::fs::remove_file(&path).unwrap();
}
