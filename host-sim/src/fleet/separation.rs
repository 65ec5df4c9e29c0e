//! The distance between two vehicles, and launches timed to keep it (docs/design.md §16).
//!
//! A vehicle is where its samples put it, linear between them, at its start before its
//! launch and where it ended after its last sample ([`Track`]). Between the merged sample
//! times of two tracks both move linearly, so the least distance on each piece is exact
//! ([`closest`]).
//!
//! Launches ([`launch_steps`]): the vehicle with the longest estimate goes first; each next
//! one waits at its start the fewest steps of `dT` that keep its nominal flight (`plan`'s,
//! the rehearsal of what onboard flies) the required distance from every vehicle launched
//! before it, at every time. A fleet no wait up to the limit separates is refused with the
//! pair that meets.

use nalgebra::Vector3;

use crate::trajectory::Sample;

/// One vehicle's samples, launched `launch_s` after the fleet's clock started.
#[derive(Debug, Clone, Copy)]
pub struct Track<'a> {
    /// Its samples, on its own clock (0 at its launch).
    pub samples: &'a [Sample],
    /// Its launch on the fleet's clock, seconds.
    pub launch_s: f64,
}

impl Track<'_> {
    /// Where the vehicle is at time `t` of the fleet's clock.
    pub fn position_at(&self, t: f64) -> Option<Vector3<f64>> {
        let t = t - self.launch_s;
        let samples = self.samples;
        let first = samples.first()?;
        if t <= first.time_s {
            return Some(first.position());
        }
        let i = samples.partition_point(|s| s.time_s <= t);
        let Some(next) = samples.get(i) else {
            return samples.last().map(Sample::position);
        };
        let prev = &samples[i - 1];
        let span = next.time_s - prev.time_s;
        let f = if span > 0.0 {
            (t - prev.time_s) / span
        } else {
            0.0
        };
        Some(prev.position() + (next.position() - prev.position()) * f)
    }

    /// Its sample times on the fleet's clock.
    fn times(&self) -> impl Iterator<Item = f64> + '_ {
        self.samples.iter().map(|s| s.time_s + self.launch_s)
    }
}

/// The least distance between the vehicles of `a` and `b` and when, on the fleet's clock.
pub fn closest(a: Track<'_>, b: Track<'_>) -> Option<(f64, f64)> {
    let mut times: Vec<f64> = a.times().chain(b.times()).collect();
    times.retain(|t| t.is_finite());
    times.sort_by(f64::total_cmp);
    times.dedup();
    let mut best: Option<(f64, f64)> = None;
    let mut consider = |d: f64, t: f64| {
        if best.is_none_or(|(b, _)| d < b) {
            best = Some((d, t));
        }
    };
    if let [t] = times[..] {
        consider((a.position_at(t)? - b.position_at(t)?).norm(), t);
    }
    for w in times.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let r0 = a.position_at(t0)? - b.position_at(t0)?;
        let r1 = a.position_at(t1)? - b.position_at(t1)?;
        let dr = r1 - r0;
        let f = if dr.norm_squared() > 0.0 {
            (-r0.dot(&dr) / dr.norm_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        consider((r0 + dr * f).norm(), t0 + (t1 - t0) * f);
    }
    best
}

/// Two vehicles no launch delay separates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conflict {
    /// The vehicle that could not be launched, by index.
    pub vehicle: usize,
    /// The one it meets, by index.
    pub other: usize,
    /// Their least distance with the longest wait tried, metres.
    pub distance_m: f64,
}

