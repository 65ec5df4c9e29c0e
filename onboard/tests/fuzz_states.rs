//! Fuzzing, on stable Rust (proptest; cargo-fuzz needs nightly), of what onboard does with
//! the states a flight controller sends: any bits in every field (NaN, infinities, another
//! contract version, unknown flags), times that run backwards or jump, sequence numbers that
//! jump. Two targets: the state check alone (`safety::check_state`), and whole streams of
//! states through the pilot's public intake (`Pilot::on_state`, `on_tick`, `on_silence`,
//! `take_status`), which plans its windows as in flight but with the smallest solve
//! onboard's options allow ([`settings`]). Neither may panic or hang, and
//! whatever onboard sends back must be a setpoint the flight controller can fly (finite,
//! a known mode) and a status with known codes.
//!
//! Inputs per target: proptest's `PROPTEST_CASES` (256 by default, the short run of
//! `.ci/run`); docs/results.md has the long run's command and figures.

use std::sync::OnceLock;
use std::time::Duration;

use cpu_time::ThreadTime;
use nalgebra::Vector3;
use onboard::config::Settings;
use onboard::pilot::Pilot;
use onboard::safety::{check_state, MAX_FORCE_N, MAX_SPEED_MPS, MAX_TIME_S};
use planner_core::geometry::Cuboid;
use planner_core::mission::Mission;
use proptest::prelude::*;
use searchplan_link::contract::{
    HoldReason, PlanSourceCode, PlannerMode, PlannerStatus, Setpoint, SetpointMode, StateFlags,
    VehicleState, CONTRACT_VERSION,
};

/// More CPU time than this for one state is a hang, seconds: a window's budget here is 5 ms
/// and a route is planned in milliseconds. The thread's CPU time, not the wall clock, so that
/// a busy machine is not taken for a hang (planner-core/tests/fuzz_mission.rs).
const HANG_S: f64 = 2.0;

/// Any f64, NaN and infinities included, or one of the values that find edges.
fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<u64>().prop_map(f64::from_bits),
        prop::sample::select(vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            -0.0,
            f64::MAX,
            f64::MIN_POSITIVE,
            1e-300,
        ]),
    ]
}

fn floats3() -> impl Strategy<Value = [f64; 3]> {
    [float(), float(), float()]
}

/// A state with any bits in every field.
fn any_state() -> impl Strategy<Value = VehicleState> {
    (
        prop_oneof![Just(CONTRACT_VERSION), any::<u16>()],
        any::<u64>(),
        float(),
        floats3(),
        floats3(),
        float(),
        any::<u32>(),
        any::<u32>(),
        floats3(),
        any::<u64>(),
    )
        .prop_map(
            |(version, sequence, time_s, p, v, heading, flags, shots, force, run_id)| {
                VehicleState {
                    version,
                    sequence,
                    time_s,
                    position_m: p,
                    velocity_mps: v,
                    heading_rad: heading,
                    flags: StateFlags(flags),
                    shots_taken: shots,
                    applied_force_n: force,
                    run_id,
                }
            },
        )
}

/// One step of a stream: a plausible state (in the world near the start, the clock moved by
/// one of the steps that matter, the sequence by one or a jump), or any state at all; and
/// what else happens before the next one.
#[derive(Debug, Clone)]
enum Step {
    Plausible {
        offset_m: [f64; 3],
        velocity_mps: [f64; 3],
        dt_s: f64,
        sequence_jump: u64,
        lock_step: bool,
        shots_taken: u32,
    },
    Any(VehicleState),
    Tick,
    Silence,
}

fn step() -> impl Strategy<Value = Step> {
    prop_oneof![
        6 => (
            [-20.0..20.0f64, -20.0..20.0, -10.0..10.0],
            [-15.0..15.0f64, -15.0..15.0, -15.0..15.0],
            prop::sample::select(vec![0.02, 0.02, 0.02, 0.0, -0.02, -5.0, 1.0, 100.0, 1e9]),
            prop::sample::select(vec![1u64, 1, 1, 0, 2, 1000, u64::MAX / 2]),
            any::<bool>(),
            0..20u32,
        )
            .prop_map(|(offset_m, velocity_mps, dt_s, sequence_jump, lock_step, shots_taken)| {
                Step::Plausible {
                    offset_m,
                    velocity_mps,
                    dt_s,
                    sequence_jump,
                    lock_step,
                    shots_taken,
                }
            }),
        2 => any_state().prop_map(Step::Any),
        1 => Just(Step::Tick),
        1 => Just(Step::Silence),
    ]
}

/// A setpoint the flight controller can fly: a known mode and finite numbers.
fn flyable(s: &Setpoint) -> Result<(), TestCaseError> {
    prop_assert_eq!(s.version, CONTRACT_VERSION);
    prop_assert!(SetpointMode::try_from(s.mode).is_ok(), "mode {}", s.mode);
    let numbers = [s.time_s, s.heading_rad]
        .into_iter()
        .chain(s.position_m)
        .chain(s.velocity_mps)
        .chain(s.force_n)
        .chain(s.camera_axis);
    for x in numbers {
        prop_assert!(x.is_finite(), "{s:?}");
    }
    Ok(())
}

