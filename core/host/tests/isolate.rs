//! `isolate: process`: a plugin that segfaults, aborts, exits or hangs inside its tick
//! fails that node with the reason, its process is restarted, and the host goes on;
//! tensors cross through shared memory; what isolation cannot do is refused.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tines_engine::{Status, TreeSource};
use tines_host::{Session, SessionOptions};

/// The workspace tests' helpers (tests/lib.rs): scratch folders, the C and Rust test
/// plugins, sessions on a config text.
#[allow(dead_code)]
#[path = "../../../tests/lib.rs"]
mod workspace;

use workspace::scratch_dir as scratch;

/// Compiles a C plugin of `tests/plugins/c`; warnings are errors unless a fault switch
/// is on.
fn c_plugin(source: &str, defines: &[&str], name: &str) -> PathBuf {
    workspace::c_plugin(source, defines, name, defines.is_empty())
}

fn crashy() -> PathBuf {
    c_plugin("crashy_plugin.c", &[], "libcrashy.so")
}

fn rust_plugin() -> PathBuf {
    workspace::built_plugin("tines_test_plugin")
}

/// A session whose config lists `entries` (YAML flow items) under `plugins:`.
fn session(entries: &[String], rest: &str) -> Result<Session, String> {
    let mut cfg = String::from("plugins:\n");
    for e in entries {
        cfg.push_str(&format!("  - {e}\n"));
    }
    cfg.push_str(rest);
    workspace::open_config(&cfg)
}

/// A `plugins:` entry loading `p` into the host's own process.
fn in_process(p: &Path) -> String {
    format!("{:?}", p.display().to_string())
}

fn isolated(p: &Path, timeout_ms: Option<u64>) -> String {
    match timeout_ms {
        Some(t) => format!(
            "{{name: {:?}, isolate: process, timeout_ms: {t}}}",
            p.display().to_string()
        ),
        None => format!("{{name: {:?}, isolate: process}}", p.display().to_string()),
    }
}

