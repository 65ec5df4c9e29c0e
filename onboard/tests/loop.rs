//! onboard's loop against a fake flight controller over iceoryx2: lock-step answers, holds
//! on a silent FC and on bad states with the resume after them, and mission uploads.

mod support;

use std::time::{Duration, Instant};

use planner_core::dynamics::{Dynamics, State};
use planner_core::limits::MAX_MISSION_BYTES;
use planner_core::route::plan_route;
use searchplan_link::contract::{
    HoldReason, PlannerMode, PlannerStatus, Setpoint, SetpointMode, VehicleState, CONTRACT_VERSION,
};
use support::{mission, settings, FakeFc, Isolated, Onboard};

/// A change to a good state message, and the hold reason it must give.
type Fault = (fn(&mut VehicleState), HoldReason);

fn mode_and_reason(s: &PlannerStatus) -> (PlannerMode, HoldReason) {
    (s.mode().unwrap(), s.hold_reason().unwrap())
}

/// A hold at `position` with zero velocity and the hover input.
fn assert_hold(s: &Setpoint, position: [f64; 3], d: &Dynamics) {
    assert_eq!(s.mode(), Ok(SetpointMode::Hold), "{s:?}");
    assert_eq!(s.position_m, position);
    assert_eq!(s.velocity_mps, [0.0; 3]);
    assert_eq!(s.force_n, <[f64; 3]>::from(d.hover_input_n()));
}

#[test]
fn lock_step_answers_every_state_once_with_its_sequence() {
    let iso = Isolated::new("lockstep");
    let m = mission("paper-face-front");
    let d = m.dynamics;
    let onboard = Onboard::start(settings(&iso.link), Some(m.clone()), || {});
    let mut fc = FakeFc::new(&iso.link, m.start);
    let mut last_sequence = None;
    for _ in 0..150 {
        let message = fc.message();
        fc.publish(message);
        // The first setpoint after a state must be its answer: an extra one would show here.
        let setpoint = fc
            .setpoint_where(Duration::from_secs(30), |_| true)
            .expect("an answer");
        assert_eq!(setpoint.state_sequence, message.sequence);
        assert_eq!(setpoint.time_s, message.time_s);
        assert_eq!(setpoint.version, CONTRACT_VERSION);
        assert_eq!(setpoint.mode(), Ok(SetpointMode::Track));
        if let Some(previous) = last_sequence {
            assert_eq!(setpoint.sequence, previous + 1);
        }
        last_sequence = Some(setpoint.sequence);
        fc.follow(&setpoint, &d);
    }
    assert!(
        fc.setpoints_for(Duration::from_millis(300)).is_empty(),
        "no setpoint without a state in lock-step"
    );
    // Periods at FC times 0, 1, 2 (150 states of 0.02 s end at 2.98 s).
    let status = fc.latest_status().expect("statuses");
    assert_eq!(status.periods, 3);
    assert_eq!(
        mode_and_reason(&status),
        (PlannerMode::Searching, HoldReason::None)
    );
    assert!(status.targets_total > 0);
    assert!(fc
        .status_log
        .iter()
        .any(|s| s.mode() == Ok(PlannerMode::WaitingForState)));
    onboard.stop(&mut fc);
}

