//! Helpers the `tines` command's test files share.

use std::process::Command;

/// Runs `c`: (exit code, stdout, stderr).
pub fn out(c: &mut Command) -> (i32, String, String) {
    let o = c.output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}
