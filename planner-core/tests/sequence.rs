//! The visit order of `planner_core::sequence` against independent facts: brute-force optima,
//! hand-computed leg times, obstacle geometry and the paper's four-face mission.

use planner_core::dynamics::{Dynamics, State};
use planner_core::geometry::{Cuboid, Point};
use planner_core::mission::Mission;
use planner_core::sequence::{
    Effort, SequenceError, SequenceProblem, Stop, TargetId, DEFAULT_KICKS, MAX_TARGETS,
};
use planner_core::travel::{Airspace, TravelModel, BLOCKED_LEG_PENALTY_S};
use planner_core::zones::ZoneIndex;

fn model() -> TravelModel {
    TravelModel::new(&Dynamics::paper_evaluation())
}

fn cuboid(min: [f64; 3], max: [f64; 3]) -> Cuboid {
    Cuboid::new(Point::from(min), Point::from(max)).unwrap()
}

fn envelope(ceiling: f64) -> Cuboid {
    cuboid([0.0, 0.0, 0.0], [200.0, 200.0, ceiling])
}

/// Climb speed of the paper's vehicle by hand: (35 - 3.35 * 9.81) / (3.35 * 0.2).
const CLIMB_MPS: f64 = (35.0 - 3.35 * 9.81) / (3.35 * 0.2);

struct Rng(u64);

impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

struct Case {
    start: Point,
    targets: Vec<Cuboid>,
    goal: Cuboid,
    obstacles: Vec<Cuboid>,
    envelope: Cuboid,
}

/// A random case: `n` small target boxes, a start, a goal box, and optionally one tall
/// obstacle in the middle that nothing lies in (with a ceiling above or below its top).
fn random_case(seed: u64, n: usize, obstacle: bool, ceiling: f64) -> Case {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ seed.wrapping_mul(0x2545_F491_4F6C_DD1D));
    let env = envelope(ceiling);
    let obstacles: Vec<Cuboid> = if obstacle {
        let (cx, cy) = (rng.range(80.0, 120.0), rng.range(80.0, 120.0));
        let (hx, hy) = (rng.range(15.0, 40.0), rng.range(15.0, 40.0));
        let top = rng.range(40.0, 80.0);
        vec![cuboid([cx - hx, cy - hy, 0.0], [cx + hx, cy + hy, top])]
    } else {
        Vec::new()
    };
    let free = |p: &Point, half: f64| obstacles.iter().all(|o| o.inflated(half).distance(p) > 0.0);
    let point = |rng: &mut Rng, half: f64| loop {
        let p = Point::new(
            rng.range(half, 200.0 - half),
            rng.range(half, 200.0 - half),
            rng.range(half, ceiling.min(90.0) - half),
        );
        if free(&p, half) {
            return p;
        }
    };
    let start = point(&mut rng, 0.0);
    let targets = (0..n)
        .map(|_| {
            let c = point(&mut rng, 1.5);
            Cuboid::new(c.add_scalar(-1.5), c.add_scalar(1.5)).unwrap()
        })
        .collect();
    let g = point(&mut rng, 5.0);
    let goal = Cuboid::new(g.add_scalar(-5.0), g.add_scalar(5.0)).unwrap();
    Case {
        start,
        targets,
        goal,
        obstacles,
        envelope: env,
    }
}

impl Case {
    fn problem(&self) -> SequenceProblem<'_> {
        SequenceProblem::new(
            model(),
            Airspace::new(&self.obstacles, self.envelope),
            self.start,
            &self.targets,
            self.goal,
        )
        .unwrap()
    }
}

/// The price of `order` from the start to the goal, summed over the problem's own
/// [`SequenceProblem::leg_cost`] (the time, tie-broken by length).
fn order_cost(problem: &SequenceProblem<'_>, order: &[TargetId]) -> f64 {
    let stops: Vec<Stop> = std::iter::once(Stop::Start)
        .chain(order.iter().map(|&id| Stop::Target(id)))
        .chain(std::iter::once(Stop::Goal))
        .collect();
    stops.windows(2).map(|w| problem.leg_cost(w[0], w[1])).sum()
}

