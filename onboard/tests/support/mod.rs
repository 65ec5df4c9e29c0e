//! A fake flight controller and ground station for the loop tests: onboard's [`Runner`] on
//! a thread of the test, the fake on the test's own thread, both on an isolated iceoryx2
//! prefix and root that are removed afterwards. Each test binary uses part of it.
#![allow(dead_code)]

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use onboard::config::Settings;
use onboard::runner::{Runner, Stop};
use planner_core::dynamics::{Dynamics, State};
use planner_core::mission::Mission;
use searchplan_link::contract::{
    new_run_id, PlannerStatus, Setpoint, StateFlags, UploadFrame, UploadReply, VehicleState,
    CONTRACT_VERSION,
};
use searchplan_link::services::{open_services, upload_publisher, LinkConfig, Services};

/// A mission of the repository.
/// The stack of a process's main thread on Linux by default (`ulimit -s`).
const MAIN_STACK_BYTES: usize = 8 << 20;

pub fn mission(name: &str) -> Mission {
    Mission::load(format!(
        "{}/../missions/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("a mission of the repository")
}

/// An iceoryx2 prefix and root of this test alone; on drop, what iceoryx2 keeps in the
/// shared-memory folder goes (once the test's nodes are gone) and the root is removed.
pub struct Isolated {
    pub link: LinkConfig,
    root: PathBuf,
}

impl Isolated {
    pub fn new(tag: &str) -> Self {
        let pid = std::process::id();
        let root = std::env::temp_dir().join(format!("searchplan-onboard-{tag}-{pid}"));
        std::fs::create_dir_all(&root).expect("a temp root");
        Self {
            link: LinkConfig {
                prefix: format!("sp_ob_{tag}_{pid}_"),
                root: Some(root.clone()),
            },
            root,
        }
    }
}

impl Drop for Isolated {
    fn drop(&mut self) {
        self.link.remove_leftovers().ok();
        std::fs::remove_dir_all(&self.root).ok();
    }
}

/// Onboard running on a thread.
pub struct Onboard {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Stop>>,
}

impl Onboard {
    /// Starts onboard with `settings` and `mission`; `before_run` runs on its thread first.
    pub fn start(
        settings: Settings,
        mission: Option<Mission>,
        before_run: impl FnOnce() + Send + 'static,
    ) -> Self {
        let (tx, rx) = mpsc::channel();
        // The stack of the main thread onboard's loop runs on (`ulimit -s`, 8 MiB), not a
        // spawned thread's 2 MiB: an unoptimised build copies the runner (167 kB, three
        // missions) through several frames, 2.1 MB in all since compound objects grew the
        // mission to 52 kB.
        let thread = std::thread::Builder::new()
            .stack_size(MAIN_STACK_BYTES)
            .spawn(move || {
                let mut runner = Runner::new(settings, mission).expect("onboard's services");
                tx.send(runner.stop_flag()).expect("the test waits");
                before_run();
                runner.run().expect("onboard's loop")
            })
            .expect("onboard's thread");
        let stop = rx.recv().expect("onboard started");
        Self {
            stop,
            thread: Some(thread),
        }
    }

    /// Stops onboard (it wakes up at its next event at the latest) and waits for it.
    pub fn stop(mut self, fc: &mut FakeFc) -> Stop {
        self.stop.store(true, Ordering::Relaxed);
        let thread = self.thread.take().expect("running");
        while !thread.is_finished() {
            fc.nudge();
            std::thread::sleep(Duration::from_millis(20));
        }
        thread.join().expect("onboard did not panic")
    }
}

impl Drop for Onboard {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

/// Settings for a test: `link`, defaults otherwise.
pub fn settings(link: &LinkConfig) -> Settings {
    Settings {
        link: link.clone(),
        ..Settings::default()
    }
}

/// The flight controller and ground side of the contract.
pub struct FakeFc {
    states: Publisher<ipc::Service, VehicleState, ()>,
    state_events: Notifier<ipc::Service>,
    setpoints: Subscriber<ipc::Service, Setpoint, ()>,
    setpoint_events: Listener<ipc::Service>,
    statuses: Subscriber<ipc::Service, PlannerStatus, ()>,
    uploads: Publisher<ipc::Service, [u8], ()>,
    upload_events: Notifier<ipc::Service>,
    replies: Subscriber<ipc::Service, UploadReply, ()>,
    _services: Services,
    _node: Node<ipc::Service>,
    pub sequence: u64,
    pub time_s: f64,
    pub state: State,
    pub flags: u32,
    /// The pictures acknowledged in the states ([`VehicleState::shots_taken`]).
    pub shots_taken: u32,
    /// The force reported applied ([`VehicleState::applied_force_n`]): the hover force of the
    /// paper's vehicle, then the force that gave the last move ([`FakeFc::move_to`]).
    pub applied_force_n: [f64; 3],
    /// This fake's run ([`VehicleState::run_id`]), which onboard must echo.
    pub run_id: u64,
    /// Every status received so far.
    pub status_log: Vec<PlannerStatus>,
}

/// The FC's state period, seconds (50 Hz).
pub const STATE_DT_S: f64 = 0.02;

impl FakeFc {
    pub fn new(link: &LinkConfig, start: State) -> Self {
        let node = link.node("fake_fc").expect("a node");
        let services = open_services(&node).expect("services");
        Self {
            states: services.state.data.publisher_builder().create().unwrap(),
            state_events: services.state.event.notifier_builder().create().unwrap(),
            setpoints: services
                .setpoint
                .data
                .subscriber_builder()
                .create()
                .unwrap(),
            setpoint_events: services.setpoint.event.listener_builder().create().unwrap(),
            statuses: services.status.data.subscriber_builder().create().unwrap(),
            uploads: upload_publisher(&services).unwrap(),
            upload_events: services.upload.event.notifier_builder().create().unwrap(),
            replies: services.reply.data.subscriber_builder().create().unwrap(),
            _services: services,
            _node: node,
            sequence: 0,
            time_s: 0.0,
            state: start,
            flags: StateFlags::LOCK_STEP,
            shots_taken: 0,
            applied_force_n: Dynamics::paper_evaluation().hover_input_n().into(),
            run_id: new_run_id(),
            status_log: Vec::new(),
        }
    }

    /// The current state as a message (the next sequence number).
    pub fn message(&mut self) -> VehicleState {
        self.sequence += 1;
        VehicleState {
            version: CONTRACT_VERSION,
            sequence: self.sequence,
            time_s: self.time_s,
            position_m: self.state.position_m.into(),
            velocity_mps: self.state.velocity_mps.into(),
            heading_rad: 0.0,
            flags: StateFlags(self.flags),
            shots_taken: self.shots_taken,
            applied_force_n: self.applied_force_n,
            run_id: self.run_id,
        }
    }

    /// Publishes `message` and notifies.
    pub fn publish(&mut self, message: VehicleState) {
        self.states.send_copy(message).unwrap();
        self.state_events.notify().unwrap();
    }

    /// Wakes onboard with a notification and no sample.
    pub fn nudge(&self) {
        self.state_events.notify().ok();
    }

    /// The next setpoint that `accept` takes, within `timeout`.
    pub fn setpoint_where(
        &mut self,
        timeout: Duration,
        mut accept: impl FnMut(&Setpoint) -> bool,
    ) -> Option<Setpoint> {
        let deadline = Instant::now() + timeout;
        loop {
            while let Some(sample) = self.setpoints.receive().unwrap() {
                if accept(sample.payload()) {
                    return Some(*sample.payload());
                }
            }
            let left = deadline.checked_duration_since(Instant::now())?;
            self.setpoint_events
                .timed_wait(|_| {}, left.min(Duration::from_millis(10)))
                .ok();
        }
    }

    /// Every setpoint received within `window`.
    pub fn setpoints_for(&mut self, window: Duration) -> Vec<Setpoint> {
        let mut out = Vec::new();
        self.setpoint_where(window, |s| {
            out.push(*s);
            false
        });
        out
    }

    /// Sends `message` and waits for the setpoint answering it (lock-step), which echoes
    /// the message's run id.
    pub fn exchange(&mut self, message: VehicleState) -> Setpoint {
        let (sequence, run_id) = (message.sequence, message.run_id);
        self.publish(message);
        let answer = self
            .setpoint_where(Duration::from_secs(30), |s| s.state_sequence == sequence)
            .unwrap_or_else(|| panic!("no setpoint answered state {sequence}"));
        assert_eq!(answer.run_id, run_id, "the answer to state {sequence}");
        answer
    }

    /// One lock-step exchange from the current state, then the vehicle moves for one state
    /// period along the setpoint (perfect tracking: eq `agent_dynamics` over the part of
    /// the step, from the setpoint's state under its force).
    pub fn fly(&mut self, dynamics: &Dynamics) -> Setpoint {
        let message = self.message();
        let setpoint = self.exchange(message);
        self.follow(&setpoint, dynamics);
        setpoint
    }

    /// Moves the vehicle one state period along `setpoint`.
    pub fn follow(&mut self, setpoint: &Setpoint, dynamics: &Dynamics) {
        let from = State {
            position_m: setpoint.position_m.into(),
            velocity_mps: setpoint.velocity_mps.into(),
        };
        let next = dynamics.advance(&from, &setpoint.force_n.into(), STATE_DT_S);
        self.move_to(next, STATE_DT_S, dynamics);
        self.time_s += STATE_DT_S;
    }

    /// Puts the vehicle at `next`, `h_s` after its state now, and reports the force that gives
    /// that move on `dynamics` (a perfect controller's, which also makes up any step onto a
    /// setpoint's state), so that onboard's estimate of the push stays at zero:
    /// `v' = e v + g (F - u_g) / m` ([`Dynamics::velocity_response`]).
    pub fn move_to(&mut self, next: State, h_s: f64, dynamics: &Dynamics) {
        let (ug, m) = (dynamics.gravity_force_n(), dynamics.mass_kg);
        let (decay, gain) = dynamics.velocity_response(h_s);
        let free = self.state.velocity_mps * decay;
        self.applied_force_n = (ug + (next.velocity_mps - free) * (m / gain)).into();
        self.state = next;
    }

    /// Reads the statuses published so far into [`FakeFc::status_log`]; the newest.
    pub fn latest_status(&mut self) -> Option<PlannerStatus> {
        while let Some(sample) = self.statuses.receive().unwrap() {
            self.status_log.push(*sample.payload());
        }
        self.status_log.last().copied()
    }

    /// Waits up to `timeout` for a status that `accept` takes, the newest one received so
    /// far included.
    pub fn status_where(
        &mut self,
        timeout: Duration,
        accept: impl Fn(&PlannerStatus) -> bool,
    ) -> Option<PlannerStatus> {
        let deadline = Instant::now() + timeout;
        let mut seen = self.status_log.len().saturating_sub(1);
        loop {
            self.latest_status();
            if let Some(s) = self.status_log[seen..].iter().find(|s| accept(s)) {
                return Some(*s);
            }
            seen = self.status_log.len();
            if Instant::now() > deadline {
                return None;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Sends raw upload bytes and waits for the reply to `id`.
    pub fn upload_raw(&mut self, payload: &[u8], id: u64) -> UploadReply {
        let loan = self
            .uploads
            .loan_slice_uninit(payload.len())
            .unwrap()
            .write_from_fn(|i| payload[i]);
        loan.send().unwrap();
        self.upload_events.notify().unwrap();
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            while let Some(sample) = self.replies.receive().unwrap() {
                if sample.payload().upload_id == id {
                    return *sample.payload();
                }
            }
            assert!(Instant::now() < deadline, "no reply to upload {id}");
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Uploads `mission` bytes framed with `id`.
    pub fn upload(&mut self, id: u64, mission: &[u8]) -> UploadReply {
        let frame = UploadFrame { id, mission };
        let mut bytes = vec![0; frame.len()];
        frame.write(&mut bytes);
        self.upload_raw(&bytes, id)
    }
}
