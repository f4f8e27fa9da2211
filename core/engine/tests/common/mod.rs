//! Test leaves and a loader for the engine's integration tests.

#![allow(dead_code)]

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tines_engine::{
    LoadError, Loaded, Node, NodeKind, NodeSpec, PortSpec, Registry, Status, TickCtx, Tree,
    TreeSource, Value, ValueType,
};

mod leaves;
use leaves::{id_of, leaf, register_async_and_emit, Events};

/// Counts of what the test leaves did, by id: `tick:ID`, `halt:ID`.
#[derive(Default)]
pub struct Log(Mutex<HashMap<String, usize>>);

impl Events for Log {
    fn event(&self, what: &str, id: &str) {
        self.bump(what, id);
    }
}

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
/// - `Async { id, ticks, result }`: RUNNING `ticks` times (forever when negative), then
///   `result` (default SUCCESS); counts ticks and halts.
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
        // `Count` and `KeepRunning` differ only in their default result.
        for (name, doc, result) in [
            ("Count", "counts ticks", "SUCCESS"),
            ("KeepRunning", "RUNNING forever", "RUNNING"),
        ] {
            let log = log.clone();
            leaf(
                &mut reg,
                NodeSpec::new(
                    name,
                    NodeKind::Action,
                    doc,
                    vec![
                        PortSpec::input("id", ValueType::String, "counter key"),
                        PortSpec::input("result", ValueType::String, "status")
                            .with_default(Value::string(result)),
                    ],
                ),
                move |init| {
                    Box::new(Count {
                        id: id_of(init),
                        log: log.clone(),
                    })
                },
            );
        }
        register_async_and_emit(&mut reg, &log);
        leaf(
            &mut reg,
            NodeSpec::new(
                "SetBool",
                NodeKind::Action,
                "writes true to out",
                vec![PortSpec::output("out", ValueType::Bool, "where")],
            ),
            |_| Box::new(SetBool),
        );
        leaf(
            &mut reg,
            NodeSpec::new(
                "Expect",
                NodeKind::Condition,
                "succeeds when value == got",
                vec![
                    PortSpec::input("value", ValueType::Int, "expected"),
                    PortSpec::input("got", ValueType::Int, "actual"),
                ],
            ),
            |_| Box::new(Expect),
        );
        leaf(
            &mut reg,
            NodeSpec::new(
                "Check",
                NodeKind::Condition,
                "succeeds when ok",
                vec![PortSpec::input("ok", ValueType::Bool, "the verdict")],
            ),
            |_| Box::new(Check),
        );
        leaf(
            &mut reg,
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
            |_| Box::new(CheckLevel),
        );
        Harness { reg, log }
    }

    /// [`Self::new`] with these enum names registered.
    pub fn with_enums(enums: &[(&str, i64)]) -> Self {
        let mut h = Self::new();
        for (name, value) in enums {
            h.reg.register_enum(name, *value).unwrap();
        }
        h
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

    /// Each case `(yaml, line, col, words)` is refused with a first diagnostic at that
    /// line and column of tree.yaml whose message contains `words`; lists every miss.
    pub fn assert_load_errors(&self, cases: &[(&str, u32, u32, &str)]) {
        let mut wrong = vec![];
        for &(yaml, line, col, words) in cases {
            let e = match self.try_load(yaml) {
                Ok(_) => panic!("loaded:\n{yaml}"),
                Err(e) => e,
            };
            let d = &e.diagnostics[0];
            if !(d.line == line && d.col == col && d.message.contains(words)) {
                wrong.push(format!("{yaml}expected {line}:{col} `{words}`, got {d}"));
            }
            assert!(d.file.ends_with("tree.yaml"), "{d}");
        }
        assert!(wrong.is_empty(), "{}", wrong.join("\n\n"));
    }

    pub fn load(&self, yaml: &str) -> Run {
        match self.try_load(yaml) {
            Ok(l) => Run { tree: l.tree, n: 0 },
            Err(e) => panic!("tree did not load:\n{e}\n{yaml}"),
        }
    }
}
