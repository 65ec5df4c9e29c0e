//! 3D zones around an object of interest (paper sec 5.2.1, Figs. `zones`, `waypoints`).
//!
//! A zone `Z~_i` lies at distance `[d_i, d_i + D_i)` from the searched faces. Each face is cut
//! into a grid of cells no larger than the camera footprint `r` (eq `camera_model`) at the
//! zone's mid depth; the zone holds one cuboid `[r, r, D_i]` per cell, so `|Z~_i|` is the number
//! of cells over all searched faces. Visiting every cuboid's *interior region* searches the
//! whole object (constraints S_1..S_4).
//!
//! The interior region is where the paper's "interior cube" was, but sized so that the
//! coverage is *guaranteed*, not averaged (docs/design.md §3): from a point at distance `s` the
//! footprint overhangs a cell of side `c` by `(r(s) - c) / 2` on each side, so the region is
//! the box `s in [s_near, s_far]`, lateral half-width `(r(s_near) - c) / 2` around the cell
//! centre. From any point in it the footprint contains the whole cell, and `p_d` (eq `pd`) is
//! at least `p_d(s_far)`: that is the zone's guaranteed probability. `s_far` is capped where
//! `p_d` falls to the required `Q`, and `s_near` is chosen to give the region the largest
//! volume, since the region's size decides whether a path can visit it at all.
//!
//! A region counts for its cell only where the whole cell is in view past every solid
//! ([`crate::visibility`], docs/design.md §13): a region the cell is partly hidden from is cut
//! to its largest clear part, or dropped when none is left.

use heapless::Vec;

use crate::camera::Camera;
use crate::geometry::{Cuboid, Face, FaceDir, Point};
use crate::limits::{MAX_CUBES_PER_ZONE, MAX_ZONES};
use crate::visibility::{clear_part, first_blocker};

/// A region side shorter than this (metres) cannot be hit by a tracked vehicle: such a region
/// counts as none.
pub const MIN_REGION_SIDE_M: f64 = 0.5;

/// Where a zone lies: distance from the faces and depth, metres (one row of the paper's
/// zone table, Fig. `res1_0`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ZoneSpec {
    /// Distance `d_i` from the face to the zone's near side, metres.
    pub distance_m: f64,
    /// Zone depth `D_i`, metres.
    pub depth_m: f64,
    /// The detection probability the table assigns to the zone (the paper's nominal value,
    /// reported beside the guaranteed one; it is not trusted for planning).
    #[cfg_attr(feature = "serde", serde(default, rename = "p"))]
    pub p_nominal: Option<f64>,
}

impl ZoneSpec {
    /// Distance of the zone's mid depth, metres.
    pub fn mid_distance_m(&self) -> f64 {
        self.distance_m + self.depth_m / 2.0
    }
}

/// Zones from quantising eq `pd` into `count` equal parts of `[d_min, d_max]` (sec 5.2.1); each
/// gets as nominal probability the value of the falling piece of eq `pd` at its near side.
pub fn quantised_specs(
    camera: &Camera,
    count: usize,
) -> Result<Vec<ZoneSpec, MAX_ZONES>, ZoneError> {
    if count == 0 || count > MAX_ZONES {
        return Err(ZoneError::Capacity {
            limit: "MAX_ZONES",
            max: MAX_ZONES,
        });
    }
    let depth = (camera.d_max_m - camera.d_min_m) / count as f64;
    Ok((0..count)
        .map(|i| ZoneSpec {
            distance_m: camera.d_min_m + depth * i as f64,
            depth_m: depth,
            p_nominal: Some(1.0 - i as f64 / count as f64),
        })
        .collect())
}

/// Index of a zone around one object, in the order of its specification (zone 1 first).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ZoneIndex(pub u8);

/// A cell of a face's grid: column `u` and row `v` along [`FaceDir::plane_axes`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct CellIndex {
    /// Column along the face's first in-plane axis.
    pub u: u8,
    /// Row along the face's second in-plane axis.
    pub v: u8,
}

/// The grid of cells on one face: `n_u x n_v` cells of `cell_u x cell_v` metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaceGrid {
    /// The face being searched.
    pub face: Face,
    /// Cells along the first in-plane axis.
    pub n_u: u8,
    /// Cells along the second in-plane axis.
    pub n_v: u8,
}

