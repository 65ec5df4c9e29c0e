//! The message contract between onboard and the flight controller (host-sim in tests).
//!
//! Every type here crosses iceoryx2 shared memory as it is laid out in memory: `#[repr(C)]`,
//! no pointers, a stable [`ZeroCopySend`] type name that carries the contract version, and a
//! `version` field that the receiver checks ([`check_version`]) before it trusts anything else.
//! Enumerations travel as `u8` codes and are decoded with `TryFrom`, so that a peer on another
//! build can never hand this one an invalid enum value: an unknown code is an error the
//! receiver handles (onboard holds, host-sim treats the setpoint as missing).
//!
//! The mission upload varies in size and travels as postcard bytes
//! (`planner_core::mission::upload`), prefixed by an upload id ([`UploadFrame`]); it is
//! answered by an [`UploadReply`] with the same id.
//!
//! Times are seconds on the flight controller's clock: the clock of [`VehicleState::time_s`].
//! A setpoint's `time_s` is the instant it is meant for on that clock.

use iceoryx2::prelude::ZeroCopySend;

/// The version of this contract; bumped on any change to a type below, or to the mission
/// specification an upload carries (7: objects of interest may be a union of parts).
pub const CONTRACT_VERSION: u16 = 7;

/// A message from a peer built on another contract version.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("message of contract version {found} (this build speaks {CONTRACT_VERSION})")]
pub struct VersionMismatch {
    /// The version the message carries.
    pub found: u16,
}

/// `Ok` when a message's `version` is this build's [`CONTRACT_VERSION`].
pub fn check_version(version: u16) -> Result<(), VersionMismatch> {
    if version == CONTRACT_VERSION {
        Ok(())
    } else {
        Err(VersionMismatch { found: version })
    }
}

/// An enumeration code no variant has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("unknown {kind} code {code}")]
pub struct UnknownCode {
    /// The enumeration.
    pub kind: &'static str,
    /// The code received.
    pub code: u8,
}