/// The cheapest order over all permutations, with the problem's own leg price.
fn brute_force(problem: &SequenceProblem<'_>) -> (f64, Vec<TargetId>) {
    let n = problem.target_count();
    let id = |i: usize| TargetId(i as u16);
    let from_start: Vec<f64> = (0..n)
        .map(|j| problem.leg_cost(Stop::Start, Stop::Target(id(j))))
        .collect();
    let to_goal: Vec<f64> = (0..n)
        .map(|i| problem.leg_cost(Stop::Target(id(i)), Stop::Goal))
        .collect();
    let between: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| problem.leg_cost(Stop::Target(id(i)), Stop::Target(id(j))))
                .collect()
        })
        .collect();
    if n == 0 {
        return (problem.leg_cost(Stop::Start, Stop::Goal), Vec::new());
    }
    let mut perm: Vec<usize> = (0..n).collect();
    let mut best = (f64::INFINITY, Vec::new());
    permute(&mut perm, 0, &mut |p| {
        let t = from_start[p[0]]
            + p.windows(2).map(|w| between[w[0]][w[1]]).sum::<f64>()
            + to_goal[p[n - 1]];
        if t < best.0 {
            best = (t, p.iter().map(|&i| id(i)).collect());
        }
    });
    best
}

fn permute(p: &mut [usize], k: usize, visit: &mut impl FnMut(&[usize])) {
    if k == p.len() {
        visit(p);
        return;
    }
    for i in k..p.len() {
        p.swap(k, i);
        permute(p, k + 1, visit);
        p.swap(k, i);
    }
}

/// Runs the solver with `effort` against brute force on random cases of 1 to 7 targets;
/// returns the worst ratio to the optimum and how many cases missed it.
fn compare_with_brute_force(effort: Effort, obstacle: bool, ceiling: f64) -> (f64, usize) {
    let seeds: u64 = std::env::var("SEQUENCE_SEEDS").map_or(40, |s| s.parse().unwrap());
    let mut worst: f64 = 1.0;
    let mut misses = 0;
    let mut cases = 0;
    for seed in 0..seeds {
        for n in 1..=7 {
            let case = random_case(seed * 31 + n as u64, n, obstacle, ceiling);
            let problem = case.problem();
            let mut cache = vec![0.0; problem.cache_len()];
            let seq = problem.solve_with_effort(&effort, &mut cache);
            let (opt, opt_order) = brute_force(&problem);
            // Every target exactly once.
            let mut seen: Vec<TargetId> = seq.order.to_vec();
            seen.sort();
            assert_eq!(seen, (0..n as u16).map(TargetId).collect::<Vec<_>>());
            // The reported total is the path's own time.
            assert!((seq.total_s - problem.order_time_s(&seq.order)).abs() < 1e-9);
            assert!((seq.total_s - seq.leg_times_s.iter().sum::<f64>()).abs() < 1e-9);
            let cost = order_cost(&problem, &seq.order);
            assert!(cost >= opt - 1e-9, "below the optimum?");
            // The tie-break is small: the time is within it of the cost.
            assert!(
                cost >= seq.total_s && cost - seq.total_s < 0.1,
                "{cost} {}",
                seq.total_s
            );
            assert!(seq.is_clear(), "seed {seed} n {n}: a blocked leg");
            let ratio = cost / opt;
            if cost > opt + 1e-9 {
                misses += 1;
                eprintln!(
                    "seed {seed} n {n}: {cost:.6} vs optimum {opt:.6} ({ratio:.6}) {:?} vs {:?}",
                    seq.order, opt_order
                );
            }
            worst = worst.max(ratio);
            cases += 1;
        }
    }
    println!(
        "{effort:?}, obstacle {obstacle}, ceiling {ceiling}: {cases} cases, {misses} above the \
         optimum, worst ratio {worst:.6}"
    );
    (worst, misses)
}

