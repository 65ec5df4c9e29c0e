//! How a mission is flown: its route and the rolling horizon's settings
//! ([`crate::horizon`]).

use crate::bnb::BnbSettings;
use crate::mission::Mission;
use crate::progress::ProgressSettings;
use crate::route::{plan_route_priced, Route, RouteError, Searched};
use crate::travel::Pricing;
use crate::window::WindowConfig;

/// The route and settings `mission` is flown with: as its flight plan says (the route's
/// pricing, the look-ahead and the price of time the ground rehearsed,
/// [`crate::rehearsal`]), `settings` for everything else and when it carries none; resumed
/// after `searched` ([`plan_route_priced`]).
pub fn plan_flight(
    mission: &Mission,
    settings: &HorizonSettings,
    searched: &Searched,
) -> Result<(Route, HorizonSettings), RouteError> {
    let mut settings = *settings;
    let pricing = match mission.flight_plan() {
        Some(plan) => {
            settings.window.targets = usize::from(plan.window_targets);
            settings.visit_step_cost = plan.time_price;
            plan.route_pricing
        }
        None => Pricing::Sustained,
    };
    let route = plan_route_priced(mission, pricing.model(&mission.dynamics), searched)?;
    Ok((route, settings))
}

/// How the rolling horizon is run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HorizonSettings {
    /// Window steps and target slots; the obstacle slots are the least a horizon builds
    /// (it builds as many as the most solids a window of its mission can reach,
    /// docs/design.md §4, Sized windows).
    pub window: WindowConfig,
    /// The most solids a window plans around before a trust region narrows its reach along
    /// `x` and `y` (docs/design.md §15): in a city block every building within a window's
    /// flight would otherwise be a slot.
    pub window_solids: usize,
    /// Branch-and-bound settings.
    pub bnb: BnbSettings,
    /// Relative gap at which a window counts as solved.
    pub rel_gap: f64,
    /// Node limit per window.
    pub max_nodes: u64,
    /// Cost-to-go of leaving a window target unvisited (in units of the objective). Large,
    /// so a window visits every target it can reach.
    pub skip_cost: f64,
    /// The smallest weight on the path error toward the aim point. The paper's P2 is driven
    /// to the goal by G_3 within `T`; a short window has no such pull, so with `w1 = 0` it
    /// would hover. The time to go (priced at `visit_step_cost` per period) is the main pull
    /// now; this floor still draws the vehicle toward the aim's centre along the axes the
    /// time to go leaves flat (those not the slowest to the region beyond).
    pub min_path_weight: f64,
    /// How far inside each target region (and the goal) the window plans its visit, metres
    /// (never past a region's mid-plane, [`crate::geometry::Cuboid::shrunk`]). An optimal plan touches a
    /// region's boundary; a vehicle that tracks it from outside approaches that boundary
    /// without crossing it, and hovers there. This is the room left for the flight
    /// controller's tracking error: in host-sim, 0.25 m left paper-q09 oscillating a metre
    /// beside a cell (1 of 36 in 360 s), 1 m flies it. Visits are still marked on the full
    /// region ([`super::Horizon::observe`]).
    pub visit_margin_m: f64,
    /// The cost of each step a window target's visit waits (in units of the objective), and
    /// per period of the time to go beyond the window ([`crate::window::WindowWeights::time_to_go`]): the
    /// time part of the cost-to-go, one price of time for both. Without it a window is
    /// indifferent to when it visits once near the aim, and a vehicle at rest one metre from
    /// a region stays there, its visit planned a step later every period.
    pub visit_step_cost: f64,
    /// How far inside the flight envelope (ground, ceiling, world walls) every planned
    /// position stays, metres ([`crate::window::Window::set_envelope_margin`]).
    pub envelope_margin_m: f64,
    /// The progress monitor's patience and escalation ([`crate::progress`]).
    pub progress: ProgressSettings,
}

impl HorizonSettings {
    /// The window as built: one target slot more than [`WindowConfig::targets`], kept free
    /// for [`crate::progress::Escalation::LookAheadRaised`] so that escalating allocates nothing.
    pub fn window_capacity(&self) -> WindowConfig {
        WindowConfig {
            targets: self.window.targets + 1,
            ..self.window
        }
    }
}

impl Default for HorizonSettings {
    fn default() -> Self {
        Self {
            window: WindowConfig {
                steps: 10,
                obstacles: 3,
                targets: 2,
            },
            window_solids: 8,
            bnb: BnbSettings::default(),
            rel_gap: 1e-3,
            max_nodes: 20_000,
            skip_cost: 1e5,
            min_path_weight: 0.05,
            visit_margin_m: 0.15,
            visit_step_cost: 300.0,
            envelope_margin_m: 0.5,
            progress: ProgressSettings::default(),
        }
    }
}
