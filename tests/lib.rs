//! Shared helpers for the workspace tests: scripted leaves whose results a test sets
//! between ticks, and a log of every tick and halt in the order they happened; scratch
//! files; the plugins cargo built and the C test plugins compiled here; host sessions on
//! a config text.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tines_engine::{
    LoadError, Loaded, Node, NodeKind, NodeSpec, PortSpec, Registry, Status, TickCtx, TreeSource,
    ValueType,
};
use tines_host::{Session, SessionOptions};

/// `Async` and `Emit`, the leaves the engine's own tests register too: one copy.
#[path = "../core/engine/tests/common/leaves.rs"]
mod leaves;
use leaves::Events;

/// What the scripted nodes do, and what they did.
#[derive(Default)]
pub struct Script {
    results: Mutex<HashMap<String, Status>>,
    log: Mutex<Vec<String>>,
}

impl Script {
    pub fn new() -> Arc<Self> {
        Arc::new(Script::default())
    }

    /// What node `id` returns from now on (default SUCCESS).
    pub fn set(&self, id: &str, s: Status) {
        self.results.lock().unwrap().insert(id.to_string(), s);
    }

    fn result(&self, id: &str) -> Status {
        *self
            .results
            .lock()
            .unwrap()
            .get(id)
            .unwrap_or(&Status::Success)
    }

    fn record(&self, event: String) {
        self.log.lock().unwrap().push(event);
    }

    /// Events since the last call, like `tick:A`, `halt:A`.
    pub fn take(&self) -> Vec<String> {
        std::mem::take(&mut *self.log.lock().unwrap())
    }

    pub fn count(&self, event: &str) -> usize {
        self.log
            .lock()
            .unwrap()
            .iter()
            .filter(|e| *e == event)
            .count()
    }
}

impl leaves::Events for Script {
    fn event(&self, what: &str, id: &str) {
        self.record(format!("{what}:{id}"));
    }
}

/// `Leaf { id }`: returns whatever the script says for `id`.
struct Leaf {
    id: String,
    script: Arc<Script>,
}

impl Node for Leaf {
    fn tick(&mut self, _: &mut TickCtx<'_>) -> Status {
        self.script.event("tick", &self.id);
        self.script.result(&self.id)
    }

    fn halt(&mut self, _: &mut TickCtx<'_>) {
        self.script.event("halt", &self.id);
    }
}

/// The built-ins plus the test leaves `Leaf`, `Cond` (a condition), `Async`, `Emit`.
pub fn registry(script: &Arc<Script>) -> Registry {
    let mut r = Registry::with_builtins();
    for (name, kind) in [("Leaf", NodeKind::Action), ("Cond", NodeKind::Condition)] {
        let s = script.clone();
        leaves::leaf(
            &mut r,
            NodeSpec::new(
                name,
                kind,
                "scripted test leaf",
                vec![PortSpec::input("id", ValueType::String, "script key")],
            ),
            move |init| {
                Box::new(Leaf {
                    id: leaves::id_of(init),
                    script: s.clone(),
                })
            },
        );
    }
    leaves::register_async_and_emit(&mut r, script);
    r
}

/// The faulty C plugin's broken-value modes (`Writer`'s `mode`) with the reason the host
/// refuses each, the same in process and isolated.
pub const BROKEN_VALUES: [(&str, &str); 4] = [
    ("utf8", "string is not UTF-8"),
    (
        "shape",
        "tensor shape [2, 3] holds 6 elements but 5 were given",
    ),
    ("aligned", "not aligned"),
    ("loop", "lists nested more than 64 deep"),
];

/// A fresh directory under the target dir for one test's files.
pub fn scratch_dir(tag: &str) -> PathBuf {
    tines_scratch::unique(tag)
}

/// Writes `files` (name, text) to a scratch directory; returns the path of the first.
pub fn write_files(tag: &str, files: &[(&str, &[u8])]) -> PathBuf {
    let d = scratch_dir(tag);
    for (name, text) in files {
        let p = d.join(name);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent).unwrap();
        }
        std::fs::write(p, text).unwrap();
    }
    d.join(files[0].0)
}

/// Loads YAML text with the test registry.
pub fn try_load(yaml: &str, script: &Arc<Script>) -> Result<Loaded, LoadError> {
    let p = write_files("tree", &[("tree.yaml", yaml.as_bytes())]);
    TreeSource::read(&p).compile(&registry(script))
}

