//! The record of the search that outlives the onboard process (docs/design.md §10).
//!
//! A planner killed in flight and started again must not search the building again. What
//! was searched is what the flight controller acknowledged (a picture is taken only then,
//! [`crate::shutter`]), so each acknowledged picture is appended to a file, flushed to the
//! disk before the next state is read. A restarted onboard given the same mission reads the
//! file back: each object keeps the zone it was searched in and the cubes photographed are
//! not flown again ([`planner_core::route::Searched`]). A picture triggered and not yet
//! acknowledged when the process died is not in the file, so at most the cube the vehicle
//! was on is photographed again.
//!
//! The journal belongs to one run of the flight controller ([`VehicleState::run_id`], new
//! at each start of it): a flight controller on another run is a new vehicle start, and the
//! journal is not resumed from (docs/design.md §10). Each record also carries the picture's
//! number, which the flight controller counts on from its own count of pictures taken: a
//! flight controller that has taken fewer pictures than the journal records is on another
//! flight too, and its count is the source of truth.
//!
//! [`VehicleState::run_id`]: searchplan_link::contract::VehicleState::run_id
//!
//! The file is text, one record per line, for a responder to read:
//!
//! ```text
//! searchplan progress 2
//! mission 0a1b2c...            the mission as uploaded (postcard bytes, hex)
//! run 5c0ffee5c0ffee00         the flight controller's run (hex)
//! zones 0 2                    the zone of each object, in mission order
//! cube 0 0 south 3 1 7         object, zone, face, cell column and row, picture number
//! ```
//!
//! It belongs to one mission: a flight of another mission rewrites it (a new file beside it,
//! then renamed over it, so that a crash leaves either the old record or the new one). A
//! file that cannot be read (one of format 1, which had no run, included), or is of another
//! mission or run, resumes nothing; one that cannot be
//! written is logged once and the search goes on without a record.
//!
//! Appending a record does not allocate: the line is formatted straight into the file.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use planner_core::geometry::FaceDir;
use planner_core::limits::MAX_MISSION_BYTES;
use planner_core::mission::Mission;
use planner_core::route::{CubeId, Route, Searched};
use planner_core::zones::{CellIndex, ZoneIndex};

use crate::log::log;

/// The first line of a journal of this format.
const HEADER: &str = "searchplan progress 2";

/// What a journal records of its mission.
#[derive(Debug, Clone, Default, PartialEq)]
struct Record {
    /// The flight controller's run it was written under.
    run_id: u64,
    /// The zone of each object.
    zones: Vec<ZoneIndex>,
    /// The cubes photographed and the numbers of their pictures.
    cubes: Vec<(CubeId, u32)>,
}

/// The journal of one onboard process; a journal with no file records nothing.
#[derive(Debug)]
pub struct Journal {
    path: Option<PathBuf>,
    file: Option<File>,
    /// What [`Journal::resume`] read, for [`Journal::begin`] to carry over.
    resumed: Record,
    /// A write failed and was logged; later failures are not.
    failed: bool,
}

impl Journal {
    /// The journal kept at `path`; with `None`, a journal that records nothing.
    pub fn new(path: Option<PathBuf>) -> Self {
        Self {
            path,
            file: None,
            resumed: Record::default(),
            failed: false,
        }
    }

    /// Where it is kept.
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    /// What the journal says was searched of `mission` (as received, before the flight
    /// moves its start), with the flight controller on run `run_id` at `taken` pictures:
    /// empty when the file is missing, unreadable, of another mission, of another run of
    /// the flight controller (a new vehicle start), or records a picture the flight
    /// controller has not taken (another flight's). Kept for [`Journal::begin`].
    pub fn resume(&mut self, mission: &Mission, run_id: u64, taken: u32) -> Searched {
        self.resumed = self.read(mission, run_id, taken).unwrap_or_default();
        Searched {
            zones: self.resumed.zones.clone(),
            cubes: self.resumed.cubes.iter().map(|(c, _)| *c).collect(),
        }
    }