/// The launch of every vehicle, in steps of `dt_s` (see the module docs): `tracks` are the
/// nominal flights, `first` the order vehicles are launched in, `need_m` the distance
/// they keep, `max_steps` the longest wait.
pub fn launch_steps(
    tracks: &[&[Sample]],
    first: &[usize],
    need_m: f64,
    dt_s: f64,
    max_steps: u32,
) -> Result<Vec<u32>, Conflict> {
    let mut steps = vec![0u32; tracks.len()];
    let mut launched: Vec<usize> = Vec::with_capacity(tracks.len());
    for &v in first {
        let track = |v: usize, k: u32| Track {
            samples: tracks[v],
            launch_s: f64::from(k) * dt_s,
        };
        // The nearest vehicle launched before, with `v` launched after `k` steps.
        let nearest = |k: u32| {
            launched
                .iter()
                .filter_map(|&u| closest(track(v, k), track(u, steps[u])).map(|(d, _)| (u, d)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
        };
        let mut k = 0;
        loop {
            match nearest(k) {
                Some((other, distance_m)) if distance_m < need_m => {
                    if k == max_steps {
                        return Err(Conflict {
                            vehicle: v,
                            other,
                            distance_m,
                        });
                    }
                    k += 1;
                }
                _ => break,
            }
        }
        steps[v] = k;
        launched.push(v);
    }
    Ok(steps)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(points: &[(f64, [f64; 3])]) -> Vec<Sample> {
        points
            .iter()
            .map(|(t, p)| Sample {
                time_s: *t,
                position_m: *p,
                velocity_mps: [0.0; 3],
                input_n: [0.0; 3],
                heading_rad: 0.0,
                camera: None,
            })
            .collect()
    }

    fn at(samples: &[Sample]) -> Track<'_> {
        Track {
            samples,
            launch_s: 0.0,
        }
    }

    /// Two vehicles crossing at right angles, sampled at different instants: the least
    /// distance is where they pass between samples, as brute force over fine time finds it.
    #[test]
    fn the_least_distance_is_found_between_samples() {
        let a = track(&[(0.0, [-10.0, 0.0, 0.0]), (2.0, [10.0, 0.0, 0.0])]);
        let b = track(&[
            (0.0, [0.0, -10.0, 1.0]),
            (0.5, [0.0, -7.5, 1.0]),
            (2.0, [0.0, 10.0, 1.0]),
        ]);
        let (d, t) = closest(at(&a), at(&b)).unwrap();
        let brute = (0..=20000)
            .map(|k| {
                let t = k as f64 * 1e-4;
                (at(&a).position_at(t).unwrap() - at(&b).position_at(t).unwrap()).norm()
            })
            .fold(f64::INFINITY, f64::min);
        assert!((d - brute).abs() < 1e-3, "{d} against {brute}");
        assert!(d < 2.0 && t > 0.5 && t < 2.0, "{d} at {t}");
    }

    /// A vehicle that ended its flight stays where it ended: the other one flying past its
    /// rest point later still comes close to it.
    #[test]
    fn a_vehicle_that_ended_stays_where_it_ended() {
        let a = track(&[(0.0, [0.0, 0.0, 0.0]), (1.0, [0.0, 0.0, 0.0])]);
        let b = track(&[(0.0, [50.0, 3.0, 0.0]), (10.0, [-50.0, 3.0, 0.0])]);
        let (d, t) = closest(at(&a), at(&b)).unwrap();
        assert!(
            (d - 3.0).abs() < 1e-9 && (t - 5.0).abs() < 1e-9,
            "{d} at {t}"
        );
    }

    /// Two vehicles through the same point at the same time: the second waits until the
    /// first has gone the required distance past, and no sooner (one step less meets).
    #[test]
    fn a_launch_waits_the_fewest_steps_that_separate() {
        // Both cross x = 0 at 1 m/s: `a` along x at t = 10, `b` along y at t = 10.
        let a = track(&[(0.0, [-10.0, 0.0, 0.0]), (30.0, [20.0, 0.0, 0.0])]);
        let b = track(&[(0.0, [0.0, -10.0, 0.0]), (30.0, [0.0, 20.0, 0.0])]);
        let need = 5.0;
        let steps = launch_steps(&[&a, &b], &[0, 1], need, 1.0, 60).unwrap();
        assert_eq!(steps[0], 0);
        let k = steps[1];
        let with = |k: u32| {
            let b = Track {
                samples: &b,
                launch_s: f64::from(k),
            };
            closest(at(&a), b).unwrap().0
        };
        assert!(
            with(k) >= need && with(k - 1) < need,
            "{k}: {} {}",
            with(k),
            with(k - 1)
        );
        // By geometry: with b launched k later the distance is the hypot of (s, s - k) at
        // its least, |k| / sqrt 2, so k = ceil(5 sqrt 2) = 8.
        assert_eq!(k, 8);
    }

    #[test]
    fn a_fleet_no_wait_separates_is_refused_with_the_pair() {
        // `a` rests for ever where `b` starts.
        let a = track(&[(0.0, [0.0, 0.0, 0.0])]);
        let b = track(&[(0.0, [1.0, 0.0, 0.0]), (5.0, [30.0, 0.0, 0.0])]);
        let e = launch_steps(&[&a, &b], &[0, 1], 5.0, 1.0, 20).unwrap_err();
        assert_eq!((e.vehicle, e.other), (1, 0));
        assert!((e.distance_m - 1.0).abs() < 1e-9);
    }
}
