//! A fleet's search shared out (docs/design.md §16): which vehicle searches which faces, so
//! that the makespan, the time of the vehicle that reaches its goal last, is least.
//!
//! The paper's multi-agent evaluation gives each UAV one object. Here the unit of work is one
//! face of one object, its cells in the zone the whole mission's route chose
//! ([`crate::route::plan_route`]), so that a fleet larger than its objects shares an
//! object's faces out too. A vehicle's time is the route's estimate ([`crate::sequence`], the
//! travel model the planner prices its routes with) from its start through its faces'
//! regions to the goal.
//!
//! - At most [`EXHAUSTIVE_SPLITS`] assignments ([`SplitSettings`]): every one is priced, the least makespan
//!   (then the least sum) wins.
//! - More: whole objects go first, longest first, each to the vehicle that would end it
//!   soonest; then single faces move, or two swap, between vehicles while that shortens the
//!   makespan (or keeps it and shortens the sum).
//!
//! The goal region is cut into cells `separation_m` apart ([`Mission::goal_cells`]); the
//! vehicle with the longest time chooses its cell first, the one that ends it soonest.
//! Each vehicle then flies a mission of its own ([`Share::mission`]): its start, its faces as
//! the objects of interest, every other object an obstacle, its goal cell.

use std::collections::HashMap;

use crate::geometry::{Cuboid, FaceDir};
use crate::limits::{MAX_FACES, MAX_OBSTACLES};
use crate::mission::{Member, Mission, MissionError, Name, ObjectSpec, Problem, StartSpec};
use crate::route::{plan_route, RouteError};
use crate::sequence::{SequenceError, SequenceProblem};
use crate::travel::{Airspace, TravelModel};

/// Assignments of faces to vehicles priced one by one when there are at most this many.
pub const EXHAUSTIVE_SPLITS: u64 = 4096;

/// How [`split_with`] searches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SplitSettings {
    /// Price every assignment when there are at most this many; otherwise search locally.
    pub exhaustive_splits: u64,
}

impl Default for SplitSettings {
    /// [`EXHAUSTIVE_SPLITS`].
    fn default() -> Self {
        Self {
            exhaustive_splits: EXHAUSTIVE_SPLITS,
        }
    }
}

/// One face of one object: the unit of work shared out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Work {
    /// The object's index in the mission.
    pub object: usize,
    /// The face.
    pub face: FaceDir,
}

/// What one vehicle of the fleet flies.
#[derive(Debug, Clone, PartialEq)]
pub struct Share {
    /// The vehicle's name.
    pub name: Name,
    /// The faces it searches, in mission order.
    pub work: Vec<Work>,
    /// Its goal cell.
    pub goal: Cuboid,
    /// The route's estimate of its flight, seconds.
    pub estimated_time_s: f64,
    /// Its own mission: its start, its faces, the other objects as obstacles, its cell.
    pub mission: Mission,
}

/// A fleet's search shared out.
#[derive(Debug, Clone, PartialEq)]
pub struct Split {
    /// One share per vehicle, in the mission's order.
    pub shares: Vec<Share>,
    /// The longest share's estimate, seconds.
    pub makespan_s: f64,
    /// True when every assignment was priced ([`EXHAUSTIVE_SPLITS`]).
    pub exhaustive: bool,
    /// Assignments priced.
    pub priced: u64,
}

