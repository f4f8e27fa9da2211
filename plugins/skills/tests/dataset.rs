//! RecordSample's dataset layout: .npy and JPEG round trips, crash safety and resumed
//! numbering, the split choice, a recording run against the sim (loaded as a plugin), and
//! the shipped models' Classify contract (when models/*.onnx exist).

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Duration;

use tines_engine::{Status, TreeSource};
use tines_host::{Session, SessionOptions};
use tines_skills::dataset::{
    choose_test, finished_runs, npy_f32, npy_i64, record_paths, DatasetReader, DatasetWriter,
    Holder, Npy, Record, Sample, LOCK, MANIFEST,
};

fn tmp(name: &str) -> PathBuf {
    // Not created: the writer creates its dataset folder.
    let d = tines_scratch::unique(name);
    let _ = fs::remove_dir_all(&d);
    d
}

/// A smooth synthetic 200×200 RGB image (JPEG-friendly) and a ramp force window.
fn synthetic(seed: u32) -> (Vec<u8>, Vec<f32>) {
    let mut px = Vec::with_capacity(200 * 200 * 3);
    for y in 0..200u32 {
        for x in 0..200u32 {
            px.extend_from_slice(&[
                (x + seed * 10) as u8,
                (y / 2 + 40) as u8,
                (200 - x / 2 - y / 4) as u8,
            ]);
        }
    }
    let f = (0..26).map(|i| i as f32 * 0.25 + seed as f32).collect();
    (px, f)
}

fn record(split: &str, label: &str) -> Record {
    run_record(split, label, "p", "1")
}

fn run_record(split: &str, label: &str, plate: &str, seed: &str) -> Record {
    Record {
        index: 0,
        split: split.into(),
        label: label.into(),
        class: 0,
        plate: Some(plate.into()),
        seed: Some(seed.into()),
        pose: vec![0.5, 0.0, 0.03, 0.0, 0.0, 0.0, 1.0],
        peak_force: None,
        time: None,
        food: None,
        item_height_mm: None,
    }
}

fn write(w: &mut DatasetWriter, split: &str, label: &str, seed: u32) -> Record {
    let (px, f) = synthetic(seed);
    w.write(
        record(split, label),
        &Sample {
            rgb: &px,
            width: 200,
            height: 200,
            force: &f,
        },
    )
    .unwrap()
}

#[test]
fn npy_header_is_v1_and_aligned() {
    let b = npy_f32(&[26], &[1.5; 26]);
    assert_eq!(&b[..8], b"\x93NUMPY\x01\x00");
    let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
    assert_eq!((10 + hlen) % 64, 0, "header padded to 64 bytes");
    let header = std::str::from_utf8(&b[10..10 + hlen]).unwrap();
    assert!(
        header.starts_with("{'descr': '<f4', 'fortran_order': False, 'shape': (26,), }"),
        "{header}"
    );
    assert!(header.ends_with('\n'));
    assert_eq!(b.len(), 10 + hlen + 26 * 4);
    let n = Npy::parse(&b).unwrap();
    assert_eq!(
        (n.descr.as_str(), n.shape.as_slice()),
        ("<f4", &[26usize][..])
    );
    assert_eq!(n.to_f32().unwrap(), vec![1.5; 26]);
    let l = Npy::parse(&npy_i64(&[1], &[2])).unwrap();
    assert_eq!(l.to_i64().unwrap(), vec![2]);
    let m = Npy::parse(&npy_f32(&[2, 3], &[0.0; 6])).unwrap();
    assert_eq!(m.shape, vec![2, 3]);
    assert!(Npy::parse(b"not numpy").is_err());
}

