//! Fixed capacities of the planner.
//!
//! Every collection in planner-core is a `heapless` one sized by a constant here, so the
//! memory a mission needs is known at compile time. A mission that needs more than one of
//! these is refused with an error naming the limit; nothing is ever truncated.

/// Objects of interest in one mission: a city block with a few buildings searched among
/// many (docs/design.md §15). A compound object counts once per piece of its searched
/// surface ([`crate::surface`], docs/design.md §18).
pub const MAX_OBJECTS: usize = 16;
/// Obstacles in one mission (each a compound object of up to [`MAX_OBSTACLE_PARTS`] cuboids,
/// [`MAX_OBSTACLE_BOXES`] in all).
pub const MAX_OBSTACLES: usize = 64;
/// Cuboids that make one compound obstacle, or one compound object of interest.
pub const MAX_OBSTACLE_PARTS: usize = 4;
/// Cuboids of all the obstacles of one mission together, compound parts included.
pub const MAX_OBSTACLE_BOXES: usize = 64;
/// Cuboids of all the objects of interest of one mission together, the parts of compound
/// ones included (each of up to [`MAX_OBSTACLE_PARTS`]).
pub const MAX_OBJECT_BOXES: usize = 16;
/// Exposed rectangles of one face of one part of a compound object of interest
/// ([`crate::surface`]).
pub const MAX_FACE_RECTS: usize = 16;
/// Solid cuboids in one mission: every obstacle part and every part of an object of interest.
pub const MAX_SOLIDS: usize = MAX_OBSTACLE_BOXES + MAX_OBJECT_BOXES;
/// Vehicles of one fleet (docs/design.md §16).
pub const MAX_VEHICLES: usize = 8;
/// Cells a fleet's goal region is cut into, one per vehicle at least (docs/design.md §16).
pub const MAX_GOAL_CELLS: usize = 2 * MAX_VEHICLES;
/// Faces searched on one object (a cuboid has six).
pub const MAX_FACES: usize = 6;
/// Faces a partial search may leave out (`Mission::unsearchable`); one more refuses the
/// mission.
pub const MAX_LEFT_OUT: usize = 16;
/// Zones built around one object (the paper's evaluation uses three).
pub const MAX_ZONES: usize = 5;
/// Cuboids (face cells) in one zone, over all searched faces of its object.
pub const MAX_CUBES_PER_ZONE: usize = 96;
/// Steps of the whole mission horizon `T`.
pub const MAX_HORIZON_STEPS: usize = 1000;
/// Steps of one rolling-horizon window `N`.
pub const MAX_WINDOW_STEPS: usize = 30;
/// Most target slots a window is given (the next targets in visit order).
pub const MAX_WINDOW_TARGETS: usize = 16;
/// Bytes of a name in a mission file.
pub const MAX_NAME_BYTES: usize = 32;
/// Bytes of a mission file, checked before it is parsed: the files in `missions/` are 1 to
/// 3 kB of hand-written TOML; a 50 MB one took 30 s to parse into a 100 MB message.
pub const MAX_MISSION_FILE_BYTES: usize = 1 << 20;
/// Characters of a mission file's parse error as displayed (the error itself, its
/// `source()`, keeps the whole text).
pub const MAX_PARSE_MESSAGE_CHARS: usize = 2000;
/// Bytes of a postcard-encoded mission upload: a mission at every capacity above, with
/// names of [`MAX_NAME_BYTES`] and objects of [`MAX_OBSTACLE_PARTS`] parts, encodes into
/// 9.6 kB (`tests/mission_upload.rs`).
pub const MAX_MISSION_BYTES: usize = 16384;
