//! Axis-aligned cuboids, their faces and half-spaces, and compound objects (paper sec 4.3).
//!
//! A cuboid is the intersection of six negative half-spaces `alpha_l' x < b_l`
//! (eq `cuboid_def`); [`Cuboid::half_spaces`] gives them in the face order of [`FaceDir::ALL`],
//! which is the order `l = 1..6` used by the big-M constraints S_1, O_1 and G_1.
//! A compound object is a union of cuboids (eq after `cuboid_def`): [`Compound`].

use heapless::Vec;
use nalgebra::Vector3;

/// A position in the world frame: x east, y north, z up, metres.
pub type Point = Vector3<f64>;

/// One of the three world axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Axis {
    /// East.
    X = 0,
    /// North.
    Y = 1,
    /// Up.
    Z = 2,
}

impl Axis {
    /// The axis as an index into a vector.
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// The six faces of an axis-aligned cuboid, named by their outward normal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FaceDir {
    /// Normal -x.
    West,
    /// Normal +x.
    East,
    /// Normal -y.
    South,
    /// Normal +y.
    North,
    /// Normal -z.
    Bottom,
    /// Normal +z.
    Top,
}

impl FaceDir {
    /// All faces, in the order `l = 1..6` of the paper's face binaries.
    pub const ALL: [FaceDir; 6] = [
        FaceDir::West,
        FaceDir::East,
        FaceDir::South,
        FaceDir::North,
        FaceDir::Bottom,
        FaceDir::Top,
    ];

    /// The axis the face's normal lies on.
    pub const fn axis(self) -> Axis {
        match self {
            FaceDir::West | FaceDir::East => Axis::X,
            FaceDir::South | FaceDir::North => Axis::Y,
            FaceDir::Bottom | FaceDir::Top => Axis::Z,
        }
    }

    /// +1 when the outward normal points along the positive axis, -1 otherwise.
    pub const fn sign(self) -> f64 {
        match self {
            FaceDir::East | FaceDir::North | FaceDir::Top => 1.0,
            FaceDir::West | FaceDir::South | FaceDir::Bottom => -1.0,
        }
    }

    /// The unit outward normal `alpha`.
    pub fn normal(self) -> Vector3<f64> {
        let mut n = Vector3::zeros();
        n[self.axis().index()] = self.sign();
        n
    }

    /// The two in-plane axes `(u, v)` of the face, in a fixed order (u before v in x, y, z).
    pub const fn plane_axes(self) -> (Axis, Axis) {
        match self.axis() {
            Axis::X => (Axis::Y, Axis::Z),
            Axis::Y => (Axis::X, Axis::Z),
            Axis::Z => (Axis::X, Axis::Y),
        }
    }

    /// The face's name as written in mission files.
    pub const fn name(self) -> &'static str {
        match self {
            FaceDir::West => "west",
            FaceDir::East => "east",
            FaceDir::South => "south",
            FaceDir::North => "north",
            FaceDir::Bottom => "bottom",
            FaceDir::Top => "top",
        }
    }
}

/// The half-space `alpha' x <= b` (the closure of the paper's negative half-space `P^-`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct HalfSpace {
    /// Outward unit normal `alpha`.
    pub normal: Vector3<f64>,
    /// Offset `b`.
    pub offset: f64,
}

impl HalfSpace {
    /// `alpha' p` at its largest over box `b`.
    pub fn max_over(&self, b: &Cuboid) -> f64 {
        (0..3)
            .map(|i| {
                self.normal[i]
                    * if self.normal[i] > 0.0 {
                        b.max[i]
                    } else {
                        b.min[i]
                    }
            })
            .sum()
    }

    /// `alpha' p` at its smallest over box `b`.
    pub fn min_over(&self, b: &Cuboid) -> f64 {
        (0..3)
            .map(|i| {
                self.normal[i]
                    * if self.normal[i] > 0.0 {
                        b.min[i]
                    } else {
                        b.max[i]
                    }
            })
            .sum()
    }

    /// Signed distance of `p` past the plane: negative inside the half-space.
    pub fn excess(&self, p: &Point) -> f64 {
        self.normal.dot(p) - self.offset
    }
}

/// An axis-aligned rectangular cuboid `[min, max]` (eq `cuboid_def`), metres.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Cuboid {
    /// The corner with the smallest coordinates.
    pub min: Point,
    /// The corner with the largest coordinates.
    pub max: Point,
}

/// Why two corners do not make a cuboid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CuboidError {
    /// A coordinate is NaN or infinite.
    NotFinite,
    /// `min >= max` on this axis.
    Empty(Axis),
}