pub fn load(yaml: &str, script: &Arc<Script>) -> Loaded {
    match try_load(yaml, script) {
        Ok(l) => l,
        Err(e) => panic!("tree did not load:\n{e}"),
    }
}

/// Ticks at 20 Hz of simulated time: tick n happens at n × 50 ms.
pub struct Ticker {
    pub loaded: Loaded,
    n: u32,
}

impl Ticker {
    pub fn new(yaml: &str, script: &Arc<Script>) -> Self {
        Ticker {
            loaded: load(yaml, script),
            n: 0,
        }
    }

    /// One tick exactly (BehaviorTree.CPP's `tickExactlyOnce`).
    pub fn tick(&mut self) -> Status {
        let now = Duration::from_millis(50) * self.n;
        self.n += 1;
        self.loaded.tree.tick(now)
    }

    /// One tick, repeated at once at the same time while a node asks for a wake-up
    /// (BehaviorTree.CPP's `tickOnce`).
    pub fn tick_once(&mut self) -> Status {
        let now = Duration::from_millis(50) * self.n;
        self.n += 1;
        self.loaded.tree.tick_once(now)
    }
}

/// Compiles the C plugin `tests/plugins/c/<source>` with `-D` switches into a scratch
/// directory as `file_name`. With `warnings_are_errors` false, a fault switch may leave
/// the part it replaces unused.
pub fn c_plugin(
    source: &str,
    defines: &[&str],
    file_name: &str,
    warnings_are_errors: bool,
) -> PathBuf {
    let out = scratch_dir("cplugin").join(file_name);
    let src = workspace_root().join("tests/plugins/c").join(source);
    let mut c = Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()));
    c.args(["-std=c11", "-Wall", "-Wextra", "-shared", "-fPIC", "-O1"])
        .arg("-I")
        .arg(tines_abi::HEADER_DIR);
    if warnings_are_errors {
        c.arg("-Werror");
    } else if !defines.is_empty() {
        c.args(["-Wno-unused-function", "-Wno-unused-const-variable"]);
    }
    for d in defines {
        c.arg(format!("-D{d}"));
    }
    let st = c
        .arg(&src)
        .arg("-o")
        .arg(&out)
        .status()
        .expect("a C compiler (cc) on PATH");
    assert!(st.success(), "{source} compiles with {defines:?}");
    out
}

/// The directory the test executable is in, where cargo puts the plugins it built too.
pub fn build_dir() -> PathBuf {
    std::env::current_exe()
        .unwrap()
        .parent()
        .unwrap()
        .to_path_buf()
}

/// `lib<stem>.so`, a plugin cargo built as a dependency of this crate, beside the test's
/// executable or one level up.
pub fn built_plugin(stem: &str) -> PathBuf {
    let deps = build_dir();
    let name = format!(
        "{}{stem}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    [deps.as_path(), deps.parent().unwrap()]
        .iter()
        .map(|d| d.join(&name))
        .find(|p| p.exists())
        .unwrap_or_else(|| panic!("{name} not found in or above {}", deps.display()))
}

/// A host session on the config text `config` (written to a scratch config.yaml).
pub fn open_config(config: &str) -> Result<Session, String> {
    let p = write_files("cfg", &[("config.yaml", config.as_bytes())]);
    Session::open(
        &SessionOptions {
            config: Some(p),
            ..Default::default()
        },
        None,
    )
    .map_err(|e| e.to_string())
}

/// The folder with the workspace's Cargo.lock, above the crate whose tests include this
/// file (core/host's tests include it too).
pub fn workspace_root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .find(|d| d.join("Cargo.lock").is_file())
        .expect("the workspace's Cargo.lock above this crate")
}

/// Ticks `l` every 50 ms of tree time, napping `nap` of wall time between ticks, at most
/// 10 times: a Timeout over the test plugin's `Slow` fires, so the tree fails and `Slow`
/// was halted once.
pub fn assert_timeout_halts_slow(s: &Session, l: &mut Loaded, nap: Duration) {
    let mut t = Duration::ZERO;
    let mut status = Status::Running;
    for _ in 0..10 {
        status = s.tick(&mut l.tree, t);
        if status != Status::Running {
            break;
        }
        t += Duration::from_millis(50);
        std::thread::sleep(nap);
    }
    assert_eq!(status, Status::Failure, "the Timeout fired");
    let slow = l
        .tree
        .node_stats()
        .find(|(_, ty, _)| *ty == "Slow")
        .unwrap()
        .2;
    assert_eq!(slow.halted, 1);
}
