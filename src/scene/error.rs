//! The one error type of the scene stage.

use thiserror::Error;

/// What went wrong turning a scene file into a [`WorldSetup`](crate::sph::WorldSetup).
///
/// Every message starts with the file it is about (the `origin` given to
/// [`parse_str`](super::parse_str), or the path given to [`load`](super::load)) and names the
/// key at fault, e.g. `scene.toml: solid[2].radius_m = -0.1: expected a finite value > 0`.
#[derive(Debug, Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{file}: cannot read the scene file: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    /// TOML syntax, a missing or unknown key, or a value of the wrong type. `message` is the
    /// `toml` crate's, with line, column and the key's name (e.g. "unknown field `dxx`").
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    /// A value out of range, an inconsistent combination, or geometry that cannot be built
    /// (e.g. a fluid block outside every container). `key` is the path of the offending key
    /// (`solid[2].radius_m`, `fluid_block[0]`), `detail` the whole message after the file name.
    #[error("{file}: {detail}")]
    Invalid {
        file: String,
        key: String,
        detail: String,
    },
}

impl SceneError {
    /// The key at fault (`dx_m`, `solid[2].radius_m`), or None for I/O and parse errors.
    pub fn key(&self) -> Option<&str> {
        match self {
            SceneError::Invalid { key, .. } => Some(key),
            _ => None,
        }
    }
}

/// Builds [`SceneError::Invalid`] for one file (a small helper for the validation code).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Reporter<'a> {
    pub file: &'a str,
}

impl Reporter<'_> {
    /// `key = value: expected ...`
    pub fn value(&self, key: &str, value: impl std::fmt::Display, expected: &str) -> SceneError {
        SceneError::Invalid {
            file: self.file.to_string(),
            key: key.to_string(),
            detail: format!("{key} = {value}: expected {expected}"),
        }
    }
    /// A message that names `key` itself.
    pub fn other(&self, key: &str, detail: String) -> SceneError {
        SceneError::Invalid {
            file: self.file.to_string(),
            key: key.to_string(),
            detail,
        }
    }
}
