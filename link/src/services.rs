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
//!
//! Every service but the upload has a single writer: one publisher and one notifier
//! ([`Channel::outlet`]). Two vehicles started on one prefix and root (two onboards with
//! default settings, say) would otherwise each fly the other's setpoints; the second writer
//! is refused at start instead, with [`PortError::Taken`] naming the prefix and root. The
//! upload keeps [`MAX_UPLOADERS`] writers: a ground station and a monitor may both upload.
//!
//! Each operation has its own error, as in iceoryx2: [`LinkConfigError`] (the configuration),
//! [`NodeError`] (the node), [`ServiceError`] (opening a service) and [`PortError`] (creating
//! a port on one). Each carries iceoryx2's error as its `source()`; its text names what was
//! being opened, then iceoryx2's error.

use std::path::PathBuf;

use iceoryx2::config::Config;
use iceoryx2::node::NodeCreationFailure;
use iceoryx2::port::listener::ListenerCreateError;
use iceoryx2::port::notifier::{Notifier, NotifierCreateError};
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use iceoryx2::service::port_factory::{event, publish_subscribe};
use iceoryx2::service::service_name::ServiceNameError;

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

/// A [`LinkConfig`] iceoryx2 refuses ([`LinkConfig::iceoryx_config`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LinkConfigError {
    /// The prefix is no file name.
    #[error("prefix {prefix:?}: {source:?}")]
    Prefix {
        /// The prefix.
        prefix: String,
        /// iceoryx2's error.
        #[source]
        source: SemanticStringError,
    },
    /// The root is no path.
    #[error("root {root:?}: {source:?}")]
    Root {
        /// The root, as text.
        root: String,
        /// iceoryx2's error.
        #[source]
        source: SemanticStringError,
    },
    /// The root and prefix are too long together for iceoryx2's Unix socket paths.
    #[error(
        "root {root:?} and prefix {prefix:?} are {bytes} bytes together; iceoryx2's Unix \
         socket paths allow at most {MAX_ROOT_AND_PREFIX_BYTES} (the root with its trailing \
         slash, then the prefix)"
    )]
    TooLong {
        /// The root, as iceoryx2 uses it (with its trailing slash).
        root: String,
        /// The prefix.
        prefix: String,
        /// Their length together.
        bytes: usize,
    },
}

/// Bytes of the root (with its trailing slash) and the prefix together that iceoryx2's
/// socket paths leave room for: a Unix socket path holds 107 bytes, and iceoryx2 0.10 puts
/// 36 bytes of service name after the prefix (measured: root `/tmp/r/` with a prefix of 64
/// bytes flies, of 65 fails to create the setpoint listener; so does a root of 28 bytes with
/// a prefix of 44).
pub const MAX_ROOT_AND_PREFIX_BYTES: usize = 71;

/// A node that could not be created ([`LinkConfig::node`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NodeError {
    /// The configuration is refused.
    #[error(transparent)]
    Config(#[from] LinkConfigError),
    /// The name is no node name.
    #[error("node name: {source:?}")]
    Name {
        /// iceoryx2's error.
        #[source]
        source: SemanticStringError,
    },
    /// iceoryx2 could not create the node.
    #[error("node {name}: {source:?}")]
    Create {
        /// The node's name.
        name: String,
        /// iceoryx2's error.
        #[source]
        source: NodeCreationFailure,
    },
}

/// A service that could not be opened or created ([`open_services`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ServiceError {
    /// The name is no service name.
    #[error("{service}: {source:?}")]
    Name {
        /// The service.
        service: String,
        /// iceoryx2's error.
        #[source]
        source: ServiceNameError,
    },
    /// A publish-subscribe service (its settings differ from the existing one's, say).
    #[error("{service}: {source:?}")]
    PublishSubscribe {
        /// The service.
        service: String,
        /// iceoryx2's error.
        #[source]
        source: PublishSubscribeOpenOrCreateError,
    },
    /// The event service beside a publish-subscribe service.
    #[error("{service}: {source:?}")]
    Event {
        /// The service.
        service: String,
        /// iceoryx2's error.
        #[source]
        source: EventOpenOrCreateError,
    },
}

