//! The services open from two nodes with one configuration, carry a state and an upload, stay
//! apart from another prefix, have one writer each (the upload several), and leave nothing
//! behind after a clean exit.

use core::error::Error;

use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2_bb_posix::unique_system_id::UniqueSystemId;
use searchplan_link::cleanup::Leftovers;
use searchplan_link::contract::{StateFlags, UploadFrame, VehicleState, CONTRACT_VERSION};
use searchplan_link::services::{open_services, upload_publisher, LinkConfig};

fn isolated(tag: &str) -> (LinkConfig, std::path::PathBuf) {
    let root = std::env::temp_dir().join(format!("searchplan-link-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&root).unwrap();
    let config = LinkConfig {
        prefix: format!("sp_link_{tag}_{}_", std::process::id()),
        root: Some(root.clone()),
    };
    (config, root)
}

/// After a test's nodes are dropped: iceoryx2's node counter and the root's folders removed,
/// as onboard and host-sim do at a clean exit, and nothing of the prefix left in the
/// shared-memory folder.
fn finish(config: &LinkConfig, root: std::path::PathBuf) {
    assert_eq!(config.remove_leftovers(), Ok(Leftovers::Removed));
    assert_eq!(shared_memory_of(&config.prefix), Vec::<String>::new());
    std::fs::remove_dir_all(root).ok();
}

fn state(sequence: u64) -> VehicleState {
    VehicleState {
        version: CONTRACT_VERSION,
        sequence,
        time_s: 0.02 * sequence as f64,
        position_m: [1.0, 2.0, 3.0],
        velocity_mps: [0.0; 3],
        heading_rad: 0.5,
        flags: StateFlags(StateFlags::LOCK_STEP),
        shots_taken: 0,
        applied_force_n: [0.0, 0.0, 32.9],
        run_id: 1,
    }
}

#[test]
fn a_state_and_an_upload_cross_between_two_nodes() {
    let (config, root) = isolated("cross");
    let fc = config.node("fc").unwrap();
    let planner = config.node("planner").unwrap();
    let fc_services = open_services(&fc).unwrap();
    let planner_services = open_services(&planner).unwrap();

    let publisher = fc_services.state.data.publisher_builder().create().unwrap();
    let subscriber = planner_services
        .state
        .data
        .subscriber_builder()
        .create()
        .unwrap();
    publisher.send_copy(state(7)).unwrap();
    let received_state = subscriber.receive().unwrap().expect("a state");
    assert_eq!(*received_state.payload(), state(7));
    assert!(received_state.payload().flags.has(StateFlags::LOCK_STEP));

    let uploads = upload_publisher(&fc_services).unwrap();
    let received = planner_services
        .upload
        .data
        .subscriber_builder()
        .create()
        .unwrap();
    let mission = vec![0xAB; 10_000]; // larger than the initial slice: must grow
    let frame = UploadFrame {
        id: 42,
        mission: &mission,
    };
    let mut loan = uploads
        .loan_slice_uninit(frame.len())
        .unwrap()
        .write_from_fn(|_| 0);
    frame.write(loan.payload_mut());
    loan.send().unwrap();
    let sample = received.receive().unwrap().expect("an upload");
    assert_eq!(UploadFrame::parse(sample.payload()), Some(frame));

    drop((
        sample,
        received,
        uploads,
        received_state,
        subscriber,
        publisher,
    ));
    drop((fc_services, planner_services, fc, planner));
    finish(&config, root);
}

#[test]
fn another_prefix_sees_nothing() {
    let (a, root_a) = isolated("a");
    let (b, root_b) = isolated("b");
    let node_a = a.node("fc").unwrap();
    let node_b = b.node("planner").unwrap();
    let services_a = open_services(&node_a).unwrap();
    let services_b = open_services(&node_b).unwrap();
    let publisher = services_a.state.data.publisher_builder().create().unwrap();
    let subscriber = services_b.state.data.subscriber_builder().create().unwrap();
    publisher.send_copy(state(1)).unwrap();
    assert!(subscriber.receive().unwrap().is_none());
    drop((
        publisher, subscriber, services_a, services_b, node_a, node_b,
    ));
    finish(&a, root_a);
    finish(&b, root_b);
}

/// The entries of the system's shared-memory folder whose names start with `prefix`.
fn shared_memory_of(prefix: &str) -> Vec<String> {
    std::fs::read_dir("/dev/shm")
        .expect("the shared-memory folder")
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|name| name.starts_with(prefix))
        .collect()
}

#[test]
fn a_second_writer_is_refused_naming_the_prefix_and_root_and_the_first_one_s_exit_frees_it() {
    let (config, root) = isolated("writer");
    let first = config.node("fc").unwrap();
    let second = config.node("fc2").unwrap();
    let first_services = open_services(&first).unwrap();
    let second_services = open_services(&second).unwrap();
    let outlet = first_services.state.outlet("state publisher").unwrap();

    let error = second_services
        .state
        .outlet("state publisher")
        .err()
        .expect("a second writer of the states");
    let text = error.to_string();
    let root_text = root.display().to_string();
    assert!(
        text.starts_with("searchplan/vehicle/state already has its one flight controller")
            && text.contains(&format!("prefix {:?}", config.prefix))
            && text.contains(&format!("root {root_text:?}")),
        "{text}"
    );
    // The chain: the port that was refused, then iceoryx2's error.
    let port = error.source().expect("the port refused");
    assert_eq!(
        port.to_string(),
        "state publisher: ExceedsMaxSupportedPublishers"
    );
    assert_eq!(
        port.source()
            .and_then(|s| s.downcast_ref::<PublisherCreateError>()),
        Some(&PublisherCreateError::ExceedsMaxSupportedPublishers)
    );
    // Every onboard service has one writer too.
    let _setpoints = first_services
        .setpoint
        .outlet("setpoint publisher")
        .unwrap();
    let error = second_services
        .setpoint
        .outlet("setpoint publisher")
        .err()
        .expect("a second writer of the setpoints");
    assert!(error.to_string().contains("its one onboard"), "{error}");
    // The upload has several.
    let _a = upload_publisher(&first_services).unwrap();
    let _b = upload_publisher(&second_services).unwrap();

    drop(outlet);
    second_services
        .state
        .outlet("state publisher")
        .expect("the writer is free once the first has gone");
    drop((
        _setpoints,
        _a,
        _b,
        first_services,
        second_services,
        first,
        second,
    ));
    finish(&config, root);
}

#[test]
fn a_clean_exit_leaves_nothing_in_the_shared_memory_folder_or_the_root() {
    let (config, root) = isolated("clean");
    assert_eq!(shared_memory_of(&config.prefix), Vec::<String>::new());
    let fc = config.node("fc").unwrap();
    let planner = config.node("planner").unwrap();
    let fc_services = open_services(&fc).unwrap();
    let planner_services = open_services(&planner).unwrap();
    let outlet = fc_services.state.outlet("state publisher").unwrap();
    let subscriber = planner_services
        .state
        .data
        .subscriber_builder()
        .create()
        .unwrap();
    outlet.publisher.send_copy(state(3)).unwrap();
    assert!(subscriber.receive().unwrap().is_some());
    // The listing sees iceoryx2's files: a test that cannot see them cannot pass.
    assert!(!shared_memory_of(&config.prefix).is_empty());
    assert_eq!(
        config.remove_leftovers(),
        Ok(Leftovers::InUse { nodes: 2 }),
        "nothing is removed under live nodes"
    );

    drop((subscriber, outlet, fc_services, planner_services, fc));
    assert_eq!(config.remove_leftovers(), Ok(Leftovers::InUse { nodes: 1 }));
    drop(planner);
    assert_eq!(config.remove_leftovers(), Ok(Leftovers::Removed));
    assert_eq!(shared_memory_of(&config.prefix), Vec::<String>::new());
    let left: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "left in the root: {left:?}");
    std::fs::remove_dir_all(root).ok();
}

