//! Where the vehicle can go: the cells of the flight envelope cut by the solids' faces, and
//! which of them the vehicle can reach from its start (docs/design.md §14).
//!
//! The solids are axis-aligned boxes, so the planes of their faces cut any box into a grid of
//! cells each wholly inside or wholly outside each solid ([`Cells`]). Free space is the union
//! of the cells no solid covers, and two free cells that share a face are joined through it
//! (the face is free: a solid on it would cover one of the two cells). A flood fill over the
//! free cells from the start's cell ([`Reach::with`]) is therefore exact: a region of
//! positive volume holds a point the vehicle's centre can reach by a path through free
//! space if and only if it meets a reached cell. Cells that touch only along an edge or at a
//! corner are not joined: the gap between them has no width.
//!
//! Memory: one bit per cell for free and one for reached, held only while a mission is
//! validated ([`Reach::with`]). There are at most `2 + 2 MAX_SOLIDS` walls per axis, so at
//! most 161³ cells (1 MB of bits) for the largest scene; a city block of 40 buildings cut
//! at a handful of heights has a few hundred thousand. With `std` the bits are allocated for
//! the grid at hand; without it they are on the stack, for at most [`STACK_CELLS`].

use heapless::Vec;

use crate::geometry::{Cuboid, Point};
use crate::limits::MAX_SOLIDS;

/// Cell walls per axis: a box's two ends and two faces per solid.
const WALLS: usize = 2 + 2 * MAX_SOLIDS;
/// Cells a build without `std` can flood: 73³, the grid of 36 solids, about 95 kB of bits on
/// the stack. A mission whose grid has more is refused there ([`TooManyCells`]).
pub const STACK_CELLS: usize = 73 * 73 * 73;

/// The cell grid of a scene is larger than the scratch space the build has for it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TooManyCells {
    /// The cells of the grid.
    pub cells: usize,
    /// The most the build floods.
    pub max: usize,
}

/// A box cut into cells by the faces of the solids that overlap it.
#[derive(Debug, Clone)]
pub struct Cells {
    /// Per axis, the cell walls: the box's ends and the solids' faces between them, sorted,
    /// each cell of positive width.
    walls: [Vec<f64, WALLS>; 3],
}

impl Cells {
    /// `bounds` cut by the faces of `solids` (those that do not overlap it are passed over; at
    /// most [`MAX_SOLIDS`] are counted, as a mission has no more).
    pub fn new(bounds: &Cuboid, solids: &[Cuboid]) -> Self {
        let mut walls: [Vec<f64, WALLS>; 3] = Default::default();
        let overlapping = || {
            solids
                .iter()
                .filter(|s| bounds.intersection(s).is_some())
                .take(MAX_SOLIDS)
        };
        for (i, axis) in walls.iter_mut().enumerate() {
            let inner = overlapping()
                .flat_map(|s| [s.min[i], s.max[i]])
                .filter(|&c| c > bounds.min[i] && c < bounds.max[i]);
            let mut all: Vec<f64, WALLS> = Vec::new();
            for c in [bounds.min[i], bounds.max[i]].into_iter().chain(inner) {
                // Cannot fail: two ends and two faces per solid counted.
                let _ = all.push(c);
            }
            all.sort_unstable_by(f64::total_cmp);
            for c in all {
                if axis.last() != Some(&c) {
                    let _ = axis.push(c);
                }
            }
        }
        Self { walls }
    }

    /// Cells along each axis.
    pub fn dims(&self) -> [usize; 3] {
        self.walls.each_ref().map(|w| w.len().saturating_sub(1))
    }

    /// How many cells there are.
    pub fn len(&self) -> usize {
        self.dims().iter().product()
    }

    /// True when the box has no cell (it never happens for a box of positive volume).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The cell at `[i, j, k]`.
    pub fn cell(&self, at: [usize; 3]) -> Cuboid {
        let lo = Point::new(
            self.walls[0][at[0]],
            self.walls[1][at[1]],
            self.walls[2][at[2]],
        );
        let hi = Point::new(
            self.walls[0][at[0] + 1],
            self.walls[1][at[1] + 1],
            self.walls[2][at[2] + 1],
        );
        Cuboid { min: lo, max: hi }
    }

    /// The middle of the cell at `[i, j, k]`.
    pub fn centre(&self, at: [usize; 3]) -> Point {
        let c = self.cell(at);
        (c.min + c.max) / 2.0
    }