impl Cuboid {
    /// The cuboid with corners `min` and `max`; refused unless finite with `min < max` on
    /// every axis.
    pub fn new(min: Point, max: Point) -> Result<Self, CuboidError> {
        if min.iter().chain(max.iter()).any(|c| !c.is_finite()) {
            return Err(CuboidError::NotFinite);
        }
        for axis in [Axis::X, Axis::Y, Axis::Z] {
            if min[axis.index()] >= max[axis.index()] {
                return Err(CuboidError::Empty(axis));
            }
        }
        Ok(Self { min, max })
    }

    /// The centre point.
    pub fn center(&self) -> Point {
        (self.min + self.max) * 0.5
    }

    /// Side lengths `sigma(C)` along x, y, z.
    pub fn size(&self) -> Vector3<f64> {
        self.max - self.min
    }

    /// The six half-spaces whose intersection is the cuboid (eq `cuboid_def`), in the
    /// order of [`FaceDir::ALL`].
    pub fn half_spaces(&self) -> [HalfSpace; 6] {
        FaceDir::ALL.map(|dir| HalfSpace {
            normal: dir.normal(),
            offset: dir.sign() * self.plane(dir),
        })
    }

    /// The coordinate of the plane of face `dir` along its axis.
    pub fn plane(&self, dir: FaceDir) -> f64 {
        let i = dir.axis().index();
        if dir.sign() > 0.0 {
            self.max[i]
        } else {
            self.min[i]
        }
    }

    /// The face `dir` as a rectangle with its outward normal.
    pub fn face(&self, dir: FaceDir) -> Face {
        let (u, v) = dir.plane_axes();
        let mut origin = self.min;
        origin[dir.axis().index()] = self.plane(dir);
        Face {
            dir,
            origin,
            size_u: self.max[u.index()] - self.min[u.index()],
            size_v: self.max[v.index()] - self.min[v.index()],
        }
    }

    /// True when `p` lies in the open interior (every half-space strictly satisfied).
    pub fn contains(&self, p: &Point) -> bool {
        (0..3).all(|i| p[i] > self.min[i] && p[i] < self.max[i])
    }

    /// True when `p` lies in the closed cuboid, boundary included.
    pub fn contains_closed(&self, p: &Point) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }

    /// True when the closed cuboids share a point (touching counts).
    pub fn meets(&self, other: &Cuboid) -> bool {
        (0..3).all(|i| self.min[i] <= other.max[i] && other.min[i] <= self.max[i])
    }

    /// True when `other` lies wholly inside this cuboid (boundary included).
    pub fn encloses(&self, other: &Cuboid) -> bool {
        self.contains_closed(&other.min) && self.contains_closed(&other.max)
    }

    /// The cuboid grown by `margin` metres on every side (a negative margin shrinks it; the
    /// result may then be empty, see [`Cuboid::intersection`]).
    pub fn inflated(&self, margin: f64) -> Cuboid {
        let m = Vector3::repeat(margin);
        Cuboid {
            min: self.min - m,
            max: self.max + m,
        }
    }

    /// The cuboid shrunk by `margin` on every side, but never past its centre on any axis
    /// (a thin box becomes its mid-plane there, not an inverted box).
    pub fn shrunk(&self, margin: f64) -> Cuboid {
        let half = (self.max - self.min) / 2.0;
        let m = half.map(|h| margin.clamp(0.0, h));
        Cuboid {
            min: self.min + m,
            max: self.max - m,
        }
    }

    /// The common part of two cuboids, if it has volume.
    pub fn intersection(&self, other: &Cuboid) -> Option<Cuboid> {
        Cuboid::new(self.min.sup(&other.min), self.max.inf(&other.max)).ok()
    }

    /// A point inside this cuboid and outside every one of `solids` (their boundaries count
    /// as outside), if there is one, with room around it. Exact for boxes: the planes of the
    /// solids' faces cut this cuboid into a grid of cells, each wholly inside or wholly
    /// outside each solid, and the centre of the first cell no solid covers is returned.
    /// Solids that do not overlap this cuboid are passed over; at most
    /// [`MAX_SOLIDS`](crate::limits::MAX_SOLIDS) are counted (a mission has no more).
    pub fn free_point(&self, solids: &[Cuboid]) -> Option<Point> {
        let cells = crate::free_space::Cells::new(self, solids);
        let free = cells.iter().find(|&at| cells.is_free(at, solids));
        free.map(|at| cells.centre(at))
    }

    /// The point of the closed cuboid nearest to `p` (`p` itself inside).
    pub fn nearest_point(&self, p: &Point) -> Point {
        p.sup(&self.min).inf(&self.max)
    }

    /// Euclidean distance from `p` to the closed cuboid (zero inside).
    pub fn distance(&self, p: &Point) -> f64 {
        let below = self.min - p;
        let above = p - self.max;
        below.sup(&above).sup(&Vector3::zeros()).norm()
    }

    /// Where the segment from `a` to `b` enters the closed cuboid, as a fraction in `[0, 1]`
    /// of the way (slab method: the latest of the per-axis entry times; 0 when `a` is
    /// inside). Meaningful for a segment that meets the cuboid.
    pub fn segment_entry(&self, a: &Point, b: &Point) -> f64 {
        let d = b - a;
        let mut t_in = 0.0_f64;
        for i in 0..3 {
            if d[i] != 0.0 {
                let (t0, t1) = ((self.min[i] - a[i]) / d[i], (self.max[i] - a[i]) / d[i]);
                t_in = t_in.max(t0.min(t1));
            }
        }
        t_in.min(1.0)
    }

    /// True when the segment from `a` to `b` meets the open interior (slab method).
    pub fn segment_intersects(&self, a: &Point, b: &Point) -> bool {
        let d = b - a;
        let (mut t_in, mut t_out) = (0.0_f64, 1.0_f64);
        for i in 0..3 {
            if d[i] == 0.0 {
                if a[i] <= self.min[i] || a[i] >= self.max[i] {
                    return false;
                }
                continue;
            }
            let (t0, t1) = ((self.min[i] - a[i]) / d[i], (self.max[i] - a[i]) / d[i]);
            t_in = t_in.max(t0.min(t1));
            t_out = t_out.min(t0.max(t1));
            if t_in >= t_out {
                return false;
            }
        }
        true
    }
}