fn compile(s: &Session, yaml: &str) -> tines_engine::Loaded {
    let p = scratch("tree").join("tree.yaml");
    std::fs::write(&p, yaml).unwrap();
    s.compile(TreeSource::read(&p))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Everything the host logged while `f` ran, as text.
fn logged<R>(f: impl FnOnce() -> R) -> (R, String) {
    #[derive(Clone)]
    struct Buf(Arc<Mutex<Vec<u8>>>);
    impl Write for Buf {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let buf = Buf(Arc::new(Mutex::new(Vec::new())));
    let w = buf.clone();
    let sub = tracing_subscriber::fmt()
        .with_writer(move || w.clone())
        .with_ansi(false)
        .with_max_level(tracing::Level::INFO)
        .finish();
    let r = tracing::subscriber::with_default(sub, f);
    let text = String::from_utf8_lossy(&buf.0.lock().unwrap()).into_owned();
    (r, text)
}

/// A tree whose first child misbehaves as `how` says and whose second, from the same
/// plugin, counts its ticks into `{n}`.
fn crash_then_count(how: &str) -> String {
    format!(
        "trees:\n  t:\n    Fallback:\n      - Crash: {{how: {how}}}\n      - Crash: {{how: none, ticks: \"{{n}}\"}}\n"
    )
}

fn survives(how: &str, timeout_ms: Option<u64>, want: &str) {
    let s = session(&[isolated(&crashy(), timeout_ms)], "").unwrap();
    let mut l = compile(&s, &crash_then_count(how));
    for round in 0..3u64 {
        let started = Instant::now();
        let (status, log) = logged(|| s.tick(&mut l.tree, Duration::from_millis(50 * round)));
        assert_eq!(
            status,
            Status::Success,
            "{how}: the Fallback's second child ran in a fresh process (round {round})\n{log}"
        );
        assert!(
            log.contains("isolated plugin `crashy`") && log.contains(want),
            "{how}: the reason says what happened (round {round}): {log}"
        );
        assert!(
            log.contains("crash tick"),
            "plugin logs reach the host: {log}"
        );
        if let Some(t) = timeout_ms {
            assert!(
                started.elapsed() < Duration::from_millis(t * 10 + 2000),
                "the hang is cut at its timeout"
            );
        }
        assert_eq!(
            l.tree.blackboard().get_by_name("n").unwrap().as_int(),
            Some(1),
            "the counting node was made again in the new process"
        );
    }
    assert_eq!(s.plugins[0].restarts(), Some(3), "one restart per crash");
    let crashes = l
        .tree
        .node_stats()
        .find(|(_, ty, _)| *ty == "Crash")
        .map(|(_, _, st)| st.failure);
    assert_eq!(crashes, Some(3), "each crash is a FAILURE of the node");
}

#[test]
fn a_segfault_in_tick_fails_the_node_and_the_host_goes_on() {
    survives(
        "segv",
        None,
        "died of SIGSEGV (signal 11) during the tick of",
    );
}

#[test]
fn an_abort_in_tick_fails_the_node() {
    survives("abort", None, "died of SIGABRT (signal 6)");
}

#[test]
fn an_exit_in_tick_fails_the_node() {
    survives("exit", None, "exited with status 7");
}

#[test]
fn a_hang_in_tick_is_cut_at_the_timeout() {
    survives(
        "hang",
        Some(150),
        "did not answer within 150 ms and was killed",
    );
}

#[test]
fn a_plain_failure_keeps_its_reason_and_the_process() {
    let s = session(&[isolated(&crashy(), None)], "").unwrap();
    let mut l = compile(&s, "trees:\n  t:\n    Crash: {how: fail, ticks: \"{n}\"}\n");
    for i in 0..3 {
        let (st, log) = logged(|| s.tick(&mut l.tree, Duration::ZERO));
        assert_eq!(st, Status::Failure);
        assert!(log.contains("crashy failed on purpose"), "{log}");
        assert_eq!(
            l.tree.blackboard().get_by_name("n").unwrap().as_int(),
            Some(i + 1),
            "the node's state lives on in the same process"
        );
    }
}

#[test]
fn a_node_running_when_its_process_dies_fails_once_then_starts_over() {
    let s = session(&[isolated(&crashy(), None)], "").unwrap();
    // Two trees over one plugin process: one node RUNNING in the first, a crash in the
    // second.
    let mut a = compile(
        &s,
        "trees:\n  t:\n    Crash: {how: running, ticks: \"{r}\"}\n",
    );
    let mut b = compile(&s, "trees:\n  t:\n    Crash: {how: segv}\n");
    assert_eq!(s.tick(&mut a.tree, Duration::ZERO), Status::Running);
    assert_eq!(s.tick(&mut a.tree, Duration::ZERO), Status::Running);
    assert_eq!(
        a.tree.blackboard().get_by_name("r").unwrap().as_int(),
        Some(2)
    );
    let (st, log) = logged(|| s.tick(&mut b.tree, Duration::ZERO));
    assert_eq!(st, Status::Failure);
    assert!(log.contains("SIGSEGV"), "{log}");
    let (st, log) = logged(|| s.tick(&mut a.tree, Duration::ZERO));
    assert_eq!(st, Status::Failure, "its progress is gone: {log}");
    assert!(
        log.contains("restarted while this node was RUNNING"),
        "{log}"
    );
    assert_eq!(s.tick(&mut a.tree, Duration::ZERO), Status::Running);
    assert_eq!(
        a.tree.blackboard().get_by_name("r").unwrap().as_int(),
        Some(1),
        "then it starts over in the new process"
    );
}

#[test]
fn halting_an_isolated_node_reaches_the_plugin() {
    let s = session(&[isolated(&crashy(), None)], "").unwrap();
    let mut l = compile(
        &s,
        "trees:\n  t:\n    Crash: {how: running, ticks: \"{r}\"}\n",
    );
    assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Running);
    assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Running);
    assert_eq!(s.halt(&mut l.tree), 1);
    // The plugin's halt reset its count, in the same process.
    assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Running);
    assert_eq!(
        l.tree.blackboard().get_by_name("r").unwrap().as_int(),
        Some(1)
    );
}