    /// True when no one of `solids` covers the cell at `at` (the cells are cut at their
    /// faces, so its middle tells).
    pub fn is_free(&self, at: [usize; 3], solids: &[Cuboid]) -> bool {
        let centre = self.centre(at);
        solids.iter().all(|s| !s.contains(&centre))
    }

    /// Every cell, by `[i, j, k]`, `k` fastest.
    pub fn iter(&self) -> impl Iterator<Item = [usize; 3]> + '_ {
        let [nx, ny, nz] = self.dims();
        (0..nx).flat_map(move |i| (0..ny).flat_map(move |j| (0..nz).map(move |k| [i, j, k])))
    }

    /// The cells along `axis` that overlap `[lo, hi]` over a positive length (`closed`: that
    /// also touch it).
    fn span(&self, axis: usize, lo: f64, hi: f64, closed: bool) -> core::ops::Range<usize> {
        let w = &self.walls[axis];
        let n = w.len().saturating_sub(1);
        let meets = |c: usize| {
            if closed {
                w[c + 1] >= lo && w[c] <= hi
            } else {
                w[c + 1] > lo && w[c] < hi
            }
        };
        let first = (0..n).find(|&c| meets(c)).unwrap_or(n);
        let end = (first..n).find(|&c| !meets(c)).unwrap_or(n);
        first..end
    }

    /// The cells that overlap `region` with positive volume (`closed`: that also touch it).
    fn within(&self, region: &Cuboid, closed: bool) -> impl Iterator<Item = [usize; 3]> {
        let [x, y, z] = [0, 1, 2].map(|a| self.span(a, region.min[a], region.max[a], closed));
        x.flat_map(move |i| {
            let z = z.clone();
            y.clone()
                .flat_map(move |j| z.clone().map(move |k| [i, j, k]))
        })
    }

    fn index(&self, at: [usize; 3]) -> usize {
        let [_, ny, nz] = self.dims();
        (at[0] * ny + at[1]) * nz + at[2]
    }
}

/// A set of cells, one bit each, in scratch space.
struct Bits<'s>(&'s mut [u64]);

impl Bits<'_> {
    fn get(&self, i: usize) -> bool {
        self.0[i / 64] >> (i % 64) & 1 == 1
    }
    fn set(&mut self, i: usize) {
        self.0[i / 64] |= 1 << (i % 64);
    }
}

/// The part of the flight envelope the vehicle's centre can reach from its start, around
/// the inflated solids (O_1, O_2).
pub struct Reach<'s> {
    cells: Cells,
    reached: Bits<'s>,
}

