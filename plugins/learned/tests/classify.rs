//! `Classify` loaded through the real host from libtines_learned.so, on the test models
//! that tools/models/make_test_models.py writes to models/test/.
//!
//! These tests need ONNX Runtime installed by `tools/setup-onnxruntime` (or ORT_DYLIB_PATH
//! set); without it they FAIL, saying so: CI must install it, and tests never download.

mod common;

use std::process::Command;
use std::time::Duration;

use common::*;
use tines_engine::value::Tensor;
use tines_engine::{Loaded, Status};
use tines_host::Session;
use tines_learned::runtime;

/// The image and haptic ports on `{img}` and `{force}`.
const BOTH: &str = "image: \"{img}\", haptic: \"{force}\"";

fn session() -> Session {
    learned_session()
}

/// Compiles, in `dir`, a tree whose main tree is one `Classify` with the given extra port
/// text.
fn compile_in(s: &Session, dir: &std::path::Path, ports: &str) -> Result<Loaded, String> {
    common::compile_in(
        s,
        dir,
        &format!(
            "trees:\n  main:\n    Classify: {{{ports}, p_vertical: \"{{pv}}\", p_angled: \"{{pa}}\", primitive: \"{{prim}}\", latency_ms: \"{{lat}}\"}}\n"
        ),
    )
}

fn compile(s: &Session, ports: &str) -> Result<Loaded, String> {
    compile_in(s, &scratch("tree"), ports)
}

/// [`compile`] with `ports` and the test model `file`.
fn compile_with(s: &Session, ports: &str, file: &str) -> Result<Loaded, String> {
    compile(s, &format!("{ports}, model: {}", quoted(&test_model(file))))
}

fn set_image(l: &mut Loaded, gray: u8) {
    set_tensor(
        l,
        "img",
        Tensor::u8(vec![200, 200, 3], vec![gray; 200 * 200 * 3]).unwrap(),
    );
}

fn set_force(l: &mut Loaded, newtons: f32) {
    // A rising contact force averaging `newtons`.
    let data: Vec<f32> = (0..26).map(|i| newtons * (0.5 + i as f32 / 25.0)).collect();
    set_tensor(l, "force", Tensor::f32(vec![26], data).unwrap());
}

/// Ticks until the tree is no longer RUNNING (at most 5 s).
fn run(s: &Session, l: &mut Loaded) -> Status {
    run_within(s, l, Duration::from_secs(5))
}

/// (p_vertical, p_angled, primitive, latency_ms).
fn outputs(l: &Loaded) -> (f64, f64, String, f64) {
    (
        float(l, "pv"),
        float(l, "pa"),
        string(l, "prim"),
        float(l, "lat"),
    )
}

fn classify(s: &Session, l: &mut Loaded, gray: u8, force: f32) -> (f64, f64, String, f64) {
    set_image(l, gray);
    set_force(l, force);
    assert_eq!(run(s, l), Status::Success);
    outputs(l)
}

#[test]
fn high_force_is_vertical_and_low_force_is_angled() {
    require_runtime();
    let s = session();
    let mut l = compile_with(&s, BOTH, "hapticvis_tiny.onnx").unwrap();
    let (pv, pa, prim, lat) = classify(&s, &mut l, 128, 8.0);
    assert_eq!(prim, "vertical", "p_vertical {pv}");
    assert!(
        pv > 0.99,
        "8 N is far above the 3 N boundary: p_vertical {pv}"
    );
    assert!(
        (pv + pa - 1.0).abs() < 1e-9,
        "probabilities sum to 1: {pv} + {pa}"
    );
    assert!((0.0..1000.0).contains(&lat), "latency {lat} ms");
    // The tiny model's logits are exact: f = 8 N, m = 128/255 → logit_v - logit_a = 2(f - 3) + (0.5 - m).
    let m = 128.0 / 255.0;
    let d: f64 = 2.0 * (8.0 - 3.0) + (0.5 - m);
    assert!(
        (pv - 1.0 / (1.0 + (-d).exp())).abs() < 1e-5,
        "p_vertical {pv} matches the fixed weights"
    );

    let (pv, pa, prim, _) = classify(&s, &mut l, 128, 0.5);
    assert_eq!(prim, "angled", "p_vertical {pv}");
    assert!(pa > 0.99 && (pv + pa - 1.0).abs() < 1e-9, "{pv} {pa}");
}

#[test]
fn the_model_path_is_relative_to_the_tree_file() {
    require_runtime();
    let s = session();
    let dir = scratch("relative");
    std::fs::create_dir_all(dir.join("nets")).unwrap();
    std::fs::copy(test_model("hapticvis_tiny.onnx"), dir.join("nets/hv.onnx")).unwrap();
    let mut l = compile_in(&s, &dir, &format!("{BOTH}, model: nets/hv.onnx")).unwrap();
    assert_eq!(classify(&s, &mut l, 60, 6.0).2, "vertical");
}

