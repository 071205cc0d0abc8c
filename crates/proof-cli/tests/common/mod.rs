//! What the command-line tests share: the built `proof` binary, and scratch directories.

// Each test file compiles its own copy of this module and uses only part of it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The `proof` binary this test run built.
pub fn proof() -> Command {
    Command::new(env!("CARGO_BIN_EXE_proof"))
}

/// A fresh directory under the system's temporary one, named after `name`, removed when
/// dropped.
pub struct Scratch(tempfile::TempDir);

impl Scratch {
    pub fn new(name: &str) -> Scratch {
        let dir = tempfile::Builder::new()
            .prefix(&format!("proof-{name}-"))
            .tempdir()
            .expect("a scratch directory");
        Scratch(dir)
    }

    pub fn dir(&self) -> &Path {
        self.0.path()
    }

    /// The path of `name` inside the directory.
    pub fn path(&self, name: &str) -> PathBuf {
        self.0.path().join(name)
    }
}