/// A port that could not be created on a service (a publisher beyond the service's
/// maximum, say); `port` names the port that was being created.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PortError {
    /// A publisher.
    #[error("{port}: {source:?}")]
    Publisher {
        /// The port.
        port: &'static str,
        /// iceoryx2's error.
        #[source]
        source: PublisherCreateError,
    },
    /// A subscriber.
    #[error("{port}: {source:?}")]
    Subscriber {
        /// The port.
        port: &'static str,
        /// iceoryx2's error.
        #[source]
        source: SubscriberCreateError,
    },
    /// A notifier.
    #[error("{port}: {source:?}")]
    Notifier {
        /// The port.
        port: &'static str,
        /// iceoryx2's error.
        #[source]
        source: NotifierCreateError,
    },
    /// A listener.
    #[error("{port}: {source:?}")]
    Listener {
        /// The port.
        port: &'static str,
        /// iceoryx2's error.
        #[source]
        source: ListenerCreateError,
    },
    /// The service's one writer is another process's: a second flight controller or onboard
    /// on the same prefix and root. iceoryx2's refusal (`ExceedsMaxSupportedPublishers` or
    /// `ExceedsMaxSupportedNotifiers`) is the source.
    #[error(
        "{service} already has its one {writer} under prefix {prefix:?} and root {root:?}: \
         another {writer} runs there (give each vehicle its own --prefix or --root)"
    )]
    Taken {
        /// The service.
        service: &'static str,
        /// Who writes it: `flight controller` or `onboard`.
        writer: &'static str,
        /// The prefix in use.
        prefix: String,
        /// The root in use, as iceoryx2 has it.
        root: String,
        /// iceoryx2's refusal.
        #[source]
        source: Box<PortError>,
    },
}

impl LinkConfig {
    /// The iceoryx2 configuration: the default one with this prefix and root.
    pub fn iceoryx_config(&self) -> Result<Config, LinkConfigError> {
        let mut config = Config::default();
        config.global.prefix =
            FileName::new(self.prefix.as_bytes()).map_err(|source| LinkConfigError::Prefix {
                prefix: self.prefix.clone(),
                source,
            })?;
        if let Some(root) = &self.root {
            let text = root.to_string_lossy();
            let path = iceoryx2::prelude::Path::new(text.as_bytes()).map_err(|source| {
                LinkConfigError::Root {
                    root: text.clone().into_owned(),
                    source,
                }
            })?;
            config.global.set_root_path(&path);
        }
        // The root as a folder (one trailing slash), then the prefix.
        let root = format!(
            "{}/",
            config.global.root_path().to_string().trim_end_matches('/')
        );
        let bytes = root.len() + self.prefix.len();
        if bytes > MAX_ROOT_AND_PREFIX_BYTES {
            return Err(LinkConfigError::TooLong {
                root,
                prefix: self.prefix.clone(),
                bytes,
            });
        }
        Ok(config)
    }

    /// A node named `name` (it appears in iceoryx2's node list). Termination requests
    /// (SIGINT, SIGTERM) are caught by the node and end the `WaitSet`s built on it.
    pub fn node(&self, name: &str) -> Result<Node<ipc::Service>, NodeError> {
        let config = self.iceoryx_config()?;
        let node_name = NodeName::new(name).map_err(|source| NodeError::Name { source })?;
        NodeBuilder::new()
            .name(&node_name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<ipc::Service>()
            .map_err(|source| NodeError::Create {
                name: name.to_owned(),
                source,
            })
    }
}

/// A publish-subscribe service and the event service that announces its samples.
pub struct Channel<T: core::fmt::Debug + IceoryxSend + ?Sized + 'static> {
    /// The samples.
    pub data: publish_subscribe::PortFactory<ipc::Service, T, ()>,
    /// One notification per sample (or batch of samples) sent.
    pub event: event::PortFactory<ipc::Service>,
    /// The service's name.
    name: &'static str,
    /// Who writes it, for [`PortError::Taken`].
    writer: &'static str,
    /// The prefix and root it lives under, for [`PortError::Taken`].
    domain: (String, String),
}

/// The single writer's ports on a [`Channel`]: its publisher and its notifier.
pub struct Outlet<T: core::fmt::Debug + ZeroCopySend + 'static> {
    /// The samples.
    pub publisher: Publisher<ipc::Service, T, ()>,
    /// The notifications.
    pub notifier: Notifier<ipc::Service>,
}