#[test]
fn a_silent_fc_gets_hold_setpoints_and_planning_resumes_when_states_return() {
    let iso = Isolated::new("stale");
    let m = mission("paper-face-front");
    let d = m.dynamics;
    let mut s = settings(&iso.link);
    s.state_timeout = Duration::from_millis(200);
    // Short solves keep this test about the silence (setpoints during a solve: below).
    s.budget_share = 0.1;
    let onboard = Onboard::start(s, Some(m.clone()), || {});
    let mut fc = FakeFc::new(&iso.link, m.start);
    fc.flags = 0; // real time: setpoints at 20 Hz of wall time
    let begin = Instant::now();
    let stream = |fc: &mut FakeFc, for_s: f64| {
        let until = Instant::now() + Duration::from_secs_f64(for_s);
        let mut received = Vec::new();
        let mut sent = [0.0; 3];
        while Instant::now() < until {
            let now = begin.elapsed().as_secs_f64();
            if let Some(last) = received.last() {
                fc.move_to(tracked(last), now - fc.time_s, &m.dynamics);
            }
            fc.time_s = now;
            let message = fc.message();
            sent = message.position_m;
            fc.publish(message);
            received.extend(fc.setpoints_for(Duration::from_millis(20)));
        }
        (received, sent)
    };
    // Route planning and the first period take their time: stream until tracking.
    let (mut flying, _) = stream(&mut fc, 1.0);
    while flying.is_empty() && begin.elapsed() < Duration::from_secs(30) {
        flying = stream(&mut fc, 0.5).0;
    }
    let (tracked, last_good) = stream(&mut fc, 1.0);
    assert!(
        (10..=30).contains(&tracked.len()),
        "about 20 setpoints a second: {}",
        tracked.len()
    );
    assert!(tracked.iter().all(|s| s.mode() == Ok(SetpointMode::Track)));

    // Silence: hold at the last good position, at the setpoint rate.
    fc.status_where(Duration::from_secs(2), |s| {
        mode_and_reason(s) == (PlannerMode::SafeHold, HoldReason::StaleState)
    })
    .expect("a status saying the FC is silent");
    fc.setpoints_for(Duration::ZERO); // those sent before the hold
    let holds = fc.setpoints_for(Duration::from_secs(1));
    assert!(
        holds.len() >= 10,
        "hold setpoints keep coming: {}",
        holds.len()
    );
    for h in &holds {
        assert_hold(h, last_good, &d);
    }

    // States again: planning resumes from where the vehicle is.
    let (resumed, _) = stream(&mut fc, 1.0);
    fc.status_where(Duration::from_secs(5), |s| {
        mode_and_reason(s) == (PlannerMode::Searching, HoldReason::None)
    })
    .expect("searching again");
    let last = resumed.last().expect("setpoints after the resume");
    assert_eq!(last.mode(), Ok(SetpointMode::Track));
    onboard.stop(&mut fc);
}

#[test]
fn bad_states_give_holds_at_the_last_good_position_with_their_reasons() {
    let iso = Isolated::new("bad");
    let m = mission("paper-face-front");
    let d = m.dynamics;
    let onboard = Onboard::start(settings(&iso.link), Some(m.clone()), || {});
    let mut fc = FakeFc::new(&iso.link, m.start);
    for _ in 0..59 {
        fc.fly(&d);
    }
    let message = fc.message();
    let last_good = message.position_m;
    let answer = fc.exchange(message);
    fc.follow(&answer, &d);
    let faults: [Fault; 4] = [
        (|s| s.position_m[0] = f64::NAN, HoldReason::InvalidState),
        (
            |s| s.velocity_mps[2] = f64::INFINITY,
            HoldReason::InvalidState,
        ),
        (|s| s.position_m[2] = 1e4, HoldReason::OutOfWorld),
        (
            |s| s.version = CONTRACT_VERSION + 1,
            HoldReason::VersionMismatch,
        ),
    ];
    for (fault, reason) in faults {
        let mut message = fc.message();
        fault(&mut message);
        let answer = fc.exchange(message);
        assert_hold(&answer, last_good, &d);
        fc.status_where(Duration::from_secs(2), |s| {
            mode_and_reason(s) == (PlannerMode::SafeHold, reason)
        })
        .unwrap_or_else(|| panic!("a status saying {reason:?}"));
    }
    // A good state: tracking again, planned from it at once.
    let periods = fc.latest_status().unwrap().periods;
    let answer = fc.fly(&d);
    assert_eq!(answer.mode(), Ok(SetpointMode::Track));
    let status = fc
        .status_where(Duration::from_secs(2), |s| s.periods > periods)
        .expect("a period from the good state");
    assert_eq!(
        mode_and_reason(&status),
        (PlannerMode::Searching, HoldReason::None)
    );
    onboard.stop(&mut fc);
}