const CONFIGS: [(bool, f64); 3] = [(false, 100.0), (true, 100.0), (true, 50.0)];

#[test]
fn default_effort_finds_the_brute_force_optimum() {
    // Up to 8 targets the heuristic's path is checked by branch and bound: always optimal.
    for (obstacle, ceiling) in CONFIGS {
        let (worst, misses) = compare_with_brute_force(Effort::default(), obstacle, ceiling);
        assert_eq!(misses, 0, "worst ratio {worst}");
    }
}

#[test]
fn heuristic_alone_is_near_the_brute_force_optimum() {
    // Without branch and bound: constructions, 2-opt, Or-opt, swaps and kicks. Over 200 seeds
    // per configuration (SEQUENCE_SEEDS=200) it missed the optimum in 5 of 4200 cases, by at
    // most 4.9 %; on the default 40 seeds it finds every optimum.
    let effort = Effort {
        exact_max_targets: 0,
        kicks: DEFAULT_KICKS,
    };
    for (obstacle, ceiling) in CONFIGS {
        let (worst, _) = compare_with_brute_force(effort, obstacle, ceiling);
        assert!(worst <= 1.05, "worst ratio {worst}");
    }
    // Local search alone, for the record.
    let effort = Effort {
        exact_max_targets: 0,
        kicks: 0,
    };
    for (obstacle, ceiling) in CONFIGS {
        let (worst, _) = compare_with_brute_force(effort, obstacle, ceiling);
        assert!(worst <= 1.25, "worst ratio {worst}");
    }
}

#[test]
fn same_input_gives_the_same_order_with_or_without_cache() {
    // On the fly is slow (every blocked leg is re-priced each time): a small case.
    let case = random_case(7, 12, true, 100.0);
    let problem = case.problem();
    let a = problem.solve();
    let b = problem.solve();
    let mut cache = vec![0.0; problem.cache_len()];
    let c = problem.solve_with_cache(&mut cache);
    let mut short = vec![0.0; 3];
    let d = problem.solve_with_cache(&mut short);
    assert_eq!(a, b);
    assert_eq!(a, c);
    assert_eq!(a, d);
    assert_eq!(a.order.len(), 12);
    // A larger one, cached.
    let case = random_case(8, 60, true, 100.0);
    let problem = case.problem();
    let mut cache = vec![0.0; problem.cache_len()];
    let a = problem.solve_with_cache(&mut cache);
    let mut cache = vec![1.0; problem.cache_len() + 10];
    let b = problem.solve_with_cache(&mut cache);
    assert_eq!(a, b);
    assert_eq!(a.order.len(), 60);
}

#[test]
fn straight_legs_match_hand_computation() {
    let m = model();
    let o = Point::new(100.0, 100.0, 30.0);
    let t = |dx: f64, dy: f64, dz: f64| m.travel_time_s(&o, &(o + Point::new(dx, dy, dz)));
    assert!((m.climb_speed_mps() - CLIMB_MPS).abs() < 1e-12);
    assert!((t(30.0, 0.0, 0.0) - 2.0).abs() < 1e-12);
    assert!((t(0.0, -45.0, 0.0) - 3.0).abs() < 1e-12);
    // A diagonal is as fast as its longest component: the speed bound is per axis.
    assert!((t(30.0, 30.0, 0.0) - 2.0).abs() < 1e-12);
    assert!((t(30.0, -15.0, 0.0) - 2.0).abs() < 1e-12);
    // Up at 3.19 m/s, down at the 15 m/s bound (the terminal speed with -10 N is 64 m/s).
    assert!((t(0.0, 0.0, 30.0) - 30.0 / CLIMB_MPS).abs() < 1e-12);
    assert!((t(0.0, 0.0, -30.0) - 2.0).abs() < 1e-12);
    // The slowest axis dominates: 60 m level and 10 m up take max(4, 3.13) s.
    assert!((t(60.0, 0.0, 10.0) - 4.0).abs() < 1e-12);
    assert!((t(20.0, 0.0, 10.0) - 10.0 / CLIMB_MPS).abs() < 1e-12);
    // With no obstacles the leg time is the straight time.
    let air = Airspace::new(&[], envelope(100.0));
    let b = o + Point::new(-40.0, 25.0, 7.0);
    assert_eq!(m.leg_time_s(&o, &b, &air), m.travel_time_s(&o, &b));
}

