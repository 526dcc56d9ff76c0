//! A started child of a run: its process (in a group of its own, killed
//! when dropped), its stderr forwarded line by line as `[name] line` with
//! the last lines kept for a failure report, and how it is signalled,
//! waited on and drained. The policy of what to do with children (restart,
//! stop, report) is [`super`]'s.

use super::{Child, Sink};
use std::collections::VecDeque;
use std::future::Future;
use std::io;
use std::process::{ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::task::Poll;
use tokio::io::{AsyncBufReadExt, AsyncRead, BufReader};
use tokio::task::JoinHandle;
use tokio::time::Instant;

/// How many lines of each child's stderr are kept for a failure report.
pub(super) const TAIL_LINES: usize = 20;

/// The last [`TAIL_LINES`] lines of a child's stderr.
#[derive(Clone, Default)]
struct Tail(Arc<Mutex<VecDeque<String>>>);

impl Tail {
    fn push(&self, line: String) {
        let mut lines = self.0.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        if lines.len() == TAIL_LINES {
            lines.pop_front();
        }
        lines.push_back(line);
    }

    fn lines(&self) -> Vec<String> {
        self.0.lock().unwrap_or_else(|poisoned| poisoned.into_inner()).iter().cloned().collect()
    }
}

/// Copies `stderr` to `sink` line by line as `[name] line`, keeping the tail.
async fn forward(stderr: impl AsyncRead + Unpin, name: String, tail: Tail, sink: Sink) {
    let mut reader = BufReader::new(stderr);
    let mut buf = Vec::new();
    loop {
        buf.clear();
        match reader.read_until(b'\n', &mut buf).await {
            Ok(0) => break,
            Ok(_) => {
                let end = buf.strip_suffix(b"\n").unwrap_or(&buf);
                let end = end.strip_suffix(b"\r").unwrap_or(end);
                let line = String::from_utf8_lossy(end).into_owned();
                sink(&format!("[{name}] {line}"));
                tail.push(line);
            }
            Err(e) => {
                sink(&format!("launcher: cannot read the stderr of {name}: {e}"));
                break;
            }
        }
    }
}

enum State {
    Running,
    Exited(ExitStatus),
    /// Waiting for it failed; nothing more can be learnt about it.
    Lost,
}

/// A started child and what is known about it.
pub(super) struct Running {
    pub(super) name: String,
    pub(super) process: tokio::process::Child,
    tail: Tail,
    forwarder: Option<JoinHandle<()>>,
    state: State,
    /// The launcher sent it SIGKILL (it outlived its grace after SIGTERM,
    /// or hung).
    pub(super) killed: bool,
    /// When it was started.
    pub(super) started: Instant,
}

impl Running {
    /// Starts `child`, which ends with the launcher ([`crate::orphans`]:
    /// every child is started from the supervisor's one runtime thread,
    /// which lives as long as the run).
    pub(super) fn spawn(child: &Child, sink: &Sink) -> anyhow::Result<Self> {
        let mut command = tokio::process::Command::new(&child.program);
        command
            .args(&child.args)
            .stdin(Stdio::null())
            .stdout(Stdio::inherit())
            .stderr(Stdio::piped())
            .process_group(0)
            .kill_on_drop(true);
        crate::orphans::end_with_this_thread(command.as_std_mut());
        let mut process = command
            .spawn()
            .map_err(|e| anyhow::anyhow!("cannot start {} ({}): {e}", child.name, child.program.display()))?;
        let tail = Tail::default();
        let forwarder = process
            .stderr
            .take()
            .map(|stderr| tokio::spawn(forward(stderr, child.name.clone(), tail.clone(), sink.clone())));
        let started = Instant::now();
        Ok(Self { name: child.name.clone(), process, tail, forwarder, state: State::Running, killed: false, started })
    }

    pub(super) fn is_running(&self) -> bool {
        matches!(self.state, State::Running)
    }

    pub(super) fn status(&self) -> Option<ExitStatus> {
        match self.state {
            State::Exited(status) => Some(status),
            State::Running | State::Lost => None,
        }
    }

    pub(super) fn record(&mut self, waited: io::Result<ExitStatus>, sink: &Sink) {
        self.state = match waited {
            Ok(status) => State::Exited(status),
            Err(e) => {
                sink(&format!("launcher: cannot wait for {}: {e}", self.name));
                State::Lost
            }
        };
    }

    /// Sends `sig` to the child's process group (falling back to the child
    /// alone) while the child has not been reaped, so the pid is still ours.
    pub(super) fn signal(&self, sig: libc::c_int, sink: &Sink) {
        self.send(sig, true, sink);
    }

    /// Sends `sig` to the child alone, not to what it started (a request to
    /// it, such as [`Child::where_signal`](super::Child::where_signal)).
    pub(super) fn signal_alone(&self, sig: libc::c_int, sink: &Sink) {
        self.send(sig, false, sink);
    }

    fn send(&self, sig: libc::c_int, group: bool, sink: &Sink) {
        let Some(pid) = self.process.id().and_then(|pid| libc::pid_t::try_from(pid).ok()) else {
            return;
        };
        let target = if group { -pid } else { pid };
        // SAFETY: kill(2) takes plain integers and touches no memory of ours.
        let mut result = unsafe { libc::kill(target, sig) };
        if group && result != 0 && io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH) {
            // SAFETY: as above.
            result = unsafe { libc::kill(pid, sig) };
        }
        if result != 0 {
            let e = io::Error::last_os_error();
            if e.raw_os_error() != Some(libc::ESRCH) {
                sink(&format!("launcher: cannot signal {}: {e}", self.name));
            }
        }
    }

    /// `launcher: <what> <name> exited with <status>; last lines of its
    /// stderr:` followed by the tail, one indented line each.
    pub(super) fn failure_report(&self, what: &str, status: &ExitStatus) -> String {
        let name = &self.name;
        let mut text = format!("launcher: {what} {name} exited with {status}; last lines of its stderr:");
        let tail = self.tail.lines();
        if tail.is_empty() {
            text.push_str("\n    (nothing)");
        }
        for line in &tail {
            text.push_str("\n    ");
            text.push_str(line);
        }
        text
    }

    /// Waits, up to `deadline`, for the child's stderr to reach its end.
    pub(super) async fn drain(&mut self, deadline: Instant) {
        if let Some(forwarder) = self.forwarder.take() {
            // On timeout the forwarder keeps running detached; a join error
            // could only be a panic in it, already printed by the runtime.
            let _ = tokio::time::timeout_at(deadline, forwarder).await;
        }
    }
}

