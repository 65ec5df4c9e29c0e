//! The detours of [`TravelModel::leg_time_s`]: a leg that enters an obstacle is priced over,
//! under, around or along it, each detour leg again the same way, at most
//! [`MAX_DETOUR_DEPTH`] levels deep (see the module documentation of [`crate::travel`]).

use heapless::Vec;

use super::{Airspace, LegPath, TravelModel, BLOCKED_LEG_PENALTY_S, DETOUR_CLEARANCE_M};
use super::{MAX_DETOUR_DEPTH, MAX_LEG_POINTS};
use crate::geometry::{Cuboid, Point};

/// Detour candidates around one obstacle: over, under, 4 edges, 8 sides.
const MAX_CANDIDATES: usize = 14;

/// Detour waypoints of one candidate.
type Waypoints = Vec<Point, 2>;

impl TravelModel {
    /// The horizontal part of [`TravelModel::travel_time_s`] between two `(x, y)`.
    fn horizontal_time_s(&self, a: (f64, f64), b: (f64, f64)) -> f64 {
        self.axis_time_s(0, b.0 - a.0)
            .max(self.axis_time_s(1, b.1 - a.1))
    }

    /// Time of the leg from `a` to `b` around the obstacles of `airspace`, seconds (see the
    /// documentation of [`crate::travel`]). Never infinite for finite input; at least
    /// [`BLOCKED_LEG_PENALTY_S`] when no clear detour was found.
    pub fn leg_time_s(&self, a: &Point, b: &Point, airspace: &Airspace<'_>) -> f64 {
        self.leg_time_rec(a, b, airspace, MAX_DETOUR_DEPTH)
    }

    /// The polyline that [`TravelModel::leg_time_s`] prices, with its time.
    pub fn leg_path(&self, a: &Point, b: &Point, airspace: &Airspace<'_>) -> LegPath {
        let mut points = Vec::new();
        let _ = points.push(*a);
        self.leg_path_rec(a, b, airspace, MAX_DETOUR_DEPTH, &mut points);
        LegPath {
            points,
            time_s: self.leg_time_s(a, b, airspace),
        }
    }

    fn leg_time_rec(&self, a: &Point, b: &Point, air: &Airspace<'_>, depth: usize) -> f64 {
        let straight = self.travel_time_s(a, b);
        let Some(blocker) = air.first_blocking(a, b) else {
            return straight;
        };
        let blocked = BLOCKED_LEG_PENALTY_S + straight;
        if depth == 0 {
            return blocked;
        }
        self.best_detour(a, b, blocker, air, depth)
            .map_or(blocked, |(t, _)| t.min(blocked))
    }

    fn leg_path_rec(
        &self,
        a: &Point,
        b: &Point,
        air: &Airspace<'_>,
        depth: usize,
        out: &mut Vec<Point, MAX_LEG_POINTS>,
    ) {
        let detour = match air.first_blocking(a, b) {
            Some(blocker) if depth > 0 => {
                let blocked = BLOCKED_LEG_PENALTY_S + self.travel_time_s(a, b);
                self.best_detour(a, b, blocker, air, depth)
                    .filter(|(t, _)| *t < blocked)
            }
            _ => None,
        };
        match detour {
            None => {
                // A zero-length leg (a detour through its own start) adds no point. The push
                // cannot fail: each level replaces a leg by at most three.
                if out.last() != Some(b) {
                    let _ = out.push(*b);
                }
            }
            Some((_, waypoints)) => {
                let mut prev = *a;
                for w in &waypoints {
                    self.leg_path_rec(&prev, w, air, depth - 1, out);
                    prev = *w;
                }
                self.leg_path_rec(&prev, b, air, depth - 1, out);
            }
        }
    }

    /// Straight time of the polyline `a -> waypoints -> b`: a lower bound on its priced time.
    fn polyline_straight_s(&self, a: &Point, waypoints: &[Point], b: &Point) -> f64 {
        let mut prev = *a;
        let mut t = 0.0;
        for w in waypoints {
            t += self.travel_time_s(&prev, w);
            prev = *w;
        }
        t + self.travel_time_s(&prev, b)
    }

    fn polyline_time_s(
        &self,
        a: &Point,
        waypoints: &[Point],
        b: &Point,
        air: &Airspace<'_>,
        depth: usize,
    ) -> f64 {
        let mut prev = *a;
        let mut t = 0.0;
        for w in waypoints {
            t += self.leg_time_rec(&prev, w, air, depth);
            prev = *w;
        }
        t + self.leg_time_rec(&prev, b, air, depth)
    }

