//! Finding plugin files by name, and checking pinned hashes.
//!
//! The search path, in order: the directory of the tree (or config) file that names
//! the plugin, `--plugin-path` directories, `TINES_PLUGIN_PATH` (colon-separated), the
//! config file's `plugin_path`, and by default the workspace's own build output (next to
//! the running executable, and `target/{release,debug}` under the working directory).

use std::env::consts::{DLL_PREFIX, DLL_SUFFIX};
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

/// Where plugins are looked for, each directory with where it came from.
#[derive(Clone, Debug, Default)]
pub struct SearchPath {
    pub dirs: Vec<(PathBuf, String)>,
}

impl SearchPath {
    /// `--plugin-path` dirs, then `TINES_PLUGIN_PATH`, then config dirs, then defaults.
    pub fn new(flag_dirs: &[PathBuf], config_dirs: &[PathBuf]) -> Self {
        let mut s = SearchPath::default();
        for d in flag_dirs {
            s.push(d.clone(), "--plugin-path");
        }
        if let Some(env) = std::env::var_os("TINES_PLUGIN_PATH") {
            for d in std::env::split_paths(&env) {
                if !d.as_os_str().is_empty() {
                    s.push(d, "TINES_PLUGIN_PATH");
                }
            }
        }
        for d in config_dirs {
            s.push(d.clone(), "config plugin_path");
        }
        if let Ok(exe) = std::env::current_exe() {
            if let Some(dir) = exe.parent() {
                s.push(dir.to_path_buf(), "build output");
                // Test binaries live in target/<profile>/deps; plugins one level up.
                if dir.file_name().is_some_and(|n| n == "deps") {
                    if let Some(up) = dir.parent() {
                        s.push(up.to_path_buf(), "build output");
                    }
                }
            }
        }
        for profile in ["release", "debug"] {
            s.push(PathBuf::from("target").join(profile), "build output");
        }
        s
    }

    /// Refuses `--plugin-path` entries that name a missing folder or a file: a typo there
    /// would otherwise make the plugin "not found" with the real cause hidden.
    pub fn check_flag_dirs(flag_dirs: &[PathBuf]) -> Result<(), String> {
        for d in flag_dirs {
            match std::fs::metadata(d) {
                Ok(m) if m.is_dir() => {}
                Ok(_) => return Err(format!(
                    "--plugin-path {}: is a file, not a directory (name the folder that holds the plugin, or list the file under `plugins:`)",
                    d.display()
                )),
                Err(e) => return Err(format!("--plugin-path {}: {}", d.display(), io_reason(&e))),
            }
        }
        Ok(())
    }

    fn push(&mut self, d: PathBuf, why: &str) {
        // Absolute, so that a plugin found here is opened by a path with a `/` whatever
        // the working directory, and messages show where the search really went.
        let d = absolute(&d);
        if !self.dirs.iter().any(|(x, _)| *x == d) {
            self.dirs.push((d, why.to_string()));
        }
    }

    /// Resolves a plugin named in a file in directory `base`.
    pub fn resolve(&self, name: &str, base: &Path) -> Result<PathBuf, String> {
        let base = &absolute(base);
        if name.contains('/') || name.ends_with(DLL_SUFFIX) {
            let p = if Path::new(name).is_absolute() {
                PathBuf::from(name)
            } else {
                base.join(name)
            };
            return if p.is_file() {
                Ok(p)
            } else {
                Err(format!("plugin file {} not found", p.display()))
            };
        }
        let candidates = file_names(name);
        let dirs: Vec<(&Path, &str)> = std::iter::once((base.as_path(), "tree or config file"))
            .chain(self.dirs.iter().map(|(d, w)| (d.as_path(), w.as_str())))
            .collect();
        for (d, _) in &dirs {
            for c in &candidates {
                let p = d.join(c);
                if p.is_file() {
                    return Ok(p);
                }
            }
        }
        let looked: Vec<String> = dirs
            .iter()
            .map(|(d, w)| format!("{} ({w})", d.display()))
            .collect();
        Err(format!(
            "plugin `{name}` not found: looked for {} in {}",
            candidates.join(", "),
            looked.join(", ")
        ))
    }

    /// Every file in the search path that could be a plugin library.
    pub fn candidates(&self) -> Vec<PathBuf> {
        let mut out = Vec::new();
        for (d, _) in &self.dirs {
            let Ok(rd) = std::fs::read_dir(d) else {
                continue;
            };
            let mut files: Vec<PathBuf> = rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file() && p.to_string_lossy().ends_with(DLL_SUFFIX))
                .collect();
            files.sort();
            for f in files {
                let canon = f.canonicalize().unwrap_or(f.clone());
                if !out
                    .iter()
                    .any(|o: &PathBuf| o.canonicalize().unwrap_or(o.clone()) == canon)
                {
                    out.push(f);
                }
            }
        }
        out
    }
}

/// `d` made absolute against the working directory, with an empty path read as `.`
/// (the parent of a bare `tree.yaml` is the empty path).
pub fn absolute(d: &Path) -> PathBuf {
    let d = if d.as_os_str().is_empty() {
        Path::new(".")
    } else {
        d
    };
    let abs = std::path::absolute(d).unwrap_or_else(|_| d.to_path_buf());
    // Drop `.` components (`/work/dir/.` reads badly in messages).
    abs.components().collect()
}

/// The directory of `file`, for resolving what it names: `.` for a bare file name.
pub fn dir_of(file: &Path) -> PathBuf {
    absolute(file.parent().unwrap_or(Path::new(".")))
}

fn io_reason(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such directory".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => e.to_string(),
    }
}

/// File names a plugin called `name` may have: `libtines_NAME.so`, `libNAME.so`, `NAME.so`.
fn file_names(name: &str) -> Vec<String> {
    let u = name.replace('-', "_");
    let mut v = vec![
        format!("{DLL_PREFIX}tines_{u}{DLL_SUFFIX}"),
        format!("{DLL_PREFIX}{u}{DLL_SUFFIX}"),
        format!("{u}{DLL_SUFFIX}"),
    ];
    v.dedup();
    v
}

/// The file's sha256 as lowercase hex.
pub fn sha256_hex(path: &Path) -> Result<String, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    Ok(Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

/// Refuses `path` unless its sha256 is `want`.
pub fn check_pin(path: &Path, want: &str) -> Result<(), String> {
    let got = sha256_hex(path)?;
    if got.eq_ignore_ascii_case(want.trim()) {
        Ok(())
    } else {
        Err(format!(
            "{}: sha256 is {got}, but it is pinned to {want}; refusing to load it",
            path.display()
        ))
    }
}
