//! What the eval's integration tests share: the repository root and scratch folders.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// `name` under this test binary's scratch folder, removed if it was there (not created).
/// The folder is under target/ with a fixed name per test binary, so the next run replaces
/// it and nothing piles up in /tmp (an eval run leaves about 120 MB).
pub fn scratch(name: &str) -> PathBuf {
    tines_scratch::path(name)
}
