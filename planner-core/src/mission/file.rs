//! Mission files: TOML written by hand.

use std::path::Path;

use super::{Mission, MissionError, MissionSpec};

/// Why a mission file could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file could not be read.
    #[error("cannot read the mission file: {0}")]
    Io(#[source] std::io::Error),
    /// The file is not a mission: bad TOML, an unknown field or face name, a list longer than
    /// a capacity. The message names the field and the line.
    #[error("not a valid mission file: {0}")]
    Parse(#[source] Box<toml::de::Error>),
    /// The mission is well formed but refused.
    #[error("mission refused: {0}")]
    Invalid(#[source] MissionError),
}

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

#[cfg(test)]
mod tests {
    use std::error::Error;

    use super::*;

    #[test]
    fn the_cause_is_the_source() {
        let e = Mission::load("/nonexistent/mission.toml").unwrap_err();
        assert!(matches!(e, LoadError::Io(_)));
        assert!(e.source().is_some_and(|s| s.is::<std::io::Error>()));
        let e = Mission::from_toml_str("name = ").unwrap_err();
        assert!(matches!(e, LoadError::Parse(_)) && e.source().is_some());
    }
}
