//! The engine's benchmark shapes and their timing, shared by `tines bench engine` (which
//! runs them side by side with bonsai-bt driven directly and BehaviorTree.CPP, printing
//! ratios) and the criterion benches:
//! - a: a Sequence of 1000 leaves that return SUCCESS (1001 node-ticks per tick);
//! - b: a Parallel of 1000 leaves that stay RUNNING (1001 node-ticks per tick);
//! - c: a Sequence of 100 × Fallback(Inverter(condition that fails), action): the action
//!   is never reached, so 1 + 100 × 3 = 301 node-ticks per tick.

use std::hint::black_box;
use std::sync::Arc;
use std::time::{Duration, Instant};

use bonsai_bt::{Behavior, Event, Status as BStatus, BT};

use crate::{Node, NodeInit, NodeKind, NodeSpec, Registry, Status, TickCtx, Tree, TreeSource};

/// Leaves of shapes a and b.
pub const LEAVES: usize = 1000;
/// Fallback pairs of shape c.
pub const PAIRS: usize = 100;
/// The shapes, by name.
pub const SHAPES: [char; 3] = ['a', 'b', 'c'];

/// What a bonsai-direct leaf returns.
#[derive(Clone, Copy, Debug)]
pub enum Leaf {
    Succeed,
    Run,
    Fail,
}

/// Node-ticks per tree tick of `shape`.
pub fn node_ticks(shape: char) -> u64 {
    match shape {
        'a' | 'b' => LEAVES as u64 + 1,
        _ => 3 * PAIRS as u64 + 1,
    }
}

/// The shape as a bonsai behaviour with [`Leaf`] actions.
pub fn direct(shape: char) -> Behavior<Leaf> {
    match shape {
        'a' => Behavior::Sequence(vec![Behavior::Action(Leaf::Succeed); LEAVES]),
        'b' => Behavior::WhenAll(vec![Behavior::Action(Leaf::Run); LEAVES]),
        _ => {
            let pair = Behavior::Select(vec![
                Behavior::Invert(Box::new(Behavior::Action(Leaf::Fail))),
                Behavior::Action(Leaf::Succeed),
            ]);
            Behavior::Sequence(vec![pair; PAIRS])
        }
    }
}

/// The shape as a tree file whose leaves are the node types `succeed`, `running`, `fail`.
pub fn yaml(shape: char, succeed: &str, running: &str, fail: &str) -> String {
    let mut y = String::from("trees:\n  t:\n");
    match shape {
        'a' => {
            y.push_str("    Sequence:\n");
            (0..LEAVES).for_each(|_| y.push_str(&format!("      - {succeed}\n")));
        }
        'b' => {
            y.push_str("    Parallel:\n");
            (0..LEAVES).for_each(|_| y.push_str(&format!("      - {running}\n")));
        }
        _ => {
            y.push_str("    Sequence:\n");
            for _ in 0..PAIRS {
                y.push_str(&format!("      - Fallback:\n          - Inverter: {{{fail}: {{}}}}\n          - {succeed}\n"));
            }
        }
    }
    y
}

/// A Sequence of `n` AlwaysSuccess leaves (the memory figure's tree).
pub fn wide_yaml(n: usize) -> String {
    let mut y = String::with_capacity(n * 24 + 32);
    y.push_str("trees:\n  t:\n    Sequence:\n");
    (0..n).for_each(|_| y.push_str("      - AlwaysSuccess\n"));
    y
}

/// A leaf that stays RUNNING (shape b's leaves).
pub struct StayRunning;

impl Node for StayRunning {
    fn tick(&mut self, _: &mut TickCtx<'_>) -> Status {
        Status::Running
    }
}

/// The built-in registry plus [`StayRunning`].
pub fn registry() -> Registry {
    let mut r = Registry::with_builtins();
    r.register_leaf(
        NodeSpec::new("StayRunning", NodeKind::Action, "RUNNING forever", vec![]),
        Arc::new(|_: &NodeInit| Ok(Box::new(StayRunning) as Box<dyn Node>)),
        "bench",
    )
    .expect("StayRunning is not a built-in name");
    r
}

/// Compiles tree text (written to a temporary file: trees load from files).
pub fn compile(text: &str, registry: &Registry, name: &str) -> Result<Tree, String> {
    let dir = std::env::temp_dir().join(format!("tines-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let p = dir.join(format!("{name}.yaml"));
    std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))?;
    let r = TreeSource::read(&p).compile(registry);
    let _ = std::fs::remove_file(&p);
    let _ = std::fs::remove_dir(&dir);
    Ok(r.map_err(|e| e.to_string())?.tree)
}

/// Shape `shape` as an engine tree of built-in leaves.
pub fn engine_tree(shape: char) -> Result<Tree, String> {
    compile(
        &yaml(shape, "AlwaysSuccess", "StayRunning", "AlwaysFailure"),
        &registry(),
        &shape.to_string(),
    )
}

fn leaf_status(l: Leaf) -> BStatus {
    match l {
        Leaf::Succeed => BStatus::Success,
        Leaf::Run => BStatus::Running,
        Leaf::Fail => BStatus::Failure,
    }
}

/// Whether the preparation of a fresh tree after a finished run is timed: bonsai's
/// `reset_bt`, the engine's [`Tree::tidy`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reset {
    Untimed,
    Timed,
}

/// bonsai-bt driven directly: nanoseconds per node-tick over about `budget`.
pub fn time_direct(bt: &mut BT<Leaf, ()>, shape: char, reset: Reset, budget: Duration) -> f64 {
    let ev = Event::zero_dt_args();
    let mut timed = Duration::ZERO;
    let mut ticks = 0u64;
    let start = Instant::now();
    while start.elapsed() < budget {
        for _ in 0..16 {
            let mut t = Instant::now();
            if bt.is_finished() {
                bt.reset_bt();
                if reset == Reset::Untimed {
                    t = Instant::now();
                }
            }
            black_box(bt.tick(&ev, &mut |args, _| (leaf_status(*args.action), args.dt)));
            timed += t.elapsed();
            ticks += 1;
        }
    }
    timed.as_nanos() as f64 / (ticks * node_ticks(shape)) as f64
}

/// The engine: nanoseconds per node-tick over about `budget`.
pub fn time_engine(tree: &mut Tree, shape: char, reset: Reset, budget: Duration) -> f64 {
    let mut timed = Duration::ZERO;
    let mut ticks = 0u64;
    let start = Instant::now();
    while start.elapsed() < budget {
        for _ in 0..16 {
            ticks += 1;
            let t = Instant::now();
            black_box(tree.tick(Duration::from_millis(ticks)));
            match reset {
                Reset::Timed => {
                    tree.tidy();
                    timed += t.elapsed();
                }
                Reset::Untimed => {
                    timed += t.elapsed();
                    tree.tidy();
                }
            }
        }
    }
    timed.as_nanos() as f64 / (ticks * node_ticks(shape)) as f64
}

/// Shape `shape` as a bonsai tree driven directly.
pub fn direct_tree(shape: char) -> BT<Leaf, ()> {
    BT::new(direct(shape), ())
}

/// This process's peak resident set size in KiB (`VmHWM`), where /proc has it.
pub fn peak_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}
