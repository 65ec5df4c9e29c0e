//! Watching the rolling horizon make progress, and what it does when it does not.
//!
//! A window that is optimal every period can still leave the vehicle where it is: its
//! cost-to-go is an estimate, and at some states (a region just out of the window's reach, the
//! way to it priced flat) keeping still is as cheap as moving. The paper's Program P2 cannot
//! stall, since G_3 makes the goal a constraint by `T`; a rolling horizon can, so it is watched.
//!
//! Progress is a target visited, or the time to go (the route's travel-time estimate from the
//! planning state through the unvisited targets to the goal, [`crate::horizon::Horizon`])
//! falling below its best since the last escalation by [`ProgressSettings::min_gain_s`]. After
//! [`ProgressSettings::patience_periods`] periods without either, the monitor escalates one
//! [`Escalation`] level: the price of time is raised, then one more target is looked ahead
//! to, then the flight is aborted to a safe hold with [`Escalation::Aborted`] as its reason.
//! A level once reached is kept for the rest of the flight (it was needed once; on the paper's
//! missions that stalled it was needed again at the next cube), but the patience starts anew
//! at every target visited. A vehicle holding the goal with every target visited makes no
//! progress by design and is not watched.
//!
//! No clock, no allocation: the caller feeds one observation per period. With the `defmt`
//! feature, every escalation is logged (info) with the periods waited, the targets visited and
//! the time to go, and the abort as a warning.

/// How patient the monitor is.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ProgressSettings {
    /// Periods without progress before the next level.
    pub patience_periods: u32,
    /// The fall of the time to go below its best that counts as progress, seconds.
    pub min_gain_s: f64,
    /// How much a raised price of time multiplies the price.
    pub time_price_factor: f64,
}

impl Default for ProgressSettings {
    /// 8 periods to gain half a second of the time to go, and a price of time raised 4 times.
    /// The vehicle flies toward its next target at up to a period of time to go per period, so
    /// 8 periods without half a second is a stall, not a slow leg: the slowest leg there is,
    /// a climb at 3.2 m/s for the paper's vehicle, still gains a period per period. 4 is two
    /// of the rehearsal's doublings (`crate::rehearsal::TIME_PRICE_ROUNDS`), the price at which
    /// paper-q09 met its T there.
    fn default() -> Self {
        Self {
            patience_periods: 8,
            min_gain_s: 0.5,
            time_price_factor: 4.0,
        }
    }
}

/// How far the monitor has escalated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Escalation {
    /// Progress as planned.
    #[default]
    None,
    /// The price of time is raised ([`ProgressSettings::time_price_factor`]).
    TimePriceRaised,
    /// The price of time is raised and each window looks one target further ahead.
    LookAheadRaised,
    /// No progress at the highest level: the flight is aborted to a safe hold.
    Aborted,
}

impl Escalation {
    /// The next level (the last one stays).
    pub fn next(self) -> Self {
        match self {
            Escalation::None => Escalation::TimePriceRaised,
            Escalation::TimePriceRaised => Escalation::LookAheadRaised,
            Escalation::LookAheadRaised | Escalation::Aborted => Escalation::Aborted,
        }
    }

    /// Its code in onboard's status (`PlannerStatus::escalation`): 0 to 3 in order.
    pub fn code(self) -> u8 {
        match self {
            Escalation::None => 0,
            Escalation::TimePriceRaised => 1,
            Escalation::LookAheadRaised => 2,
            Escalation::Aborted => 3,
        }
    }

    /// The level of a status code ([`Escalation::code`]); `None` for an unknown one.
    pub fn from_code(code: u8) -> Option<Self> {
        [
            Escalation::None,
            Escalation::TimePriceRaised,
            Escalation::LookAheadRaised,
            Escalation::Aborted,
        ]
        .into_iter()
        .find(|e| e.code() == code)
    }

    /// A short name, for logs and reports.
    pub fn name(self) -> &'static str {
        match self {
            Escalation::None => "none",
            Escalation::TimePriceRaised => "time price raised",
            Escalation::LookAheadRaised => "look-ahead raised",
            Escalation::Aborted => "aborted: no progress",
        }
    }
}

/// The monitor of one flight.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ProgressMonitor {
    settings: ProgressSettings,
    level: Escalation,
    visited: usize,
    best_s: f64,
    stalled: u32,
}

impl ProgressMonitor {
    /// A monitor at [`Escalation::None`] that has seen nothing yet.
    pub fn new(settings: ProgressSettings) -> Self {
        Self {
            settings,
            level: Escalation::None,
            visited: 0,
            best_s: f64::INFINITY,
            stalled: 0,
        }
    }

    /// Its settings.
    pub fn settings(&self) -> &ProgressSettings {
        &self.settings
    }

    /// The level reached.
    pub fn level(&self) -> Escalation {
        self.level
    }

    /// Periods since the last progress.
    pub fn stalled_periods(&self) -> u32 {
        self.stalled
    }

