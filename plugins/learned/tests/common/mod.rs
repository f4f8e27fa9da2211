//! What the learned plugin's integration tests share: the repository and its test models,
//! the built plugins, ONNX Runtime (required: a test FAILS without it, it never skips),
//! scratch directories, compiling and running a tree in a host session, and the
//! blackboard entries the nodes read and write.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use tines_engine::value::{Tensor, Value};
use tines_engine::{Loaded, Status, TreeSource};
use tines_host::{Session, SessionOptions};
use tines_learned::runtime;

pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// A model in models/test/, which the test-model scripts write.
pub fn test_model(name: &str) -> PathBuf {
    let p = repo_root().join("models/test").join(name);
    assert!(
        p.is_file(),
        "{} is missing: run .tines/venv/bin/python tools/models/make_test_models.py (the SPANet ones: tools/train/make_spanet_test_models.py)",
        p.display()
    );
    p
}

/// A path as a quoted YAML scalar.
pub fn quoted(p: &Path) -> String {
    format!("{:?}", p.display().to_string())
}

/// Fails the test (does not skip it) when ONNX Runtime is not installed.
pub fn require_runtime() {
    if let Err(e) = runtime::find_library(
        std::env::var_os("ORT_DYLIB_PATH"),
        &runtime::default_starts(),
    ) {
        panic!("ONNX Runtime is needed for this test and was not found; run `tools/setup-onnxruntime` first.\n{e}");
    }
}

fn lib_name(stem: &str) -> String {
    format!(
        "{}{stem}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    )
}

/// `lib<stem>.so`, built by cargo next to this test's executable or one level up.
pub fn plugin(stem: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    [deps, deps.parent().unwrap()]
        .iter()
        .map(|d| d.join(lib_name(stem)))
        .find(|p| p.exists())
        .unwrap_or_else(|| panic!("{} not found next to {} (tines-sim and tines-skills are dev-dependencies, so cargo builds them)", lib_name(stem), exe.display()))
}

/// A fresh, empty directory for one test's files.
pub fn scratch(tag: &str) -> PathBuf {
    tines_scratch::unique(tag)
}

/// A session with only libtines_learned.so loaded.
pub fn learned_session() -> Session {
    Session::open(
        &SessionOptions {
            extra_plugins: vec![plugin("tines_learned")],
            ..Default::default()
        },
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// Writes `yaml` to `dir`/tree.yaml and compiles it; the error as text.
pub fn compile_in(s: &Session, dir: &Path, yaml: &str) -> Result<Loaded, String> {
    let p = dir.join("tree.yaml");
    std::fs::write(&p, yaml).unwrap();
    s.compile(TreeSource::read(&p)).map_err(|e| e.to_string())
}

/// Ticks every 50 ms of tree time until the tree is no longer RUNNING; fails the test when
/// that takes more than `limit` of wall time.
pub fn run_within(s: &Session, l: &mut Loaded, limit: Duration) -> Status {
    let start = Instant::now();
    let mut now = Duration::ZERO;
    loop {
        let st = s.tick(&mut l.tree, now);
        if st != Status::Running {
            return st;
        }
        assert!(start.elapsed() < limit, "still RUNNING after {limit:?}");
        std::thread::sleep(Duration::from_millis(2));
        now += Duration::from_millis(50);
    }
}

pub fn set_tensor(l: &mut Loaded, key: &str, t: Tensor) {
    l.tree
        .blackboard_mut()
        .set_by_name(key, Value::Tensor(Arc::new(t)))
        .unwrap();
}

pub fn float(l: &Loaded, key: &str) -> f64 {
    l.tree
        .blackboard()
        .get_by_name(key)
        .and_then(|v| v.as_f64())
        .unwrap_or_else(|| panic!("`{key}` not written"))
}

pub fn string(l: &Loaded, key: &str) -> String {
    l.tree
        .blackboard()
        .get_by_name(key)
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| panic!("`{key}` not written"))
}

pub fn list(l: &Loaded, key: &str) -> Vec<f64> {
    match l.tree.blackboard().get_by_name(key) {
        Some(Value::List(v)) => v.iter().filter_map(|x| x.as_f64()).collect(),
        other => panic!("`{key}` is not a list of numbers: {other:?}"),
    }
}
