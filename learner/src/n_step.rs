//! n-step returns for DQN (Sutton, 1988; Hessel et al., 2018): one window of
//! the last `n` steps per environment stream, turning one-step transitions
//! into `(s_t, a_t, R_t^(k), s_{t+k}, terminated, k)` with
//!
//! ```text
//! R_t^(k) = Σ_{i<k} γ^i r_{t+i}          k = n, or fewer when the episode ends first
//! y_t     = R_t^(k) + γ^k (1 − terminated) max_a' Q̂(s_{t+k}, a')
//! ```
//!
//! A window is emptied when its stream's episode ends: every step still in
//! it becomes a transition to the episode's last `s'` (terminal: no
//! bootstrap; truncated at the time limit: bootstrapped with `γ^k`). Steps of
//! different streams (actors' environments, [`Step::stream`]) never share a
//! window, whatever their interleaving. With `n = 1` a step passes through
//! unchanged.
//!
//! A step that cuts its stream ([`Step::cut`]: its `s` is not the stream's
//! last `s'`, because an actor restarted in the middle of an episode whose
//! end never came) does not join the steps in the window: they are emitted
//! first, each with its return up to that last `s'` and bootstrapped from it
//! (as at a time limit), and the step starts the window afresh. In one
//! process no step cuts its stream.
//!
//! Windows are fixed arrays, reused: only a stream's first step allocates.

use crate::agents::Step;
use rlcore::state::{State, StateError};

/// A transition ready for the replay memory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NStepTransition<'a> {
    /// `s_t`.
    pub obs: &'a [f32],
    /// `a_t`.
    pub action: u8,
    /// `R_t^(k)`.
    pub ret: f32,
    /// `s_{t+k}`.
    pub next_obs: &'a [f32],
    /// `s_{t+k}` is terminal.
    pub terminated: bool,
    /// `k`, the steps the return spans (the target bootstraps with `γ^k`).
    pub steps: u8,
}

#[derive(Debug, Clone)]
struct Window {
    stream: usize,
    /// `n × obs_dim`, a ring from `head`.
    obs: Vec<f32>,
    actions: Vec<u8>,
    rewards: Vec<f32>,
    head: usize,
    len: usize,
    /// The last step's `s'` (what the next step's `s` must be); empty until
    /// a step is pushed into a window made or restored.
    last_next: Vec<f32>,
}

/// The windows of every stream seen.
#[derive(Debug, Clone)]
pub struct NStepWindows {
    n: usize,
    gamma: f32,
    obs_dim: usize,
    windows: Vec<Window>,
}

impl NStepWindows {
    /// Windows of `n` steps (1 to 255) discounted by `gamma`.
    pub fn new(n: usize, gamma: f32, obs_dim: usize) -> Self {
        NStepWindows { n: n.clamp(1, 255), gamma, obs_dim, windows: Vec::new() }
    }

    /// `n`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Steps held in all windows (not yet emitted).
    pub fn pending(&self) -> usize {
        self.windows.iter().map(|w| w.len).sum()
    }

    fn window(&mut self, stream: usize) -> usize {
        if let Some(i) = self.windows.iter().position(|w| w.stream == stream) {
            return i;
        }
        let (n, d) = (self.n, self.obs_dim);
        self.windows.push(Window {
            stream,
            obs: vec![0.0; n * d],
            actions: vec![0; n],
            rewards: vec![0.0; n],
            head: 0,
            len: 0,
            last_next: Vec::with_capacity(d),
        });
        self.windows.len() - 1
    }

