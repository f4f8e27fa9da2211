//! Ticks a benchmark shape in a loop, for profiling with perf or callgrind.
use std::sync::Arc;
use std::time::{Duration, Instant};
use tines_engine::{Node, NodeInit, NodeKind, NodeSpec, Registry, Status, TickCtx};
struct StayRunning;
impl Node for StayRunning {
    fn tick(&mut self, _: &mut TickCtx<'_>) -> Status {
        Status::Running
    }
}
fn main() {
    let shape = std::env::args().nth(1).unwrap_or("a".into());
    let p = std::env::temp_dir().join("prof.yaml");
    let mut y = String::from("trees:\n  t:\n");
    match shape.as_str() {
        "a" => {
            y.push_str("    Sequence:\n");
            for _ in 0..1000 {
                y.push_str("      - AlwaysSuccess\n");
            }
        }
        "b" => {
            y.push_str("    Parallel:\n");
            for _ in 0..1000 {
                y.push_str("      - StayRunning\n");
            }
        }
        _ => {
            y.push_str("    Sequence:\n");
            for _ in 0..100 {
                y.push_str("      - Fallback:\n          - Inverter: {AlwaysFailure: {}}\n          - AlwaysSuccess\n");
            }
        }
    }
    std::fs::write(&p, y).unwrap();
    let mut r = Registry::with_builtins();
    r.register_leaf(
        NodeSpec::new("StayRunning", NodeKind::Action, "", vec![]),
        Arc::new(|_: &NodeInit| Ok(Box::new(StayRunning) as Box<dyn Node>)),
        "prof",
    )
    .unwrap();
    let mut t = tines_engine::load(&p, &r).unwrap().tree;
    let t0 = Instant::now();
    for i in 0..20000u64 {
        std::hint::black_box(t.tick(Duration::from_millis(i)));
        t.tidy();
    }
    eprintln!("{:?} per tick", t0.elapsed() / 20000);
}