#[test]
fn haptic_only_variants_run() {
    require_runtime();
    let s = session();
    // A model with only the haptic input: the image is neither read nor fed.
    let mut l = compile_with(
        &s,
        "haptic: \"{force}\", inputs: haptic",
        "haptic_only_tiny.onnx",
    )
    .unwrap();
    set_force(&mut l, 7.0);
    assert_eq!(run(&s, &mut l), Status::Success);
    let (pv, pa, prim, _) = outputs(&l);
    assert_eq!(prim, "vertical");
    assert!((pv + pa - 1.0).abs() < 1e-9);
    set_force(&mut l, 1.0);
    assert_eq!(run(&s, &mut l), Status::Success);
    assert_eq!(outputs(&l).2, "angled");

    // The two-input model used haptic-only: the image input is fed zeros (m = 0).
    let mut l = compile_with(
        &s,
        "haptic: \"{force}\", inputs: haptic",
        "hapticvis_tiny.onnx",
    )
    .unwrap();
    set_force(&mut l, 2.9);
    assert_eq!(run(&s, &mut l), Status::Success);
    // f = 2.9, m = 0: logit_v - logit_a = 2(-0.1) + 0.5 = 0.3 → vertical, only just.
    let (pv, _, prim, _) = outputs(&l);
    assert_eq!(prim, "vertical", "p_vertical {pv}");
    assert!((pv - 1.0 / (1.0 + (-0.3f64).exp())).abs() < 1e-5, "{pv}");
}

#[test]
fn vision_only_variants_run() {
    require_runtime();
    let s = session();
    let mut l = compile_with(
        &s,
        "image: \"{img}\", inputs: vision",
        "vision_only_tiny.onnx",
    )
    .unwrap();
    set_image(&mut l, 20);
    assert_eq!(run(&s, &mut l), Status::Success);
    assert_eq!(outputs(&l).2, "vertical", "dark → vertical");
    set_image(&mut l, 240);
    assert_eq!(run(&s, &mut l), Status::Success);
    let (pv, pa, prim, _) = outputs(&l);
    assert_eq!(prim, "angled", "bright → angled");
    assert!((pv + pa - 1.0).abs() < 1e-9);

    // The two-input model used vision-only: haptic fed zeros (f = 0 → angled).
    let mut l = compile_with(
        &s,
        "image: \"{img}\", inputs: vision, channel_order: rgb",
        "hapticvis_tiny.onnx",
    )
    .unwrap();
    set_image(&mut l, 128);
    assert_eq!(run(&s, &mut l), Status::Success);
    assert_eq!(outputs(&l).2, "angled");
}

#[test]
fn a_model_with_the_wrong_shapes_is_refused_at_load() {
    require_runtime();
    let s = session();
    let e = compile_with(&s, BOTH, "bad_shapes.onnx")
        .err()
        .expect("bad_shapes.onnx must be refused");
    eprintln!("bad_shapes.onnx: {e}");
    assert!(e.contains("bad_shapes.onnx"), "names the file: {e}");
    assert!(e.contains("input `haptic`"), "names the input: {e}");
    assert!(
        e.contains("[N, 1, 26]") && e.contains("[?, 26]"),
        "says what was expected and what it got: {e}"
    );

    // The wrong pairing of model and `inputs` is refused too, naming the missing input.
    let e = compile_with(&s, "haptic: \"{force}\"", "haptic_only_tiny.onnx")
        .err()
        .expect("refused");
    eprintln!("haptic_only_tiny.onnx with inputs: both: {e}");
    assert!(
        e.contains("haptic_only_tiny.onnx") && e.contains("missing input `image`"),
        "{e}"
    );
    let e = compile_with(
        &s,
        "image: \"{img}\", inputs: haptic",
        "vision_only_tiny.onnx",
    )
    .err()
    .expect("refused");
    assert!(e.contains("missing input `haptic`"), "{e}");

    // A file that is not a model at all.
    let dir = scratch("junk");
    std::fs::write(dir.join("junk.onnx"), b"not a model").unwrap();
    let e = compile_in(&s, &dir, "model: junk.onnx")
        .err()
        .expect("refused");
    eprintln!("junk.onnx: {e}");
    assert!(
        e.contains("junk.onnx") && e.contains("does not load"),
        "{e}"
    );
}

#[test]
fn bad_port_values_are_refused_at_load() {
    require_runtime();
    let s = session();
    let m = quoted(&test_model("hapticvis_tiny.onnx"));
    let e = compile(&s, &format!("model: {m}, inputs: touch"))
        .err()
        .expect("refused");
    assert!(e.contains("`inputs` is `touch`"), "{e}");
    let e = compile(&s, &format!("model: {m}, channel_order: hsv"))
        .err()
        .expect("refused");
    assert!(e.contains("`channel_order` is `hsv`"), "{e}");
    let e = compile(&s, "model: \"{path}\"").err().expect("refused");
    assert!(e.contains("port `model` must be a literal"), "{e}");
}

#[test]
fn a_missing_model_file_is_a_clear_load_error() {
    require_runtime();
    let s = session();
    let e = compile(&s, "model: /nonexistent/hapticvisualnet.onnx")
        .err()
        .expect("refused");
    eprintln!("missing model: {e}");
    assert!(
        e.contains("model file /nonexistent/hapticvisualnet.onnx does not exist"),
        "{e}"
    );
    assert!(e.contains("Classify"), "names the node: {e}");
}