/// One face of a cuboid: a rectangle in the plane normal to [`FaceDir::axis`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Face {
    /// Which face, and so its outward normal.
    pub dir: FaceDir,
    /// The face corner with the smallest in-plane coordinates.
    pub origin: Point,
    /// Length along the first in-plane axis (see [`FaceDir::plane_axes`]).
    pub size_u: f64,
    /// Length along the second in-plane axis.
    pub size_v: f64,
}

impl Face {
    /// The point of the face at in-plane offsets `(u, v)` from its origin, moved `distance`
    /// metres out along the normal.
    pub fn point(&self, u: f64, v: f64, distance: f64) -> Point {
        let (ua, va) = self.dir.plane_axes();
        let mut p = self.origin;
        p[ua.index()] += u;
        p[va.index()] += v;
        p + self.dir.normal() * distance
    }

    /// Area, square metres.
    pub fn area(&self) -> f64 {
        self.size_u * self.size_v
    }
}

/// A compound object: the union of up to `N` cuboids (paper sec 4.3).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Compound<const N: usize> {
    /// The cuboids whose union is the object.
    pub parts: Vec<Cuboid, N>,
}

impl<const N: usize> Compound<N> {
    /// True when `p` lies in the open interior of any part.
    pub fn contains(&self, p: &Point) -> bool {
        self.parts.iter().any(|c| c.contains(p))
    }

    /// True when the segment from `a` to `b` meets the interior of any part.
    pub fn segment_intersects(&self, a: &Point, b: &Point) -> bool {
        self.parts.iter().any(|c| c.segment_intersects(a, b))
    }

    /// Distance from `p` to the nearest part (zero inside one); infinite when empty.
    pub fn distance(&self, p: &Point) -> f64 {
        self.parts
            .iter()
            .map(|c| c.distance(p))
            .fold(f64::INFINITY, f64::min)
    }

