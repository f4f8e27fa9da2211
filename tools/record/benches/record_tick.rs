//! What recording costs the tick: the engine benchmark's three shapes
//! (`core/engine/benches/common/shapes.rs`), ticked plain, with the run record written
//! to a file, with the record also fed to a live view's channel (drained by a
//! thread, as the view's pump does), and with the trace files (`--trace-json`,
//! `--trace-chrome`) derived from it on their writer thread. Per node-tick, in one
//! criterion run.
//!
//! Run: `cargo bench -p tines-record --bench record_tick`

#[path = "../../../core/engine/benches/common/shapes.rs"]
#[allow(dead_code)]
mod shapes;

use std::sync::Arc;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use tines_engine::{
    Loaded, Node, NodeInit, NodeKind, NodeSpec, Registry, Status, TickCtx, TreeSource,
};
use tines_record::{RecordOptions, Recorder};

struct StayRunning;

impl Node for StayRunning {
    fn tick(&mut self, _: &mut TickCtx<'_>) -> Status {
        Status::Running
    }
}

fn load(shape: char) -> Loaded {
    let dir = std::env::temp_dir().join(format!("tines-record-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("{shape}.yaml"));
    std::fs::write(
        &p,
        shapes::yaml(shape, "AlwaysSuccess", "StayRunning", "AlwaysFailure"),
    )
    .unwrap();
    let mut r = Registry::with_builtins();
    r.register_leaf(
        NodeSpec::new("StayRunning", NodeKind::Action, "RUNNING forever", vec![]),
        Arc::new(|_: &NodeInit| Ok(Box::new(StayRunning) as Box<dyn Node>)),
        "bench",
    )
    .unwrap();
    TreeSource::read(&p)
        .compile(&r)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("record_tick");
    g.measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1))
        .sample_size(20);
    let dir = std::env::temp_dir().join(format!("tines-record-bench-{}", std::process::id()));
    for shape in ['a', 'b', 'c'] {
        g.throughput(Throughput::Elements(shapes::node_ticks(shape)));
        for mode in ["plain", "recorded", "recorded+view", "recorded+traces"] {
            let mut loaded = load(shape);
            let mut keep = None;
            if mode != "plain" {
                let rec = Recorder::create(
                    Some(&dir.join(format!("{shape}.jsonl"))),
                    &loaded.tree,
                    &loaded.outline,
                    &RecordOptions::default(),
                )
                .unwrap();
                if mode == "recorded+traces" {
                    let files = tines_record::traces::TraceFiles::create(
                        Some(&dir.join(format!("{shape}.trace.jsonl"))),
                        Some(&dir.join(format!("{shape}.trace.json"))),
                    )
                    .unwrap();
                    rec.attach_traces(files);
                }
                if mode == "recorded+view" {
                    let (tx, rx) = crossbeam_channel::bounded::<Arc<str>>(4096);
                    rec.attach_view(tx);
                    std::thread::spawn(move || for _ in rx {});
                }
                loaded.tree.set_observer(Some(rec.observer()));
                keep = Some(rec);
            }
            let tree = &mut loaded.tree;
            g.bench_function(format!("{shape}/{mode}"), |b| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        let t = Instant::now();
                        std::hint::black_box(tree.tick(Duration::ZERO));
                        total += t.elapsed();
                        tree.tidy();
                    }
                    total
                })
            });
            drop(keep);
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