#[test]
fn writer_reader_round_trip() {
    let root = tmp("roundtrip");
    let mut w = DatasetWriter::open(&root).unwrap();
    let a = write(&mut w, "train", "vertical", 1);
    let b = write(&mut w, "train", "angled", 2);
    let c = write(&mut w, "test", "angled", 3);
    assert_eq!(
        (a.index, b.index, c.index),
        (0, 1, 0),
        "numbering is per split"
    );
    assert_eq!((a.class, b.class), (0, 1));
    assert!(w
        .write(
            record("val", "angled"),
            &Sample {
                rgb: &[0; 12],
                width: 2,
                height: 2,
                force: &[0.0]
            }
        )
        .is_err());
    assert!(w
        .write(
            record("train", "soft"),
            &Sample {
                rgb: &[0; 12],
                width: 2,
                height: 2,
                force: &[0.0]
            }
        )
        .is_err());
    drop(w);

    for s in ["train", "test"] {
        for sub in ["images", "force", "labels"] {
            assert!(root.join(s).join(sub).is_dir(), "{s}/{sub}");
        }
    }
    assert!(root.join("train/images/00001.jpg").is_file());
    assert!(root.join("test/labels/00000.npy").is_file());

    let r = DatasetReader::open(&root).unwrap();
    assert_eq!(r.records.len(), 3);
    assert_eq!(r.split("train").count(), 2);
    let l = r.load(r.find("train", 1).unwrap()).unwrap();
    assert_eq!(l.label_file, 2, "angled is stored 1-based as 2");
    assert_eq!(l.record.label, "angled");
    let (px, f) = synthetic(2);
    assert_eq!(l.force, f, "force window read back exactly");
    assert_eq!((l.width, l.height), (200, 200));
    let mad = l
        .rgb
        .iter()
        .zip(&px)
        .map(|(a, b)| (*a as f64 - *b as f64).abs())
        .sum::<f64>()
        / px.len() as f64;
    assert!(mad < 3.0, "JPEG keeps the image (mean abs diff {mad:.2})");
    // RGB order survives: channel means of the decoded image match the source's.
    for ch in 0..3 {
        let m = |v: &[u8]| v.iter().skip(ch).step_by(3).map(|&x| x as f64).sum::<f64>() / 40000.0;
        assert!((m(&l.rgb) - m(&px)).abs() < 2.0, "channel {ch}");
    }
    assert_eq!(r.load(r.find("train", 0).unwrap()).unwrap().label_file, 1);
}

#[test]
fn a_killed_record_is_ignored_and_numbering_resumes() {
    let root = tmp("crash");
    let mut w = DatasetWriter::open(&root).unwrap();
    write(&mut w, "train", "vertical", 1);
    write(&mut w, "train", "angled", 2);
    write(&mut w, "test", "vertical", 3);
    drop(w);

    // A crash while writing train record 2: its image is in place, its force file only as
    // a temporary, no label, and a torn manifest line (no newline).
    let (img, force, label) = record_paths(&root, "train", 2);
    fs::write(&img, b"garbage, half a jpeg").unwrap();
    fs::write(force.with_file_name(".00002.npy.tmp"), b"\x93NUMPY").unwrap();
    assert!(!label.exists());
    let mut m = fs::OpenOptions::new()
        .append(true)
        .open(root.join(MANIFEST))
        .unwrap();
    use std::io::Write;
    m.write_all(br#"{"index":2,"split":"train","label":"ang"#)
        .unwrap();
    drop(m);

    // The reader sees only the complete records.
    let r = DatasetReader::open(&root).unwrap();
    assert_eq!(r.records.len(), 3);
    assert!(r.find("train", 2).is_none());
    for rec in &r.records {
        r.load(rec).unwrap();
    }

    // A resumed writer continues after the last complete record and overwrites the leftovers.
    let mut w = DatasetWriter::open(&root).unwrap();
    assert_eq!((w.next_index("train"), w.next_index("test")), (2, 1));
    assert!(
        !force.with_file_name(".00002.npy.tmp").exists(),
        "temporaries cleaned up"
    );
    let text = fs::read_to_string(root.join(MANIFEST)).unwrap();
    assert!(
        text.ends_with('\n') && text.lines().count() == 3,
        "torn line dropped: {text:?}"
    );
    let rec = write(&mut w, "train", "angled", 4);
    assert_eq!(rec.index, 2);
    write(&mut w, "test", "angled", 5);
    drop(w);

    let r = DatasetReader::open(&root).unwrap();
    assert_eq!(r.records.len(), 5);
    let l = r.load(r.find("train", 2).unwrap()).unwrap();
    assert_eq!(l.force, synthetic(4).1);
    assert_eq!(l.label_file, 2);
    assert_eq!(r.find("test", 1).unwrap().label, "angled");
    // Every manifest line parses as JSON with the documented fields.
    for line in fs::read_to_string(root.join(MANIFEST)).unwrap().lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        for k in ["index", "split", "label", "class", "plate", "seed", "pose"] {
            assert!(v.get(k).is_some(), "{k} in {line}");
        }
        assert!(v.get("food").is_none(), "food only when known");
    }
}