/// A status with known codes.
fn known_codes(s: &PlannerStatus) -> Result<(), TestCaseError> {
    prop_assert!(PlannerMode::try_from(s.mode).is_ok(), "{s:?}");
    prop_assert!(HoldReason::try_from(s.hold_reason).is_ok(), "{s:?}");
    prop_assert!(PlanSourceCode::try_from(s.plan_source).is_ok(), "{s:?}");
    Ok(())
}

/// The mission every stream flies, loaded once (loading it is not what is fuzzed here; the
/// mission file has its own target in `planner-core/tests/fuzz_mission.rs`).
fn mission() -> Mission {
    static MISSION: OnceLock<Mission> = OnceLock::new();
    MISSION
        .get_or_init(|| {
            Mission::load(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../missions/paper-face-side.toml"
            ))
            .expect("the mission loads")
        })
        .clone()
}

/// Onboard's settings with the smallest window solve its options allow (`--window-steps 2`,
/// `--max-nodes 1`, a 5 ms budget), so that a stream of many periods runs fast. What is
/// fuzzed is the pilot's handling of states and what it sends, not the plans' quality: a
/// window that stops at its node or time limit flies its incumbent or its fallback (shifted
/// plan, braking), and those are sent as they would be in flight (docs/results.md, "Fuzzing
/// on stable Rust").
fn settings() -> Settings {
    let mut settings = Settings {
        budget_share: 0.005,
        state_timeout: Duration::from_millis(1),
        ..Settings::default()
    };
    settings.horizon.window.steps = 2;
    settings.horizon.max_nodes = 1;
    settings
}

proptest! {
    /// The state check trusts a state only when its version is this one's, every number is
    /// finite and within what a vehicle has, and the position is in the world, and tells
    /// which of these failed first.
    #[test]
    fn the_state_check_trusts_only_finite_states_of_this_version_in_the_world(
        message in any_state()
    ) {
        let world = Cuboid::new(Vector3::zeros(), Vector3::new(400.0, 400.0, 100.0)).unwrap();
        let trusted = [message.time_s, message.heading_rad]
            .into_iter()
            .chain(message.position_m)
            .chain(message.velocity_mps)
            .chain(message.applied_force_n)
            .all(f64::is_finite)
            && message.time_s.abs() <= MAX_TIME_S
            && message.velocity_mps.iter().all(|v| v.abs() <= MAX_SPEED_MPS)
            && message.applied_force_n.iter().all(|f| f.abs() <= MAX_FORCE_N);
        match check_state(&message, &world) {
            Ok(state) => {
                prop_assert_eq!(message.version, CONTRACT_VERSION);
                prop_assert!(trusted);
                prop_assert!(world.contains_closed(&state.position_m));
            }
            Err(HoldReason::VersionMismatch) => prop_assert_ne!(message.version, CONTRACT_VERSION),
            Err(HoldReason::InvalidState) => prop_assert!(!trusted),
            Err(HoldReason::OutOfWorld) => prop_assert!(trusted),
            Err(other) => prop_assert!(false, "unexpected reason {other:?}"),
        }
    }

    /// A stream of states, ticks and silences: no panic, no hang, and every setpoint and
    /// status sent is one the flight controller can use.
    #[test]
    fn a_stream_of_any_states_gives_flyable_setpoints_and_known_statuses(
        steps in proptest::collection::vec(step(), 1..24)
    ) {
        let mission = mission();
        let start = mission.start.position_m;
        let mut pilot = Pilot::new(&settings(), Some(mission));
        let (mut time_s, mut sequence) = (0.0f64, 0u64);
        let mut sent = Vec::new();
        for step in &steps {
            let started = ThreadTime::now();
            let mut stream = |s: Setpoint| sent.push(s);
            match step {
                Step::Plausible { offset_m, velocity_mps, dt_s, sequence_jump, lock_step, shots_taken } => {
                    time_s += dt_s;
                    sequence = sequence.wrapping_add(*sequence_jump);
                    let message = VehicleState {
                        version: CONTRACT_VERSION,
                        sequence,
                        time_s,
                        position_m: (start + Vector3::from(*offset_m)).into(),
                        velocity_mps: *velocity_mps,
                        heading_rad: 0.0,
                        flags: StateFlags(if *lock_step { StateFlags::LOCK_STEP } else { 0 }),
                        shots_taken: *shots_taken,
                        applied_force_n: [0.0, 0.0, 32.9],
                        run_id: 1,
                    };
                    if let Some(s) = pilot.on_state(&message, &mut stream) {
                        sent.push(s);
                    }
                }
                Step::Any(message) => {
                    if let Some(s) = pilot.on_state(message, &mut stream) {
                        sent.push(s);
                    }
                }
                Step::Tick => sent.extend(pilot.on_tick()),
                Step::Silence => pilot.on_silence(),
            }
            let took = started.elapsed().as_secs_f64();
            prop_assert!(took < HANG_S, "{step:?} took {took:.2} s of CPU");
            if let Some(status) = pilot.take_status() {
                known_codes(&status)?;
            }
        }
        for s in &sent {
            flyable(s)?;
        }
        known_codes(&pilot.status())?;
    }
}
