//! SPANet trials against the sim (loaded as a plugin): trees/collect_spanet.yaml tries one
//! primitive per item and records its crop, and every recorded trial's window (its start
//! to the next trial's) holds exactly the one attempt the world's experimenter record
//! judged for it, which is what labels it (tools/train/spanet_dataset.py).

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Duration;

use tines_engine::{Status, TreeSource};
use tines_host::{Session, SessionOptions};
use tines_skills::dataset::decode_jpeg;
use tines_skills::trials::{trial_image_path, trials, CROP_SIDE};

fn lib_name(stem: &str) -> String {
    format!(
        "{}{stem}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    )
}

fn plugin_dir(stem: &str) -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let deps = exe.parent()?.to_path_buf();
    let up = deps.parent()?.to_path_buf();
    [deps, up]
        .into_iter()
        .find(|d| d.join(lib_name(stem)).exists())
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn tmp(name: &str) -> PathBuf {
    tines_scratch::fresh(name)
}

#[test]
fn collect_spanet_records_trials_that_the_experimenter_record_labels() {
    let dir = tmp("collect");
    let ds = dir.join("ds");
    let record = ds.join("experimenter").join("run1.jsonl");
    fs::create_dir_all(record.parent().unwrap()).unwrap();
    let sim = plugin_dir("tines_sim").expect("libtines_sim next to the test executable");
    let skills = plugin_dir("tines_skills").expect("libtines_skills next to the test executable");
    let opts = SessionOptions {
        config: Some(repo().join("config/sim.yaml")),
        extra_plugins: vec![skills.join(lib_name("tines_skills"))],
        plugin_path: vec![skills, sim],
        overrides: [
            (
                "plate",
                repo()
                    .join("config/plates/train_a.yaml")
                    .display()
                    .to_string(),
            ),
            ("seed", "4".to_string()),
            ("items", "4".to_string()),
            ("record", record.display().to_string()),
            ("services.world.config.print_summary", "false".to_string()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect(),
    };
    let yaml = fs::read_to_string(repo().join("trees/collect_spanet.yaml"))
        .unwrap()
        .replace("../.tines/datasets/sim_spanet", &ds.display().to_string())
        .replace(
            "include: [common/acquire.yaml]",
            &format!(
                "include: [{:?}]",
                repo()
                    .join("trees/common/acquire.yaml")
                    .display()
                    .to_string()
            ),
        )
        .replace("$TINES_PLATE", "train_a")
        .replace("$TINES_SEED", "4")
        .replace("$TINES_RUN", "run1");
    let tree = dir.join("tree.yaml");
    fs::write(&tree, yaml).unwrap();
    {
        let s = Session::open(&opts, None).unwrap_or_else(|e| panic!("the sim session opens: {e}"));
        let mut loaded = s
            .compile(TreeSource::read(&tree))
            .unwrap_or_else(|e| panic!("trees/collect_spanet.yaml compiles: {e}"));
        let mut t = Duration::ZERO;
        let mut st = Status::Running;
        for _ in 0..20_000 {
            st = s.tick(&mut loaded.tree, t);
            t += Duration::from_millis(50);
            if st != Status::Running {
                break;
            }
        }
        assert_eq!(st, Status::Success, "collection clears the plate");
    } // the world writes the rest of its record when the session closes

    let ts = trials(&ds).unwrap();
    assert!(
        (2..=4).contains(&ts.len()),
        "one trial per item that was reached: {}",
        ts.len()
    );
    let attempts: Vec<serde_json::Value> = fs::read_to_string(&record)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let split = &ts[0].split;
    for (k, t) in ts.iter().enumerate() {
        let next = ts.get(k + 1).map_or(f64::INFINITY, |n| n.t_start);
        assert_eq!(&t.split, split, "a whole run goes to one split");
        assert_eq!(t.run.as_deref(), Some("run1"));
        assert_eq!(t.seed.as_deref(), Some("4"));
        assert_eq!(
            tines_feeding::SPANET_PRIMITIVES[t.action as usize],
            t.primitive
        );
        assert!(t.t_start < t.t_end, "{t:?}");
        assert_eq!(t.bbox.len(), 4);
        assert_eq!(t.pose.len(), 7);
        let jpg = fs::read(trial_image_path(&ds, &t.split, t.index)).unwrap();
        let (_, w, h) = decode_jpeg(&jpg).unwrap();
        assert_eq!((w, h), (CROP_SIDE, CROP_SIDE));
        let inside: Vec<&serde_json::Value> = attempts
            .iter()
            .filter(|a| {
                let ts = a["t_s"].as_f64().unwrap();
                t.t_start < ts && ts <= next
            })
            .collect();
        assert_eq!(
            inside.len(),
            1,
            "trial {} ({}) has one judged attempt in its window: {inside:?}",
            t.index,
            t.primitive
        );
    }
    assert_eq!(
        attempts.len(),
        ts.len(),
        "no attempt outside a recorded trial"
    );
}