/// Resolves when the first still-running child in `children` exits, with its
/// index; never if none is running.
pub(super) async fn first_exit(children: &mut [Running]) -> (usize, io::Result<ExitStatus>) {
    let mut waits: Vec<_> = children
        .iter_mut()
        .enumerate()
        .filter(|(_, child)| child.is_running())
        .map(|(i, child)| Box::pin(async move { (i, child.process.wait().await) }))
        .collect();
    std::future::poll_fn(|cx| {
        for wait in &mut waits {
            if let Poll::Ready(exited) = wait.as_mut().poll(cx) {
                return Poll::Ready(exited);
            }
        }
        Poll::Pending
    })
    .await
}

/// Reaps every child in `children`, recording each status as it comes (so a
/// cancelled call loses nothing).
pub(super) async fn wait_all(children: &mut [Running], sink: &Sink) {
    for child in children.iter_mut().filter(|child| child.is_running()) {
        let waited = child.process.wait().await;
        child.record(waited, sink);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tail_keeps_the_last_lines_in_order() {
        let tail = Tail::default();
        for i in 0..25 {
            tail.push(format!("line {i}"));
        }
        let expected: Vec<String> = (5..25).map(|i| format!("line {i}")).collect();
        assert_eq!(tail.lines(), expected);
    }

    #[test]
    fn forwarding_prefixes_each_line_and_keeps_the_tail() {
        let runtime = tokio::runtime::Builder::new_current_thread().build().unwrap();
        let seen = Arc::new(Mutex::new(Vec::new()));
        let kept = seen.clone();
        let sink: Sink = Arc::new(move |text: &str| kept.lock().unwrap().push(text.to_string()));
        let tail = Tail::default();
        let input: &[u8] = b"first\r\nsecond \xff\nno newline";
        runtime.block_on(forward(input, "a1".into(), tail.clone(), sink));
        assert_eq!(*seen.lock().unwrap(), ["[a1] first", "[a1] second \u{fffd}", "[a1] no newline"]);
        assert_eq!(tail.lines(), ["first", "second \u{fffd}", "no newline"]);
    }
}
