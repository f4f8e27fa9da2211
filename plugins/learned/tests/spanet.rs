//! `Spanet` loaded through the real host from libtines_learned.so: the contract is checked
//! when the tree loads (tiny models from tools/train/make_spanet_test_models.py in
//! models/test/, and models of the other nodes' contracts), and the shipped
//! models/spanet.onnx loads and scores the 6 primitives.
//!
//! Needs ONNX Runtime installed by `tools/setup-onnxruntime` (or ORT_DYLIB_PATH); without
//! it these tests FAIL, saying so.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use tines_engine::value::{Tensor, Value};
use tines_engine::{Loaded, Status, TreeSource};
use tines_host::{Session, SessionOptions};
use tines_learned::runtime;

const PRIMITIVES: [&str; 6] = tines_feeding::SPANET_PRIMITIVES;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn test_model(name: &str) -> PathBuf {
    let p = repo_root().join("models/test").join(name);
    assert!(
        p.is_file(),
        "{} is missing: run /work/venv-train/bin/python tools/train/make_spanet_test_models.py (or tools/models/make_test_models.py)",
        p.display()
    );
    p
}

fn require_runtime() {
    if let Err(e) = runtime::find_library(
        std::env::var_os("ORT_DYLIB_PATH"),
        &runtime::default_starts(),
    ) {
        panic!("ONNX Runtime is needed for this test and was not found; run `tools/setup-onnxruntime` first.\n{e}");
    }
}

fn plugin() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    let name = format!(
        "{}tines_learned{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    for d in [deps, deps.parent().unwrap()] {
        let p = d.join(&name);
        if p.exists() {
            return p;
        }
    }
    panic!("{name} not found next to {}", exe.display());
}