/// The lag of each axis and direction against a flight of eq `agent_dynamics` itself: from a
/// velocity `v0` along the axis, at the extreme input (held to the speed bound), the steps to
/// cover `h` are `(h - lag v0) / v_s + lag` within one step (the first step at or past `h`).
#[test]
fn lag_matches_flights_from_rest_and_from_speed() {
    let d = Dynamics::paper_evaluation();
    let m = model();
    let g = d.gravity_force_n();
    // Climb and sink, dash east and west; velocities toward, at speed, away.
    for (axis, up) in [(2, true), (2, false), (0, true), (0, false)] {
        let sign = if up { 1.0 } else { -1.0 };
        let (speed, lag) = if up {
            (m.speed_pos_mps[axis], m.lag_pos_s[axis])
        } else {
            (m.speed_neg_mps[axis], m.lag_neg_s[axis])
        };
        for v0 in [0.0, 0.5 * speed, speed, -0.5 * speed.min(3.0)] {
            let h = 40.0 * speed;
            let mut x = State::at_rest(Point::zeros());
            x.velocity_mps[axis] = sign * v0;
            let mut steps = 0;
            while sign * x.position_m[axis] < h {
                // The extreme input along the axis, no more than the speed bound allows.
                let bound = if up {
                    d.velocity_mps.max[axis]
                } else {
                    d.velocity_mps.min[axis]
                };
                let reach =
                    (bound - (1.0 - d.drag) * x.velocity_mps[axis]) * d.mass_kg / d.dt_s + g[axis];
                let extreme = if up {
                    d.input_n.max[axis]
                } else {
                    d.input_n.min[axis]
                };
                let mut u = g;
                u[axis] = if up {
                    extreme.min(reach)
                } else {
                    extreme.max(reach)
                };
                x = d.step(&x, &u);
                steps += 1;
            }
            let expected = (h - lag * v0) / speed + lag;
            assert!(
                (steps as f64 - expected).abs() <= 1.0,
                "axis {axis} up {up} v0 {v0}: {steps} steps, the lag says {expected:.2}"
            );
        }
    }
    // The climb's lag is the velocity's time constant, dT / eta.
    assert!((m.lag_pos_s.z - d.dt_s / d.drag).abs() < 1e-9);
}

#[test]
fn climbing_is_priced() {
    let case = |target: Point| Case {
        start: Point::new(100.0, 100.0, 10.0),
        targets: vec![Cuboid::new(target.add_scalar(-1.0), target.add_scalar(1.0)).unwrap()],
        goal: cuboid([95.0, 95.0, 5.0], [105.0, 105.0, 15.0]),
        obstacles: Vec::new(),
        envelope: envelope(100.0),
    };
    let up = case(Point::new(100.0, 100.0, 40.0));
    let side = case(Point::new(130.0, 100.0, 10.0));
    let (tu, ts) = (up.problem().solve().total_s, side.problem().solve().total_s);
    // Up: 30 m at 3.19 m/s, down to the goal's top (15 m) at 15 m/s. Side: 2 s there,
    // 25 m back to the goal's edge.
    assert!((tu - (30.0 / CLIMB_MPS + 25.0 / 15.0)).abs() < 1e-9, "{tu}");
    assert!((ts - (2.0 + 25.0 / 15.0)).abs() < 1e-9, "{ts}");
    assert!(tu > 2.0 * ts);
    // The leg alone, too.
    let m = model();
    let a = Point::new(0.0, 0.0, 0.0);
    assert!(
        m.travel_time_s(&a, &Point::new(0.0, 0.0, 30.0))
            > m.travel_time_s(&a, &Point::new(30.0, 0.0, 0.0))
    );
}

