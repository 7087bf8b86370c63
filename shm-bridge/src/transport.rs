//! iceoryx2 plumbing: nodes, the two publish-subscribe services, and dead-node cleanup.
//!
//! Each rehearsal uses two services, `<prefix>/sms-bridge/state` and `<prefix>/sms-bridge/command`
//! (see [`crate::messages`]), each with at most one publisher and one subscriber: a second
//! controller or plant on the same prefix cannot attach. Subscribers keep the newest few samples
//! (safe overflow), so a stalled controller never blocks the plant.
//!
//! Rehearsals with different prefixes share nothing, not even iceoryx2's node directory: each
//! prefix is its own iceoryx2 namespace ([`namespace`]: the global configuration with its own
//! `global.prefix`). Why: iceoryx2 lists and cleans dead nodes per namespace, and every node
//! creation removes the dead nodes it can see (`cleanup_dead_nodes_on_creation`). In a shared
//! namespace any other iceoryx2 process on the machine could remove a killed rehearsal's nodes
//! while its next start was listing them, so what that start found and cleaned depended on the
//! neighbours' timing.

use crate::messages::{
    command_service_name, flight_node_name, plant_node_name, state_ready_event_name,
    state_service_name, CommandMsg, StateMsg,
};
use crate::records::{CleanupReport, NodeEntry};
use iceoryx2::node::{NodeCleanupFailure, NodeView};
use iceoryx2::prelude::*;

/// The iceoryx2 service variant used: inter-process, single-threaded ports.
pub type Svc = ipc::Service;
/// Publisher of states.
pub type StatePublisher = iceoryx2::port::publisher::Publisher<Svc, StateMsg, ()>;
/// Subscriber of states.
pub type StateSubscriber = iceoryx2::port::subscriber::Subscriber<Svc, StateMsg, ()>;
/// Publisher of commands.
pub type CommandPublisher = iceoryx2::port::publisher::Publisher<Svc, CommandMsg, ()>;
/// Subscriber of commands.
pub type CommandSubscriber = iceoryx2::port::subscriber::Subscriber<Svc, CommandMsg, ()>;

/// Notifies the controller that a state was published.
pub type StateNotifier = iceoryx2::port::notifier::Notifier<Svc>;
/// Wakes the controller's command thread when a state was published.
pub type StateListener = iceoryx2::port::listener::Listener<Svc>;

/// An iceoryx2 operation of the bridge that failed: which one, on what, and iceoryx2's own
/// error (its types differ per operation; their `Debug` text is kept).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TransportError {
    #[error("node name `{name}`: {detail}")]
    NodeName { name: String, detail: String },
    #[error("cannot create iceoryx2 node `{name}`: {detail}")]
    CreateNode { name: String, detail: String },
    #[error("service name `{name}`: {detail}")]
    ServiceName { name: String, detail: String },
    #[error("cannot open service `{name}`: {detail}")]
    OpenService { name: String, detail: String },
    #[error("cannot open event service `{name}`: {detail}")]
    OpenEvent { name: String, detail: String },
    /// A port the rehearsal needs is taken or cannot be made.
    #[error("{port}: {detail} (another {side} on this prefix?)")]
    Port {
        port: &'static str,
        side: &'static str,
        detail: String,
    },
    #[error("cannot list iceoryx2 nodes: {detail}")]
    ListNodes { detail: String },
    /// A sample could not be loaned or sent (`loan state sample`, `send command`, ..).
    #[error("{what}: {detail}")]
    Send { what: &'static str, detail: String },
}

/// `TransportError::Port` of the plant's or the controller's side.
fn port_error(port: &'static str, side: &'static str, e: impl core::fmt::Debug) -> TransportError {
    TransportError::Port {
        port,
        side,
        detail: format!("{e:?}"),
    }
}

/// Samples a subscriber keeps when its reader falls behind (older ones are overwritten).
pub const SUBSCRIBER_BUFFER: usize = 4;

/// Sets iceoryx2's log level from `IOX2_LOG_LEVEL`, defaulting to errors only (iceoryx2 warns on every start that no config file exists).
pub fn quiet_iceoryx_logs() {
    set_log_level_from_env_or(LogLevel::Error);
}

/// The iceoryx2 configuration of the rehearsal `prefix`: the global one (a user's config file
/// still applies) with the file prefix `iox2_sms_<hash of prefix>_`, a fixed-length name so
/// that no namespace's prefix is the start of another's.
pub fn namespace(prefix: &str) -> Config {
    // FNV-1a, 64 bits: stable across builds and platforms (std's hasher is not).
    let hash = prefix.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    let mut config = Config::global_config().clone();
    let name = format!("iox2_sms_{hash:016x}_");
    // 26 characters of [a-z0-9_]: always a valid file name.
    config.global.prefix = FileName::new(name.as_bytes()).expect("a valid file name");
    config
}

