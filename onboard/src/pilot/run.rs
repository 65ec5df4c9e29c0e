//! A new run of the flight controller: a new vehicle start, and a new flight
//! (docs/design.md §10, docs/protocol.md "Run id").

use super::Pilot;
use crate::estimate::Estimator;
use crate::log::log;
use crate::observer::DisturbanceObserver;
use crate::push::PushMonitor;
use crate::shutter::{ShotNumber, Shutter};

impl Pilot {
    /// The flight controller's run changed from `from` to `to`: it started again, so the
    /// vehicle did too. The flight ends and its mission (as received) is flown anew from the
    /// next good state, with the journal of run `from` not resumed ([`crate::journal`]);
    /// the pictures owed, the filter, the push and the holds were the old run's. A planner
    /// restarted under the same run resumes instead: its first run id is not a change.
    pub(super) fn new_run(&mut self, from: u64, to: u64) {
        let flown = self.flight.take().and(self.received.take());
        if let Some(mission) = flown {
            log!(
                "flight controller run {from:016x} is now {to:016x}: a new vehicle start, so a new flight of mission {} (run {from:016x}'s progress is not resumed)",
                mission.name()
            );
            self.pending = Some(mission);
        } else {
            log!("flight controller run {from:016x} is now {to:016x}: a new vehicle start");
        }
        let noise = self.estimator.noise();
        self.estimator = Estimator::new(noise);
        self.observer = DisturbanceObserver::new(noise.velocity_mps);
        self.push = PushMonitor::new();
        self.shutter = Shutter::new();
        self.first_shot = ShotNumber(1);
        self.fc_shots_taken = 0;
        self.last_good = None;
        self.hold = None;
        self.aborted_at = None;
        self.landed_at = None;
        self.last_overrun = false;
        self.status_due = true;
    }
}
