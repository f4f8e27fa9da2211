//! The criterion side of the benchmark shapes (defined in `tines_engine::bench`, which
//! `tines bench engine` also runs), shared by the engine benchmark (built-in leaves) and
//! the host's (plugin leaves), with their bonsai-bt-direct baseline.

use std::time::{Duration, Instant};

use bonsai_bt::{Event, Status as BStatus, BT};
use criterion::measurement::WallTime;
use criterion::BenchmarkGroup;
// Each bench that includes this module uses a different part of it.
#[allow(unused_imports)]
pub use tines_engine::bench::{direct, node_ticks, yaml, Leaf};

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
