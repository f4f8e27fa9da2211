//! Faulty plugin files and descriptors, one test per fault: each is refused with the file
//! (and the node type, port or service) named, or, for misuse of the host API at run
//! time, answered with an error while the tree's entries stay as they were. The process
//! never dies.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use tines_engine::{Status, TreeSource};
use tines_host::{Session, SessionOptions};
use tines_tests::{scratch_dir, write_files};

/// Compiles `tests/plugins/c/faulty_plugin.c` with `-D` switches into its own directory.
fn faulty(defines: &[&str], file_name: &str) -> PathBuf {
    tines_tests::c_plugin("faulty_plugin.c", defines, file_name, false)
}

fn open(plugin: &Path) -> Result<Session, String> {
    tines_tests::open_config(&format!(
        "plugins:\n  - {:?}\n",
        plugin.display().to_string()
    ))
}

/// Opens the plugin built with `define`; it must be refused with every one of `want`
/// in the message, and the file's name.
fn refused(define: &str, want: &[&str]) {
    let file = format!("lib{}.so", define.to_lowercase());
    let p = faulty(&[define], &file);
    let e = match open(&p) {
        Ok(_) => panic!("{define}: the plugin was accepted"),
        Err(e) => e,
    };
    assert!(e.contains(&file), "{define}: the file is named: {e}");
    for w in want {
        assert!(e.contains(w), "{define}: `{w}` in: {e}");
    }
}

#[test]
fn the_faulty_plugin_without_faults_loads() {
    let p = faulty(&[], "libfaulty.so");
    let s = open(&p).unwrap();
    let names: Vec<&str> = s.plugins[0]
        .nodes
        .iter()
        .map(|n| n.spec.name.as_str())
        .collect();
    assert_eq!(names, ["Writer", "Fine"]);
}

#[test]
fn null_tables_with_counts_are_refused() {
    refused(
        "FAULT_NULL_NODES",
        &["plugin `faulty`", "node table is NULL but its count is 2"],
    );
    refused(
        "FAULT_NULL_SERVICES",
        &["service table is NULL but its count is 3"],
    );
    refused(
        "FAULT_NULL_PORTS",
        &[
            "node type `Writer`",
            "port table is NULL but its count is 5",
        ],
    );
}

#[test]
fn null_functions_are_refused() {
    refused("FAULT_NULL_TICK", &["node type `Writer`", "`tick` is NULL"]);
    refused("FAULT_NULL_HALT", &["node type `Writer`", "`halt` is NULL"]);
    refused(
        "FAULT_NULL_VTABLE",
        &["service type `FaultyRobot`", "vtable is NULL"],
    );
    refused(
        "FAULT_ROBOT_NULL_FN",
        &[
            "service type `FaultyRobot`",
            "Robot vtable: `move_to` is NULL",
        ],
    );
    refused("FAULT_NULL_DESCRIPTOR", &["returned NULL"]);
}

#[test]
fn a_robot_built_for_robot_version_1_is_refused_saying_what_changed() {
    refused(
        "FAULT_ROBOT_V1",
        &[
            "service type `FaultyRobot`",
            "implements Robot version 1",
            "this tines has Robot version 2",
            "Cartesian tool pose and a twist",
            "Moving from Robot version 1",
        ],
    );
}

#[test]
fn bad_names_are_refused() {
    refused(
        "FAULT_NULL_NODE_NAME",
        &["node type #0: name is NULL with length 6"],
    );
    refused("FAULT_EMPTY_NODE_NAME", &["node type #0: name is empty"]);
    refused("FAULT_UTF8_NODE_NAME", &["node type #0: name is not UTF-8"]);
    refused(
        "FAULT_NULL_PORT_NAME",
        &["node type `Writer`: port #0: name is NULL with length 3"],
    );
    refused(
        "FAULT_SPACE_PORT_NAME",
        &["port #0: name `my src` may hold only letters, digits and `_`"],
    );
    refused("FAULT_NULL_PLUGIN_NAME", &["plugin name is NULL"]);
    refused("FAULT_EMPTY_PLUGIN_NAME", &["plugin name is empty"]);
    refused("FAULT_UTF8_PLUGIN_NAME", &["plugin name is not UTF-8"]);
}

