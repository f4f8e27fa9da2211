//! Plugins found from any working directory: the tree, its plugin and the user in one
//! folder; a random file in a scanned folder; `--plugin-path` naming something that is
//! not a folder.

use std::path::{Path, PathBuf};
use std::process::Command;

/// A fresh folder holding a copy of the test plugin and a tree that names it.
fn folder(tag: &str) -> PathBuf {
    let d = tines_scratch::fresh(tag);
    let exe = PathBuf::from(env!("CARGO_BIN_EXE_tines"));
    let name = "libtines_test_plugin.so";
    let built = [
        exe.parent().unwrap().join(name),
        exe.parent().unwrap().join("deps").join(name),
    ]
    .into_iter()
    .find(|p| p.exists())
    .expect("the test plugin is built beside tines");
    std::fs::copy(built, d.join("libmine.so")).unwrap();
    std::fs::write(
        d.join("tree.yaml"),
        "plugins: [mine]\ntrees:\n  t:\n    Ping: {}\n",
    )
    .unwrap();
    d
}

fn run(dir: &Path, args: &[&str]) -> (i32, String) {
    // An empty TINES_PLUGIN_PATH and a working directory away from the build output, so
    // only the folder itself can provide the plugin.
    let o = Command::new(env!("CARGO_BIN_EXE_tines"))
        .args(args)
        .current_dir(dir)
        .env_remove("TINES_PLUGIN_PATH")
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        ),
    )
}

#[test]
fn tree_and_plugin_in_the_working_directory() {
    let d = folder("cwd");
    let (rc, out) = run(&d, &["run", "tree.yaml", "--plugin-path", "."]);
    assert_eq!(rc, 0, "{out}");
    assert!(out.contains("SUCCESS"), "{out}");
    // The tree's own folder is searched even with no flag.
    let (rc, out) = run(&d, &["run", "tree.yaml"]);
    assert_eq!(rc, 0, "{out}");
}

#[test]
fn not_found_lists_the_directories_searched() {
    let d = folder("notfound");
    std::fs::remove_file(d.join("libmine.so")).unwrap();
    let (rc, out) = run(&d, &["validate", "tree.yaml", "--plugin-path", "."]);
    assert_ne!(rc, 0);
    let shown = d.canonicalize().unwrap();
    assert!(
        out.contains("plugin `mine` not found")
            && out.contains(&format!("{} (tree or config file)", shown.display())),
        "{out}"
    );
    assert!(
        !out.contains(" in  ("),
        "no directory is shown empty: {out}"
    );
}

#[test]
fn a_random_file_in_a_scanned_folder_is_reported() {
    let d = folder("scan");
    std::fs::write(d.join("libjunk.so"), [0x42u8; 512]).unwrap();
    let (rc, out) = run(&d, &["plugins", "--plugin-path", "."]);
    assert_ne!(rc, 0, "a bad file makes the listing exit non-zero: {out}");
    assert!(
        out.contains("libjunk.so") && out.contains("ELF magic number"),
        "{out}"
    );
    assert!(
        out.contains("test-rust"),
        "the good plugin is still listed: {out}"
    );
}

#[test]
fn plugin_path_must_be_a_folder() {
    let d = folder("flag");
    let (rc, out) = run(&d, &["run", "tree.yaml", "--plugin-path", "nothere"]);
    assert_ne!(rc, 0);
    assert!(
        out.contains("--plugin-path nothere: no such directory"),
        "{out}"
    );
    let (rc, out) = run(&d, &["run", "tree.yaml", "--plugin-path", "tree.yaml"]);
    assert_ne!(rc, 0);
    assert!(out.contains("is a file, not a directory"), "{out}");
}
