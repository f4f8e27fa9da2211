//! What a script leaf costs per node-tick, beside a bonsai-bt leaf and the engine's
//! cheapest leaf, in one criterion run.
//!
//! Every variant is a Sequence of 1000 leaves ticked once per iteration (1001
//! node-ticks per tick):
//! - `bonsai_direct`: bonsai-bt with an action closure that adds 1 to a counter, the
//!   native equivalent of the script below;
//! - `engine_always_success`: the engine's built-in AlwaysSuccess;
//! - `script_increment`: `Script: { code: "n += 1" }`;
//! - `script_condition`: `ScriptCondition: { code: "n > 0 && limit >= 2.5" }`;
//! - `script_arith`: `Script: { code: "x := n * 2 + 1; y := x > 3 ? x / 2 : 0.0" }`.
//!
//! Run: `cargo bench -p tines-engine --bench script_leaf`

use std::time::{Duration, Instant};

use bonsai_bt::{Behavior, Event, Status as BStatus, BT};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use tines_engine::{Registry, Status, TreeSource, Value};

const N: usize = 1000;

fn engine_tree(name: &str, leaf: &str) -> tines_engine::Tree {
    let dir = std::env::temp_dir().join(format!("tines-bench-script-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("{name}.yaml"));
    let mut y = String::from(
        "trees:\n  t:\n    Sequence:\n      - Script: { code: \"n := 1; limit := 3.0; x := 0; y := 0.0\" }\n",
    );
    (1..N).for_each(|_| y.push_str(&format!("      - {leaf}\n")));
    std::fs::write(&p, y).unwrap();
    let mut tree = TreeSource::read(&p)
        .compile(&Registry::with_builtins())
        .unwrap_or_else(|e| panic!("{e}"))
        .tree;
    assert_eq!(tree.tick(Duration::ZERO), Status::Success);
    tree
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("script_leaf");
    g.measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1))
        .sample_size(20)
        .throughput(Throughput::Elements(N as u64 + 1));

    g.bench_function("bonsai_direct", |b| {
        let mut bt = BT::new(Behavior::Sequence(vec![Behavior::Action(()); N]), ());
        let ev = Event::zero_dt_args();
        let mut n = 0i64;
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                if bt.is_finished() {
                    bt.reset_bt();
                }
                let t = Instant::now();
                let r = bt.tick(&ev, &mut |args, _| {
                    n = std::hint::black_box(n) + 1;
                    (BStatus::Success, args.dt)
                });
                total += t.elapsed();
                std::hint::black_box(r);
            }
            total
        })
    });

    for (name, leaf) in [
        ("engine_always_success", "AlwaysSuccess"),
        ("script_increment", "Script: { code: \"n += 1\" }"),
        (
            "script_condition",
            "ScriptCondition: { code: \"n > 0 && limit >= 2.5\" }",
        ),
        (
            "script_arith",
            "Script: { code: \"x := n * 2 + 1; y := x > 3 ? x / 2 : 0.0\" }",
        ),
    ] {
        let mut tree = engine_tree(name, leaf);
        g.bench_function(name, |b| {
            let mut k = 0u64;
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    k += 1;
                    let t = Instant::now();
                    let r = tree.tick(Duration::from_millis(k));
                    total += t.elapsed();
                    std::hint::black_box(r);
                    tree.tidy();
                }
                total
            })
        });
        // The scripts really ran: the counter moved, and nothing failed.
        if name == "script_increment" {
            let n = tree.blackboard().get_by_name("n").cloned();
            assert!(matches!(n, Some(Value::Int(v)) if v >= N as i64), "{n:?}");
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