impl FaceGrid {
    /// The coarsest grid on `face` whose cells fit in a footprint of side `r_m`.
    pub fn for_footprint(face: Face, r_m: f64) -> Self {
        // The tolerance keeps an exact fit (60 m face, 30 m footprint) at two cells, not three.
        let cells = |len: f64| libm::ceil(len / r_m - 1e-9).clamp(1.0, 255.0) as u8;
        Self {
            face,
            n_u: cells(face.size_u),
            n_v: cells(face.size_v),
        }
    }

    /// Cell side along `u`, metres.
    pub fn cell_u_m(&self) -> f64 {
        self.face.size_u / f64::from(self.n_u)
    }

    /// Cell side along `v`, metres.
    pub fn cell_v_m(&self) -> f64 {
        self.face.size_v / f64::from(self.n_v)
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        usize::from(self.n_u) * usize::from(self.n_v)
    }

    /// True for a grid without cells (never, since each axis has at least one).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The in-plane offsets `(u, v)` of a cell's centre from the face origin.
    pub fn cell_center(&self, cell: CellIndex) -> (f64, f64) {
        (
            (f64::from(cell.u) + 0.5) * self.cell_u_m(),
            (f64::from(cell.v) + 0.5) * self.cell_v_m(),
        )
    }

    /// Every cell, column-major.
    pub fn cells(&self) -> impl Iterator<Item = CellIndex> + '_ {
        (0..self.n_u).flat_map(move |u| (0..self.n_v).map(move |v| CellIndex { u, v }))
    }

    /// The cell as a flat box on the face.
    pub fn cell_rect(&self, cell: CellIndex) -> Cuboid {
        self.slab(
            cell,
            (self.cell_u_m() / 2.0, self.cell_v_m() / 2.0),
            0.0,
            0.0,
        )
    }

    /// The box spanning `cell` laterally (grown by `lateral_m` on each side) and distances
    /// `[near_m, far_m]` from the face.
    fn slab(&self, cell: CellIndex, lateral: (f64, f64), near_m: f64, far_m: f64) -> Cuboid {
        let (cu, cv) = self.cell_center(cell);
        let a = self.face.point(cu - lateral.0, cv - lateral.1, near_m);
        let b = self.face.point(cu + lateral.0, cv + lateral.1, far_m);
        Cuboid {
            min: a.inf(&b),
            max: a.sup(&b),
        }
    }
}

/// The depth range and lateral half-widths of the interior regions of one face's cells.
#[derive(Debug, Clone, Copy, PartialEq)]
struct RegionProfile {
    near_m: f64,
    far_m: f64,
    half_u_m: f64,
    half_v_m: f64,
}

impl RegionProfile {
    /// The largest-volume region within distances `[lo, hi]` from which a footprint covers a
    /// `cell_u x cell_v` cell, if one of useful size exists.
    fn largest(camera: &Camera, grid: &FaceGrid, lo_m: f64, hi_m: f64) -> Option<Self> {
        let (cu, cv) = (grid.cell_u_m(), grid.cell_v_m());
        // Lateral slack at distance s, kept inside the zone cuboid.
        let slack = |s: f64, c: f64| ((camera.footprint_side_m(s) - c) / 2.0).min(c / 2.0);
        let volume = |s: f64| {
            let (hu, hv) = (slack(s, cu), slack(s, cv));
            if hu <= 0.0 || hv <= 0.0 {
                0.0
            } else {
                (hi_m - s) * hu * hv
            }
        };
        let lo = lo_m.max(camera.distance_for_footprint_m(cu.max(cv)));
        if lo >= hi_m {
            return None;
        }
        // volume is log-concave on [lo, hi] (a product of positive concave pieces), so a
        // golden-section search finds its maximum.
        let near = golden_section_max(volume, lo, hi_m);
        let profile = Self {
            near_m: near,
            far_m: hi_m,
            half_u_m: slack(near, cu),
            half_v_m: slack(near, cv),
        };
        let useful = profile.far_m - profile.near_m >= MIN_REGION_SIDE_M
            && 2.0 * profile.half_u_m >= MIN_REGION_SIDE_M
            && 2.0 * profile.half_v_m >= MIN_REGION_SIDE_M;
        useful.then_some(profile)
    }
}

