//! External commands: `tines eval ...` runs `tines-eval eval ...`, found beside the
//! `tines` executable or else on `PATH` (as git and cargo find theirs). On Unix the
//! process is replaced (exec), so arguments, the exit status and signals (Ctrl-C,
//! SIGTERM, SIGHUP, Slurm's) reach the command itself with nothing in between.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// The commands other executables provide, and which executable.
pub const COMMANDS: &[(&str, &str)] = &[
    ("eval", "tines-eval"),
    ("collect", "tines-eval"),
    ("inspect", "tines-eval"),
];

/// The executable providing the command `argv` names, if it is an external one.
pub fn program_for(argv: &[String]) -> Option<&'static str> {
    let sub = argv.iter().find(|a| !a.starts_with('-'))?;
    COMMANDS
        .iter()
        .find(|(c, _)| c == sub)
        .map(|(_, program)| *program)
}

/// Where `program` is: beside the running executable, else the first on `PATH`.
pub fn find(program: &str) -> Option<PathBuf> {
    let file = format!("{program}{}", std::env::consts::EXE_SUFFIX);
    let beside = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(|d| d.join(&file)));
    let on_path: Vec<PathBuf> = std::env::var_os("PATH")
        .map(|p| std::env::split_paths(&p).map(|d| d.join(&file)).collect())
        .unwrap_or_default();
    beside.into_iter().chain(on_path).find(|p| is_executable(p))
}

fn is_executable(p: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        p.metadata()
            .map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
            .unwrap_or(false)
    }
    #[cfg(not(unix))]
    {
        p.is_file()
    }
}

/// Runs `program` with `argv` in place of this process; returns only on failure (or,
/// off Unix, with the child's exit status).
pub fn run(program: &str, argv: &[String]) -> Result<u8, String> {
    let sub = argv
        .iter()
        .find(|a| !a.starts_with('-'))
        .map(String::as_str)
        .unwrap_or(program);
    let exe = find(program).ok_or_else(|| {
        format!(
            "`tines {sub}` is run by the `{program}` executable, which is neither beside this \
             one ({}) nor on PATH; build it with `cargo build --release -p {program}`",
            std::env::current_exe()
                .map(|e| e.display().to_string())
                .unwrap_or_else(|_| "?".into())
        )
    })?;
    let mut cmd = std::process::Command::new(&exe);
    cmd.args(argv.iter().map(OsString::from));
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        let e = cmd.exec();
        Err(format!("cannot run {}: {e}", exe.display()))
    }
    #[cfg(not(unix))]
    {
        let status = cmd
            .status()
            .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
        Ok(status.code().map(|c| c.clamp(0, 255) as u8).unwrap_or(1))
    }
}
