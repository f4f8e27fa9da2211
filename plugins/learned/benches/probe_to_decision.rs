//! Probe to decision, through the real host (libtines_learned.so) and `Classify`, with a
//! simulated 1 kHz force window in real time.
//!
//! Each classification starts at contact (t = 0, the window's first sample) and the
//! 26-sample window is in at t = 26 ms. Two ways to decide:
//!
//! - whole after the window: the image and the window are written at 26 ms, then
//!   `Classify` runs the whole model (inside the tick, as the shipped trees do);
//! - pipelined: the image is written at contact (Probe's `image_at: contact`) and a split
//!   `Classify` (`image_model`, `wait_s`) is ticked every millisecond of the window, so its
//!   image encoder runs on a worker during it; at 26 ms only the head is left
//!   (trees/hapticvis_w64.yaml).
//!
//! After 26 ms the tree is ticked as fast as it returns. Printed per case: the median and
//! p90 of the time from the window's end to the decision, and probe to decision
//! (26 ms + that) against the 26 + 5 ms. Cases interleave round by round, so a
//! loaded machine's noise falls on all alike; a case whose files are missing is skipped,
//! saying how to make them.
//!
//! `cargo bench -p tines-learned --bench probe_to_decision [-- --rounds N]`

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use tines_engine::value::{Tensor, Value};
use tines_engine::{Loaded, Status, TreeSource};
use tines_host::{Session, SessionOptions};

/// The force window: 26 samples at 1 kHz.
const WINDOW: Duration = Duration::from_millis(26);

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

struct Case {
    label: String,
    pipelined: bool,
    tree: Loaded,
    /// Window end → decision, ms.
    after: Vec<f64>,
    p_vertical: Vec<f64>,
}