/// A typed event (`ctx.event(..).field(..).emit()`) from an isolated plugin reaches the
/// host with its fields as typed JSON, like one sent in process.
#[test]
fn typed_events_cross_from_an_isolated_plugin_with_their_types() {
    for entry in [
        format!("{:?}", rust_plugin().display().to_string()),
        isolated(&rust_plugin(), None),
    ] {
        let s = session(std::slice::from_ref(&entry), "").unwrap();
        let mut l = compile(&s, "trees:\n  t:\n    Traced: {label: far}\n");
        let (st, log) = logged(|| s.tick(&mut l.tree, Duration::ZERO));
        assert_eq!(st, Status::Success, "{entry}: {log}");
        let line = log
            .lines()
            .find(|l| l.contains("event_fields="))
            .unwrap_or_else(|| panic!("{entry}: no typed event in {log}"));
        for part in [
            r#""label":"far""#,
            r#""answer":42"#,
            r#""ratio":0.5"#,
            r#""ok":true"#,
            r#""point":[1.0,2.0]"#,
            " traced",
        ] {
            assert!(line.contains(part), "{entry}: {part} in {line}");
        }
    }
}

#[test]
fn tensors_cross_through_shared_memory() {
    let s = session(&[in_process(&rust_plugin()), isolated(&crashy(), None)], "").unwrap();
    // 1.5 M floats: 6 MB, more than the region's first size, so it grows.
    for n in [3i64, 1_500_000] {
        let mut l = compile(
            &s,
            &format!("trees:\n  t:\n    Sequence:\n      - MakeTensor: {{n: {n}, fill: 1.5, tensor: \"{{a}}\"}}\n      - Double: {{input: \"{{a}}\", output: \"{{b}}\"}}\n      - TensorSum: {{tensor: \"{{b}}\", sum: \"{{sum}}\"}}\n"),
        );
        assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Success);
        let sum = l
            .tree
            .blackboard()
            .get_by_name("sum")
            .unwrap()
            .as_f64()
            .unwrap();
        assert!(
            (sum - 3.0 * n as f64).abs() < 1e-3 * n as f64,
            "n {n}: sum {sum}"
        );
    }
}

#[test]
fn isolated_nodes_use_the_host_s_robot_through_a_proxy() {
    let s = session(
        &[in_process(&rust_plugin()), isolated(&crashy(), None)],
        "services:\n  arm: {type: FakeRobot, config: {x: 0.4}}\n",
    )
    .unwrap();
    let mut l = compile(&s, "trees:\n  t:\n    RobotX: {robot: arm, x: \"{x}\"}\n");
    for _ in 0..3 {
        assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Success);
        assert_eq!(
            l.tree.blackboard().get_by_name("x").unwrap().as_f64(),
            Some(0.4)
        );
    }
    // A service that is not configured is a load-time error, as in process.
    let p = scratch("tree").join("tree.yaml");
    std::fs::write(&p, "trees:\n  t:\n    RobotX: {robot: nothere}\n").unwrap();
    let e = s.compile(TreeSource::read(&p)).err().unwrap().to_string();
    assert!(e.contains("no Robot service by that name"), "{e}");
}

#[test]
fn isolated_nodes_read_the_host_s_force_torque_sensor_through_a_proxy() {
    let faulty = c_plugin("faulty_plugin.c", &[], "libfaulty.so");
    let s = session(
        &[in_process(&faulty), isolated(&rust_plugin(), None)],
        "services:\n  ft: {type: FaultyFt}\n",
    )
    .unwrap();
    let mut l = compile(
        &s,
        "trees:\n  t:\n    ReadForce: {sensor: ft, n: 10, mean: \"{m}\"}\n",
    );
    let (st, log) = logged(|| s.tick(&mut l.tree, Duration::ZERO));
    assert_eq!(st, Status::Success, "{log}");
    assert_eq!(
        l.tree.blackboard().get_by_name("m").unwrap().as_f64(),
        Some(5.0)
    );
}

#[test]
fn isolated_nodes_capture_the_host_s_camera_through_a_proxy() {
    let faulty = c_plugin("faulty_plugin.c", &[], "libfaulty.so");
    let s = session(
        &[in_process(&faulty), isolated(&crashy(), None)],
        "services:\n  camera: {type: FaultyCamera}\n",
    )
    .unwrap();
    looks_three_times(&s);
}