#[test]
fn bad_inputs_fail_the_tick_with_a_reason() {
    require_runtime();
    let s = session();
    let mut l = compile_with(&s, BOTH, "hapticvis_tiny.onnx").unwrap();
    set_force(&mut l, 5.0);
    // No image yet.
    assert_eq!(run(&s, &mut l), Status::Failure);
    // An image of the wrong size.
    let t = Tensor::u8(vec![100, 100, 3], vec![0; 100 * 100 * 3]).unwrap();
    set_tensor(&mut l, "img", t);
    assert_eq!(run(&s, &mut l), Status::Failure);
    // A force window of the wrong length.
    set_image(&mut l, 0);
    set_tensor(
        &mut l,
        "force",
        Tensor::f32(vec![10], vec![1.0; 10]).unwrap(),
    );
    assert_eq!(run(&s, &mut l), Status::Failure);
    // And good inputs again.
    assert_eq!(classify(&s, &mut l, 0, 5.0).2, "vertical");
    let fails = l
        .tree
        .node_stats()
        .find(|(_, ty, _)| *ty == "Classify")
        .unwrap()
        .2
        .failure;
    assert_eq!(fails, 3);
}

#[test]
fn on_a_worker_it_runs_until_done_and_halts() {
    require_runtime();
    let s = session();
    let mut l = compile_with(
        &s,
        &format!("{BOTH}, inline_below_ms: 0"),
        "hapticvis_tiny.onnx",
    )
    .unwrap();
    set_image(&mut l, 10);
    set_force(&mut l, 9.0);
    assert_eq!(
        s.tick(&mut l.tree, Duration::ZERO),
        Status::Running,
        "a worker run is RUNNING on its first tick"
    );
    assert_eq!(run(&s, &mut l), Status::Success);
    assert_eq!(outputs(&l).2, "vertical");
    // Halt while RUNNING: the result is dropped and the next run starts over.
    set_force(&mut l, 0.2);
    assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Running);
    assert!(s.halt(&mut l.tree) >= 1);
    assert_eq!(run(&s, &mut l), Status::Success);
    assert_eq!(outputs(&l).2, "angled");
}

#[test]
fn the_library_search_finds_the_install_dir_above_and_explains_a_miss() {
    // Outside any checkout: the search walks up from `nested`, and the scratch folders
    // under target/ have the repository's own .tines/onnxruntime above them.
    let root = std::env::temp_dir().join(format!("tines-ort-search-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let nested = root.join("a/b/c");
    std::fs::create_dir_all(&nested).unwrap();
    let e = runtime::find_library(None, std::slice::from_ref(&nested))
        .expect_err("nothing installed there");
    assert!(
        e.contains("tools/setup-onnxruntime") && e.contains(".tines/onnxruntime"),
        "{e}"
    );
    let lib_dir = root.join(".tines/onnxruntime");
    std::fs::create_dir_all(&lib_dir).unwrap();
    std::fs::write(
        lib_dir.join(format!("libonnxruntime.so.{}", runtime::ORT_VERSION)),
        b"",
    )
    .unwrap();
    let found = runtime::find_library(None, std::slice::from_ref(&nested)).unwrap();
    assert_eq!(
        found,
        lib_dir.join(format!("libonnxruntime.so.{}", runtime::ORT_VERSION))
    );
    // ORT_DYLIB_PATH wins, and a wrong one is an error naming it.
    let e = runtime::find_library(Some("/nonexistent/libonnxruntime.so".into()), &[nested])
        .unwrap_err();
    assert!(
        e.contains("ORT_DYLIB_PATH is `/nonexistent/libonnxruntime.so`")
            && e.contains("tools/setup-onnxruntime"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&root);
}

/// Run in a child process by the test below, with ORT_DYLIB_PATH pointing nowhere.
#[test]
#[ignore = "run by a_missing_onnx_runtime_is_a_load_error_not_a_panic in a subprocess"]
fn child_missing_runtime() {
    if std::env::var_os("TINES_LEARNED_CHILD").is_none() {
        return; // run directly (e.g. --include-ignored): only meaningful as the child
    }
    assert_eq!(
        std::env::var("ORT_DYLIB_PATH").as_deref(),
        Ok("/nonexistent/libonnxruntime.so")
    );
    let s = session();
    let e = compile(
        &s,
        &format!("model: {}", quoted(&test_model("hapticvis_tiny.onnx"))),
    )
    .err()
    .expect("refused without ONNX Runtime");
    assert!(
        e.contains("ONNX Runtime library not found") && e.contains("tools/setup-onnxruntime"),
        "{e}"
    );
    assert!(e.contains("Classify"), "names the node: {e}");
    println!("CHILD-OK: {e}");
}

#[test]
fn a_missing_onnx_runtime_is_a_load_error_not_a_panic() {
    let out = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "child_missing_runtime",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("ORT_DYLIB_PATH", "/nonexistent/libonnxruntime.so")
        .env("TINES_LEARNED_CHILD", "1")
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success() && text.contains("CHILD-OK"),
        "child failed:\n{text}"
    );
}
