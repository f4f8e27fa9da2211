//! Engine overhead per node-tick, against bonsai-bt driven directly.
//!
//! Three shapes, each ticked repeatedly:
//! - a: a Sequence of 1000 leaves that return SUCCESS (1001 node-ticks per tick);
//! - b: a Parallel of 1000 leaves that stay RUNNING (1001 node-ticks per tick);
//! - c: a Sequence of 100 × Fallback(Inverter(condition that fails), action): the
//!   action is never reached, so 1 + 100 × 3 = 301 node-ticks per tick.
//!
//! "direct" builds the same shape as a bonsai `Behavior` with a trivial action closure;
//! "engine" loads it from YAML and ticks it through the engine, with halting
//! bookkeeping and (disabled) tracing. Both leave the preparation of a fresh tree out of
//! the timed region: bonsai direct calls `reset_bt` between ticks, as in the reference
//! figures; the engine swaps in a ready fresh copy inside its tick (timed) and calls
//! `Tree::tidy` between ticks, as its run loop does.
//!
//! Run: `cargo bench -p tines-engine --bench node_tick`

use std::sync::Arc;
use std::time::{Duration, Instant};

use bonsai_bt::{Behavior, Event, Status as BStatus, BT};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use tines_engine::{Node, NodeInit, NodeKind, NodeSpec, Registry, Status, TickCtx, TreeSource};

const N: usize = 1000;
const PAIRS: usize = 100;

#[derive(Clone, Copy)]
enum Leaf {
    Succeed,
    Run,
    Fail,
}

fn direct(shape: char) -> (Behavior<Leaf>, u64) {
    match shape {
        'a' => (Behavior::Sequence(vec![Behavior::Action(Leaf::Succeed); N]), N as u64 + 1),
        'b' => (Behavior::WhenAll(vec![Behavior::Action(Leaf::Run); N]), N as u64 + 1),
        _ => {
            let pair = Behavior::Select(vec![Behavior::Invert(Box::new(Behavior::Action(Leaf::Fail))), Behavior::Action(Leaf::Succeed)]);
            (Behavior::Sequence(vec![pair; PAIRS]), 3 * PAIRS as u64 + 1)
        }
    }
}

fn yaml(shape: char) -> String {
    let mut y = String::from("trees:\n  t:\n");
    match shape {
        'a' => {
            y.push_str("    Sequence:\n");
            for _ in 0..N {
                y.push_str("      - AlwaysSuccess\n");
            }
        }
        'b' => {
            y.push_str("    Parallel:\n");
            for _ in 0..N {
                y.push_str("      - StayRunning\n");
            }
        }
        _ => {
            y.push_str("    Sequence:\n");
            for _ in 0..PAIRS {
                y.push_str("      - Fallback:\n          - Inverter: {AlwaysFailure: {}}\n          - AlwaysSuccess\n");
            }
        }
    }
    y
}

struct StayRunning;

impl Node for StayRunning {
    fn tick(&mut self, _: &mut TickCtx<'_>) -> Status {
        Status::Running
    }
}

fn engine_tree(shape: char) -> tines_engine::Tree {
    let dir = std::env::temp_dir().join(format!("tines-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("{shape}.yaml"));
    std::fs::write(&p, yaml(shape)).unwrap();
    let mut r = Registry::with_builtins();
    r.register_leaf(NodeSpec::new("StayRunning", NodeKind::Action, "RUNNING forever", vec![]), Arc::new(|_: &NodeInit| Ok(Box::new(StayRunning) as Box<dyn Node>)), "bench")
        .unwrap();
    TreeSource::read(&p).compile(&r).unwrap_or_else(|e| panic!("{e}")).tree
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("node_tick");
    g.measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1)).sample_size(20);
    for shape in ['a', 'b', 'c'] {
        let (behavior, nodes) = direct(shape);
        g.throughput(Throughput::Elements(nodes));
        g.bench_function(format!("{shape}/bonsai_direct"), |b| {
            let mut bt = BT::new(behavior.clone(), ());
            let ev = Event::zero_dt_args();
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    if bt.is_finished() {
                        bt.reset_bt();
                    }
                    let t = Instant::now();
                    let r = bt.tick(&ev, &mut |args, _| {
                        let s = match *args.action {
                            Leaf::Succeed => BStatus::Success,
                            Leaf::Run => BStatus::Running,
                            Leaf::Fail => BStatus::Failure,
                        };
                        (s, args.dt)
                    });
                    total += t.elapsed();
                    std::hint::black_box(r);
                }
                total
            })
        });
        let mut tree = engine_tree(shape);
        g.bench_function(format!("{shape}/engine_yaml"), |b| {
            let mut n = 0u64;
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    n += 1;
                    let t = Instant::now();
                    let r = tree.tick(Duration::from_millis(n));
                    total += t.elapsed();
                    std::hint::black_box(r);
                    // The run loop tidies between ticks, outside the tick (see Tree::tidy).
                    tree.tidy();
                }
                total
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
