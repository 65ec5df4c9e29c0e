//! The route of a mission: the zone chosen per object and one visit order through every
//! region of the chosen zones, priced in travel time.
//!
//! The paper takes these decisions inside Program P2: the zone selection of eqs S_5, S_6
//! and, through the binaries of S_1..S_4, the order the cubes are visited in. Here they are
//! taken first, before the rolling horizon (`horizon`, feature `solver`) flies the route:
//! per object, among the zones that guarantee its `Q` (S_5) and whose regions can be
//! reached, the one whose visit sequence is cheapest (S_6, priced, not assumed); then one
//! open path through every chosen region to the goal ([`crate::sequence`]), with the
//! travel-time model ([`crate::travel`]) the cost-to-go uses too. `rehearsal` (feature
//! `solver`) can choose between the orders of two travel models by flying each on the
//! nominal model first.
//!
//! A flight resumed after a restart ([`Searched`]: what a record that outlives the planner
//! says was photographed) keeps each object's zone and orders only the cubes left
//! (docs/design.md §10).
//!
//! Needs no solver; it allocates (feature `std`).

use crate::geometry::{Cuboid, FaceDir};
use crate::mission::Mission;
use crate::sequence::{SequenceError, SequenceProblem};
use crate::travel::{Airspace, TravelModel};
use crate::zones::{CellIndex, Zone, ZoneIndex};

/// One cube of a mission's zones, by name: what a record of the search calls a target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CubeId {
    /// Index of the object of interest in the mission.
    pub object: usize,
    /// The zone of the object the cube is of.
    pub zone: ZoneIndex,
    /// The face its cell lies on.
    pub face: FaceDir,
    /// The cell.
    pub cell: CellIndex,
}

/// One interior region on the route: what to visit, and which face it searches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RouteTarget {
    /// Index of the object of interest in the mission.
    pub object: usize,
    /// The zone it is a cube of.
    pub zone: ZoneIndex,
    /// The face its cell lies on: the camera looks along the face's inward normal.
    pub face: FaceDir,
    /// The cell on that face.
    pub cell: CellIndex,
    /// The interior region.
    pub region: Cuboid,
}

impl RouteTarget {
    /// The cube it is the region of.
    pub fn cube(&self) -> CubeId {
        CubeId {
            object: self.object,
            zone: self.zone,
            face: self.face,
            cell: self.cell,
        }
    }
}

/// The search done before a flight (re)started: the zone each object was being searched in
/// and the cubes whose pictures the flight controller acknowledged. Empty for a new flight.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Searched {
    /// The zone of each object, in mission order; empty when none was chosen yet.
    pub zones: Vec<ZoneIndex>,
    /// The cubes photographed.
    pub cubes: Vec<CubeId>,
}

impl Searched {
    /// True when object `object` may be searched in zone `zone`: its zone was not chosen
    /// yet, or it is this one.
    fn allows(&self, object: usize, zone: ZoneIndex) -> bool {
        self.zones.get(object).is_none_or(|z| *z == zone)
    }
}

/// The route of a mission: the zone chosen per object and the visit order of its cubes.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    /// The zone chosen for each object, in mission order.
    pub zones: Vec<ZoneIndex>,
    /// Every region to visit, in visit order: first the [`Route::searched`] ones, then the
    /// rest.
    pub targets: Vec<RouteTarget>,
    /// How many targets, at the front, were searched before the flight (re)started
    /// ([`Searched`]); 0 for a new flight.
    pub searched: usize,
    /// Estimated flight time from the start through every target left to the goal, seconds.
    pub estimated_time_s: f64,
}

/// Why no route could be planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RouteError {
    /// No zone of this object that guarantees its `Q` has every region where the vehicle can
    /// be (validation has checked that one guarantees it).
    #[error(
        "object `{name}`: no zone that guarantees its Q has every region where the vehicle \
         can be{}",
        blocked.map(|(z, face)| format!(
            "; zone {}'s on the {} face lies inside an obstacle or object (inflated by the \
             vehicle radius and safety margin)",
            z.0 + 1,
            face.name()
        )).unwrap_or_default()
    )]
    NoUsableZone {
        /// The object's index in [`Mission::objects`].
        object: usize,
        /// Its label ([`crate::mission::ObjectOfInterest::label`]).
        name: String,
        /// The first region found inside a solid: its zone and the face it searches.
        blocked: Option<(ZoneIndex, FaceDir)>,
    },
    /// The sequencing refused the targets.
    #[error("sequencing: {0:?}")]
    Sequence(#[source] SequenceError),
}

/// Chooses a zone per object and orders every region of the chosen zones (see the module
/// docs), priced by the travel model of the mission's dynamics.
pub fn plan_route(mission: &Mission) -> Result<Route, RouteError> {
    plan_route_priced(
        mission,
        TravelModel::new(&mission.dynamics),
        &Searched::default(),
    )
}

