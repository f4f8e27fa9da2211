//! Plugins loaded at run time: a Rust cdylib and a C plugin compiled here from the
//! header, ticked in one tree; and every way a plugin can be wrong, each refused with a
//! clear error while the process lives on.

use std::path::{Path, PathBuf};
use std::time::Duration;

use tines_engine::{Status, TreeSource};
use tines_host::{Session, SessionOptions};
use tines_tests::{open_config, scratch_dir, write_files};

/// The Rust test plugin, built by cargo as a dependency of this crate.
fn rust_plugin() -> PathBuf {
    tines_tests::built_plugin("tines_test_plugin")
}

/// Compiles the C test plugin warning-free with extra `-D` flags into its own directory.
fn c_plugin(defines: &[&str], file_name: &str) -> PathBuf {
    tines_tests::c_plugin("test_plugin.c", defines, file_name, true)
}

fn session_with(plugins: &[&Path], services_yaml: &str) -> Result<Session, String> {
    let mut cfg = String::from("plugins:\n");
    for p in plugins {
        cfg.push_str(&format!("  - {:?}\n", p.display().to_string()));
    }
    cfg.push_str(services_yaml);
    open_config(&cfg)
}

fn compile(session: &Session, yaml: &str) -> Result<tines_engine::Loaded, String> {
    let p = write_files("tree", &[("tree.yaml", yaml.as_bytes())]);
    session
        .compile(TreeSource::read(&p))
        .map_err(|e| e.to_string())
}

#[test]
fn rust_and_c_plugins_tick_in_one_tree() {
    let c = c_plugin(&[], "libtest_c.so");
    let r = rust_plugin();
    let s = session_with(&[&r, &c], "").unwrap();
    let yaml = r#"
trees:
  t:
    Sequence:
      - Ping: {id: a, count: "{n}"}
      - Ping: {id: a, count: "{n}"}
      - CPing: {count: "{m}"}
      - MakeTensor: {n: 3, fill: 2.0, tensor: "{t}"}
      - TensorSum: {tensor: "{t}", sum: "{sum}"}
      - Echo: {value: "{sum}", out: "{echo}"}
      - CCompare: {value: "{echo}", threshold: 5.5}
"#;
    let mut l = compile(&s, yaml).unwrap();
    let log = logged(|| assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Success));
    // The C node's typed event (host->event) arrives with its fields typed.
    assert!(
        log.lines()
            .any(|l| l.contains(" cping ") && l.contains(r#"event_fields={"count":1,"id":"c"}"#)),
        "{log}"
    );
    let bb = l.tree.blackboard();
    assert_eq!(
        bb.get_by_name("n").unwrap().as_int(),
        Some(1),
        "each Ping instance counts its own ticks"
    );
    assert_eq!(bb.get_by_name("m").unwrap().as_int(), Some(1));
    assert_eq!(bb.get_by_name("sum").unwrap().as_f64(), Some(6.0));
    assert_eq!(bb.get_by_name("echo").unwrap().as_f64(), Some(6.0));
    assert_eq!(
        s.tick(&mut l.tree, Duration::from_millis(50)),
        Status::Success
    );
    assert_eq!(
        l.tree.blackboard().get_by_name("m").unwrap().as_int(),
        Some(2)
    );
    // The plugins' manifests are checked at load time like built-ins: wrong type, unknown port.
    let e = compile(&s, "trees:\n  t:\n    CCompare: {value: high}\n")
        .err()
        .expect("expected an error");
    assert!(e.contains("port `value` of CCompare is float"), "{e}");
    let e = compile(&s, "trees:\n  t:\n    Ping: {idd: x}\n")
        .err()
        .expect("expected an error");
    assert!(
        e.contains("unknown port `idd` of Ping") && e.contains("did you mean `id`?"),
        "{e}"
    );
}

#[test]
fn a_panicking_plugin_node_fails_and_the_tree_goes_on() {
    let r = rust_plugin();
    let s = session_with(&[&r], "").unwrap();
    let mut l = compile(
        &s,
        "trees:\n  t:\n    Fallback:\n      - Panicker: {}\n      - Ping: {count: \"{n}\"}\n",
    )
    .unwrap();
    assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Success);
    assert_eq!(
        l.tree.blackboard().get_by_name("n").unwrap().as_int(),
        Some(1)
    );
    let panicker = l
        .tree
        .node_stats()
        .find(|(_, ty, _)| *ty == "Panicker")
        .unwrap()
        .2;
    assert_eq!(panicker.failure, 1);
    // And again: the node is still callable.
    assert_eq!(
        s.tick(&mut l.tree, Duration::from_millis(50)),
        Status::Success
    );
}

#[test]
fn wrong_abi_version_is_refused_naming_file_and_versions() {
    let c = c_plugin(&["TINES_TEST_WRONG_ABI"], "libwrong_abi.so");
    let e = session_with(&[&c], "").err().unwrap();
    assert!(
        e.contains("libwrong_abi.so")
            && e.contains("ABI version 99")
            && e.contains("ABI version 2"),
        "{e}"
    );
}