/// Checks a leg's path: from `a` to `b`, each segment clear, and priced as its segments,
/// longer than the straight leg (or, if not `strictly`, at least as long: a detour that only
/// moves sideways can cost nothing in the per-axis metric).
fn assert_clear_detour(
    m: &TravelModel,
    air: &Airspace<'_>,
    a: &Point,
    b: &Point,
    strictly: bool,
) -> Vec<Point> {
    let straight = m.travel_time_s(a, b);
    assert!(!air.is_clear(a, b));
    let t = m.leg_time_s(a, b, air);
    let path = m.leg_path(a, b, air);
    assert!(path.is_clear());
    assert_eq!(path.time_s, t);
    if strictly {
        assert!(t > straight + 1e-6, "{t} <= {straight}");
    } else {
        assert!(t >= straight, "{t} < {straight}");
    }
    assert_eq!(path.points.first(), Some(a));
    assert_eq!(path.points.last(), Some(b));
    let mut sum = 0.0;
    for w in path.points.windows(2) {
        for o in air.obstacles {
            assert!(!o.segment_intersects(&w[0], &w[1]), "{w:?} cuts {o:?}");
        }
        assert!(air.envelope.contains_closed(&w[1]));
        sum += m.travel_time_s(&w[0], &w[1]);
    }
    assert!((sum - t).abs() < 1e-9, "{sum} vs {t}");
    path.points.to_vec()
}

#[test]
fn obstacle_makes_the_leg_longer_and_the_detour_is_clear() {
    let m = model();
    let a = Point::new(50.0, 100.0, 20.0);
    let b = Point::new(150.0, 100.0, 20.0);
    // Detour waypoints sit DETOUR_CLEARANCE_M = 0.05 m outside the faces.
    // A short wall: around a side, (40.05 + 20.1 + 40.05) / 15 s (the diagonals cost their
    // longer component), cheaper than climbing 20 m at 3.19 m/s.
    let short = [cuboid([90.0, 60.0, 0.0], [110.0, 140.0, 40.0])];
    let air = Airspace::new(&short, envelope(100.0));
    assert_clear_detour(&m, &air, &a, &b, true);
    let t = m.leg_time_s(&a, &b, &air);
    assert!((t - (40.05 * 2.0 + 20.1) / 15.0).abs() < 1e-9, "{t}");
    // A long wall: over the top, 20.05 m up, 20.1 m across, down while flying 39.95 m.
    let long = [cuboid([90.0, 20.0, 0.0], [110.0, 180.0, 40.0])];
    let air = Airspace::new(&long, envelope(100.0));
    let path = assert_clear_detour(&m, &air, &a, &b, true);
    assert!(path.iter().any(|p| p.z > 40.0));
    let t = m.leg_time_s(&a, &b, &air);
    assert!(
        (t - (20.05 / CLIMB_MPS + (20.1 + 39.95) / 15.0)).abs() < 1e-9,
        "{t}"
    );
    // Below a ceiling under its top it goes around: (80.05 + 20.1 + 80.05) / 15 s.
    let air = Airspace::new(&long, envelope(35.0));
    let path = assert_clear_detour(&m, &air, &a, &b, true);
    assert!(path.iter().all(|p| p.z <= 35.0));
    assert!(path.iter().any(|p| p.y < 20.0 || p.y > 180.0));
    let t = m.leg_time_s(&a, &b, &air);
    assert!((t - (80.05 * 2.0 + 20.1) / 15.0).abs() < 1e-9, "{t}");
    // A slab across the world is flown over (around is outside the envelope).
    let slab = [cuboid([80.0, 0.0, 0.0], [120.0, 200.0, 35.0])];
    let air = Airspace::new(&slab, envelope(100.0));
    let path = assert_clear_detour(&m, &air, &a, &b, true);
    assert!(path.iter().any(|p| p.z > 35.0));
    // A low one too, and then the climb hides in the approach: no slower than straight.
    let slab = [cuboid([80.0, 0.0, 0.0], [120.0, 200.0, 25.0])];
    let air = Airspace::new(&slab, envelope(100.0));
    let path = assert_clear_detour(&m, &air, &a, &b, false);
    assert!(path.iter().any(|p| p.z > 25.0));
    // Two obstacles in a row need nested detours.
    let pair = [
        cuboid([70.0, 70.0, 0.0], [85.0, 130.0, 60.0]),
        cuboid([115.0, 70.0, 0.0], [130.0, 130.0, 60.0]),
    ];
    let air = Airspace::new(&pair, envelope(50.0));
    assert_clear_detour(&m, &air, &a, &b, false);
    // A compound (L-shaped) obstacle below the ceiling: detours around both parts.
    let l = [
        cuboid([90.0, 60.0, 0.0], [110.0, 140.0, 40.0]),
        cuboid([110.0, 120.0, 0.0], [160.0, 140.0, 40.0]),
    ];
    let air = Airspace::new(&l, envelope(30.0));
    let inner = Point::new(130.0, 100.0, 10.0);
    let north = Point::new(130.0, 170.0, 10.0);
    let west = Point::new(60.0, 100.0, 10.0);
    let far = Point::new(100.0, 20.0, 10.0);
    let corner = Point::new(140.0, 160.0, 20.0);
    for (x, y) in [(inner, north), (inner, west), (north, west), (far, corner)] {
        assert_clear_detour(&m, &air, &x, &y, false);
        assert_clear_detour(&m, &air, &y, &x, false);
    }
}

