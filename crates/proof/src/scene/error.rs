//! The one error type of scene loading: which file, where in it, and what is wrong.

use std::fmt;
use std::path::{Path, PathBuf};

/// A scene or mesh file that cannot be used. Displayed on one line as
/// `FILE:PLACE: MESSAGE` (or `FILE: MESSAGE` when there is no finer place).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SceneError {
    pub path: PathBuf,
    /// Line (`line 12`, `line 12, column 5`), key (`[camera] fov_y_deg`) or element
    /// (`triangle 7`, `mesh 0 primitive 1`).
    pub place: Option<String>,
    pub message: String,
}

impl SceneError {
    pub fn new(path: impl AsRef<Path>, message: impl Into<String>) -> Self {
        SceneError {
            path: path.as_ref().to_path_buf(),
            place: None,
            message: message.into(),
        }
    }

    pub fn at(
        path: impl AsRef<Path>,
        place: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        SceneError {
            path: path.as_ref().to_path_buf(),
            place: Some(place.into()),
            message: message.into(),
        }
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // One line, always: multi-line messages from parsers are folded.
        let message = self
            .message
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        match &self.place {
            Some(place) => write!(f, "{}:{}: {}", self.path.display(), place, message),
            None => write!(f, "{}: {}", self.path.display(), message),
        }
    }
}

impl std::error::Error for SceneError {}
