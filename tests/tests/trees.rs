//! Every tree file shipped under `trees/` loads.

use std::path::Path;

use tines_engine::{Registry, TreeSource};

fn yaml_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            yaml_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "yaml" || x == "yml") {
            out.push(p);
        }
    }
}

#[test]
fn every_shipped_tree_loads() {
    let mut files = vec![];
    yaml_files(&tines_tests::workspace_root().join("trees"), &mut files);
    assert!(!files.is_empty());
    let registry = Registry::with_builtins();
    let mut failures = vec![];
    for f in &files {
        if let Err(e) = TreeSource::read(f).compile(&registry) {
            failures.push(e.to_string());
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