#[test]
fn malformed_uploads_are_refused_and_the_mission_flies_on() {
    let iso = Isolated::new("upload");
    let m = mission("paper-face-front");
    let d = m.dynamics;
    let onboard = Onboard::start(settings(&iso.link), Some(m.clone()), || {});
    let mut fc = FakeFc::new(&iso.link, m.start);
    for _ in 0..30 {
        fc.fly(&d);
    }
    let before = fc.latest_status().unwrap();

    let garbage = fc.upload(7, &[0xFF; 40]);
    assert_eq!((garbage.upload_id, garbage.accepted), (7, 0));
    assert!(
        garbage.text().contains("not a mission upload"),
        "{}",
        garbage.text()
    );

    let short = fc.upload_raw(&[1, 2, 3], 0);
    assert_eq!(short.accepted, 0);
    assert!(short.text().contains("shorter"), "{}", short.text());

    let mut spec = m.spec().clone();
    spec.vehicle.mass_kg = -3.0;
    let mut buf = [0u8; MAX_MISSION_BYTES];
    let invalid = postcard::to_slice(&spec, &mut buf).unwrap().to_vec();
    let refused = fc.upload(8, &invalid);
    assert_eq!((refused.upload_id, refused.accepted), (8, 0));
    assert!(
        refused.text().contains("vehicle.mass_kg"),
        "{}",
        refused.text()
    );

    // The running mission is untouched: same route, tracking, periods going on.
    for _ in 0..60 {
        assert_eq!(fc.fly(&d).mode(), Ok(SetpointMode::Track));
    }
    let after = fc.latest_status().unwrap();
    assert_eq!(after.targets_total, before.targets_total);
    assert!(after.periods > before.periods);
    assert_eq!(
        mode_and_reason(&after),
        (PlannerMode::Searching, HoldReason::None)
    );

    // A valid upload is accepted and flown from here.
    let other = mission("paper-q09");
    let mut buf = [0u8; MAX_MISSION_BYTES];
    let bytes = other.encode(&mut buf).unwrap().to_vec();
    let accepted = fc.upload(9, &bytes);
    assert_eq!((accepted.upload_id, accepted.accepted), (9, 1));
    assert_eq!(accepted.text(), other.name());
    assert_eq!(fc.fly(&d).mode(), Ok(SetpointMode::Track));
    let status = fc
        .status_where(Duration::from_secs(5), |s| s.periods > after.periods)
        .expect("a period of the new mission");
    assert_eq!(status.targets_total, 36);
    onboard.stop(&mut fc);
}

#[test]
fn a_target_reached_owes_a_picture_that_every_setpoint_carries_until_acknowledged() {
    let iso = Isolated::new("camera");
    let m = mission("paper-face-front");
    let d = m.dynamics;
    // The vehicle starts in a region of the route: the first state triggers the camera.
    let route = plan_route(&m).unwrap();
    let region = route.targets[route.targets.len() / 2].region;
    let onboard = Onboard::start(settings(&iso.link), Some(m.clone()), || {});
    let mut fc = FakeFc::new(&iso.link, State::at_rest(region.center()));
    // The flight controller took 5 pictures before (for an onboard since restarted): the
    // numbers go on from there.
    fc.shots_taken = 5;
    let shot = fc.fly(&d);
    // The south face: the camera looks north (+y), and so does the heading.
    assert_eq!(shot.camera_shot, 6);
    assert_eq!(shot.camera_axis, [0.0, 1.0, 0.0]);
    assert!((shot.heading_rad - core::f64::consts::FRAC_PI_2).abs() < 1e-12);
    let status = fc
        .status_where(Duration::from_secs(5), |s| s.targets_visited == 1)
        .expect("the target counted as visited");
    assert_eq!(status.targets_total as usize, route.targets.len());
    assert_eq!((status.pictures_owed, status.pictures_refused), (1, 0));
    // Until the states acknowledge it, the picture rides on every setpoint (as if the
    // ones before were lost), with its heading.
    for _ in 0..10 {
        let again = fc.fly(&d);
        assert_eq!((again.camera_shot, again.camera_axis), (6, [0.0, 1.0, 0.0]));
        assert_eq!(again.heading_rad, shot.heading_rad);
    }
    // Acknowledged: no setpoint carries it any more.
    fc.shots_taken = 6;
    // 1.2 s of states: a period, and its status, after the acknowledgement.
    for _ in 0..60 {
        assert_eq!(fc.fly(&d).camera_shot, 0);
    }
    let after = fc.latest_status().unwrap();
    assert!(after.periods > status.periods);
    assert_eq!((after.pictures_owed, after.pictures_refused), (0, 0));
    onboard.stop(&mut fc);
}

