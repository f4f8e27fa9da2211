//! The three benchmark shapes, shared by the engine benchmark (built-in leaves) and the
//! host's (plugin leaves), and their bonsai-bt-direct baseline:
//! - a: a Sequence of 1000 leaves that return SUCCESS (1001 node-ticks per tick);
//! - b: a Parallel of 1000 leaves that stay RUNNING (1001 node-ticks per tick);
//! - c: a Sequence of 100 × Fallback(Inverter(condition that fails), action): the action
//!   is never reached, so 1 + 100 × 3 = 301 node-ticks per tick.

use std::time::{Duration, Instant};

use bonsai_bt::{Behavior, Event, Status as BStatus, BT};
use criterion::measurement::WallTime;
use criterion::BenchmarkGroup;

pub const N: usize = 1000;
pub const PAIRS: usize = 100;

#[derive(Clone, Copy)]
enum Leaf {
    Succeed,
    Run,
    Fail,
}

/// Node-ticks per tree tick of `shape`.
pub fn node_ticks(shape: char) -> u64 {
    match shape {
        'a' | 'b' => N as u64 + 1,
        _ => 3 * PAIRS as u64 + 1,
    }
}

fn direct(shape: char) -> Behavior<Leaf> {
    match shape {
        'a' => Behavior::Sequence(vec![Behavior::Action(Leaf::Succeed); N]),
        'b' => Behavior::WhenAll(vec![Behavior::Action(Leaf::Run); N]),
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
            (0..N).for_each(|_| y.push_str(&format!("      - {succeed}\n")));
        }
        'b' => {
            y.push_str("    Parallel:\n");
            (0..N).for_each(|_| y.push_str(&format!("      - {running}\n")));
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

/// bonsai-bt driven directly with a trivial action closure. A finished tree is reset
/// outside the timed region, as in the reference figures.
pub fn bench_direct(g: &mut BenchmarkGroup<'_, WallTime>, shape: char) {
    let behavior = direct(shape);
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
}

/// An engine tree ticked once per iteration; its run loop's `tidy` (re-preparing a
/// restarted bonsai subtree) runs between ticks, outside the timed region.
pub fn bench_tree(
    g: &mut BenchmarkGroup<'_, WallTime>,
    name: String,
    tree: &mut tines_engine::Tree,
) {
    g.bench_function(name, |b| {
        let mut n = 0u64;
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                n += 1;
                let t = Instant::now();
                let r = tree.tick(Duration::from_millis(n));
                total += t.elapsed();
                std::hint::black_box(r);
                tree.tidy();
            }
            total
        })
    });
}