    /// One period: `visited` targets so far and the time to go from the planning state,
    /// seconds; `holding_goal` when every target is visited and the vehicle is in the goal.
    /// Returns the level now (escalated by at most one).
    pub fn observe(&mut self, visited: usize, time_to_go_s: f64, holding_goal: bool) -> Escalation {
        if self.level == Escalation::Aborted {
            return self.level;
        }
        // NaN is no progress: it fails every comparison below.
        let gained = time_to_go_s < self.best_s - self.settings.min_gain_s;
        if visited > self.visited || holding_goal || gained {
            self.visited = self.visited.max(visited);
            self.best_s = time_to_go_s;
            self.stalled = 0;
            return self.level;
        }
        // The best stays where progress was last seen, so that gains add up over the
        // patience: moved down with each small gain, it asked for half a second in a single
        // period, and a vehicle at dT = 0.5 s, which gains at most 0.5 s a period, was aborted
        // in a city block while it flew at full speed (docs/design.md §6).
        self.stalled += 1;
        if self.stalled >= self.settings.patience_periods {
            self.level = self.level.next();
            self.stalled = 0;
            // The new level gets the patience in full, measured from where it starts.
            self.best_s = time_to_go_s;
            #[cfg(feature = "defmt")]
            self.log_escalation(time_to_go_s);
        }
        self.level
    }

    /// Logs the level just reached and what the monitor saw (feature `defmt`): an
    /// escalation as info, the abort as a warning.
    #[cfg(feature = "defmt")]
    fn log_escalation(&self, time_to_go_s: f64) {
        let periods = self.settings.patience_periods;
        if self.level == Escalation::Aborted {
            defmt::warn!(
                "progress: none in {=u32} periods at the highest level, {=str} ({=usize} targets visited, {=f64} s to go)",
                periods,
                self.level.name(),
                self.visited,
                time_to_go_s
            );
        } else {
            defmt::info!(
                "progress: none in {=u32} periods, {=str} ({=usize} targets visited, {=f64} s to go)",
                periods,
                self.level.name(),
                self.visited,
                time_to_go_s
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steady_progress_never_escalates() {
        let mut m = ProgressMonitor::new(ProgressSettings::default());
        // 1 s of time to go gained per period, a target every 5 periods.
        for k in 0..200 {
            let level = m.observe(k / 5, 100.0 - (k % 5) as f64, false);
            assert_eq!(level, Escalation::None, "period {k}");
        }
    }

    #[test]
    fn each_level_has_its_own_status_code_and_back() {
        let mut level = Escalation::None;
        for code in 0..4 {
            assert_eq!(level.code(), code);
            assert_eq!(Escalation::from_code(code), Some(level));
            level = level.next();
        }
        assert_eq!(Escalation::from_code(4), None);
    }

    #[test]
    fn gains_smaller_than_the_least_one_add_up() {
        let s = ProgressSettings::default();
        let mut m = ProgressMonitor::new(s);
        // 0.45 s a period, below `min_gain_s`: progress over any two periods.
        for k in 0..100 {
            let level = m.observe(0, 100.0 - 0.45 * k as f64, false);
            assert_eq!(level, Escalation::None, "period {k}");
        }
        // Creeping at a sixteenth of the least gain a period is a stall.
        let mut m = ProgressMonitor::new(s);
        let creep = s.min_gain_s / 16.0;
        let k = (0..100)
            .find(|&k| m.observe(0, 100.0 - creep * k as f64, false) != Escalation::None)
            .expect("escalated");
        assert_eq!(k, s.patience_periods as usize);
    }

    #[test]
    fn a_stall_escalates_once_per_patience_and_then_aborts() {
        let s = ProgressSettings::default();
        let mut m = ProgressMonitor::new(s);
        let p = s.patience_periods as usize;
        let levels: Vec<Escalation> = (0..3 * p + 1).map(|_| m.observe(3, 40.0, false)).collect();
        // The first observation sets the best; each patience after it steps one level.
        assert_eq!(levels[p - 1], Escalation::None);
        assert_eq!(levels[p], Escalation::TimePriceRaised);
        assert_eq!(levels[2 * p], Escalation::LookAheadRaised);
        assert_eq!(levels[3 * p], Escalation::Aborted);
        // Abort is final, whatever follows.
        assert_eq!(m.observe(9, 0.0, true), Escalation::Aborted);
    }

    #[test]
    fn an_oscillation_is_a_stall_and_a_visit_restarts_the_patience_at_the_level_reached() {
        let s = ProgressSettings::default();
        let mut m = ProgressMonitor::new(s);
        // A cycle between 30 and 31 s never gains half a second on its best.
        let mut k = 0;
        while m.level() == Escalation::None {
            m.observe(2, 30.0 + (k % 2) as f64, false);
            k += 1;
            assert!(k < 100);
        }
        assert_eq!(k, s.patience_periods as usize + 1);
        // A visit: progress, the level kept, the patience full again.
        assert_eq!(m.observe(3, 29.9, false), Escalation::TimePriceRaised);
        assert_eq!(m.stalled_periods(), 0);
        for _ in 0..s.patience_periods - 1 {
            assert_eq!(m.observe(3, 29.9, false), Escalation::TimePriceRaised);
        }
        assert_eq!(m.observe(3, 29.9, false), Escalation::LookAheadRaised);
    }

    #[test]
    fn holding_the_goal_is_not_a_stall_and_nan_is() {
        let mut m = ProgressMonitor::new(ProgressSettings::default());
        for _ in 0..100 {
            assert_eq!(m.observe(5, 0.0, true), Escalation::None);
        }
        let mut m = ProgressMonitor::new(ProgressSettings::default());
        for _ in 0..ProgressSettings::default().patience_periods + 1 {
            m.observe(0, f64::NAN, false);
        }
        assert_eq!(m.level(), Escalation::TimePriceRaised);
    }
}
