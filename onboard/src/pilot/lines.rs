//! The pilot's log lines: names and figures as onboard prints them.

use planner_core::dynamics::Disturbance;
use planner_core::horizon::PlanSource;
use searchplan_link::contract::PlannerMode;

use crate::flight::Flight;

/// A short lower-case name of a mode, for the log.
pub(super) fn mode_name(mode: PlannerMode) -> &'static str {
    match mode {
        PlannerMode::WaitingForMission => "waiting for a mission",
        PlannerMode::WaitingForState => "waiting for a state",
        PlannerMode::Searching => "searching",
        PlannerMode::ToGoal => "to goal",
        PlannerMode::Done => "done",
        PlannerMode::SafeHold => "safe hold",
    }
}

/// What a flight flies with, for the log: the flight plan's origin and its settings.
pub(super) struct FlownWith<'a>(pub(super) &'a Flight);

impl core::fmt::Display for FlownWith<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let s = self.0.settings();
        let origin = if self.0.mission().flight_plan().is_some() {
            "the mission's flight plan"
        } else {
            "onboard's defaults"
        };
        let pricing = self
            .0
            .mission()
            .flight_plan()
            .map_or("sustained", |p| p.route_pricing.name());
        write!(
            f,
            "flown with {origin}: {pricing} order, {} targets ahead, {} per step of time",
            s.window.targets, s.visit_step_cost
        )?;
        let trust_m = self.0.trust_region_m();
        if trust_m.is_finite() {
            write!(f, ", windows within {trust_m:.1} m (trust region)")?;
        }
        Ok(())
    }
}

/// `, resumed with N searched` when a flight starts with targets its journal says were
/// searched.
pub(super) struct Resumed<'a>(pub(super) &'a Flight);

impl core::fmt::Display for Resumed<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let searched = self.0.route().searched;
        if searched > 0 {
            write!(f, ", resumed with {searched} searched")?;
        }
        Ok(())
    }
}

/// ` streamed N` in a period's log line when setpoints were streamed during its solve.
pub(super) struct Streamed(pub(super) u32);

impl core::fmt::Display for Streamed {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.0 > 0 {
            write!(f, " streamed {}", self.0)?;
        }
        Ok(())
    }
}

/// The relative gap of a period: 0 solved, the incumbent's, infinite without one.
pub(super) fn gap(source: &PlanSource) -> f64 {
    match source {
        PlanSource::Optimal => 0.0,
        PlanSource::Incumbent { gap } => *gap,
        PlanSource::Shifted | PlanSource::Braking => f64::INFINITY,
    }
}

/// A disturbance for the log: nothing below a tenth of a newton, else the push and the
/// reserve.
pub(super) struct Pushed(pub(super) Disturbance);

impl core::fmt::Display for Pushed {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let Disturbance {
            force_n: d,
            reserve_n: r,
        } = self.0;
        if d.amax() >= 0.1 || r.amax() >= 0.1 {
            write!(
                f,
                " push ({:.1}, {:.1}, {:.1}) N reserve ({:.1}, {:.1}, {:.1}) N",
                d.x, d.y, d.z, r.x, r.y, r.z
            )?;
        }
        Ok(())
    }
}
