//! `DetectOnnx`, `SkeweringPoseOnnx` and `ServoNet` loaded through the real host, against
//! the simulated world (libtines_sim.so, loaded as a plugin with config/sim.yaml: never a
//! Rust dependency) and next to the classical nodes of libtines_skills.so, on the tiny
//! models that tools/models/make_test_models.py writes to models/test/.
//!
//! Like the Classify tests, these FAIL (they do not skip) without ONNX Runtime.

mod common;

use common::*;
use tines_engine::run::{RunOptions, RunOutcome};
use tines_engine::value::Value;
use tines_engine::{Loaded, Status};
use tines_host::{Session, SessionOptions};

/// A test model's path as a quoted YAML scalar.
fn model(name: &str) -> String {
    quoted(&test_model(name))
}

/// A sim session on a plate of `items` raw carrots (saturated, so the tiny detector sees
/// them), with the skills and learned plugins.
fn session(items: usize, seed: u64) -> Session {
    require_runtime();
    let dir = scratch("perc-plate");
    let plate = dir.join("plate.yaml");
    std::fs::write(&plate, format!("name: carrots\ndescription: \"test plate\"\nitems: {items}\nfoods:\n  - {{food: raw_carrot, weight: 1}}\n")).unwrap();
    let opts = SessionOptions {
        config: Some(repo_root().join("config/sim.yaml")),
        plugin_path: vec![plugin("tines_sim").parent().unwrap().to_path_buf()],
        extra_plugins: vec![plugin("tines_skills"), plugin("tines_learned")],
        overrides: vec![
            ("plate".into(), plate.display().to_string()),
            ("seed".into(), seed.to_string()),
            ("services.world.config.print_summary".into(), "false".into()),
        ],
    };
    Session::open(&opts, None).unwrap_or_else(|e| panic!("the sim session opens: {e}"))
}

fn compile(s: &Session, yaml: &str) -> Result<Loaded, String> {
    compile_in(s, &scratch("perc-tree"), yaml)
}

/// Runs a tree to the end in simulated time at 100 Hz.
fn run(s: &Session, l: &mut Loaded) -> Status {
    let r = s
        .run(
            &mut l.tree,
            &RunOptions {
                rate_hz: 100.0,
                simulated_time: true,
                max_ticks: Some(6000),
                ..Default::default()
            },
        )
        .unwrap();
    match r.outcome {
        RunOutcome::Finished(st) => st,
        other => panic!("tree did not finish: {other:?}"),
    }
}

fn items(l: &Loaded, key: &str) -> Vec<Vec<f64>> {
    match l.tree.blackboard().get_by_name(key) {
        Some(Value::List(v)) => v
            .iter()
            .map(|r| {
                if let Value::List(r) = r {
                    r.iter().filter_map(|x| x.as_f64()).collect()
                } else {
                    panic!("{r:?}")
                }
            })
            .collect(),
        other => panic!("`{key}` is not a list: {other:?}"),
    }
}

fn iou(a: &[f64], b: &[f64]) -> f64 {
    let iw = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let ih = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let area = |r: &[f64]| (r[2] - r[0]) * (r[3] - r[1]);
    iw * ih / (area(a) + area(b) - iw * ih)
}