/// Creates the node `name` in the namespace `config`. Signal handling stays with the bridge
/// (see [`crate::timing::install_stop_handler`]). Creating a node also removes the resources of
/// the namespace's dead nodes (iceoryx2's default `cleanup_dead_nodes_on_creation`).
pub fn make_node(config: &Config, name: &str) -> Result<Node<Svc>, TransportError> {
    let node_name = NodeName::new(name).map_err(|e| TransportError::NodeName {
        name: name.to_string(),
        detail: format!("{e:?}"),
    })?;
    NodeBuilder::new()
        .config(config)
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Svc>()
        .map_err(|e| TransportError::CreateNode {
            name: name.to_string(),
            detail: format!("{e:?}"),
        })
}

fn open_pubsub<T: core::fmt::Debug + ZeroCopySend>(
    node: &Node<Svc>,
    name: &str,
) -> Result<
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, T, ()>,
    TransportError,
> {
    let service_name = service_name(name)?;
    node.service_builder(&service_name)
        .publish_subscribe::<T>()
        .max_publishers(1)
        .max_subscribers(1)
        .max_nodes(4)
        .history_size(0)
        .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
        .subscriber_max_borrowed_samples(2)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| TransportError::OpenService {
            name: name.to_string(),
            detail: format!("{e:?}"),
        })
}