#[test]
fn a_version_1_plugin_is_refused_with_what_to_do() {
    let c = c_plugin(&["TINES_TEST_ABI_V1"], "libabi_v1.so");
    let e = session_with(&[&c], "").err().unwrap();
    assert!(
        e.contains("libabi_v1.so")
            && e.contains("ABI version 1 is no longer supported")
            && e.contains("needs ABI version 2")
            && e.contains("Rebuild the plugin"),
        "{e}"
    );
}

/// Runs `f` with the engine's log captured, and returns the log's text.
fn logged(f: impl FnOnce()) -> String {
    #[derive(Clone, Default)]
    struct Buf(std::sync::Arc<std::sync::Mutex<Vec<u8>>>);
    impl std::io::Write for Buf {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let buf = Buf::default();
    let out = buf.clone();
    let sub = tracing_subscriber::fmt()
        .with_writer(move || out.clone())
        .with_ansi(false)
        .with_max_level(tracing::Level::INFO)
        .finish();
    tracing::subscriber::with_default(sub, f);
    let text = buf.0.lock().unwrap().clone();
    String::from_utf8_lossy(&text).into_owned()
}

#[test]
fn a_node_error_fails_the_node_with_its_message() {
    let r = rust_plugin();
    let s = session_with(&[&r], "").unwrap();
    let mut l = compile(&s, "trees:\n  t:\n    Fails: {why: out of forks}\n").unwrap();
    let log = logged(|| assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Failure));
    assert!(log.contains("failed: out of forks"), "{log}");
}

#[test]
fn a_plugin_leaf_that_returns_skipped_fails_with_the_reason() {
    let r = rust_plugin();
    let s = session_with(&[&r], "").unwrap();
    let mut l = compile(&s, "trees:\n  t:\n    PluginSkipped: {}\n").unwrap();
    let log = logged(|| assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Failure));
    assert!(
        log.contains("returned SKIPPED, which a leaf cannot"),
        "{log}"
    );
}

#[test]
fn reading_an_empty_entry_fails_naming_the_port() {
    let r = rust_plugin();
    let s = session_with(&[&r], "").unwrap();
    let mut l = compile(
        &s,
        "trees:\n  t:\n    Echo: {value: \"{never_set}\", out: \"{o}\"}\n",
    )
    .unwrap();
    let log = logged(|| assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Failure));
    assert!(log.contains("failed: input `value` holds nothing"), "{log}");
}

#[test]
fn the_plugin_init_hook_runs_before_any_node_is_created() {
    let r = rust_plugin();
    let s = session_with(&[&r], "").unwrap();
    let mut l = compile(&s, "trees:\n  t:\n    Started: {}\n").unwrap();
    assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Success);
}

#[test]
fn a_plugin_whose_init_refuses_is_not_loaded() {
    let c = c_plugin(&["TINES_TEST_REFUSE_INIT"], "librefuse_init.so");
    let e = session_with(&[&c], "").err().unwrap();
    assert!(
        e.contains("librefuse_init.so")
            && e.contains("plugin `test-c` refused to start: the calibration file is missing"),
        "{e}"
    );
}

#[test]
fn init_runs_once_per_process_and_shutdown_after_the_last_session() {
    let log = scratch_dir("hooks").join("hooks.log");
    let define = format!("TINES_TEST_HOOK_LOG=\"{}\"", log.display());
    let c = c_plugin(&[&define], "libhooks.so");
    let read = || std::fs::read_to_string(&log).unwrap_or_default();
    let a = session_with(&[&c], "").unwrap();
    let b = session_with(&[&c], "").unwrap();
    assert_eq!(read(), "init\n", "one init for two sessions of one process");
    drop(a);
    assert_eq!(
        read(),
        "init\n",
        "no shutdown while a session holds the plugin"
    );
    drop(b);
    assert_eq!(read(), "init\nshutdown\n");
    let _c = session_with(&[&c], "").unwrap();
    assert_eq!(
        read(),
        "init\nshutdown\ninit\n",
        "a later load starts it again"
    );
}

#[test]
fn missing_entry_symbol_is_refused() {
    let c = c_plugin(&["TINES_TEST_NO_ENTRY"], "libno_entry.so");
    let e = session_with(&[&c], "").err().unwrap();
    assert!(
        e.contains("libno_entry.so") && e.contains("does not export `tines_plugin_entry`"),
        "{e}"
    );
}

#[test]
fn missing_file_is_refused_with_where_it_looked() {
    let e = session_with(&[Path::new("/nonexistent/libnothing.so")], "")
        .err()
        .unwrap();
    assert!(
        e.contains("/nonexistent/libnothing.so") && e.contains("not found"),
        "{e}"
    );
    let p = write_files(
        "tree",
        &[(
            "tree.yaml",
            b"plugins: [no_such_plugin]\ntrees:\n  t:\n    AlwaysSuccess: {}\n",
        )],
    );
    let src = TreeSource::read(&p);
    let e = Session::open(&SessionOptions::default(), Some(&src))
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("tree.yaml:1:11: plugin `no_such_plugin` not found")
            && e.contains("libtines_no_such_plugin.so"),
        "{e}"
    );
}