    fn read(&self, mission: &Mission, run_id: u64, taken: u32) -> Option<Record> {
        let path = self.path.as_ref()?;
        let text = std::fs::read_to_string(path).ok()?;
        let record = parse(&text, &encoded_hex(mission)?)
            .map_err(|line| {
                log!(
                    "progress journal {}: line {line} unreadable, resuming nothing",
                    path.display()
                );
            })
            .ok()?;
        if record == Record::default() {
            return None;
        }
        if record.run_id != run_id {
            log!(
                "progress journal {}: of flight controller run {:016x}, the flight controller is on run {run_id:016x}: a new vehicle start, resuming nothing",
                path.display(),
                record.run_id
            );
            return None;
        }
        let last = record.cubes.iter().map(|(_, n)| *n).max().unwrap_or(0);
        if last > taken {
            log!(
                "progress journal {}: records picture {last}, the flight controller has taken {taken}: another flight's, resuming nothing",
                path.display()
            );
            return None;
        }
        Some(record)
    }

    /// Starts the record of `mission`'s flight along `route` with the flight controller on
    /// run `run_id`: the file is rewritten with the mission, the run, the route's zones and
    /// the pictures resumed from that it starts with searched, and kept open for
    /// [`Journal::record`].
    pub fn begin(&mut self, mission: &Mission, route: &Route, run_id: u64) {
        self.file = None;
        let Some(path) = self.path.clone() else {
            return;
        };
        let result = (|| {
            let encoded = encoded_hex(mission).ok_or_else(|| {
                std::io::Error::other("the mission does not encode into an upload")
            })?;
            let fresh = path.with_extension("new");
            let mut w = BufWriter::new(File::create(&fresh)?);
            writeln!(w, "{HEADER}")?;
            writeln!(w, "mission {encoded}")?;
            writeln!(w, "run {run_id:016x}")?;
            write!(w, "zones")?;
            for z in &route.zones {
                write!(w, " {}", z.0)?;
            }
            writeln!(w)?;
            for t in &route.targets[..route.searched] {
                let cube = t.cube();
                if let Some((_, shot)) = self.resumed.cubes.iter().find(|(c, _)| *c == cube) {
                    write_cube(&mut w, &cube, *shot)?;
                }
            }
            w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
            std::fs::rename(&fresh, &path)?;
            OpenOptions::new().append(true).open(&path)
        })();
        match result {
            Ok(file) => self.file = Some(file),
            Err(e) => self.fail(&path, &e),
        }
    }

    /// The flight controller acknowledged picture `shot` of `cube`: appended and synced.
    pub fn record(&mut self, cube: &CubeId, shot: u32) {
        let Some(file) = &mut self.file else {
            return;
        };
        let result = write_cube(file, cube, shot).and_then(|()| file.sync_data());
        if let (Err(e), Some(path)) = (result, self.path.clone()) {
            self.file = None;
            self.fail(&path, &e);
        }
    }

    fn fail(&mut self, path: &Path, e: &std::io::Error) {
        if !self.failed {
            log!(
                "progress journal {}: {e}; a restarted onboard will search again what this one searched",
                path.display()
            );
        }
        self.failed = true;
    }
}

/// One `cube` line.
fn write_cube(w: &mut impl Write, c: &CubeId, shot: u32) -> std::io::Result<()> {
    writeln!(
        w,
        "cube {} {} {} {} {} {shot}",
        c.object,
        c.zone.0,
        c.face.name(),
        c.cell.u,
        c.cell.v
    )
}