/// The state-ready event service: one notifier (the plant), one listener (the controller); no
/// deadline and no notifier lifecycle events (a wake-up always means "look at the states").
fn open_event(
    node: &Node<Svc>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<Svc>, TransportError> {
    let service_name = service_name(name)?;
    node.service_builder(&service_name)
        .event()
        .max_notifiers(1)
        .max_listeners(1)
        .max_nodes(4)
        .disable_notifier_created_event()
        .disable_notifier_dropped_event()
        .disable_notifier_dead_event()
        .open_or_create()
        .map_err(|e| TransportError::OpenEvent {
            name: name.to_string(),
            detail: format!("{e:?}"),
        })
}

fn service_name(name: &str) -> Result<ServiceName, TransportError> {
    ServiceName::new(name).map_err(|e| TransportError::ServiceName {
        name: name.to_string(),
        detail: format!("{e:?}"),
    })
}

/// The ports of the plant side.
pub struct PlantPorts {
    /// The plant's node.
    pub node: Node<Svc>,
    /// State service (for its dynamic configuration).
    pub state_service:
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, StateMsg, ()>,
    /// Command service.
    pub command_service:
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, CommandMsg, ()>,
    /// Publishes states.
    pub states: StatePublisher,
    /// Receives commands.
    pub commands: CommandSubscriber,
    /// Tells the controller a state was published.
    pub state_ready: StateNotifier,
}

impl PlantPorts {
    /// Whether a controller is attached (a state subscriber and a command publisher exist).
    pub fn controller_attached(&self) -> bool {
        self.state_service.dynamic_config().number_of_subscribers() > 0
            && self.command_service.dynamic_config().number_of_publishers() > 0
    }
}

/// The ports of the flight side.
pub struct FlightPorts {
    /// The controller's node.
    pub node: Node<Svc>,
    /// Receives states.
    pub states: StateSubscriber,
    /// Publishes commands.
    pub commands: CommandPublisher,
    /// Woken by the plant after each state (`--wait event`).
    pub state_ready: StateListener,
}

/// Retries `f` (port creation) for up to `timeout_ms`, removing dead nodes between tries: a
/// controller restarted right after a `kill -9` may find its predecessor's port still
/// registered until the dead node is cleaned.
fn with_retry<T>(
    node: &Node<Svc>,
    timeout_ms: u64,
    mut f: impl FnMut() -> Result<T, TransportError>,
) -> Result<T, TransportError> {
    let start = crate::timing::now_ns();
    loop {
        match f() {
            Ok(v) => return Ok(v),
            Err(e) => {
                if crate::timing::now_ns() - start > timeout_ms * 1_000_000 {
                    return Err(e);
                }
                node.try_cleanup_dead_nodes();
                crate::timing::sleep_ns(5_000_000);
            }
        }
    }
}

/// Opens the plant's node, services and ports for `prefix`.
pub fn open_plant(prefix: &str) -> Result<PlantPorts, TransportError> {
    let node = make_node(&namespace(prefix), &plant_node_name(prefix))?;
    let state_service = open_pubsub::<StateMsg>(&node, &state_service_name(prefix))?;
    let command_service = open_pubsub::<CommandMsg>(&node, &command_service_name(prefix))?;
    let states = with_retry(&node, 2000, || {
        state_service
            .publisher_builder()
            .create()
            .map_err(|e| port_error("state publisher", "plant", e))
    })?;
    let commands = with_retry(&node, 2000, || {
        command_service
            .subscriber_builder()
            .buffer_size(SUBSCRIBER_BUFFER)
            .create()
            .map_err(|e| port_error("command subscriber", "plant", e))
    })?;
    let event = open_event(&node, &state_ready_event_name(prefix))?;
    let state_ready = with_retry(&node, 2000, || {
        event
            .notifier_builder()
            .create()
            .map_err(|e| port_error("state-ready notifier", "plant", e))
    })?;
    Ok(PlantPorts {
        node,
        state_service,
        command_service,
        states,
        commands,
        state_ready,
    })
}

/// Opens the controller's node, services and ports for `prefix`.
pub fn open_flight(prefix: &str) -> Result<FlightPorts, TransportError> {
    let node = make_node(&namespace(prefix), &flight_node_name(prefix))?;
    let state_service = open_pubsub::<StateMsg>(&node, &state_service_name(prefix))?;
    let command_service = open_pubsub::<CommandMsg>(&node, &command_service_name(prefix))?;
    let states = with_retry(&node, 2000, || {
        state_service
            .subscriber_builder()
            .buffer_size(SUBSCRIBER_BUFFER)
            .create()
            .map_err(|e| port_error("state subscriber", "controller", e))
    })?;
    let commands = with_retry(&node, 2000, || {
        command_service
            .publisher_builder()
            .create()
            .map_err(|e| port_error("command publisher", "controller", e))
    })?;
    let event = open_event(&node, &state_ready_event_name(prefix))?;
    let state_ready = with_retry(&node, 2000, || {
        event
            .listener_builder()
            .create()
            .map_err(|e| port_error("state-ready listener", "controller", e))
    })?;
    Ok(FlightPorts {
        node,
        states,
        commands,
        state_ready,
    })
}

/// Lists the iceoryx2 nodes of the rehearsal `prefix`'s namespace.
pub fn list_nodes(prefix: &str) -> Result<Vec<NodeEntry>, TransportError> {
    let mut out = Vec::new();
    Node::<Svc>::list(&namespace(prefix), |state| {
        let (name, pid, s) = match &state {
            NodeState::Alive(v) => details(v.details(), "alive"),
            NodeState::Dead(v) => details(v.details(), "dead"),
            NodeState::Inaccessible(_) => (String::new(), -1, "inaccessible"),
            NodeState::Undefined(_) => (String::new(), -1, "undefined"),
        };
        out.push(NodeEntry {
            name,
            pid,
            state: s.to_string(),
        });
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::ListNodes {
        detail: format!("{e:?}"),
    })?;
    Ok(out)
}

fn details(
    d: &Option<iceoryx2::node::NodeDetails>,
    state: &'static str,
) -> (String, i64, &'static str) {
    match d {
        Some(d) => (
            d.name().as_str().to_string(),
            d.process_id().value() as i64,
            state,
        ),
        None => (String::new(), -1, state),
    }
}

/// Removes the stale resources of every dead iceoryx2 node of the prefix's namespace
/// (`Node::list` + `DeadNodeView::try_remove_stale_resources`): a rehearsal killed with
/// `kill -9` leaves its nodes, ports and shared memory behind, and the next start cleans them
/// with no manual step. Resources another process removed first count as removed (they are
/// gone, which is what removal is for; iceoryx2's own cleanup treats them so).
pub fn cleanup_dead_nodes(prefix: &str) -> Result<CleanupReport, TransportError> {
    let ours = [plant_node_name(prefix), flight_node_name(prefix)];
    let mut dead = Vec::new();
    Node::<Svc>::list(&namespace(prefix), |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::ListNodes {
        detail: format!("{e:?}"),
    })?;
    let mut report = CleanupReport {
        dead_nodes_found: dead.len(),
        ..Default::default()
    };
    for view in dead {
        let name = view
            .details()
            .as_ref()
            .map(|d| d.name().as_str().to_string())
            .unwrap_or_default();
        let is_ours = ours.contains(&name);
        if is_ours {
            report.dead_nodes_with_prefix += 1;
        }
        match view.try_remove_stale_resources() {
            Ok(()) | Err(NodeCleanupFailure::ResourcesAlreadyCleanedUp) => {
                report.removed += 1;
                if is_ours {
                    report.removed_names.push(name);
                }
            }
            Err(e) => {
                report.failed += 1;
                report.errors.push(format!("{name}: {e:?}"));
            }
        }
    }
    Ok(report)
}

/// Nodes of this prefix that are alive (another rehearsal using the same prefix).
pub fn alive_nodes_with_prefix(prefix: &str) -> Result<Vec<NodeEntry>, TransportError> {
    let ours = [plant_node_name(prefix), flight_node_name(prefix)];
    Ok(list_nodes(prefix)?
        .into_iter()
        .filter(|n| n.state == "alive" && ours.contains(&n.name))
        .collect())
}

/// Nodes of this prefix in any state.
pub fn nodes_with_prefix(prefix: &str) -> Result<Vec<NodeEntry>, TransportError> {
    let ours = [plant_node_name(prefix), flight_node_name(prefix)];
    Ok(list_nodes(prefix)?
        .into_iter()
        .filter(|n| ours.contains(&n.name))
        .collect())
}