#[test]
fn duplicate_node_names_name_both_files() {
    let c = c_plugin(&["TINES_TEST_DUPLICATE"], "libdup.so");
    let r = rust_plugin();
    let e = session_with(&[&r, &c], "").err().unwrap();
    assert!(
        e.contains("node type `Ping` is declared twice")
            && e.contains("libtines_test_plugin.so")
            && e.contains("libdup.so"),
        "{e}"
    );
}

#[test]
fn pinned_hash_must_match() {
    let c = c_plugin(&[], "libpinned.so");
    let good = tines_host::discovery::sha256_hex(&c).unwrap();
    let cfg = format!(
        "plugins:\n  - {{name: {:?}, sha256: \"{good}\"}}\n",
        c.display().to_string()
    );
    assert!(open_config(&cfg).is_ok());
    let bad = "0".repeat(64);
    // An unquoted or malformed hash is a config error, not a silent skip.
    let cfg = format!(
        "plugins:\n  - {{name: {:?}, sha256: 1234}}\n",
        c.display().to_string()
    );
    let e = open_config(&cfg).err().unwrap();
    assert!(e.contains("`sha256` is 64 hex digits"), "{e}");
    let cfg = format!(
        "plugins:\n  - {{name: {:?}, sha256: \"{bad}\"}}\n",
        c.display().to_string()
    );
    let e = open_config(&cfg).err().unwrap();
    assert!(
        e.contains("config.yaml:2:5:")
            && e.contains(&format!("sha256 is {good}"))
            && e.contains("refusing"),
        "{e}"
    );
}

#[test]
fn services_are_configured_by_name_and_used_by_any_plugin() {
    let r = rust_plugin();
    let s = session_with(
        &[&r],
        "services:\n  arm: {type: FakeRobot, config: {x: 0.4}}\n",
    )
    .unwrap();
    let mut l = compile(
        &s,
        "trees:\n  t:\n    NeedsRobot: {robot: arm, x: \"{x}\"}\n",
    )
    .unwrap();
    assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Success);
    assert_eq!(
        l.tree.blackboard().get_by_name("x").unwrap().as_f64(),
        Some(0.4)
    );
    // A node asking for a service that is not configured fails when the tree loads.
    let e = compile(
        &s,
        "trees:\n  t:\n    NeedsRobot: {robot: nothere, x: \"{x}\"}\n",
    )
    .err()
    .expect("expected an error");
    assert!(
        e.contains("tree.yaml:3:5: NeedsRobot:") && e.contains("nothere"),
        "{e}"
    );
    // A client built for another version of the interface is refused, both named.
    let e = compile(&s, "trees:\n  t:\n    NeedsRobotV99: {robot: arm}\n")
        .err()
        .expect("expected an error");
    assert!(
        e.contains("service `arm` (type FakeRobot) implements Robot version 2")
            && e.contains("built for version 99"),
        "{e}"
    );
    // An unknown service type is a config error with its position.
    let e = session_with(&[&r], "services:\n  arm: {type: NoSuchRobot}\n")
        .err()
        .unwrap();
    assert!(
        e.contains("config.yaml:4:3: service `arm`: unknown service type `NoSuchRobot`")
            && e.contains("FakeRobot"),
        "{e}"
    );
}

#[test]
fn halting_a_plugin_task_cancels_its_worker() {
    let r = rust_plugin();
    let s = session_with(&[&r], "").unwrap();
    let mut l = compile(
        &s,
        "trees:\n  t:\n    Timeout:\n      msec: 100\n      child:\n        Slow: {millis: 5000}\n",
    )
    .unwrap();
    tines_tests::assert_timeout_halts_slow(&s, &mut l, Duration::from_millis(5));
}

#[test]
fn a_plugins_enums_work_in_scripts_switch_and_int_ports() {
    let r = rust_plugin();
    let s = session_with(&[&r], "").unwrap();
    let yaml = r#"
trees:
  t:
    Sequence:
      - Script: { code: "c := TestGreen; sum := TestRed + TestBlue" }
      - ScriptCondition: { code: "c == 2 && sum == 5" }
      - Switch3:
          variable: "{c}"
          case_1: TestRed
          case_2: TestGreen
          case_3: TestBlue
          children: [AlwaysFailure, AlwaysSuccess, AlwaysFailure, AlwaysFailure]
      - RetryUntilSuccessful:
          num_attempts: TestRed
          child: AlwaysSuccess
"#;
    let mut l = compile(&s, yaml).unwrap();
    let mut st = tines_engine::Status::Running;
    for i in 0..10 {
        st = l.tree.tick(std::time::Duration::from_millis(i));
        l.tree.tidy();
        if st != tines_engine::Status::Running {
            break;
        }
    }
    assert_eq!(st, tines_engine::Status::Success);
}