    /// The cheapest detour around `blocker` for the leg `a -> b`, with its priced time.
    fn best_detour(
        &self,
        a: &Point,
        b: &Point,
        blocker: &Cuboid,
        air: &Airspace<'_>,
        depth: usize,
    ) -> Option<(f64, Waypoints)> {
        let candidates = self.detour_candidates(a, b, blocker, air);
        let mut ranked: Vec<(f64, usize), MAX_CANDIDATES> = candidates
            .iter()
            .enumerate()
            .filter(|(_, w)| w.iter().all(|p| air.is_free(p)))
            .map(|(i, w)| (self.polyline_straight_s(a, w, b), i))
            .collect();
        ranked.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        let mut best: Option<(f64, usize)> = None;
        for &(bound, i) in &ranked {
            if let Some((t_best, _)) = best {
                if bound >= t_best {
                    break;
                }
            }
            let t = self.polyline_time_s(a, &candidates[i], b, air, depth - 1);
            match best {
                Some((t_best, _)) if t >= t_best => {}
                _ => best = Some((t, i)),
            }
        }
        best.map(|(t, i)| (t, candidates[i].clone()))
    }

    /// Waypoint sets that pass `c`: over its top, under its bottom, around each vertical
    /// edge, along each side in both directions.
    fn detour_candidates(
        &self,
        a: &Point,
        b: &Point,
        c: &Cuboid,
        air: &Airspace<'_>,
    ) -> Vec<Waypoints, MAX_CANDIDATES> {
        let eps = DETOUR_CLEARANCE_M;
        let mut out: Vec<Waypoints, MAX_CANDIDATES> = Vec::new();
        let over = c.max.z + eps;
        let under = c.min.z - eps;
        let levels = [
            (over, over <= air.envelope.max.z),
            (under, under >= air.envelope.min.z),
        ];
        let (t0, t1) = footprint_interval(c, eps, a, b);
        let d = b - a;
        for (level, allowed) in levels {
            if !allowed {
                continue;
            }
            let mut w1 = a + d * t0;
            let mut w2 = a + d * t1;
            w1.z = level;
            w2.z = level;
            let mut w = Waypoints::new();
            let _ = w.push(w1);
            if (w2 - w1).norm() > 1e-9 {
                let _ = w.push(w2);
            }
            let _ = out.push(w);
        }
        let xs = [c.min.x - eps, c.max.x + eps];
        let ys = [c.min.y - eps, c.max.y + eps];
        let corners = [
            (xs[0], ys[0]),
            (xs[1], ys[0]),
            (xs[1], ys[1]),
            (xs[0], ys[1]),
        ];
        for corner in corners {
            let _ = out.push(self.around(a, b, &[corner], &air.envelope));
        }
        for k in 0..4 {
            let (p, q) = (corners[k], corners[(k + 1) % 4]);
            let _ = out.push(self.around(a, b, &[p, q], &air.envelope));
            let _ = out.push(self.around(a, b, &[q, p], &air.envelope));
        }
        out
    }

    /// Waypoints at the horizontal positions `xy`, their heights spread from `a.z` to `b.z`
    /// in proportion to the horizontal time flown: this never makes the polyline slower than
    /// its horizontal time or its total climb time, whichever is larger.
    fn around(&self, a: &Point, b: &Point, xy: &[(f64, f64)], envelope: &Cuboid) -> Waypoints {
        let mut h = [0.0; 3];
        let mut prev = (a.x, a.y);
        for (j, &p) in xy.iter().enumerate() {
            h[j] = self.horizontal_time_s(prev, p);
            prev = p;
        }
        h[xy.len()] = self.horizontal_time_s(prev, (b.x, b.y));
        let total: f64 = h.iter().sum();
        let mut w = Waypoints::new();
        let mut flown = 0.0;
        for (j, &(x, y)) in xy.iter().enumerate() {
            flown += h[j];
            let f = if total > 0.0 { flown / total } else { 0.0 };
            let z = (a.z + (b.z - a.z) * f).clamp(envelope.min.z, envelope.max.z);
            let _ = w.push(Point::new(x, y, z));
        }
        w
    }
}

/// The parameters `[t0, t1]` of the segment `a -> b` whose horizontal projection lies in the
/// footprint of `c` grown by `eps`; `[0, 1]` if the projection misses it.
fn footprint_interval(c: &Cuboid, eps: f64, a: &Point, b: &Point) -> (f64, f64) {
    let d = b - a;
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for i in 0..2 {
        let (lo, hi) = (c.min[i] - eps, c.max[i] + eps);
        if d[i] == 0.0 {
            if a[i] < lo || a[i] > hi {
                return (0.0, 1.0);
            }
            continue;
        }
        let (s0, s1) = ((lo - a[i]) / d[i], (hi - a[i]) / d[i]);
        t0 = t0.max(s0.min(s1));
        t1 = t1.min(s0.max(s1));
    }
    if t0 > t1 {
        (0.0, 1.0)
    } else {
        (t0, t1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn footprint_interval_of_a_crossing_segment() {
        let c = Cuboid::new(Point::new(10.0, 0.0, 0.0), Point::new(20.0, 10.0, 10.0)).unwrap();
        let a = Point::new(0.0, 5.0, 5.0);
        let b = Point::new(30.0, 5.0, 5.0);
        let (t0, t1) = footprint_interval(&c, 0.0, &a, &b);
        assert!((t0 - 1.0 / 3.0).abs() < 1e-12 && (t1 - 2.0 / 3.0).abs() < 1e-12);
        assert!((c.segment_entry(&a, &b) - 1.0 / 3.0).abs() < 1e-12);
    }
}