fn compile(s: &Session, dir: &Path, name: &str, ports: &str) -> Loaded {
    let tree = dir.join(format!("{name}.yaml"));
    let yaml = format!(
        "trees:\n  main:\n    Classify: {{image: \"{{img}}\", haptic: \"{{force}}\", {ports}, p_vertical: \"{{pv}}\", primitive: \"{{prim}}\"}}\n"
    );
    std::fs::write(&tree, yaml).unwrap();
    s.compile(TreeSource::read(&tree))
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn sleep_until(t: Instant) {
    let now = Instant::now();
    if t > now {
        std::thread::sleep(t - now);
    }
}

/// One classification from contact; returns window end → decision, ms.
fn decide(s: &Session, c: &mut Case, image: &Arc<Tensor>, window: &Arc<Tensor>) -> f64 {
    let bb = c.tree.tree.blackboard_mut();
    for key in ["img", "force"] {
        let slot = bb.slot_by_name(key).unwrap();
        bb.clear(slot);
    }
    let contact = Instant::now();
    if c.pipelined {
        let bb = c.tree.tree.blackboard_mut();
        bb.set_by_name("img", Value::Tensor(image.clone())).unwrap();
        // One tick per force sample while the window fills.
        for k in 0..26u64 {
            let now = Duration::from_millis(k);
            sleep_until(contact + now);
            assert_eq!(
                s.tick(&mut c.tree.tree, now),
                Status::Running,
                "{}",
                c.label
            );
        }
    }
    let end = contact + WINDOW;
    sleep_until(end);
    let bb = c.tree.tree.blackboard_mut();
    if !c.pipelined {
        bb.set_by_name("img", Value::Tensor(image.clone())).unwrap();
    }
    bb.set_by_name("force", Value::Tensor(window.clone()))
        .unwrap();
    let mut now = WINDOW;
    let st = loop {
        let st = s.tick(&mut c.tree.tree, now);
        if st != Status::Running {
            break st;
        }
        std::thread::yield_now();
        now += Duration::from_micros(10);
    };
    let ms = end.elapsed().as_secs_f64() * 1e3;
    assert_eq!(st, Status::Success, "{}", c.label);
    ms
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() as f64 - 1.0) * p).round() as usize]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let rounds = args
        .iter()
        .position(|a| a == "--rounds")
        .and_then(|i| args.get(i + 1))
        .map(|v| v.parse::<usize>().expect("--rounds N"))
        .unwrap_or(40);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let s = Session::open(
        &SessionOptions {
            extra_plugins: vec![plugin()],
            ..Default::default()
        },
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("tines-p2d-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // (label, whole model, its split pair's directory and stem)
    let models = root.join("models");
    let local = root.join(".tines/models");
    // (label, whole model, threads); a split pair `<stem>_image.onnx`, `<stem>_head.onnx`
    // is looked for in models/, then in .tines/models.
    let families: [(&str, PathBuf, &[i64]); 3] = [
        (
            "width 16 (shipped), float32",
            models.join("hapticvisualnet.onnx"),
            &[1],
        ),
        (
            "width 64, float32",
            local.join("hapticvisualnet_w64.onnx"),
            &[1, 2],
        ),
        (
            "width 64, static int8 (pair shipped)",
            local.join("hapticvisualnet_w64_int8.onnx"),
            &[1, 2],
        ),
    ];
    let mut cases = Vec::new();
    for (label, whole, threads) in families {
        let stem = whole.file_stem().unwrap().to_string_lossy().to_string();
        let pair = |dir: &Path| {
            (
                dir.join(format!("{stem}_image.onnx")),
                dir.join(format!("{stem}_head.onnx")),
            )
        };
        let (image, head) = [models.as_path(), local.as_path()]
            .into_iter()
            .map(pair)
            .find(|(i, h)| i.is_file() && h.is_file())
            .unwrap_or_else(|| pair(&local));
        for &t in threads {
            if whole.is_file() {
                let name = format!("whole{}", cases.len());
                let ports = format!(
                    "model: {:?}, threads: {t}, inline_below_ms: 1000",
                    whole.display().to_string()
                );
                cases.push(Case {
                    label: format!("{label}, {t} thread(s), whole after the window"),
                    pipelined: false,
                    tree: compile(&s, &dir, &name, &ports),
                    after: Vec::new(),
                    p_vertical: Vec::new(),
                });
            } else {
                println!(
                    "skipped {label}: {} not found (tools/train/README.md, Full width)",
                    whole.display()
                );
            }
            if image.is_file() && head.is_file() {
                let name = format!("split{}", cases.len());
                let ports = format!(
                    "image_model: {:?}, model: {:?}, threads: {t}, wait_s: 1.0",
                    image.display().to_string(),
                    head.display().to_string()
                );
                cases.push(Case {
                    label: format!("{label}, {t} thread(s), pipelined"),
                    pipelined: true,
                    tree: compile(&s, &dir, &name, &ports),
                    after: Vec::new(),
                    p_vertical: Vec::new(),
                });
            } else {
                println!("skipped {label} pipelined: {} not found (python tools/train/split.py {} --out-dir .tines/models)", image.display(), whole.display());
            }
        }
    }
    let image = Arc::new(
        Tensor::u8(
            vec![200, 200, 3],
            (0..200 * 200 * 3).map(|i| (i * 7 % 251) as u8).collect(),
        )
        .unwrap(),
    );
    let window =
        Arc::new(Tensor::f32(vec![26], (0..26).map(|i| 0.2 * i as f32).collect()).unwrap());
    let warmup = 3;
    for round in 0..warmup + rounds {
        for c in cases.iter_mut() {
            let ms = decide(&s, c, &image, &window);
            if round >= warmup {
                c.after.push(ms);
                let pv = c
                    .tree
                    .tree
                    .blackboard()
                    .get_by_name("pv")
                    .and_then(|v| v.as_f64())
                    .unwrap();
                c.p_vertical.push(pv);
            }
        }
    }
    println!(
        "Probe to decision, batch 1, CPU ({} cores available), {rounds} interleaved rounds after {warmup} warm-up; 1 kHz window of 26 samples in real time",
        std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
    );
    println!("| case | window end → decision, median ms | p90 ms | probe to decision, median ms | p90 ms | 26 + 5 ms target |");
    println!("|---|---|---|---|---|---|");
    for c in cases.iter_mut() {
        c.after.sort_by(f64::total_cmp);
        let (med, p90) = (percentile(&c.after, 0.5), percentile(&c.after, 0.9));
        let w = WINDOW.as_secs_f64() * 1e3;
        let verdict = if med <= 5.0 {
            "met".to_string()
        } else {
            format!("missed by {:.1} ms", med - 5.0)
        };
        println!(
            "| {} | {med:.2} | {p90:.2} | {:.1} | {:.1} | {verdict} |",
            c.label,
            w + med,
            w + p90
        );
    }
    // The pipelined split decides as its whole model does (same input every round).
    for pair in cases.chunks(2) {
        if let [a, b] = pair {
            if !a.pipelined && b.pipelined {
                let d = (a.p_vertical[0] - b.p_vertical[0]).abs();
                println!(
                    "{}: p_vertical whole {:.6}, pipelined {:.6} (|difference| {d:.2e})",
                    a.label, a.p_vertical[0], b.p_vertical[0]
                );
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