/// [`plan_route`] with the zones and the order priced by `model`, resumed after `searched`:
/// an object whose zone was chosen keeps it, and the cubes photographed lead the route as
/// visited ([`Route::searched`]) while the others are ordered from the mission's start.
pub fn plan_route_priced(
    mission: &Mission,
    model: TravelModel,
    searched: &Searched,
) -> Result<Route, RouteError> {
    let solids = mission.inflated_solids();
    let airspace = Airspace::new(&solids, mission.envelope);
    let start = mission.start.position_m;
    let sequence = |regions: &[Cuboid]| {
        let problem = SequenceProblem::new(model, airspace, start, regions, mission.goal.region)
            .map_err(RouteError::Sequence)?;
        let mut cache = vec![0.0; problem.cache_len()];
        Ok::<_, RouteError>(problem.solve_with_cache(&mut cache))
    };
    let mut zones = Vec::with_capacity(mission.objects.len());
    let mut targets: Vec<RouteTarget> = Vec::new();
    for (i, object) in mission.objects.iter().enumerate() {
        let mut best: Option<(f64, ZoneIndex, Vec<RouteTarget>)> = None;
        let mut blocked = None;
        let usable = |z: &&Zone| z.meets_q && searched.allows(i, z.index);
        for zone in mission.zones(object).iter().filter(usable) {
            let cubes: Option<Vec<RouteTarget>> = zone
                .cubes
                .iter()
                .map(|c| {
                    let region = c.interior?;
                    // A region wholly inside an inflated solid cannot be visited.
                    let inside = solids.iter().any(|s| s.encloses(&region));
                    if inside && blocked.is_none() {
                        blocked = Some((zone.index, c.face));
                    }
                    (!inside).then_some(RouteTarget {
                        object: i,
                        zone: zone.index,
                        face: c.face,
                        cell: c.cell,
                        region,
                    })
                })
                .collect();
            let Some(cubes) = cubes else { continue };
            let regions: Vec<Cuboid> = cubes.iter().map(|c| c.region).collect();
            let time = sequence(&regions)?.total_s;
            if best.as_ref().is_none_or(|(t, _, _)| time < *t) {
                best = Some((time, zone.index, cubes));
            }
        }
        let (_, zone, cubes) = best.ok_or_else(|| RouteError::NoUsableZone {
            object: i,
            name: object.label().to_string(),
            blocked,
        })?;
        zones.push(zone);
        targets.extend(cubes);
    }
    let (done, left): (Vec<RouteTarget>, Vec<RouteTarget>) = targets
        .into_iter()
        .partition(|t| searched.cubes.contains(&t.cube()));
    let regions: Vec<Cuboid> = left.iter().map(|t| t.region).collect();
    let order = sequence(&regions)?;
    Ok(Route {
        zones,
        searched: done.len(),
        targets: done
            .into_iter()
            .chain(order.order.iter().map(|id| left[id.index()]))
            .collect(),
        estimated_time_s: order.total_s,
    })
}

impl Route {
    /// The time from each target through the rest of the route to `goal`, by `model` around
    /// `solids` in `envelope`, seconds: entry `i` from target `i`.
    pub fn tail_s(
        &self,
        goal: &Cuboid,
        model: &TravelModel,
        solids: &[Cuboid],
        envelope: Cuboid,
    ) -> Vec<f64> {
        let airspace = Airspace::new(solids, envelope);
        let mut tail = vec![0.0; self.targets.len()];
        let mut next = goal.center();
        let mut after = 0.0;
        for (i, t) in self.targets.iter().enumerate().rev() {
            let here = t.region.center();
            after += model.leg_time_s(&here, &next, &airspace);
            tail[i] = after;
            next = here;
        }
        tail
    }
}

#[cfg(test)]
mod tests {
    use core::error::Error;

    use super::*;

    #[test]
    fn a_sequencing_refusal_is_the_source() {
        let e = RouteError::Sequence(SequenceError::NotFinite);
        assert_eq!(e.to_string(), "sequencing: NotFinite");
        let source = e.source().expect("a source");
        assert_eq!(source.to_string(), "a coordinate is NaN or infinite");
        let e = RouteError::NoUsableZone {
            object: 2,
            name: "tower".to_owned(),
            blocked: Some((ZoneIndex(0), FaceDir::West)),
        };
        assert!(e.source().is_none());
        assert!(
            e.to_string()
                .starts_with("object `tower`: no zone that guarantees its Q")
                && e.to_string()
                    .contains("zone 1's on the west face lies inside"),
            "{e}"
        );
    }
}
