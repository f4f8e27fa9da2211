//! `Classify` with a split model (`image_model`: image → features; `model`: haptic +
//! features → logits), loaded through the real host: the split's contract, its
//! probabilities against the whole model's, and the pipelined order (the image before
//! the force window). The test pair is tools/train/split.py's cut of
//! models/test/hapticvis_tiny.onnx; the shipped full-width pair is checked against its
//! whole int8 model where tools/train/full_width.sh left that (.tines/models).

mod common;

use std::time::{Duration, Instant};

use common::*;
use tines_engine::value::Tensor;
use tines_engine::{Loaded, Status};
use tines_host::Session;

const OUTS: &str =
    "p_vertical: \"{pv}\", p_angled: \"{pa}\", primitive: \"{prim}\", latency_ms: \"{lat}\"";

fn classify_tree(s: &Session, ports: &str) -> Result<Loaded, String> {
    compile_in(
        s,
        &scratch("split"),
        &format!("trees:\n  main:\n    Classify: {{image: \"{{img}}\", haptic: \"{{force}}\", {ports}, {OUTS}}}\n"),
    )
}

fn whole(s: &Session, file: &std::path::Path) -> Loaded {
    classify_tree(s, &format!("model: {}", quoted(file))).unwrap()
}

fn split(
    s: &Session,
    image: &std::path::Path,
    head: &std::path::Path,
    extra: &str,
) -> Result<Loaded, String> {
    classify_tree(
        s,
        &format!(
            "image_model: {}, model: {}{extra}",
            quoted(image),
            quoted(head)
        ),
    )
}

fn tiny_split(s: &Session, extra: &str) -> Loaded {
    split(
        s,
        &test_model("hapticvis_tiny_image.onnx"),
        &test_model("hapticvis_tiny_head.onnx"),
        extra,
    )
    .unwrap()
}

/// A patterned image whose mean intensity follows `level`.
fn image(level: u8) -> Tensor {
    let px = (0..200 * 200 * 3)
        .map(|i| level.saturating_add((i * 7 % 31) as u8))
        .collect();
    Tensor::u8(vec![200, 200, 3], px).unwrap()
}

fn window(newtons: f32) -> Tensor {
    Tensor::f32(
        vec![26],
        (0..26).map(|i| newtons * (0.4 + i as f32 / 20.0)).collect(),
    )
    .unwrap()
}

fn p_vertical(s: &Session, l: &mut Loaded, level: u8, newtons: f32) -> f64 {
    set_tensor(l, "img", image(level));
    set_tensor(l, "force", window(newtons));
    assert_eq!(run_within(s, l, Duration::from_secs(20)), Status::Success);
    float(l, "pv")
}

#[test]
fn the_split_tiny_model_gives_the_whole_models_probabilities() {
    require_runtime();
    let s = learned_session();
    let mut w = whole(&s, &test_model("hapticvis_tiny.onnx"));
    let mut inline = tiny_split(&s, "");
    let mut worker = tiny_split(&s, ", inline_below_ms: 0");
    for (level, newtons) in [(0, 0.5), (60, 2.9), (128, 3.0), (200, 3.2), (224, 9.0)] {
        let want = p_vertical(&s, &mut w, level, newtons);
        for l in [&mut inline, &mut worker] {
            let got = p_vertical(&s, l, level, newtons);
            assert!(
                (got - want).abs() < 1e-6,
                "{level} {newtons} N: split {got}, whole {want}"
            );
        }
    }
}

#[test]
fn the_image_is_encoded_while_the_window_is_still_missing() {
    require_runtime();
    let s = learned_session();
    let mut l = tiny_split(&s, ", inline_below_ms: 0, wait_s: 5.0");
    set_tensor(&mut l, "img", image(90));
    // Ticks at 1 kHz of tree time with no window: RUNNING, the encoder at work or done.
    let mut now = Duration::ZERO;
    for _ in 0..30 {
        assert_eq!(s.tick(&mut l.tree, now), Status::Running);
        std::thread::sleep(Duration::from_millis(1));
        now += Duration::from_millis(1);
    }
    // The window comes in: only the head is left, and the result is the whole model's.
    set_tensor(&mut l, "force", window(4.0));
    let start = Instant::now();
    let st = loop {
        let st = s.tick(&mut l.tree, now);
        if st != Status::Running || start.elapsed() > Duration::from_secs(10) {
            break st;
        }
        std::thread::sleep(Duration::from_millis(1));
        now += Duration::from_millis(1);
    };
    assert_eq!(st, Status::Success);
    let got = float(&l, "pv");
    let mut w = whole(&s, &test_model("hapticvis_tiny.onnx"));
    let want = p_vertical(&s, &mut w, 90, 4.0);
    assert!((got - want).abs() < 1e-6, "split {got}, whole {want}");
}