    /// Every part grown by `margin` metres.
    pub fn inflated(&self, margin: f64) -> Self {
        Self {
            parts: self.parts.iter().map(|c| c.inflated(margin)).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A box with integer corners in `[0, 6]^3`.
    fn integer_box() -> impl Strategy<Value = Cuboid> {
        let side = || (0..6i32).prop_flat_map(|lo| (Just(lo), lo + 1..=6));
        (side(), side(), side()).prop_map(|((x0, x1), (y0, y1), (z0, z1))| {
            let p = |x: i32, y: i32, z: i32| Point::new(f64::from(x), f64::from(y), f64::from(z));
            Cuboid::new(p(x0, y0, z0), p(x1, y1, z1)).unwrap()
        })
    }

    proptest! {
        /// Against brute force: with integer corners every unit cell of `[0, 6]^3` is wholly
        /// inside or outside each solid, so a free point exists exactly when some unit cell's
        /// centre is outside all of them.
        #[test]
        fn a_free_point_is_found_exactly_when_one_exists(
            region in integer_box(),
            solids in proptest::collection::vec(integer_box(), 0..6),
        ) {
            let covered = |p: &Point| solids.iter().any(|s| s.contains(p));
            let exists = (0..6).any(|x| (0..6).any(|y| (0..6).any(|z| {
                let p = Point::new(f64::from(x), f64::from(y), f64::from(z)).add_scalar(0.5);
                region.contains(&p) && !covered(&p)
            })));
            let found = region.free_point(&solids);
            prop_assert_eq!(found.is_some(), exists);
            if let Some(p) = found {
                prop_assert!(region.contains(&p) && !covered(&p), "{:?}", p);
            }
        }
    }

    fn unit_box() -> Cuboid {
        Cuboid::new(Point::new(0.0, 0.0, 0.0), Point::new(2.0, 4.0, 6.0)).unwrap()
    }

    #[test]
    fn shrinking_stops_at_the_centre() {
        let s = unit_box().shrunk(1.5);
        // x extent 2: at most 1 off each side, down to the mid-plane x = 1.
        assert_eq!(s.min, Point::new(1.0, 1.5, 1.5));
        assert_eq!(s.max, Point::new(1.0, 2.5, 4.5));
        assert_eq!(unit_box().shrunk(0.0), unit_box());
        assert_eq!(
            unit_box().shrunk(-1.0),
            unit_box(),
            "a negative margin grows nothing"
        );
    }

    #[test]
    fn half_spaces_agree_with_coordinate_test() {
        let c = unit_box();
        let hs = c.half_spaces();
        for p in [
            Point::new(1.0, 2.0, 3.0),
            Point::new(-0.1, 2.0, 3.0),
            Point::new(1.0, 4.1, 3.0),
            Point::new(1.0, 2.0, 6.5),
            Point::new(1.9, 0.1, 5.9),
        ] {
            let by_planes = hs.iter().all(|h| h.excess(&p) < 0.0);
            assert_eq!(by_planes, c.contains(&p), "{p:?}");
        }
    }

    #[test]
    fn faces_have_outward_normals_and_sizes() {
        let c = unit_box();
        let centre = c.center();
        for dir in FaceDir::ALL {
            let f = c.face(dir);
            let mid = f.point(f.size_u / 2.0, f.size_v / 2.0, 0.0);
            // The normal points away from the centre.
            assert!((mid - centre).dot(&dir.normal()) > 0.0, "{dir:?}");
            // The face's area is the product of the two other sides.
            let s = c.size();
            let expected = s.x * s.y * s.z / s[dir.axis().index()];
            assert!((f.area() - expected).abs() < 1e-12);
        }
    }

    #[test]
    fn segment_test_catches_corner_cutting() {
        let c = Cuboid::new(Point::new(0.0, 0.0, 0.0), Point::new(10.0, 10.0, 10.0)).unwrap();
        // Both ends outside, segment cuts the corner region x, y in (0, 10).
        let a = Point::new(-1.0, 5.0, 5.0);
        let b = Point::new(5.0, -1.0, 5.0);
        assert!(!c.contains(&a) && !c.contains(&b));
        assert!(c.segment_intersects(&a, &b));
        // Passing beside it does not.
        assert!(!c.segment_intersects(&Point::new(-1.0, 5.0, 5.0), &Point::new(-1.0, 50.0, 5.0)));
        // Grazing a face does not enter the open interior.
        assert!(!c.segment_intersects(&Point::new(0.0, -5.0, 5.0), &Point::new(0.0, 15.0, 5.0)));
    }

    #[test]
    fn distance_is_zero_inside_and_euclidean_outside() {
        let c = unit_box();
        assert_eq!(c.distance(&Point::new(1.0, 1.0, 1.0)), 0.0);
        assert!((c.distance(&Point::new(5.0, 8.0, 6.0)) - 5.0).abs() < 1e-12);
    }

    #[test]
    fn empty_or_nan_cuboids_are_refused() {
        let p = Point::new(1.0, 1.0, 1.0);
        assert_eq!(Cuboid::new(p, p), Err(CuboidError::Empty(Axis::X)));
        assert_eq!(
            Cuboid::new(Point::zeros(), Point::new(1.0, f64::NAN, 1.0)),
            Err(CuboidError::NotFinite)
        );
    }

    #[test]
    fn compound_is_the_union() {
        let a = Cuboid::new(Point::zeros(), Point::new(1.0, 1.0, 1.0)).unwrap();
        let b = Cuboid::new(Point::new(2.0, 0.0, 0.0), Point::new(3.0, 1.0, 1.0)).unwrap();
        let mut parts = Vec::new();
        parts.push(a).unwrap();
        parts.push(b).unwrap();
        let obj = Compound::<4> { parts };
        assert!(obj.contains(&Point::new(2.5, 0.5, 0.5)));
        assert!(!obj.contains(&Point::new(1.5, 0.5, 0.5)));
        assert!((obj.distance(&Point::new(1.5, 0.5, 0.5)) - 0.5).abs() < 1e-12);
    }
}
