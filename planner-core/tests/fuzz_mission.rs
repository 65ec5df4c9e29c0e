//! Fuzzing, on stable Rust, of the two ways a mission comes in from outside: the mission
//! file (TOML parser and validation, `Mission::from_toml_str`) and the upload (postcard
//! decoder and validation, `Mission::decode`). cargo-fuzz needs nightly; these are proptest
//! properties instead. Every input must give a mission or an error, never a panic, within
//! [`HANG_S`], and an error's text stays bounded.
//!
//! Inputs are raw bytes and mutations of every mission of the repository (bytes flipped,
//! runs cut out, tokens that reach the validation put in: NaN, infinities, huge and negative
//! numbers, face names, table headers). The number of inputs per target is proptest's
//! `PROPTEST_CASES` (256 by default: the short run of `.ci/run`); docs/results.md has the
//! long run's command and figures.

use cpu_time::ThreadTime;
use planner_core::limits::{MAX_MISSION_BYTES, MAX_PARSE_MESSAGE_CHARS};
use planner_core::mission::Mission;
use proptest::prelude::*;

/// More CPU time than this on one input is a hang, seconds (a valid mission's validation
/// takes milliseconds, the largest of the repository's 0.2 s). The thread's CPU time, not the
/// wall clock: a long run shares the machine, and at `nice` beside a build one input of the
/// dense block once took 2.03 s of wall time.
const HANG_S: f64 = 2.0;

/// The longest error text: a parse message is cut at [`MAX_PARSE_MESSAGE_CHARS`] characters
/// (then a note of what was cut), a validation error names a field and a reason.
const MAX_ERROR_CHARS: usize = MAX_PARSE_MESSAGE_CHARS + 200;

/// Every mission of the repository.
const SEEDS: [&str; 27] = [
    include_str!("../../missions/city-block.toml"),
    include_str!("../../missions/fleet-q09.toml"),
    include_str!("../../missions/fleet-two-objects.toml"),
    include_str!("../../missions/own-fleet-city-block.toml"),
    include_str!("../../missions/own-fleet-three-objects.toml"),
    include_str!("../../missions/own-compound-obstacle.toml"),
    include_str!("../../missions/own-dense-block.toml"),
    include_str!("../../missions/own-fenced-yard.toml"),
    include_str!("../../missions/own-l-block.toml"),
    include_str!("../../missions/own-light-quad.toml"),
    include_str!("../../missions/own-long-block.toml"),
    include_str!("../../missions/own-moving-start.toml"),
    include_str!("../../missions/own-partial-search.toml"),
    include_str!("../../missions/own-rooftop.toml"),
    include_str!("../../missions/own-small-house.toml"),
    include_str!("../../missions/own-tall-tower.toml"),
    include_str!("../../missions/own-three-objects.toml"),
    include_str!("../../missions/paper-face-above.toml"),
    include_str!("../../missions/paper-face-front.toml"),
    include_str!("../../missions/paper-face-side.toml"),
    include_str!("../../missions/paper-obstacle-around.toml"),
    include_str!("../../missions/paper-obstacle-over.toml"),
    include_str!("../../missions/paper-q07.toml"),
    include_str!("../../missions/paper-q09.toml"),
    include_str!("../../missions/paper-two-objects.toml"),
    include_str!("../../missions/paper-weights-energy.toml"),
    include_str!("../../missions/paper-weights-time.toml"),
];

/// Tokens that get past the parser and into the validation.
const TOKENS: [&str; 24] = [
    "nan",
    "-nan",
    "inf",
    "-inf",
    "0",
    "-1",
    "1e308",
    "-1e308",
    "5e-324",
    "18446744073709551616",
    "-9223372036854775808",
    "\"north\"",
    "\"top\"",
    "\"up\"",
    "[]",
    "[[objects]]",
    "[[obstacles]]",
    "[[obstacles.parts]]",
    "[flight_plan]",
    "[goal]",
    "window_steps = [0, 0]",
    "zone_count = 255",
    "=",
    "\"",
];

