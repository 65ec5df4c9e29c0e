//! Mission files: TOML written by hand.

use std::fmt;
use std::io::Read;
use std::path::Path;

use super::{Mission, MissionError, MissionSpec};
use crate::limits::{MAX_MISSION_FILE_BYTES, MAX_PARSE_MESSAGE_CHARS};

/// Why a mission file could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file could not be read.
    #[error("cannot read the mission file: {0}")]
    Io(#[source] std::io::Error),
    /// Longer than [`MAX_MISSION_FILE_BYTES`]: refused before it is parsed.
    #[error("the mission file is larger than {MAX_MISSION_FILE_BYTES} bytes: not a mission")]
    TooLarge,
    /// The file is not a mission: bad TOML, an unknown field or face name, a list longer than
    /// a capacity. The message names the field and the line; it is cut after
    /// [`MAX_PARSE_MESSAGE_CHARS`] characters.
    #[error("not a valid mission file: {}", Cut(&**.0))]
    Parse(#[source] Box<toml::de::Error>),
    /// The mission is well formed but refused.
    #[error("mission refused: {0}")]
    Invalid(#[source] MissionError),
}

/// A message cut after [`MAX_PARSE_MESSAGE_CHARS`] characters.
struct Cut<'a>(&'a toml::de::Error);

impl fmt::Display for Cut<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let text = self.0.to_string();
        match text.char_indices().nth(MAX_PARSE_MESSAGE_CHARS) {
            Some((end, _)) => write!(f, "{} [cut: {} more bytes]", &text[..end], text.len() - end),
            None => f.write_str(&text),
        }
    }
}

impl Mission {
    /// Parses and validates a mission from TOML text of at most [`MAX_MISSION_FILE_BYTES`].
    pub fn from_toml_str(text: &str) -> Result<Self, LoadError> {
        if text.len() > MAX_MISSION_FILE_BYTES {
            return Err(LoadError::TooLarge);
        }
        let spec: MissionSpec = toml::from_str(text).map_err(|e| LoadError::Parse(Box::new(e)))?;
        Mission::new(spec).map_err(LoadError::Invalid)
    }

    /// The mission as a mission file: [`Mission::from_toml_str`] of it gives it back (floats
    /// are written shortest-round-trip).
    pub fn to_toml_string(&self) -> Result<String, toml::ser::Error> {
        toml::to_string(self.spec())
    }

    /// Reads, parses and validates a mission file; one larger than
    /// [`MAX_MISSION_FILE_BYTES`] is refused after reading one byte more than that.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, LoadError> {
        let file = std::fs::File::open(path).map_err(LoadError::Io)?;
        let mut text = String::new();
        file.take(MAX_MISSION_FILE_BYTES as u64 + 1)
            .read_to_string(&mut text)
            .map_err(LoadError::Io)?;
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

    #[test]
    fn a_file_too_large_is_refused_unparsed_and_a_long_message_is_cut() {
        // One byte over the limit, in a file: refused whatever it holds.
        let path = std::env::temp_dir().join(format!("large-mission-{}.toml", std::process::id()));
        std::fs::write(&path, "#".repeat(MAX_MISSION_FILE_BYTES + 1)).unwrap();
        let e = Mission::load(&path).unwrap_err();
        std::fs::remove_file(&path).unwrap();
        assert!(matches!(e, LoadError::TooLarge), "{e}");
        // A name of 100,000 characters: toml quotes the line; the message stops at the limit.
        let text = format!("name = \"{}\" bogus", "x".repeat(100_000));
        let e = Mission::from_toml_str(&text).unwrap_err();
        let message = e.to_string();
        assert!(matches!(e, LoadError::Parse(_)));
        let head: String = message.chars().take(200).collect();
        assert!(message.contains("[cut: "), "{head}");
        assert!(message.chars().count() < MAX_PARSE_MESSAGE_CHARS + 100);
        assert!(e.source().unwrap().to_string().len() > 100_000);
    }
}
