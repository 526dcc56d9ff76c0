//! Where a run's iceoryx2 state lives, and removing it.
//!
//! Every run gets its own iceoryx2 configuration: the file prefix
//! `rl_<run>_` for its shared-memory segments in `/dev/shm`, and its own root
//! directory for service and node files. Two runs on one machine (or two
//! tests) therefore never see each other, and when a run ends — normally or
//! after a crash — [`RunSpace::remove_leftovers`] deletes whatever its
//! processes left.
//!
//! Who creates what: the learner creates every service of its run at start,
//! with the limits its `actors` need (each method below documents them), and
//! publishes the [`RunSpec`] last; an actor waits for the spec
//! ([`RunSpace::open_spec`], which only opens) and then opens the other
//! services with the same settings, so it never creates one with other
//! limits. The methods open or create, so a learner restarted after a crash
//! opens what its actors kept alive.
//!
//! ```
//! let space = protocol::ipc::RunSpace::for_run("doc-example").unwrap();
//! let node = space.node("example").unwrap();
//! drop(node);
//! space.remove_leftovers();
//! ```

use crate::services::{InvalidRunId, Services};
use crate::{Control, Credit, EpisodeResult, RunSpec, Silence, Status, TransitionWord, WeightsHeader};
use iceoryx2::node::{NodeCreationFailure, NodeView};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventPortFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use std::path::PathBuf;

/// Why the run's iceoryx2 state could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// The run id is not usable in names.
    #[error(transparent)]
    RunId(#[from] InvalidRunId),
    /// iceoryx2 refused a name or path.
    #[error("iceoryx2 rejected {what} '{value}'")]
    Name {
        /// Which setting.
        what: &'static str,
        /// Its value.
        value: String,
    },
    /// The root directory could not be created.
    #[error("cannot create {path}: {reason}")]
    Root {
        /// The directory.
        path: String,
        /// The I/O error.
        reason: String,
    },
    /// iceoryx2 could not create the node.
    #[error("cannot create iceoryx2 node '{name}': {reason:?}")]
    Node {
        /// The node's name.
        name: String,
        /// iceoryx2's reason.
        reason: NodeCreationFailure,
    },
    /// No learner created the run's spec in time.
    #[error(
        "no learner for this run: {service} did not appear within {waited:?} ({reason}); is `learner --run` running with the same run id and TMPDIR?"
    )]
    NoLearner {
        /// The spec's service name (it names the run).
        service: String,
        /// How long the actor waited.
        waited: std::time::Duration,
        /// iceoryx2's last reason.
        reason: String,
    },
    /// iceoryx2 refused to open a service or port, or to send or receive.
    #[error("{what}: {reason}")]
    Port {
        /// What was being done.
        what: &'static str,
        /// iceoryx2's reason.
        reason: String,
    },
}

impl IpcError {
    /// Wrap an iceoryx2 error from `what`.
    pub fn port(what: &'static str) -> impl FnOnce(&dyn std::fmt::Debug) -> IpcError {
        move |e| IpcError::Port { what, reason: format!("{e:?}") }
    }
}

/// The transitions flow of one actor: its `[TransitionWord]` batches to the
/// learner (a service per actor, `rl/<run>/transitions/<i>`, so the learner
/// can take from every actor in turn), and the event that wakes the learner,
/// shared by every actor (`rl/<run>/transitions`).
pub struct TransitionFlow {
    /// The actor's publish-subscribe service.
    pub samples: PortFactory<ipc::Service, [TransitionWord], ()>,
    /// The event service every actor notifies.
    pub wakeup: EventPortFactory<ipc::Service>,
}

/// Batches the learner's subscriber holds per actor before the actor has to
/// wait.
pub const TRANSITION_QUEUE: usize = 64;