/// The mission's upload bytes in hex; `None` when it does not encode (never for a mission
/// that validated).
fn encoded_hex(mission: &Mission) -> Option<String> {
    let mut buf = [0u8; MAX_MISSION_BYTES];
    let bytes = mission.encode(&mut buf).ok()?;
    Some(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// What a journal's `text` records of the mission encoded as `encoded`; empty when it is of
/// another mission; `Err(line)` (1-based) at the first line that does not read.
fn parse(text: &str, encoded: &str) -> Result<Record, usize> {
    // A last line without its newline was cut short by a crash while it was written.
    let complete = text.rfind('\n').map_or("", |end| &text[..=end]);
    let mut lines = complete.lines().enumerate().map(|(i, l)| (i + 1, l));
    match lines.next() {
        Some((_, HEADER)) => {}
        _ => return Err(1),
    }
    match lines.next() {
        Some((_, l)) if l.strip_prefix("mission ") == Some(encoded) => {}
        Some((_, l)) if l.starts_with("mission ") => return Ok(Record::default()),
        _ => return Err(2),
    }
    let run_id = match lines.next() {
        Some((n, l)) => l
            .strip_prefix("run ")
            .and_then(|hex| u64::from_str_radix(hex, 16).ok())
            .ok_or(n)?,
        None => return Err(3),
    };
    let mut record = Record {
        run_id,
        ..Record::default()
    };
    for (n, line) in lines {
        let mut words = line.split_ascii_whitespace();
        match words.next() {
            Some("zones") if record.zones.is_empty() => {
                for w in words {
                    record.zones.push(ZoneIndex(w.parse().map_err(|_| n)?));
                }
            }
            Some("cube") => {
                let (cube, shot) = parse_cube(&mut words).ok_or(n)?;
                if !record.cubes.iter().any(|(c, _)| *c == cube) {
                    record.cubes.push((cube, shot));
                }
            }
            None => {}
            Some(_) => return Err(n),
        }
    }
    Ok(record)
}

/// The words of a `cube` line after `cube`: the cube and its picture's number.
fn parse_cube<'a>(words: &mut impl Iterator<Item = &'a str>) -> Option<(CubeId, u32)> {
    let object = words.next()?.parse().ok()?;
    let zone = ZoneIndex(words.next()?.parse().ok()?);
    let face_name = words.next()?;
    let face = FaceDir::ALL.into_iter().find(|f| f.name() == face_name)?;
    let u = words.next()?.parse().ok()?;
    let v = words.next()?.parse().ok()?;
    let shot = words.next()?.parse().ok()?;
    let cube = CubeId {
        object,
        zone,
        face,
        cell: CellIndex { u, v },
    };
    words.next().is_none().then_some((cube, shot))
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner_core::route::plan_route;

    fn cube(object: usize, face: FaceDir, u: u8) -> CubeId {
        CubeId {
            object,
            zone: ZoneIndex(1),
            face,
            cell: CellIndex { u, v: 0 },
        }
    }

    #[test]
    fn a_journal_of_this_mission_reads_back_its_zones_and_cubes_once_each() {
        let text = format!(
            "{HEADER}\nmission abcd\nrun 00000000000000ff\nzones 1 0\ncube 0 1 south 3 0 1\ncube 1 1 top 2 0 2\ncube 0 1 south 3 0 3\n"
        );
        let r = parse(&text, "abcd").unwrap();
        assert_eq!(r.run_id, 255);
        assert_eq!(r.zones, [ZoneIndex(1), ZoneIndex(0)]);
        assert_eq!(
            r.cubes,
            [
                (cube(0, FaceDir::South, 3), 1),
                (cube(1, FaceDir::Top, 2), 2)
            ]
        );
    }

    #[test]
    fn a_journal_of_another_mission_resumes_nothing_and_a_bad_line_is_named() {
        let text = format!("{HEADER}\nmission ffff\nrun 1\nzones 0\ncube 0 0 west 0 0 1\n");
        assert_eq!(parse(&text, "abcd"), Ok(Record::default()));
        assert_eq!(parse("some other file\n", "abcd"), Err(1));
        // Format 1 had no run: which flight controller run it was of cannot be told.
        let v1 = "searchplan progress 1\nmission abcd\nzones 0\ncube 0 0 west 0 0 1\n";
        assert_eq!(parse(v1, "abcd"), Err(1));
        let bad = format!("{HEADER}\nmission abcd\nrun 1\nzones 0\ncube 0 0 sideways 0 0 1\n");
        assert_eq!(parse(&bad, "abcd"), Err(5));
        let long = format!("{HEADER}\nmission abcd\nrun 1\ncube 0 0 west 0 0 7 7\n");
        assert_eq!(parse(&long, "abcd"), Err(4));
        let no_run = format!("{HEADER}\nmission abcd\nzones 0\n");
        assert_eq!(parse(&no_run, "abcd"), Err(3));
    }

    #[test]
    fn a_last_line_cut_short_by_a_crash_is_left_out() {
        let text =
            format!("{HEADER}\nmission abcd\nrun 1\nzones 0\ncube 0 0 west 1 0 1\n\ncube 0 0 so");
        assert_eq!(parse(&text, "abcd").unwrap().cubes.len(), 1);
    }

    #[test]
    fn every_line_written_is_read_back() {
        for face in FaceDir::ALL {
            let c = CubeId {
                object: 3,
                zone: ZoneIndex(2),
                face,
                cell: CellIndex { u: 7, v: 250 },
            };
            let mut line = Vec::new();
            write_cube(&mut line, &c, u32::MAX).unwrap();
            let text = format!(
                "{HEADER}\nmission 00\nrun ffffffffffffffff\n{}",
                String::from_utf8(line).unwrap()
            );
            assert_eq!(parse(&text, "00").unwrap().cubes, [(c, u32::MAX)]);
        }
    }

    #[test]
    fn a_restarted_journal_resumes_the_pictures_the_flight_controller_took() {
        let missions = Path::new(env!("CARGO_MANIFEST_DIR")).join("../missions");
        let side = Mission::load(missions.join("paper-face-side.toml")).unwrap();
        let other = Mission::load(missions.join("paper-face-front.toml")).unwrap();
        let route = plan_route(&side).unwrap();
        let dir = std::env::temp_dir().join(format!("journal-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("progress");
        let mut first = Journal::new(Some(path.clone()));
        let run = 0x5c0f_fee5;
        assert_eq!(first.resume(&side, run, 0), Searched::default());
        first.begin(&side, &route, run);
        let (a, b) = (route.targets[0].cube(), route.targets[3].cube());
        first.record(&a, 4);
        first.record(&b, 5);
        drop(first);
        // The same mission with the flight controller of the same run at 5 pictures: both
        // resumed.
        let mut again = Journal::new(Some(path.clone()));
        let searched = again.resume(&side, run, 5);
        assert_eq!(searched.zones, route.zones);
        assert_eq!(searched.cubes, [a, b]);
        // Begun again on the resumed route, the record keeps both with their numbers.
        let resumed = planner_core::route::plan_route_priced(
            &side,
            planner_core::travel::TravelModel::new(&side.dynamics),
            &searched,
        )
        .unwrap();
        assert_eq!(resumed.searched, 2);
        again.begin(&side, &resumed, run);
        drop(again);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.ends_with(" 4\n") || text.ends_with(" 5\n"), "{text}");
        assert_eq!(
            Journal::new(Some(path.clone()))
                .resume(&side, run, 5)
                .cubes
                .len(),
            2
        );
        // A flight controller at 4 pictures is on another flight; one on another run is a
        // new vehicle start, however many pictures it has taken; another mission is not
        // this one's.
        assert_eq!(
            Journal::new(Some(path.clone())).resume(&side, run, 4),
            Searched::default()
        );
        assert_eq!(
            Journal::new(Some(path.clone())).resume(&side, run + 1, 9),
            Searched::default()
        );
        assert_eq!(
            Journal::new(Some(path.clone())).resume(&other, run, 9),
            Searched::default()
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
