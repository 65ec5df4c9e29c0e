//! Choosing how to fly a mission by flying it first, on the nominal model.
//!
//! Two decisions of the rolling horizon are priced by estimates only: the visit order, by the
//! travel-time model of [`crate::travel`], and how many targets a window looks ahead. The
//! estimate prices each leg alone, so it cannot see what a leg's end velocity costs the next
//! one. On the paper's one-face missions that is most of the gap to Program P2: the sustained
//! model sinks as fast as it flies level, so it orders the rows "middle, top, then down",
//! and a vehicle that sinks at 15 m/s takes eight steps to stop for the next row. The model
//! whose legs end at rest ([`crate::travel::TravelModel::ending_at_rest`]) climbs the rows as a snake and
//! sinks once, into the goal. Which of the two flies faster depends on the mission (on
//! paper-face-side the sustained order does), so each is flown.
//!
//! [`choose`] builds the candidates, the order of each travel model with the settings'
//! look-ahead and with one target more, and rehearses each ([`rehearse`]): the rolling
//! horizon flies it on eq `agent_dynamics` exactly, from the mission's start, every window
//! searched to the node limit on a [`FrozenClock`] so that the rehearsal is deterministic.
//! The candidate that first holds the goal with every target visited is kept; ties go to the
//! lower objective of Program P2, `w1 PEP + w2 IFP` (eqs `PEP`, `IFP`) over the horizon `T`,
//! and then to the earlier candidate. The rehearsal flies the plan it chooses, so on the
//! nominal model the chosen flight is the one rehearsed.
//!
//! In P2 the goal's step is a constraint (G_3: in the goal within its window `[tau, T]`)
//! and the weights trade only within it. A rolling horizon has no such constraint: its price
//! of time ([`HorizonSettings::visit_step_cost`]) trades the goal's step against the
//! objective. So when no candidate holds the goal by `T`, the candidates are rehearsed again
//! with that price doubled, up to [`TIME_PRICE_ROUNDS`] rounds, and the best of every round
//! is kept (paper-q09, `w = (1, 1)`: 101 steps at the default price, 98 at twice it, 90 at
//! four times).
//!
//! It runs before the flight: each candidate costs one nominal flight (2-3 s per round for
//! the one-face missions, 15-25 s for the paper's 36 cells, release build; `cargo bench
//! --bench rehearsal`).

use core::sync::atomic::{AtomicUsize, Ordering};
use core::time::Duration;

use nalgebra::Vector3;

use crate::bnb::Clock;
use crate::dynamics::State;
use crate::formulation::path_and_input_penalties;
use crate::horizon::{Horizon, HorizonError, HorizonSettings, PlanError, StepReport};
use crate::mission::{FlightPlanSpec, Mission, FLIGHT_PLAN_VERSION};
use crate::route::{plan_route_priced, Route, Searched};
use crate::travel::Pricing;

/// Speed below which a nominal flight that holds the goal has come to rest, and ends,
/// metres per second.
pub const AT_REST_MPS: f64 = 1e-3;

/// A [`Clock`] that never moves: a search on it ends by its node limit only.
#[derive(Debug, Clone, Copy, Default)]
pub struct FrozenClock;

impl Clock for FrozenClock {
    fn now(&self) -> Duration {
        Duration::ZERO
    }
}

/// One way to fly a mission: a route and the rolling horizon's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// How the route's order was priced.
    pub pricing: Pricing,
    /// The route.
    pub route: Route,
    /// The rolling horizon's settings.
    pub settings: HorizonSettings,
}

impl Candidate {
    /// The flight plan that flies this candidate on board ([`crate::horizon::plan_flight`]).
    pub fn flight_plan(&self) -> FlightPlanSpec {
        FlightPlanSpec {
            version: FLIGHT_PLAN_VERSION,
            route_pricing: self.pricing,
            // The look-ahead is at most one more than the settings' (a u8 by far).
            window_targets: u8::try_from(self.settings.window.targets).unwrap_or(u8::MAX),
            time_price: self.settings.visit_step_cost,
        }
    }
}