/// One onboard across two runs of the flight controller: the second run is a new vehicle
/// start, so its flight is a new one (no target counted as searched, the first run's
/// picture not resumed from the journal) and the journal is rewritten for the new run
/// (docs/design.md §10). A restart of onboard under the same run resumes instead
/// (`tests/tests/faults.rs`).
#[test]
fn a_new_flight_controller_run_starts_a_new_flight_not_the_old_one_resumed() {
    let iso = Isolated::new("newrun");
    let m = mission("paper-face-front");
    let d = m.dynamics;
    let route = plan_route(&m).unwrap();
    let region = route.targets[route.targets.len() / 2].region;
    let journal = iso.link.root.clone().unwrap().join("progress");
    let mut s = settings(&iso.link);
    s.progress = Some(journal.clone());
    let onboard = Onboard::start(s, Some(m.clone()), || {});
    // The first run starts in a region of the route: its picture is taken.
    let mut fc = FakeFc::new(&iso.link, State::at_rest(region.center()));
    assert_eq!(fc.fly(&d).camera_shot, 1);
    fc.shots_taken = 1;
    for _ in 0..5 {
        fc.fly(&d);
    }
    let first = fc
        .status_where(Duration::from_secs(5), |s| {
            s.targets_visited == 1 && s.pictures_owed == 0
        })
        .expect("the first run's picture taken");
    let text = std::fs::read_to_string(&journal).unwrap();
    assert!(
        text.contains(&format!("\nrun {:016x}\n", fc.run_id)),
        "{text}"
    );
    assert_eq!(text.matches("\ncube ").count(), 1, "{text}");
    // The flight controller starts again: a new run, its clock, sequence and count of
    // pictures from 0, the vehicle at the mission's start.
    fc.run_id = searchplan_link::contract::new_run_id();
    (fc.time_s, fc.sequence, fc.shots_taken) = (0.0, 0, 0);
    fc.state = m.start;
    fc.applied_force_n = d.hover_input_n().into();
    for _ in 0..60 {
        // Each answer echoes the new run ([`FakeFc::exchange`]).
        assert_eq!(fc.fly(&d).mode(), Ok(SetpointMode::Track));
    }
    let second = fc
        .status_where(Duration::from_secs(5), |s| s.periods > first.periods)
        .expect("periods of the new run");
    assert_eq!(
        (second.targets_visited, second.targets_total),
        (0, first.targets_total),
        "a new flight, nothing of the first run's counted as searched"
    );
    let text = std::fs::read_to_string(&journal).unwrap();
    assert!(
        text.contains(&format!("\nrun {:016x}\n", fc.run_id)),
        "{text}"
    );
    assert_eq!(text.matches("\ncube ").count(), 0, "{text}");
    onboard.stop(&mut fc);
}

/// Settings whose windows take long to solve: long windows with several targets and
/// obstacles, most of `dT` to solve them in.
fn long_solves(iso: &Isolated) -> onboard::config::Settings {
    let mut s = settings(&iso.link);
    s.budget_share = 0.9;
    s.horizon.window.steps = 30;
    s.horizon.window.targets = 4;
    s.horizon.window.obstacles = 3;
    s.horizon.max_nodes = u64::MAX;
    s.horizon.rel_gap = 1e-9;
    s
}

#[test]
fn real_time_setpoints_keep_coming_during_a_long_solve() {
    let iso = Isolated::new("stream");
    let m = mission("city-block");
    let s = long_solves(&iso);
    let interval = s.setpoint_interval;
    let onboard = Onboard::start(s, Some(m.clone()), || {});
    let mut fc = FakeFc::new(&iso.link, m.start);
    fc.flags = 0; // real time
    let begin = Instant::now();
    // States at 50 Hz of wall time (the FC's clock is the wall's); every setpoint with the
    // wall time it arrived; the vehicle follows the last one.
    let mut arrivals: Vec<(Instant, Setpoint)> = Vec::new();
    let run = |fc: &mut FakeFc, arrivals: &mut Vec<(Instant, Setpoint)>, for_s: f64| {
        let until = Instant::now() + Duration::from_secs_f64(for_s);
        while Instant::now() < until {
            let now = begin.elapsed().as_secs_f64();
            if let Some((_, last)) = arrivals.last() {
                fc.move_to(tracked(last), now - fc.time_s, &m.dynamics);
            }
            fc.time_s = now;
            let message = fc.message();
            fc.publish(message);
            fc.setpoint_where(Duration::from_millis(20), |s| {
                arrivals.push((Instant::now(), *s));
                false
            });
        }
    };
    // Route planning and the first period take their time: stream until tracking.
    while arrivals.is_empty() && begin.elapsed() < Duration::from_secs(60) {
        run(&mut fc, &mut arrivals, 0.2);
    }
    assert!(!arrivals.is_empty(), "no setpoint");
    let periods_before = fc.latest_status().expect("statuses").periods;
    let measured_from = arrivals.len();
    let from = Instant::now();
    run(&mut fc, &mut arrivals, 4.0);
    let measured = &arrivals[measured_from..];
    let gaps: Vec<Duration> = measured
        .windows(2)
        .map(|w| w[1].0.duration_since(w[0].0))
        .collect();
    let max_gap = gaps.iter().max().copied().unwrap_or_default();
    let first_gap = measured.first().map(|(t, _)| t.duration_since(from));
    fc.latest_status();
    let solves: Vec<f64> = fc
        .status_log
        .iter()
        .filter(|st| st.periods > periods_before)
        .map(|st| st.last_solve_ms)
        .collect();
    let longest = solves.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "{} setpoints in 4 s, max gap {:.1} ms (first after {first_gap:?}), solves {solves:.0?} ms",
        measured.len(),
        max_gap.as_secs_f64() * 1e3
    );
    assert!(
        longest > 300.0,
        "a solve long enough to test the stream: {solves:?} ms"
    );
    assert!(
        max_gap < Duration::from_millis(250),
        "max gap {max_gap:?} at an interval of {interval:?}"
    );
    assert!(
        (60..=100).contains(&measured.len()),
        "about 20 setpoints a second: {}",
        measured.len()
    );
    assert!(measured
        .iter()
        .all(|(_, s)| s.mode() == Ok(SetpointMode::Track)));
    // One stream: sequence numbers go up by one.
    for w in measured.windows(2) {
        assert_eq!(w[1].1.sequence, w[0].1.sequence + 1, "{:?}", w[1].1);
    }
    onboard.stop(&mut fc);
}

