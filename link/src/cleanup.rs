//! Clean starts and clean exits of a domain (a [`LinkConfig`]'s prefix and root).
//!
//! - **At start** ([`LinkConfig::remove_dead_nodes`]): the nodes of processes that died
//!   without cleaning up (a SIGKILLed onboard leaves 35 to 82 kB of segments, and its ports
//!   still count against the services' single writer) are found with iceoryx2's own
//!   `Node::list` and removed with `DeadNodeView::blocking_remove_stale_resources`, which also
//!   takes them off every service they were on. iceoryx2 does the same when a node is created
//!   (`cleanup_dead_nodes_on_creation`); doing it first, ourselves, gives the count that the
//!   processes log. Measured with iceoryx2 0.10 (docs/protocol.md, "Clean starts and
//!   exits"): a node SIGKILLed once it is up is removed whole. One killed while it starts
//!   can leave what iceoryx2's cleanup does not remove:
//!   - **a node whose details cannot be read**: iceoryx2 cleans it with its default config,
//!     another domain than ours (`DeadNodeView::remove_stale_resources_impl`); it is
//!     cleaned here with this domain's.
//!   - **a node killed before its monitor was made** (in its first 3 ms or so): iceoryx2
//!     lists nodes by their monitors, so it does not see it, or sees it `Undefined` when
//!     the monitor was half made; its folder (its details, perhaps tags) and any monitor
//!     files stay in `nodes/`, and [`LinkConfig::remove_leftovers`] could never remove the
//!     domain's counter again. Such a node is told by its id, which holds the id of the
//!     process that made it (`UniqueSystemId`: seconds, nanoseconds, pid, counter): when no
//!     process of that id is alive, its files of this prefix are removed. A process that is
//!     alive, or whose pid was since reused, keeps them: nothing is removed under a live
//!     process.
//!   - **a node killed while it made its services** (about 8 to 11 ms in) can be listed
//!     dead and still refused by iceoryx2's cleanup, leaving its monitor files and a service
//!     tag (measured: 2 of 60 kills at random delays of 2 to 12 ms). Its files are removed
//!     the same way, when moreover no service it was on exists: no service then holds a
//!     port of it.
//!   - **a service stuck in creation** (killed between writing a service's static config and
//!     finishing it, the file still of the owner-read-write mode iceoryx2 gives a service
//!     being set up): every later open of the service waited its creation timeout and failed
//!     with `HangsInCreation`, so the next onboard could not start. The services a dead node
//!     was on are read from its service tags before it is removed, and the static config of
//!     each that is still being set up is removed first: its creator is dead, so nothing
//!     will finish it. (A live process makes a service anew only once it is gone, so a dead
//!     node's tag does not name a service that a live one is making.)
//! - **At a clean exit** ([`LinkConfig::remove_leftovers`], after the process dropped its
//!   node): a dropped node removes its own files, and the last node of a service removes the
//!   service, but iceoryx2 keeps two things on purpose: its 16-byte node counter
//!   (`<prefix>…_node.<version>.global_mgmt` in the shared-memory folder, so that node ids
//!   stay unique between processes) and the empty `nodes/` and `services/` folders of the
//!   root. Both are removed when no node, alive or dead, is left in the domain; a process
//!   that starts a node meanwhile makes the counter again (node ids also hold the process id
//!   and the creation time, so a counter that starts over at 0 repeats none).

use std::os::unix::fs::PermissionsExt;
use std::path::PathBuf;

use iceoryx2::config::Config;
use iceoryx2::node::{DeadNodeView, NodeDetails, NodeListFailure, NodeState, NodeView};
use iceoryx2::prelude::*;
use iceoryx2_bb_posix::unique_system_id::UniqueSystemId;

use crate::services::{LinkConfig, LinkConfigError};

/// How long the start waits for another process that is removing the same dead node.
const DEAD_NODE_WAIT: core::time::Duration = core::time::Duration::from_millis(500);

/// The mode of a static config file that iceoryx2 0.10 is still setting up
/// (`iceoryx2-cal`'s `static_storage::file`, `INIT_PERMISSIONS`: owner read and write; a
/// finished one is owner read only).
const IN_CREATION_MODE: u32 = 0o600;

/// What [`LinkConfig::remove_dead_nodes`] found.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DeadNodes {
    /// Dead nodes whose resources were removed.
    pub removed: usize,
    /// Dead nodes whose resources could not be removed (another user's, say).
    pub failed: usize,
    /// Services a dead node left stuck in creation, removed.
    pub stuck_services: usize,
    /// Nodes whose files iceoryx2 does not remove, removed here: killed before iceoryx2
    /// could monitor them, or killed while they made their services and then refused by
    /// iceoryx2's cleanup.
    pub orphaned: usize,
}