/// The argument in `[lo, hi]` that maximises a unimodal `f`.
fn golden_section_max(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    const INV_PHI: f64 = 0.618_033_988_749_894_8;
    let mut a = hi - INV_PHI * (hi - lo);
    let mut b = lo + INV_PHI * (hi - lo);
    let (mut fa, mut fb) = (f(a), f(b));
    for _ in 0..80 {
        if fa < fb {
            lo = a;
            a = b;
            fa = fb;
            b = lo + INV_PHI * (hi - lo);
            fb = f(b);
        } else {
            hi = b;
            b = a;
            fb = fa;
            a = hi - INV_PHI * (hi - lo);
            fa = f(a);
        }
    }
    (lo + hi) / 2.0
}

/// One cuboid of a zone: a face cell seen from the zone's depth range.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ZoneCube {
    /// The searched face the cell lies on.
    pub face: FaceDir,
    /// The cell on that face.
    pub cell: CellIndex,
    /// The zone cuboid `[r, r, D]` in front of the cell (sec 5.2.1).
    pub cuboid: Cuboid,
    /// The interior region: from any point in it the footprint covers the whole cell with
    /// `p_d >=` the zone's guaranteed probability. `None` when no such region fits in the
    /// flight envelope.
    pub interior: Option<Cuboid>,
}

/// A zone around one object: its cuboids and what it guarantees.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Zone {
    /// Which zone (zone 1 first).
    pub index: ZoneIndex,
    /// Where it lies.
    pub spec: ZoneSpec,
    /// The largest cell side over the searched faces, metres.
    pub cell_m: f64,
    /// One cuboid per cell of every searched face.
    pub cubes: Vec<ZoneCube, MAX_CUBES_PER_ZONE>,
    /// The detection probability guaranteed from every interior region (eq `pd` at the
    /// regions' far side); zero when some cell has no region.
    pub p_guaranteed: f64,
    /// True when every cell has a region from which the required `Q` is guaranteed.
    pub meets_q: bool,
}

impl Zone {
    /// True when every cell has an interior region.
    pub fn is_visitable(&self) -> bool {
        self.cubes.iter().all(|c| c.interior.is_some())
    }
}

/// Why zones could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ZoneError {
    /// A fixed capacity was exceeded.
    #[error("more than {max} allowed (planner capacity {limit})")]
    Capacity {
        /// The constant of [`crate::limits`].
        limit: &'static str,
        /// Its value.
        max: usize,
    },
}

/// What zones are built around: an object, its searched faces, the camera, the required `Q`
/// and the flight envelope the interior regions must lie in.
#[derive(Debug, Clone, Copy)]
pub struct ZoneBuilder<'a> {
    /// The object of interest.
    pub object: &'a Cuboid,
    /// The faces to search.
    pub faces: &'a [FaceDir],
    /// The camera model.
    pub camera: &'a Camera,
    /// Required detection probability `Q`.
    pub q: f64,
    /// Where the vehicle's centre may be (world and ceiling, less the vehicle radius).
    pub envelope: &'a Cuboid,
    /// What can hide a cell from a region: every obstacle part and object of interest, not
    /// inflated (the object itself may be among them; it hides none of its own faces).
    pub solids: &'a [Cuboid],
}

/// A cell that is out of view from every point of its region in some zone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HiddenCell {
    /// The face the cell lies on.
    pub face: FaceDir,
    /// The cell.
    pub cell: CellIndex,
    /// The cell's centre, world frame.
    pub centre: Point,
    /// The index in [`ZoneBuilder::solids`] of the first solid between the region and the
    /// cell.
    pub blocker: usize,
}

