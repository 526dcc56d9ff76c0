//! The bridge on a remote host. It joins the run over the link (its actor
//! indices and the spec come from the learner's bridge, [`crate::join`]),
//! then plays the learner's part on this host's iceoryx2: it creates the
//! run's services with the limits the learner would (the same
//! `protocol::ipc::RunSpace` calls), publishes the spec, and from then on
//! republishes what the learner's host sends — the weights once for all of
//! this host's actors, each of its indices' credit (and the credit wake-up),
//! control and status — and sends the batches its actors publish on
//! `transitions/I`, and their episode results, to the learner's host.
//!
//! The actors on this host are ordinary actors (`actor --run ID --index I`):
//! they never know the learner is elsewhere. Without credit (the link cut,
//! the learner's host slow) they block on their credit event as always.
//! Transitions cross with zenoh's `CongestionControl::Block`: a slow link
//! holds this bridge, its subscriber queue fills, and the actors wait in
//! their credit — nothing is dropped on the way.
//!
//! It ends (successfully) once the learner has told every actor to stop and
//! they had a moment to flush, or on SIGINT/SIGTERM; with an error when
//! nothing came from the learner's host for `silence` (the launcher's join
//! then restarts this host's bridge and actors, who count credit afresh).

use crate::frame::{self, Kind, RunTag, Sequenced};
use crate::home::{Refusals, port};
use crate::join::{JoinReply, JoinRequest};
use crate::keys::Keys;
use crate::link::Link;
use crate::plain;
use crate::realtime::{Pool, Raised, Realtime};
use crate::{BridgeError, signals};
use iceoryx2::port::update_connections::UpdateConnections;
use protocol::ipc::RunSpace;
use protocol::{Control, Credit, EpisodeResult, RunSpec, Silence, Status, WeightsHeader};
use std::collections::VecDeque;
use std::mem::size_of;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh::bytes::ZBytes;
use zenoh::qos::CongestionControl;

/// What a remote host's bridge is told.
#[derive(Debug, Clone)]
pub struct AwayOptions {
    /// The run to join; `None`: whichever run answers (exactly one must).
    pub run: Option<String>,
    /// This host's name among the run's hosts.
    pub host: String,
    /// Actors on this host.
    pub actors: usize,
    /// Connect endpoint and credentials.
    pub link: Link,
    /// How long to keep trying to join, and how long the learner's host may
    /// stay silent before this bridge gives up.
    pub silence: Duration,
}

/// Where this host's actors sit in the run.
#[derive(Debug, Clone)]
pub struct Joined {
    /// This host's name.
    pub host: String,
    /// The run id.
    pub run: String,
    /// The first actor index of this host.
    pub first: usize,
    /// Its actors.
    pub count: usize,
    /// The run spec.
    pub spec: RunSpec,
}

/// Open the session to the learner's host, retrying until `silence` (it
/// may not listen yet).
///
/// # Errors
/// The link could not be opened in time (zenoh's last reason).
pub fn connect(opts: &AwayOptions) -> Result<zenoh::Session, BridgeError> {
    let deadline = Instant::now() + opts.silence;
    loop {
        match opts.link.open() {
            Ok(s) => return Ok(s),
            Err(e) if Instant::now() >= deadline || signals::requested() => return Err(e.into()),
            Err(e) => tracing::debug!(error = %e, "the learner's host does not answer yet"),
        }
        std::thread::sleep(Duration::from_millis(500));
    }
}

