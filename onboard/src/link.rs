//! The iceoryx2 services of the [`contract`](crate::contract), opened in one place.
//!
//! Both sides open every service through [`open_services`], so their QoS settings are the
//! same by construction (iceoryx2 refuses to open a service with mismatched settings). Each
//! publish-subscribe service has an event service beside it: publishing wakes nobody, so the
//! publisher notifies and the receiver blocks in a `WaitSet` on the listener.
//!
//! Instances on one machine are kept apart by [`LinkConfig`]: its prefix becomes iceoryx2's
//! `global.prefix` (every file iceoryx2 makes starts with it) and its root the directory those
//! files live in. Tests give every run its own prefix and root so they never cross-talk.

use std::path::PathBuf;

use iceoryx2::config::Config;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::contract::{PlannerStatus, Setpoint, UploadReply, VehicleState};

/// Where the services live.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkConfig {
    /// iceoryx2's file prefix (letters, digits, `_`, `-`, `.`).
    pub prefix: String,
    /// iceoryx2's root path; `None` keeps iceoryx2's default.
    pub root: Option<PathBuf>,
}

impl Default for LinkConfig {
    /// The prefix `searchplan_` under iceoryx2's default root.
    fn default() -> Self {
        Self {
            prefix: "searchplan_".to_owned(),
            root: None,
        }
    }
}

/// A service that could not be opened, or a bad [`LinkConfig`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkError {
    /// What was being opened.
    pub what: String,
    /// iceoryx2's error.
    pub problem: String,
}

impl core::fmt::Display for LinkError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{}: {}", self.what, self.problem)
    }
}

impl std::error::Error for LinkError {}

fn link_error(what: impl Into<String>) -> impl FnOnce(&dyn core::fmt::Debug) -> LinkError {
    let what = what.into();
    move |e| LinkError {
        what,
        problem: format!("{e:?}"),
    }
}

impl LinkConfig {
    /// The iceoryx2 configuration: the default one with this prefix and root.
    pub fn iceoryx_config(&self) -> Result<Config, LinkError> {
        let mut config = Config::default();
        config.global.prefix = FileName::new(self.prefix.as_bytes())
            .map_err(|e| link_error(format!("prefix {:?}", self.prefix))(&e))?;
        if let Some(root) = &self.root {
            let text = root.to_string_lossy();
            let path = iceoryx2::prelude::Path::new(text.as_bytes())
                .map_err(|e| link_error(format!("root {text:?}"))(&e))?;
            config.global.set_root_path(&path);
        }
        Ok(config)
    }

    /// A node named `name` (it appears in iceoryx2's node list). Termination requests
    /// (SIGINT, SIGTERM) are caught by the node and end the `WaitSet`s built on it.
    pub fn node(&self, name: &str) -> Result<Node<ipc::Service>, LinkError> {
        let config = self.iceoryx_config()?;
        let node_name = NodeName::new(name).map_err(|e| link_error("node name")(&e))?;
        NodeBuilder::new()
            .name(&node_name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(|e| link_error(format!("node {name}"))(&e))
    }
}

/// A publish-subscribe service and the event service that announces its samples.
pub struct Channel<T: core::fmt::Debug + IceoryxSend + ?Sized + 'static> {
    /// The samples.
    pub data: publish_subscribe::PortFactory<ipc::Service, T, ()>,
    /// One notification per sample (or batch of samples) sent.
    pub event: event::PortFactory<ipc::Service>,
}

/// Every service of the contract.
pub struct Services {
    /// Flight controller -> onboard: [`VehicleState`].
    pub state: Channel<VehicleState>,
    /// Onboard -> flight controller: [`Setpoint`].
    pub setpoint: Channel<Setpoint>,
    /// Onboard -> anyone: [`PlannerStatus`].
    pub status: Channel<PlannerStatus>,
    /// Ground -> onboard: mission uploads, [`UploadFrame`](crate::contract::UploadFrame) bytes.
    pub upload: Channel<[u8]>,
    /// Onboard -> ground: [`UploadReply`].
    pub reply: Channel<UploadReply>,
}

/// Nodes that may hold a service at once: the flight controller, onboard, a restarted
/// onboard whose dead predecessor is not cleaned up yet, a ground station and a monitor.
const MAX_NODES: usize = 6;
/// Publishers per service (a restarted peer overlaps its dead predecessor).
const MAX_PUBLISHERS: usize = 3;
/// Subscribers per service.
const MAX_SUBSCRIBERS: usize = 4;
/// Samples a subscriber keeps unread. onboard observes every state, also those that arrive
/// while it solves a window: a budget of up to one period at the 50 Hz state rate and
/// dT = 1 s is 50 states, so 64 loses none.
const BUFFER: usize = 64;
/// Room for a mission upload before the first reallocation (uploads of the paper's missions
/// are under 1 kB; larger ones grow the publisher's segment by powers of two).
pub const UPLOAD_INITIAL_BYTES: usize = 4096;

fn channel<T: core::fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<Channel<T>, LinkError> {
    let service = ServiceName::new(name).map_err(|e| link_error(name)(&e))?;
    let data = node
        .service_builder(&service)
        .publish_subscribe::<T>()
        .max_nodes(MAX_NODES)
        .max_publishers(MAX_PUBLISHERS)
        .max_subscribers(MAX_SUBSCRIBERS)
        .subscriber_max_buffer_size(BUFFER)
        .history_size(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| link_error(name)(&e))?;
    Ok(Channel {
        data,
        event: event_service(node, name)?,
    })
}

fn event_service(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<event::PortFactory<ipc::Service>, LinkError> {
    let event_name = format!("{name}/event");
    let service = ServiceName::new(&event_name).map_err(|e| link_error(&event_name)(&e))?;
    node.service_builder(&service)
        .event()
        .max_nodes(MAX_NODES)
        .max_notifiers(MAX_PUBLISHERS)
        .max_listeners(MAX_SUBSCRIBERS)
        .open_or_create()
        .map_err(|e| link_error(&event_name)(&e))
}

/// Opens (or creates) every service of the contract on `node`.
pub fn open_services(node: &Node<ipc::Service>) -> Result<Services, LinkError> {
    let upload_name = "searchplan/mission/upload";
    let service = ServiceName::new(upload_name).map_err(|e| link_error(upload_name)(&e))?;
    let upload = node
        .service_builder(&service)
        .publish_subscribe::<[u8]>()
        .max_nodes(MAX_NODES)
        .max_publishers(MAX_PUBLISHERS)
        .max_subscribers(MAX_SUBSCRIBERS)
        .subscriber_max_buffer_size(BUFFER)
        .history_size(0)
        .open_or_create()
        .map_err(|e| link_error(upload_name)(&e))?;
    Ok(Services {
        state: channel(node, "searchplan/vehicle/state")?,
        setpoint: channel(node, "searchplan/onboard/setpoint")?,
        status: channel(node, "searchplan/onboard/status")?,
        upload: Channel {
            data: upload,
            event: event_service(node, upload_name)?,
        },
        reply: channel(node, "searchplan/mission/reply")?,
    })
}

/// A publisher of mission uploads: room for [`UPLOAD_INITIAL_BYTES`], growing by powers of
/// two for larger missions.
pub fn upload_publisher(
    services: &Services,
) -> Result<Publisher<ipc::Service, [u8], ()>, LinkError> {
    services
        .upload
        .data
        .publisher_builder()
        .initial_max_slice_len(UPLOAD_INITIAL_BYTES)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .create()
        .map_err(|e| link_error("upload publisher")(&e))
}