#[test]
fn lock_step_answers_every_state_once_through_long_solves() {
    let iso = Isolated::new("lockslow");
    let m = mission("paper-two-objects");
    let d = m.dynamics;
    let onboard = Onboard::start(long_solves(&iso), Some(m.clone()), || {});
    let mut fc = FakeFc::new(&iso.link, m.start);
    let mut last_sequence = None;
    let mut longest = Duration::ZERO;
    // Periods at FC times 0, 1, 2.
    for _ in 0..101 {
        let message = fc.message();
        let sent = Instant::now();
        fc.publish(message);
        // The first setpoint after a state must be its answer: one streamed during the solve
        // would show here.
        let setpoint = fc
            .setpoint_where(Duration::from_secs(30), |_| true)
            .expect("an answer");
        longest = longest.max(sent.elapsed());
        assert_eq!(setpoint.state_sequence, message.sequence);
        assert_eq!(setpoint.time_s, message.time_s);
        if let Some(previous) = last_sequence {
            assert_eq!(setpoint.sequence, previous + 1);
        }
        last_sequence = Some(setpoint.sequence);
        fc.follow(&setpoint, &d);
    }
    assert!(fc.setpoints_for(Duration::from_millis(300)).is_empty());
    let status = fc.latest_status().expect("statuses");
    assert_eq!(status.periods, 3);
    eprintln!("longest answer {longest:?}");
    onboard.stop(&mut fc);
}

#[test]
fn a_vehicle_that_never_moves_is_aborted_as_overpowered_before_any_escalation() {
    // A flight controller that takes the setpoints and never moves the vehicle (a vehicle
    // pinned down, or an FC that is not flying them): no target is reached, the time to go
    // never falls, and the vehicle is off every plan the same way, by the whole of the
    // plan's first period. onboard must say so and end in a final hold with the reason,
    // before the progress monitor's first escalation (8 periods).
    let iso = Isolated::new("stuck");
    let m = mission("paper-face-side");
    let onboard = Onboard::start(settings(&iso.link), Some(m.clone()), || {});
    let mut fc = FakeFc::new(&iso.link, m.start);
    let states_per_period = (m.dynamics.dt_s / support::STATE_DT_S).round() as usize;
    let mut answer = None;
    let mut aborted_at_period = None;
    for _ in 0..20 * states_per_period {
        let message = fc.message();
        answer = Some(fc.exchange(message));
        fc.time_s += support::STATE_DT_S;
        if let Some(status) = fc.latest_status() {
            assert_eq!(status.escalation, 0, "escalated before the abort");
            if aborted_at_period.is_none() && mode_and_reason(&status).0 == PlannerMode::SafeHold {
                aborted_at_period = Some(status.periods);
            }
        }
    }
    let status = fc.latest_status().expect("statuses");
    assert_eq!(
        mode_and_reason(&status),
        (PlannerMode::SafeHold, HoldReason::Overpowered)
    );
    let period = aborted_at_period.expect("aborted");
    assert!(
        (onboard::push::pushed_periods(m.dynamics.dt_s) as u64..8).contains(&period),
        "aborted at period {period}"
    );
    assert_eq!(status.targets_visited, 0);
    // The hold is where the vehicle is, and it is final: states keep coming, it stays.
    assert_hold(&answer.unwrap(), m.start.position_m.into(), &m.dynamics);
    onboard.stop(&mut fc);
}

/// The state a setpoint asks for.
fn tracked(setpoint: &Setpoint) -> State {
    State {
        position_m: setpoint.position_m.into(),
        velocity_mps: setpoint.velocity_mps.into(),
    }
}