impl<T: core::fmt::Debug + ZeroCopySend + 'static> Channel<T> {
    /// The service's one publisher and notifier; [`PortError::Taken`] when another process
    /// holds them. `port` names them in other errors.
    pub fn outlet(&self, port: &'static str) -> Result<Outlet<T>, PortError> {
        let publisher = self.data.publisher_builder().create().map_err(|source| {
            self.taken_if(
                source == PublisherCreateError::ExceedsMaxSupportedPublishers,
                PortError::Publisher { port, source },
            )
        })?;
        let notifier = self.event.notifier_builder().create().map_err(|source| {
            self.taken_if(
                source == NotifierCreateError::ExceedsMaxSupportedNotifiers,
                PortError::Notifier { port, source },
            )
        })?;
        Ok(Outlet {
            publisher,
            notifier,
        })
    }

    /// `error`, as [`PortError::Taken`] when `taken`.
    fn taken_if(&self, taken: bool, error: PortError) -> PortError {
        if !taken {
            return error;
        }
        PortError::Taken {
            service: self.name,
            writer: self.writer,
            prefix: self.domain.0.clone(),
            root: self.domain.1.clone(),
            source: Box::new(error),
        }
    }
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
/// Writers of every service but the upload: one, so that a second vehicle on the same
/// prefix and root is refused rather than heard (a restarted peer's dead predecessor is
/// cleaned up when its node is created, [`LinkConfig::node`]).
const SINGLE_WRITER: usize = 1;
/// Writers of the upload: a ground station, a monitor and a restarted one.
pub const MAX_UPLOADERS: usize = 3;
/// Subscribers per service.
const MAX_SUBSCRIBERS: usize = 4;
/// Samples a subscriber keeps unread. onboard observes every state, also those that arrive
/// while it solves a window: a budget of up to one period at the 50 Hz state rate and
/// dT = 1 s is 50 states, so 64 loses none.
const BUFFER: usize = 64;
/// Room for a mission upload before the first reallocation (uploads of the paper's missions
/// are under 1 kB; larger ones grow the publisher's segment by powers of two).
pub const UPLOAD_INITIAL_BYTES: usize = 4096;

fn service_name(name: &str) -> Result<ServiceName, ServiceError> {
    ServiceName::new(name).map_err(|source| ServiceError::Name {
        service: name.to_owned(),
        source,
    })
}

fn publish_subscribe_error(
    name: &str,
) -> impl FnOnce(PublishSubscribeOpenOrCreateError) -> ServiceError + '_ {
    move |source| ServiceError::PublishSubscribe {
        service: name.to_owned(),
        source,
    }
}

/// The prefix and root of `node`'s domain, as iceoryx2 has them.
fn domain(node: &Node<ipc::Service>) -> (String, String) {
    let global = &node.config().global;
    (
        String::from_utf8_lossy(global.prefix.as_bytes()).into_owned(),
        global.root_path().to_string(),
    )
}