/// Three `Look` ticks in `s`, each reading faulty_plugin.c's camera (a 3-wide image of
/// 0..17, depth 0.5) through whichever side provides it.
fn looks_three_times(s: &Session) {
    let mut l = compile(
        s,
        "trees:\n  t:\n    Look: {mean: \"{m}\", depth: \"{d}\", width: \"{w}\"}\n",
    );
    for _ in 0..3 {
        let (st, log) = logged(|| s.tick(&mut l.tree, Duration::ZERO));
        assert_eq!(st, Status::Success, "{log}");
        let bb = l.tree.blackboard();
        assert_eq!(
            bb.get_by_name("m").unwrap().as_f64(),
            Some(8.5),
            "mean of 0..17"
        );
        assert_eq!(bb.get_by_name("d").unwrap().as_f64(), Some(0.5));
        assert_eq!(bb.get_by_name("w").unwrap().as_int(), Some(3));
    }
}

fn arm_provider() -> PathBuf {
    c_plugin("crashy_plugin.c", &["CRASHY_PROVIDER"], "libcrashy_arm.so")
}

/// A session with `crashy` in process and `crashy-arm` isolated, providing `arm`.
fn arm_session(timeout_ms: u64) -> Session {
    session(
        &[
            in_process(&crashy()),
            isolated(&arm_provider(), Some(timeout_ms)),
        ],
        "services:\n  arm: {type: CrashyArm, config: {x: 0.4}}\n  counter: {type: CrashyCounter}\n",
    )
    .unwrap()
}

/// Ticks a one-node tree once: its status, its blackboard entry `out`, and the log.
fn tick_one(s: &Session, node: &str) -> (Status, Option<f64>, String) {
    let mut l = compile(s, &format!("trees:\n  t:\n    {node}\n"));
    let (st, log) = logged(|| s.tick(&mut l.tree, Duration::ZERO));
    let out = l
        .tree
        .blackboard()
        .get_by_name("out")
        .and_then(|v| v.as_f64());
    (st, out, log)
}

#[test]
fn an_isolated_plugin_provides_a_robot_to_the_host() {
    let s = arm_session(1000);
    let (st, x, log) = tick_one(&s, "RobotX: {robot: arm, x: \"{out}\"}");
    assert_eq!(
        (st, x),
        (Status::Success, Some(0.4)),
        "its config reached the child: {log}"
    );
    let (st, _, log) = tick_one(&s, "MoveX: {robot: arm, x: 0.2}");
    assert_eq!(st, Status::Success, "{log}");
    let (st, x, log) = tick_one(&s, "RobotX: {robot: arm, x: \"{out}\"}");
    assert_eq!((st, x), (Status::Success, Some(0.2)), "{log}");
    assert!(s.stop_robots().is_empty(), "stop reaches it");
    let mut l = compile(
        &s,
        "trees:\n  t:\n    Motion: {robot: arm, motion: \"{m}\"}\n",
    );
    assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Success);
    assert_eq!(
        l.tree.blackboard().get_by_name("m").unwrap().as_int(),
        Some(4),
        "TINES_MOTION_STOPPED after stop"
    );
    assert_eq!(s.plugins[1].restarts(), Some(0));
}

/// A provided Robot whose process dies (`how`: the target x that kills it) fails that
/// call with `want`, counts as stopped, refuses the first call of the restarted process,
/// then works again with its configuration.
fn provided_robot_survives(x: f64, timeout_ms: u64, want: &str) {
    let s = arm_session(timeout_ms);
    for round in 1..=2u64 {
        let started = Instant::now();
        let (st, _, log) = tick_one(&s, &format!("MoveX: {{robot: arm, x: {x:?}}}"));
        assert_eq!(st, Status::Failure, "the move fails (round {round})");
        assert!(
            log.contains("service `arm` of isolated plugin `crashy-arm`") && log.contains(want),
            "the reason says what happened (round {round}): {log}"
        );
        assert!(
            started.elapsed() < Duration::from_millis(timeout_ms + 3000),
            "a hang is cut at the timeout"
        );
        assert!(
            s.stop_robots().is_empty(),
            "a robot whose process died counts as stopped"
        );
        let (st, _, log) = tick_one(&s, "RobotX: {robot: arm, x: \"{out}\"}");
        assert_eq!(
            st,
            Status::Failure,
            "the first call after the death is refused"
        );
        assert!(
            log.contains("is lost") && log.contains("fresh one"),
            "it says why: {log}"
        );
        let (st, x, log) = tick_one(&s, "RobotX: {robot: arm, x: \"{out}\"}");
        assert_eq!(
            (st, x),
            (Status::Success, Some(0.4)),
            "made again with its config in the new process: {log}"
        );
        assert_eq!(
            s.plugins[1].restarts(),
            Some(round),
            "one restart per death"
        );
    }
}