impl core::fmt::Display for DeadNodes {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "removed the stale resources of {} dead node(s) ({} could not be removed), {} \
             service(s) they left stuck in creation and the files of {} node(s) that iceoryx2 \
             does not remove",
            self.removed, self.failed, self.stuck_services, self.orphaned
        )
    }
}

/// What [`LinkConfig::remove_leftovers`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Leftovers {
    /// No node was left: the counter and the empty folders are gone.
    Removed,
    /// Other nodes still live in the domain: nothing was removed.
    InUse {
        /// The nodes found.
        nodes: usize,
    },
}

/// The domain could not be cleaned.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CleanupError {
    /// The configuration is refused.
    #[error(transparent)]
    Config(#[from] LinkConfigError),
    /// iceoryx2 could not list the nodes.
    #[error("cannot list the nodes: {source:?}")]
    List {
        /// iceoryx2's error.
        #[source]
        source: NodeListFailure,
    },
    /// iceoryx2 could not remove its node counter (its error as text: its type is in a crate
    /// of iceoryx2's that this one does not depend on).
    #[error("cannot remove iceoryx2's node counter: {0}")]
    Counter(String),
    /// A folder of the root could not be removed.
    #[error("cannot remove {}: {reason}", path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// Why (an `io::Error` as text: it is not `Clone`).
        reason: String,
    },
}

impl LinkConfig {
    /// Removes the resources of every dead node of the domain (see the module's header).
    pub fn remove_dead_nodes(&self) -> Result<DeadNodes, CleanupError> {
        let config = self.iceoryx_config()?;
        let mut found = DeadNodes::default();
        let (mut dead, mut monitored) = (Vec::new(), Vec::new());
        Node::<ipc::Service>::list(&config, |state| {
            match state {
                NodeState::Alive(view) => monitored.push(view.id().value()),
                NodeState::Dead(view) => {
                    monitored.push(view.id().value());
                    dead.push(view);
                }
                NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
            }
            CallbackProgression::Continue
        })
        .map_err(|source| CleanupError::List { source })?;
        found.orphaned = unmonitored_nodes(&config, &monitored)
            .into_iter()
            .filter(|&id| remove_orphaned_node(&config, id))
            .count();
        for view in dead {
            let id = *view.id();
            // Before the node's cleanup, which removes its tags: a start killed after that
            // would leave a stuck service that no dead node points to any more.
            let services = service_tags(&config, id.value());
            found.stuck_services += remove_stuck_services(&config, &services);
            let removed = if view.details().is_some() {
                view.blocking_remove_stale_resources(DEAD_NODE_WAIT)
            } else {
                // Without its details iceoryx2 would clean it in its default domain.
                let details = NodeDetails::__internal_new(&None, &config);
                DeadNodeView::<ipc::Service>::__internal_blocking_remove_stale_resources(
                    id,
                    details,
                    DEAD_NODE_WAIT,
                )
            };
            match removed {
                Ok(()) => found.removed += 1,
                Err(_) if remove_orphaned_node(&config, id.value()) => found.orphaned += 1,
                Err(_) => found.failed += 1,
            }
        }
        Ok(found)
    }

    /// After this process's nodes are dropped: removes iceoryx2's node counter and the empty
    /// folders of the root when no node is left in the domain (see the module's header).
    pub fn remove_leftovers(&self) -> Result<Leftovers, CleanupError> {
        let config = self.iceoryx_config()?;
        let mut nodes = 0;
        Node::<ipc::Service>::list(&config, |_| {
            nodes += 1;
            CallbackProgression::Continue
        })
        .map_err(|source| CleanupError::List { source })?;
        if nodes > 0 {
            return Ok(Leftovers::InUse { nodes });
        }
        // SAFETY: iceoryx2 asks that no other process use the domain. None has a node in it
        // (listed just above); one that creates a node from here on opens or creates the
        // counter anew, and its node id stays unique (see the module's header).
        unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&config) }
            .map_err(|e| CleanupError::Counter(format!("{e:?}")))?;
        let root = PathBuf::from(config.global.root_path().to_string());
        let folders = [
            &config.global.node.directory,
            &config.global.service.directory,
        ];
        for folder in folders {
            let path = root.join(folder.to_string());
            match std::fs::remove_dir(&path) {
                Ok(()) => {}
                // Never made, or not empty: another process's files are not ours to remove.
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::NotFound | std::io::ErrorKind::DirectoryNotEmpty
                    ) => {}
                Err(e) => {
                    return Err(CleanupError::Folder {
                        path,
                        reason: e.to_string(),
                    })
                }
            }
        }
        Ok(Leftovers::Removed)
    }
}

