//! Latency of `Classify`, batch 1, CPU, through the real host (libtines_learned.so):
//!
//! - the tiny test model (models/test/hapticvis_tiny.onnx), inside the tick;
//! - a full-size HapticVisualNet-shaped model (ResNet-18 + 3-layer LSTM, random weights)
//!   if `.tines/models/hapticvisualnet_full.onnx` exists: make it with
//!   `.tines/venv/bin/python tools/models/make_test_models.py --full`.
//!
//! `cargo bench -p tines-learned --bench classify` (ONNX Runtime from tools/setup-onnxruntime).
//! Prints, per case, the median and p95 of two times: `tick→result`, from the first tick of
//! a classification to the tick that returns SUCCESS (polling as fast as possible, so it
//! includes the worker thread's start where inference runs on one), and `latency_ms`, the
//! node's own output (preprocessing + ONNX Runtime run).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use tines_engine::value::{Tensor, Value};
use tines_engine::{Status, TreeSource};
use tines_host::{Session, SessionOptions};

fn plugin() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    let name = format!(
        "{}tines_learned{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    [deps, deps.parent().unwrap()]
        .iter()
        .map(|d| d.join(&name))
        .find(|p| p.exists())
        .unwrap_or_else(|| panic!("{name} not found next to {}", exe.display()))
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i]
}

fn case(s: &Session, label: &str, model: &Path, extra: &str, runs: usize) {
    let dir = std::env::temp_dir().join(format!("tines-learned-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let tree = dir.join("bench.yaml");
    let yaml = format!(
        "trees:\n  main:\n    Classify: {{image: \"{{img}}\", haptic: \"{{force}}\", model: {:?}{extra}, primitive: \"{{prim}}\", latency_ms: \"{{lat}}\"}}\n",
        model.display().to_string()
    );
    std::fs::write(&tree, yaml).unwrap();
    let t0 = Instant::now();
    let mut l = match s.compile(TreeSource::read(&tree)) {
        Ok(l) => l,
        Err(e) => panic!("{e}"),
    };
    let load_ms = t0.elapsed().as_secs_f64() * 1e3;
    let img: Vec<u8> = (0..200 * 200 * 3).map(|i| (i * 7 % 251) as u8).collect();
    let bb = l.tree.blackboard_mut();
    bb.set_by_name(
        "img",
        Value::Tensor(Arc::new(Tensor::u8(vec![200, 200, 3], img).unwrap())),
    )
    .unwrap();
    bb.set_by_name(
        "force",
        Value::Tensor(Arc::new(
            Tensor::f32(vec![26], (0..26).map(|i| i as f32 * 0.3).collect()).unwrap(),
        )),
    )
    .unwrap();
    let warmup = (runs / 10).max(3);
    let (mut wall, mut node, mut running_ticks) = (Vec::new(), Vec::new(), 0usize);
    for i in 0..warmup + runs {
        let start = Instant::now();
        let mut now = Duration::ZERO;
        let mut ticks = 0;
        let st = loop {
            let st = s.tick(&mut l.tree, now);
            ticks += 1;
            if st != Status::Running {
                break st;
            }
            std::thread::yield_now();
            now += Duration::from_micros(10);
        };
        let ms = start.elapsed().as_secs_f64() * 1e3;
        assert_eq!(st, Status::Success);
        if i >= warmup {
            wall.push(ms);
            node.push(
                l.tree
                    .blackboard()
                    .get_by_name("lat")
                    .and_then(|v| v.as_f64())
                    .unwrap(),
            );
            running_ticks += ticks - 1;
        }
    }
    wall.sort_by(f64::total_cmp);
    node.sort_by(f64::total_cmp);
    let mode = if running_ticks == 0 {
        "inside the tick"
    } else {
        "on a worker"
    };
    println!(
        "{label:<44} {mode:<16} tick→result median {:>8.3} ms  p95 {:>8.3} ms | latency_ms median {:>8.3}  p95 {:>8.3} | {runs} runs, load {load_ms:.0} ms",
        percentile(&wall, 0.5),
        percentile(&wall, 0.95),
        percentile(&node, 0.5),
        percentile(&node, 0.95),
    );
}

fn main() {
    // `cargo bench` passes `--bench`; a filter is not supported, every case runs.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let s = Session::open(
        &SessionOptions {
            extra_plugins: vec![plugin()],
            ..Default::default()
        },
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    println!(
        "Classify, batch 1, CPU ({} cores available)",
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    );
    let tiny = root.join("models/test/hapticvis_tiny.onnx");
    case(&s, "tiny (hapticvis_tiny.onnx), threads 1", &tiny, "", 2000);
    case(
        &s,
        "tiny, forced onto a worker (inline_below_ms 0)",
        &tiny,
        ", inline_below_ms: 0",
        1000,
    );
    let shipped = root.join("models/hapticvisualnet.onnx");
    case(
        &s,
        "shipped hapticvisualnet.onnx (width 16), threads 1, inline",
        &shipped,
        ", inline_below_ms: 1000",
        300,
    );
    let full = root.join(".tines/models/hapticvisualnet_full.onnx");
    if full.is_file() {
        case(&s, "full HapticVisualNet shape, threads 1", &full, "", 40);
        case(
            &s,
            "full HapticVisualNet shape, threads 2",
            &full,
            ", threads: 2",
            40,
        );
    } else {
        println!("full-size model: skipped, {} not found (make it with `.tines/venv/bin/python tools/models/make_test_models.py --full`)", full.display());
    }
}