fn scratch(tag: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let d = std::env::temp_dir().join(format!(
        "tines-spanet-{}-{tag}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn session() -> Session {
    Session::open(
        &SessionOptions {
            extra_plugins: vec![plugin()],
            ..Default::default()
        },
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// A tree whose main tree is one `Spanet` on `model` with extra port text.
fn compile(s: &Session, model: &Path, extra: &str) -> Result<Loaded, String> {
    let dir = scratch("tree");
    let yaml = format!(
        "trees:\n  main:\n    Spanet: {{image: \"{{img}}\", model: {:?}, primitive: \"{{prim}}\", score: \"{{best}}\", scores: \"{{all}}\", latency_ms: \"{{lat}}\"{extra}}}\n",
        model.display().to_string()
    );
    let p = dir.join("tree.yaml");
    std::fs::write(&p, yaml).unwrap();
    s.compile(TreeSource::read(&p)).map_err(|e| e.to_string())
}

fn set_image(l: &mut Loaded, shape: Vec<usize>, rgb: [u8; 3]) {
    let n: usize = shape.iter().product::<usize>() / 3;
    let data: Vec<u8> = (0..n).flat_map(|_| rgb).collect();
    let t = Tensor::u8(shape, data).unwrap();
    l.tree
        .blackboard_mut()
        .set_by_name("img", Value::Tensor(Arc::new(t)))
        .unwrap();
}

fn run(s: &Session, l: &mut Loaded) -> Status {
    let start = Instant::now();
    let mut now = Duration::ZERO;
    loop {
        let st = s.tick(&mut l.tree, now);
        if st != Status::Running {
            return st;
        }
        assert!(start.elapsed() < Duration::from_secs(10), "still RUNNING");
        std::thread::sleep(Duration::from_millis(2));
        now += Duration::from_millis(50);
    }
}

/// (primitive, best score, the 6 scores).
fn outputs(l: &Loaded) -> (String, f64, Vec<f64>) {
    let bb = l.tree.blackboard();
    let prim = bb
        .get_by_name("prim")
        .and_then(|v| v.as_str().map(str::to_string))
        .expect("primitive written");
    let best = bb
        .get_by_name("best")
        .and_then(|v| v.as_f64())
        .expect("score written");
    let all = bb
        .get_by_name("all")
        .and_then(|v| {
            v.as_list()
                .map(|l| l.iter().filter_map(|x| x.as_f64()).collect())
        })
        .expect("scores written");
    (prim, best, all)
}

fn choose(s: &Session, l: &mut Loaded, rgb: [u8; 3]) -> (String, f64, Vec<f64>) {
    set_image(l, vec![144, 144, 3], rgb);
    assert_eq!(run(s, l), Status::Success);
    outputs(l)
}

#[test]
fn the_tiny_model_chooses_by_colour() {
    require_runtime();
    let s = session();
    let mut l = compile(&s, &test_model("spanet_tiny.onnx"), "").unwrap();
    let (p, best, all) = choose(&s, &mut l, [255, 0, 0]);
    assert_eq!(p, "tilted_angled_90");
    assert_eq!(all.len(), 6);
    assert!((best - all[5]).abs() < 1e-12 && best > 0.9, "{all:?}");
    assert_eq!(choose(&s, &mut l, [0, 255, 0]).0, "tilted_vertical_0");
    assert_eq!(choose(&s, &mut l, [0, 0, 255]).0, "vertical_90");
    // A tie: the first primitive wins.
    let (p, _, all) = choose(&s, &mut l, [0, 0, 0]);
    assert_eq!(p, "vertical_0");
    assert!(all.iter().all(|&v| (v - all[0]).abs() < 1e-9), "{all:?}");
    // On a worker thread too (inline_below_ms 0), with the same answer.
    let mut w = compile(
        &s,
        &test_model("spanet_tiny.onnx"),
        ", inline_below_ms: 0.0",
    )
    .unwrap();
    assert_eq!(choose(&s, &mut w, [255, 0, 0]).0, "tilted_angled_90");
}

#[test]
fn models_that_break_the_contract_are_refused_at_load() {
    require_runtime();
    let s = session();
    let cases: [(&str, &[&str]); 7] = [
        // HapticVisualNet's contract: another input and another output.
        ("hapticvis_tiny.onnx", &["hapticvis_tiny.onnx", "input"]),
        // SkeweringPoseNet: image [N,3,64,64], no `scores`.
        (
            "skewering_pose_tiny.onnx",
            &["skewering_pose_tiny.onnx", "`image`", "[N, 3, 144, 144]"],
        ),
        ("vision_only_tiny.onnx", &["`image`", "144"]),
        ("bad_shapes.onnx", &["bad_shapes.onnx"]),
        (
            "spanet_wrong_order.onnx",
            &[
                "spanet_wrong_order.onnx",
                "tilted_angled_90, tilted_angled_0",
                "in this order",
            ],
        ),
        (
            "spanet_five_scores.onnx",
            &["spanet_five_scores.onnx", "output `scores`", "[N, 6]"],
        ),
        (
            "spanet_logits.onnx",
            &["spanet_logits.onnx", "not probabilities"],
        ),
    ];
    for (file, needles) in cases {
        let e = compile(&s, &test_model(file), "")
            .err()
            .unwrap_or_else(|| panic!("{file} must be refused"));
        eprintln!("{file}: {e}");
        for n in needles {
            assert!(e.contains(n), "{file}: the message names {n}: {e}");
        }
    }
    let e = compile(&s, Path::new("/nonexistent/spanet.onnx"), "")
        .err()
        .expect("refused");
    assert!(e.contains("/nonexistent/spanet.onnx does not exist"), "{e}");
    let dir = scratch("junk");
    std::fs::write(dir.join("junk.onnx"), b"\x08\x07 not a model").unwrap();
    let e = compile(&s, &dir.join("junk.onnx"), "")
        .err()
        .expect("refused");
    assert!(
        e.contains("junk.onnx") && e.contains("does not load"),
        "{e}"
    );
    let e = compile(
        &s,
        &test_model("spanet_tiny.onnx"),
        ", inline_below_ms: -1.0",
    )
    .err()
    .expect("refused");
    assert!(e.contains("inline_below_ms"), "{e}");
}

#[test]
fn bad_images_fail_the_tick_with_a_reason() {
    require_runtime();
    let s = session();
    let mut l = compile(&s, &test_model("spanet_tiny.onnx"), "").unwrap();
    assert_eq!(run(&s, &mut l), Status::Failure, "no image yet");
    set_image(&mut l, vec![200, 200, 3], [9, 9, 9]);
    assert_eq!(run(&s, &mut l), Status::Failure, "wrong size");
    let t = Tensor::f32(vec![144, 144, 3], vec![f32::NAN; 144 * 144 * 3]).unwrap();
    l.tree
        .blackboard_mut()
        .set_by_name("img", Value::Tensor(Arc::new(t)))
        .unwrap();
    assert_eq!(run(&s, &mut l), Status::Failure, "NaN pixels");
    assert_eq!(choose(&s, &mut l, [255, 0, 0]).0, "tilted_angled_90");
}

/// The model trees/spanet.yaml uses: it loads under the contract, is a few MB, says its
/// primitive order, and scores the 6 primitives of an item crop with probabilities.
#[test]
fn the_shipped_spanet_model_loads_and_scores_six_primitives() {
    require_runtime();
    let path = repo_root().join("models/spanet.onnx");
    assert!(
        path.is_file(),
        "models/spanet.onnx is shipped (tools/train/train_spanet.py + export_spanet.py)"
    );
    let size = std::fs::metadata(&path).unwrap().len();
    assert!(size < 8 << 20, "models/spanet.onnx is {size} bytes");
    let tree = std::fs::read_to_string(repo_root().join("trees/spanet.yaml")).unwrap();
    assert!(
        tree.contains("model: ../models/spanet.onnx"),
        "trees/spanet.yaml uses it"
    );
    let s = session();
    let mut l = compile(&s, &path, "").unwrap();
    for rgb in [[200, 180, 60], [40, 120, 30], [230, 230, 220]] {
        let (p, best, all) = choose(&s, &mut l, rgb);
        assert!(PRIMITIVES.contains(&p.as_str()), "{p}");
        assert_eq!(all.len(), 6);
        assert!(all.iter().all(|v| (0.0..=1.0).contains(v)), "{all:?}");
        let k = PRIMITIVES.iter().position(|q| *q == p).unwrap();
        assert!(
            all.iter().all(|&v| v <= all[k]) && best == all[k],
            "{p} is the best of {all:?}"
        );
    }
}