/// Why a fleet's search could not be shared out.
#[derive(Debug, thiserror::Error)]
pub enum SplitError {
    /// The whole mission has no route to choose its zones from.
    #[error("the mission's route: {0}")]
    Route(#[source] RouteError),
    /// A vehicle's visits could not be priced.
    #[error("pricing `{vehicle}`'s visits: {source}")]
    Sequence {
        /// The vehicle.
        vehicle: Name,
        /// Why.
        #[source]
        source: SequenceError,
    },
    /// A vehicle's own mission was refused (a capacity: the other objects become its
    /// obstacles).
    #[error("`{vehicle}`'s share: {source}")]
    Share {
        /// The vehicle.
        vehicle: Name,
        /// Why.
        #[source]
        source: Box<MissionError>,
    },
}

/// Shares the search of `mission` out among its fleet (see the module docs). A mission of
/// one vehicle gives one share: the whole search.
pub fn split(mission: &Mission) -> Result<Split, SplitError> {
    split_with(mission, &SplitSettings::default())
}

/// [`split`] with `settings`.
pub fn split_with(mission: &Mission, settings: &SplitSettings) -> Result<Split, SplitError> {
    let route = plan_route(mission).map_err(SplitError::Route)?;
    let mut work: Vec<(Work, Vec<Cuboid>)> = Vec::new();
    for t in &route.targets {
        let w = Work {
            object: t.object,
            face: t.face,
        };
        match work.iter_mut().find(|(u, _)| *u == w) {
            Some((_, regions)) => regions.push(t.region),
            None => work.push((w, vec![t.region])),
        }
    }
    work.sort_by_key(|(w, _)| {
        (
            w.object,
            mission.objects[w.object]
                .faces
                .iter()
                .position(|f| *f == w.face),
        )
    });
    let solids = mission.inflated_solids();
    let pricer = Pricer {
        model: TravelModel::new(&mission.dynamics),
        airspace: Airspace::new(&solids, mission.envelope),
        fleet: &mission.fleet,
        work: &work,
        cache: HashMap::new(),
    };
    let mut search = Search { pricer, priced: 0 };
    let (owners, exhaustive) = search.assign(mission.goal.region, settings.exhaustive_splits)?;

    // Goal cells: the longest share chooses first.
    let mut order: Vec<usize> = (0..mission.fleet.len()).collect();
    let times = search.times(&owners, mission.goal.region)?;
    order.sort_by(|a, b| times[*b].total_cmp(&times[*a]));
    let mut free: Vec<Cuboid> = mission.goal_cells.to_vec();
    let mut cells = vec![(mission.goal.region, 0.0); mission.fleet.len()];
    for v in order {
        let mask = mask_of(&owners, v);
        let mut best: Option<(usize, f64)> = None;
        for (i, cell) in free.iter().enumerate() {
            let t = search.pricer.price(v, mask, *cell)?;
            if best.is_none_or(|(_, b)| t < b) {
                best = Some((i, t));
            }
        }
        // Validation keeps at least one free cell per vehicle.
        if let Some((i, t)) = best {
            cells[v] = (free.remove(i), t);
        }
    }

    let mut shares = Vec::with_capacity(mission.fleet.len());
    for (v, member) in mission.fleet.iter().enumerate() {
        let mine: Vec<Work> = work
            .iter()
            .zip(&owners)
            .filter(|(_, o)| **o == v)
            .map(|((w, _), _)| *w)
            .collect();
        let (goal, estimated_time_s) = cells[v];
        let mission =
            share_mission(mission, member, &mine, goal).map_err(|source| SplitError::Share {
                vehicle: member.name.clone(),
                source: Box::new(source),
            })?;
        shares.push(Share {
            name: member.name.clone(),
            work: mine,
            goal,
            estimated_time_s,
            mission,
        });
    }
    let makespan_s = shares
        .iter()
        .map(|s| s.estimated_time_s)
        .fold(0.0, f64::max);
    Ok(Split {
        shares,
        makespan_s,
        exhaustive,
        priced: search.priced,
    })
}

/// The bit set of the work owned by vehicle `v`.
fn mask_of(owners: &[usize], v: usize) -> u128 {
    bits(owners.iter().map(|o| *o == v))
}

/// The bit set with bit `i` for every `i`-th flag that is true.
fn bits(flags: impl Iterator<Item = bool>) -> u128 {
    flags
        .enumerate()
        .filter(|(_, f)| *f)
        .fold(0, |m, (i, _)| m | 1 << i)
}

/// Prices a vehicle's visits, remembering every price.
struct Pricer<'a> {
    model: TravelModel,
    airspace: Airspace<'a>,
    fleet: &'a [Member],
    work: &'a [(Work, Vec<Cuboid>)],
    cache: HashMap<(usize, u128, [u64; 6]), f64>,
}

