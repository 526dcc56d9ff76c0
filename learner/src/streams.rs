//! One learner, many environments: the steps of every actor's environments
//! arrive interleaved. [`EpisodeStreams`] follows each environment (an
//! `(actor, env)` pair) on its own — its episode's return and length, and
//! whatever the agent's [`Feed`] needs held back — so that every agent sees
//! what it would see stepping a single environment itself:
//!
//! | feed | a step is passed on |
//! |---|---|
//! | [`Feed::Steps`] | at once |
//! | [`Feed::StepsWithNextAction`] | when the same environment's next step arrives (with its action as `a'`), or at once if it ends the episode |
//! | [`Feed::Episodes`] | with the rest of its episode, in order, when the episode ends |
//!
//! The episode metrics of a run with actors come from here, in the order
//! the learner consumed the steps, which is what makes `--lockstep` runs
//! reproducible.
//!
//! An episode whose end never comes — its actor restarted in the middle of
//! it, so the environment's next step starts at another state than the
//! last step's `s'` — is dropped at that step: what is held back of it is
//! forgotten (never joined to the next episode, whose first step it is), it
//! is not reported, and it counts among [`EpisodeStreams::broken_episodes`].

use crate::agents::{Feed, Step};
use protocol::{TransitionRef, TransitionWord, stride_words};

/// An episode that ended, as the learner saw it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Finished {
    /// The actor that played it.
    pub actor: u16,
    /// Its environment within that actor.
    pub env: u16,
    /// Undiscounted return.
    pub ret: f64,
    /// Steps.
    pub length: u32,
    /// Weights version its last action was chosen with.
    pub weights_version: u64,
}

#[derive(Debug, Default, Clone)]
struct Stream {
    ret: f64,
    length: u32,
    /// Steps of this episode were rejected: its return is not the episode's.
    broken: bool,
    /// Held back until the next step's action is known: one transition's
    /// words, or none (the buffer is reused: no allocation per step).
    pending: Vec<TransitionWord>,
    /// The episode so far ([`Feed::Episodes`]), its transitions' words.
    episode: Vec<TransitionWord>,
    /// The last step's `s'` while an episode is under way; empty between
    /// episodes.
    last_next: Vec<f32>,
    /// The stream was cut ([`Step::cut`]) and the agent has not yet been
    /// given a step of it since.
    cut: bool,
}

/// A step from `obs` continues the one that ended in `last_next`: the two
/// states are the same bit for bit (an actor sends a step's `s'` as the next
/// step's `s` unchanged). Where they differ, an actor restarted in the
/// middle of an episode, whose end never comes.
fn continues(last_next: &[f32], obs: &[f32]) -> bool {
    last_next.len() == obs.len() && last_next.iter().zip(obs).all(|(a, b)| a.to_bits() == b.to_bits())
}

/// Every environment of a run, followed separately.
pub struct EpisodeStreams {
    feed: Feed,
    envs: usize,
    stride: usize,
    streams: Vec<Stream>,
    broken_episodes: u64,
    /// Steps whose behaviour probability was not one (not in (0, 1]).
    without_behaviour: u64,
}

/// The agent's view of a wire transition (`cut`: [`Step::cut`]).
pub fn step<'a>(t: &TransitionRef<'a>, next_action: Option<usize>, stream: usize, cut: bool) -> Step<'a> {
    Step {
        obs: t.obs,
        action: t.action as usize,
        reward: t.reward,
        next_obs: t.next_obs,
        terminated: t.terminated(),
        truncated: t.truncated(),
        next_action,
        stream,
        behaviour_prob: behaviour_prob(t.behaviour_prob),
        cut,
    }
}

/// The behaviour probability a step carries, if it is one: in (0, 1]. A
/// step from a peer that sent anything else (0, NaN, negative, > 1) is
/// learned from without correction (as in one process) rather than with an
/// unbounded or negative importance weight, and counted
/// ([`EpisodeStreams::without_behaviour`], in the learner's load line).
fn behaviour_prob(mu: f32) -> Option<f32> {
    (mu > 0.0 && mu <= 1.0).then_some(mu)
}

impl EpisodeStreams {
    /// Streams for `actors` actors of `envs` environments each, with
    /// `obs_dim` observations, fed as `feed`.
    pub fn new(feed: Feed, actors: usize, envs: usize, obs_dim: usize) -> Self {
        let stride = stride_words(obs_dim);
        EpisodeStreams {
            feed,
            envs,
            stride,
            streams: vec![Stream::default(); actors * envs],
            broken_episodes: 0,
            without_behaviour: 0,
        }
    }

    fn index(&self, t: &TransitionRef<'_>) -> usize {
        usize::from(t.actor) * self.envs + usize::from(t.env)
    }

