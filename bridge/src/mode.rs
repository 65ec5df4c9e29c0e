//! Entering the autopilot's mode for external setpoints, by each autopilot's rules
//! (docs/protocol.md, "MAVLink"):
//!
//! - **PX4 offboard**: PX4 refuses the switch unless setpoints already stream, and leaves
//!   offboard when they stop for `COM_OF_LOSS_T`; so the bridge requests it only after
//!   [`PX4_STREAM_BEFORE_S`] of streaming, and keeps streaming at >= 20 Hz (well above 2 Hz).
//! - **ArduPilot GUIDED**: may be entered before setpoints stream; a position target is
//!   held until the next one, and ArduPilot's guided timeout (`GUID_TIMEOUT`) applies to
//!   velocity and acceleration targets.
//!
//! The request is `MAV_CMD_DO_SET_MODE` with `MAV_MODE_FLAG_CUSTOM_MODE_ENABLED` and the
//! autopilot's custom mode, repeated every [`REQUEST_EVERY_S`] until the autopilot's
//! heartbeat reports the mode. Arming and take-off are left to the pilot or the autopilot's
//! own mission: the bridge never arms.

use std::time::{Duration, Instant};

/// Which autopilot the bridge talks to, for the mode it enters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Autopilot {
    /// PX4: offboard (custom main mode 6).
    Px4,
    /// ArduPilot Copter: GUIDED (custom mode 4).
    Ardupilot,
    /// Request no mode (the pilot switches; or host-sim's simulated autopilot).
    None,
}

/// PX4's custom main mode OFFBOARD.
pub const PX4_MAIN_MODE_OFFBOARD: u32 = 6;
/// ArduPilot Copter's custom mode GUIDED.
pub const ARDUCOPTER_MODE_GUIDED: u32 = 4;
/// Streaming time before PX4's offboard is requested, seconds.
pub const PX4_STREAM_BEFORE_S: f64 = 1.0;
/// Time between mode requests, seconds.
pub const REQUEST_EVERY_S: f64 = 1.0;

impl Autopilot {
    /// True when a heartbeat's `custom_mode` is the mode this autopilot flies setpoints in.
    pub fn in_mode(self, custom_mode: u32) -> bool {
        match self {
            Autopilot::Px4 => (custom_mode >> 16) & 0xff == PX4_MAIN_MODE_OFFBOARD,
            Autopilot::Ardupilot => custom_mode == ARDUCOPTER_MODE_GUIDED,
            Autopilot::None => true,
        }
    }

    /// `MAV_CMD_DO_SET_MODE`'s param1 (base mode: custom mode enabled) and param2 (the
    /// custom mode: PX4's main mode, ArduPilot's mode number); `None`: no request.
    pub fn set_mode_params(self) -> Option<(f32, f32)> {
        match self {
            Autopilot::Px4 => Some((1.0, PX4_MAIN_MODE_OFFBOARD as f32)),
            Autopilot::Ardupilot => Some((1.0, ARDUCOPTER_MODE_GUIDED as f32)),
            Autopilot::None => None,
        }
    }

    fn stream_before(self) -> Duration {
        match self {
            Autopilot::Px4 => Duration::from_secs_f64(PX4_STREAM_BEFORE_S),
            Autopilot::Ardupilot | Autopilot::None => Duration::ZERO,
        }
    }
}

/// When to request the mode.
#[derive(Debug, Clone)]
pub struct ModeEntry {
    autopilot: Autopilot,
    streaming_since: Option<Instant>,
    last_request: Option<Instant>,
    in_mode: bool,
    /// Requests sent.
    pub requests: u32,
}

impl ModeEntry {
    /// Not in the mode, nothing streamed yet.
    pub fn new(autopilot: Autopilot) -> Self {
        Self {
            autopilot,
            streaming_since: None,
            last_request: None,
            in_mode: autopilot == Autopilot::None,
            requests: 0,
        }
    }

    /// A setpoint was sent at `now`.
    pub fn streamed(&mut self, now: Instant) {
        self.streaming_since.get_or_insert(now);
    }

    /// The stream stopped: a request waits for it to stream long enough again.
    pub fn stream_stopped(&mut self) {
        self.streaming_since = None;
    }

    /// The autopilot's heartbeat reported `custom_mode`.
    pub fn heartbeat(&mut self, custom_mode: u32) {
        self.in_mode = self.autopilot.in_mode(custom_mode);
    }

    /// True when the autopilot reported the mode.
    pub fn in_mode(&self) -> bool {
        self.in_mode
    }

    /// The parameters of a mode request due at `now`, if one is (and counts it sent).
    pub fn due(&mut self, now: Instant) -> Option<(f32, f32)> {
        let params = self.autopilot.set_mode_params()?;
        let streamed = now.saturating_duration_since(self.streaming_since?);
        let spaced = self.last_request.is_none_or(|at| {
            now.saturating_duration_since(at) >= Duration::from_secs_f64(REQUEST_EVERY_S)
        });
        if self.in_mode || streamed < self.autopilot.stream_before() || !spaced {
            return None;
        }
        self.last_request = Some(now);
        self.requests += 1;
        Some(params)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn px4_is_asked_for_offboard_only_after_a_second_of_streaming_then_once_a_second() {
        let t0 = Instant::now();
        let at = |s: f64| t0 + Duration::from_secs_f64(s);
        let mut entry = ModeEntry::new(Autopilot::Px4);
        assert_eq!(entry.due(at(5.0)), None, "nothing streamed");
        entry.streamed(at(10.0));
        entry.streamed(at(10.5));
        assert_eq!(entry.due(at(10.9)), None, "streamed 0.9 s");
        assert_eq!(entry.due(at(11.0)), Some((1.0, 6.0)));
        assert_eq!(entry.due(at(11.5)), None, "asked 0.5 s ago");
        assert_eq!(entry.due(at(12.0)), Some((1.0, 6.0)));
        // PX4's heartbeat in offboard: main mode 6 in bits 16..24 (POSCTL was 3).
        entry.heartbeat(3 << 16);
        assert!(!entry.in_mode());
        entry.heartbeat(6 << 16);
        assert!(entry.in_mode());
        assert_eq!(entry.due(at(20.0)), None);
        assert_eq!(entry.requests, 2);
    }

    #[test]
    fn ardupilot_is_asked_for_guided_at_once_and_none_never() {
        let t0 = Instant::now();
        let mut entry = ModeEntry::new(Autopilot::Ardupilot);
        entry.streamed(t0);
        assert_eq!(entry.due(t0), Some((1.0, 4.0)));
        entry.heartbeat(4);
        assert!(entry.in_mode());
        let mut none = ModeEntry::new(Autopilot::None);
        none.streamed(t0);
        assert_eq!(none.due(t0 + Duration::from_secs(5)), None);
    }
}