impl Reach<'_> {
    /// Floods the free cells of `envelope` outside `solids` (inflated, their boundaries free)
    /// from every free cell whose closed box holds `start`, and hands the reach to `then`.
    /// The bits live only for the call: allocated for the grid with `std`, on the stack
    /// without (at most [`STACK_CELLS`]).
    pub fn with<R>(
        start: &Point,
        envelope: &Cuboid,
        solids: &[Cuboid],
        then: impl FnOnce(&Reach<'_>) -> R,
    ) -> Result<R, TooManyCells> {
        let cells = Cells::new(envelope, solids);
        let words = cells.len().div_ceil(64);
        #[cfg(feature = "std")]
        let mut scratch = std::vec![0u64; 2 * words];
        #[cfg(not(feature = "std"))]
        let mut scratch = [0u64; 2 * STACK_CELLS.div_ceil(64)];
        let max = scratch.len() / 2 * 64;
        let Some(scratch) = scratch.get_mut(..2 * words) else {
            return Err(TooManyCells {
                cells: cells.len(),
                max,
            });
        };
        let (free, reached) = scratch.split_at_mut(words);
        let reach = Reach::flood(cells, start, solids, Bits(free), Bits(reached));
        Ok(then(&reach))
    }

    fn flood<'s>(
        cells: Cells,
        start: &Point,
        solids: &[Cuboid],
        mut free: Bits<'_>,
        mut reached: Bits<'s>,
    ) -> Reach<'s> {
        // The solids' cells marked (the cells are cut at the solids' faces, so a cell is in
        // a solid exactly when it overlaps it with positive volume), then the rest taken.
        for solid in solids {
            for at in cells.within(solid, false) {
                free.set(cells.index(at));
            }
        }
        let len = cells.len();
        for (w, word) in free.0.iter_mut().enumerate() {
            let in_grid = if (w + 1) * 64 <= len {
                u64::MAX
            } else {
                (1u64 << (len - w * 64)) - 1
            };
            *word = !*word & in_grid;
        }
        let here = Cuboid {
            min: *start,
            max: *start,
        };
        for at in cells.within(&here, true) {
            let i = cells.index(at);
            if free.get(i) {
                reached.set(i);
            }
        }
        // Sweeps forward and back until one adds nothing: each pair carries the reach along
        // any path that turns back no more than once per axis, so a winding one takes more.
        // A sweep visits only the free cells not reached yet, 64 at a time, in its order.
        let [nx, ny, nz] = cells.dims();
        let beside = |reached: &Bits<'_>, i: usize| {
            let (x, y, z) = (i / (ny * nz), i / nz % ny, i % nz);
            (z > 0 && reached.get(i - 1))
                || (z + 1 < nz && reached.get(i + 1))
                || (y > 0 && reached.get(i - nz))
                || (y + 1 < ny && reached.get(i + nz))
                || (x > 0 && reached.get(i - ny * nz))
                || (x + 1 < nx && reached.get(i + ny * nz))
        };
        let words = free.0.len();
        let mut grew = true;
        while grew {
            grew = false;
            for forward in [true, false] {
                for n in 0..words {
                    let w = if forward { n } else { words - 1 - n };
                    let mut open = free.0[w] & !reached.0[w];
                    while open != 0 {
                        let bit = if forward {
                            open.trailing_zeros()
                        } else {
                            63 - open.leading_zeros()
                        };
                        open &= !(1u64 << bit);
                        let i = w * 64 + bit as usize;
                        if beside(&reached, i) {
                            reached.set(i);
                            grew = true;
                        }
                    }
                }
            }
        }
        Reach { cells, reached }
    }

    /// True when `region` holds a reachable point: it meets a reached cell with positive
    /// volume.
    pub fn reaches(&self, region: &Cuboid) -> bool {
        self.cells
            .within(region, false)
            .any(|at| self.reached.get(self.cells.index(at)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cells that share a face with `at`.
    fn neighbours(at: [usize; 3], dims: [usize; 3]) -> impl Iterator<Item = [usize; 3]> {
        (0..3).flat_map(move |axis| {
            let below = at[axis].checked_sub(1);
            let above = (at[axis] + 1 < dims[axis]).then_some(at[axis] + 1);
            [below, above].into_iter().flatten().map(move |c| {
                let mut b = at;
                b[axis] = c;
                b
            })
        })
    }

    fn cuboid(min: [f64; 3], max: [f64; 3]) -> Cuboid {
        Cuboid {
            min: Point::from(min),
            max: Point::from(max),
        }
    }

    /// Brute force: a 1 m voxel flood fill of the same scene (every wall below lies on whole
    /// metres, so the voxels are exact too).
    fn voxel_reach(start: [usize; 3], n: usize, solids: &[Cuboid]) -> std::vec::Vec<bool> {
        let free = |v: [usize; 3]| {
            let c = Point::new(v[0] as f64 + 0.5, v[1] as f64 + 0.5, v[2] as f64 + 0.5);
            solids.iter().all(|s| !s.contains(&c))
        };
        let id = |v: [usize; 3]| (v[0] * n + v[1]) * n + v[2];
        let mut seen = std::vec![false; n * n * n];
        let mut stack = std::vec![start];
        seen[id(start)] = true;
        while let Some(v) = stack.pop() {
            for b in neighbours(v, [n; 3]) {
                if free(b) && !seen[id(b)] {
                    seen[id(b)] = true;
                    stack.push(b);
                }
            }
        }
        seen
    }

    #[test]
    fn a_goal_inside_a_closed_ring_of_walls_is_not_reached_and_one_with_a_door_is() {
        let envelope = cuboid([0.0; 3], [20.0, 20.0, 10.0]);
        // Four walls around [8, 12]² up to the ceiling.
        let mut ring = std::vec![
            cuboid([6.0, 6.0, 0.0], [14.0, 8.0, 10.0]),
            cuboid([6.0, 12.0, 0.0], [14.0, 14.0, 10.0]),
            cuboid([6.0, 8.0, 0.0], [8.0, 12.0, 10.0]),
            cuboid([12.0, 8.0, 0.0], [14.0, 12.0, 10.0]),
        ];
        let inside = cuboid([9.0, 9.0, 2.0], [11.0, 11.0, 4.0]);
        let start = Point::new(1.0, 1.0, 1.0);
        let reaches = |from: &Point, solids: &[Cuboid], region: &Cuboid| {
            Reach::with(from, &envelope, solids, |r| r.reaches(region)).unwrap()
        };
        assert!(!reaches(&start, &ring, &inside));
        // Lower the east wall by a metre: over it, a way in.
        ring[3].max.z = 9.0;
        assert!(reaches(&start, &ring, &inside));
        // Walls that touch only along an edge leave no gap.
        let edge = [
            cuboid([0.0, 0.0, 0.0], [10.0, 10.0, 10.0]),
            cuboid([10.0, 10.0, 0.0], [20.0, 20.0, 10.0]),
        ];
        let a = Point::new(15.0, 5.0, 5.0);
        assert!(!reaches(
            &a,
            &edge,
            &cuboid([1.0, 15.0, 1.0], [2.0, 16.0, 2.0])
        ));
    }

    #[test]
    fn a_winding_corridor_is_followed_to_its_end() {
        // Walls from alternate sides, a gap at the far end of each: the path turns back at
        // every wall, so one pair of sweeps cannot carry the reach through.
        let envelope = cuboid([0.0; 3], [30.0, 30.0, 3.0]);
        let walls: std::vec::Vec<Cuboid> = (0..7)
            .map(|w| {
                let x = 3.0 + 4.0 * w as f64;
                let (y0, y1) = if w % 2 == 0 { (0.0, 27.0) } else { (3.0, 30.0) };
                cuboid([x, y0, 0.0], [x + 1.0, y1, 3.0])
            })
            .collect();
        let end = cuboid([29.0, 1.0, 1.0], [29.5, 2.0, 2.0]);
        let start = Point::new(1.0, 1.0, 1.0);
        assert!(Reach::with(&start, &envelope, &walls, |r| r.reaches(&end)).unwrap());
    }

    #[test]
    fn the_reach_matches_a_voxel_flood_fill_on_random_scenes() {
        // A small linear congruential generator: the scenes are the same on every run.
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = |n: u64| {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            (seed >> 33) % n
        };
        let n = 12;
        let envelope = cuboid([0.0; 3], [n as f64; 3]);
        // Free voxels the flood does not reach: the scenes must hold some, or the test
        // would not tell a flood from "everything free is reached".
        let mut cut_off = 0;
        for _ in 0..200 {
            // Walls: one metre thick along a random axis, long along the others, so that
            // rooms get closed off.
            let solids: std::vec::Vec<Cuboid> = (0..next(12) + 2)
                .map(|_| {
                    let thin = next(3) as usize;
                    let mut lo = [0.0; 3];
                    let mut hi = [0.0; 3];
                    for a in 0..3 {
                        let (l, len) = if a == thin {
                            (next(12), 1)
                        } else {
                            (next(4), 6 + next(7))
                        };
                        lo[a] = l as f64;
                        hi[a] = (l + len).min(n as u64) as f64;
                    }
                    cuboid(lo, hi)
                })
                .collect();
            let start = [next(12), next(12), next(12)].map(|c| c as usize);
            let centre = start.map(|c| c as f64 + 0.5);
            if solids.iter().any(|s| s.contains(&Point::from(centre))) {
                continue;
            }
            let voxels = voxel_reach(start, n, &solids);
            cut_off += (0..n * n * n)
                .filter(|&v| {
                    let c = [v / (n * n), v / n % n, v % n].map(|c| c as f64 + 0.5);
                    !voxels[v] && solids.iter().all(|s| !s.contains(&Point::from(c)))
                })
                .count();
            Reach::with(&Point::from(centre), &envelope, &solids, |reach| {
                for i in 0..n {
                    for j in 0..n {
                        for k in 0..n {
                            let voxel = cuboid(
                                [i as f64, j as f64, k as f64],
                                [i as f64 + 1.0, j as f64 + 1.0, k as f64 + 1.0],
                            );
                            assert_eq!(
                                reach.reaches(&voxel),
                                voxels[(i * n + j) * n + k],
                                "voxel {i} {j} {k} of {solids:?} from {start:?}"
                            );
                        }
                    }
                }
            })
            .unwrap();
        }
        assert!(
            cut_off > 100,
            "{cut_off} free voxels cut off in all the scenes"
        );
    }
}
