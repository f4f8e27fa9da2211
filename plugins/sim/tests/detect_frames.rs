//! The depth detector on rendered overhead frames of the simulated world, with the world's
//! annotation (the items' true footprints) as ground truth, read here in the test and
//! never by the detector. Covers the world's range: per-seed lighting (at the default
//! spread and at three times it), sauce and oil, crowded plates, thin and pale foods.
//!
//! A detection counts when its skewering point lies on an item no earlier detection
//! claimed; recall and precision must reach the thresholds below over each case's seeds.

// The skills plugin's detector, its own source compiled in here: the skills never depend
// on the simulator (tests/plugin.rs checks), and the ground truth lives on this side.
#[allow(dead_code)]
#[path = "../../skills/src/detection.rs"]
mod detection;
#[allow(dead_code, clippy::wrong_self_convention)]
#[path = "../../skills/src/vision.rs"]
mod vision;

use std::path::{Path, PathBuf};

use tines_sdk::services::Intrinsics;
use tines_sim::{Catalog, ForkPose, Plate, SimConfig, World};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// (items, true positives, false positives) on one seeded plate.
fn score(catalog: &Catalog, plate: &Plate, seed: u64, cfg: SimConfig) -> (usize, usize, usize) {
    let mut world = World::new(catalog, plate, seed, cfg);
    world.move_to(
        ForkPose {
            position: [0.32, 0.22, 0.15],
            roll: 0.0,
            pitch: 0.0,
        },
        0.3,
        1.0,
        None,
    );
    world.step_for(std::time::Duration::from_secs(3));
    let f = world.overhead_frame();
    let (w, h) = (f.rgb.width as usize, f.rgb.height as usize);
    let img = vision::Rgb::new(w, h, &f.rgb.data).unwrap();
    let geo = vision::Geometry {
        depth: &f.depth.data,
        k: Intrinsics {
            fx: f.intrinsics.fx,
            fy: f.intrinsics.fy,
            cx: f.intrinsics.cx,
            cy: f.intrinsics.cy,
            width: w as u32,
            height: h as u32,
        },
        cam_to_robot: f.extrinsics,
    };
    let scene = detection::detect_depth(&img, &geo, &detection::DepthParams::default()).unwrap();
    let truth = world.annotator();
    let mut claimed = std::collections::HashSet::new();
    let (mut tp, mut fp) = (0, 0);
    for s in &scene.segments {
        let on = s
            .skewering_pixel(w)
            .and_then(|i| geo.point(i as usize, w))
            .and_then(|q| truth.item_at([q.x, q.y, q.z]))
            .map(|it| it.id);
        match on {
            Some(id) if claimed.insert(id) => tp += 1,
            _ => fp += 1,
        }
    }
    (truth.items().len(), tp, fp)
}

fn check(plate_file: &str, seeds: std::ops::Range<u64>, cfg: SimConfig, min_recall: f64) {
    let catalog = Catalog::load(repo().join("config/foods.yaml")).unwrap();
    let plate = Plate::load(repo().join(plate_file), &catalog).unwrap();
    let (mut n, mut tp, mut fp) = (0, 0, 0);
    for seed in seeds {
        let (a, b, c) = score(&catalog, &plate, seed, cfg.clone());
        if b < a || c > 0 {
            eprintln!("{plate_file} seed {seed}: {b}/{a} found, {c} false");
        }
        n += a;
        tp += b;
        fp += c;
    }
    let recall = tp as f64 / n as f64;
    let precision = tp as f64 / (tp + fp).max(1) as f64;
    eprintln!("{plate_file}: recall {recall:.3} ({tp}/{n}), precision {precision:.3}");
    assert!(
        recall >= min_recall,
        "{plate_file}: recall {recall:.3} < {min_recall}"
    );
    assert!(
        precision >= 0.97,
        "{plate_file}: precision {precision:.3} < 0.97"
    );
}

#[test]
fn finds_touching_look_alikes_under_the_default_lighting() {
    // Plate 3's cubes of raw and boiled squash touch on many seeds.
    check(
        "config/plates/plate3.yaml",
        1000..1008,
        SimConfig::default(),
        0.97,
    );
}

#[test]
fn finds_items_under_three_times_the_lighting_spread() {
    let cfg = SimConfig {
        lighting_variation: 0.45,
        ..SimConfig::default()
    };
    check("config/plates/plate1.yaml", 1000..1008, cfg, 0.97);
}

#[test]
fn finds_items_in_sauce() {
    check(
        "config/plates/sauteed_soy.yaml",
        1000..1006,
        SimConfig::default(),
        0.97,
    );
}

#[test]
fn finds_thin_pale_items_on_a_crowded_plate() {
    check(
        "plugins/sim/examples/detect_plates/fresh_thin_pale.yaml",
        1000..1006,
        SimConfig::default(),
        0.97,
    );
}

#[test]
fn finds_every_item_of_a_very_crowded_oily_plate() {
    check(
        "plugins/sim/examples/detect_plates/fresh_oil_crowded.yaml",
        1000..1006,
        SimConfig::default(),
        0.95,
    );
}