/// One `u8`-coded enumeration: its variants, their codes and the conversions both ways.
macro_rules! wire_enum {
    ($(#[$meta:meta])* $name:ident { $($(#[$vmeta:meta])* $variant:ident = $code:literal,)+ }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        #[repr(u8)]
        pub enum $name {
            $($(#[$vmeta])* $variant = $code,)+
        }

        impl From<$name> for u8 {
            fn from(value: $name) -> u8 {
                value as u8
            }
        }

        impl TryFrom<u8> for $name {
            type Error = UnknownCode;
            fn try_from(code: u8) -> Result<Self, UnknownCode> {
                match code {
                    $($code => Ok($name::$variant),)+
                    _ => Err(UnknownCode { kind: stringify!($name), code }),
                }
            }
        }
    };
}

/// Bits of [`VehicleState::flags`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("searchplan::StateFlags/1")]
pub struct StateFlags(pub u32);

impl StateFlags {
    /// The flight controller holds position on its own (setpoints stopped: failsafe).
    pub const FAILSAFE_HOLD: u32 = 1 << 0;
    /// The clock is simulated and advances in lock-step: the flight controller waits for a
    /// setpoint answering each state before it moves time on (see [`Setpoint::state_sequence`]).
    pub const LOCK_STEP: u32 = 1 << 1;

    /// True when `bit` is set.
    pub fn has(self, bit: u32) -> bool {
        self.0 & bit != 0
    }
}

/// The vehicle's state, published by the flight controller (50 Hz in host-sim).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("searchplan::VehicleState/5")]
pub struct VehicleState {
    /// [`CONTRACT_VERSION`].
    pub version: u16,
    /// Counts up by one per state message.
    pub sequence: u64,
    /// Flight controller clock, seconds.
    pub time_s: f64,
    /// Position in the mission's world frame, metres.
    pub position_m: [f64; 3],
    /// Velocity, metres per second.
    pub velocity_mps: [f64; 3],
    /// Yaw, radians from +x toward +y.
    pub heading_rad: f64,
    /// [`StateFlags`].
    pub flags: StateFlags,
    /// The number of the newest picture the camera took, 0 before the first: the
    /// acknowledgement of [`Setpoint::camera_shot`].
    pub shots_taken: u32,
    /// The force the flight controller applied over the tick that ended at `time_s`, in the
    /// world frame, newtons: its thrust setpoint, gravity not included (hovering reads
    /// `[0, 0, m g]`). onboard estimates the unmodelled force (wind, a mass or thrust
    /// error) from it (docs/design.md §10). Before the first tick: the hover force.
    pub applied_force_n: [f64; 3],
    /// The flight controller's run: drawn afresh at each start ([`new_run_id`]), never 0.
    /// onboard echoes it in [`Setpoint::run_id`], so that a flight controller can tell the
    /// answers to its own states from those to an earlier run's (a setpoint kept in the
    /// service's history, or streamed by an onboard that flew the previous run).
    pub run_id: u64,
}

/// A fresh [`VehicleState::run_id`]: 64 random bits from the standard library's hasher
/// keys (seeded from the operating system per process) mixed with the clock, never 0 (the
/// run id of an onboard that has had no state yet).
pub fn new_run_id() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    let mut hasher = std::collections::hash_map::RandomState::new().build_hasher();
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    hasher.write_u128(nanos);
    hasher.write_u32(std::process::id());
    hasher.finish().max(1)
}

wire_enum! {
    /// What a setpoint asks of the flight controller.
    SetpointMode {
        /// Follow position, velocity and feed-forward force.
        Track = 0,
        /// Brake and hold at `position_m`.
        Hold = 1,
        /// Descend at `position_m` and land.
        Land = 2,
    }
}

/// A setpoint, streamed by onboard (20 Hz by default; in lock-step, one per state).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("searchplan::Setpoint/4")]
pub struct Setpoint {
    /// [`CONTRACT_VERSION`].
    pub version: u16,
    /// [`SetpointMode`] code.
    pub mode: u8,
    /// The number of the picture the camera is to take, along `camera_axis`; 0 for none.
    /// Onboard numbers its pictures 1, 2, ... and repeats a number on every setpoint until
    /// [`VehicleState::shots_taken`] reaches it, so that a picture survives lost setpoints;
    /// the next number goes out only after that. The flight controller takes a picture
    /// for each number once, at the first setpoint it flies that carries it.
    pub camera_shot: u32,
    /// Counts up by one per setpoint.
    pub sequence: u64,
    /// The sequence of the newest state onboard had when it sent this.
    pub state_sequence: u64,
    /// The instant the setpoint is for, flight controller clock, seconds.
    pub time_s: f64,
    /// Position to be at, metres.
    pub position_m: [f64; 3],
    /// Velocity to have, metres per second.
    pub velocity_mps: [f64; 3],
    /// Feed-forward force, newtons: the planned input `u` of eq `agent_dynamics`, gravity
    /// compensation included.
    pub force_n: [f64; 3],
    /// Yaw to hold, radians.
    pub heading_rad: f64,
    /// Unit vector the camera looks along (the gimbal may look down as well as ahead).
    pub camera_axis: [f64; 3],
    /// The [`VehicleState::run_id`] of the newest state onboard had when it sent this; 0
    /// before any. A flight controller flies only setpoints of its own run.
    pub run_id: u64,
}

impl Setpoint {
    /// The decoded mode.
    pub fn mode(&self) -> Result<SetpointMode, UnknownCode> {
        SetpointMode::try_from(self.mode)
    }
}

wire_enum! {
    /// What onboard is doing.
    PlannerMode {
        /// No mission yet.
        WaitingForMission = 0,
        /// A mission, but no good state yet.
        WaitingForState = 1,
        /// Searching: targets remain.
        Searching = 2,
        /// Every target visited: flying to the goal.
        ToGoal = 3,
        /// In the goal region, holding.
        Done = 4,
        /// Safe hold: braking and holding at the last good position (see the hold reason).
        SafeHold = 5,
    }
}

wire_enum! {
    /// Why onboard holds, or fell back.
    HoldReason {
        /// Nothing wrong.
        None = 0,
        /// No state within the deadline: the flight controller is silent.
        StaleState = 1,
        /// The state has NaN or infinite values, or values no vehicle has (onboard's
        /// `safety` module: a clock, speed or force beyond its bounds).
        InvalidState = 2,
        /// The state is outside the mission's world.
        OutOfWorld = 3,
        /// The solve ran over its budget.
        SolverOverrun = 4,
        /// The message came from another contract version.
        VersionMismatch = 5,
        /// The flight is aborted: no progress at the highest escalation
        /// (`planner_core::progress`). Final: a new mission upload ends it.
        NoProgress = 6,
        /// The flight is aborted: the push estimated on the vehicle leaves too little of the
        /// thrust margin, or the vehicle was pushed off its plans the same way, period after
        /// period, by more than the flight controller holds (a wind beyond the thrust
        /// margin, a downdraft, a failing motor; onboard's `push` module). Final: a new
        /// mission upload ends it.
        Overpowered = 7,
        /// The mission cannot be flown from here (no route, or a region too shallow for the
        /// state estimate's margin; the log says which): the vehicle holds where it is.
        /// Final: a new mission upload ends it.
        Unflyable = 8,
    }
}

impl HoldReason {
    /// True for the reasons that abort the flight: only a new mission upload ends them.
    pub fn is_final(self) -> bool {
        matches!(
            self,
            HoldReason::NoProgress | HoldReason::Overpowered | HoldReason::Unflyable
        )
    }
}

wire_enum! {
    /// Where the plan of the last period came from (`planner_core::horizon::PlanSource`).
    PlanSourceCode {
        /// Solved within its gap.
        Optimal = 0,
        /// The best incumbent at the budget.
        Incumbent = 1,
        /// The previous plan, shifted.
        Shifted = 2,
        /// Braking to a hold.
        Braking = 3,
        /// No period planned yet.
        None = 4,
    }
}

/// Onboard's status, published once per planning period and on every change of mode.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("searchplan::PlannerStatus/3")]
pub struct PlannerStatus {
    /// [`CONTRACT_VERSION`].
    pub version: u16,
    /// [`PlannerMode`] code.
    pub mode: u8,
    /// [`HoldReason`] code.
    pub hold_reason: u8,
    /// [`PlanSourceCode`] of the last period.
    pub plan_source: u8,
    /// Counts up by one per status message.
    pub sequence: u64,
    /// Flight controller clock of the state the status is about, seconds.
    pub time_s: f64,
    /// Planning periods run.
    pub periods: u64,
    /// Targets visited.
    pub targets_visited: u32,
    /// Targets on the route.
    pub targets_total: u32,
    /// Solve time of the last period, milliseconds.
    pub last_solve_ms: f64,
    /// Branch-and-bound nodes of the last period.
    pub nodes: u64,
    /// Relative gap of the last period (0 when optimal, infinite with no incumbent).
    pub gap: f64,
    /// Periods whose solve overran the budget.
    pub deadline_misses: u32,
    /// Periods that flew a fallback (incumbent with open gap, shifted, braking).
    pub fallbacks: u32,
    /// Pictures triggered and not yet acknowledged by the flight controller.
    pub pictures_owed: u32,
    /// Pictures refused because too many were unacknowledged (onboard's `shutter` module).
    pub pictures_refused: u32,
    /// The progress monitor's level (`planner_core::progress::Escalation`): 0 none, 1 the
    /// price of time raised, 2 the look-ahead raised too, 3 aborted.
    pub escalation: u8,
    /// 1 when the last period planned from the plan's own state (the vehicle tracked it
    /// within the bound), 0 when from the measured state.
    pub planned_from_plan: u8,
    /// 1 when the last period's window was refused before its solve (contract v6).
    pub window_error: u8,
    /// Solids (inflated obstacle parts and objects) in the last period's window: every one
    /// its reach meets (contract v6).
    pub solids_in_window: u16,
    /// Solids in the last period's reach that its window could not hold (contract v6; the
    /// windows are sized from the mission, so this stays 0: docs/design.md §4).
    pub solids_left_out: u16,
    /// The route's estimate of the time still needed, seconds.
    pub time_to_go_s: f64,
    /// Distance between the measured position and the plan's at the last period, metres.
    pub tracking_error_m: f64,
}

impl PlannerStatus {
    /// The decoded mode.
    pub fn mode(&self) -> Result<PlannerMode, UnknownCode> {
        PlannerMode::try_from(self.mode)
    }

    /// The decoded hold reason.
    pub fn hold_reason(&self) -> Result<HoldReason, UnknownCode> {
        HoldReason::try_from(self.hold_reason)
    }

    /// The decoded plan source.
    pub fn plan_source(&self) -> Result<PlanSourceCode, UnknownCode> {
        PlanSourceCode::try_from(self.plan_source)
    }
}

/// Longest reject text an [`UploadReply`] carries, bytes (longer texts are cut at a
/// character boundary).
pub const REJECT_TEXT_BYTES: usize = 240;

/// The answer to a mission upload.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("searchplan::UploadReply/1")]
pub struct UploadReply {
    /// [`CONTRACT_VERSION`].
    pub version: u16,
    /// 1 when the mission was accepted and is now the one flown.
    pub accepted: u8,
    /// Bytes of `text` used.
    pub text_len: u16,
    /// The id of the upload answered ([`UploadFrame::id`]).
    pub upload_id: u64,
    /// UTF-8: the validation error of a reject, or the mission's name when accepted.
    pub text: [u8; REJECT_TEXT_BYTES],
}

impl UploadReply {
    /// An accept of upload `upload_id`, naming the mission.
    pub fn accept(upload_id: u64, mission_name: &str) -> Self {
        Self::with_text(upload_id, true, mission_name)
    }

    /// A reject of upload `upload_id` with the reason.
    pub fn reject(upload_id: u64, reason: &str) -> Self {
        Self::with_text(upload_id, false, reason)
    }

    fn with_text(upload_id: u64, accepted: bool, text: &str) -> Self {
        let mut cut = text.len().min(REJECT_TEXT_BYTES);
        while !text.is_char_boundary(cut) {
            cut -= 1;
        }
        let mut bytes = [0u8; REJECT_TEXT_BYTES];
        bytes[..cut].copy_from_slice(&text.as_bytes()[..cut]);
        Self {
            version: CONTRACT_VERSION,
            accepted: u8::from(accepted),
            text_len: cut as u16,
            upload_id,
            text: bytes,
        }
    }

    /// The text; empty if a peer sent bytes that are not UTF-8.
    pub fn text(&self) -> &str {
        let len = usize::from(self.text_len).min(REJECT_TEXT_BYTES);
        core::str::from_utf8(&self.text[..len]).unwrap_or("")
    }
}

/// A mission upload as it travels: an 8-byte little-endian id, then the postcard bytes of
/// `planner_core::mission::upload::encode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UploadFrame<'a> {
    /// Chosen by the uploader; echoed by the reply.
    pub id: u64,
    /// The postcard-encoded mission.
    pub mission: &'a [u8],
}

/// Bytes of the id in front of an upload.
pub const UPLOAD_ID_BYTES: usize = 8;

impl<'a> UploadFrame<'a> {
    /// Splits a received payload; `None` when it is too short to hold an id.
    pub fn parse(payload: &'a [u8]) -> Option<Self> {
        let (id, mission) = payload.split_first_chunk::<UPLOAD_ID_BYTES>()?;
        Some(Self {
            id: u64::from_le_bytes(*id),
            mission,
        })
    }

    /// Bytes on the wire.
    pub fn len(&self) -> usize {
        UPLOAD_ID_BYTES + self.mission.len()
    }

    /// True when there is no mission after the id.
    pub fn is_empty(&self) -> bool {
        self.mission.is_empty()
    }

    /// Writes the frame into `out`, which must be [`UploadFrame::len`] bytes long.
    pub fn write(&self, out: &mut [u8]) {
        out[..UPLOAD_ID_BYTES].copy_from_slice(&self.id.to_le_bytes());
        out[UPLOAD_ID_BYTES..].copy_from_slice(self.mission);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_round_trip_and_unknown_codes_are_refused() {
        for mode in [SetpointMode::Track, SetpointMode::Hold, SetpointMode::Land] {
            assert_eq!(SetpointMode::try_from(u8::from(mode)), Ok(mode));
        }
        assert_eq!(
            SetpointMode::try_from(7),
            Err(UnknownCode {
                kind: "SetpointMode",
                code: 7
            })
        );
        assert!(PlannerMode::try_from(6).is_err());
        assert_eq!(HoldReason::try_from(4), Ok(HoldReason::SolverOverrun));
    }

    #[test]
    fn reject_text_is_cut_at_a_character_boundary() {
        let long = "é".repeat(200); // 400 bytes
        let reply = UploadReply::reject(9, &long);
        assert_eq!(reply.upload_id, 9);
        assert_eq!(reply.accepted, 0);
        assert_eq!(reply.text().len(), REJECT_TEXT_BYTES);
        assert!(reply.text().chars().all(|c| c == 'é'));
        assert_eq!(UploadReply::accept(3, "q09").text(), "q09");
    }

    #[test]
    fn upload_frame_round_trip() {
        let frame = UploadFrame {
            id: 0x0102_0304_0506_0708,
            mission: &[1, 2, 3],
        };
        let mut bytes = vec![0; frame.len()];
        frame.write(&mut bytes);
        assert_eq!(UploadFrame::parse(&bytes), Some(frame));
        assert_eq!(UploadFrame::parse(&bytes[..7]), None);
    }

    #[test]
    fn run_ids_are_fresh_and_never_zero() {
        let ids: Vec<u64> = (0..100).map(|_| new_run_id()).collect();
        assert!(ids.iter().all(|&id| id != 0));
        let mut unique = ids.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), ids.len());
    }

    #[test]
    fn versions_other_than_this_build_are_refused() {
        assert!(check_version(CONTRACT_VERSION).is_ok());
        assert_eq!(
            check_version(CONTRACT_VERSION + 1),
            Err(VersionMismatch {
                found: CONTRACT_VERSION + 1
            })
        );
    }
}
