//! The link's figures of `report.json` (`fly` only, under `link`): how the flight
//! controller and onboard talked, why the flight ended, the failsafe, the pictures and the
//! tracking error.

use serde::Serialize;

use super::planning::Quantiles;

/// Why a flight ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The planner said Done and the vehicle rests in the goal.
    Done,
    /// The time limit.
    TimeLimit,
    /// The child onboard died; the failsafe held.
    OnboardDied,
    /// SIGINT or SIGTERM.
    Interrupted,
    /// onboard aborted the flight: no progress at its highest escalation, or the vehicle
    /// overpowered.
    PlannerAborted,
    /// The vehicle went below the ground.
    Crashed,
}

/// Figures of the link, for `report.json` under `link`.
#[derive(Debug, Clone, Serialize)]
pub struct LinkFigures {
    /// Lock-step or real time.
    pub lock_step: bool,
    /// Why the flight ended.
    pub end: EndReason,
    /// Wall time from a state's publish to the setpoint answering it (lock-step), ms.
    pub round_trip_ms: Quantiles,
    /// Wall time between consecutive setpoints received, ms.
    pub setpoint_gap_ms: Quantiles,
    /// Longest FC time without a setpoint received, seconds.
    pub setpoint_gap_fc_max_s: f64,
    /// States published.
    pub states_published: u64,
    /// States lost on purpose (`--drop-rate`).
    pub states_dropped: u64,
    /// Setpoints received.
    pub setpoints_received: u64,
    /// Setpoints lost on purpose (`--drop-rate`).
    pub setpoints_dropped: u64,
    /// Setpoints refused (version, mode, non-finite).
    pub setpoints_refused: u64,
    /// Setpoints of another run of the flight controller (their `run_id` is not this
    /// run's): answers to an earlier run's states, counted and not flown.
    pub setpoints_other_run: u64,
    /// States whose answer did not come within the lock-step wait.
    pub lock_step_timeouts: u64,
    /// The FC times of the first of them (up to 8), seconds: where to look in onboard's log.
    pub lock_step_timeouts_at_s: Vec<f64>,
    /// Statuses received.
    pub statuses: u64,
    /// Hold reasons seen in statuses (names), in order of first appearance.
    pub hold_reasons_seen: Vec<String>,
    /// Planner modes seen in statuses (names), in order of first appearance.
    pub modes_seen: Vec<String>,
    /// Failsafe holds of the FC.
    pub failsafe: FailsafeFigures,
    /// The camera's pictures, as the FC and onboard count them.
    pub pictures: PictureFigures,
    /// The FC's tracking error over the ticks that flew a Track setpoint.
    pub tracking: TrackingFigures,
    /// FC time of the end, seconds.
    pub end_time_s: f64,
    /// Wall time of the flight, seconds.
    pub wall_s: f64,
    /// The simulated autopilot's MAVLink side (`--link mavlink` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mavlink: Option<MavlinkFigures>,
}

/// What the simulated autopilot heard over MAVLink (`host-sim fly --link mavlink`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct MavlinkFigures {
    /// Messages received from the bridge.
    pub messages_received: u64,
    /// Datagrams that were not (wholly) MAVLink v2.
    pub garbage_datagrams: u64,
    /// Setpoints older than one already received (re-sends that crossed a newer one): not
    /// flown.
    pub setpoints_stale: u64,
    /// Setpoints in a frame other than `MAV_FRAME_LOCAL_NED`: not flown.
    pub setpoints_refused: u64,
    /// `MAV_CMD_IMAGE_START_CAPTURE` commands received (retries included).
    pub capture_commands: u64,
    /// `MAV_CMD_DO_SET_MODE` requests received.
    pub mode_requests: u64,
    /// Setpoints received before the first mode request (PX4 enters offboard only with
    /// setpoints already streaming).
    pub setpoints_before_mode_request: Option<u64>,
}

/// The FC's failsafe holds.
#[derive(Debug, Clone, Serialize)]
pub struct FailsafeFigures {
    /// Times it engaged.
    pub engaged: u32,
    /// FC time of the first engagement, seconds.
    pub first_engaged_s: Option<f64>,
    /// FC time spent in it, seconds.
    pub held_s: f64,
    /// Largest distance from the hold point while holding, metres (braking included).
    pub max_excursion_m: f64,
    /// Largest distance from the hold point from 5 s after engaging, metres.
    pub max_drift_after_5s_m: f64,
}

/// The pictures: taken by the FC, and onboard's account in its last status.
#[derive(Debug, Clone, Default, Serialize)]
pub struct PictureFigures {
    /// Pictures the FC took (its `shots_taken` at the end).
    pub taken: u32,
    /// Pictures onboard still owed in its last status (triggered, not acknowledged).
    pub owed_at_end: u32,
    /// Pictures onboard refused (too many unacknowledged), by its last status.
    pub refused: u32,
}

impl LinkFigures {
    /// A line for a person.
    pub fn summary(&self) -> String {
        format!(
            "  link: {}, end {:?} at {:.2} s; round trip {:.2} / {:.2} ms (median / p99), \
             setpoint gaps max {:.0} ms wall, {:.2} s FC; {} lock-step timeouts; failsafe \
             engaged {} times ({:.1} s); pictures {} taken, {} owed at the end, {} refused; \
             tracking error {:.2} / {:.2} / {:.2} m (median / p99 / max)\n",
            if self.lock_step {
                "lock-step"
            } else {
                "real time"
            },
            self.end,
            self.end_time_s,
            self.round_trip_ms.median,
            self.round_trip_ms.p99,
            self.setpoint_gap_ms.max,
            self.setpoint_gap_fc_max_s,
            self.lock_step_timeouts,
            self.failsafe.engaged,
            self.failsafe.held_s,
            self.pictures.taken,
            self.pictures.owed_at_end,
            self.pictures.refused,
            self.tracking.median_m,
            self.tracking.p99_m,
            self.tracking.max_m,
        )
    }
}

/// The tracking error over the ticks that flew a Track setpoint: the distance between the
/// target position given to the controller and the vehicle's true position, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrackingFigures {
    /// Median, metres.
    pub median_m: f64,
    /// 99th percentile (nearest rank), metres.
    pub p99_m: f64,
    /// Maximum, metres.
    pub max_m: f64,
    /// Ticks counted.
    pub ticks: usize,
}

impl TrackingFigures {
    /// The figures of `errors_m` (zeros when empty).
    pub fn of(errors_m: Vec<f64>) -> Self {
        let ticks = errors_m.len();
        let q = Quantiles::of(errors_m);
        Self {
            median_m: q.median,
            p99_m: q.p99,
            max_m: q.max,
            ticks,
        }
    }
}
