//! Every tree file shipped under `trees/` loads, with the plugins it names, against the
//! configuration it is meant for.

use std::path::{Path, PathBuf};

use tines_engine::TreeSource;
use tines_host::{Session, SessionOptions};

fn yaml_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_shipped_tree_loads() {
    let root = tines_tests::workspace_root();
    let files = yaml_files(&root.join("trees"));
    assert!(!files.is_empty());
    let mut failures = vec![];
    for f in &files {
        let source = TreeSource::read(f);
        // Trees that drive the simulated world load against its config, as the README runs them.
        let needs_sim = source
            .plugins()
            .iter()
            .any(|(p, _)| p.name == "skills" || p.name == "sim");
        let opts = SessionOptions {
            config: needs_sim.then(|| root.join("config/sim.yaml")),
            plugin_path: vec![tines_tests::build_dir()],
            ..Default::default()
        };
        let session = match Session::open(&opts, Some(&source)) {
            Ok(s) => s,
            Err(e) => {
                failures.push(format!("{}: {e}", f.display()));
                continue;
            }
        };
        if let Err(e) = session.compile(source) {
            failures.push(e.to_string());
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_shared_subtree_file_is_included_by_a_shipped_tree() {
    let root = tines_tests::workspace_root();
    let tops: String = yaml_files(&root.join("trees"))
        .iter()
        .map(|f| std::fs::read_to_string(f).unwrap())
        .collect();
    let common = root.join("trees/common");
    if !common.exists() {
        return;
    }
    for f in yaml_files(&common) {
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        let included = tops.contains(&format!("common/{name}"))
            || yaml_files(&common)
                .iter()
                .any(|g| std::fs::read_to_string(g).unwrap().contains(&name) && *g != f);
        assert!(
            included,
            "trees/common/{name} is not included anywhere, so nothing checks it"
        );
    }
}
