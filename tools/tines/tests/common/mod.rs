//! Helpers the `tines` command's test files share.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The `tines` under test, run in the repository root.
#[allow(dead_code)] // Not every test file runs `tines` from the root.
pub fn tines() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tines"));
    c.current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("../.."));
    c
}

/// Where cargo put the plugins it built for these tests (`--plugin-path`).
#[allow(dead_code)] // Not every test file loads plugins.
pub fn plugin_dir() -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_tines"))
        .parent()
        .unwrap()
        .join("deps")
}

/// Runs `c`: (exit code, stdout, stderr).
#[allow(dead_code)] // Not every test file waits for a command's output.
pub fn out(c: &mut Command) -> (i32, String, String) {
    let o = c.output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Makes sure `tines-eval` (which runs `tines eval|collect|inspect`) is beside the `tines`
/// under test: `cargo test --workspace` builds it; `cargo test -p tines` does not (a
/// package's tests get only its own binaries), so when it is missing it is built here once
/// per test process, in the same target folder and profile. Only when missing: a `cargo
/// build -p tines-eval` resolves other features than the workspace's test build and would
/// rebuild shared plugin libraries (the sim's `.so` without its test nodes) under the
/// other tests' feet. After changing tools/eval, `cargo test --workspace` (or `cargo build
/// -p tines-eval`) refreshes it.
#[allow(dead_code)] // Not every test file runs an external command.
pub fn tines_eval_beside() {
    static BUILT: std::sync::OnceLock<()> = std::sync::OnceLock::new();
    BUILT.get_or_init(|| {
        let profile_dir = std::path::Path::new(env!("CARGO_BIN_EXE_tines"))
            .parent()
            .expect("the tines executable's folder");
        let exe = profile_dir.join(format!("tines-eval{}", std::env::consts::EXE_SUFFIX));
        if exe.is_file() {
            return;
        }
        let target_dir = profile_dir.parent().expect("the target folder");
        let mut c = Command::new(option_env!("CARGO").unwrap_or("cargo"));
        c.args([
            "build",
            "--quiet",
            "-p",
            "tines-eval",
            "--bin",
            "tines-eval",
        ])
        .arg("--target-dir")
        .arg(target_dir);
        match profile_dir.file_name().and_then(|n| n.to_str()) {
            Some("debug") | None => {}
            Some("release") => {
                c.arg("--release");
            }
            Some(other) => {
                c.args(["--profile", other]);
            }
        }
        let status = c.status().expect("cargo runs");
        assert!(status.success(), "cargo build -p tines-eval failed");
        assert!(exe.is_file(), "{} was not built", exe.display());
    });
}
