//! Scratch folders for tests and benches.
//!
//! Each test process keeps its files in one folder under the build's target directory,
//! `target/tmp/scratch/<binary>/<pid>/`, made the first time the process asks for it; the
//! folders of processes that are gone are removed then. So a run starts clean, the next
//! run of the same binary removes what the last one left, a child process of a test
//! binary does not touch its parent's files, and
//! nothing piles up in `/tmp` (before this, a run of the workspace's tests left about 800
//! folders there, never removed).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

/// This binary's scratch root, emptied on first use in the process.
fn root() -> &'static Path {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| {
        let exe = std::env::current_exe().expect("the test binary's own path");
        let name = exe
            .file_name()
            .expect("the test binary has a file name")
            .to_owned();
        // Tests and benches run from target/<profile>/deps/<name>-<hash>.
        let in_deps = exe.parent().and_then(Path::file_name) == Some("deps".as_ref());
        let base = match exe.ancestors().nth(3).filter(|_| in_deps) {
            Some(target) => target.join("tmp").join("scratch"),
            // A binary run from elsewhere: the system's temporary folder, still one per binary.
            None => std::env::temp_dir().join("tines-scratch"),
        };
        // One folder per process: a test binary that runs itself as a child (to test a
        // crash or a missing library) must not empty its parent's folder. Folders of
        // processes that are gone are removed, so nothing piles up across runs.
        let binary = base.join(name);
        if Path::new("/proc/self").exists() {
            for e in std::fs::read_dir(&binary).into_iter().flatten().flatten() {
                let gone = e
                    .file_name()
                    .to_str()
                    .and_then(|pid| pid.parse::<u32>().ok())
                    .is_some_and(|pid| !Path::new("/proc").join(pid.to_string()).exists());
                if gone {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
        let root = binary.join(std::process::id().to_string());
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(&root).expect("create the scratch root");
        root
    })
}

/// The folder `name` in this binary's scratch root, created if it is not there yet and
/// otherwise left as it is (several calls share it).
pub fn folder(name: &str) -> PathBuf {
    let d = root().join(name);
    std::fs::create_dir_all(&d).expect("create a scratch folder");
    d
}

/// The folder `name` in this binary's scratch root, empty.
pub fn fresh(name: &str) -> PathBuf {
    let d = root().join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create a scratch folder");
    d
}

/// A new empty folder `tag-N` in this binary's scratch root, N counting the calls.
pub fn unique(tag: &str) -> PathBuf {
    static CALLS: AtomicUsize = AtomicUsize::new(0);
    fresh(&format!("{tag}-{}", CALLS.fetch_add(1, Ordering::SeqCst)))
}

/// The path `name` in this binary's scratch root, removed if it was there and not created.
pub fn path(name: &str) -> PathBuf {
    let p = root().join(name);
    let _ = std::fs::remove_dir_all(&p);
    let _ = std::fs::remove_file(&p);
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folders_live_under_the_target_directory_not_tmp() {
        let d = fresh("where");
        let target = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target");
        let in_target = std::env::var_os("CARGO_TARGET_DIR")
            .map(PathBuf::from)
            .unwrap_or(target)
            .canonicalize()
            .unwrap();
        assert!(
            d.canonicalize().unwrap().starts_with(&in_target),
            "{d:?} not under {in_target:?}"
        );
    }

    #[test]
    fn fresh_empties_folder_keeps_unique_differs() {
        let a = folder("kept");
        std::fs::write(a.join("x"), "1").unwrap();
        assert!(folder("kept").join("x").exists());
        assert!(!fresh("kept").join("x").exists());
        assert_ne!(unique("u"), unique("u"));
        let p = path("gone");
        std::fs::write(&p, "1").unwrap();
        assert!(!path("gone").exists());
    }
}
