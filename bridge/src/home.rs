//! The bridge on the learner's host. It opens the run's services like an
//! actor would (it creates none) and carries, for the remote actor indices
//! `first..first + count`:
//!
//! - learner → remote hosts: the spec (in the join answer), the weights (one
//!   zenoh sample per broadcast, whatever the number of remote hosts and
//!   actors: zenoh delivers it once per connected host), each remote index's
//!   credit, control and status;
//! - remote hosts → learner: each remote actor's transition batches, published
//!   on its `transitions/I` service as if the actor were local (and the shared
//!   wake-up notified), and the episode results.
//!
//! Flow control is the learner's own: it grants credit per actor index, the
//! grant crosses the link, and the remote actor publishes no more than it —
//! so at most `count × max_ahead` transitions are ever in flight, and a slow
//! link slows the remote actors, never floods the learner's host. Latest
//! values (credit, control, and the weights while the learner publishes no
//! newer ones: a set its link dropped, or sent before the host's subscriber
//! was known, would otherwise leave the remote actors waiting for their
//! first weights) are sent again every [`RESEND`], and everything
//! when a host (re)joins, so a host that lost a sample or restarted gets them.
//!
//! Two threads, each with its own iceoryx2 node (iceoryx2 ports stay on the
//! thread that made them): the learner → link loop sleeps in an iceoryx2
//! wait set on the weights' event (the learner notifies it after each set)
//! and the remote indices' credit events (a grant, or a stop), so a set
//! leaves for the link the moment it is published; control and status,
//! which have no event, are looked at on every wake-up and at least every
//! [`WAIT`]. The link → learner loop blocks on the zenoh subscriber.

use crate::frame::{self, Kind, RunTag, Sequenced};
use crate::join::{JoinReply, JoinRequest, Seats};
use crate::keys::Keys;
use crate::link::Link;
use crate::plain::{self, Plain};
use crate::realtime::{Pool, Raised, Realtime};
use crate::{BridgeError, signals};
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use protocol::ipc::RunSpace;
use protocol::{Control, Credit, EpisodeResult, RunSpec, Status, WeightsHeader};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh::bytes::ZBytes;
use zenoh::qos::CongestionControl;

/// The longest the learner → link loop sleeps without an event: what
/// control and status may wait (the wait set rounds a timeout up to whole
/// milliseconds).
pub const WAIT: Duration = Duration::from_millis(1);

/// How often latest values are sent again.
pub const RESEND: Duration = Duration::from_millis(200);

/// What the learner's bridge is told.
#[derive(Debug, Clone)]
pub struct HomeOptions {
    /// The run id.
    pub run: String,
    /// The first remote actor index (= the local actors).
    pub first: usize,
    /// Remote actor indices.
    pub count: usize,
    /// Listen endpoint and credentials.
    pub link: Link,
    /// How long to wait for the learner's spec.
    pub spec_timeout: Duration,
    /// `SCHED_FIFO` for the threads that send the weights ([`crate::realtime`]).
    pub realtime: Option<Realtime>,
}

/// What the learner's bridge did, for its last log line and the benchmarks.
#[derive(Debug, Default)]
pub struct HomeCounters {
    /// Transitions published into the learner's host.
    pub transitions: AtomicU64,
    /// Batches of them.
    pub batches: AtomicU64,
    /// Episode results forwarded.
    pub episodes: AtomicU64,
    /// Weights broadcasts sent over the link.
    pub weights: AtomicU64,
    /// Frames refused (another run, malformed, an index not remote).
    pub refused: AtomicU64,
}

