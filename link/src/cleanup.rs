//! Clean starts and clean exits of a domain (a [`LinkConfig`]'s prefix and root).
//!
//! - **At start** ([`LinkConfig::remove_dead_nodes`]): the nodes of processes that died
//!   without cleaning up (a SIGKILLed onboard leaves 35 to 82 kB of segments, and its ports
//!   still count against the services' single writer) are found with iceoryx2's own
//!   `Node::list` and removed with `DeadNodeView::blocking_remove_stale_resources`, which also
//!   takes them off every service they were on. iceoryx2 does the same when a node is created
//!   (`cleanup_dead_nodes_on_creation`); doing it first, ourselves, gives the count that the
//!   processes log. Measured with iceoryx2 0.10: a node SIGKILLed once it is up is removed
//!   whole; one killed while it was still making its ports can leave its monitor files in
//!   `nodes/` that iceoryx2 reports as cleaned up.
//! - **At a clean exit** ([`LinkConfig::remove_leftovers`], after the process dropped its
//!   node): a dropped node removes its own files, and the last node of a service removes the
//!   service, but iceoryx2 keeps two things on purpose: its 16-byte node counter
//!   (`<prefix>…_node.<version>.global_mgmt` in the shared-memory folder, so that node ids
//!   stay unique between processes) and the empty `nodes/` and `services/` folders of the
//!   root. Both are removed when no node, alive or dead, is left in the domain; a process
//!   that starts a node meanwhile makes the counter again (node ids also hold the process id
//!   and the creation time, so a counter that starts over at 0 repeats none).

use std::path::PathBuf;

use iceoryx2::node::{NodeListFailure, NodeState};
use iceoryx2::prelude::*;

use crate::services::{LinkConfig, LinkConfigError};

/// How long the start waits for another process that is removing the same dead node.
const DEAD_NODE_WAIT: core::time::Duration = core::time::Duration::from_millis(500);

/// What [`LinkConfig::remove_dead_nodes`] found.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DeadNodes {
    /// Dead nodes whose resources were removed.
    pub removed: usize,
    /// Dead nodes whose resources could not be removed (another user's, say).
    pub failed: usize,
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
        Node::<ipc::Service>::list(&config, |state| {
            if let NodeState::Dead(view) = state {
                match view.blocking_remove_stale_resources(DEAD_NODE_WAIT) {
                    Ok(()) => found.removed += 1,
                    Err(_) => found.failed += 1,
                }
            }
            CallbackProgression::Continue
        })
        .map_err(|source| CleanupError::List { source })?;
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
