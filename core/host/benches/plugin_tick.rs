//! Node-ticks through a loaded plugin (the C ABI and the SDK's trampolines, panic guard
//! included), on the engine benchmark's three shapes, against bonsai-bt driven directly.
//!
//! Run: `cargo bench -p tines-host --bench plugin_tick`

use std::path::PathBuf;
use std::time::{Duration, Instant};

use bonsai_bt::{Behavior, Event, Status as BStatus, BT};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use tines_engine::TreeSource;
use tines_host::{Session, SessionOptions};

const N: usize = 1000;
const PAIRS: usize = 100;

fn plugin() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let name = format!("{}tines_test_plugin{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_SUFFIX);
    let dir = exe.parent().unwrap();
    [dir.join(&name), dir.parent().unwrap().join(&name)].into_iter().find(|p| p.exists()).expect("the test plugin is built")
}

fn yaml(shape: char) -> String {
    let mut y = String::from("trees:\n  t:\n");
    match shape {
        'a' => {
            y.push_str("    Sequence:\n");
            for _ in 0..N {
                y.push_str("      - PluginSuccess\n");
            }
        }
        'b' => {
            y.push_str("    Parallel:\n");
            for _ in 0..N {
                y.push_str("      - PluginRunning\n");
            }
        }
        _ => {
            y.push_str("    Sequence:\n");
            for _ in 0..PAIRS {
                y.push_str("      - Fallback:\n          - Inverter: {PluginFailure: {}}\n          - PluginSuccess\n");
            }
        }
    }
    y
}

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

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("tines-plugin-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("config.yaml");
    std::fs::write(&cfg, format!("plugins: [{:?}]\n", plugin().display().to_string())).unwrap();
    let session = Session::open(&SessionOptions { config: Some(cfg), ..Default::default() }, None).unwrap_or_else(|e| panic!("{e}"));
    let mut g = c.benchmark_group("plugin_tick");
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
        let p = dir.join(format!("{shape}.yaml"));
        std::fs::write(&p, yaml(shape)).unwrap();
        let mut tree = session.compile(TreeSource::read(&p)).unwrap_or_else(|e| panic!("{e}")).tree;
        g.bench_function(format!("{shape}/engine_plugin"), |b| {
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
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