impl RunSpace {
    /// Open (or create) the transitions flow of actor `actor` in a run of
    /// `actors` actors. Delivery is lossless: a full queue makes the actor wait.
    ///
    /// # Errors
    /// iceoryx2 refused the service (e.g. one with other settings exists).
    pub fn transitions(
        &self,
        node: &Node<ipc::Service>,
        actor: usize,
        actors: usize,
    ) -> Result<TransitionFlow, IpcError> {
        let samples_name = service_name(&format!("{}/{actor}", self.services.transitions))?;
        let samples = open_with_retry("transitions service", || {
            node.service_builder(&samples_name)
                .publish_subscribe::<[TransitionWord]>()
                .max_publishers(2)
                .max_subscribers(2)
                .max_nodes(4)
                .subscriber_max_buffer_size(TRANSITION_QUEUE)
                .enable_safe_overflow(false)
                .open_or_create()
        })?;
        let wakeup_name = service_name(&self.services.transitions)?;
        let wakeup = open_with_retry("transitions event", || {
            node.service_builder(&wakeup_name)
                .event()
                .max_notifiers(actors + 1)
                .max_listeners(2)
                .max_nodes(actors + 4)
                .open_or_create()
        })?;
        Ok(TransitionFlow { samples, wakeup })
    }
}

/// The weights flow: `[f32]` parameter buffers with a [`WeightsHeader`],
/// from the learner to every actor. The service keeps the latest sample, so
/// an actor that joins late gets it, and a slow actor skips stale versions.
pub struct WeightsFlow {
    /// The publish-subscribe service.
    pub samples: PortFactory<ipc::Service, [f32], WeightsHeader>,
    /// The event a publisher notifies after each set, so a process that
    /// forwards them (the learner's bridge) sleeps until there is one
    /// rather than polling. Actors take weights between steps and do not
    /// listen.
    pub published: EventPortFactory<ipc::Service>,
}

impl RunSpace {
    /// Open (or create) the run's weights flow for up to `actors` actors.
    ///
    /// # Errors
    /// iceoryx2 refused the service (e.g. one with other settings exists).
    pub fn weights(&self, node: &Node<ipc::Service>, actors: usize) -> Result<WeightsFlow, IpcError> {
        let samples_name = service_name(&self.services.weights)?;
        let samples = open_with_retry("weights service", || {
            node.service_builder(&samples_name)
                .publish_subscribe::<[f32]>()
                .user_header::<WeightsHeader>()
                .history_size(1)
                .subscriber_max_buffer_size(1)
                .enable_safe_overflow(true)
                .max_publishers(2)
                .max_subscribers(actors + 2)
                .max_nodes(actors + 4)
                .open_or_create()
        })?;
        let published = open_with_retry("weights event", || {
            node.service_builder(&samples_name)
                .event()
                .max_notifiers(2)
                .max_listeners(2)
                .max_nodes(actors + 4)
                .open_or_create()
        })?;
        Ok(WeightsFlow { samples, published })
    }
}

/// The episodes flow: every finished episode, from the actors to the learner.
pub struct EpisodeFlow {
    /// The publish-subscribe service (lossless, queue of [`EPISODE_QUEUE`]).
    pub samples: PortFactory<ipc::Service, EpisodeResult, ()>,
}

/// Episode results the learner's subscriber holds before an actor waits.
pub const EPISODE_QUEUE: usize = 4096;

/// The control flow: commands to the actors. The last command is kept, so an
/// actor that starts after a stop still sees it.
pub struct ControlFlow {
    /// The publish-subscribe service.
    pub samples: PortFactory<ipc::Service, Control, ()>,
}

impl RunSpace {
    /// Open (or create) the run's episodes flow for up to `actors` actors.
    ///
    /// # Errors
    /// iceoryx2 refused the service.
    pub fn episodes(&self, node: &Node<ipc::Service>, actors: usize) -> Result<EpisodeFlow, IpcError> {
        let samples_name = service_name(&self.services.episodes)?;
        let samples = open_with_retry("episodes service", || {
            node.service_builder(&samples_name)
                .publish_subscribe::<EpisodeResult>()
                .max_publishers(actors + 1)
                .max_subscribers(2)
                .max_nodes(actors + 4)
                .subscriber_max_buffer_size(EPISODE_QUEUE)
                .enable_safe_overflow(false)
                .open_or_create()
        })?;
        Ok(EpisodeFlow { samples })
    }

