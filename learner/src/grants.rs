//! The learner's side of flow control: it grants each actor how many
//! transitions it may have published in all ([`protocol::Credit`]) and wakes
//! it. An actor never runs more than its grant ahead of what the learner has
//! consumed, so a learner slower than its actors sets the pace, nothing
//! queues up stale, and no one spins in a full queue.
//!
//! **When to grant** ([`top_up_to`]): an asynchronous actor is kept `slack`
//! transitions ahead of what the learner consumed, with a new grant once
//! that target has moved half a slack past the last one (fewer, larger
//! grants). An actor steps all its `K` environments at once, so it waits
//! whenever what is left of its grant is less than `K`; the learner then
//! grants at once, whatever the half-slack rule says. Without that, a grant
//! that left it between `slack/2` and `K` short was never followed by
//! another (the learner had consumed everything, the actor could not step):
//! one actor with 16 environments and `--max-ahead 8` stalled so in 8 of 12
//! A2C runs.

use crate::inbox::TransitionInbox;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use protocol::Credit;
use protocol::ipc::{CreditFlow, IpcError};

/// Grants to every actor of a run.
pub struct CreditGrants {
    publishers: Vec<Publisher<ipc::Service, Credit, ()>>,
    notifiers: Vec<Notifier<ipc::Service>>,
    granted: Vec<u64>,
}

impl CreditGrants {
    /// Grants on the credit flows of every actor (`flows[i]` is actor `i`'s);
    /// nothing is granted yet.
    ///
    /// # Errors
    /// iceoryx2 refused a port.
    pub fn new(flows: &[CreditFlow]) -> Result<Self, IpcError> {
        let publishers = flows
            .iter()
            .map(|f| f.samples.publisher_builder().create().map_err(|e| IpcError::port("credit publisher")(&e)))
            .collect::<Result<Vec<_>, _>>()?;
        let notifiers = flows
            .iter()
            .map(|f| f.wakeup.notifier_builder().create().map_err(|e| IpcError::port("credit notifier")(&e)))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(CreditGrants { granted: vec![0; publishers.len()], publishers, notifiers })
    }

    /// Let actor `actor`, from which `consumed` transitions were taken, publish
    /// up to `allowance` transitions in all, acting with weights of sequence
    /// `min_sequence` or newer; wakes it.
    ///
    /// # Errors
    /// Sending failed.
    pub fn grant(&mut self, actor: usize, allowance: u64, min_sequence: u64, consumed: u64) -> Result<(), IpcError> {
        let (Some(p), Some(n)) = (self.publishers.get(actor), self.notifiers.get(actor)) else { return Ok(()) };
        p.send_copy(Credit { allowance, min_sequence, consumed }).map_err(|e| IpcError::port("send credit")(&e))?;
        n.notify().map_err(|e| IpcError::port("wake an actor")(&e))?;
        self.granted[actor] = allowance;
        Ok(())
    }

    /// Keep every actor `slack` transitions ahead of what `inbox` has taken
    /// from it, granting when [`top_up_to`] says (asynchronous runs).
    ///
    /// # Errors
    /// Sending failed.
    pub fn top_up_all(&mut self, inbox: &TransitionInbox, slack: u64) -> Result<(), IpcError> {
        for actor in 0..self.publishers.len() {
            let consumed = inbox.consumed(actor);
            if let Some(allowance) = top_up_to(consumed, self.granted(actor), slack, inbox.envs() as u64) {
                self.grant(actor, allowance, 0, consumed)?;
            }
        }
        Ok(())
    }

    /// The allowance last granted to `actor`.
    pub fn granted(&self, actor: usize) -> u64 {
        self.granted.get(actor).copied().unwrap_or(0)
    }

    /// Deliver the latest grant to actors that connected since it was sent
    /// (iceoryx2 hands history to a new subscriber only on the publisher's
    /// next send or connection update), and wake them to look.
    ///
    /// # Errors
    /// iceoryx2 could not update its connections.
    pub fn update_connections(&self) -> Result<(), IpcError> {
        for p in &self.publishers {
            p.update_connections().map_err(|e| IpcError::port("credit connections")(&e))?;
        }
        self.wake_all()
    }

    /// Wake every actor (e.g. to see a stop) without a new grant.
    ///
    /// # Errors
    /// Notifying failed.
    pub fn wake_all(&self) -> Result<(), IpcError> {
        for n in &self.notifiers {
            n.notify().map_err(|e| IpcError::port("wake an actor")(&e))?;
        }
        Ok(())
    }
}