#[test]
fn a_provided_robot_whose_process_segfaults_fails_safe_and_restarts() {
    provided_robot_survives(-1.0, 1000, "died during the call");
}

#[test]
fn a_provided_robot_whose_process_exits_fails_safe_and_restarts() {
    provided_robot_survives(-3.0, 1000, "died during the call");
}

#[test]
fn a_provided_robot_that_hangs_is_killed_at_the_timeout() {
    provided_robot_survives(-2.0, 300, "did not answer within 300 ms and was killed");
}

#[test]
fn a_provided_robot_restarted_by_a_node_s_crash_refuses_its_first_call() {
    let s = arm_session(300);
    let (st, _, _) = tick_one(&s, "MoveX: {robot: arm, x: 0.1}");
    assert_eq!(st, Status::Success);
    // A node of the providing plugin hangs: the process is killed and replaced there.
    let (st, _, log) = tick_one(&s, "Stall: {}");
    assert_eq!(st, Status::Failure, "{log}");
    assert!(log.contains("did not answer within 300 ms"), "{log}");
    let (st, _, log) = tick_one(&s, "Count: {counter: counter, n: \"{out}\"}");
    assert_eq!(
        st,
        Status::Success,
        "the next tick runs in a fresh process: {log}"
    );
    let (st, _, log) = tick_one(&s, "RobotX: {robot: arm, x: \"{out}\"}");
    assert_eq!(st, Status::Failure, "{log}");
    assert!(
        log.contains("was restarted and the service made again"),
        "{log}"
    );
    let (st, x, log) = tick_one(&s, "RobotX: {robot: arm, x: \"{out}\"}");
    assert_eq!((st, x), (Status::Success, Some(0.4)), "{log}");
}

#[test]
fn stop_reaches_a_provided_robot_while_one_of_its_plugin_s_ticks_hangs() {
    let s = arm_session(3000);
    let mut stall = compile(&s, "trees:\n  t:\n    Stall: {}\n");
    let mut motion = compile(
        &s,
        "trees:\n  t:\n    Motion: {robot: arm, motion: \"{m}\"}\n",
    );
    std::thread::scope(|scope| {
        let hung = scope.spawn(|| stall.tree.tick(Duration::ZERO));
        std::thread::sleep(Duration::from_millis(300));
        let t0 = Instant::now();
        assert!(s.stop_robots().is_empty());
        assert_eq!(s.tick(&mut motion.tree, Duration::ZERO), Status::Success);
        assert!(
            t0.elapsed() < Duration::from_millis(1500),
            "stop and state are answered while the tick hangs: {:?}",
            t0.elapsed()
        );
        assert_eq!(
            motion.tree.blackboard().get_by_name("m").unwrap().as_int(),
            Some(4),
            "the robot in the child received the stop"
        );
        assert_eq!(
            hung.join().unwrap(),
            Status::Failure,
            "the hung tick is cut"
        );
    });
}

#[test]
fn an_isolated_plugin_s_own_nodes_use_its_plugin_defined_service() {
    let s = arm_session(1000);
    let mut l = compile(
        &s,
        "trees:\n  t:\n    Sequence:\n      - Count: {n: \"{a}\"}\n      - Count: {n: \"{b}\"}\n",
    );
    let (st, log) = logged(|| s.tick(&mut l.tree, Duration::ZERO));
    assert_eq!(st, Status::Success, "{log}");
    let bb = l.tree.blackboard();
    assert_eq!(bb.get_by_name("a").unwrap().as_int(), Some(1));
    assert_eq!(
        bb.get_by_name("b").unwrap().as_int(),
        Some(2),
        "one counter"
    );
    // The host cannot carry a table it does not know: it says so, it does not crash.
    let listed = s.services.list();
    assert!(
        listed.iter().any(|(n, i, _, _)| n == "arm" && i == "Robot"),
        "{listed:?}"
    );
}