/// Ask the learner's bridge for this host's seats (retrying until `silence`).
///
/// # Errors
/// Nothing answered in time, the learner's bridge refused (its reason), more
/// than one run answered, or the answer was malformed.
pub fn join(session: &zenoh::Session, opts: &AwayOptions) -> Result<Joined, BridgeError> {
    let key = opts.run.as_deref().map_or_else(|| Keys::any_join().to_string(), |r| Keys::new(r).join());
    let req = serde_json::to_vec(&JoinRequest { host: opts.host.clone(), actors: opts.actors })
        .map_err(|e| BridgeError::Join(e.to_string()))?;
    let deadline = Instant::now() + opts.silence;
    let mut last = String::from("no learner's bridge answered");
    while Instant::now() < deadline && !signals::requested() {
        let replies = session
            .get(&key)
            .payload(req.clone())
            .timeout(Duration::from_secs(2))
            .wait()
            .map_err(|e| BridgeError::Zenoh(format!("get {key}: {e}")))?;
        let mut answers = Vec::new();
        while let Ok(reply) = replies.recv() {
            match reply.result() {
                Ok(sample) => match serde_json::from_slice::<JoinReply>(&sample.payload().to_bytes()) {
                    Ok(r) => answers.push(r),
                    Err(e) => last = format!("a malformed join answer: {e}"),
                },
                Err(e) => {
                    let why = String::from_utf8_lossy(&e.payload().to_bytes()).into_owned();
                    return Err(BridgeError::Join(format!("the learner's bridge refused: {why}")));
                }
            }
        }
        if answers.len() > 1 {
            let runs: Vec<_> = answers.iter().map(|a| a.run.clone()).collect();
            return Err(BridgeError::Join(format!(
                "{} runs answer at this endpoint ({}): name one with --run",
                runs.len(),
                runs.join(", ")
            )));
        }
        if let Some(a) = answers.pop() {
            let spec = plain::read::<RunSpec>(&a.spec)
                .ok_or_else(|| BridgeError::Join(format!("a spec of {} bytes, not 176", a.spec.len())))?;
            let valid = spec.validate().map_err(|e| BridgeError::Spec(e.to_string()))?;
            if a.count != opts.actors || a.first + a.count > valid.actors {
                return Err(BridgeError::Join(format!(
                    "seats {}..{} for {} actors in a run of {}",
                    a.first,
                    a.first + a.count,
                    opts.actors,
                    valid.actors
                )));
            }
            if let Some(r) = &opts.run
                && *r != a.run
            {
                return Err(BridgeError::Join(format!("asked to join run {r}, run {} answered", a.run)));
            }
            return Ok(Joined { host: opts.host.clone(), run: a.run, first: a.first, count: a.count, spec });
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    Err(BridgeError::Join(format!("no join within {:?} at {key}: {last}", opts.silence)))
}

/// Run a remote host's bridge for seats `joined` until the run ends, a
/// signal, or `silence` without a word from the learner's host.
///
/// # Errors
/// The run's services could not be made, zenoh failed, or the learner's host
/// went silent.
pub fn run(
    session: &zenoh::Session,
    joined: &Joined,
    silence: Duration,
    realtime: Option<Realtime>,
) -> Result<(), BridgeError> {
    let space = RunSpace::for_run(&joined.run)?;
    let actors = usize::from(joined.spec.actors);
    let tag = RunTag::new(&joined.run, joined.spec.layout_hash);
    let keys = Keys::new(&joined.run);
    let (first, count) = (joined.first, joined.count);
    let node = space.node("bridge-away")?;
    // Create what the learner would, in the order it does: the spec last.
    let weights = space.weights(&node, actors)?;
    let control = space.control(&node, actors)?;
    let status = space.status(&node)?;
    let waits = space.silence(&node)?;
    let _episodes = space.episodes(&node, actors)?;
    let mut credit_pubs = Vec::with_capacity(count);
    let mut credit_wakes = Vec::with_capacity(count);
    for i in first..first + count {
        let flow = space.credit(&node, i)?;
        credit_pubs.push(flow.samples.publisher_builder().create().map_err(port("credit publisher"))?);
        credit_wakes.push(flow.wakeup.notifier_builder().create().map_err(port("credit notifier"))?);
    }
    let _transitions =
        (first..first + count).map(|i| space.transitions(&node, i, actors)).collect::<Result<Vec<_>, _>>()?;
    let n_params = joined.spec.n_params as usize;
    let weights_pub = weights
        .samples
        .publisher_builder()
        .initial_max_slice_len(n_params)
        .create()
        .map_err(port("weights publisher"))?;
    let control_pub = control.samples.publisher_builder().create().map_err(port("control publisher"))?;
    let status_pub = status.samples.publisher_builder().create().map_err(port("status publisher"))?;
    let silence_pub =
        waits.samples.publisher_builder().initial_max_slice_len(actors).create().map_err(port("silence publisher"))?;

    // The subscriber before the token: the learner's bridge sends the latest
    // values again when the token appears, so they must find it declared.
    let down = session
        .declare_subscriber(keys.down_all())
        .wait()
        .map_err(|e| BridgeError::Zenoh(format!("declare subscriber {}: {e}", keys.down_all())))?;
    let _token = session
        .liveliness()
        .declare_token(keys.host(&joined.host))
        .wait()
        .map_err(|e| BridgeError::Zenoh(format!("liveliness token: {e}")))?;
    let outbox = Arc::new(Outbox::new(count));
    let (ready_tx, ready) = std::sync::mpsc::channel();
    let up = {
        let (space, session, keys, outbox) = (space.clone(), session.clone(), keys.clone(), outbox.clone());
        std::thread::Builder::new()
            .name("bridge-up".into())
            .spawn(move || actors_to_link(&space, &session, &keys, tag, (first, count, actors), &outbox, ready_tx))
            .map_err(|e| BridgeError::Usage(format!("cannot start a thread: {e}")))?
    };
    // The actors start once the spec is there: only when this bridge's
    // transitions subscribers exist (a batch published before would be lost).
    if ready.recv_timeout(Duration::from_secs(10)).is_err() {
        signals::request();
        let why = up.join().map_or_else(|_| "it panicked".to_string(), |r| format!("{r:?}"));
        return Err(BridgeError::Usage(format!("the actors → link loop did not start: {why}")));
    }
    let spec_pub = space.spec(&node, actors)?.samples.publisher_builder().create().map_err(port("spec publisher"))?;
    spec_pub.send_copy(joined.spec).map_err(port("publish the spec"))?;
    tracing::info!(run = %joined.run, first, count, "remote host's bridge ready");

    let mut refusals = Refusals::default();
    let mut heard = Instant::now();
    let mut refresh_at = Instant::now();
    let mut stop_at: Option<Instant> = None;
    let mut newest_weights = 0u64;
    // This loop and zenoh's receive threads carry the weights in; raised
    // again at every refresh, for receive threads zenoh starts later.
    let mut raised = realtime.map(|rt| rt.keep(Pool::Receive));
    let result = loop {
        if signals::requested() || stop_at.is_some_and(|t| Instant::now() >= t) {
            break Ok(());
        }
        if heard.elapsed() >= silence {
            break Err(BridgeError::Silent(silence));
        }
        if Instant::now() >= refresh_at {
            // Late subscribers (an actor restarting) get the latest values.
            refresh_at = Instant::now() + crate::home::RESEND;
            raised.iter_mut().for_each(Raised::again);
            for p in &credit_pubs {
                let _ = p.update_connections();
            }
            let _ = weights_pub.update_connections();
            let _ = control_pub.update_connections();
            let _ = spec_pub.update_connections();
            for w in &credit_wakes {
                let _ = w.notify();
            }
        }
        let sample = match down.recv_timeout(Duration::from_millis(100)) {
            Ok(Some(s)) => s,
            Ok(None) => continue,
            Err(e) => break Err(BridgeError::Zenoh(format!("the link's subscriber ended: {e}"))),
        };
        // Weights go from the received buffers (a set arrives in several:
        // zenoh's fragments) straight into shared memory, without joining
        // them first; everything else is small.
        let payload = sample.payload();
        let mut head = [0u8; WEIGHTS_HEAD];
        let got = plain::prefix(payload.slices(), &mut head);
        // The frame's header is in its first bytes, whatever its kind.
        let f = match frame::decode(&head[..got], tag) {
            Ok(f) => f,
            Err(e) => {
                let e = match e {
                    frame::FrameError::NotAFrame(_) => frame::FrameError::NotAFrame(payload.len()),
                    other => other,
                };
                refusals.note_only(&e.to_string());
                continue;
            }
        };
        heard = Instant::now();
        if f.kind == Kind::Weights {
            let Some(h) = plain::read::<WeightsHeader>(f.body) else {
                refusals.note_only("a weights frame shorter than its header");
                continue;
            };
            if payload.len() - WEIGHTS_HEAD != n_params * size_of::<f32>() || h.sequence <= newest_weights {
                if h.sequence > newest_weights {
                    refusals.note_only("weights of another parameter count");
                }
                continue;
            }
            let mut s = weights_pub.loan_slice_uninit(n_params).map_err(port("loan a weights sample"))?;
            *s.user_header_mut() = h;
            plain::fill_from(s.payload_mut(), plain::skip_bytes(payload.slices(), WEIGHTS_HEAD));
            // SAFETY: fill_from initialised all n_params values.
            unsafe { s.assume_init() }.send().map_err(port("publish weights"))?;
            newest_weights = h.sequence;
            // An actor blocked on credit takes new weights when woken:
            // wake it now, not when the next grant crosses the link.
            for w in &credit_wakes {
                w.notify().map_err(port("wake an actor"))?;
            }
            continue;
        }
        let (kind, index) = (f.kind, f.index);
        let bytes = payload.to_bytes();
        let body = bytes.get(frame::HEADER_LEN..).unwrap_or_default();
        match kind {
            Kind::Credit => {
                let i = usize::from(index);
                let (Some(k), Some(c)) = (i.checked_sub(first).filter(|k| *k < count), plain::read::<Credit>(body))
                else {
                    continue; // another host's index (every host hears every credit key it subscribed to)
                };
                credit_pubs[k].send_copy(c).map_err(port("publish credit"))?;
                credit_wakes[k].notify().map_err(port("wake an actor"))?;
            }
            Kind::Control => {
                let Some(c) = plain::read::<Control>(body) else {
                    refusals.note_only("a malformed control frame");
                    continue;
                };
                control_pub.send_copy(c).map_err(port("publish control"))?;
                for w in &credit_wakes {
                    w.notify().map_err(port("wake an actor"))?;
                }
                if c.command == protocol::control::STOP
                    && c.actor == protocol::control::EVERY_ACTOR
                    && stop_at.is_none()
                {
                    tracing::info!("the learner stopped the run");
                    stop_at = Some(Instant::now() + Duration::from_secs(2));
                }
            }
            Kind::Status => {
                if let Some(s) = plain::read::<Status>(body) {
                    let _ = status_pub.send_copy(s);
                }
            }
            Kind::Silence => {
                if plain::count::<Silence>(body) != Some(actors) {
                    refusals.note_only("a silence frame of another actor count");
                    continue;
                }
                let mut s = silence_pub.loan_slice_uninit(actors).map_err(port("loan a silence sample"))?;
                plain::fill(s.payload_mut(), body);
                // SAFETY: fill initialised all `actors` values.
                let _ = unsafe { s.assume_init() }.send();
            }
            Kind::Ack => {
                let i = usize::from(index);
                if let (Some(k), Some((ack, _))) = (i.checked_sub(first).filter(|k| *k < count), Sequenced::split(body))
                    && ack.epoch == outbox.epoch
                {
                    outbox.acked[k].fetch_max(ack.seq, Ordering::SeqCst);
                }
            }
            Kind::Spec | Kind::Weights => {}
            other => refusals.note_only(&format!("a {other:?} frame from the learner's host")),
        }
    };
    signals::request();
    let up = up.join().unwrap_or_else(|_| Err(BridgeError::Usage("the actors → link thread panicked".into())));
    result?;
    up
}

/// A weights frame's bytes before the parameters: the frame's header and
/// the weights' header.
const WEIGHTS_HEAD: usize = frame::HEADER_LEN + size_of::<WeightsHeader>();

/// A transitions frame holds the batches that arrived meanwhile, up to
/// about this many bytes (under zenoh's 64 KiB batch, so a frame is not
/// fragmented).
pub const FRAME_BYTES: usize = 32 * 1024;

/// A batch not acknowledged within this long is sent again.
pub const RESEND_AFTER: Duration = Duration::from_millis(300);

/// What the two loops of a remote bridge share: its epoch (which process
/// sent a batch) and, per index, the next batch the learner's host has not
/// acknowledged.
struct Outbox {
    epoch: u64,
    acked: Vec<AtomicU64>,
}

impl Outbox {
    fn new(count: usize) -> Outbox {
        let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64);
        Outbox {
            epoch: now ^ (u64::from(std::process::id()) << 48),
            acked: (0..count).map(|_| AtomicU64::new(0)).collect(),
        }
    }
}

/// This host's actors → link: each batch as one frame, numbered and kept
/// until the learner's host acknowledges it (sent again after
/// [`RESEND_AFTER`]), so a link that drops and comes back loses nothing.
fn actors_to_link(
    space: &RunSpace,
    session: &zenoh::Session,
    keys: &Keys,
    tag: RunTag,
    (first, count, actors): (usize, usize, usize),
    outbox: &Outbox,
    ready: std::sync::mpsc::Sender<()>,
) -> Result<(), BridgeError> {
    let node = space.node("bridge-away-up")?;
    let mut subs = Vec::with_capacity(count);
    let mut listener = None;
    for i in first..first + count {
        let flow = space.transitions(&node, i, actors)?;
        subs.push(flow.samples.subscriber_builder().create().map_err(port("transitions subscriber"))?);
        if listener.is_none() {
            listener = Some(flow.wakeup.listener_builder().create().map_err(port("transitions listener"))?);
        }
    }
    let Some(listener) = listener else { return Ok(()) };
    let episodes =
        space.episodes(&node, actors)?.samples.subscriber_builder().create().map_err(port("episodes subscriber"))?;
    let declare = |key: String| {
        session
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(|e| BridgeError::Zenoh(format!("declare publisher {key}: {e}")))
    };
    let pubs = (first..first + count).map(|i| declare(keys.transitions(i))).collect::<Result<Vec<_>, _>>()?;
    let episodes_pub = declare(keys.episodes())?;
    let _ = ready.send(());
    let mut finished: Vec<EpisodeResult> = Vec::with_capacity(64);
    // Per index: the batches sent and not yet acknowledged, oldest first.
    let mut unacked: Vec<VecDeque<(u64, Instant, ZBytes)>> = vec![VecDeque::new(); count];
    let mut next_seq = vec![0u64; count];
    let put = |k: usize, bytes: ZBytes| {
        pubs[k].put(bytes).wait().map_err(|e| BridgeError::Zenoh(format!("put transitions: {e}")))
    };
    while !signals::requested() {
        let _ = listener.timed_wait(|_| {}, Duration::from_millis(20));
        for (k, sub) in subs.iter().enumerate() {
            let acked = outbox.acked[k].load(Ordering::SeqCst);
            while unacked[k].front().is_some_and(|(seq, _, _)| *seq < acked) {
                unacked[k].pop_front();
            }
            // Not acknowledged in time (the link dropped and came back): again, in order.
            for (_, sent, bytes) in unacked[k].iter_mut() {
                if sent.elapsed() >= RESEND_AFTER {
                    *sent = Instant::now();
                    put(k, bytes.clone())?;
                }
            }
            // What has arrived goes out in frames of up to FRAME_BYTES:
            // a few batches per zenoh sample (and per acknowledgement).
            loop {
                let mut body: Option<Vec<u8>> = None;
                while let Some(s) = sub.receive().map_err(port("receive transitions"))? {
                    let batch = plain::bytes_of(s.payload());
                    let b = body.get_or_insert_with(|| {
                        let at = Sequenced { epoch: outbox.epoch, seq: next_seq[k] };
                        let mut b = frame::start(Kind::Transitions, (first + k) as u16, tag, FRAME_BYTES + batch.len());
                        b.extend_from_slice(&at.to_bytes());
                        b
                    });
                    b.extend_from_slice(batch);
                    drop(s);
                    if b.len() >= FRAME_BYTES {
                        break;
                    }
                }
                let Some(b) = body else { break };
                let bytes = ZBytes::from(b);
                put(k, bytes.clone())?;
                unacked[k].push_back((next_seq[k], Instant::now(), bytes));
                next_seq[k] += 1;
            }
        }
        finished.clear();
        while let Some(s) = episodes.receive().map_err(port("receive episodes"))? {
            finished.push(*s.payload());
        }
        if !finished.is_empty() {
            let bytes = frame::encode(Kind::Episodes, 0, tag, &[plain::bytes_of(&finished)]);
            episodes_pub.put(bytes).wait().map_err(|e| BridgeError::Zenoh(format!("put episodes: {e}")))?;
        }
    }
    Ok(())
}