/// A node folder as a process killed before iceoryx2 monitored its node leaves it:
/// `nodes/<id>/<prefix>node.details` and nothing else, `<id>` being iceoryx2's
/// `UniqueSystemId` (seconds, nanoseconds, pid, counter) of the process `pid`.
fn unmonitored_node(config: &LinkConfig, root: &std::path::Path, pid: u32) -> std::path::PathBuf {
    let id = (u128::from(pid) << 64) | 1_766_000_000;
    assert_eq!(
        UniqueSystemId::from(id).pid().value(),
        pid as i32,
        "the id's layout"
    );
    let folder = root.join("nodes").join(id.to_string());
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::write(folder.join(format!("{}node.details", config.prefix)), b"").unwrap();
    folder
}

#[test]
fn a_node_killed_before_it_was_monitored_is_removed_once_its_process_is_gone() {
    let (config, root) = isolated("unmonitored");
    let mut alive = std::process::Command::new("sleep")
        .arg("30")
        .spawn()
        .unwrap();
    let mut gone = std::process::Command::new("true").spawn().unwrap();
    gone.wait().unwrap();
    let of_alive = unmonitored_node(&config, &root, alive.id());
    let of_gone = unmonitored_node(&config, &root, gone.id());
    // Another prefix's file in a shared node folder is not this domain's to remove.
    let other = of_gone.join("other_node.details");
    std::fs::write(&other, b"").unwrap();

    let found = config.remove_dead_nodes().unwrap();
    assert_eq!(found.orphaned, 1, "{found:?}");
    assert!(of_alive.exists(), "nothing is removed under a live process");
    assert!(
        other.exists()
            && !of_gone
                .join(format!("{}node.details", config.prefix))
                .exists()
    );

    alive.kill().unwrap();
    alive.wait().unwrap();
    std::fs::remove_file(other).unwrap();
    let found = config.remove_dead_nodes().unwrap();
    assert_eq!(
        found.orphaned, 2,
        "the second folder, now empty, too: {found:?}"
    );
    assert!(!of_alive.exists() && !of_gone.exists());
    // Nothing is left that would keep the domain's counter from being removed.
    let node = config.node("fc").unwrap();
    drop(node);
    finish(&config, root);
}