#[test]
fn an_isolated_plugin_s_enums_are_registered() {
    let s = arm_session(1000);
    let mut l = compile(
        &s,
        "trees:\n  t:\n    Script: {code: \"home := ArmHome\"}\n",
    );
    assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Success);
    assert_eq!(
        l.tree.blackboard().get_by_name("home").unwrap().as_int(),
        Some(7)
    );
    // And those of an isolated Rust SDK plugin.
    let s = session(&[isolated(&rust_plugin(), None)], "").unwrap();
    let mut l = compile(&s, "trees:\n  t:\n    Script: {code: \"c := TestBlue\"}\n");
    assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Success);
    assert_eq!(
        l.tree.blackboard().get_by_name("c").unwrap().as_int(),
        Some(4)
    );
}

#[test]
fn an_isolated_plugin_provides_a_camera_and_a_force_torque_sensor() {
    let faulty = c_plugin("faulty_plugin.c", &[], "libfaulty.so");
    let s = session(
        &[in_process(&rust_plugin()), isolated(&faulty, None)],
        "services:\n  ft: {type: FaultyFt}\n",
    )
    .unwrap();
    let (st, m, log) = tick_one(&s, "ReadForce: {sensor: ft, n: 10, mean: \"{out}\"}");
    assert_eq!((st, m), (Status::Success, Some(5.0)), "{log}");
    let s = session(
        &[in_process(&crashy()), isolated(&faulty, None)],
        "services:\n  camera: {type: FaultyCamera}\n",
    )
    .unwrap();
    looks_three_times(&s);
}

/// The arm session's config with `x` set to `x`, and its path.
fn arm_config(x: &str) -> PathBuf {
    let dir = scratch("cfg");
    let p = dir.join("config.yaml");
    std::fs::write(
        &p,
        format!(
            "plugins:\n  - {:?}\n  - {}\nservices:\n  counter: {{type: CrashyCounter}}\n  arm:\n    type: CrashyArm\n    config: {{x: {x}}}\n",
            crashy().display().to_string(),
            isolated(&arm_provider(), None)
        ),
    )
    .unwrap();
    p
}

#[test]
fn an_isolated_plugin_s_service_that_refuses_its_config_is_placed_at_the_key() {
    let p = arm_config("99");
    let opts = SessionOptions {
        config: Some(p.clone()),
        ..Default::default()
    };
    let e = Session::open(&opts, None).err().unwrap().to_string();
    assert!(
        e.contains(&format!("{}:8:", p.display())) && e.contains("`x`: 99 is outside"),
        "the child's refusal, at the key: {e}"
    );
    // Checking only (validate, nodes, plugins): nothing is created in the child, and the
    // plugin's nodes still find its services.
    let s = Session::open_unstarted(&opts, None).unwrap();
    compile(
        &s,
        "trees:\n  t:\n    Sequence:\n      - Count: {}\n      - RobotX: {robot: arm}\n",
    );
}

#[test]
fn a_faulty_descriptor_is_refused_under_isolation_too() {
    let bad = c_plugin("faulty_plugin.c", &["FAULT_NULL_TICK"], "libnulltick.so");
    let e = session(&[isolated(&bad, None)], "").err().unwrap();
    assert!(
        e.contains("libnulltick.so") && e.contains("`tick` is NULL"),
        "{e}"
    );
}

#[test]
fn isolation_settings_are_checked() {
    let p = crashy();
    for (entry, want) in [
        (
            format!("{{name: {:?}, isolate: thread}}", p.display().to_string()),
            "`isolate` is `process`",
        ),
        (
            format!(
                "{{name: {:?}, isolate: process, timeout_ms: 0}}",
                p.display().to_string()
            ),
            "`timeout_ms` is a whole number of milliseconds",
        ),
        (
            format!("{{name: {:?}, timeout_ms: 20}}", p.display().to_string()),
            "add `isolate: process`",
        ),
    ] {
        let e = session(&[entry], "").err().unwrap();
        assert!(e.contains("config.yaml:2:") && e.contains(want), "{e}");
    }
}