#[test]
fn a_leg_without_any_detour_is_penalised_but_finite() {
    let m = model();
    // A wall across the whole world and above the ceiling.
    let wall = [cuboid([90.0, -10.0, -10.0], [110.0, 210.0, 200.0])];
    let air = Airspace::new(&wall, envelope(100.0));
    let a = Point::new(50.0, 100.0, 20.0);
    let b = Point::new(150.0, 100.0, 20.0);
    let t = m.leg_time_s(&a, &b, &air);
    assert!(t.is_finite() && t >= BLOCKED_LEG_PENALTY_S);
    assert!(!m.leg_path(&a, &b, &air).is_clear());
    let targets = [cuboid([140.0, 90.0, 10.0], [160.0, 110.0, 30.0])];
    let p = SequenceProblem::new(m, air, a, &targets, targets[0]).unwrap();
    let seq = p.solve();
    assert!(!seq.is_clear() && seq.total_s.is_finite());
}

#[test]
fn refused_inputs() {
    let env = envelope(100.0);
    let air = Airspace::new(&[], env);
    let many = vec![cuboid([1.0, 1.0, 1.0], [2.0, 2.0, 2.0]); MAX_TARGETS + 1];
    assert_eq!(
        SequenceProblem::new(model(), air, Point::zeros(), &many, env).err(),
        Some(SequenceError::TooManyTargets {
            count: MAX_TARGETS + 1,
            max: MAX_TARGETS
        })
    );
    let start = Point::new(f64::NAN, 0.0, 0.0);
    assert_eq!(
        SequenceProblem::new(model(), air, start, &many[..2], env).err(),
        Some(SequenceError::NotFinite)
    );
}

#[test]
fn no_targets_is_start_to_goal() {
    let air = Airspace::new(&[], envelope(100.0));
    let goal = cuboid([100.0, 100.0, 0.0], [110.0, 110.0, 10.0]);
    let p = SequenceProblem::new(model(), air, Point::new(40.0, 100.0, 10.0), &[], goal).unwrap();
    let seq = p.solve();
    assert!(seq.order.is_empty());
    assert!((seq.total_s - 4.0).abs() < 1e-12);
    assert_eq!(seq.goal_point, Point::new(100.0, 100.0, 10.0));
}