/// Run the learner's bridge until a stop signal, or until the learner said
/// stop to every actor (then one more second to carry it).
///
/// # Errors
/// The run's services, or the zenoh session, could not be opened.
pub fn run(opts: &HomeOptions) -> Result<Arc<HomeCounters>, BridgeError> {
    if opts.count == 0 {
        return Err(BridgeError::Usage("--count must be at least 1 (the remote actors this run takes)".into()));
    }
    let space = RunSpace::for_run(&opts.run)?;
    let node = space.node("bridge-home")?;
    let spec = read_spec(&space, &node, opts.spec_timeout)?;
    let valid = spec.validate().map_err(|e| BridgeError::Spec(e.to_string()))?;
    let actors = valid.actors;
    if opts.first + opts.count > actors {
        return Err(BridgeError::Usage(format!(
            "remote actors {}..{} but the run has {actors} actor indices",
            opts.first,
            opts.first + opts.count
        )));
    }
    let tag = RunTag::new(&opts.run, spec.layout_hash);
    let keys = Keys::new(&opts.run);
    let session = opts.link.open()?;
    let counters = Arc::new(HomeCounters::default());
    let seats = Arc::new(Mutex::new(Seats::new(opts.first..opts.first + opts.count)));
    let rejoined = Arc::new(AtomicBool::new(false));

    let _queryable = {
        let (seats, rejoined, run) = (seats.clone(), rejoined.clone(), opts.run.clone());
        let spec_bytes = plain::bytes_of(std::slice::from_ref(&spec)).to_vec();
        session
            .declare_queryable(keys.join())
            .callback(move |query| {
                let answer = answer_join(query.payload().map(|p| p.to_bytes().into_owned()), &seats, &run, &spec_bytes);
                let sent = match answer {
                    Ok(reply) => {
                        rejoined.store(true, Ordering::SeqCst);
                        let json = serde_json::to_vec(&reply).unwrap_or_default();
                        query.reply(query.key_expr().clone(), json).wait()
                    }
                    Err(why) => {
                        tracing::warn!(%why, "refused a join");
                        query.reply_err(why.into_bytes()).wait()
                    }
                };
                if let Err(e) = sent {
                    tracing::warn!(error = %e, "could not answer a join");
                }
            })
            .wait()
            .map_err(|e| BridgeError::Zenoh(format!("declare {}: {e}", keys.join())))?
    };
    let watch = Arc::new(HostWatch { seats: seats.clone(), connected: rejoined.clone() });
    let _hosts = {
        let watch = watch.clone();
        session
            .liveliness()
            .declare_subscriber(keys.hosts())
            .callback(move |sample| {
                let host = sample.key_expr().as_str().rsplit('/').next().unwrap_or("?").to_string();
                watch.seen(&host, sample.kind() == zenoh::sample::SampleKind::Put);
            })
            .wait()
            .map_err(|e| BridgeError::Zenoh(format!("declare {}: {e}", keys.hosts())))?
    };
    tracing::info!(run = %opts.run, first = opts.first, count = opts.count, "learner's bridge ready");

    let up = {
        let (space, session, keys, counters) = (space.clone(), session.clone(), keys.clone(), counters.clone());
        let seats = seats.clone();
        // A batch is `batch` transitions of `stride` words each.
        let stride = protocol::stride_words(valid.obs_dim);
        let (first, count, batch) = (opts.first, opts.count, valid.batch * stride);
        std::thread::Builder::new()
            .name("bridge-up".into())
            .spawn(move || {
                link_to_learner(&space, &session, &keys, tag, (first, count, actors, batch, stride), &seats, &counters)
            })
            .map_err(|e| BridgeError::Usage(format!("cannot start a thread: {e}")))?
    };
    let down = learner_to_link(
        &space,
        &node,
        &session,
        &keys,
        tag,
        (opts.first, opts.count, actors),
        (&rejoined, opts.realtime),
        &counters,
    );
    signals::request();
    let up = up.join().unwrap_or_else(|_| Err(BridgeError::Usage("the link → learner thread panicked".into())));
    down?;
    up?;
    drop(session);
    Ok(counters)
}