/// What a rehearsal of one candidate flew.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rehearsal {
    /// The step from which the vehicle held the goal with every target visited; `None` if
    /// it had not come to rest there within the steps flown.
    pub goal_step: Option<usize>,
    /// Targets visited, of the route's.
    pub visited: usize,
    /// `w1 PEP + w2 IFP` over steps `1..=T` (the flight held at its last state and input
    /// when it ended sooner; over the whole flight when it ran longer).
    pub objective: f64,
}

impl Rehearsal {
    /// True when `self` flew better than `other`: the goal held earlier, or as early for a
    /// lower objective.
    pub fn beats(&self, other: &Rehearsal) -> bool {
        let step = |r: &Rehearsal| r.goal_step.unwrap_or(usize::MAX);
        match step(self).cmp(&step(other)) {
            core::cmp::Ordering::Less => true,
            core::cmp::Ordering::Greater => false,
            core::cmp::Ordering::Equal => self.objective < other.objective,
        }
    }
}

/// The candidate chosen, with every rehearsal flown.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// The candidate to fly.
    pub chosen: Candidate,
    /// Its index in `rehearsals`.
    pub chosen_index: usize,
    /// Each candidate rehearsed, in the order rehearsed.
    pub rehearsals: Vec<Rehearsed>,
}

/// One candidate's rehearsal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rehearsed {
    /// How its order was priced.
    pub pricing: Pricing,
    /// Targets per window.
    pub look_ahead: usize,
    /// Its price of time, [`HorizonSettings::visit_step_cost`].
    pub time_price: f64,
    /// What it flew.
    pub rehearsal: Rehearsal,
}

/// Flies `candidate` on the nominal model from the start of `mission`, for at most
/// `max_steps` periods.
pub fn rehearse(
    mission: &Mission,
    candidate: &Candidate,
    max_steps: usize,
) -> Result<Rehearsal, HorizonError> {
    rehearse_observed(mission, candidate, max_steps, |_| ())
}

/// [`rehearse`], handing each period's report to `each` as soon as its window is planned
/// (the bench `mission_windows` times every window of a mission this way).
pub fn rehearse_observed(
    mission: &Mission,
    candidate: &Candidate,
    max_steps: usize,
    mut each: impl FnMut(&StepReport),
) -> Result<Rehearsal, HorizonError> {
    let mut horizon = Horizon::new(mission, candidate.route.clone(), candidate.settings)?;
    let d = &mission.dynamics;
    let mut state = mission.start;
    let mut states = vec![state];
    let mut inputs_n: Vec<Vector3<f64>> = Vec::new();
    let mut outside_until = 0;
    let mut goal_step = None;
    // The budget never runs out on the frozen clock; any positive one does.
    let budget = Duration::from_secs(1);
    for k in 0..=max_steps {
        let (u, report) = horizon.step(&state, &FrozenClock, budget);
        each(&report);
        if !horizon.holds_goal(&state) {
            outside_until = k + 1;
        } else if state.velocity_mps.norm() < AT_REST_MPS {
            goal_step = Some(outside_until);
            break;
        }
        if k == max_steps {
            break;
        }
        inputs_n.push(u);
        state = d.step(&state, &u);
        states.push(state);
    }
    let horizon_steps = usize::from(mission.horizon_steps);
    while states.len() <= horizon_steps {
        states.push(State::at_rest(state.position_m));
        inputs_n.push(*inputs_n.last().unwrap_or(&d.hover_input_n()));
    }
    let (pep, ifp) = path_and_input_penalties(&states, &inputs_n, &mission.goal.region.center());
    Ok(Rehearsal {
        goal_step,
        visited: horizon.visited(),
        objective: mission.weights.path_error * pep + mission.weights.input_fluctuation * ifp,
    })
}

