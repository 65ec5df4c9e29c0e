//! The services open from two nodes with one configuration, carry a state and an upload, and
//! stay apart from another prefix.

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
    let sample = subscriber.receive().unwrap().expect("a state");
    assert_eq!(*sample.payload(), state(7));
    assert!(sample.payload().flags.has(StateFlags::LOCK_STEP));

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

    drop((sample, received, uploads, subscriber, publisher));
    drop((fc_services, planner_services, fc, planner));
    std::fs::remove_dir_all(root).ok();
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
    std::fs::remove_dir_all(root_a).ok();
    std::fs::remove_dir_all(root_b).ok();
}