    /// Open (or create) the run's control flow for up to `actors` actors.
    ///
    /// # Errors
    /// iceoryx2 refused the service.
    pub fn control(&self, node: &Node<ipc::Service>, actors: usize) -> Result<ControlFlow, IpcError> {
        let name = service_name(&self.services.control)?;
        let samples = latest_kept(
            node,
            &name,
            "control service",
            Latest { buffer: 8, subscribers: actors + 2, nodes: actors + 4 },
        )?;
        Ok(ControlFlow { samples })
    }
}

/// The credit flow of one actor: the learner's [`Credit`] grants
/// (`rl/<run>/credit/<i>`, the latest kept), and the event of the same name
/// that wakes the actor when there is a new grant, new weights it must act
/// with, or a stop.
pub struct CreditFlow {
    /// The publish-subscribe service.
    pub samples: PortFactory<ipc::Service, Credit, ()>,
    /// The actor's wake-up event.
    pub wakeup: EventPortFactory<ipc::Service>,
}

/// The status flow: the learner's [`Status`] (the latest kept).
pub struct StatusFlow {
    /// The publish-subscribe service.
    pub samples: PortFactory<ipc::Service, Status, ()>,
}

impl RunSpace {
    /// Open (or create) actor `actor`'s credit flow.
    ///
    /// # Errors
    /// iceoryx2 refused the service.
    pub fn credit(&self, node: &Node<ipc::Service>, actor: usize) -> Result<CreditFlow, IpcError> {
        let name = service_name(&format!("{}/{actor}", self.services.credit))?;
        let samples = latest_kept(node, &name, "credit service", Latest { buffer: 1, subscribers: 2, nodes: 4 })?;
        let wakeup = open_with_retry("credit event", || {
            node.service_builder(&name).event().max_notifiers(2).max_listeners(2).max_nodes(4).open_or_create()
        })?;
        Ok(CreditFlow { samples, wakeup })
    }

    /// Open (or create) the run's status flow.
    ///
    /// # Errors
    /// iceoryx2 refused the service.
    pub fn status(&self, node: &Node<ipc::Service>) -> Result<StatusFlow, IpcError> {
        let name = service_name(&self.services.status)?;
        let samples = latest_kept(node, &name, "status service", Latest { buffer: 1, subscribers: 4, nodes: 8 })?;
        Ok(StatusFlow { samples })
    }
}

/// The silence flow: how long the learner has been waiting on each actor
/// (`rl/<run>/silence`, `[Silence]`, the latest kept), for the launcher's
/// watch on hung actors.
pub struct SilenceFlow {
    /// The publish-subscribe service.
    pub samples: PortFactory<ipc::Service, [Silence], ()>,
}

impl RunSpace {
    /// Open (or create) the run's silence flow: history 1, buffer 1, safe
    /// overflow, 2 publishers, 4 subscribers, 8 nodes (as the status flow).
    ///
    /// # Errors
    /// iceoryx2 refused the service.
    pub fn silence(&self, node: &Node<ipc::Service>) -> Result<SilenceFlow, IpcError> {
        let name = service_name(&self.services.silence)?;
        let samples = open_with_retry("silence service", || {
            node.service_builder(&name)
                .publish_subscribe::<[Silence]>()
                .history_size(1)
                .subscriber_max_buffer_size(1)
                .enable_safe_overflow(true)
                .max_publishers(2)
                .max_subscribers(4)
                .max_nodes(8)
                .open_or_create()
        })?;
        Ok(SilenceFlow { samples })
    }
}

/// The spec flow: the learner's [`RunSpec`] (`rl/<run>/spec`, the latest
/// kept), published once at start.
pub struct SpecFlow {
    /// The publish-subscribe service.
    pub samples: PortFactory<ipc::Service, RunSpec, ()>,
}

