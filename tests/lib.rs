//! Shared helpers for the workspace tests: scripted leaves whose results a test sets
//! between ticks, and a log of every tick and halt in the order they happened.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tines_engine::{
    LoadError, Loaded, Node, NodeInit, NodeKind, NodeSpec, PortSpec, Registry, Status, TickCtx,
    TreeSource, Value, ValueType,
};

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

/// `Leaf { id }`: returns whatever the script says for `id`.
struct Leaf {
    id: String,
    script: Arc<Script>,
}

impl Node for Leaf {
    fn tick(&mut self, _: &mut TickCtx<'_>) -> Status {
        self.script.record(format!("tick:{}", self.id));
        self.script.result(&self.id)
    }

    fn halt(&mut self, _: &mut TickCtx<'_>) {
        self.script.record(format!("halt:{}", self.id));
    }
}

/// `Async { id, ticks, result }`: RUNNING for `ticks` ticks, then `result`; starts over
/// when halted, as an asynchronous action does.
struct Async {
    id: String,
    script: Arc<Script>,
    done: i64,
}

impl Node for Async {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        self.script.record(format!("tick:{}", self.id));
        let ticks = ctx.int(1).unwrap_or(1);
        if self.done < ticks {
            self.done += 1;
            return Status::Running;
        }
        self.done = 0;
        if ctx.str(2).unwrap_or("SUCCESS") == "FAILURE" {
            Status::Failure
        } else {
            Status::Success
        }
    }

    fn halt(&mut self, _: &mut TickCtx<'_>) {
        self.done = 0;
        self.script.record(format!("halt:{}", self.id));
    }
}

/// `Probe { out }`: writes a float (as a perception node would).
struct Emit;

impl Node for Emit {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        let v = ctx.f64(0).unwrap_or(0.0);
        match ctx.set(1, Value::Float(v)) {
            Ok(()) => Status::Success,
            Err(e) => ctx.fail(e),
        }
    }
}

/// The built-ins plus the test leaves `Leaf`, `Cond` (a condition), `Async`, `Emit`.
pub fn registry(script: &Arc<Script>) -> Registry {
    let mut r = Registry::with_builtins();
    for (name, kind) in [("Leaf", NodeKind::Action), ("Cond", NodeKind::Condition)] {
        let s = script.clone();
        r.register_leaf(
            NodeSpec::new(
                name,
                kind,
                "scripted test leaf",
                vec![PortSpec::input("id", ValueType::String, "script key")],
            ),
            Arc::new(move |init: &NodeInit| {
                let id = init
                    .literal(0)
                    .and_then(|v| v.as_str())
                    .unwrap_or_default()
                    .to_string();
                Ok(Box::new(Leaf {
                    id,
                    script: s.clone(),
                }) as Box<dyn Node>)
            }),
            "tests",
        )
        .unwrap();
    }
    let s = script.clone();
    r.register_leaf(
        NodeSpec::new(
            "Async",
            NodeKind::Action,
            "RUNNING for `ticks` ticks, then `result`",
            vec![
                PortSpec::input("id", ValueType::String, "script key"),
                PortSpec::input("ticks", ValueType::Int, "ticks spent RUNNING")
                    .with_default(Value::Int(1)),
                PortSpec::input("result", ValueType::String, "final status")
                    .with_default(Value::string("SUCCESS")),
            ],
        ),
        Arc::new(move |init: &NodeInit| {
            let id = init
                .literal(0)
                .and_then(|v| v.as_str())
                .unwrap_or_default()
                .to_string();
            Ok(Box::new(Async {
                id,
                script: s.clone(),
                done: 0,
            }) as Box<dyn Node>)
        }),
        "tests",
    )
    .unwrap();
    r.register_leaf(
        NodeSpec::new(
            "Emit",
            NodeKind::Action,
            "writes `value` to `out`",
            vec![
                PortSpec::input("value", ValueType::Float, "what to write"),
                PortSpec::output("out", ValueType::Float, "where"),
            ],
        ),
        Arc::new(|_: &NodeInit| Ok(Box::new(Emit) as Box<dyn Node>)),
        "tests",
    )
    .unwrap();
    r
}

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A fresh directory under the target dir for one test's files.
pub fn scratch_dir(tag: &str) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::SeqCst);
    let d = std::env::temp_dir().join(format!("tines-test-{}-{tag}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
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

pub fn workspace_root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap()
}
