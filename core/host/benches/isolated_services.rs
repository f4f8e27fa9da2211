//! The cost of one call into a service that an isolated plugin provides: a tree of 100
//! `NeedsRobot` leaves (the test plugin, in process; each tick calls the Robot's `state`
//! once) against a `CrashyArm` robot (`tests/plugins/c/crashy_plugin.c` built as
//! `crashy-arm`) loaded in process, and the same plugin with `isolate: process`, where
//! every call is a round trip to its child through the host-side proxy.
//!
//! Run: `cargo bench -p tines-host --bench isolated_services`

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use tines_engine::TreeSource;
use tines_host::{Session, SessionOptions};

const LEAVES: usize = 100;

fn test_plugin() -> PathBuf {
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

fn arm_plugin(dir: &Path) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let out = dir.join("libcrashy_arm.so");
    let st = Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()))
        .args([
            "-std=c11",
            "-shared",
            "-fPIC",
            "-O2",
            "-DCRASHY_PROVIDER",
            "-I",
        ])
        .arg(tines_abi::HEADER_DIR)
        .arg(root.join("tests/plugins/c/crashy_plugin.c"))
        .arg("-o")
        .arg(&out)
        .status()
        .expect("a C compiler (cc) on PATH");
    assert!(st.success(), "crashy_plugin.c compiles");
    out
}

fn open(dir: &Path, arm: &str) -> Session {
    let cfg = dir.join("config.yaml");
    std::fs::write(
        &cfg,
        format!(
            "plugins: [{:?}, {arm}]\nservices:\n  arm: {{type: CrashyArm, config: {{x: 0.3}}}}\n",
            test_plugin().display().to_string()
        ),
    )
    .unwrap();
    Session::open(
        &SessionOptions {
            config: Some(cfg),
            ..Default::default()
        },
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("tines-service-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let arm = arm_plugin(&dir).display().to_string();
    let tree = dir.join("tree.yaml");
    let mut yaml = String::from("trees:\n  t:\n    Sequence:\n");
    for _ in 0..LEAVES {
        yaml.push_str("      - NeedsRobot: {robot: arm}\n");
    }
    std::fs::write(&tree, yaml).unwrap();
    let mut g = c.benchmark_group("isolated_services");
    g.measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1))
        .sample_size(10)
        .throughput(Throughput::Elements(LEAVES as u64));
    for (name, entry) in [
        ("robot_state/in_process", format!("{arm:?}")),
        (
            "robot_state/isolated",
            format!("{{name: {arm:?}, isolate: process}}"),
        ),
    ] {
        let sub = dir.join(name.replace('/', "-"));
        std::fs::create_dir_all(&sub).unwrap();
        let s = open(&sub, &entry);
        let mut t = s
            .compile(TreeSource::read(&tree))
            .unwrap_or_else(|e| panic!("{e}"))
            .tree;
        g.bench_function(name, |b| {
            b.iter(|| {
                let st = s.tick(&mut t, Duration::ZERO);
                assert_eq!(st, tines_engine::Status::Success);
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