impl Pricer<'_> {
    /// The estimated time of vehicle `v` from its start through the regions of the work in
    /// `mask` to `goal`, seconds.
    fn price(&mut self, v: usize, mask: u128, goal: Cuboid) -> Result<f64, SplitError> {
        let [a, b, c] = goal.min.into();
        let [d, e, f] = goal.max.into();
        let key = (v, mask, [a, b, c, d, e, f].map(f64::to_bits));
        if let Some(t) = self.cache.get(&key) {
            return Ok(*t);
        }
        let regions: Vec<Cuboid> = self
            .work
            .iter()
            .enumerate()
            .filter(|(i, _)| mask & 1 << i != 0)
            .flat_map(|(_, (_, r))| r.iter().copied())
            .collect();
        let member = &self.fleet[v];
        let problem = SequenceProblem::new(
            self.model,
            self.airspace,
            member.start.position_m,
            &regions,
            goal,
        )
        .map_err(|source| SplitError::Sequence {
            vehicle: member.name.clone(),
            source,
        })?;
        let mut legs = vec![0.0; problem.cache_len()];
        let t = problem.solve_with_cache(&mut legs).total_s;
        self.cache.insert(key, t);
        Ok(t)
    }
}

/// The search for the assignment of least makespan.
struct Search<'a> {
    pricer: Pricer<'a>,
    priced: u64,
}

/// A makespan and a sum of times, compared in that order.
type Score = (f64, f64);

fn better(a: Score, b: Score) -> bool {
    a.0 < b.0 - 1e-9 || (a.0 <= b.0 + 1e-9 && a.1 < b.1 - 1e-9)
}