#[test]
fn models_that_break_a_contract_are_refused_when_the_tree_loads() {
    let s = session(1, 1);
    let cases = [
        // (node, model, what the message must say)
        (
            "DetectOnnx",
            "hapticvis_tiny.onnx",
            "unexpected input `haptic`",
        ),
        (
            "SkeweringPoseOnnx",
            "servonet_tiny.onnx",
            "missing output `heatmap` float32 [N, 1, A, B]",
        ),
        (
            "SkeweringPoseOnnx",
            "detector_tiny.onnx",
            "missing output `heatmap`",
        ),
        (
            "ServoNet",
            "skewering_pose_tiny.onnx",
            "input `image` is float32 [?, 3, 64, 64], expected `image` float32 [N, 3, 200, 200]",
        ),
        ("DetectOnnx", "no_such_model.onnx", "does not exist"),
    ];
    for (node, file, want) in cases {
        let path = repo_root().join("models/test").join(file);
        let extra = match node {
            "SkeweringPoseOnnx" => ", item: [0, 0, 10, 10]",
            "ServoNet" => ", pose: [0.5, 0, 0.03, 0, 0, 0, 1]",
            _ => "",
        };
        let yaml = format!(
            "trees:\n  main:\n    {node}: {{model: {:?}{extra}}}\n",
            path.display().to_string()
        );
        let e = compile(&s, &yaml)
            .err()
            .unwrap_or_else(|| panic!("{node} accepted {file}"));
        assert!(
            e.contains(want) && e.contains(file),
            "{node} on {file}: {e}"
        );
    }
    // A literal is required: the model is checked at load.
    let e = compile(&s, "trees:\n  main:\n    Sequence:\n      - SetBlackboard: { key: m, value: x.onnx }\n      - DetectOnnx: { model: \"{m}\" }\n").err().expect("refused");
    assert!(e.contains("must be a literal"), "{e}");
}

#[test]
fn detect_onnx_finds_the_item_classical_detect_finds() {
    let s = session(1, 3);
    let yaml = format!(
        "trees:\n  main:\n    Sequence:\n      - Detect: {{ items: \"{{c_items}}\", count: \"{{c_count}}\", first: \"{{c_first}}\" }}\n      - DetectOnnx: {{ model: {}, items: \"{{items}}\", count: \"{{count}}\", first: \"{{first}}\" }}\n",
        model("detector_tiny.onnx")
    );
    let mut l = compile(&s, &yaml).unwrap();
    assert_eq!(run(&s, &mut l), Status::Success);
    let bb = l.tree.blackboard();
    assert_eq!(
        bb.get_by_name("count").and_then(|v| v.as_f64()),
        Some(1.0),
        "the duplicate is suppressed and the junk box is below min_score"
    );
    let (c, o) = (list(&l, "c_first"), list(&l, "first"));
    assert_eq!(o.len(), 7);
    assert!((o[4] - 0.9).abs() < 1e-6, "score {}", o[4]);
    assert!(
        (o[5] - (o[0] + o[2]) / 2.0).abs() < 1e-9 && (o[6] - (o[1] + o[3]) / 2.0).abs() < 1e-9,
        "cx, cy are the box centre: {o:?}"
    );
    assert!(
        iou(&c, &o) > 0.6,
        "classical {c:?} vs ONNX {o:?}: IoU {}",
        iou(&c, &o)
    );
    assert_eq!(items(&l, "items"), vec![o.clone()]);

    // A high threshold leaves nothing: FAILURE with count 0, as Detect on an empty plate.
    let yaml = format!(
        "trees:\n  main:\n    DetectOnnx: {{ model: {}, min_score: 0.95, count: \"{{count}}\" }}\n",
        model("detector_tiny.onnx")
    );
    let mut l = compile(&s, &yaml).unwrap();
    assert_eq!(run(&s, &mut l), Status::Failure);
    assert_eq!(
        l.tree
            .blackboard()
            .get_by_name("count")
            .and_then(|v| v.as_f64()),
        Some(0.0)
    );
}

