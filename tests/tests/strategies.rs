//! End to end: each strategy tree clears a short simulated plate of every kind, seeded.
//! One item per plate keeps the suite quick; the experimenter's record says what happened.

use std::path::{Path, PathBuf};

use tines_engine::run::{RunOptions, RunOutcome};
use tines_engine::{Status, TreeSource};
use tines_host::{Session, SessionOptions};

const TREES: [&str; 4] = ["hapticvis", "haptic", "vis", "spanet"];

fn plates(root: &Path) -> Vec<PathBuf> {
    // The paper's plates and stress tests; `train_*` plates are for recording datasets.
    let mut v: Vec<PathBuf> = std::fs::read_dir(root.join("config/plates"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.extension().is_some_and(|x| x == "yaml")
                && !p
                    .file_name()
                    .unwrap()
                    .to_string_lossy()
                    .starts_with("train_")
        })
        .collect();
    v.sort();
    v
}

/// Runs `tree` on `plate` with `items` items; returns the outcome and the record's lines.
fn run(tree: &str, plate: &Path, seed: u64, items: usize) -> (RunOutcome, Vec<serde_json::Value>) {
    let root = tines_tests::workspace_root();
    let record = tines_tests::scratch_dir("record").join("record.jsonl");
    let overrides = vec![
        ("plate".to_string(), plate.display().to_string()),
        ("seed".to_string(), seed.to_string()),
        ("items".to_string(), items.to_string()),
        ("record".to_string(), record.display().to_string()),
        (
            "services.world.config.print_summary".to_string(),
            "false".to_string(),
        ),
    ];
    let exe_dir = tines_tests::build_dir();
    let source = TreeSource::read(&root.join("trees").join(format!("{tree}.yaml")));
    let opts = SessionOptions {
        config: Some(root.join("config/sim.yaml")),
        plugin_path: vec![exe_dir],
        overrides,
        ..Default::default()
    };
    let session = Session::open(&opts, Some(&source)).unwrap_or_else(|e| panic!("{e}"));
    let mut loaded = session.compile(source).unwrap_or_else(|e| panic!("{e}"));
    let report = session
        .run(
            &mut loaded.tree,
            &RunOptions {
                simulated_time: true,
                max_ticks: Some(20_000 * items as u64),
                ..Default::default()
            },
        )
        .unwrap();
    drop(loaded);
    drop(session);
    let lines = std::fs::read_to_string(&record)
        .unwrap_or_default()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    (report.outcome, lines)
}

#[test]
fn every_strategy_clears_a_short_plate_of_every_kind() {
    let root = tines_tests::workspace_root();
    let mut summary = Vec::new();
    let (mut runs, mut acquired) = (0, 0);
    for plate in plates(root) {
        for tree in TREES {
            let (outcome, record) = run(tree, &plate, 7, 1);
            let name = plate.file_stem().unwrap().to_string_lossy().to_string();
            assert_eq!(
                outcome,
                RunOutcome::Finished(Status::Success),
                "{tree} on {name}: the plate is cleared and the tree ends"
            );
            // At most 3 judged attempts; fewer when an attempt failed before contact (the
            // item was never localised), which the operator then clears as a failure.
            assert!(
                record.len() <= 3,
                "{tree} on {name}: at most 3 attempts per item, got {}",
                record.len()
            );
            let ok = record
                .iter()
                .any(|r| r["outcome"] == "success" || r["success"] == true);
            runs += 1;
            acquired += usize::from(ok);
            summary.push(format!(
                "{tree}/{name}: {} attempt(s), acquired {ok}",
                record.len()
            ));
        }
    }
    println!("{}", summary.join("\n"));
    assert!(
        acquired * 4 >= runs,
        "the strategies acquire food on at least a quarter of the plates: {acquired}/{runs}\n{}",
        summary.join("\n")
    );
}

#[test]
fn a_seeded_run_is_reproducible() {
    let plate = tines_tests::workspace_root().join("config/plates/plate3.yaml");
    let (a_out, a) = run("hapticvis", &plate, 11, 2);
    let (b_out, b) = run("hapticvis", &plate, 11, 2);
    assert_eq!(a_out, b_out);
    assert_eq!(a, b, "same seed, same attempts and outcomes");
}

#[test]
fn editing_the_tree_changes_the_run_without_a_rebuild() {
    // One attempt per item instead of three: written as a tree edit, loaded as is.
    let root = tines_tests::workspace_root();
    let dir = tines_tests::scratch_dir("edit");
    let text = std::fs::read_to_string(root.join("trees/hapticvis.yaml")).unwrap();
    std::fs::write(
        dir.join("hapticvis.yaml"),
        text.replace(
            "include: [common/acquire.yaml]",
            &format!(
                "include: [{:?}]",
                root.join("trees/common/acquire.yaml").display().to_string()
            ),
        ),
    )
    .unwrap();
    let acquire = std::fs::read_to_string(root.join("trees/common/acquire.yaml")).unwrap();
    assert!(
        acquire.contains("num_attempts: 3"),
        "the shared subtree retries 3 times"
    );
    let edited = acquire.replace("num_attempts: 3", "num_attempts: 1");
    std::fs::write(dir.join("acquire.yaml"), edited).unwrap();
    let tree = std::fs::read_to_string(dir.join("hapticvis.yaml"))
        .unwrap()
        .replace(
            &format!(
                "{:?}",
                root.join("trees/common/acquire.yaml").display().to_string()
            ),
            "acquire.yaml",
        );
    std::fs::write(dir.join("hapticvis.yaml"), tree).unwrap();
    let models = root.join("models");
    let t = std::fs::read_to_string(dir.join("hapticvis.yaml"))
        .unwrap()
        .replace("../models/", &format!("{}/", models.display()));
    std::fs::write(dir.join("hapticvis.yaml"), t).unwrap();
    let exe_dir = tines_tests::build_dir();
    let mut counts = vec![];
    for path in [
        root.join("trees/hapticvis.yaml"),
        dir.join("hapticvis.yaml"),
    ] {
        let record = tines_tests::scratch_dir("record").join("r.jsonl");
        let overrides = vec![
            (
                "plate".into(),
                root.join("config/plates/plate6.yaml").display().to_string(),
            ),
            ("seed".into(), "5".into()),
            ("items".into(), "3".into()),
            ("record".into(), record.display().to_string()),
            ("services.world.config.print_summary".into(), "false".into()),
        ];
        let source = TreeSource::read(&path);
        let s = Session::open(
            &SessionOptions {
                config: Some(root.join("config/sim.yaml")),
                plugin_path: vec![exe_dir.clone()],
                overrides,
                ..Default::default()
            },
            Some(&source),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let mut l = s.compile(source).unwrap_or_else(|e| panic!("{e}"));
        s.run(
            &mut l.tree,
            &RunOptions {
                simulated_time: true,
                max_ticks: Some(60_000),
                ..Default::default()
            },
        )
        .unwrap();
        drop(l);
        drop(s);
        let lines: Vec<serde_json::Value> = std::fs::read_to_string(&record)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        counts.push(lines.len());
    }
    assert!(
        counts[1] <= 3,
        "with num_attempts 1, at most one attempt per item: {counts:?}"
    );
    assert!(
        counts[0] > counts[1],
        "the edit changed the run (3 attempts allowed gave more attempts): {counts:?}"
    );
}