/// The next allowance of an asynchronous actor (see the module doc), or
/// `None` to leave its grant as it is: `consumed + slack` once that is half
/// a slack past `granted`, or once what is left of `granted` no longer
/// covers a step of the actor's `envs` environments. A slack below `envs`
/// counts as `envs` (an actor cannot step on less).
pub fn top_up_to(consumed: u64, granted: u64, slack: u64, envs: u64) -> Option<u64> {
    let slack = slack.max(envs).max(1);
    let target = consumed + slack;
    let waiting = granted < consumed + envs;
    (target >= granted + slack / 2 || waiting).then_some(target).filter(|&t| t > granted)
}

#[cfg(test)]
mod tests {
    use super::top_up_to;
    use std::collections::VecDeque;

    type Rule = fn(u64, u64, u64, u64) -> Option<u64>;

    /// The rule before [`top_up_to`]: grant only once the target is half a
    /// slack past the last grant.
    fn half_slack_only(consumed: u64, granted: u64, slack: u64, envs: u64) -> Option<u64> {
        let slack = slack.max(envs);
        (consumed + slack >= granted + slack / 2).then_some(consumed + slack)
    }

    /// A model of one asynchronous actor and the learner's loop under
    /// `rule`: the actor steps its `envs` environments whenever its grant
    /// covers them, publishing batches of `batch` (a partial one when it
    /// has to wait); the learner's passes take `drains[0]`, `drains[1]`, …
    /// batches (cycling), each then asking `rule`. `None` if `target`
    /// transitions were consumed, else how many were when nothing could
    /// move any more.
    fn stall(rule: Rule, envs: u64, slack: u64, batch: u64, drains: &[usize], target: u64) -> Option<u64> {
        let (mut granted, mut published, mut batched) = (slack.max(envs), 0u64, 0u64);
        let (mut queue, mut consumed) = (VecDeque::new(), 0u64);
        for pass in 0..1_000_000 {
            if consumed >= target {
                return None;
            }
            let before = (published + batched, consumed, granted);
            while published + batched + envs <= granted {
                batched += envs;
                while batched >= batch {
                    (published, batched) = (published + batch, batched - batch);
                    queue.push_back(batch);
                }
            }
            if batched > 0 {
                queue.push_back(batched);
                (published, batched) = (published + batched, 0);
            }
            for _ in 0..drains[pass % drains.len()] {
                consumed += queue.pop_front().unwrap_or(0);
            }
            if let Some(a) = rule(consumed, granted, slack, envs) {
                granted = granted.max(a);
            }
            if (published + batched, consumed, granted) == before {
                return Some(consumed);
            }
        }
        panic!("the model neither finished nor stalled");
    }

    /// Every way a learner's passes may split what arrived: cycles of up
    /// to three passes of 1 to 4 batches each.
    fn drain_patterns() -> Vec<Vec<usize>> {
        let mut out: Vec<Vec<usize>> = (1..=4).map(|a| vec![a]).collect();
        for len in 2..=3 {
            let last: Vec<Vec<usize>> = out.iter().filter(|p| p.len() == len - 1).cloned().collect();
            out.extend(last.iter().flat_map(|p| (1..=4).map(move |d| [p.clone(), vec![d]].concat())));
        }
        out
    }

    #[test]
    fn the_half_slack_rule_alone_stalled_an_actor_of_16_environments() {
        // One actor, 16 environments, --max-ahead 8 (batches of 4): the
        // runs that stalled. Some way of splitting the passes stalls it
        // under the old rule; none does under top_up_to.
        let patterns = drain_patterns();
        assert!(patterns.iter().any(|d| stall(half_slack_only, 16, 16, 4, d, 100_000).is_some()));
        for d in &patterns {
            assert_eq!(stall(top_up_to, 16, 16, 4, d, 100_000), None, "passes {d:?}");
        }
    }

    #[test]
    fn no_grant_leaves_an_actor_waiting_for_ever() {
        let patterns = drain_patterns();
        for envs in [1, 2, 3, 4, 8, 16, 33] {
            for slack in [1, 2, 4, 8, 16, 32, 100] {
                for batch in [1, 3, 4, 16, 64] {
                    for d in &patterns {
                        let stalled = stall(top_up_to, envs, slack, batch, d, 2_000);
                        assert_eq!(stalled, None, "envs {envs}, slack {slack}, batch {batch}, passes {d:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn grants_are_few_while_the_actor_can_step() {
        // Half a slack consumed since the last grant: grant; less, with a
        // step's worth left: none.
        assert_eq!(top_up_to(16, 32, 32, 4), Some(48));
        assert_eq!(top_up_to(15, 32, 32, 4), None);
        assert_eq!(top_up_to(0, 32, 32, 4), None);
        // Less than a step left: at once.
        assert_eq!(top_up_to(100, 112, 16, 16), Some(116));
        // Never below what was granted.
        assert_eq!(top_up_to(0, 40, 8, 8), None);
    }
}
