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
//!     does not list it, or fails to clean it (`InternalError`), so its folder and monitor
//!     files stay in `nodes/`. Not removed yet: telling such a node's process dead needs its
//!     process id, which iceoryx2 keeps to itself.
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
        let mut dead = Vec::new();
        Node::<ipc::Service>::list(&config, |state| {
            if let NodeState::Dead(view) = state {
                dead.push(view);
            }
            CallbackProgression::Continue
        })
        .map_err(|source| CleanupError::List { source })?;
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

/// Removes the static config of each of `services` that is still being set up (its creator,
/// a dead node, will never finish it); returns how many were removed.
fn remove_stuck_services(config: &Config, services: &[String]) -> usize {
    let g = &config.global;
    let folder = PathBuf::from(g.service_dir().to_string());
    let (prefix, suffix) = (
        g.prefix.to_string(),
        g.service.static_config_storage_suffix.to_string(),
    );
    services
        .iter()
        .map(|hash| folder.join(format!("{prefix}{hash}{suffix}")))
        .filter(|path| {
            std::fs::symlink_metadata(path)
                .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o7777 == IN_CREATION_MODE)
                && std::fs::remove_file(path).is_ok()
        })
        .count()
}