impl ZoneBuilder<'_> {
    /// The zone of `spec`, with index `index`.
    pub fn zone(&self, index: ZoneIndex, spec: &ZoneSpec) -> Result<Zone, ZoneError> {
        let far = spec.distance_m + spec.depth_m;
        let q_far = self.q_far_m();
        let (cubes, meets_q) = match self.cubes(spec, far.min(q_far))? {
            Some(cubes) => (cubes, true),
            None => match self.cubes(spec, far)? {
                Some(cubes) => (cubes, false),
                None => (self.cubes_without_regions(spec)?, false),
            },
        };
        let p_guaranteed = cubes
            .iter()
            .map(|c| {
                c.interior
                    .map_or(0.0, |r| self.camera.p_detect(self.far_side_m(c, &r)))
            })
            .fold(1.0, f64::min);
        let cell_m = self
            .grids(spec)
            .map(|g| g.cell_u_m().max(g.cell_v_m()))
            .fold(0.0, f64::max);
        Ok(Zone {
            index,
            spec: *spec,
            cell_m,
            cubes,
            p_guaranteed,
            meets_q,
        })
    }

    /// Every zone of `specs`, in order.
    pub fn zones(&self, specs: &[ZoneSpec]) -> Result<Vec<Zone, MAX_ZONES>, ZoneError> {
        let mut zones = Vec::new();
        for (i, spec) in specs.iter().enumerate() {
            let zone = self.zone(ZoneIndex(i as u8), spec)?;
            zones.push(zone).map_err(|_| ZoneError::Capacity {
                limit: "MAX_ZONES",
                max: MAX_ZONES,
            })?;
        }
        Ok(zones)
    }

    fn grids<'s>(&'s self, spec: &ZoneSpec) -> impl Iterator<Item = FaceGrid> + 's {
        let r = self.camera.footprint_side_m(spec.mid_distance_m());
        self.faces
            .iter()
            .map(move |&dir| FaceGrid::for_footprint(self.object.face(dir), r))
    }

    /// The cubes with regions reaching at most `far_m` from the face, if every cell has one.
    fn cubes(
        &self,
        spec: &ZoneSpec,
        far_m: f64,
    ) -> Result<Option<Vec<ZoneCube, MAX_CUBES_PER_ZONE>>, ZoneError> {
        let mut cubes = Vec::new();
        for grid in self.grids(spec) {
            let Some(p) = RegionProfile::largest(self.camera, &grid, spec.distance_m, far_m) else {
                return Ok(None);
            };
            for cell in grid.cells() {
                let interior = grid
                    .slab(cell, (p.half_u_m, p.half_v_m), p.near_m, p.far_m)
                    .intersection(self.envelope)
                    .and_then(|r| {
                        clear_part(&r, &grid.cell_rect(cell), self.solids, MIN_REGION_SIDE_M)
                    });
                let Some(interior) = interior else {
                    return Ok(None);
                };
                push_cube(&mut cubes, self.cube(&grid, cell, spec, Some(interior)))?;
            }
        }
        Ok(Some(cubes))
    }

    /// The first cell, in the order of the zone's cubes, that has a region within the
    /// zone's distances where `p_d >= Q` but no part of it in view of the whole cell: the
    /// cell line of sight alone takes from the zone. `None` when there is none (the zone
    /// meets `Q`, or fails it for want of room or distance, not of a view).
    pub fn hidden_cell(&self, spec: &ZoneSpec) -> Option<HiddenCell> {
        let far = (spec.distance_m + spec.depth_m).min(self.q_far_m());
        for grid in self.grids(spec) {
            let p = RegionProfile::largest(self.camera, &grid, spec.distance_m, far)?;
            for cell in grid.cells() {
                let Some(region) = grid
                    .slab(cell, (p.half_u_m, p.half_v_m), p.near_m, p.far_m)
                    .intersection(self.envelope)
                else {
                    continue;
                };
                let rect = grid.cell_rect(cell);
                if clear_part(&region, &rect, self.solids, MIN_REGION_SIDE_M).is_none() {
                    return Some(HiddenCell {
                        face: grid.face.dir,
                        cell,
                        centre: rect.center(),
                        blocker: first_blocker(&region, &rect, self.solids).unwrap_or(0),
                    });
                }
            }
        }
        None
    }

    /// Just inside the distance where `p_d` falls to `Q`, so `p_d >= Q` holds in floating
    /// point.
    fn q_far_m(&self) -> f64 {
        self.camera.max_distance_for_p_m(self.q) - 1e-9
    }

    fn cubes_without_regions(
        &self,
        spec: &ZoneSpec,
    ) -> Result<Vec<ZoneCube, MAX_CUBES_PER_ZONE>, ZoneError> {
        let mut cubes = Vec::new();
        for grid in self.grids(spec) {
            for cell in grid.cells() {
                push_cube(&mut cubes, self.cube(&grid, cell, spec, None))?;
            }
        }
        Ok(cubes)
    }

    fn cube(
        &self,
        grid: &FaceGrid,
        cell: CellIndex,
        spec: &ZoneSpec,
        interior: Option<Cuboid>,
    ) -> ZoneCube {
        let half = (grid.cell_u_m() / 2.0, grid.cell_v_m() / 2.0);
        ZoneCube {
            face: grid.face.dir,
            cell,
            cuboid: grid.slab(cell, half, spec.distance_m, spec.distance_m + spec.depth_m),
            interior,
        }
    }

    /// Distance from the cube's face plane to the far side of `region`.
    fn far_side_m(&self, cube: &ZoneCube, region: &Cuboid) -> f64 {
        let plane = self.object.plane(cube.face);
        let i = cube.face.axis().index();
        let far = if cube.face.sign() > 0.0 {
            region.max[i]
        } else {
            region.min[i]
        };
        (far - plane) * cube.face.sign()
    }
}