#[test]
fn garbage_pointers_and_counts_are_refused_not_followed() {
    refused(
        "FAULT_GARBAGE_NODES",
        &["node table at 0x1000 with 2 entries is not readable memory"],
    );
    refused(
        "FAULT_GARBAGE_NODE_NAME",
        &["node type #0: name points at 0x2000, which is not readable memory"],
    );
    refused(
        "FAULT_GARBAGE_DEFAULT",
        &["default of port `src` of `Writer` points at 0x3000"],
    );
    refused(
        "FAULT_HUGE_COUNT",
        &["node table claims 1099511627776 entries"],
    );
}

#[test]
fn a_default_of_the_wrong_type_is_refused() {
    refused(
        "FAULT_STRING_DEFAULT",
        &["default of port `src` of `Writer` is string, but the port is float"],
    );
}

#[test]
fn duplicate_ports_and_node_types_are_refused() {
    refused(
        "FAULT_DUPLICATE_PORT",
        &["port `mode` of `Writer` is declared twice"],
    );
    refused(
        "FAULT_DUPLICATE_NODE",
        &["node type `Writer` is declared twice in this plugin"],
    );
}

/// Ticks one Writer in `mode` with `src` bound to entry `x` (which holds 7.0); returns
/// (ok, error, x afterwards).
fn write_with(mode: &str) -> (bool, String, f64) {
    let p = faulty(&[], "libfaulty.so");
    let s = open(&p).unwrap();
    let yaml = format!(
        "trees:\n  t:\n    Sequence:\n      - SetBlackboard: {{output_key: \"{{x}}\", value: 7.0}}\n      - Writer: {{src: \"{{x}}\", mode: {mode}, dst: \"{{y}}\", ok: \"{{ok}}\", error: \"{{err}}\"}}\n"
    );
    let tree = write_files("tree", &[("tree.yaml", yaml.as_bytes())]);
    let mut l = s
        .compile(TreeSource::read(&tree))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Success);
    let bb = l.tree.blackboard();
    (
        bb.get_by_name("ok").unwrap().as_bool().unwrap(),
        bb.get_by_name("err").unwrap().as_str().unwrap().to_string(),
        bb.get_by_name("x").unwrap().as_f64().unwrap(),
    )
}

#[test]
fn set_output_on_an_input_port_is_refused_and_the_entry_kept() {
    let (ok, error, x) = write_with("input");
    assert!(!ok, "set_output on an input returns false");
    assert!(
        error.contains("port #0: `src` is an input port and cannot be written"),
        "{error}"
    );
    assert_eq!(x, 7.0, "the parent's entry is untouched");
}

#[test]
fn set_output_on_a_port_out_of_range_is_refused() {
    let (ok, error, x) = write_with("range");
    assert!(!ok);
    assert!(
        error.contains("port #99: no such port: this node type has 5 ports"),
        "{error}"
    );
    assert_eq!(x, 7.0);
}

#[test]
fn reads_of_bad_ports_find_nothing() {
    let (ok, _, _) = write_with("read");
    assert!(
        !ok,
        "get_input of #99 and of an output port both return false"
    );
    let (ok, error, _) = write_with("good");
    assert!(ok, "the well-behaved write works: {error}");
}

#[test]
fn broken_values_from_a_c_plugin_are_refused_with_the_reason() {
    for (mode, want) in tines_tests::BROKEN_VALUES {
        let (ok, error, x) = write_with(mode);
        assert!(!ok, "{mode}: set_output returns false");
        assert!(
            error.contains("`dst`") && error.contains(want),
            "{mode}: {error}"
        );
        assert_eq!(x, 7.0, "{mode}: nothing else changed");
    }
}

#[test]
fn a_c_leaf_that_returns_skipped_fails() {
    let p = faulty(&[], "libfaulty.so");
    let s = open(&p).unwrap();
    let yaml = "trees:\n  t:\n    Writer: {src: 1.0, mode: skip}\n";
    let tree = write_files("tree", &[("tree.yaml", yaml.as_bytes())]);
    let mut l = s
        .compile(TreeSource::read(&tree))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Failure);
}

/// A copy of a real plugin cut at `len` bytes.
fn truncated_copy(len_of: impl Fn(u64) -> u64, name: &str) -> PathBuf {
    let good = faulty(&[], "libfaulty.so");
    let bytes = std::fs::read(&good).unwrap();
    let n = len_of(bytes.len() as u64) as usize;
    let dir = scratch_dir("truncated");
    let p = dir.join(name);
    std::fs::write(&p, &bytes[..n]).unwrap();
    p
}