    /// Take one checked step (its actor and env already validated against the
    /// run's sizes); `learn` receives the steps to learn from now, in order.
    /// Returns the episode it ended, if it ended one that was received whole.
    pub fn push(&mut self, t: &TransitionRef<'_>, mut learn: impl FnMut(&Step<'_>)) -> Option<Finished> {
        let i = self.index(t);
        if behaviour_prob(t.behaviour_prob).is_none() {
            self.without_behaviour += 1;
        }
        let (feed, stride) = (self.feed, self.stride);
        let s = &mut self.streams[i];
        if !s.last_next.is_empty() && !continues(&s.last_next, t.obs) {
            // The open episode's end never came (its actor restarted): tell
            // the agent with the next step it learns of this stream, and drop
            // the episode (a broken one is dropped, and counted, at its end).
            s.cut = true;
            if !s.broken {
                s.pending.clear();
                s.episode.clear();
                (s.ret, s.length) = (0.0, 0);
                self.broken_episodes += 1;
            }
        }
        s.last_next.clear();
        if !t.done() {
            s.last_next.extend_from_slice(t.next_obs);
        }
        s.ret += f64::from(t.reward);
        s.length += 1;
        match feed {
            Feed::Steps => learn(&step(t, None, i, std::mem::take(&mut s.cut))),
            Feed::StepsWithNextAction => {
                if !s.pending.is_empty() {
                    learn(&step(
                        &TransitionRef::new(&s.pending),
                        Some(t.action as usize),
                        i,
                        std::mem::take(&mut s.cut),
                    ));
                    s.pending.clear();
                }
                if t.done() {
                    learn(&step(t, None, i, std::mem::take(&mut s.cut)));
                } else {
                    s.pending.extend_from_slice(t.words());
                }
            }
            Feed::Episodes => {
                s.episode.extend_from_slice(t.words());
                if t.done() {
                    if !s.broken {
                        for prev in s.episode.chunks_exact(stride) {
                            learn(&step(&TransitionRef::new(prev), None, i, false));
                        }
                    }
                    s.episode.clear();
                }
            }
        }
        if !t.done() {
            return None;
        }
        let finished =
            Finished { actor: t.actor, env: t.env, ret: s.ret, length: s.length, weights_version: t.weights_version };
        let broken = std::mem::take(&mut s.broken);
        (s.ret, s.length) = (0.0, 0);
        if broken {
            self.broken_episodes += 1;
            None
        } else {
            Some(finished)
        }
    }

    /// Treat every environment as in the middle of an episode whose start
    /// was not seen (a learner resumed while the actors played on): none of
    /// those episodes is learned whole or reported.
    pub fn break_all(&mut self) {
        for s in &mut self.streams {
            s.broken = true;
        }
    }

    /// A step of environment `(actor, env)` was rejected: forget what is held
    /// back of its episode, do not report that episode, and cut the stream
    /// (the next step learned of it does not follow the last one).
    pub fn reject(&mut self, actor: u16, env: u16) {
        let i = usize::from(actor) * self.envs + usize::from(env);
        if let Some(s) = self.streams.get_mut(i) {
            s.broken = true;
            s.cut = true;
            s.pending.clear();
            s.episode.clear();
        }
    }

    /// Episodes not reported because some of their steps were rejected, or
    /// their end never came (their actor restarted in the middle of them).
    pub fn broken_episodes(&self) -> u64 {
        self.broken_episodes
    }

    /// Steps that came without a valid behaviour probability, and so were
    /// learned from uncorrected.
    pub fn without_behaviour(&self) -> u64 {
        self.without_behaviour
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::{OwnedTransition, TERMINATED, TRUNCATED, TransitionHeader};

    fn t(actor: u16, env: u16, action: u32, flags: u8) -> OwnedTransition {
        OwnedTransition::zeros(TransitionHeader { actor, env, action, reward: -1.0, flags, ..Default::default() }, 6)
    }

    /// Push `t` through its words, as the inbox hands it on.
    fn push(streams: &mut EpisodeStreams, t: &OwnedTransition, learn: impl FnMut(&Step<'_>)) -> Option<Finished> {
        let mut words = Vec::new();
        t.append_to(&mut words);
        streams.push(&TransitionRef::new(&words), learn)
    }

    /// Steps of two environments, interleaved: (env, action, flags).
    fn interleaved() -> Vec<OwnedTransition> {
        vec![t(0, 0, 0, 0), t(0, 1, 1, 0), t(0, 0, 2, 0), t(0, 1, 0, TRUNCATED), t(0, 0, 1, TERMINATED)]
    }

    /// A learned step: (env, action, a').
    type Learned = (u16, u32, Option<usize>);

    fn run(feed: Feed) -> (Vec<Learned>, Vec<Finished>) {
        let mut streams = EpisodeStreams::new(feed, 1, 2, 6);
        let (mut learned, mut finished) = (Vec::new(), Vec::new());
        for mut y in interleaved() {
            // Tag each learned step by its reward-free identity: (env via obs[0], action, a').
            // Each env stays at its state (s' = s), so its steps continue each other.
            y.obs[0] = f32::from(y.header.env);
            y.next_obs[0] = y.obs[0];
            finished
                .extend(push(&mut streams, &y, |s| learned.push((s.obs[0] as u16, s.action as u32, s.next_action))));
        }
        (learned, finished)
    }

    #[test]
    fn steps_pass_at_once_and_episodes_are_counted_per_environment() {
        let (learned, finished) = run(Feed::Steps);
        assert_eq!(learned.len(), 5);
        assert_eq!(finished.iter().map(|f| (f.env, f.length, f.ret)).collect::<Vec<_>>(), [(1, 2, -2.0), (0, 3, -3.0)]);
    }

    #[test]
    fn sarsa_gets_the_next_action_of_the_same_environment() {
        let (learned, _) = run(Feed::StepsWithNextAction);
        assert_eq!(learned, [(0, 0, Some(2)), (1, 1, Some(0)), (1, 0, None), (0, 2, Some(1)), (0, 1, None)]);
    }

    #[test]
    fn monte_carlo_agents_get_whole_episodes_in_order() {
        let (learned, _) = run(Feed::Episodes);
        assert_eq!(learned, [(1, 1, None), (1, 0, None), (0, 0, None), (0, 2, None), (0, 1, None)]);
    }

    #[test]
    fn a_behaviour_probability_that_is_not_one_is_dropped_and_counted() {
        let mut streams = EpisodeStreams::new(Feed::Steps, 1, 1, 6);
        for (mu, expected) in [(0.25, Some(0.25)), (1.0, Some(1.0)), (0.0, None), (f32::NAN, None), (1.5, None)] {
            let mut seen = Vec::new();
            let mut step = t(0, 0, 0, 0);
            step.header.behaviour_prob = mu;
            push(&mut streams, &step, |s| seen.push(s.behaviour_prob));
            assert_eq!(seen, [expected], "μ = {mu}");
        }
        assert_eq!(streams.without_behaviour(), 3);
    }

    /// An actor restarts in the middle of an episode: the environment's next
    /// step starts elsewhere. The unfinished episode is neither joined to the
    /// new one (for each feed) nor reported; the new one is, whole; and the
    /// first step learned of it, only that one, says it cuts the stream.
    #[test]
    fn an_episode_whose_end_never_came_is_dropped_not_joined_to_the_next() {
        for feed in [Feed::Steps, Feed::StepsWithNextAction, Feed::Episodes] {
            let mut streams = EpisodeStreams::new(feed, 1, 1, 6);
            let at = |s: f32, action: u32, flags: u8| {
                let mut y = t(0, 0, action, flags);
                y.obs[0] = s;
                y.next_obs[0] = s + 1.0;
                y
            };
            let mut learned: Vec<(f32, Option<usize>, bool)> = Vec::new();
            for y in [at(0.0, 1, 0), at(1.0, 2, 0)] {
                assert!(push(&mut streams, &y, |s| learned.push((s.obs[0], s.next_action, s.cut))).is_none());
            }
            // The restarted actor's first step: from 10, not from 2.
            let mut finished = Vec::new();
            for y in [at(10.0, 0, 0), at(11.0, 1, TERMINATED)] {
                finished.extend(push(&mut streams, &y, |s| learned.push((s.obs[0], s.next_action, s.cut))));
            }
            let want: &[(f32, Option<usize>, bool)] = match feed {
                Feed::Steps => &[(0.0, None, false), (1.0, None, false), (10.0, None, true), (11.0, None, false)],
                // 1's a' is unknown (its next step never came): it is not learned with 10's action.
                Feed::StepsWithNextAction => &[(0.0, Some(2), false), (10.0, Some(1), true), (11.0, None, false)],
                // A whole episode has nothing before it to cut.
                Feed::Episodes => &[(10.0, None, false), (11.0, None, false)],
            };
            assert_eq!(learned, want, "{feed:?}");
            assert_eq!(finished.iter().map(|f| (f.length, f.ret)).collect::<Vec<_>>(), [(2, -2.0)], "{feed:?}");
            assert_eq!(streams.broken_episodes(), 1, "{feed:?}");
        }
    }

    /// The step after a rejected one does not follow the last step learned
    /// of its environment: it cuts the stream, for that environment only.
    #[test]
    fn a_rejected_step_cuts_its_stream() {
        let mut streams = EpisodeStreams::new(Feed::Steps, 1, 2, 6);
        let mut cuts = Vec::new();
        for env in [0, 1] {
            push(&mut streams, &t(0, env, 0, 0), |s| cuts.push(s.cut));
        }
        streams.reject(0, 0);
        for env in [1, 0, 0] {
            push(&mut streams, &t(0, env, 0, 0), |s| cuts.push(s.cut));
        }
        assert_eq!(cuts, [false, false, false, true, false]);
    }

    #[test]
    fn an_episode_with_a_rejected_step_is_neither_learned_whole_nor_reported() {
        let mut streams = EpisodeStreams::new(Feed::Episodes, 1, 2, 6);
        let mut learned = 0;
        assert!(push(&mut streams, &t(0, 0, 0, 0), |_| learned += 1).is_none());
        streams.reject(0, 0);
        assert!(push(&mut streams, &t(0, 0, 0, TERMINATED), |_| learned += 1).is_none());
        assert_eq!((learned, streams.broken_episodes()), (0, 1));
        assert!(push(&mut streams, &t(0, 0, 0, TERMINATED), |_| learned += 1).is_some());
        assert_eq!(learned, 1);
    }
}
