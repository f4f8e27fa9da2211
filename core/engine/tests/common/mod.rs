//! Test leaves and a loader for the engine's integration tests.

#![allow(dead_code)]

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tines_engine::{
    LoadError, Loaded, Node, NodeInit, NodeKind, NodeSpec, PortSpec, Registry, Status, TickCtx,
    Tree, TreeSource, Value, ValueType,
};

/// Counts of what the test leaves did, by id: `tick:ID`, `halt:ID`.
#[derive(Default)]
pub struct Log(Mutex<HashMap<String, usize>>);

impl Log {
    fn bump(&self, what: &str, id: &str) {
        *self
            .0
            .lock()
            .unwrap()
            .entry(format!("{what}:{id}"))
            .or_default() += 1;
    }

    fn get(&self, what: &str, id: &str) -> usize {
        self.0
            .lock()
            .unwrap()
            .get(&format!("{what}:{id}"))
            .copied()
            .unwrap_or(0)
    }
}

/// A registry with the built-ins and these test leaves:
/// - `Count { id, result }`: counts its ticks, returns `result` (default SUCCESS).
/// - `KeepRunning { id }`: RUNNING forever; counts ticks and halts.
/// - `Async { id, ticks }`: RUNNING `ticks` times, then SUCCESS; counts ticks and halts.
/// - `Emit { value, out }`: writes the float `value` to `out`.
/// - `SetBool { out }`: writes true to the bool `out`.
/// - `Expect { value, got }`: succeeds when the two ints are equal.
/// - `Check { ok }`: succeeds when the bool `ok` is true.
/// - `CheckLevel { percentage, device, low }`: BT.CPP's battery check: when `device` is
///   1 (BATT), writes `percentage < 25` to `low`.
pub struct Harness {
    pub reg: Registry,
    pub log: Arc<Log>,
}

pub struct Run {
    pub tree: Tree,
    n: u32,
}

impl Run {
    /// BehaviorTree.CPP's `tickOnce`: one root tick, repeated at once while a node asks
    /// for a wake-up; 10 ms of simulated time per call.
    pub fn tick(&mut self) -> Status {
        let now = Duration::from_millis(10) * self.n;
        self.n += 1;
        let mut s = self.tree.tick(now);
        let mut again = 0;
        while s == Status::Running && self.tree.wake_requested() {
            again += 1;
            assert!(again < 10_000, "wake-ups never stop");
            s = self.tree.tick(now);
        }
        s
    }

    /// Ticks until the tree is not RUNNING (at most 1000 ticks).
    pub fn run(&mut self) -> Status {
        for _ in 0..1000 {
            let s = self.tick();
            if s != Status::Running {
                return s;
            }
        }
        panic!("still RUNNING after 1000 ticks");
    }

    /// Like [`Self::run`], for trees that may end SKIPPED.
    pub fn run_any(&mut self) -> Status {
        self.run()
    }

    pub fn get(&self, name: &str) -> Option<Value> {
        self.tree.blackboard().get_by_name(name).cloned()
    }

    pub fn set(&mut self, name: &str, v: Value) {
        self.tree.blackboard_mut().set_by_name(name, v).unwrap();
    }
}

fn id_of(init: &NodeInit) -> String {
    init.literal(0)
        .and_then(|v| v.as_str())
        .unwrap_or_default()
        .to_string()
}

struct Count {
    id: String,
    log: Arc<Log>,
}

impl Node for Count {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        self.log.bump("tick", &self.id);
        match ctx.str(1).unwrap_or("SUCCESS") {
            "FAILURE" => Status::Failure,
            "RUNNING" => Status::Running,
            _ => Status::Success,
        }
    }
    fn halt(&mut self, _: &mut TickCtx<'_>) {
        self.log.bump("halt", &self.id);
    }
}

struct AsyncNode {
    id: String,
    log: Arc<Log>,
    done: i64,
}

impl Node for AsyncNode {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        self.log.bump("tick", &self.id);
        let ticks = ctx.int(1).unwrap_or(1);
        if ticks < 0 || self.done < ticks {
            self.done += 1;
            return Status::Running;
        }
        self.done = 0;
        Status::Success
    }
    fn halt(&mut self, _: &mut TickCtx<'_>) {
        self.done = 0;
        self.log.bump("halt", &self.id);
    }
}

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

struct SetBool;

impl Node for SetBool {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        match ctx.set(0, Value::Bool(true)) {
            Ok(()) => Status::Success,
            Err(e) => ctx.fail(e),
        }
    }
}

struct Expect;

impl Node for Expect {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        match (ctx.int(0), ctx.int(1)) {
            (Ok(a), Ok(b)) if a == b => Status::Success,
            (a, b) => ctx.fail(format!("expected {a:?}, got {b:?}")),
        }
    }
}

struct Check;

impl Node for Check {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        match ctx.bool(0) {
            Ok(true) => Status::Success,
            Ok(false) => Status::Failure,
            Err(e) => ctx.fail(e),
        }
    }
}

struct CheckLevel;