#[test]
fn a_truncated_plugin_is_refused_before_dlopen() {
    for (cut, name) in [
        (
            Box::new(|n: u64| n / 2) as Box<dyn Fn(u64) -> u64>,
            "libhalf.so",
        ),
        (Box::new(|n: u64| n - 1), "libminus1.so"),
        (Box::new(|_| 40), "libheader.so"),
        (Box::new(|_| 70), "libph.so"),
        (Box::new(|_| 3), "libtiny.so"),
    ] {
        let p = truncated_copy(cut, name);
        let e = open(&p).err().expect("a truncated file is refused");
        assert!(e.contains(name), "{e}");
        assert!(
            e.contains("truncated") || e.contains("only 3 bytes"),
            "{name}: {e}"
        );
    }
}

#[test]
fn random_bytes_are_refused_and_reported_by_a_scan() {
    let dir = scratch_dir("random");
    // Fixed pseudo-random bytes (xorshift), so the test is the same on every run.
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let bytes: Vec<u8> = (0..4096)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x as u8
        })
        .collect();
    std::fs::write(dir.join("librandom.so"), &bytes).unwrap();
    // A truncated real plugin and a text file beside it.
    let good = std::fs::read(faulty(&[], "libfaulty.so")).unwrap();
    std::fs::write(dir.join("libcut.so"), &good[..good.len() / 3]).unwrap();
    std::fs::write(dir.join("libnotes.so"), b"just some notes\n").unwrap();
    let e = open(&dir.join("librandom.so")).err().unwrap();
    assert!(
        e.contains("librandom.so") && e.contains("ELF magic number"),
        "{e}"
    );
    let search = tines_host::SearchPath {
        dirs: vec![(dir.clone(), "test".into())],
    };
    let (ok, bad) = tines_host::scan(&search);
    assert!(ok.is_empty());
    let all = bad.join("\n");
    for f in ["librandom.so", "libcut.so", "libnotes.so"] {
        assert!(all.contains(f), "{f} is reported by the scan: {all}");
    }
    assert!(all.contains("truncated"), "{all}");
}

#[test]
fn other_elf_files_are_refused_with_what_they_are() {
    let dir = scratch_dir("elfkinds");
    let src = dir.join("x.c");
    std::fs::write(
        &src,
        "int f(void) { return 1; }\nint main(void) { return f(); }\n",
    )
    .unwrap();
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let obj = dir.join("libobj.so");
    assert!(Command::new(&cc)
        .arg("-c")
        .arg(&src)
        .arg("-o")
        .arg(&obj)
        .status()
        .unwrap()
        .success());
    let e = open(&obj).err().unwrap();
    assert!(e.contains("a relocatable object (.o)"), "{e}");
    // An ELF header claiming another machine.
    let mut bytes = std::fs::read(faulty(&[], "libfaulty.so")).unwrap();
    bytes[18] = 0x28; // EM_ARM
    bytes[19] = 0;
    let arm = dir.join("libarm.so");
    std::fs::write(&arm, &bytes).unwrap();
    let e = open(&arm).err().unwrap();
    assert!(e.contains("built for ARM, but this host is"), "{e}");
}

#[test]
fn dlopen_failures_keep_dlerror_s_reason() {
    // A library that needs a symbol nothing provides: valid ELF, but dlopen (with
    // RTLD_NOW) refuses it.
    let dir = scratch_dir("undef");
    let src = dir.join("u.c");
    std::fs::write(
        &src,
        "extern int tines_no_such_symbol_anywhere(void);\nint use(void) { return tines_no_such_symbol_anywhere(); }\n",
    )
    .unwrap();
    let lib = dir.join("libundef.so");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    assert!(Command::new(&cc)
        .args(["-shared", "-fPIC", "-Wl,-z,now"])
        .arg(&src)
        .arg("-o")
        .arg(&lib)
        .status()
        .unwrap()
        .success());
    let e = open(&lib).err().unwrap();
    assert!(
        e.contains("libundef.so") && e.contains("tines_no_such_symbol_anywhere"),
        "dlerror's reason is kept: {e}"
    );
}

#[test]
fn plugin_path_flag_must_name_a_folder() {
    let dir = scratch_dir("flagdir");
    let file = dir.join("a_file");
    std::fs::write(&file, b"x").unwrap();
    for (p, want) in [
        (dir.join("missing"), "no such directory"),
        (file, "is a file, not a directory"),
    ] {
        let e = Session::open(
            &SessionOptions {
                plugin_path: vec![p.clone()],
                ..Default::default()
            },
            None,
        )
        .err()
        .unwrap()
        .to_string();
        assert!(
            e.contains(&format!("--plugin-path {}", p.display())) && e.contains(want),
            "{e}"
        );
    }
}
