//! Engine overhead per node-tick, against bonsai-bt driven directly, on the three shapes
//! of `common/shapes.rs`.
//!
//! "direct" builds the shape as a bonsai `Behavior` with a trivial action closure;
//! "engine" loads it from YAML and ticks it through the engine, with halting
//! bookkeeping and (disabled) tracing. Both leave the preparation of a fresh tree out of
//! the timed region: bonsai direct calls `reset_bt` between ticks, as in the reference
//! figures; the engine swaps in a ready fresh copy inside its tick (timed) and calls
//! `Tree::tidy` between ticks, as its run loop does.
//!
//! Run: `cargo bench -p tines-engine --bench node_tick`

#[path = "common/shapes.rs"]
mod shapes;

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("node_tick");
    g.measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1))
        .sample_size(20);
    for shape in ['a', 'b', 'c'] {
        g.throughput(Throughput::Elements(shapes::node_ticks(shape)));
        shapes::bench_direct(&mut g, shape);
        let mut tree = tines_engine::bench::engine_tree(shape).unwrap_or_else(|e| panic!("{e}"));
        shapes::bench_tree(&mut g, format!("{shape}/engine_yaml"), &mut tree);
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