impl Node for CheckLevel {
    fn tick(&mut self, ctx: &mut TickCtx<'_>) -> Status {
        let (Ok(p), Ok(d)) = (ctx.f64(0), ctx.int(1)) else {
            return ctx.fail("inputs missing");
        };
        if d == 1 {
            if let Err(e) = ctx.set(2, Value::Bool(p < 25.0)) {
                return ctx.fail(e);
            }
        }
        Status::Success
    }
}

static DIRS: AtomicUsize = AtomicUsize::new(0);

impl Harness {
    pub fn new() -> Self {
        let log = Arc::new(Log::default());
        let mut reg = Registry::with_builtins();
        let id = || PortSpec::input("id", ValueType::String, "counter key");
        let counting = |log: &Arc<Log>| {
            let log = log.clone();
            Arc::new(move |init: &NodeInit| {
                Ok(Box::new(Count {
                    id: id_of(init),
                    log: log.clone(),
                }) as Box<dyn Node>)
            })
        };
        reg.register_leaf(
            NodeSpec::new(
                "Count",
                NodeKind::Action,
                "counts ticks",
                vec![
                    id(),
                    PortSpec::input("result", ValueType::String, "status")
                        .with_default(Value::string("SUCCESS")),
                ],
            ),
            counting(&log),
            "tests",
        )
        .unwrap();
        reg.register_leaf(
            NodeSpec::new(
                "KeepRunning",
                NodeKind::Action,
                "RUNNING forever",
                vec![
                    id(),
                    PortSpec::input("result", ValueType::String, "status")
                        .with_default(Value::string("RUNNING")),
                ],
            ),
            counting(&log),
            "tests",
        )
        .unwrap();
        let l = log.clone();
        reg.register_leaf(
            NodeSpec::new(
                "Async",
                NodeKind::Action,
                "RUNNING `ticks` times, then SUCCESS",
                vec![
                    id(),
                    PortSpec::input("ticks", ValueType::Int, "ticks RUNNING")
                        .with_default(Value::Int(1)),
                ],
            ),
            Arc::new(move |init: &NodeInit| {
                Ok(Box::new(AsyncNode {
                    id: id_of(init),
                    log: l.clone(),
                    done: 0,
                }) as Box<dyn Node>)
            }),
            "tests",
        )
        .unwrap();
        reg.register_leaf(
            NodeSpec::new(
                "Emit",
                NodeKind::Action,
                "writes value to out",
                vec![
                    PortSpec::input("value", ValueType::Float, "what"),
                    PortSpec::output("out", ValueType::Float, "where"),
                ],
            ),
            Arc::new(|_: &NodeInit| Ok(Box::new(Emit) as Box<dyn Node>)),
            "tests",
        )
        .unwrap();
        reg.register_leaf(
            NodeSpec::new(
                "SetBool",
                NodeKind::Action,
                "writes true to out",
                vec![PortSpec::output("out", ValueType::Bool, "where")],
            ),
            Arc::new(|_: &NodeInit| Ok(Box::new(SetBool) as Box<dyn Node>)),
            "tests",
        )
        .unwrap();
        reg.register_leaf(
            NodeSpec::new(
                "Expect",
                NodeKind::Condition,
                "succeeds when value == got",
                vec![
                    PortSpec::input("value", ValueType::Int, "expected"),
                    PortSpec::input("got", ValueType::Int, "actual"),
                ],
            ),
            Arc::new(|_: &NodeInit| Ok(Box::new(Expect) as Box<dyn Node>)),
            "tests",
        )
        .unwrap();
        reg.register_leaf(
            NodeSpec::new(
                "Check",
                NodeKind::Condition,
                "succeeds when ok",
                vec![PortSpec::input("ok", ValueType::Bool, "the verdict")],
            ),
            Arc::new(|_: &NodeInit| Ok(Box::new(Check) as Box<dyn Node>)),
            "tests",
        )
        .unwrap();
        reg.register_leaf(
            NodeSpec::new(
                "CheckLevel",
                NodeKind::Condition,
                "battery check",
                vec![
                    PortSpec::input("percentage", ValueType::Float, "charge"),
                    PortSpec::input("device", ValueType::Int, "device type"),
                    PortSpec::output("low", ValueType::Bool, "low battery"),
                ],
            ),
            Arc::new(|_: &NodeInit| Ok(Box::new(CheckLevel) as Box<dyn Node>)),
            "tests",
        )
        .unwrap();
        Harness { reg, log }
    }

    pub fn ticks(&self, id: &str) -> usize {
        self.log.get("tick", id)
    }

    pub fn halts(&self, id: &str) -> usize {
        self.log.get("halt", id)
    }

    pub fn try_load(&self, yaml: &str) -> Result<Loaded, LoadError> {
        let n = DIRS.fetch_add(1, Ordering::SeqCst);
        let dir: PathBuf =
            std::env::temp_dir().join(format!("tines-engine-test-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("tree.yaml");
        std::fs::write(&p, yaml).unwrap();
        let r = TreeSource::read(&p).compile(&self.reg);
        let _ = std::fs::remove_dir_all(&dir);
        r
    }

    pub fn load(&self, yaml: &str) -> Run {
        match self.try_load(yaml) {
            Ok(l) => Run { tree: l.tree, n: 0 },
            Err(e) => panic!("tree did not load:\n{e}\n{yaml}"),
        }
    }
}