/// The ids of the nodes in `nodes/` that iceoryx2 does not monitor (not in `monitored`): a
/// folder `nodes/<id>/` or monitor files `<prefix><id>.node_monitor…` without a monitor that
/// iceoryx2 lists.
fn unmonitored_nodes(config: &Config, monitored: &[u128]) -> Vec<u128> {
    let g = &config.global;
    let (prefix, monitor) = (g.prefix.to_string(), g.node.monitor_suffix.to_string());
    let Ok(entries) = std::fs::read_dir(g.node_dir().to_string()) else {
        return Vec::new();
    };
    let mut ids: Vec<u128> = entries
        .filter_map(|e| {
            let name = e.ok()?.file_name().into_string().ok()?;
            let id = match name.strip_prefix(&prefix) {
                // `<prefix><id>.node_monitor`, `…_context`, `…_owner_lock`.
                Some(rest) if rest.contains(&monitor) => rest.split(&monitor).next()?,
                Some(_) => return None,
                None => name.as_str(),
            };
            id.parse().ok()
        })
        .filter(|id| !monitored.contains(id))
        .collect();
    ids.sort_unstable();
    ids.dedup();
    ids
}

/// Removes the files of this domain's prefix that the node `id` left, when iceoryx2 cannot
/// (see the module's header): its folder `nodes/<id>/` and its monitor files
/// `<prefix><id>.node_monitor…`. Only when its process is gone and no service it was on (its
/// service tags) still exists, so that no service holds a port of it; returns whether
/// anything was removed.
fn remove_orphaned_node(config: &Config, id: u128) -> bool {
    let g = &config.global;
    if process_alive(UniqueSystemId::from(id).pid().value()) {
        return false;
    }
    let on_a_service = service_tags(config, id)
        .iter()
        .any(|hash| static_config(config, hash).exists());
    if on_a_service {
        return false;
    }
    let prefix = g.prefix.to_string();
    let folder = PathBuf::from(g.node_dir().to_string());
    let node = folder.join(id.to_string());
    let files = remove_files(&node, |name| name.starts_with(&prefix));
    // Empty once its files are gone, unless another prefix of the root shares it.
    let folder_gone = std::fs::remove_dir(&node).is_ok();
    let monitor = format!("{prefix}{id}{}", g.node.monitor_suffix);
    let monitors = remove_files(&folder, |name| name.starts_with(&monitor));
    files + monitors > 0 || folder_gone
}

/// Removes the files of `folder` whose names `select` picks; returns how many.
fn remove_files(folder: &std::path::Path, select: impl Fn(&str) -> bool) -> usize {
    let Ok(entries) = std::fs::read_dir(folder) else {
        return 0;
    };
    entries
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_str().is_some_and(&select))
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .filter(|e| std::fs::remove_file(e.path()).is_ok())
        .count()
}

/// Whether a process of id `pid` is alive (`kill(pid, 0)`: one of another user's answers
/// `EPERM`, and is alive too).
fn process_alive(pid: libc::pid_t) -> bool {
    if pid <= 0 {
        return true; // not a process of its own: never taken for a dead one
    }
    // SAFETY: signal 0 sends nothing; it only checks that the process exists.
    let sent = unsafe { libc::kill(pid, 0) };
    sent == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

/// The hashes of the services the node `node_id` was on: its service tags, the files
/// `<prefix><hash><service tag suffix>` of its folder in `nodes/`; none when they cannot be
/// read.
fn service_tags(config: &Config, node_id: u128) -> Vec<String> {
    let g = &config.global;
    let folder = PathBuf::from(g.node_dir().to_string()).join(node_id.to_string());
    let (prefix, suffix) = (g.prefix.to_string(), g.node.service_tag_suffix.to_string());
    let Ok(entries) = std::fs::read_dir(folder) else {
        return Vec::new();
    };
    entries
        .filter_map(|e| {
            let name = e.ok()?.file_name().into_string().ok()?;
            let hash = name.strip_prefix(&prefix)?.strip_suffix(&suffix)?;
            Some(hash.to_owned())
        })
        .collect()
}

/// The static config file of the service `hash` (`services/<prefix><hash><suffix>`): there
/// while the service exists.
fn static_config(config: &Config, hash: &str) -> PathBuf {
    let g = &config.global;
    PathBuf::from(g.service_dir().to_string()).join(format!(
        "{}{hash}{}",
        g.prefix, g.service.static_config_storage_suffix
    ))
}

/// Removes the static config of each of `services` that is still being set up (its creator,
/// a dead node, will never finish it); returns how many were removed.
fn remove_stuck_services(config: &Config, services: &[String]) -> usize {
    services
        .iter()
        .map(|hash| static_config(config, hash))
        .filter(|path| {
            std::fs::symlink_metadata(path)
                .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o7777 == IN_CREATION_MODE)
                && std::fs::remove_file(path).is_ok()
        })
        .count()
}
