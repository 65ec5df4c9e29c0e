//! A mission's vehicles (docs/design.md §16): one from `[start]`, or a fleet from
//! `[[vehicles]]`; the separation they keep; the goal region cut into one cell per vehicle.

use core::fmt::Display;

use heapless::Vec;

use super::checks::{finite_point, positive};
use super::{MissionError, MissionSpec, Name, Problem, StartSpec};
use crate::dynamics::{Dynamics, State};
use crate::free_space::Reach;
use crate::geometry::{Cuboid, Point};
use crate::limits::{MAX_GOAL_CELLS, MAX_VEHICLES};

/// One vehicle of the mission: its name and its initial state `x_0`.
#[derive(Debug, Clone, PartialEq)]
pub struct Member {
    /// Its name (`vehicle` for a `[start]` mission).
    pub name: Name,
    /// Its initial state.
    pub start: State,
}

/// `separation_m`, or two radii and the safety margin when left out (the vehicles' bodies a
/// margin apart); never less than two radii (they would touch), never more than the world's
/// diagonal.
pub(super) fn separation(
    s: &MissionSpec,
    world: &Cuboid,
    radius_m: f64,
    margin_m: f64,
) -> Result<f64, MissionError> {
    let Some(value) = s.separation_m else {
        return Ok(2.0 * radius_m + margin_m);
    };
    let value = positive("separation_m", value)?;
    let (min, max) = (2.0 * radius_m, world.size().norm());
    if value < min || value > max {
        return Err(MissionError::at(
            "separation_m",
            Problem::OutOfRange { value, min, max },
        ));
    }
    Ok(value)
}

/// What plans keep between two vehicles: `separation_m`, and the margin `margin_m` the
/// planner keeps from solids beyond what the judge holds it to (docs/design.md §16).
pub(super) fn planned_separation(separation_m: f64, margin_m: f64) -> f64 {
    separation_m + margin_m
}

/// The vehicles of `s`: `[start]` as one named `vehicle`, or every `[[vehicles]]` entry. Each
/// start is checked as `[start]` always was (finite, in the envelope, within the speed
/// bound, outside every inflated solid of `solids`, named by `names`); a fleet's names are
/// unique and its starts at least `keep_m` apart (the separation and the margin).
pub(super) fn members(
    s: &MissionSpec,
    envelope: &Cuboid,
    dynamics: &Dynamics,
    (solids, names): (&[Cuboid], &[Name]),
    keep_m: f64,
) -> Result<Vec<Member, MAX_VEHICLES>, MissionError> {
    let mut fleet: Vec<Member, MAX_VEHICLES> = Vec::new();
    match (&s.start, s.vehicles.is_empty()) {
        (Some(_), false) => return Err(MissionError::at("start", Problem::StartTwice)),
        (None, true) => return Err(MissionError::at("start", Problem::NoStart)),
        (Some(start), true) => {
            let start = state("start", start, envelope, dynamics, (solids, names))?;
            let name = Name::try_from("vehicle").unwrap_or_default();
            // Cannot fail: the fleet is empty.
            let _ = fleet.push(Member { name, start });
        }
        (None, false) => {
            for (i, v) in s.vehicles.iter().enumerate() {
                let field = format_args!("vehicles[{i}]");
                if v.name.is_empty() {
                    return Err(MissionError::at(
                        format_args!("{field}.name"),
                        Problem::Empty,
                    ));
                }
                if fleet.iter().any(|m| m.name == v.name) {
                    return Err(MissionError::at(
                        format_args!("{field}.name"),
                        Problem::DuplicateName(v.name.clone()),
                    ));
                }
                let start = state(field, &v.start(), envelope, dynamics, (solids, names))?;
                let near = fleet.iter().find_map(|m| {
                    let d = (m.start.position_m - start.position_m).norm();
                    (d < keep_m).then(|| (m.name.clone(), d))
                });
                if let Some((other, distance_m)) = near {
                    return Err(MissionError::at(
                        format_args!("{field}.position_m"),
                        Problem::TooClose {
                            other,
                            distance_m: distance_m as f32,
                        },
                    ));
                }
                // Cannot fail: `vehicles` has the fleet's capacity.
                let _ = fleet.push(Member {
                    name: v.name.clone(),
                    start,
                });
            }
        }
    }
    Ok(fleet)
}

/// One start, under `field` (`start` or `vehicles[i]`).
fn state(
    field: impl Display,
    spec: &StartSpec,
    envelope: &Cuboid,
    dynamics: &Dynamics,
    (solids, names): (&[Cuboid], &[Name]),
) -> Result<State, MissionError> {
    let start = State {
        position_m: finite_point(format_args!("{field}.position_m"), &spec.position_m)?,
        velocity_mps: finite_point(format_args!("{field}.velocity_mps"), &spec.velocity_mps)?,
    };
    if !envelope.contains_closed(&start.position_m) {
        return Err(MissionError::at(
            format_args!("{field}.position_m"),
            Problem::OutsideEnvelope,
        ));
    }
    if !dynamics.velocity_mps.contains(&start.velocity_mps) {
        let value = start.velocity_mps.amax();
        let max = dynamics.velocity_mps.max.x;
        return Err(MissionError::at(
            format_args!("{field}.velocity_mps"),
            Problem::OutOfRange {
                value,
                min: -max,
                max,
            },
        ));
    }
    if let Some(i) = solids.iter().position(|c| c.contains(&start.position_m)) {
        return Err(MissionError::at(
            format_args!("{field}.position_m"),
            Problem::InsideObstacle(names[i].clone()),
        ));
    }
    Ok(start)
}