#[test]
fn paper_q09_four_faces_zone_1() {
    let mission = Mission::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../missions/paper-q09.toml"
    ))
    .unwrap();
    let object = &mission.objects[0];
    let zone = mission.zone(object, ZoneIndex(0)).unwrap();
    let targets: Vec<Cuboid> = zone.cubes.iter().filter_map(|c| c.interior).collect();
    assert_eq!(targets.len(), 36);
    let clearance = mission.radius_m + mission.safety_margin_m;
    let mut obstacles: Vec<Cuboid> = vec![object.cuboid.inflated(clearance)];
    for o in &mission.obstacles {
        obstacles.extend(o.shape.parts.iter().map(|c| c.inflated(clearance)));
    }
    let air = Airspace::new(&obstacles, mission.envelope);
    let model = TravelModel::new(&mission.dynamics);
    let problem = SequenceProblem::new(
        model,
        air,
        mission.start.position_m,
        &targets,
        mission.goal.region,
    )
    .unwrap();
    let mut cache = vec![0.0; problem.cache_len()];
    let started = std::time::Instant::now();
    let seq = problem.solve_with_cache(&mut cache);
    let elapsed = started.elapsed();

    let mut seen: Vec<u16> = seq.order.iter().map(|t| t.0).collect();
    seen.sort_unstable();
    assert_eq!(seen, (0..36).collect::<Vec<u16>>());
    assert!(seq.total_s.is_finite() && seq.is_clear());
    assert!((seq.total_s - problem.order_time_s(&seq.order)).abs() < 1e-9);
    // Every leg's detour is clear of the inflated building.
    let mut at = mission.start.position_m;
    for id in &seq.order {
        let next = problem.target_point(*id).unwrap();
        let path = model.leg_path(&at, &next, &air);
        for w in path.points.windows(2) {
            assert!(air.is_clear(&w[0], &w[1]));
        }
        at = next;
    }
    let path = model.leg_path(&at, &seq.goal_point, &air);
    assert!(path.points.windows(2).all(|w| air.is_clear(&w[0], &w[1])));
    assert!(mission.goal.region.contains_closed(&seq.goal_point));
    // The cost-to-go from the start is the total; after some targets, the rest.
    let start = mission.start.position_m;
    assert!((problem.cost_to_go_s(&seq, &start, 0) - seq.total_s).abs() < 1e-9);
    let at_5 = problem.target_point(seq.order[4]).unwrap();
    assert!((problem.cost_to_go_s(&seq, &at_5, 5) - seq.remaining_s(5)).abs() < 1e-9);
    assert!(
        (problem.cost_to_go_s(&seq, &at_5, 5) - problem.path_time_s(&at_5, &seq.order[5..])).abs()
            < 1e-9
    );
    let heights: Vec<f64> = seq
        .order
        .iter()
        .map(|t| (problem.target_point(*t).unwrap().z * 10.0).round() / 10.0)
        .collect();
    println!(
        "paper-q09: estimated {:.2} s for 36 targets (horizon T = {} steps of {} s), solved \
         in {elapsed:?}",
        seq.total_s, mission.horizon_steps, mission.dynamics.dt_s
    );
    println!(
        "order {:?}",
        seq.order.iter().map(|t| t.0).collect::<Vec<_>>()
    );
    println!("target heights in order {heights:?}");
    println!(
        "legs {:?}",
        seq.leg_times_s
            .iter()
            .map(|t| (t * 100.0).round() / 100.0)
            .collect::<Vec<_>>()
    );
    // Deterministic.
    assert_eq!(problem.solve_with_cache(&mut cache), seq);
}

