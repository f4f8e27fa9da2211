//! `Spanet` loaded through the real host from libtines_learned.so: the contract is checked
//! when the tree loads (tiny models from tools/train/make_spanet_test_models.py in
//! models/test/, and models of the other nodes' contracts), and the shipped
//! models/spanet.onnx loads and scores the 6 primitives.
//!
//! Needs ONNX Runtime installed by `tools/setup-onnxruntime` (or ORT_DYLIB_PATH); without
//! it these tests FAIL, saying so.

mod common;

use std::path::Path;
use std::time::Duration;

use common::*;
use tines_engine::value::Tensor;
use tines_engine::{Loaded, Status};
use tines_host::Session;

const PRIMITIVES: [&str; 6] = tines_feeding::SPANET_PRIMITIVES;

fn session() -> Session {
    learned_session()
}

/// A tree whose main tree is one `Spanet` on `model` with extra port text.
fn compile(s: &Session, model: &Path, extra: &str) -> Result<Loaded, String> {
    let yaml = format!(
        "trees:\n  main:\n    Spanet: {{image: \"{{img}}\", model: {}, primitive: \"{{prim}}\", score: \"{{best}}\", scores: \"{{all}}\", latency_ms: \"{{lat}}\"{extra}}}\n",
        quoted(model)
    );
    compile_in(s, &scratch("spanet-tree"), &yaml)
}

fn set_image(l: &mut Loaded, shape: Vec<usize>, rgb: [u8; 3]) {
    let n: usize = shape.iter().product::<usize>() / 3;
    let data: Vec<u8> = (0..n).flat_map(|_| rgb).collect();
    set_tensor(l, "img", Tensor::u8(shape, data).unwrap());
}

fn run(s: &Session, l: &mut Loaded) -> Status {
    run_within(s, l, Duration::from_secs(10))
}

/// (primitive, best score, the 6 scores).
fn outputs(l: &Loaded) -> (String, f64, Vec<f64>) {
    (string(l, "prim"), float(l, "best"), list(l, "all"))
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
    let dir = scratch("spanet-junk");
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
    set_tensor(&mut l, "img", t);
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
