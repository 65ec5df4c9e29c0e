//! `host-sim zones`: per object and zone, what the zone construction of sec 5.2.1 built.

use planner_core::mission::Mission;

use crate::report::{unsearchable, unsearchable_summary, UnsearchableFace};
use planner_core::zones::Zone;
use serde::Serialize;

/// The zones of every object of a mission.
#[derive(Debug, Serialize)]
pub struct ZonesReport {
    /// The mission's name.
    pub mission: String,
    /// One entry per object of interest.
    pub objects: Vec<ObjectZones>,
    /// The faces a partial search left out, with why.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub unsearchable: Vec<UnsearchableFace>,
}

/// The zones around one object.
#[derive(Debug, Serialize)]
pub struct ObjectZones {
    /// The object's name.
    pub name: String,
    /// Its required detection probability `Q`.
    pub q: f64,
    /// Its searched faces.
    pub faces: Vec<&'static str>,
    /// One entry per zone, zone 1 first.
    pub zones: Vec<ZoneRow>,
}

/// One zone.
#[derive(Debug, Serialize)]
pub struct ZoneRow {
    /// 1-based zone number, as in the paper.
    pub zone: usize,
    /// Distance from the faces, metres.
    pub distance_m: f64,
    /// Depth `D`, metres.
    pub depth_m: f64,
    /// Largest cell side, metres.
    pub cell_m: f64,
    /// Number of cuboids (cells over all searched faces).
    pub cubes: usize,
    /// Detection probability guaranteed from every interior region.
    pub p_detect: f64,
    /// The table's nominal probability, if it gave one.
    pub p_nominal: Option<f64>,
    /// Shortest side of the smallest interior region, metres (0 without regions).
    pub region_min_side_m: f64,
    /// Whether the zone guarantees the object's `Q`.
    pub meets_q: bool,
}

impl ZonesReport {
    /// The report of `mission`.
    pub fn new(mission: &Mission) -> Self {
        Self {
            mission: mission.name().to_owned(),
            objects: mission
                .objects
                .iter()
                .map(|o| ObjectZones {
                    name: o.label().to_string(),
                    q: o.q,
                    faces: o.faces.iter().map(|f| f.name()).collect(),
                    zones: mission.zones(o).iter().map(ZoneRow::new).collect(),
                })
                .collect(),
            unsearchable: unsearchable(mission),
        }
    }

    /// A table a person reads.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        let _ = writeln!(out, "mission {}", self.mission);
        for o in &self.objects {
            let _ = writeln!(
                out,
                "object {} (Q = {}, faces {})",
                o.name,
                o.q,
                o.faces.join(", ")
            );
            let _ = writeln!(
                out,
                "  zone  distance_m  depth_m  cell_m  cubes  p_detect  p_nominal  region_m  meets_q"
            );
            for z in &o.zones {
                let nominal = z.p_nominal.map_or("-".to_owned(), |p| format!("{p:.2}"));
                let _ = writeln!(
                    out,
                    "  {:>4}  {:>10.1}  {:>7.1}  {:>6.1}  {:>5}  {:>8.3}  {:>9}  {:>8.2}  {}",
                    z.zone,
                    z.distance_m,
                    z.depth_m,
                    z.cell_m,
                    z.cubes,
                    z.p_detect,
                    nominal,
                    z.region_min_side_m,
                    if z.meets_q { "yes" } else { "no" }
                );
            }
        }
        out.push_str(&unsearchable_summary(&self.unsearchable));
        out
    }
}

impl ZoneRow {
    fn new(z: &Zone) -> Self {
        let region_min_side_m = z
            .cubes
            .iter()
            .map(|c| c.interior.map_or(0.0, |r| r.size().min()))
            .fold(f64::INFINITY, f64::min);
        Self {
            zone: usize::from(z.index.0) + 1,
            distance_m: z.spec.distance_m,
            depth_m: z.spec.depth_m,
            cell_m: z.cell_m,
            cubes: z.cubes.len(),
            p_detect: z.p_guaranteed,
            p_nominal: z.spec.p_nominal,
            region_min_side_m: if region_min_side_m.is_finite() {
                region_min_side_m
            } else {
                0.0
            },
            meets_q: z.meets_q,
        }
    }
}