fn answer_join(payload: Option<Vec<u8>>, seats: &Mutex<Seats>, run: &str, spec: &[u8]) -> Result<JoinReply, String> {
    let payload = payload.ok_or("a join without a request")?;
    let req: JoinRequest = serde_json::from_slice(&payload).map_err(|e| format!("a malformed join request: {e}"))?;
    if !crate::keys::valid_host(&req.host) {
        return Err(format!("host name '{}': use 1-64 characters of A-Z a-z 0-9 . _ -", req.host));
    }
    let range = seats.lock().map_err(|_| "the seats are poisoned")?.take(&req.host, req.actors)?;
    tracing::info!(host = %req.host, first = range.start, count = range.len(), "a remote host joined");
    Ok(JoinReply { run: run.to_string(), first: range.start, count: range.len(), spec: spec.to_vec() })
}

/// Wait for the learner's spec (it publishes it once every service exists).
fn read_spec(space: &RunSpace, node: &Node<ipc::Service>, timeout: Duration) -> Result<RunSpec, BridgeError> {
    let deadline = Instant::now() + timeout;
    let flow = space.open_spec(node, timeout)?;
    let sub = flow.samples.subscriber_builder().create().map_err(port("spec subscriber"))?;
    loop {
        if let Some(s) = sub.receive().map_err(port("receive the spec"))? {
            return Ok(*s.payload());
        }
        if Instant::now() >= deadline || signals::requested() {
            return Err(BridgeError::Spec(format!("the learner published no spec within {timeout:?}")));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

pub(crate) fn port<E: std::fmt::Debug>(what: &'static str) -> impl Fn(E) -> BridgeError {
    move |e| BridgeError::Port { what, reason: format!("{e:?}") }
}

/// Learner → link: weights, credit of the remote indices, control, status,
/// silence.
#[allow(clippy::too_many_arguments)]
fn learner_to_link(
    space: &RunSpace,
    node: &Node<ipc::Service>,
    session: &zenoh::Session,
    keys: &Keys,
    tag: RunTag,
    (first, count, actors): (usize, usize, usize),
    (rejoined, realtime): (&AtomicBool, Option<Realtime>),
    counters: &HomeCounters,
) -> Result<(), BridgeError> {
    let weights_flow = space.weights(node, actors)?;
    let weights = weights_flow.samples.subscriber_builder().create().map_err(port("weights subscriber"))?;
    let weights_event = weights_flow.published.listener_builder().create().map_err(port("weights listener"))?;
    let control =
        space.control(node, actors)?.samples.subscriber_builder().create().map_err(port("control subscriber"))?;
    let status = space.status(node)?.samples.subscriber_builder().create().map_err(port("status subscriber"))?;
    let silence = space.silence(node)?.samples.subscriber_builder().create().map_err(port("silence subscriber"))?;
    let mut credit_subs = Vec::with_capacity(count);
    let mut listeners = Vec::with_capacity(count);
    for i in first..first + count {
        let flow = space.credit(node, i)?;
        credit_subs.push(flow.samples.subscriber_builder().create().map_err(port("credit subscriber"))?);
        listeners.push(flow.wakeup.listener_builder().create().map_err(port("credit listener"))?);
    }
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(port("waitset"))?;
    let _guards = listeners
        .iter()
        .chain(std::iter::once(&weights_event))
        .map(|l| waitset.attach_notification(l))
        .collect::<Result<Vec<_>, _>>()
        .map_err(port("attach a listener"))?;

    let declare = |key: String, cc: CongestionControl| {
        session
            .declare_publisher(key.clone())
            .congestion_control(cc)
            .express(true)
            .wait()
            .map_err(|e| BridgeError::Zenoh(format!("declare publisher {key}: {e}")))
    };
    // Latest values may be dropped on a congested link (a newer one follows);
    // credit and control may not.
    let weights_pub = declare(keys.down("weights"), CongestionControl::Drop)?;
    let status_pub = declare(keys.down("status"), CongestionControl::Drop)?;
    let silence_pub = declare(keys.down("silence"), CongestionControl::Drop)?;
    let control_pub = declare(keys.down("control"), CongestionControl::Block)?;
    let credit_pubs = (first..first + count)
        .map(|i| declare(keys.credit(i), CongestionControl::Block))
        .collect::<Result<Vec<_>, _>>()?;

    let put = |p: &zenoh::pubsub::Publisher<'_>, bytes: ZBytes| {
        p.put(bytes).wait().map_err(|e| BridgeError::Zenoh(format!("put on {}: {e}", p.key_expr())))
    };
    let mut last_weights: Option<(u64, ZBytes)> = None;
    let mut last_credit: Vec<Option<ZBytes>> = vec![None; count];
    let mut last_control: Option<ZBytes> = None;
    let mut resend_at = Instant::now() + RESEND;
    let mut weights_sent_at = Instant::now();
    let mut stop_at: Option<Instant> = None;
    // zenoh starts its transmit thread with the first link: raised again at every resend.
    let mut raised = realtime.map(|rt| rt.keep(Pool::Transmit));
    loop {
        if signals::requested() || stop_at.is_some_and(|t| Instant::now() >= t) {
            return Ok(());
        }
        // Woken by new weights, a grant (or a stop) for a remote index, or after WAIT.
        let _ = waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, WAIT);
        for l in listeners.iter().chain(std::iter::once(&weights_event)) {
            let _ = l.try_wait(|_| {});
        }
        for (k, sub) in credit_subs.iter().enumerate() {
            let mut latest: Option<Credit> = None;
            while let Some(s) = sub.receive().map_err(port("receive credit"))? {
                latest = Some(*s.payload());
            }
            if let Some(c) = latest {
                let bytes =
                    ZBytes::from(frame::encode(Kind::Credit, (first + k) as u16, tag, &[plain::bytes_of(&[c])]));
                put(&credit_pubs[k], bytes.clone())?;
                last_credit[k] = Some(bytes);
            }
        }
        while let Some(s) = control.receive().map_err(port("receive control"))? {
            let c: Control = *s.payload();
            let bytes = ZBytes::from(frame::encode(Kind::Control, c.actor, tag, &[plain::bytes_of(&[c])]));
            put(&control_pub, bytes.clone())?;
            last_control = Some(bytes);
            if c.command == protocol::control::STOP && c.actor == protocol::control::EVERY_ACTOR && stop_at.is_none() {
                tracing::info!("the learner stopped the run; carrying the stop to the remote hosts");
                stop_at = Some(Instant::now() + Duration::from_secs(1));
            }
        }
        // Only the newest weights matter; each goes out once, to every host.
        let mut newest = None;
        while let Some(s) = weights.receive().map_err(port("receive weights"))? {
            let h: WeightsHeader = *s.user_header();
            if last_weights.as_ref().is_none_or(|(seq, _)| h.sequence > *seq) {
                let bytes =
                    frame::encode(Kind::Weights, 0, tag, &[plain::bytes_of(&[h]), plain::bytes_of(s.payload())]);
                newest = Some((h.sequence, ZBytes::from(bytes)));
            }
        }
        if let Some((seq, bytes)) = newest {
            put(&weights_pub, bytes.clone())?;
            counters.weights.fetch_add(1, Ordering::Relaxed);
            last_weights = Some((seq, bytes));
            weights_sent_at = Instant::now();
        }
        let mut latest_status: Option<Status> = None;
        while let Some(s) = status.receive().map_err(port("receive status"))? {
            latest_status = Some(*s.payload());
        }
        if let Some(st) = latest_status {
            put(&status_pub, ZBytes::from(frame::encode(Kind::Status, 0, tag, &[plain::bytes_of(&[st])])))?;
        }
        let mut latest_silence = None;
        while let Some(s) = silence.receive().map_err(port("receive silence"))? {
            latest_silence = Some(s);
        }
        if let Some(s) = latest_silence {
            put(&silence_pub, ZBytes::from(frame::encode(Kind::Silence, 0, tag, &[plain::bytes_of(s.payload())])))?;
        }
        let joined = rejoined.swap(false, Ordering::SeqCst);
        if joined || Instant::now() >= resend_at {
            resend_at = Instant::now() + RESEND;
            raised.iter_mut().for_each(Raised::again);
            for (k, c) in last_credit.iter().enumerate() {
                if let Some(bytes) = c {
                    put(&credit_pubs[k], bytes.clone())?;
                }
            }
            if let Some(c) = &last_control {
                put(&control_pub, c.clone())?;
            }
            if (joined || weights_sent_at.elapsed() >= RESEND)
                && let Some((_, w)) = &last_weights
            {
                put(&weights_pub, w.clone())?;
                weights_sent_at = Instant::now();
            }
            // iceoryx2 hands history to a late subscriber on the next update.
            let _ = weights.update_connections();
        }
    }
}

/// Link → learner: remote transitions onto `transitions/I`, episodes onto `episodes`.
fn link_to_learner(
    space: &RunSpace,
    session: &zenoh::Session,
    keys: &Keys,
    tag: RunTag,
    (first, count, actors, batch_words, stride): (usize, usize, usize, usize, usize),
    seats: &Mutex<Seats>,
    counters: &HomeCounters,
) -> Result<(), BridgeError> {
    let mut silence = Silence::new(first, count);
    let node = space.node("bridge-home-up")?;
    let mut publishers = Vec::with_capacity(count);
    let mut wakeup = None;
    for i in first..first + count {
        let flow = space.transitions(&node, i, actors)?;
        publishers.push(
            flow.samples
                .publisher_builder()
                .initial_max_slice_len(batch_words)
                .allocation_strategy(AllocationStrategy::PowerOfTwo)
                .create()
                .map_err(port("transitions publisher"))?,
        );
        if wakeup.is_none() {
            wakeup = Some(flow.wakeup.notifier_builder().create().map_err(port("transitions notifier"))?);
        }
    }
    let episodes =
        space.episodes(&node, actors)?.samples.publisher_builder().create().map_err(port("episodes publisher"))?;
    let acks = (first..first + count)
        .map(|i| {
            session
                .declare_publisher(keys.ack(i))
                .congestion_control(CongestionControl::Block)
                .express(true)
                .wait()
                .map_err(|e| BridgeError::Zenoh(format!("declare publisher {}: {e}", keys.ack(i))))
        })
        .collect::<Result<Vec<_>, _>>()?;
    // Per remote index: the sending bridge's epoch and the next batch expected from it.
    let mut expected: Vec<Option<Sequenced>> = vec![None; count];
    let sub = session
        .declare_subscriber(keys.up_all())
        .wait()
        .map_err(|e| BridgeError::Zenoh(format!("declare subscriber {}: {e}", keys.up_all())))?;
    let mut refusals = Refusals::default();
    while !signals::requested() {
        silence.check(seats);
        let sample = match sub.recv_timeout(Duration::from_millis(100)) {
            Ok(Some(s)) => s,
            Ok(None) => continue,
            Err(e) => return Err(BridgeError::Zenoh(format!("the link's subscriber ended: {e}"))),
        };
        let bytes = sample.payload().to_bytes();
        let f = match frame::decode(&bytes, tag) {
            Ok(f) => f,
            Err(e) => {
                refusals.note(&e.to_string(), counters);
                continue;
            }
        };
        match f.kind {
            Kind::Transitions => {
                let i = usize::from(f.index);
                let Some(k) = i.checked_sub(first).filter(|k| *k < count) else {
                    refusals.note(&format!("transitions for actor {i}, not a remote index"), counters);
                    continue;
                };
                let Some((at, batch)) = Sequenced::split(f.body) else {
                    refusals.note("a transitions frame without its sequence number", counters);
                    continue;
                };
                silence.heard(k);
                let next = match expected[k] {
                    // A copy of a batch already published (sent again after a reconnect).
                    Some(e) if e.epoch == at.epoch && at.seq < e.seq => None,
                    // One was lost with a dropped link: wait for it (the
                    // remote bridge sends every unacknowledged batch again, in order).
                    Some(e) if e.epoch == at.epoch && at.seq > e.seq => {
                        tracing::debug!(
                            actor = i,
                            missing = at.seq - e.seq,
                            "a batch out of order; waiting for the missing one"
                        );
                        None
                    }
                    // The first batch of a (re)started remote bridge, or the next one.
                    _ => Some(at.seq + 1),
                };
                let ack = |next: u64| {
                    let bytes = frame::encode(
                        Kind::Ack,
                        i as u16,
                        tag,
                        &[&Sequenced { epoch: at.epoch, seq: next }.to_bytes()],
                    );
                    acks[k].put(bytes).wait().map_err(|e| BridgeError::Zenoh(format!("put an ack: {e}")))
                };
                let Some(next) = next else {
                    ack(expected[k].map_or(0, |e| e.seq))?;
                    continue;
                };
                // A frame holds one or more of the actor's batches: each is
                // published as the actor's own would be, `batch_words` at most.
                let n = plain::count::<protocol::TransitionWord>(batch).filter(|n| *n > 0 && n % stride.max(1) == 0);
                if n.is_some() {
                    for chunk in batch.chunks(batch_words.max(1) * size_of::<protocol::TransitionWord>()) {
                        publish_raw(&publishers[k], chunk)?;
                    }
                }
                expected[k] = Some(Sequenced { epoch: at.epoch, seq: next });
                ack(next)?;
                let Some(n) = n else {
                    refusals.note("a transitions frame that is not a whole number of transitions", counters);
                    continue;
                };
                if let Some(w) = &wakeup {
                    w.notify().map_err(port("notify the learner"))?;
                }
                // n counts words; a transition is `stride` of them.
                counters.transitions.fetch_add((n / stride.max(1)) as u64, Ordering::Relaxed);
                counters.batches.fetch_add(1, Ordering::Relaxed);
            }
            Kind::Episodes => {
                let Some(n) = plain::count::<EpisodeResult>(f.body) else {
                    refusals.note("an episodes frame that is not a whole number of episodes", counters);
                    continue;
                };
                for bytes in f.body.chunks_exact(std::mem::size_of::<EpisodeResult>()).take(n) {
                    if let Some(e) = plain::read::<EpisodeResult>(bytes) {
                        // Nobody may be watching (a quiet launcher): not an error.
                        let _ = episodes.send_copy(e);
                    }
                }
                counters.episodes.fetch_add(n as u64, Ordering::Relaxed);
            }
            other => refusals.note(&format!("a {other:?} frame from a remote host"), counters),
        }
    }
    Ok(())
}

/// Publish a batch received as bytes on an iceoryx2 slice publisher, as the
/// actor would have; `None` if the bytes are not a whole number of `T`.
///
/// # Errors
/// iceoryx2 could not loan or send.
pub fn publish_raw<T: Plain + std::fmt::Debug + ZeroCopySend>(
    publisher: &iceoryx2::port::publisher::Publisher<ipc::Service, [T], ()>,
    body: &[u8],
) -> Result<Option<usize>, BridgeError> {
    let Some(n) = plain::count::<T>(body).filter(|n| *n > 0) else { return Ok(None) };
    let mut sample = publisher.loan_slice_uninit(n).map_err(port("loan a transitions sample"))?;
    plain::fill(sample.payload_mut(), body);
    // SAFETY: fill initialised all n elements.
    let sample = unsafe { sample.assume_init() };
    sample.send().map_err(port("send transitions"))?;
    Ok(Some(n))
}

/// How long a remote host may send nothing before it is reported gone. Its
/// actors always have some credit while the learner trains, so a host that
/// delivers no transitions this long has died, or its link is cut (zenoh may
/// take much longer to notice: closing a link whose packets are dropped
/// waits for TCP to give up).
pub const GONE_AFTER: Duration = Duration::from_secs(10);

/// Which remote hosts are connected (their liveliness tokens): logged, and a
/// (re)connection makes the learner → link loop send the latest values again.
struct HostWatch {
    seats: Arc<Mutex<Seats>>,
    /// Set when a host's token appears (it connected, or reconnected after
    /// a cut): the learner → link loop then sends every latest value again,
    /// the weights too, which it otherwise sends once.
    connected: Arc<AtomicBool>,
}

impl HostWatch {
    fn seen(&self, host: &str, connected: bool) {
        let range = self.seats.lock().map(|s| s.of(host)).unwrap_or(None);
        let range = range.map_or_else(|| "no actors".to_string(), |r| format!("actors {}..{}", r.start, r.end));
        if connected {
            self.connected.store(true, Ordering::SeqCst);
            tracing::info!(%host, %range, "remote host connected");
        } else {
            tracing::info!(%host, %range, "remote host's link closed; waiting for it to reconnect");
        }
    }
}

/// When each remote host was last heard from (a transitions frame of one of
/// its actors), and whether its silence was reported: a host silent for
/// [`GONE_AFTER`] is reported gone once, with its actor indices, and
/// reported back when it delivers again. The index → host map is refreshed
/// from the seats once a second, so a frame costs no lock.
struct Silence {
    first: usize,
    /// Per remote index: its host's position in `hosts`.
    host_of: Vec<Option<usize>>,
    /// Per host: name, actor indices, last heard, whether reported gone.
    hosts: Vec<(String, std::ops::Range<usize>, Option<Instant>, bool)>,
    refreshed: Instant,
}

impl Silence {
    fn new(first: usize, count: usize) -> Silence {
        Silence { first, host_of: vec![None; count], hosts: Vec::new(), refreshed: Instant::now() - RESEND * 10 }
    }

    /// Actor `k` (remote index `first + k`) delivered.
    fn heard(&mut self, k: usize) {
        let Some(Some(h)) = self.host_of.get(k) else { return };
        let (host, range, last, gone) = &mut self.hosts[*h];
        if *gone {
            let silent = last.map_or(0.0, |t| t.elapsed().as_secs_f64());
            tracing::warn!(%host, range = %format!("actors {}..{}", range.start, range.end), silent_s = format!("{silent:.1}"), "remote host back");
            *gone = false;
        }
        *last = Some(Instant::now());
    }

    /// Refresh the map from `seats` (once a second) and report hosts silent
    /// for [`GONE_AFTER`].
    fn check(&mut self, seats: &Mutex<Seats>) {
        if self.refreshed.elapsed() >= Duration::from_secs(1) {
            self.refreshed = Instant::now();
            if let Ok(seats) = seats.lock() {
                for (name, range) in seats.hosts() {
                    if !self.hosts.iter().any(|(h, ..)| h == name) {
                        self.hosts.push((name.to_string(), range.clone(), None, false));
                    }
                }
            }
            for (h, (_, range, ..)) in self.hosts.iter().enumerate() {
                for i in range.clone() {
                    if let Some(slot) = i.checked_sub(self.first).and_then(|k| self.host_of.get_mut(k)) {
                        *slot = Some(h);
                    }
                }
            }
        }
        for (host, range, last, gone) in &mut self.hosts {
            if !*gone && last.is_some_and(|t| t.elapsed() >= GONE_AFTER) {
                *gone = true;
                tracing::warn!(
                    %host, range = %format!("actors {}..{}", range.start, range.end),
                    "remote host gone: nothing from its actors for {GONE_AFTER:?} (its bridge died, or the link is cut); the run goes on without them"
                );
            }
        }
    }
}

/// Refused frames: counted, the first of each reason logged (then every 1000th).
#[derive(Default)]
pub(crate) struct Refusals {
    seen: std::collections::HashMap<String, u64>,
}

impl Refusals {
    pub(crate) fn note(&mut self, why: &str, counters: &HomeCounters) {
        counters.refused.fetch_add(1, Ordering::Relaxed);
        self.note_only(why);
    }

    pub(crate) fn note_only(&mut self, why: &str) {
        let n = self.seen.entry(why.to_string()).or_insert(0);
        *n += 1;
        if *n == 1 || n.is_multiple_of(1000) {
            tracing::warn!(times = *n, "refused a frame: {why}");
        }
    }
}