/// One change to a text or to bytes.
#[derive(Debug, Clone)]
enum Edit {
    /// Sets the byte at this fraction of the length.
    Byte(f64, u8),
    /// Cuts out this many bytes from there.
    Cut(f64, usize),
    /// Puts a token (an index into [`TOKENS`]) there.
    Token(f64, usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (0.0..1.0, any::<u8>()).prop_map(|(at, b)| Edit::Byte(at, b)),
        (0.0..1.0, 1..64usize).prop_map(|(at, n)| Edit::Cut(at, n)),
        (0.0..1.0, 0..TOKENS.len()).prop_map(|(at, t)| Edit::Token(at, t)),
    ]
}

/// `bytes` with `edits` applied in turn.
fn mutate(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let at = |f: f64| ((f * bytes.len() as f64) as usize).min(bytes.len());
        match *e {
            Edit::Byte(f, b) => {
                let i = at(f);
                if i < bytes.len() {
                    bytes[i] = b;
                }
            }
            Edit::Cut(f, n) => {
                let i = at(f);
                let end = (i + n).min(bytes.len());
                bytes.drain(i..end);
            }
            Edit::Token(f, t) => {
                let i = at(f);
                bytes.splice(i..i, TOKENS[t].bytes());
            }
        }
    }
    bytes
}

/// Raw bytes, or a mission of the repository mutated.
fn text_input() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        1 => proptest::collection::vec(any::<u8>(), 0..512),
        4 => (0..SEEDS.len(), proptest::collection::vec(edit(), 1..8))
            .prop_map(|(seed, edits)| mutate(SEEDS[seed].as_bytes().to_vec(), &edits)),
    ]
}

/// The upload of every mission of the repository.
fn encoded_seeds() -> Vec<Vec<u8>> {
    let mut buf = vec![0u8; MAX_MISSION_BYTES];
    SEEDS
        .iter()
        .map(|text| {
            let mission = Mission::from_toml_str(text).expect("the repository's missions load");
            mission.encode(&mut buf).expect("encodes").to_vec()
        })
        .collect()
}

/// Raw bytes, or an upload of the repository mutated.
fn upload_input() -> impl Strategy<Value = Vec<u8>> {
    let seeds = encoded_seeds();
    prop_oneof![
        1 => proptest::collection::vec(any::<u8>(), 0..512),
        4 => (0..seeds.len(), proptest::collection::vec(edit(), 1..8))
            .prop_map(move |(seed, edits)| mutate(seeds[seed].clone(), &edits)),
    ]
}

/// Fails the case when this thread has used more than [`HANG_S`] of CPU since `started`.
fn no_hang(started: ThreadTime, what: &str) -> Result<(), TestCaseError> {
    let took = started.elapsed().as_secs_f64();
    prop_assert!(took < HANG_S, "{what} took {took:.2} s of CPU");
    Ok(())
}

proptest! {
    /// A mission file gives a mission or a bounded error; an accepted one uploads and comes
    /// back the same.
    #[test]
    fn a_mission_file_gives_a_mission_or_a_bounded_error(bytes in text_input()) {
        let text = String::from_utf8_lossy(&bytes);
        let started = ThreadTime::now();
        match Mission::from_toml_str(&text) {
            Ok(mission) => {
                let mut buf = vec![0u8; MAX_MISSION_BYTES];
                let encoded = mission.encode(&mut buf).expect("an accepted mission encodes");
                let back = Mission::decode(encoded).expect("and decodes");
                prop_assert_eq!(back.spec(), mission.spec());
            }
            Err(e) => {
                let chars = e.to_string().chars().count();
                prop_assert!(chars <= MAX_ERROR_CHARS, "{chars} characters: {e}");
            }
        }
        no_hang(started, "the mission file")?;
    }

    /// An upload gives a mission or a bounded error.
    #[test]
    fn an_upload_gives_a_mission_or_a_bounded_error(bytes in upload_input()) {
        let started = ThreadTime::now();
        if let Err(e) = Mission::decode(&bytes) {
            let chars = e.to_string().chars().count();
            prop_assert!(chars <= MAX_ERROR_CHARS, "{chars} characters: {e}");
        }
        no_hang(started, "the upload")?;
    }
}
