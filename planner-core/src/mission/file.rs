//! Mission files: TOML written by hand.

use std::path::Path;

use super::{Mission, MissionError, MissionSpec};

/// Why a mission file could not be loaded.
#[derive(Debug)]
pub enum LoadError {
    /// The file could not be read.
    Io(std::io::Error),
    /// The file is not a mission: bad TOML, an unknown field or face name, a list longer than
    /// a capacity. The message names the field and the line.
    Parse(Box<toml::de::Error>),
    /// The mission is well formed but refused.
    Invalid(MissionError),
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoadError::Io(e) => write!(f, "cannot read the mission file: {e}"),
            LoadError::Parse(e) => write!(f, "not a valid mission file: {e}"),
            LoadError::Invalid(e) => write!(f, "mission refused: {e}"),
        }
    }
}

impl std::error::Error for LoadError {}

impl Mission {
    /// Parses and validates a mission from TOML text.
    pub fn from_toml_str(text: &str) -> Result<Self, LoadError> {
        let spec: MissionSpec = toml::from_str(text).map_err(|e| LoadError::Parse(Box::new(e)))?;
        Mission::new(spec).map_err(LoadError::Invalid)
    }

    /// The mission as a mission file: [`Mission::from_toml_str`] of it gives it back (floats
    /// are written shortest-round-trip).
    pub fn to_toml_string(&self) -> Result<String, toml::ser::Error> {
        toml::to_string(self.spec())
    }

    /// Reads, parses and validates a mission file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, LoadError> {
        let text = std::fs::read_to_string(path).map_err(LoadError::Io)?;
        Self::from_toml_str(&text)
    }
}