#[test]
fn stop_lag_matches_flights_braking_from_the_sustained_speed() {
    // Against eq agent_dynamics stepped here: from the sustained speed, the extreme opposite
    // input until the next step would pass rest, then the input that lands on it.
    for d in [Dynamics::paper_evaluation(), {
        let mut frictionless = Dynamics::paper_evaluation();
        frictionless.drag = 0.0;
        frictionless
    }] {
        let m = TravelModel::new(&d);
        let g = d.gravity_force_n();
        for (axis, up) in [(2, true), (2, false), (0, true), (0, false)] {
            let sign = if up { 1.0 } else { -1.0 };
            let (speed, stop_lag) = if up {
                (m.speed_pos_mps[axis], m.stop_lag_pos_s[axis])
            } else {
                (m.speed_neg_mps[axis], m.stop_lag_neg_s[axis])
            };
            let mut x = State::at_rest(Point::zeros());
            x.velocity_mps[axis] = sign * speed;
            let mut steps = 0;
            while sign * x.velocity_mps[axis] > 1e-9 {
                // The input that brings the velocity to rest in this step, if the bounds
                // allow it; else the bound.
                let to_rest = -(1.0 - d.drag) * x.velocity_mps[axis] * d.mass_kg / d.dt_s + g[axis];
                let mut u = g;
                u[axis] = to_rest.clamp(d.input_n.min[axis], d.input_n.max[axis]);
                x = d.step(&x, &u);
                steps += 1;
                assert!(steps < 1000, "never stopped");
            }
            let flown = steps as f64 * d.dt_s - sign * x.position_m[axis] / speed;
            assert!(
                (flown - stop_lag).abs() < 1e-9,
                "drag {} axis {axis} up {up}: {steps} steps lose {flown:.3} s, the model \
                 says {stop_lag:.3}",
                d.drag
            );
        }
    }
    // The paper's vehicle: a sink costs far more to stop than a climb or a level dash.
    let m = model();
    assert!(m.stop_lag_neg_s.z > 4.0 && m.stop_lag_pos_s.z < 0.1 && m.stop_lag_pos_s.x < 1.0);
}

#[test]
fn a_leg_ending_at_rest_pays_the_stop_of_each_axis_it_moves_on() {
    let sustained = model();
    let at_rest = sustained.ending_at_rest();
    let o = Point::new(50.0, 50.0, 50.0);
    let sink = Point::new(50.0, 50.0, 30.0);
    let level = Point::new(80.0, 50.0, 50.0);
    let both = Point::new(80.0, 50.0, 30.0);
    assert_eq!(sustained.travel_time_s(&o, &sink), 20.0 / 15.0);
    assert_eq!(
        at_rest.travel_time_s(&o, &sink),
        20.0 / 15.0 + sustained.stop_lag_neg_s.z
    );
    assert_eq!(
        at_rest.travel_time_s(&o, &level),
        2.0 + sustained.stop_lag_pos_s.x
    );
    // The slowest axis, each with its own stop.
    assert_eq!(
        at_rest.travel_time_s(&o, &both),
        (20.0 / 15.0 + sustained.stop_lag_neg_s.z).max(2.0 + sustained.stop_lag_pos_s.x)
    );
    assert_eq!(at_rest.travel_time_s(&o, &o), 0.0);
}

#[test]
fn of_two_orders_equally_fast_the_shorter_is_flown() {
    // From the start, A then B then the goal, or B then A: both take 2 + 2/3 + 2 s at
    // 15 m/s per axis, but A first flies 70 m and B first 73.2 m.
    let a = Point::new(60.0, 30.0, 10.0);
    let b = Point::new(60.0, 40.0, 10.0);
    let around = |p: Point| Cuboid::new(p.add_scalar(-0.5), p.add_scalar(0.5)).unwrap();
    for targets in [vec![around(a), around(b)], vec![around(b), around(a)]] {
        let goal = cuboid([29.5, 39.5, 9.5], [30.5, 40.5, 10.5]);
        let problem = SequenceProblem::new(
            model(),
            Airspace::new(&[], envelope(100.0)),
            Point::new(30.0, 30.0, 10.0),
            &targets,
            goal,
        )
        .unwrap();
        let seq = problem.solve();
        let first = problem.target_point(seq.order[0]).unwrap();
        assert_eq!(first, a, "{:?}", seq.order);
        let swapped = [seq.order[1], seq.order[0]];
        assert!((problem.order_time_s(&swapped) - seq.total_s).abs() < 1e-9);
    }
}