fn push_cube(
    cubes: &mut Vec<ZoneCube, MAX_CUBES_PER_ZONE>,
    cube: ZoneCube,
) -> Result<(), ZoneError> {
    cubes.push(cube).map_err(|_| ZoneError::Capacity {
        limit: "MAX_CUBES_PER_ZONE",
        max: MAX_CUBES_PER_ZONE,
    })
}

/// The square footprint on `face`'s plane seen from `p` looking along the inward normal:
/// centre offsets `(u, v)` from the face origin and side, metres (eq `camera_model`).
pub fn footprint_on(face: &Face, camera: &Camera, p: &Point) -> (f64, f64, f64) {
    let (ua, va) = face.dir.plane_axes();
    let distance = (p - face.origin).dot(&face.dir.normal());
    (
        p[ua.index()] - face.origin[ua.index()],
        p[va.index()] - face.origin[va.index()],
        camera.footprint_side_m(distance),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_camera() -> Camera {
        Camera {
            fov_rad: 60f64.to_radians(),
            d_min_m: 17.0,
            d_max_m: 92.0,
        }
    }

    fn paper_table() -> [ZoneSpec; 3] {
        [(17.0, 10.0, 0.95), (27.0, 26.0, 0.75), (53.0, 40.0, 0.25)].map(|(d, dd, p)| ZoneSpec {
            distance_m: d,
            depth_m: dd,
            p_nominal: Some(p),
        })
    }

    fn building() -> Cuboid {
        Cuboid::new(
            Point::new(225.0, 180.0, 0.0),
            Point::new(285.0, 240.0, 60.0),
        )
        .unwrap()
    }

    fn world() -> Cuboid {
        Cuboid::new(Point::new(0.0, 0.0, 0.0), Point::new(400.0, 400.0, 100.0)).unwrap()
    }

    const SIDES: [FaceDir; 4] = [FaceDir::West, FaceDir::East, FaceDir::South, FaceDir::North];

    #[test]
    fn quantised_zones_partition_the_working_range() {
        let specs = quantised_specs(&paper_camera(), 3).unwrap();
        assert_eq!(specs.len(), 3);
        assert_eq!(specs[0].distance_m, 17.0);
        assert!((specs[2].distance_m + specs[2].depth_m - 92.0).abs() < 1e-12);
        assert!(quantised_specs(&paper_camera(), MAX_ZONES + 1).is_err());
    }

    #[test]
    fn region_volume_is_the_largest_a_brute_force_finds() {
        let camera = paper_camera();
        let grid = FaceGrid::for_footprint(building().face(FaceDir::South), 25.0);
        let p = RegionProfile::largest(&camera, &grid, 17.0, 24.5).unwrap();
        let vol = |near: f64| {
            let h = (camera.footprint_side_m(near) - grid.cell_u_m()) / 2.0;
            (24.5 - near) * h.max(0.0) * h.max(0.0)
        };
        let best = (0..=7500)
            .map(|k| vol(17.0 + 7.5 * k as f64 / 7500.0))
            .fold(0.0, f64::max);
        assert!(
            vol(p.near_m) >= best * (1.0 - 1e-6),
            "{} < {best}",
            vol(p.near_m)
        );
    }

    #[test]
    fn footprint_projection_is_the_camera_model() {
        let camera = paper_camera();
        let face = building().face(FaceDir::North);
        let p = Point::new(235.0, 240.0 + 30.0, 12.0);
        let (u, v, r) = footprint_on(&face, &camera, &p);
        assert!((u - 10.0).abs() < 1e-12 && (v - 12.0).abs() < 1e-12);
        assert!((r - camera.footprint_side_m(30.0)).abs() < 1e-12);
    }

    #[test]
    fn unreachable_zone_is_reported_not_hidden() {
        // The top face's zone 3 lies 113 m and more above the ground: outside the world.
        let b = building();
        let builder = ZoneBuilder {
            object: &b,
            faces: &[FaceDir::Top],
            camera: &paper_camera(),
            q: 0.1,
            envelope: &world(),
            solids: &[],
        };
        let zone = builder.zone(ZoneIndex(2), &paper_table()[2]).unwrap();
        assert_eq!(zone.cubes.len(), 1);
        assert!(!zone.is_visitable());
        assert!(!zone.meets_q);
        assert_eq!(zone.p_guaranteed, 0.0);
    }

    #[test]
    fn a_wall_before_a_face_hides_its_cells_and_no_other_face() {
        let b = building();
        let camera = paper_camera();
        let w = world();
        // 8 to 10 m south of the south face (y = 180), wider and taller than the building:
        // nearer than d_min = 17, so between the face and every region of every zone.
        let wall = Cuboid::new(
            Point::new(215.0, 170.0, 0.0),
            Point::new(295.0, 172.0, 80.0),
        )
        .unwrap();
        // The building is passed too: its own faces are not hidden by it.
        let solids = [wall, b];
        let builder = |faces| ZoneBuilder {
            object: &b,
            faces,
            camera: &camera,
            q: 0.9,
            envelope: &w,
            solids: &solids,
        };
        let spec = paper_table()[0];
        let walled = builder(&SIDES).zone(ZoneIndex(0), &spec).unwrap();
        assert!(!walled.meets_q);
        let hidden = builder(&SIDES)
            .hidden_cell(&spec)
            .expect("a south cell is hidden");
        assert_eq!(hidden.face, FaceDir::South);
        assert_eq!(hidden.blocker, 0, "the wall, not the building");
        assert_eq!(hidden.centre.y, 180.0);
        // Without the south face the zone is what it is without any solid.
        let others = [FaceDir::West, FaceDir::East, FaceDir::North];
        let open = ZoneBuilder {
            solids: &[],
            ..builder(&others)
        };
        assert_eq!(
            builder(&others).zone(ZoneIndex(0), &spec).unwrap(),
            open.zone(ZoneIndex(0), &spec).unwrap()
        );
        assert!(open.zone(ZoneIndex(0), &spec).unwrap().meets_q);
        assert_eq!(builder(&others).hidden_cell(&spec), None);
        // Every region kept sees its whole cell: checked on sampled segments.
        for c in &builder(&others).zone(ZoneIndex(0), &spec).unwrap().cubes {
            let r = c.interior.unwrap();
            let grid = FaceGrid::for_footprint(b.face(c.face), camera.footprint_side_m(22.0));
            let cell = grid.cell_rect(c.cell);
            for k in 0..64 {
                let f = |n: u32| f64::from((k * n) % 7) / 6.0;
                let p = r.min + (r.max - r.min).component_mul(&Point::new(f(1), f(3), f(5)));
                let q =
                    cell.min + (cell.max - cell.min).component_mul(&Point::new(f(5), f(2), f(3)));
                assert!(!wall.segment_intersects(&p, &q) && !b.segment_intersects(&p, &q));
            }
        }
    }

    #[test]
    fn zones_that_meet_q_follow_the_detection_model() {
        let b = building();
        let camera = paper_camera();
        let w = world();
        let builder = |q| ZoneBuilder {
            object: &b,
            faces: &SIDES,
            camera: &camera,
            q,
            envelope: &w,
            solids: &[],
        };
        let meets = |q| {
            builder(q)
                .zones(&paper_table())
                .unwrap()
                .iter()
                .map(|z| z.meets_q)
                .collect::<std::vec::Vec<_>>()
        };
        // p_d >= 0.9 needs d <= 24.5: only zone 1 reaches that close.
        assert_eq!(meets(0.9), [true, false, false]);
        // p_d >= 0.7 needs d <= 39.5: zones 1 and 2.
        assert_eq!(meets(0.7), [true, true, false]);
        // p_d >= 0.25 needs d <= 73.25: all three.
        assert_eq!(meets(0.25), [true, true, true]);
    }
}
