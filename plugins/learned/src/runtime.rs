//! Finding and loading ONNX Runtime's shared library, once per process.
//!
//! The `ort` crate is built with `load-dynamic`: nothing is linked or downloaded at build
//! time, and the library is opened when the first node that needs it is created (when a
//! tree loads). Where it is looked for, in order:
//!
//! 1. `ORT_DYLIB_PATH`, if set and not empty: that file and nothing else;
//! 2. `.tines/onnxruntime/libonnxruntime.so*` in the current directory or any directory
//!    above it (as `tools/setup-onnxruntime` installs it at the repository root);
//! 3. the same under the directory of the running executable and every directory above
//!    it (so `target/debug/tines` finds the checkout's copy from anywhere);
//! 4. the same under the checkout this plugin was built from (its source path, fixed at
//!    build time), so a build with another `CARGO_TARGET_DIR` still finds it.
//!
//! A library that cannot be found or loaded is an `Err` with a message saying what was
//! tried and to run `tools/setup-onnxruntime`; never a panic.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use ort::environment::Environment;

/// The ONNX Runtime version `tools/setup-onnxruntime` installs and `ort` 2.0.0-rc.15 targets.
pub const ORT_VERSION: &str = "1.31.1";

/// Where the setup script puts the library, relative to the repository root.
pub const INSTALL_DIR: &str = ".tines/onnxruntime";

const SETUP_HINT: &str = "run `tools/setup-onnxruntime` from the tines checkout to install it, or set ORT_DYLIB_PATH to a libonnxruntime.so of version 1.31 or later";

/// The library in one `.tines/onnxruntime` folder: the exact version first, then the
/// unversioned name, then any other `libonnxruntime.so*` (highest name first).
fn library_in(dir: &Path) -> Option<PathBuf> {
    let exact = dir.join(format!("libonnxruntime.so.{ORT_VERSION}"));
    if exact.is_file() {
        return Some(exact);
    }
    let plain = dir.join("libonnxruntime.so");
    if plain.is_file() {
        return Some(plain);
    }
    let mut others: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_file()
                && p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("libonnxruntime.so") && !n.ends_with(".part"))
        })
        .collect();
    others.sort();
    others.pop()
}

/// Searches for the library: `env` is the value of `ORT_DYLIB_PATH` (if set), `starts`
/// the directories whose ancestors are searched for `.tines/onnxruntime`. Pure apart
/// from reading the file system, so it can be tested directly.
pub fn find_library(env: Option<OsString>, starts: &[PathBuf]) -> Result<PathBuf, String> {
    if let Some(v) = env.filter(|v| !v.is_empty()) {
        let p = PathBuf::from(v);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(format!("ONNX Runtime library not found: ORT_DYLIB_PATH is `{}`, which is not a file; {SETUP_HINT}", p.display()))
        };
    }
    let mut tried = Vec::new();
    for start in starts {
        for dir in start.ancestors() {
            let d = dir.join(INSTALL_DIR);
            if let Some(lib) = library_in(&d) {
                return Ok(lib);
            }
            if !tried.contains(&d) {
                tried.push(d);
            }
        }
    }
    let list: Vec<String> = tried.iter().map(|d| d.display().to_string()).collect();
    Err(format!(
        "ONNX Runtime library not found: ORT_DYLIB_PATH is not set and no {INSTALL_DIR}/libonnxruntime.so* was found above the current directory or the executable (looked in: {}); {SETUP_HINT}",
        if list.is_empty() { "nowhere".to_string() } else { list.join(", ") }
    ))
}

/// The directories [`find_library`] searches from in this process.
pub fn default_starts() -> Vec<PathBuf> {
    let mut v = Vec::new();
    if let Ok(cwd) = std::env::current_dir() {
        v.push(cwd);
    }
    if let Some(dir) = std::env::current_exe()
        .ok()
        .and_then(|e| e.canonicalize().ok())
        .and_then(|e| e.parent().map(Path::to_path_buf))
    {
        if !v.contains(&dir) {
            v.push(dir);
        }
    }
    let built_in = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    if built_in.is_dir() && !v.contains(&built_in) {
        v.push(built_in);
    }
    v
}

/// The process's ONNX Runtime environment (ONNX Runtime allows one per process), loading
/// the library on first use. A failure is not cached: a later tree load tries again, so
/// installing the library fixes a long-running host without a restart.
pub fn environment() -> Result<Environment, String> {
    static ENV: Mutex<Option<Environment>> = Mutex::new(None);
    let mut slot = ENV.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(env) = slot.as_ref() {
        return Ok(env.clone());
    }
    let path = find_library(std::env::var_os("ORT_DYLIB_PATH"), &default_starts())?;
    let builder = ort::init_from(&path).map_err(|e| {
        format!(
            "cannot load ONNX Runtime from {}: {e}; {SETUP_HINT}",
            path.display()
        )
    })?;
    let env = builder
        .with_name("tines")
        .with_telemetry(false)
        .build()
        .map_err(|e| {
            format!(
                "cannot create the ONNX Runtime environment (library {}): {e}",
                path.display()
            )
        })?;
    tracing::info!(library = %path.display(), "loaded ONNX Runtime");
    *slot = Some(env.clone());
    Ok(env)
}