    /// Take one step of its stream; `emit` receives the transitions it
    /// completes, oldest first.
    pub fn push(&mut self, t: &Step<'_>, mut emit: impl FnMut(&NStepTransition<'_>)) {
        let (n, d, gamma) = (self.n, self.obs_dim, self.gamma);
        if n == 1 {
            emit(&NStepTransition {
                obs: t.obs,
                action: t.action as u8,
                ret: t.reward,
                next_obs: t.next_obs,
                terminated: t.terminated,
                steps: 1,
            });
            return;
        }
        let wi = self.window(t.stream);
        let w = &mut self.windows[wi];
        if t.cut && w.len > 0 {
            // The episode's end never came: what is held ends at the last s'
            // seen (unknown only for a window restored from a checkpoint,
            // whose steps then have no s' to bootstrap from, and are dropped).
            let last = std::mem::take(&mut w.last_next);
            if last.is_empty() {
                w.len = 0;
            } else {
                emit_while(w, (n, d, gamma), (&last, false), |len| len > 0, &mut emit);
            }
            w.last_next = last;
            w.head = 0;
        }
        let slot = (w.head + w.len) % n;
        w.obs[slot * d..(slot + 1) * d].copy_from_slice(&t.obs[..d]);
        w.actions[slot] = t.action as u8;
        w.rewards[slot] = t.reward;
        w.len += 1;
        let done = t.done();
        emit_while(w, (n, d, gamma), (t.next_obs, t.terminated), |len| len == n || (done && len > 0), &mut emit);
        if done {
            w.head = 0;
        }
        w.last_next.clear();
        w.last_next.extend_from_slice(&t.next_obs[..d]);
    }

    /// Store every non-empty window under `key` (checkpoints), oldest step first.
    pub fn save(&self, s: &mut State, key: &str) {
        let (n, d) = (self.n, self.obs_dim);
        let live: Vec<&Window> = self.windows.iter().filter(|w| w.len > 0).collect();
        s.put_u64(&format!("{key}.windows"), live.len() as u64);
        for (j, w) in live.iter().enumerate() {
            let order = (0..w.len).map(|i| (w.head + i) % n);
            let obs: Vec<f32> = order.clone().flat_map(|i| w.obs[i * d..(i + 1) * d].iter().copied()).collect();
            s.put_u64(&format!("{key}.{j}.stream"), w.stream as u64);
            s.put_f32s(&format!("{key}.{j}.obs"), &obs);
            s.put_bytes(&format!("{key}.{j}.actions"), &order.clone().map(|i| w.actions[i]).collect::<Vec<_>>());
            s.put_f32s(&format!("{key}.{j}.rewards"), &order.map(|i| w.rewards[i]).collect::<Vec<_>>());
        }
    }

    /// Restore what [`NStepWindows::save`] stored (same `n` and observation
    /// size); a state without windows (saved with `n = 1`) leaves them empty.
    ///
    /// # Errors
    /// A part is missing, or a window is longer than `n − 1` steps or its
    /// parts disagree in length.
    pub fn load(&mut self, s: &State, key: &str) -> Result<(), StateError> {
        self.windows.clear();
        let count_key = format!("{key}.windows");
        if !s.has(&count_key) {
            return Ok(());
        }
        let (n, d) = (self.n, self.obs_dim);
        for j in 0..s.get_u64(&count_key)? as usize {
            let k = format!("{key}.{j}.stream");
            let stream = usize::try_from(s.get_u64(&k)?).map_err(|_| StateError::Length {
                key: k.clone(),
                found: 0,
                expected: 0,
            })?;
            let actions = s.get_bytes(&format!("{key}.{j}.actions"))?;
            let rewards = s.get_f32s(&format!("{key}.{j}.rewards"))?;
            let obs = s.get_f32s(&format!("{key}.{j}.obs"))?;
            let len = actions.len();
            if len >= n || rewards.len() != len || obs.len() != len * d {
                return Err(StateError::Length { key: format!("{key}.{j}.actions"), found: len, expected: n - 1 });
            }
            let wi = self.window(stream);
            let w = &mut self.windows[wi];
            w.obs[..len * d].copy_from_slice(obs);
            w.actions[..len].copy_from_slice(actions);
            w.rewards[..len].copy_from_slice(rewards);
            (w.head, w.len) = (0, len);
        }
        Ok(())
    }
}

