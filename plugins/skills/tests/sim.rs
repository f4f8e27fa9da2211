//! The skills against the simulated world, loaded as a plugin (`libtines_sim.so`) through
//! `tines_host::Session` with `config/sim.yaml`: never as a Rust dependency. Each test
//! prints a skip message and passes when the sim plugin has not been built.

use std::path::{Path, PathBuf};
use std::time::Duration;

use tines_engine::{Status, TreeSource};
use tines_host::{Session, SessionOptions};

fn lib_name(stem: &str) -> String {
    format!(
        "{}{stem}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    )
}

/// The directory holding `lib<stem>.so`: next to the test executable or one above.
fn plugin_dir(stem: &str) -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let deps = exe.parent()?.to_path_buf();
    let up = deps.parent()?.to_path_buf();
    [deps, up]
        .into_iter()
        .find(|d| d.join(lib_name(stem)).exists())
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A session with the sim on plate1, or None (after printing why) when it cannot be had.
fn session(test: &str) -> Option<Session> {
    session_with(test, &[])
}

/// Like [`session`], with more config overrides (e.g. `("items", "2")`).
fn session_with(test: &str, extra: &[(&str, &str)]) -> Option<Session> {
    let plate = repo()
        .join("config/plates/plate1.yaml")
        .canonicalize()
        .unwrap();
    session_on(test, &plate, 1, extra)
}

/// A session with the sim on `plate` (a plate file) and `seed`.
fn session_on(test: &str, plate: &Path, seed: u64, extra: &[(&str, &str)]) -> Option<Session> {
    // cargo builds both cdylibs for these tests (tines-sim is a dev-dependency for that
    // reason alone), so a missing one is a build problem, not a reason to skip.
    let sim = plugin_dir("tines_sim").unwrap_or_else(|| {
        panic!(
            "{test}: {} not found next to the test executable",
            lib_name("tines_sim")
        )
    });
    let skills = plugin_dir("tines_skills").unwrap_or_else(|| {
        panic!(
            "{test}: {} not found next to the test executable",
            lib_name("tines_skills")
        )
    });
    let cfg = repo().join("config/sim.yaml");
    let opts = SessionOptions {
        config: Some(cfg),
        extra_plugins: vec![skills.join(lib_name("tines_skills"))],
        plugin_path: vec![skills, sim],
        overrides: [
            ("plate".to_string(), plate.display().to_string()),
            ("seed".to_string(), seed.to_string()),
        ]
        .into_iter()
        .chain(extra.iter().map(|(k, v)| (k.to_string(), v.to_string())))
        .collect(),
    };
    match Session::open(&opts, None) {
        Ok(s) => Some(s),
        Err(e) => panic!("the sim session opens: {e}"),
    }
}

fn tree_file(name: &str, yaml: &str) -> PathBuf {
    let p = tines_scratch::unique(name).join("tree.yaml");
    std::fs::write(&p, yaml).unwrap();
    p
}

thread_local! {
    /// The engine clock of this test's session: the world only moves forward, so every
    /// tree of a test continues from the time the previous one ended.
    static CLOCK: std::cell::Cell<Duration> = const { std::cell::Cell::new(Duration::ZERO) };
}

struct Run {
    loaded: tines_engine::Loaded,
    t: Duration,
}

impl Run {
    fn new(s: &Session, name: &str, yaml: &str) -> Run {
        let p = tree_file(name, yaml);
        let loaded = s
            .compile(TreeSource::read(&p))
            .unwrap_or_else(|e| panic!("tree compiles: {e}"));
        Run {
            loaded,
            t: CLOCK.with(|c| c.get()),
        }
    }

    /// Ticks at 20 Hz of engine time until the tree finishes; returns the status and ticks.
    fn until_done(&mut self, s: &Session, max_ticks: usize) -> (Status, usize) {
        for n in 1..=max_ticks {
            let st = s.tick(&mut self.loaded.tree, self.t);
            self.t += Duration::from_millis(50);
            CLOCK.with(|c| c.set(self.t));
            if st != Status::Running {
                return (st, n);
            }
        }
        (Status::Running, max_ticks)
    }

    fn f64(&self, key: &str) -> Option<f64> {
        self.loaded
            .tree
            .blackboard()
            .get_by_name(key)
            .and_then(|v| v.as_f64())
    }

    fn int(&self, key: &str) -> Option<i64> {
        self.loaded
            .tree
            .blackboard()
            .get_by_name(key)
            .and_then(|v| v.as_int())
    }
}

fn list(v: &[f64]) -> String {
    format!(
        "[{}]",
        v.iter()
            .map(|x| format!("{x}"))
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// Detections of the first frame, as lists of numbers.
fn detections(s: &Session) -> Vec<Vec<f64>> {
    let mut r = Run::new(
        s,
        "det",
        "plugins: [skills]\ntrees:\n  t:\n    Detect: { items: \"{items}\", count: \"{count}\" }\n",
    );
    assert_eq!(r.until_done(s, 1).0, Status::Success);
    let n = r.int("count").unwrap();
    let bb = r.loaded.tree.blackboard();
    let items = bb.get_by_name("items").expect("items written");
    let out: Vec<Vec<f64>> = items
        .as_list()
        .unwrap()
        .iter()
        .map(|i| {
            i.as_list()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(out.len() as i64, n);
    out
}

#[test]
fn detect_finds_about_ten_items_on_plate1() {
    let Some(s) = session("detect_finds_about_ten_items_on_plate1") else {
        return;
    };
    let d = detections(&s);
    eprintln!("detected {} items: {d:?}", d.len());
    assert!(
        (7..=12).contains(&d.len()),
        "plate1 holds 10 items; detected {}",
        d.len()
    );
    for i in &d {
        assert_eq!(i.len(), 7);
        assert!(i[0] < i[2] && i[1] < i[3] && (0.0..=1.0).contains(&i[4]));
    }
}

#[test]
fn skewering_poses_lie_on_the_plate_within_their_items() {
    let Some(s) = session("skewering_poses_lie_on_the_plate_within_their_items") else {
        return;
    };
    for item in detections(&s).iter().take(4) {
        let yaml = format!("plugins: [skills]\ntrees:\n  t:\n    SkeweringPose: {{ item: {}, point: \"{{point}}\", plate_z: \"{{plate_z}}\", roll: \"{{roll}}\" }}\n", list(item));
        let mut r = Run::new(&s, "pose", &yaml);
        assert_eq!(r.until_done(&s, 1).0, Status::Success);
        let bb = r.loaded.tree.blackboard();
        let p: Vec<f64> = bb
            .get_by_name("point")
            .unwrap()
            .as_list()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let pz = r.f64("plate_z").unwrap();
        eprintln!(
            "item {item:?}: point {p:?}, plate_z {pz:.4}, roll {:?}",
            r.f64("roll")
        );
        assert!(
            (pz - 0.02).abs() < 0.003,
            "plate surface at 0.02 m, estimated {pz}"
        );
        assert!((p[0] - 0.5).hypot(p[1]) < 0.11, "point {p:?} on the plate");
        assert!(
            p[2] > pz + 0.001 && p[2] < pz + 0.05,
            "point {p:?} on top of an item"
        );
    }
}

#[test]
fn probe_windows_differ_between_items() {
    let Some(s) = session("probe_windows_differ_between_items") else {
        return;
    };
    let mut peaks = Vec::new();
    for item in detections(&s).iter().take(5) {
        let yaml = format!(
            "plugins: [skills]\ntrees:\n  t:\n    Sequence:\n      - SkeweringPose: {{ item: {}, pose: \"{{pose}}\" }}\n      - MoveTo: {{ pose: \"{{pose}}\", height: 0.05 }}\n      - Probe: {{ pose: \"{{pose}}\", force_window: \"{{w}}\", image: \"{{img}}\", peak_force: \"{{peak}}\", contact_z: \"{{cz}}\" }}\n      - MoveTo: {{ pose: \"{{pose}}\", height: 0.08 }}\n",
            list(item)
        );
        let mut r = Run::new(&s, "probe", &yaml);
        let (st, n) = r.until_done(&s, 400);
        eprintln!(
            "item {item:?}: {st:?} after {n} ticks, peak {:?} N, contact_z {:?}",
            r.f64("peak"),
            r.f64("cz")
        );
        if st == Status::Success {
            peaks.push(r.f64("peak").unwrap());
        }
    }
    assert!(peaks.len() >= 3, "most probes succeed: {peaks:?}");
    let (lo, hi) = (
        peaks.iter().cloned().fold(f64::INFINITY, f64::min),
        peaks.iter().cloned().fold(0.0, f64::max),
    );
    assert!(
        hi > 2.0 * lo,
        "hard and soft items give different windows: peaks {peaks:?}"
    );
}

#[test]
fn force_guard_stops_a_motion_into_the_plate() {
    let Some(s) = session("force_guard_stops_a_motion_into_the_plate") else {
        return;
    };
    let yaml = "plugins: [skills]\ntrees:\n  t:\n    Sequence:\n      - MoveTo: { pose: [0.5, 0.09, 0.02, 0, 0, 0, 1], height: 0.03 }\n      - MoveTo: { pose: [0.5, 0.09, 0.02, 0, 0, 0, 1], height: -0.02, speed: 0.05, force_limit: 5.0 }\n";
    let mut r = Run::new(&s, "guard", yaml);
    let (st, n) = r.until_done(&s, 400);
    assert_eq!(st, Status::Failure, "the guarded move into the plate fails");
    assert!(
        n < 200,
        "it fails on the guard, not on a timeout ({n} ticks)"
    );
}

#[test]
fn a_tree_edit_changes_the_primitive_without_rebuild() {
    let Some(s) = session("a_tree_edit_changes_the_primitive_without_rebuild") else {
        return;
    };
    let mut ticks = Vec::new();
    for prim in ["vertical", "angled"] {
        // Detect again each time: the first skewer may have carried its item away.
        let item = detections(&s)[0].clone();
        let yaml = format!(
            "plugins: [skills]\ntrees:\n  t:\n    Sequence:\n      - SkeweringPose: {{ item: {}, pose: \"{{pose}}\", plate_z: \"{{pz}}\" }}\n      - MoveTo: {{ pose: \"{{pose}}\", height: 0.05 }}\n      - Skewer: {{ pose: \"{{pose}}\", plate_z: \"{{pz}}\", primitive: {prim} }}\n",
            list(&item)
        );
        let mut r = Run::new(&s, prim, &yaml);
        let (st, n) = r.until_done(&s, 400);
        eprintln!("{prim}: {st:?} after {n} ticks");
        assert_eq!(st, Status::Success);
        ticks.push(n);
        // Lift off again for the next variant.
        let mut up = Run::new(&s, "up", "plugins: [skills]\ntrees:\n  t:\n    MoveTo: { pose: [0.32, 0.22, 0.15, 0, 0, 0, 1], height: 0.0 }\n");
        up.until_done(&s, 400);
    }
    assert!(
        ticks[1] > ticks[0],
        "the angled skewer (0.08 m/s, tilting) takes longer than the vertical one: {ticks:?}"
    );
}

#[test]
fn the_fixed_skewers_move_as_the_named_primitives() {
    // VerticalSkewer and AngledSkewer with their defaults are Skewer's `vertical` and
    // `angled`: on the same world, the same item, they take the same ticks.
    for (fixed, named) in [
        ("VerticalSkewer: {", "Skewer: { primitive: vertical,"),
        ("AngledSkewer: {", "Skewer: { primitive: angled,"),
    ] {
        let mut ticks = Vec::new();
        for node in [fixed, named] {
            let Some(s) = session("the_fixed_skewers_move_as_the_named_primitives") else {
                return;
            };
            let item = detections(&s)[0].clone();
            let yaml = format!(
                "plugins: [skills]\ntrees:\n  t:\n    Sequence:\n      - SkeweringPose: {{ item: {}, pose: \"{{pose}}\", plate_z: \"{{pz}}\" }}\n      - MoveTo: {{ pose: \"{{pose}}\", height: 0.05 }}\n      - {node} pose: \"{{pose}}\", plate_z: \"{{pz}}\" }}\n",
                list(&item)
            );
            let (st, n) = Run::new(&s, "skewer", &yaml).until_done(&s, 400);
            assert_eq!(st, Status::Success, "{node}");
            ticks.push(n);
        }
        assert_eq!(ticks[0], ticks[1], "`{fixed}` and `{named}` tick alike");
    }
}

#[test]
fn servo_brings_the_tines_over_the_item() {
    let Some(s) = session("servo_brings_the_tines_over_the_item") else {
        return;
    };
    let item = detections(&s)[0].clone();
    let yaml = format!(
        "plugins: [skills]\ntrees:\n  t:\n    Sequence:\n      - SkeweringPose: {{ item: {}, pose: \"{{pose}}\", plate_z: \"{{pz}}\" }}\n      - MoveTo: {{ pose: \"{{pose}}\", height: 0.05 }}\n      - Servo: {{ pose: \"{{pose}}\", plate_z: \"{{pz}}\", corrected: \"{{c}}\", error_px: \"{{e}}\", strict: true }}\n",
        list(&item)
    );
    let mut r = Run::new(&s, "servo", &yaml);
    let (st, n) = r.until_done(&s, 600);
    assert_eq!(
        st,
        Status::Success,
        "servo converges (strict) after {n} ticks"
    );
    assert!(
        r.f64("e").unwrap() <= 3.0,
        "within the default 3 px tolerance: {:?}",
        r.f64("e")
    );
}

#[test]
fn spanet_choose_picks_one_of_the_six_primitives() {
    let Some(s) = session("spanet_choose_picks_one_of_the_six_primitives") else {
        return;
    };
    let six = [
        "vertical_0",
        "vertical_90",
        "tilted_vertical_0",
        "tilted_vertical_90",
        "tilted_angled_0",
        "tilted_angled_90",
    ];
    for item in detections(&s).iter().take(4) {
        let yaml = format!("plugins: [skills]\ntrees:\n  t:\n    SpanetChoose: {{ item: {}, primitive: \"{{p}}\" }}\n", list(item));
        let mut r = Run::new(&s, "spanet", &yaml);
        assert_eq!(r.until_done(&s, 1).0, Status::Success);
        let p = r
            .loaded
            .tree
            .blackboard()
            .get_by_name("p")
            .unwrap()
            .as_str()
            .unwrap()
            .to_string();
        assert!(six.contains(&p.as_str()), "{p}");
    }
}

#[test]
fn on_fork_sees_an_empty_fork_as_empty() {
    let Some(s) = session("on_fork_sees_an_empty_fork_as_empty") else {
        return;
    };
    let mut r = Run::new(&s, "onfork", "plugins: [skills]\ntrees:\n  t:\n    Sequence:\n      - MoveTo: { pose: [0.32, 0.22, 0.15, 0, 0, 0, 1], height: 0.0 }\n      - OnFork: { hold: 1.0, fraction: \"{f}\" }\n");
    let (st, n) = r.until_done(&s, 400);
    assert_eq!(
        st,
        Status::Failure,
        "nothing on the fork ({n} ticks, share {:?})",
        r.f64("f")
    );
    assert!(
        n >= 20,
        "the hold keeps it RUNNING for a second of engine time first ({n} ticks)"
    );
}

#[test]
fn remove_item_asks_the_operator_and_the_plate_has_one_item_less() {
    let Some(s) = session_with(
        "remove_item_asks_the_operator_and_the_plate_has_one_item_less",
        &[("items", "2")],
    ) else {
        return;
    };
    let before = detections(&s);
    assert_eq!(before.len(), 2, "two items on the plate: {before:?}");
    let yaml = format!(
        "plugins: [skills]\ntrees:\n  t:\n    Sequence:\n      - TareSensor: {{}}\n      - SkeweringPose: {{ item: {}, pose: \"{{pose}}\" }}\n      - RemoveItem: {{ pose: \"{{pose}}\" }}\n",
        list(&before[0])
    );
    let mut r = Run::new(&s, "remove", &yaml);
    assert_eq!(r.until_done(&s, 10).0, Status::Success);
    let after = detections(&s);
    assert_eq!(after.len(), 1, "the operator took one away: {after:?}");
}

/// A writer into a shared buffer, for capturing what the engine logs.
#[derive(Clone, Default)]
struct Captured(std::sync::Arc<std::sync::Mutex<Vec<u8>>>);

impl std::io::Write for Captured {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Runs `f` and returns what it returned and the engine's log meanwhile (failure reasons
/// are its `failed: …` warnings).
fn logged<R>(f: impl FnOnce() -> R) -> (R, String) {
    let buf = Captured::default();
    let w = buf.clone();
    let sub = tracing_subscriber::fmt()
        .with_ansi(false)
        .with_max_level(tracing::Level::WARN)
        .with_writer(move || w.clone())
        .finish();
    let r = tracing::subscriber::with_default(sub, f);
    let text = String::from_utf8_lossy(&buf.0.lock().unwrap()).into_owned();
    (r, text)
}

#[test]
fn a_stall_during_the_probes_approach_is_noticed_within_stale_after() {
    // The stream dies 10 s in, while the probe descends slowly (0.2 cm/s) to its start
    // point: the approach's own check must notice it, not the tare 40 s later. The approach
    // is unguarded here so that the robot's guard (which also watches the stream) does not
    // stop the motion first.
    let Some(s) = session_with(
        "a_stall_during_the_probes_approach_is_noticed_within_stale_after",
        &[("services.ft.config.stop_streaming_at", "10.0")],
    ) else {
        return;
    };
    let yaml = "plugins: [skills]\ntrees:\n  t:\n    Sequence:\n      - MoveTo: { pose: [0.5, 0.09, 0.02, 0, 0, 0, 1], height: 0.10 }\n      - Probe: { pose: [0.5, 0.09, 0.02, 0, 0, 0, 1], approach_speed: 0.002, force_limit: 0, stale_after: 0.5, force_window: \"{w}\", image: \"{img}\" }\n";
    let mut r = Run::new(&s, "stall", yaml);
    let ((st, _), log) = logged(|| r.until_done(&s, 2000));
    assert_eq!(st, Status::Failure, "{log}");
    let t = r.t.as_secs_f64() - 0.05;
    assert!(
        t > 10.0 && t <= 10.0 + 0.5 + 0.05,
        "failed at {t} s, the stream died at 10 s: {log}"
    );
    assert!(
        log.contains("Probe") && log.contains("F/T") && log.contains("old"),
        "the reason names the stale sensor: {log}"
    );
}

#[test]
fn a_stale_sensor_fails_tare_health_and_every_guarded_motion() {
    let Some(s) = session_with(
        "a_stale_sensor_fails_tare_health_and_every_guarded_motion",
        &[("services.ft.config.stop_streaming_at", "1.0")],
    ) else {
        return;
    };
    let mut fresh = Run::new(&s, "fresh", "plugins: [skills]\ntrees:\n  t:\n    Sequence:\n      - SensorHealthy: {}\n      - TareSensor: {}\n");
    assert_eq!(fresh.until_done(&s, 1).0, Status::Success);
    // Let the stream die: 2 s of ticks.
    let mut wait = Run::new(
        &s,
        "wait",
        "plugins: [skills]\ntrees:\n  t:\n    Sequence:\n      - OnFork: { hold: 2.0 }\n",
    );
    let _ = wait.until_done(&s, 100);
    for (what, node) in [
        ("health", "SensorHealthy: {}"),
        ("tare", "TareSensor: {}"),
        (
            "guarded move",
            "MoveTo: { pose: [0.32, 0.22, 0.15, 0, 0, 0, 1], height: 0.0 }",
        ),
    ] {
        let yaml = format!("plugins: [skills]\ntrees:\n  t:\n    {node}\n");
        let mut r = Run::new(&s, "stale", &yaml);
        let ((st, n), log) = logged(|| r.until_done(&s, 10));
        assert_eq!((st, n), (Status::Failure, 1), "{what}: {log}");
        assert!(
            log.contains("stale") || log.contains("Stale"),
            "{what}: {log}"
        );
    }
    // An unguarded move is still possible (backing away by hand-set limits).
    let mut r = Run::new(&s, "unguarded", "plugins: [skills]\ntrees:\n  t:\n    MoveTo: { pose: [0.32, 0.22, 0.15, 0, 0, 0, 1], height: 0.01, force_limit: 0 }\n");
    assert_eq!(r.until_done(&s, 400).0, Status::Success);
}

/// The main job (trees/hapticvis.yaml, learned plugin included) on plate1 cut to 2 items,
/// with `extra` overrides; returns its status and the engine's warnings.
fn main_job(test: &str, extra: &[(&str, &str)]) -> (Status, String) {
    let learned = plugin_dir("tines_learned")
        .unwrap_or_else(|| panic!("{test}: {} not built", lib_name("tines_learned")));
    let sim = plugin_dir("tines_sim").unwrap();
    let skills = plugin_dir("tines_skills").unwrap();
    let plate = repo().join("config/plates/plate1.yaml");
    let opts = SessionOptions {
        config: Some(repo().join("config/sim.yaml")),
        extra_plugins: vec![
            skills.join(lib_name("tines_skills")),
            learned.join(lib_name("tines_learned")),
        ],
        plugin_path: vec![skills, sim, learned],
        overrides: [
            ("plate", plate.display().to_string()),
            ("seed", "0".to_string()),
            ("items", "2".to_string()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .chain(extra.iter().map(|(k, v)| (k.to_string(), v.to_string())))
        .collect(),
    };
    let tree = repo().join("trees/hapticvis.yaml");
    let source = TreeSource::read(&tree);
    let s = Session::open(&opts, Some(&source)).unwrap_or_else(|e| panic!("{test}: {e}"));
    let mut loaded = s.compile(source).unwrap_or_else(|e| panic!("{test}: {e}"));
    let ro = tines_engine::run::RunOptions {
        simulated_time: true,
        max_ticks: Some(20_000),
        ..Default::default()
    };
    let (report, log) = logged(|| s.run(&mut loaded.tree, &ro).unwrap());
    match report.outcome {
        tines_engine::run::RunOutcome::Finished(st) => (st, log),
        o => panic!("{test}: the main job did not finish: {o:?}"),
    }
}

#[test]
fn the_main_job_with_a_dead_sensor_ends_failure_naming_it() {
    let (alive, log) = main_job("alive", &[]);
    assert_eq!(alive, Status::Success, "with a live sensor: {log}");
    let (dead, log) = main_job("dead", &[("services.ft.config.stop_streaming_at", "3.0")]);
    assert_eq!(dead, Status::Failure, "the sensor died 3 s in: {log}");
    let last = log.lines().last().unwrap_or_default();
    assert!(
        last.contains("SensorHealthy") && last.contains("Stale"),
        "the run's last failure names the dead sensor: {last}"
    );
    assert!(
        !log.contains("operator removes the item"),
        "no item is removed for attempts the dead sensor failed: {log}"
    );
}

#[test]
fn the_probe_bottoms_out_on_a_thin_banana_slice_inside_its_window() {
    // The paper's probe (Sec. 4.1): the tines go through a thin banana slice and meet the
    // plate while the 26 samples are recorded, so it reads hard; a thick slice reads soft.
    // The slice's thickness is what the overhead depth says (skewering point over plate).
    let dir = tines_scratch::fresh("banana");
    let plate = dir.join("banana.yaml");
    std::fs::write(
        &plate,
        "name: banana\nitems: 1\nfoods:\n  - {food: banana, count: 1}\n",
    )
    .unwrap();
    let (mut thin, mut thick) = (0, 0);
    for seed in 0..9 {
        let Some(s) = session_on("banana", &plate, seed, &[]) else {
            return;
        };
        let det = detections(&s);
        let Some(item) = det.first() else {
            continue;
        };
        let yaml = format!(
            "plugins: [skills]\ntrees:\n  t:\n    Sequence:\n      - SkeweringPose: {{ item: {}, pose: \"{{pose}}\", point: \"{{point}}\", plate_z: \"{{plate_z}}\" }}\n      - MoveTo: {{ pose: \"{{pose}}\", height: 0.05 }}\n      - Probe: {{ pose: \"{{pose}}\", force_window: \"{{w}}\", peak_force: \"{{peak}}\" }}\n",
            list(item)
        );
        let mut r = Run::new(&s, "banana", &yaml);
        let (st, _) = r.until_done(&s, 400);
        if st != Status::Success {
            continue;
        }
        let bb = r.loaded.tree.blackboard();
        let top = bb.get_by_name("point").unwrap().as_list().unwrap()[2]
            .as_f64()
            .unwrap();
        let h = top - r.f64("plate_z").unwrap();
        let peak = r.f64("peak").unwrap();
        eprintln!("seed {seed}: slice {:.1} mm, peak {peak:.2} N", h * 1e3);
        if h < 0.004 {
            thin += 1;
            assert!(
                peak > 4.0,
                "seed {seed}: a {:.1} mm slice bottoms out: {peak} N",
                h * 1e3
            );
        } else if h > 0.007 {
            thick += 1;
            assert!(
                peak < 1.5,
                "seed {seed}: a {:.1} mm slice reads soft: {peak} N",
                h * 1e3
            );
        }
    }
    assert!(
        thin >= 2 && thick >= 1,
        "thin {thin}, thick {thick} slices probed"
    );
}

/// A tree that includes the shipped `trees/common/acquire.yaml` and runs `clear_plate`
/// with the given `attempt` subtree (YAML, indented as a tree body).
fn clear_plate_tree(attempt: &str) -> String {
    let acquire = repo()
        .join("trees/common/acquire.yaml")
        .canonicalize()
        .unwrap();
    format!(
        "main: clear_plate\ninclude: [{}]\nplugins: [skills]\ntrees:\n  attempt:\n{attempt}",
        acquire.display()
    )
}

#[test]
fn clear_plate_succeeds_only_when_detect_sees_no_food() {
    let Some(s) = session_with(
        "clear_plate_succeeds_only_when_detect_sees_no_food",
        &[("items", "3")],
    ) else {
        return;
    };
    // Each "attempt" has the operator take the item: the plate empties item by item.
    let yaml = clear_plate_tree(
        "    Sequence:\n      - SkeweringPose: { item: \"{item}\", pose: \"{pose}\" }\n      - RemoveItem: { pose: \"{pose}\" }\n",
    );
    let mut r = Run::new(&s, "clear", &yaml);
    let (st, n) = r.until_done(&s, 3000);
    assert_eq!(st, Status::Success, "after {n} ticks");
    assert_eq!(r.int("count"), Some(0), "the last Detect saw no food");
    let mut d = Run::new(
        &s,
        "det-empty",
        "plugins: [skills]\ntrees:\n  t:\n    Detect: { items: \"{items}\", count: \"{count}\" }\n",
    );
    assert_eq!(
        d.until_done(&s, 1).0,
        Status::Failure,
        "Detect fails on an empty plate"
    );
    assert_eq!(d.int("count"), Some(0));
}

#[test]
fn a_removal_that_finds_nothing_fails_clear_plate() {
    let Some(s) = session_with(
        "a_removal_that_finds_nothing_fails_clear_plate",
        &[("items", "1")],
    ) else {
        return;
    };
    // The first attempt has the operator take the item and then fails; the next two find
    // no item at its box; the removal by hand then finds nothing on the plate nor on the
    // fork. Before, that failure ended the loop and clear_plate reported SUCCESS.
    let yaml = clear_plate_tree(
        "    Sequence:\n      - SkeweringPose: { item: \"{item}\", pose: \"{pose}\" }\n      - RemoveItem: { pose: \"{pose}\" }\n      - AlwaysFailure: {}\n",
    );
    let mut r = Run::new(&s, "nothing-there", &yaml);
    let (st, n) = r.until_done(&s, 3000);
    assert_eq!(st, Status::Failure, "after {n} ticks");
    assert_eq!(
        r.int("count"),
        Some(1),
        "the loop stopped on the removal, not on Detect"
    );
}

#[test]
fn thin_items_are_attempted() {
    // Banana slices (4 mm) and snow peas (5 mm): detected, posed, servoed and probed.
    let dir = tines_scratch::fresh("thin");
    let plate = dir.join("thin.yaml");
    std::fs::write(
        &plate,
        "name: thin\nitems: 4\nfoods:\n  - {food: banana, count: 2}\n  - {food: snow_pea, count: 2}\n",
    )
    .unwrap();
    let record = dir.join("record.jsonl");
    let _ = std::fs::remove_file(&record);
    let Some(s) = session_with(
        "thin_items_are_attempted",
        &[
            ("plate", &plate.display().to_string()),
            ("record", &record.display().to_string()),
        ],
    ) else {
        return;
    };
    let yaml = clear_plate_tree(
        "    Sequence:\n      - SubTree: { tree: prepare, _autoremap: true }\n      - SubTree: { tree: probe, _autoremap: true }\n      - SetBlackboard: { value: angled, output_key: \"{primitive}\" }\n      - SubTree: { tree: execute, _autoremap: true }\n",
    );
    let mut r = Run::new(&s, "thin", &yaml);
    let (st, n) = r.until_done(&s, 20_000);
    drop(r);
    drop(s);
    assert_eq!(
        st,
        Status::Success,
        "the thin plate is cleared, after {n} ticks"
    );
    let items: std::collections::BTreeSet<u64> = std::fs::read_to_string(&record)
        .unwrap()
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter_map(|v| v["item"].as_u64())
        .collect();
    assert_eq!(
        items.into_iter().collect::<Vec<_>>(),
        vec![0, 1, 2, 3],
        "every thin item was attempted (a judged skewer)"
    );
}

#[test]
fn probe_image_at_contact_is_written_while_the_window_fills() {
    let Some(s) = session("probe_image_at_contact_is_written_while_the_window_fills") else {
        return;
    };
    // Ticks every millisecond of engine time: the tick at which each entry first appears.
    let first_ticks = |image_at: &str| {
        let item = detections(&s)[0].clone();
        let yaml = format!(
            "plugins: [skills]\ntrees:\n  t:\n    Sequence:\n      - SkeweringPose: {{ item: {}, pose: \"{{pose}}\" }}\n      - MoveTo: {{ pose: \"{{pose}}\", height: 0.05 }}\n      - Probe: {{ pose: \"{{pose}}\", force_window: \"{{w}}\", image: \"{{img}}\", image_at: {image_at} }}\n      - MoveTo: {{ pose: \"{{pose}}\", height: 0.08 }}\n",
            list(&item)
        );
        let mut r = Run::new(&s, "image_at", &yaml);
        let (mut img, mut window) = (None, None);
        let mut st = Status::Running;
        for n in 0..20_000 {
            st = s.tick(&mut r.loaded.tree, r.t);
            r.t += Duration::from_millis(1);
            CLOCK.with(|c| c.set(r.t));
            let bb = r.loaded.tree.blackboard();
            if img.is_none() && bb.get_by_name("img").is_some() {
                img = Some(n);
            }
            if window.is_none() && bb.get_by_name("w").is_some() {
                window = Some(n);
            }
            if st != Status::Running {
                break;
            }
        }
        (st, img, window)
    };
    let (st, img, window) = first_ticks("contact");
    assert_eq!(st, Status::Success);
    let (img, window) = (img.unwrap(), window.unwrap());
    assert!(
        img < window && window - img <= 30,
        "image at contact: tick {img}, window in at tick {window}"
    );
    let (st, img, window) = first_ticks("window_end");
    assert_eq!(st, Status::Success);
    assert_eq!(img, window, "the paper's image comes with the window");
    assert_eq!(first_ticks("never").0, Status::Failure);
}