#[test]
fn skewering_pose_onnx_lands_on_the_item_like_the_classical_node() {
    let s = session(1, 5);
    let yaml = format!(
        "trees:\n  main:\n    Sequence:\n      - Detect: {{ first: \"{{item}}\" }}\n      - SkeweringPose: {{ item: \"{{item}}\", point: \"{{c_point}}\", plate_z: \"{{c_plate}}\", roll: \"{{c_roll}}\" }}\n      - SkeweringPoseOnnx: {{ item: \"{{item}}\", model: {}, pose: \"{{pose}}\", point: \"{{point}}\", plate_z: \"{{plate}}\", roll: \"{{roll}}\" }}\n",
        model("skewering_pose_tiny.onnx")
    );
    let mut l = compile(&s, &yaml).unwrap();
    assert_eq!(run(&s, &mut l), Status::Success);
    let (c, o) = (list(&l, "c_point"), list(&l, "point"));
    let d = ((c[0] - o[0]).powi(2) + (c[1] - o[1]).powi(2)).sqrt();
    assert!(
        d < 0.012,
        "classical {c:?} vs ONNX {o:?}: {:.1} mm apart in x/y",
        d * 1e3
    );
    assert!((c[2] - o[2]).abs() < 0.01, "item top {} vs {}", c[2], o[2]);
    assert!(
        (float(&l, "c_plate") - float(&l, "plate")).abs() < 0.004,
        "plate_z {} vs {}",
        float(&l, "c_plate"),
        float(&l, "plate")
    );
    let roll = float(&l, "roll");
    assert!(
        roll > -std::f64::consts::FRAC_PI_2 && roll <= std::f64::consts::FRAC_PI_2,
        "roll {roll}"
    );
    let Some(Value::Pose(p)) = l.tree.blackboard().get_by_name("pose") else {
        panic!("no pose")
    };
    assert!(
        (p.translation.vector.x - o[0]).abs() < 1e-12
            && (p.rotation.euler_angles().2 - roll).abs() < 1e-9
    );
}

#[test]
fn the_onnx_pipeline_servos_probes_and_skewers() {
    // Every perception step learned: DetectOnnx → SkeweringPoseOnnx → MoveTo → ServoNet
    // → Probe → Classify → Skewer, the YAML of trees/common/acquire.yaml with the node
    // types swapped.
    let s = session(1, 7);
    let yaml = format!(
        "trees:
  main:
    Sequence:
      - TareSensor: {{}}
      - DetectOnnx: {{ model: {det}, first: \"{{item}}\" }}
      - SkeweringPoseOnnx: {{ model: {pose}, item: \"{{item}}\", pose: \"{{pose}}\", plate_z: \"{{plate_z}}\" }}
      - MoveTo: {{ pose: \"{{pose}}\", height: 0.05 }}
      - ServoNet: {{ model: {servo}, pose: \"{{pose}}\", plate_z: \"{{plate_z}}\", search_radius: 0.03, corrected: \"{{corrected}}\", error_px: \"{{err}}\", tine_px: \"{{tine}}\", food_px: \"{{food}}\" }}
      - Probe: {{ pose: \"{{pose}}\", force_window: \"{{force_window}}\", image: \"{{image}}\" }}
      - Classify: {{ image: \"{{image}}\", haptic: \"{{force_window}}\", model: {cls}, primitive: \"{{primitive}}\" }}
      - Skewer: {{ pose: \"{{pose}}\", plate_z: \"{{plate_z}}\", primitive: \"{{primitive}}\", stopped_by: \"{{stopped_by}}\" }}
",
        det = model("detector_tiny.onnx"),
        pose = model("skewering_pose_tiny.onnx"),
        servo = model("servonet_tiny.onnx"),
        cls = model("hapticvis_tiny.onnx")
    );
    let mut l = compile(&s, &yaml).unwrap();
    assert_eq!(run(&s, &mut l), Status::Success);
    let err = float(&l, "err");
    assert!(err.is_finite(), "error_px {err}");
    let tine = list(&l, "tine");
    // The tiny ServoNet puts the tine midpoint at crop (100.5, 90.5) → wrist (160.5, 110.5).
    assert_eq!(tine, vec![160.5, 110.5]);
    let food = list(&l, "food");
    assert!(
        food[1] > tine[1],
        "the food is below the tines in the wrist image: {food:?}"
    );
    let Some(Value::Pose(c)) = l.tree.blackboard().get_by_name("corrected") else {
        panic!("no corrected pose")
    };
    let Some(Value::Pose(p)) = l.tree.blackboard().get_by_name("pose") else {
        panic!("no pose")
    };
    let shift = (c.translation.vector - p.translation.vector).xy().norm();
    assert!(
        shift < 0.015,
        "ServoNet moved the fork {:.1} mm from the pose",
        shift * 1e3
    );
    let prim = l
        .tree
        .blackboard()
        .get_by_name("primitive")
        .and_then(|v| v.as_str().map(str::to_string));
    assert!(
        matches!(prim.as_deref(), Some("vertical" | "angled")),
        "{prim:?}"
    );
}