/// The single-writer service `name`, written by `writer`.
fn channel<T: core::fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<ipc::Service>,
    name: &'static str,
    writer: &'static str,
) -> Result<Channel<T>, ServiceError> {
    let service = service_name(name)?;
    let data = node
        .service_builder(&service)
        .publish_subscribe::<T>()
        .max_nodes(MAX_NODES)
        .max_publishers(SINGLE_WRITER)
        .max_subscribers(MAX_SUBSCRIBERS)
        .subscriber_max_buffer_size(BUFFER)
        .history_size(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(publish_subscribe_error(name))?;
    Ok(Channel {
        data,
        event: event_service(node, name, SINGLE_WRITER)?,
        name,
        writer,
        domain: domain(node),
    })
}

/// The event service beside `name`, with `notifiers` writers.
fn event_service(
    node: &Node<ipc::Service>,
    name: &str,
    notifiers: usize,
) -> Result<event::PortFactory<ipc::Service>, ServiceError> {
    let event_name = format!("{name}/event");
    let service = service_name(&event_name)?;
    node.service_builder(&service)
        .event()
        .max_nodes(MAX_NODES)
        .max_notifiers(notifiers)
        .max_listeners(MAX_SUBSCRIBERS)
        .open_or_create()
        .map_err(|source| ServiceError::Event {
            service: event_name,
            source,
        })
}

/// Opens (or creates) every service of the contract on `node`.
pub fn open_services(node: &Node<ipc::Service>) -> Result<Services, ServiceError> {
    let upload_name = "searchplan/mission/upload";
    let service = service_name(upload_name)?;
    let upload = node
        .service_builder(&service)
        .publish_subscribe::<[u8]>()
        .max_nodes(MAX_NODES)
        .max_publishers(MAX_UPLOADERS)
        .max_subscribers(MAX_SUBSCRIBERS)
        .subscriber_max_buffer_size(BUFFER)
        .history_size(0)
        .open_or_create()
        .map_err(publish_subscribe_error(upload_name))?;
    Ok(Services {
        state: channel(node, "searchplan/vehicle/state", "flight controller")?,
        setpoint: channel(node, "searchplan/onboard/setpoint", "onboard")?,
        status: channel(node, "searchplan/onboard/status", "onboard")?,
        upload: Channel {
            data: upload,
            event: event_service(node, upload_name, MAX_UPLOADERS)?,
            name: upload_name,
            writer: "ground station",
            domain: domain(node),
        },
        reply: channel(node, "searchplan/mission/reply", "onboard")?,
    })
}

/// A publisher of mission uploads: room for [`UPLOAD_INITIAL_BYTES`], growing by powers of
/// two for larger missions.
pub fn upload_publisher(
    services: &Services,
) -> Result<Publisher<ipc::Service, [u8], ()>, PortError> {
    services
        .upload
        .data
        .publisher_builder()
        .initial_max_slice_len(UPLOAD_INITIAL_BYTES)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .create()
        .map_err(|source| PortError::Publisher {
            port: "upload publisher",
            source,
        })
}

#[cfg(test)]
mod tests {
    use core::error::Error;

    use super::*;

    /// A root of `root_bytes` (with its slash) under the temporary folder and a prefix
    /// filling the rest up to `total` bytes.
    fn config_of(total: usize) -> LinkConfig {
        let root = std::env::temp_dir().join(format!("lk{}", std::process::id()));
        let root_bytes = root.to_string_lossy().len() + 1;
        LinkConfig {
            prefix: "p".repeat(total - root_bytes),
            root: Some(root),
        }
    }

    #[test]
    fn root_and_prefix_at_the_limit_make_every_port_and_one_byte_more_is_refused_up_front() {
        // At the limit iceoryx2 creates the services and a listener (the port whose socket
        // path is longest).
        let config = config_of(MAX_ROOT_AND_PREFIX_BYTES);
        let node = config.node("fc").expect("a node at the limit");
        let services = open_services(&node).expect("services at the limit");
        services
            .setpoint
            .event
            .listener_builder()
            .create()
            .expect("a listener at the limit");
        drop(services);
        drop(node);
        assert_eq!(
            config.remove_leftovers(),
            Ok(crate::cleanup::Leftovers::Removed)
        );
        if let Some(root) = &config.root {
            std::fs::remove_dir_all(root).ok();
        }
        let config = config_of(MAX_ROOT_AND_PREFIX_BYTES + 1);
        let error = config.node("fc").expect_err("one byte over");
        assert!(
            error.to_string().contains(&format!(
                "are {} bytes together; iceoryx2's Unix socket paths allow at most {}",
                MAX_ROOT_AND_PREFIX_BYTES + 1,
                MAX_ROOT_AND_PREFIX_BYTES
            )),
            "{error}"
        );
    }

    #[test]
    fn a_bad_prefix_is_refused_with_iceoryx2_s_error_as_the_source() {
        let config = LinkConfig {
            prefix: "a/b".to_owned(),
            root: None,
        };
        let error = config.node("fc").expect_err("a prefix with a slash");
        assert_eq!(error.to_string(), "prefix \"a/b\": InvalidContent");
        let source = error.source().expect("iceoryx2's error");
        assert_eq!(
            source.downcast_ref::<SemanticStringError>(),
            Some(&SemanticStringError::InvalidContent)
        );
    }
}
