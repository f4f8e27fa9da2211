//! Node-ticks through a loaded plugin (the C ABI and the SDK's trampolines, panic guard
//! included), on the engine benchmark's three shapes, against bonsai-bt driven directly.
//!
//! The `plugin_tick_isolated` group runs the same plugin with `isolate: process` (every
//! node-tick a round trip to the child process) beside the same plugin in process, and a
//! 100,000-float tensor made and summed inside the isolated plugin against in process.
//!
//! Run: `cargo bench -p tines-host --bench plugin_tick`

#[path = "../../engine/benches/common/shapes.rs"]
mod shapes;

use std::path::PathBuf;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use tines_engine::TreeSource;
use tines_host::{Session, SessionOptions};

fn plugin() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let name = format!(
        "{}tines_test_plugin{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    let dir = exe.parent().unwrap();
    [dir.join(&name), dir.parent().unwrap().join(&name)]
        .into_iter()
        .find(|p| p.exists())
        .expect("the test plugin is built")
}

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("tines-plugin-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("config.yaml");
    std::fs::write(
        &cfg,
        format!("plugins: [{:?}]\n", plugin().display().to_string()),
    )
    .unwrap();
    let session = open(&cfg);
    let iso_cfg = dir.join("isolated.yaml");
    std::fs::write(
        &iso_cfg,
        format!(
            "plugins: [{{name: {:?}, isolate: process}}]\n",
            plugin().display().to_string()
        ),
    )
    .unwrap();
    let isolated = open(&iso_cfg);
    let mut g = c.benchmark_group("plugin_tick");
    g.measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1))
        .sample_size(20);
    for shape in ['a', 'b', 'c'] {
        g.throughput(Throughput::Elements(shapes::node_ticks(shape)));
        shapes::bench_direct(&mut g, shape);
        let p = dir.join(format!("{shape}.yaml"));
        std::fs::write(
            &p,
            shapes::yaml(shape, "PluginSuccess", "PluginRunning", "PluginFailure"),
        )
        .unwrap();
        let mut tree = session
            .compile(TreeSource::read(&p))
            .unwrap_or_else(|e| panic!("{e}"))
            .tree;
        shapes::bench_tree(&mut g, format!("{shape}/engine_plugin"), &mut tree);
    }
    g.finish();

    let mut g = c.benchmark_group("plugin_tick_isolated");
    g.measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1))
        .sample_size(10);
    for shape in ['a', 'b', 'c'] {
        g.throughput(Throughput::Elements(shapes::node_ticks(shape)));
        let p = dir.join(format!("{shape}.yaml"));
        for (name, s) in [("in_process", &session), ("isolated", &isolated)] {
            let mut tree = s
                .compile(TreeSource::read(&p))
                .unwrap_or_else(|e| panic!("{e}"))
                .tree;
            shapes::bench_tree(&mut g, format!("{shape}/{name}"), &mut tree);
        }
    }
    let p = dir.join("tensor.yaml");
    std::fs::write(
        &p,
        "trees:\n  t:\n    Sequence:\n      - MakeTensor: {n: 100000, fill: 1.0, tensor: \"{t}\"}\n      - TensorSum: {tensor: \"{t}\", sum: \"{s}\"}\n",
    )
    .unwrap();
    g.throughput(Throughput::Elements(1));
    for (name, s) in [("in_process", &session), ("isolated", &isolated)] {
        let mut tree = s
            .compile(TreeSource::read(&p))
            .unwrap_or_else(|e| panic!("{e}"))
            .tree;
        shapes::bench_tree(&mut g, format!("tensor_100k/{name}"), &mut tree);
    }
    g.finish();
}

fn open(cfg: &std::path::Path) -> Session {
    Session::open(
        &SessionOptions {
            config: Some(cfg.to_path_buf()),
            ..Default::default()
        },
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

criterion_group!(benches, bench);
criterion_main!(benches);