/// Emit `w`'s oldest step while `more(len)`, each with its discounted return
/// over the steps held and `(s', terminated)` as its end.
fn emit_while(
    w: &mut Window,
    (n, d, gamma): (usize, usize, f32),
    (next_obs, terminated): (&[f32], bool),
    more: impl Fn(usize) -> bool,
    emit: &mut impl FnMut(&NStepTransition<'_>),
) {
    while more(w.len) {
        let k = w.len;
        let mut ret = 0.0f32;
        let mut g = 1.0f32;
        for i in 0..k {
            ret += g * w.rewards[(w.head + i) % n];
            g *= gamma;
        }
        let h = w.head;
        emit(&NStepTransition {
            obs: &w.obs[h * d..(h + 1) * d],
            action: w.actions[h],
            ret,
            next_obs,
            terminated,
            steps: k as u8,
        });
        w.head = (w.head + 1) % n;
        w.len -= 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What was emitted, owned.
    #[derive(Debug, PartialEq)]
    struct Out {
        obs: f32,
        action: u8,
        ret: f32,
        next_obs: f32,
        terminated: bool,
        steps: u8,
    }

    /// `(s, s', stream, r, terminated, truncated, cut)`.
    type Raw = ([f32; 1], [f32; 1], usize, f32, bool, bool, bool);

    fn step(stream: usize, s: f32, r: f32, terminated: bool, truncated: bool) -> Raw {
        ([s], [s + 1.0], stream, r, terminated, truncated, false)
    }

    /// A step that cuts its stream ([`Step::cut`]).
    fn cutting(raw: Raw) -> Raw {
        (raw.0, raw.1, raw.2, raw.3, raw.4, raw.5, true)
    }

    fn feed(w: &mut NStepWindows, steps: &[Raw]) -> Vec<Out> {
        let mut out = Vec::new();
        for (obs, next, stream, r, terminated, truncated, cut) in steps {
            let t = Step {
                terminated: *terminated,
                truncated: *truncated,
                stream: *stream,
                cut: *cut,
                ..Step::new(obs, obs[0] as usize % 3, *r, next)
            };
            w.push(&t, |x| {
                out.push(Out {
                    obs: x.obs[0],
                    action: x.action,
                    ret: x.ret,
                    next_obs: x.next_obs[0],
                    terminated: x.terminated,
                    steps: x.steps,
                })
            });
        }
        out
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-6
    }

    #[test]
    fn three_step_returns_by_hand_with_termination_inside_the_window() {
        let g = 0.9f32;
        let mut w = NStepWindows::new(3, g, 1);
        // One episode of 5 steps s = 0..4, rewards 1, 2, 3, 4, 5, terminated at s' = 5.
        let ep: Vec<_> = (0..5).map(|i| step(0, i as f32, (i + 1) as f32, i == 4, false)).collect();
        let out = feed(&mut w, &ep);
        let want = [
            (0.0, 1.0 + g * 2.0 + g * g * 3.0, 3.0, 3),
            (1.0, 2.0 + g * 3.0 + g * g * 4.0, 4.0, 3),
            (2.0, 3.0 + g * 4.0 + g * g * 5.0, 5.0, 3),
            (3.0, 4.0 + g * 5.0, 5.0, 2),
            (4.0, 5.0, 5.0, 1),
        ];
        assert_eq!(out.len(), 5);
        for (o, (s, ret, next, k)) in out.iter().zip(want) {
            assert_eq!((o.obs, o.next_obs, o.steps), (s, next, k), "{o:?}");
            assert!(close(o.ret, ret), "{o:?} vs {ret}");
        }
        // Only the transitions ending at the terminal s' = 5 are terminal; the
        // first two end at s' = 3 and 4, mid-episode.
        assert_eq!(out.iter().map(|o| o.terminated).collect::<Vec<_>>(), [false, false, true, true, true]);
        assert_eq!(w.pending(), 0);
    }

    #[test]
    fn a_truncated_episode_bootstraps_and_a_short_one_still_empties() {
        let g = 0.5f32;
        let mut w = NStepWindows::new(4, g, 1);
        // Two steps, truncated at the time limit: nothing reaches n = 4.
        let out = feed(&mut w, &[step(0, 0.0, -1.0, false, false), step(0, 1.0, -1.0, false, true)]);
        assert_eq!(out.len(), 2);
        assert_eq!((out[0].steps, out[0].next_obs, out[0].terminated), (2, 2.0, false));
        assert!(close(out[0].ret, -1.5));
        assert_eq!((out[1].steps, out[1].next_obs, out[1].terminated), (1, 2.0, false));
        assert!(close(out[1].ret, -1.0));
        // The next episode of the same stream starts afresh: no reward of the last one leaks in.
        let out = feed(&mut w, &[step(0, 10.0, 7.0, true, false)]);
        assert_eq!(out, vec![Out { obs: 10.0, action: 1, ret: 7.0, next_obs: 11.0, terminated: true, steps: 1 }]);
    }

    #[test]
    fn a_step_that_cuts_its_stream_flushes_the_window_to_the_last_s_prime() {
        let g = 0.5f32;
        let mut w = NStepWindows::new(3, g, 1);
        // Stream 4 steps 0 → 1 → 2 (rewards 1, 2); its actor restarts, and the
        // stream's next step starts at 50 (reward 7): the episode's end never came.
        let out = feed(&mut w, &[step(4, 0.0, 1.0, false, false), step(4, 1.0, 2.0, false, false)]);
        assert!(out.is_empty(), "two of three steps wait");
        let out = feed(&mut w, &[cutting(step(4, 50.0, 7.0, false, false))]);
        let want = [(0.0, 1.0 + g * 2.0, 2.0, 2), (1.0, 2.0, 2.0, 1)];
        assert_eq!(out.len(), 2, "{out:?}");
        for (o, (s, ret, next, k)) in out.iter().zip(want) {
            assert_eq!((o.obs, o.next_obs, o.steps, o.terminated), (s, next, k, false), "{o:?}");
            assert!(close(o.ret, ret), "{o:?} vs {ret}");
        }
        assert_eq!(w.pending(), 1, "the new episode's first step waits alone");
        // Its own window goes on: 50 → 51 → 52, then the 3-step return of 50.
        let out = feed(&mut w, &[step(4, 51.0, 1.0, false, false), step(4, 52.0, 1.0, false, false)]);
        assert_eq!(out.len(), 1);
        assert_eq!((out[0].obs, out[0].next_obs, out[0].steps), (50.0, 53.0, 3));
        assert!(close(out[0].ret, 7.0 + g + g * g));
    }

    #[test]
    fn interleaved_streams_keep_their_own_windows() {
        let g = 0.9f32;
        let mut w = NStepWindows::new(2, g, 1);
        // Stream 7 visits 0, 1, 2 (rewards 1, 2, 3); stream 9 visits 100, 101 (rewards 10, 20), interleaved.
        let out = feed(
            &mut w,
            &[
                step(7, 0.0, 1.0, false, false),
                step(9, 100.0, 10.0, false, false),
                step(7, 1.0, 2.0, false, false),
                step(9, 101.0, 20.0, false, false),
                step(7, 2.0, 3.0, true, false),
            ],
        );
        let got: Vec<(f32, f32, f32)> = out.iter().map(|o| (o.obs, o.ret, o.next_obs)).collect();
        let want =
            [(0.0, 1.0 + g * 2.0, 2.0), (100.0, 10.0 + g * 20.0, 102.0), (1.0, 2.0 + g * 3.0, 3.0), (2.0, 3.0, 3.0)];
        assert_eq!(got.len(), want.len());
        for (a, b) in got.iter().zip(want) {
            assert!(a.0 == b.0 && close(a.1, b.1) && a.2 == b.2, "{a:?} vs {b:?}");
        }
        assert_eq!(w.pending(), 1, "stream 9's 101 waits for its next step");
    }

    #[test]
    fn windows_survive_a_checkpoint() {
        let mut w = NStepWindows::new(3, 0.9, 1);
        let first = [step(1, 0.0, 1.0, false, false), step(2, 5.0, 2.0, false, false), step(1, 1.0, 3.0, false, false)];
        let rest = [step(1, 2.0, 4.0, false, false), step(2, 6.0, 5.0, false, true)];
        feed(&mut w, &first);
        let mut s = State::default();
        w.save(&mut s, "nstep");
        let mut back = NStepWindows::new(3, 0.9, 1);
        back.load(&s, "nstep").unwrap();
        assert_eq!(back.pending(), 3);
        assert_eq!(feed(&mut back, &rest), feed(&mut w, &rest));
        let mut small = NStepWindows::new(2, 0.9, 1);
        assert!(small.load(&s, "nstep").is_err(), "a window of 2 steps does not fit n = 2");
    }

    #[test]
    fn one_step_passes_through() {
        let mut w = NStepWindows::new(1, 0.9, 1);
        let out = feed(&mut w, &[step(0, 3.0, -1.0, false, false)]);
        assert_eq!(out, vec![Out { obs: 3.0, action: 0, ret: -1.0, next_obs: 4.0, terminated: false, steps: 1 }]);
    }
}