/// Every vehicle after the first starts where `reach` (the free space flooded from the
/// first's start) has come: the fleet flies one connected airspace.
pub(super) fn check_reach(fleet: &[Member], reach: &Reach) -> Result<(), MissionError> {
    let around = |p: &Point| Cuboid::new(p.add_scalar(-1e-6), p.add_scalar(1e-6));
    for (i, m) in fleet.iter().enumerate().skip(1) {
        if !around(&m.start.position_m).is_ok_and(|c| reach.reaches(&c)) {
            return Err(MissionError::at(
                format_args!("vehicles[{i}].position_m"),
                Problem::Unreachable,
            ));
        }
    }
    Ok(())
}

/// The goal region cut for a fleet of `n` into a grid of cells `separation_m` apart along
/// every cut axis, so that vehicles resting in different cells keep that distance: of the
/// grids with at least `n` and fewer than `2 n` cells, the one whose smallest cell side is
/// largest (then the one with fewer cells, then fewer layers in height). Only `region` for
/// `n <= 1`; empty when no grid fits.
pub(super) fn goal_cells(
    region: &Cuboid,
    n: usize,
    separation_m: f64,
) -> Vec<Cuboid, MAX_GOAL_CELLS> {
    let mut cells = Vec::new();
    if n <= 1 {
        // Cannot fail: capacity is at least one.
        let _ = cells.push(*region);
        return cells;
    }
    let size = region.size();
    let side = |axis: usize, k: usize| (size[axis] - (k - 1) as f64 * separation_m) / k as f64;
    // (smallest side, cells, layers, grid)
    let mut best: Option<(f64, usize, usize, [usize; 3])> = None;
    for nx in 1..=n {
        for ny in 1..=n {
            for nz in 1..=n {
                let count = nx * ny * nz;
                if count < n || count >= 2 * n || count > MAX_GOAL_CELLS {
                    continue;
                }
                let grid = [nx, ny, nz];
                let least = (0..3)
                    .map(|a| side(a, grid[a]))
                    .fold(f64::INFINITY, f64::min);
                if least <= 0.0 {
                    continue;
                }
                let better = best.is_none_or(|(l, c, z, _)| {
                    (least, core::cmp::Reverse(count), core::cmp::Reverse(nz))
                        > (l, core::cmp::Reverse(c), core::cmp::Reverse(z))
                });
                if better {
                    best = Some((least, count, nz, grid));
                }
            }
        }
    }
    let Some((_, _, _, grid)) = best else {
        return cells;
    };
    for i in 0..grid[0] {
        for j in 0..grid[1] {
            for k in 0..grid[2] {
                let at = [i, j, k];
                let corner = |extra: f64| {
                    Point::from_fn(|a, _| {
                        let w = side(a, grid[a]);
                        region.min[a] + at[a] as f64 * (w + separation_m) + extra * w
                    })
                };
                if let Ok(c) = Cuboid::new(corner(0.0), corner(1.0)) {
                    // Cannot fail: fewer than MAX_GOAL_CELLS cells.
                    let _ = cells.push(c);
                }
            }
        }
    }
    cells
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(side: f64) -> Cuboid {
        Cuboid::new(Point::zeros(), Point::repeat(side)).unwrap()
    }

    /// Every pair of points in two different cells is at least the separation apart: the
    /// nearest points of two boxes are at the distance of their gap, checked on corners
    /// and centres against brute force over a fine lattice of each pair.
    #[test]
    fn cells_keep_the_separation_and_stay_inside_the_region() {
        for (side, n, sep) in [
            (20.0, 2, 11.66),
            (20.0, 4, 11.66),
            (40.0, 8, 5.0),
            (30.0, 3, 2.0),
        ] {
            let region = cube(side);
            let cells = goal_cells(&region, n, sep);
            assert!(
                cells.len() >= n && cells.len() < 2 * n,
                "{side} {n}: {cells:?}"
            );
            for (a, ca) in cells.iter().enumerate() {
                assert!(region.encloses(ca));
                for cb in &cells[a + 1..] {
                    let lattice = |c: Cuboid| {
                        (0..27).map(move |i: usize| {
                            let f = [i % 3, i / 3 % 3, i / 9];
                            Point::from_fn(|k, _| {
                                c.min[k] + (c.max[k] - c.min[k]) * f[k] as f64 / 2.0
                            })
                        })
                    };
                    let nearest = lattice(*ca)
                        .flat_map(|p| lattice(*cb).map(move |q| (p - q).norm()))
                        .fold(f64::INFINITY, f64::min);
                    assert!(nearest >= sep - 1e-9, "{nearest} < {sep}");
                }
            }
        }
    }

    #[test]
    fn a_region_too_small_for_the_fleet_has_no_cells() {
        assert!(goal_cells(&cube(20.0), 2, 25.0).is_empty());
        assert_eq!(goal_cells(&cube(20.0), 1, 25.0).len(), 1);
    }
}