#[test]
fn a_rust_sdk_plugin_runs_isolated_tasks_and_panics_included() {
    let s = session(&[isolated(&rust_plugin(), None)], "").unwrap();
    assert!(s.plugins[0].is_isolated());
    let mut l = compile(
        &s,
        "trees:\n  t:\n    Sequence:\n      - Ping: {id: a, count: \"{n}\"}\n      - Fallback:\n          - Panicker: {}\n          - Echo: {value: \"{n}\", out: \"{e}\"}\n",
    );
    let (st, log) = logged(|| s.tick(&mut l.tree, Duration::ZERO));
    assert_eq!(st, Status::Success, "{log}");
    assert!(
        log.contains("panicked"),
        "the SDK's panic guard works in the child: {log}"
    );
    assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Success);
    let bb = l.tree.blackboard();
    assert_eq!(bb.get_by_name("n").unwrap().as_int(), Some(2));
    assert_eq!(bb.get_by_name("e").unwrap().as_f64(), Some(2.0));
    // A Task on the child's threads, halted by a Timeout.
    let mut l = compile(
        &s,
        "trees:\n  t:\n    Timeout:\n      msec: 100\n      child:\n        Slow: {millis: 5000}\n",
    );
    workspace::assert_timeout_halts_slow(&s, &mut l, Duration::ZERO);
}

#[test]
fn a_scan_survives_plugins_that_crash_while_loading() {
    let dir = scratch("scan");
    for (define, name) in [
        ("FAULT_CRASH_ON_LOAD", "libonload.so"),
        ("FAULT_CRASH_IN_ENTRY", "libinentry.so"),
    ] {
        let p = c_plugin("faulty_plugin.c", &[define], name);
        std::fs::copy(&p, dir.join(name)).unwrap();
    }
    std::fs::copy(crashy(), dir.join("libcrashy.so")).unwrap();
    let search = tines_host::SearchPath {
        dirs: vec![(dir.clone(), "test".into())],
    };
    let (ok, bad) = tines_host::scan(&search);
    let names: Vec<&str> = ok.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(
        names,
        ["crashy"],
        "the sound plugin is listed; refused: {bad:?}"
    );
    let all = bad.join("\n");
    assert!(
        all.contains("libonload.so") && all.contains("died of SIGSEGV (signal 11) during loading"),
        "{all}"
    );
    assert!(
        all.contains("libinentry.so") && all.contains("died of SIGABRT"),
        "{all}"
    );
    // Isolated, such a plugin is refused with the same words, and the host lives.
    let e = session(&[isolated(&dir.join("libonload.so"), None)], "")
        .err()
        .unwrap();
    assert!(e.contains("libonload.so") && e.contains("SIGSEGV"), "{e}");
}

#[test]
fn broken_values_from_an_isolated_plugin_are_refused_as_in_process() {
    let faulty = c_plugin("faulty_plugin.c", &[], "libfaulty.so");
    let s = session(&[isolated(&faulty, None)], "").unwrap();
    for (mode, want) in workspace::BROKEN_VALUES {
        let mut l = compile(
            &s,
            &format!(
                "trees:\n  t:\n    Writer: {{src: 7.0, mode: {mode}, ok: \"{{ok}}\", error: \"{{err}}\"}}\n"
            ),
        );
        let (st, log) = logged(|| s.tick(&mut l.tree, Duration::ZERO));
        assert_eq!(st, Status::Success, "{mode}: {log}");
        let bb = l.tree.blackboard();
        assert_eq!(
            bb.get_by_name("ok").unwrap().as_bool(),
            Some(false),
            "{mode}"
        );
        let error = bb.get_by_name("err").unwrap().as_str().unwrap().to_string();
        assert!(
            error.contains("`dst`") && error.contains(want),
            "{mode}: {error}"
        );
    }
    let mut l = compile(&s, "trees:\n  t:\n    Writer: {src: 1.0, mode: skip}\n");
    let (st, log) = logged(|| s.tick(&mut l.tree, Duration::ZERO));
    assert_eq!(st, Status::Failure, "{log}");
    assert!(
        log.contains("returned SKIPPED, which a leaf cannot"),
        "{log}"
    );
}