impl RunSpace {
    /// Open (or create) the run's spec flow for up to `actors` actors (the
    /// learner's side): history 1, buffer 1, safe overflow, 2 publishers,
    /// `actors + 4` subscribers, `actors + 6` nodes (room for watchers).
    ///
    /// # Errors
    /// iceoryx2 refused the service.
    pub fn spec(&self, node: &Node<ipc::Service>, actors: usize) -> Result<SpecFlow, IpcError> {
        let name = service_name(&self.services.spec)?;
        let samples =
            latest_kept(node, &name, "spec service", Latest { buffer: 1, subscribers: actors + 4, nodes: actors + 6 })?;
        Ok(SpecFlow { samples })
    }

    /// Open the run's spec flow, never creating it (an actor's side): retry
    /// until the learner has created it or `timeout` has passed.
    ///
    /// # Errors
    /// [`IpcError::NoLearner`] when the service did not appear in time.
    pub fn open_spec(&self, node: &Node<ipc::Service>, timeout: std::time::Duration) -> Result<SpecFlow, IpcError> {
        let name = service_name(&self.services.spec)?;
        let deadline = std::time::Instant::now() + timeout;
        loop {
            match node.service_builder(&name).publish_subscribe::<RunSpec>().open() {
                Ok(samples) => return Ok(SpecFlow { samples }),
                Err(e) if std::time::Instant::now() >= deadline => {
                    return Err(IpcError::NoLearner {
                        service: self.services.spec.clone(),
                        waited: timeout,
                        reason: format!("{e:?}"),
                    });
                }
                Err(_) => std::thread::sleep(std::time::Duration::from_millis(20)),
            }
        }
    }

    /// Names of the run's nodes whose processes are alive, this process's
    /// own included. Nodes whose processes died are not listed (creating a
    /// node or opening a service cleans them up).
    ///
    /// # Errors
    /// iceoryx2 could not list the nodes.
    pub fn alive_nodes(&self) -> Result<Vec<String>, IpcError> {
        let mut names = Vec::new();
        Node::<ipc::Service>::list(&self.config, |state| {
            if let NodeState::Alive(view) = state {
                names.push(
                    NodeView::details(&view).as_ref().map_or_else(String::new, |d| d.name().as_str().to_string()),
                );
            }
            CallbackProgression::Continue
        })
        .map_err(|e| IpcError::port("list the run's nodes")(&e))?;
        Ok(names)
    }

    /// Remove the run's leftovers once every node is gone (call after
    /// dropping this process's own nodes): waits up to `timeout` for nodes
    /// named as `wait_for` says (actors finishing their last batch) to end;
    /// any other live node (a launcher watching, which removes the run
    /// itself), or one of those still alive at the deadline, leaves the run
    /// as it is. Returns the names of the live nodes that kept it, empty if
    /// the run was removed.
    pub fn remove_when_unused(&self, timeout: std::time::Duration, wait_for: impl Fn(&str) -> bool) -> Vec<String> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            let alive = match self.alive_nodes() {
                Ok(alive) => alive,
                Err(e) => return vec![e.to_string()],
            };
            if alive.is_empty() {
                self.remove_leftovers();
                return alive;
            }
            if std::time::Instant::now() >= deadline || !alive.iter().all(|n| wait_for(n)) {
                return alive;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
    }
}

/// Open or create a service, retrying for a moment: iceoryx2 refuses to open
/// a service that another process is creating at the same instant (the
/// learner and the actors start together).
/// The sizes of a flow that keeps its latest sample ([`latest_kept`]).
struct Latest {
    /// Samples a subscriber holds before the oldest is overwritten.
    buffer: usize,
    subscribers: usize,
    nodes: usize,
}

/// Open (or create) a publish-subscribe service that keeps its latest
/// sample: history 1, so a subscriber that joins late still gets it; safe
/// overflow, so a new sample replaces the oldest unread one instead of
/// blocking the publisher; at most 2 publishers.
/// The control, credit, status and spec flows are of this kind.
fn latest_kept<T: ZeroCopySend + std::fmt::Debug + 'static>(
    node: &Node<ipc::Service>,
    name: &ServiceName,
    what: &'static str,
    sizes: Latest,
) -> Result<PortFactory<ipc::Service, T, ()>, IpcError> {
    open_with_retry(what, || {
        node.service_builder(name)
            .publish_subscribe::<T>()
            .history_size(1)
            .subscriber_max_buffer_size(sizes.buffer)
            .enable_safe_overflow(true)
            .max_publishers(2)
            .max_subscribers(sizes.subscribers)
            .max_nodes(sizes.nodes)
            .open_or_create()
    })
}