impl Search<'_> {
    /// Each vehicle's time under `owners` (work `i` flown by vehicle `owners[i]`).
    fn times(&mut self, owners: &[usize], goal: Cuboid) -> Result<Vec<f64>, SplitError> {
        (0..self.pricer.fleet.len())
            .map(|v| self.pricer.price(v, mask_of(owners, v), goal))
            .collect()
    }

    fn score(&mut self, owners: &[usize], goal: Cuboid) -> Result<Score, SplitError> {
        self.priced += 1;
        let t = self.times(owners, goal)?;
        Ok((t.iter().copied().fold(0.0, f64::max), t.iter().sum()))
    }

    /// The owner of every work item, and whether every assignment was priced.
    fn assign(&mut self, goal: Cuboid, limit: u64) -> Result<(Vec<usize>, bool), SplitError> {
        let (n, k) = (self.pricer.work.len(), self.pricer.fleet.len());
        let all = (k as u64).checked_pow(n as u32);
        if let Some(all) = all.filter(|a| *a <= limit) {
            let mut best: Option<(Score, Vec<usize>)> = None;
            for code in 0..all {
                let owners: Vec<usize> = (0..n)
                    .map(|i| (code / (k as u64).pow(i as u32) % k as u64) as usize)
                    .collect();
                let s = self.score(&owners, goal)?;
                if best.as_ref().is_none_or(|(b, _)| better(s, *b)) {
                    best = Some((s, owners));
                }
            }
            return Ok((best.map(|(_, o)| o).unwrap_or_default(), true));
        }
        let start = self.by_objects(goal)?;
        Ok((self.improve(start, goal)?, false))
    }

    /// Whole objects, the longest alone first, each to the vehicle whose time it lengthens
    /// least.
    fn by_objects(&mut self, goal: Cuboid) -> Result<Vec<usize>, SplitError> {
        let work = self.pricer.work;
        let mut objects: Vec<usize> = work.iter().map(|(w, _)| w.object).collect();
        objects.dedup();
        let mut alone = Vec::with_capacity(objects.len());
        for o in &objects {
            let mask = bits(work.iter().map(|(w, _)| w.object == *o));
            alone.push((mask, self.pricer.price(0, mask, goal)?));
        }
        alone.sort_by(|a, b| b.1.total_cmp(&a.1));
        let mut masks = vec![0u128; self.pricer.fleet.len()];
        for (mask, _) in alone {
            let mut best: Option<(usize, f64)> = None;
            for (v, m) in masks.iter().enumerate() {
                let t = self.pricer.price(v, m | mask, goal)?;
                if best.is_none_or(|(_, b)| t < b) {
                    best = Some((v, t));
                }
            }
            masks[best.map_or(0, |(v, _)| v)] |= mask;
        }
        // Every item is in one mask: its object's.
        Ok((0..work.len())
            .map(|i| masks.iter().position(|m| m & 1 << i != 0).unwrap_or(0))
            .collect())
    }

    /// Moves of one item and swaps of two between vehicles, the best first, while any
    /// improves the score.
    fn improve(&mut self, mut owners: Vec<usize>, goal: Cuboid) -> Result<Vec<usize>, SplitError> {
        let k = self.pricer.fleet.len();
        let mut score = self.score(&owners, goal)?;
        loop {
            let mut best: Option<(Score, Vec<usize>)> = None;
            let mut consider = |s: &mut Self, o: Vec<usize>| -> Result<(), SplitError> {
                let t = s.score(&o, goal)?;
                if better(t, best.as_ref().map_or(score, |(b, _)| *b)) {
                    best = Some((t, o));
                }
                Ok(())
            };
            for i in 0..owners.len() {
                for v in (0..k).filter(|v| *v != owners[i]) {
                    let mut o = owners.clone();
                    o[i] = v;
                    consider(self, o)?;
                }
                for j in i + 1..owners.len() {
                    if owners[i] != owners[j] {
                        let mut o = owners.clone();
                        o.swap(i, j);
                        consider(self, o)?;
                    }
                }
            }
            match best {
                Some((s, o)) => {
                    score = s;
                    owners = o;
                }
                None => return Ok(owners),
            }
        }
    }
}

/// The mission vehicle `member` flies for `work`: `mission` from its start to `goal`, its
/// faces the objects of interest, every object it does not search an obstacle.
fn share_mission(
    mission: &Mission,
    member: &Member,
    work: &[Work],
    goal: Cuboid,
) -> Result<Mission, MissionError> {
    let mut spec = mission.spec().clone();
    spec.name = member.name.clone();
    spec.start = Some(StartSpec {
        position_m: member.start.position_m.into(),
        velocity_mps: member.start.velocity_mps.into(),
    });
    spec.vehicles.clear();
    spec.separation_m = None;
    spec.flight_plan = None;
    spec.goal.min = goal.min.into();
    spec.goal.max = goal.max.into();
    // A share searches exactly its work: none of it is left out on the way.
    spec.partial_search = false;
    spec.objects.clear();
    for o in &mission.spec().objects {
        // `work` counts the validated objects, which a partial search may have fewer of, and
        // a compound one more: one per piece of its surface, by its name. A face of the file
        // is this vehicle's when a piece's face of that side is.
        let mine = |face: FaceDir| {
            work.iter()
                .any(|w| w.face == face && mission.objects[w.object].name == o.name)
        };
        let faces: heapless::Vec<FaceDir, MAX_FACES> =
            o.faces.iter().copied().filter(|&face| mine(face)).collect();
        if faces.is_empty() {
            spec.obstacles.push(o.as_obstacle()).map_err(|_| {
                MissionError::at(
                    "obstacles",
                    Problem::Capacity {
                        limit: "MAX_OBSTACLES",
                        max: MAX_OBSTACLES,
                    },
                )
            })?;
        } else {
            // Cannot fail: no more objects than the mission's.
            let _ = spec.objects.push(ObjectSpec { faces, ..o.clone() });
        }
    }
    Mission::new(spec)
}