#[test]
fn empty_inputs_fail_at_once_or_after_wait_s() {
    require_runtime();
    let s = learned_session();
    // Default wait_s 0: the window missing fails on the first tick, as before the split.
    let mut l = tiny_split(&s, "");
    set_tensor(&mut l, "img", image(90));
    assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Failure);
    // wait_s 0.2: RUNNING until 0.2 s of tree time have passed, then FAILURE.
    let mut l = tiny_split(&s, ", wait_s: 0.2");
    set_tensor(&mut l, "img", image(90));
    for ms in [0, 50, 100, 150] {
        assert_eq!(
            s.tick(&mut l.tree, Duration::from_millis(ms)),
            Status::Running,
            "{ms} ms"
        );
    }
    assert_eq!(
        s.tick(&mut l.tree, Duration::from_millis(200)),
        Status::Failure
    );
    // The whole model waits the same way for its image.
    let mut l = classify_tree(
        &s,
        &format!(
            "model: {}, wait_s: 0.1",
            quoted(&test_model("hapticvis_tiny.onnx"))
        ),
    )
    .unwrap();
    set_tensor(&mut l, "force", window(4.0));
    assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Running);
    set_tensor(&mut l, "img", image(90));
    assert_eq!(
        run_within(&s, &mut l, Duration::from_secs(5)),
        Status::Success
    );
}

#[test]
fn a_wrong_split_is_refused_at_load() {
    require_runtime();
    let s = learned_session();
    let (img, head) = (
        test_model("hapticvis_tiny_image.onnx"),
        test_model("hapticvis_tiny_head.onnx"),
    );
    let whole = test_model("hapticvis_tiny.onnx");
    // The whole model where the head belongs.
    let e = split(&s, &img, &whole, "")
        .err()
        .expect("a whole model is no head");
    assert!(
        e.contains("hapticvis_tiny.onnx") && e.contains("unexpected input `image`"),
        "{e}"
    );
    // The halves swapped.
    let e = split(&s, &head, &img, "").err().expect("swapped halves");
    assert!(
        e.contains("hapticvis_tiny_image.onnx") && e.contains("features"),
        "{e}"
    );
    // A one-input classification with a split model.
    let e = split(&s, &img, &head, ", inputs: haptic")
        .err()
        .expect("inputs: haptic");
    assert!(e.contains("inputs: both"), "{e}");
    // Halves of two models: the features' sizes differ.
    let wide_head = repo_root().join("models/hapticvisualnet_w64_int8_head.onnx");
    let e = split(&s, &img, &wide_head, "")
        .err()
        .expect("halves of two models");
    assert!(
        e.contains("not halves of one model") && e.contains("[N, 512]"),
        "{e}"
    );
    // A negative wait.
    let e = split(&s, &img, &head, ", wait_s: -1.0")
        .err()
        .expect("wait_s -1");
    assert!(e.contains("wait_s"), "{e}");
}

#[test]
fn the_shipped_full_width_pair_runs_in_both_orders() {
    require_runtime();
    let s = learned_session();
    let models = repo_root().join("models");
    let pair = |extra: &str| {
        split(
            &s,
            &models.join("hapticvisualnet_w64_int8_image.onnx"),
            &models.join("hapticvisualnet_w64_int8_head.onnx"),
            extra,
        )
        .unwrap()
    };
    // Both halves in one tick (image and window there together), and pipelined: the same.
    let (mut together, mut pipelined) = (pair(""), pair(", inline_below_ms: 0, wait_s: 5.0"));
    for (level, newtons) in [(30, 1.0), (150, 6.0)] {
        let a = p_vertical(&s, &mut together, level, newtons);
        let b = p_vertical(&s, &mut pipelined, level, newtons);
        assert!((0.0..=1.0).contains(&a) && (a - b).abs() < 1e-9, "{a} {b}");
    }
    // The whole int8 model it was cut from, where tools/train/full_width.sh left it.
    let whole_file = repo_root().join(".tines/models/hapticvisualnet_w64_int8.onnx");
    if !whole_file.is_file() {
        eprintln!(
            "{} not found: the pair against its whole model is checked by split.py when it is made",
            whole_file.display()
        );
        return;
    }
    let mut w = whole(&s, &whole_file);
    for (level, newtons) in [(30, 1.0), (150, 6.0)] {
        let want = p_vertical(&s, &mut w, level, newtons);
        let got = p_vertical(&s, &mut together, level, newtons);
        assert!(
            (got - want).abs() < 1e-5,
            "{level} {newtons} N: split {got}, whole {want}"
        );
    }
}