fn open_with_retry<T, E: std::fmt::Debug>(
    what: &'static str,
    mut open: impl FnMut() -> Result<T, E>,
) -> Result<T, IpcError> {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(5);
    loop {
        match open() {
            Ok(service) => return Ok(service),
            Err(e) if std::time::Instant::now() >= deadline => return Err(IpcError::port(what)(&e)),
            Err(_) => std::thread::sleep(std::time::Duration::from_millis(10)),
        }
    }
}

fn service_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(|_| IpcError::Name { what: "service name", value: name.to_string() })
}

/// The iceoryx2 configuration and service names of one run.
#[derive(Debug, Clone)]
pub struct RunSpace {
    config: Config,
    prefix: String,
    root: PathBuf,
    services: Services,
}

impl RunSpace {
    /// The space of run `run`, with its root directory under the system's
    /// temporary directory (created now).
    ///
    /// # Errors
    /// An invalid run id, or a root directory that cannot be created.
    pub fn for_run(run: &str) -> Result<Self, IpcError> {
        let services = Services::for_run(run)?;
        let prefix = format!("rl_{run}_");
        let root = std::env::temp_dir().join(format!("rl-iceoryx2-{run}"));
        std::fs::create_dir_all(&root)
            .map_err(|e| IpcError::Root { path: root.display().to_string(), reason: e.to_string() })?;
        let mut config = Config::default();
        config.global.prefix =
            FileName::new(prefix.as_bytes()).map_err(|_| IpcError::Name { what: "prefix", value: prefix.clone() })?;
        let root_text = format!("{}/", root.display());
        let root_path =
            Path::new(root_text.as_bytes()).map_err(|_| IpcError::Name { what: "root path", value: root_text })?;
        config.global.set_root_path(&root_path);
        Ok(RunSpace { config, prefix, root, services })
    }

    /// The configuration every node of the run uses.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The run's service names.
    pub fn services(&self) -> &Services {
        &self.services
    }

    /// A node named `name` in this run's space. Creating it also cleans up
    /// nodes of this run whose processes died.
    ///
    /// # Errors
    /// iceoryx2 refused the name or could not create the node.
    pub fn node(&self, name: &str) -> Result<Node<ipc::Service>, IpcError> {
        let node_name =
            NodeName::new(name).map_err(|_| IpcError::Name { what: "node name", value: name.to_string() })?;
        NodeBuilder::new()
            .name(&node_name)
            .config(&self.config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|reason| IpcError::Node { name: name.to_string(), reason })
    }

    /// Delete every shared-memory segment and file of this run (call once
    /// all of its processes are gone); returns how many segments were removed,
    /// not counting iceoryx2's management segment (`….global_mgmt`, 16
    /// bytes). That one belongs to the process that made the run's first
    /// node and lives as long as that process: when the launcher's status
    /// line made it, it is the launcher's own, still open, not a leftover. A
    /// crash leaves the run's other segments too, and those are counted.
    pub fn remove_leftovers(&self) -> usize {
        let mut removed = 0;
        if let Ok(dir) = std::fs::read_dir("/dev/shm") {
            for entry in dir.flatten() {
                let name = entry.file_name();
                let name = name.to_string_lossy();
                if name.starts_with(&self.prefix) && std::fs::remove_file(entry.path()).is_ok() {
                    removed += usize::from(!name.ends_with(".global_mgmt"));
                }
            }
        }
        let _ = std::fs::remove_dir_all(&self.root);
        removed
    }

    /// Shared-memory segments of this run that exist now.
    pub fn segments(&self) -> Vec<String> {
        std::fs::read_dir("/dev/shm")
            .map(|dir| {
                dir.flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .filter(|n| n.starts_with(&self.prefix))
                    .collect()
            })
            .unwrap_or_default()
    }
}
