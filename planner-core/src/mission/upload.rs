//! Mission uploads: the specification as postcard bytes, validated again on arrival.

use super::{Mission, MissionError, MissionSpec};

/// Why an uploaded mission was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UploadError {
    /// The bytes are not a postcard-encoded mission (or it does not fit the buffer).
    #[error("not a mission upload: {0}")]
    Decode(#[source] postcard::Error),
    /// The mission decoded but is refused.
    #[error("mission refused: {0}")]
    Invalid(#[source] MissionError),
}

// By hand: postcard's error type has no `defmt::Format` for defmt 1.
#[cfg(feature = "defmt")]
impl defmt::Format for UploadError {
    fn format(&self, f: defmt::Formatter<'_>) {
        match self {
            UploadError::Decode(_) => defmt::write!(f, "not a mission upload (postcard)"),
            UploadError::Invalid(e) => defmt::write!(f, "mission refused: {}", e),
        }
    }
}

impl Mission {
    /// Encodes the mission's specification into `buf` as postcard bytes
    /// ([`crate::limits::MAX_MISSION_BYTES`] always suffice).
    pub fn encode<'b>(&self, buf: &'b mut [u8]) -> Result<&'b mut [u8], UploadError> {
        postcard::to_slice(self.spec(), buf).map_err(UploadError::Decode)
    }

    /// Decodes and validates an upload. Bytes are never trusted: the decoded specification
    /// goes through [`Mission::new`] like a file does.
    pub fn decode(bytes: &[u8]) -> Result<Self, UploadError> {
        let spec: MissionSpec = postcard::from_bytes(bytes).map_err(UploadError::Decode)?;
        Mission::new(spec).map_err(UploadError::Invalid)
    }
}