/// Rehearses each of `candidates` ([`rehearse`]), spread over the machine's cores (at most
/// one thread per candidate); the results in the order of `candidates`, the same on any
/// number of cores (each rehearsal is deterministic on its own).
fn rehearse_all(
    mission: &Mission,
    candidates: &[Candidate],
    max_steps: usize,
) -> Vec<Result<Rehearsal, HorizonError>> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, candidates.len().max(1));
    let next = AtomicUsize::new(0);
    let mut done: Vec<(usize, Result<Rehearsal, HorizonError>)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(c) = candidates.get(i) else {
                            return mine;
                        };
                        mine.push((i, rehearse(mission, c, max_steps)));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            // A worker that panicked took its candidates with it; they are left out.
            .flat_map(|w| w.join().unwrap_or_default())
            .collect()
    });
    done.sort_by_key(|(i, _)| *i);
    done.into_iter().map(|(_, r)| r).collect()
}

/// Rounds of rehearsal at most, each at twice the last one's price of time: the last at 8
/// times the settings' `visit_step_cost`.
pub const TIME_PRICE_ROUNDS: u32 = 4;

/// The candidates of `mission` (see the module docs), each rehearsed for at most
/// `max_steps` periods, and the one that flew best. The first candidate (the sustained
/// order at the settings' look-ahead and price of time) is what an unrehearsed flight would
/// fly: its errors are returned; a later candidate whose rolling horizon cannot be built is
/// left out.
pub fn choose(
    mission: &Mission,
    settings: &HorizonSettings,
    max_steps: usize,
) -> Result<Choice, PlanError> {
    let route = |pricing: Pricing| {
        plan_route_priced(
            mission,
            pricing.model(&mission.dynamics),
            &Searched::default(),
        )
        .map_err(PlanError::Route)
    };
    let sustained = route(Pricing::Sustained)?;
    let at_rest = route(Pricing::EndingAtRest)?;
    let (base, more) = (settings.window.targets, settings.window.targets + 1);
    let mut shapes = vec![(Pricing::Sustained, &sustained, base)];
    shapes.push((Pricing::Sustained, &sustained, more));
    if at_rest.targets != sustained.targets {
        shapes.push((Pricing::EndingAtRest, &at_rest, base));
        shapes.push((Pricing::EndingAtRest, &at_rest, more));
    }
    let candidate = |(pricing, route, look_ahead): (Pricing, &Route, usize), round: u32| {
        let mut settings = *settings;
        settings.window.targets = look_ahead;
        settings.visit_step_cost *= f64::from(1u32 << round);
        Candidate {
            pricing,
            route: route.clone(),
            settings,
        }
    };
    let rehearsed = |c: &Candidate, rehearsal: Rehearsal| Rehearsed {
        pricing: c.pricing,
        look_ahead: c.settings.window.targets,
        time_price: c.settings.visit_step_cost,
        rehearsal,
    };
    // G_3: the goal by the latest step of its window.
    let by_deadline = |r: &Rehearsal| {
        r.goal_step
            .is_some_and(|s| s <= usize::from(mission.goal.latest_step))
    };
    let round_of = |round: u32| -> Vec<(Candidate, Result<Rehearsal, HorizonError>)> {
        let candidates: Vec<Candidate> = shapes.iter().map(|&s| candidate(s, round)).collect();
        let flown = rehearse_all(mission, &candidates, max_steps);
        candidates.into_iter().zip(flown).collect()
    };
    let mut round_0 = round_of(0);
    // The first shape (`shapes` starts with it) is the unrehearsed flight: its errors are
    // the mission's.
    let (first, first_flown) = round_0.remove(0);
    let mut flown = round_0.into_iter();
    let mut rehearsals = vec![rehearsed(&first, first_flown.map_err(PlanError::Horizon)?)];
    let (mut chosen, mut chosen_index) = (first, 0);
    for round in 0..TIME_PRICE_ROUNDS {
        if round > 0 {
            if by_deadline(&rehearsals[chosen_index].rehearsal) {
                break;
            }
            flown = round_of(round).into_iter();
        }
        for (c, r) in flown.by_ref() {
            let Ok(r) = r else { continue };
            rehearsals.push(rehearsed(&c, r));
            if r.beats(&rehearsals[chosen_index].rehearsal) {
                (chosen, chosen_index) = (c, rehearsals.len() - 1);
            }
        }
    }
    Ok(Choice {
        chosen,
        chosen_index,
        rehearsals,
    })
}