#[test]
fn split_choice_is_deterministic_and_near_the_fraction() {
    let draws: Vec<bool> = (0..5000)
        .map(|n| choose_test(0, "plate", "3", n, 0.2))
        .collect();
    let again: Vec<bool> = (0..5000)
        .map(|n| choose_test(0, "plate", "3", n, 0.2))
        .collect();
    assert_eq!(draws, again);
    let frac = draws.iter().filter(|t| **t).count() as f64 / 5000.0;
    assert!((frac - 0.2).abs() < 0.03, "test fraction {frac}");
    let other: Vec<bool> = (0..5000)
        .map(|n| choose_test(0, "plate", "4", n, 0.2))
        .collect();
    assert_ne!(draws, other, "another seed, another split");
    assert!((0..100).all(|n| !choose_test(0, "p", "s", n, 0.0)));
    assert!((0..100).all(|n| choose_test(0, "p", "s", n, 1.0)));
}

// ---- through the host, with the sim ---------------------------------------------------------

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

fn sim_session(items: &str) -> Session {
    let sim = plugin_dir("tines_sim").expect("libtines_sim next to the test executable");
    let skills = plugin_dir("tines_skills").expect("libtines_skills next to the test executable");
    let mut path = vec![skills.clone(), sim];
    let mut extra = vec![skills.join(lib_name("tines_skills"))];
    if let Some(l) = plugin_dir("tines_learned") {
        // Trees compiled in an open session use the plugins it loaded.
        extra.push(l.join(lib_name("tines_learned")));
        path.push(l);
    }
    let plate = repo().join("config/plates/train_hard_soft.yaml");
    let opts = SessionOptions {
        config: Some(repo().join("config/sim.yaml")),
        extra_plugins: extra,
        plugin_path: path,
        overrides: [
            ("plate", plate.display().to_string()),
            ("seed", "5".to_string()),
            ("items", items.to_string()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect(),
    };
    Session::open(&opts, None).unwrap_or_else(|e| panic!("the sim session opens: {e}"))
}

fn run_tree(s: &Session, dir: &Path, yaml: &str, max_ticks: usize) -> Status {
    fs::create_dir_all(dir).unwrap();
    let p = dir.join("tree.yaml");
    fs::write(&p, yaml).unwrap();
    let mut loaded = s
        .compile(TreeSource::read(&p))
        .unwrap_or_else(|e| panic!("tree compiles: {e}"));
    let mut t = Duration::ZERO;
    for _ in 0..max_ticks {
        let st = s.tick(&mut loaded.tree, t);
        t += Duration::from_millis(50);
        if st != Status::Running {
            return st;
        }
    }
    Status::Running
}

#[test]
fn collect_tree_records_every_item_of_a_small_plate() {
    let s = sim_session("3");
    let dir = tmp("collect");
    // trees/collect.yaml itself, pointed at a scratch dataset (its include made absolute).
    let yaml = fs::read_to_string(repo().join("trees/collect.yaml")).unwrap();
    let ds = dir.join("ds");
    let yaml = yaml
        .replace(
            "${TINES_DATASET:-../.tines/datasets/sim_train}",
            &ds.display().to_string(),
        )
        .replace("$TINES_PLATE", "train_hard_soft")
        .replace("$TINES_SEED", "5")
        .replace(
            "include: [common/acquire.yaml]",
            &format!(
                "include: [{}]",
                repo().join("trees/common/acquire.yaml").display()
            ),
        );
    assert_eq!(
        run_tree(&s, &dir, &yaml, 4000),
        Status::Success,
        "collection clears the plate"
    );
    let r = DatasetReader::open(&ds).unwrap();
    let plate = fs::read_to_string(repo().join("config/plates/train_hard_soft.yaml")).unwrap();
    let runs = finished_runs(&ds);
    assert_eq!(runs.len(), 1, "the run is marked finished");
    assert_eq!(
        (
            runs[0].plate.as_str(),
            runs[0].seed.as_str(),
            runs[0].records
        ),
        ("train_hard_soft", "5", r.records.len() as u64)
    );
    assert!(
        (2..=3).contains(&r.records.len()),
        "one record per probed item: {}",
        r.records.len()
    );
    for rec in &r.records {
        let l = r.load(rec).unwrap();
        assert_eq!(l.force.len(), 26);
        assert_eq!((l.width, l.height), (200, 200));
        assert!(["vertical", "angled"].contains(&rec.label.as_str()));
        assert_eq!(l.label_file, rec.class as i64 + 1);
        assert_eq!(rec.pose.len(), 7);
        // The world's annotation names the food and its height (metadata, like the label).
        let food = rec
            .food
            .as_deref()
            .expect("the sim's annotator names the food");
        assert!(
            plate.contains(&format!("{{food: {food},")),
            "{food} is on the plate"
        );
        let h = rec.item_height_mm.expect("and the item's height");
        assert!((1.0..80.0).contains(&h), "{food} {h} mm high");
    }
}

/// The models shipped in models/ (if any) load under the Classify contract: the learned
/// plugin checks inputs `image` [N,3,200,200] / `haptic` [N,1,26] and output `logits`
/// [N,2] when the tree is compiled. Skips (passes) when none is shipped, or when ONNX
/// Runtime is not set up (tools/setup-onnxruntime).
#[test]
fn shipped_models_pass_the_classify_contract() {
    let models: Vec<(&str, &str)> = [
        ("hapticvisualnet.onnx", "both"),
        ("haptic_only.onnx", "haptic"),
        ("vision_only.onnx", "vision"),
    ]
    .into_iter()
    .filter(|(m, _)| repo().join("models").join(m).exists())
    .collect();
    if models.is_empty() {
        eprintln!("skipped: no trained model in models/");
        return;
    }
    if !repo().join(".tines/onnxruntime").exists() && std::env::var_os("ORT_DYLIB_PATH").is_none() {
        eprintln!("skipped: ONNX Runtime not set up (tools/setup-onnxruntime)");
        return;
    }
    assert!(
        plugin_dir("tines_learned").is_some(),
        "libtines_learned is built next to the tests (a dev-dependency)"
    );
    let s = sim_session("1");
    for (m, inputs) in models {
        let size = fs::metadata(repo().join("models").join(m)).unwrap().len();
        assert!(size <= 25 << 20, "{m} is {size} bytes, over 25 MB");
        let dir = tmp("contract");
        let yaml = format!(
            "plugins: [learned]\ntrees:\n  t:\n    Classify: {{ image: \"{{image}}\", haptic: \"{{fw}}\", model: {}, inputs: {inputs}, primitive: \"{{p}}\" }}\n",
            repo().join("models").join(m).display()
        );
        fs::create_dir_all(&dir).unwrap();
        let p = dir.join("tree.yaml");
        fs::write(&p, yaml).unwrap();
        if let Err(e) = s.compile(TreeSource::read(&p)) {
            panic!("{m} fails the Classify contract: {e}");
        }
    }
}

fn write_run(w: &mut DatasetWriter, plate: &str, seed: &str, k: u32) -> Record {
    let (px, f) = synthetic(k);
    w.write(
        run_record("train", "vertical", plate, seed),
        &Sample {
            rgb: &px,
            width: 200,
            height: 200,
            force: &f,
        },
    )
    .unwrap()
}

#[test]
fn a_second_writer_is_refused_naming_the_holder() {
    let root = tmp("lock");
    let w = DatasetWriter::open(&root).unwrap();
    let holder: Holder =
        serde_json::from_str(fs::read_to_string(root.join(LOCK)).unwrap().trim()).unwrap();
    assert_eq!(holder.pid, std::process::id());
    assert!(!holder.host.is_empty() && !holder.command.is_empty());
    let e = DatasetWriter::open(&root)
        .err()
        .expect("a second writer is refused");
    assert!(
        e.contains("is being written by")
            && e.contains(&format!("pid {}", std::process::id()))
            && e.contains(&holder.host),
        "{e}"
    );
    drop(w);
    assert_eq!(
        fs::read_to_string(root.join(LOCK)).unwrap(),
        "",
        "released cleanly: the lock file is emptied, never deleted"
    );
    DatasetWriter::open(&root).expect("free again once the first is closed");
}

#[test]
fn a_lock_left_by_a_dead_writer_is_taken_over() {
    let root = tmp("stale-lock");
    fs::create_dir_all(&root).unwrap();
    // What a writer killed with -9 leaves: its line, but no flock (the kernel dropped it).
    let dead = Holder {
        pid: 999_999,
        host: "elsewhere".into(),
        command: "tines run trees/collect.yaml".into(),
        since: 1.0,
    };
    fs::write(
        root.join(LOCK),
        serde_json::to_string(&dead).unwrap() + "\n",
    )
    .unwrap();
    let _w = DatasetWriter::open(&root).expect("a dead writer's lock is taken over");
    let now: Holder =
        serde_json::from_str(fs::read_to_string(root.join(LOCK)).unwrap().trim()).unwrap();
    assert_eq!(
        now.pid,
        std::process::id(),
        "the lock now names this writer"
    );
}

#[test]
fn a_killed_run_is_recorded_again_without_duplicates_and_a_finished_one_is_refused() {
    let root = tmp("runs");
    let mut w = DatasetWriter::open(&root).unwrap();
    assert_eq!(w.begin_run("a", "0").unwrap(), 0);
    write_run(&mut w, "a", "0", 1);
    assert_eq!(w.finish_run().unwrap().records, 1);
    w.begin_run("b", "0").unwrap();
    write_run(&mut w, "b", "0", 2);
    write_run(&mut w, "b", "0", 3);
    drop(w); // killed before the run finished
    let before = fs::read_to_string(root.join(MANIFEST)).unwrap();
    let first_line = before.lines().next().unwrap().to_string();

    let mut w = DatasetWriter::open(&root).unwrap();
    let e = w.begin_run("a", "0").unwrap_err();
    assert!(
        e.contains("already recorded") && e.contains("1 records"),
        "{e}"
    );
    assert_eq!(
        w.begin_run("b", "0").unwrap(),
        2,
        "the killed run's records are dropped"
    );
    assert_eq!(
        w.next_index("train"),
        1,
        "numbering continues after the kept records"
    );
    let (img, force, label) = record_paths(&root, "train", 2);
    assert!(
        !img.exists() && !force.exists() && !label.exists(),
        "their files are deleted"
    );
    let text = fs::read_to_string(root.join(MANIFEST)).unwrap();
    assert_eq!(
        text,
        format!("{first_line}\n"),
        "kept lines unchanged, byte for byte"
    );
    write_run(&mut w, "b", "0", 2);
    write_run(&mut w, "b", "0", 3);
    assert_eq!(w.finish_run().unwrap().records, 2);
    drop(w);
    let r = DatasetReader::open(&root).unwrap();
    let idx: Vec<u64> = r.records.iter().map(|r| r.index).collect();
    assert_eq!(idx, vec![0, 1, 2], "each record once: {idx:?}");
    assert_eq!(
        r.load(r.find("train", 2).unwrap()).unwrap().force,
        synthetic(3).1
    );
    let runs = finished_runs(&root);
    assert_eq!(runs.len(), 2);
    assert!(DatasetWriter::open(&root)
        .unwrap()
        .begin_run("b", "0")
        .is_err());
    // A dataset from before run tracking: no run is started in it, nothing is dropped.
    fs::remove_file(root.join("runs.jsonl")).unwrap();
    let e = DatasetWriter::open(&root)
        .unwrap()
        .begin_run("b", "0")
        .unwrap_err();
    assert!(e.contains("before runs were tracked"), "{e}");
    assert_eq!(DatasetReader::open(&root).unwrap().records.len(), 3);
}
