//! The world does not know which tree, method or classifier runs on it (issue 11: "No
//! world parameter may depend on which tree or primitive-choosing method runs"). What a
//! world is made of is (catalog, plate, seed, SimConfig); these tests pin that down.
//! (`plugin.rs` checks that swapping every label in the catalog changes no sensor.)

mod common;
use common::*;
use tines_sim::plugin::WorldConfig;
use tines_sim::SimConfig;

const FORBIDDEN: [&str; 6] = [
    "tree",
    "method",
    "strategy",
    "policy",
    "classifier",
    "model",
];

fn keys(v: &serde_json::Value) -> Vec<String> {
    v.as_object()
        .expect("a config is a map")
        .keys()
        .cloned()
        .collect()
}

#[test]
fn no_world_setting_names_a_tree_or_a_method() {
    let sim = serde_json::to_value(SimConfig::default()).unwrap();
    let world = serde_json::to_value(WorldConfig::default()).unwrap();
    for k in keys(&sim).into_iter().chain(keys(&world)) {
        for f in FORBIDDEN {
            assert!(!k.contains(f), "world setting `{k}` mentions `{f}`");
        }
    }
    // And none can be smuggled in: unknown keys are errors, not ignored.
    for f in ["tree", "method"] {
        let text = format!("{f}: trees/hapticvis.yaml\n");
        assert!(
            serde_saphyr::from_str::<WorldConfig>(&text).is_err(),
            "`{f}:` must be rejected"
        );
        let text = format!("sim: {{ {f}: hapticvis }}\n");
        assert!(
            serde_saphyr::from_str::<WorldConfig>(&text).is_err(),
            "`sim.{f}` must be rejected"
        );
    }
}

#[test]
fn the_physics_sources_never_read_the_annotators_label() {
    // The label (hard -> vertical, soft -> angled) is the annotator's judgement; contact,
    // outcome, geometry, sensor and robot models must work from mechanics alone.
    let src = root().join("plugins/sim/src");
    for f in [
        "contact.rs",
        "outcome.rs",
        "geometry.rs",
        "ft.rs",
        "robot.rs",
        "plate.rs",
    ] {
        let text = std::fs::read_to_string(src.join(f)).unwrap();
        assert!(!text.contains("label"), "{f} reads a label");
    }
}
