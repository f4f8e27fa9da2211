//! Every class of bad input gets an error naming file, line and column, and says what
//! was expected. None panics or hangs.

use tines_engine::TreeSource;
use tines_tests::{registry, write_files, Script};

/// Loads the first of `files` and returns the diagnostics as `file:line:col: message`.
fn errors(files: &[(&str, &[u8])]) -> Vec<String> {
    let path = write_files("bad", files);
    let s = Script::new();
    match TreeSource::read(&path).compile(&registry(&s)) {
        Ok(_) => panic!("expected errors"),
        Err(e) => e
            .diagnostics
            .iter()
            .map(|d| {
                format!(
                    "{}:{}:{}: {}",
                    d.file.file_name().unwrap().to_string_lossy(),
                    d.line,
                    d.col,
                    d.message
                )
            })
            .collect(),
    }
}

fn one(yaml: &str) -> String {
    let e = errors(&[("t.yaml", yaml.as_bytes())]);
    assert_eq!(e.len(), 1, "{e:#?}");
    e.into_iter().next().unwrap()
}

fn assert_has(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "`{msg}` should contain `{p}`");
    }
}

#[test]
fn malformed_yaml() {
    let e = one("trees:\n  t:\n    Sequence: [AlwaysSuccess\n  u: 3\n");
    assert_has(&e, &["t.yaml:", "malformed YAML"]);
    assert!(
        e.starts_with("t.yaml:3:") || e.starts_with("t.yaml:4:"),
        "{e}"
    );
}

#[test]
fn unknown_node_type_suggests_the_nearest() {
    let e = one("trees:\n  t:\n    Sequence:\n      - AlwaysSucess: {}\n");
    assert_has(
        &e,
        &[
            "t.yaml:4:9:",
            "unknown node type `AlwaysSucess`",
            "did you mean `AlwaysSuccess`?",
        ],
    );
}

#[test]
fn unknown_port() {
    let e = one("trees:\n  t:\n    Sleep: {msec: 3, msecs: 4}\n");
    assert_has(
        &e,
        &[
            "t.yaml:3:22:",
            "unknown port `msecs` of Sleep",
            "its ports are msec",
            "did you mean `msec`?",
        ],
    );
}

#[test]
fn missing_required_port() {
    let e = one("trees:\n  t:\n    Sleep: {}\n");
    assert_has(
        &e,
        &["t.yaml:3:5:", "Sleep is missing required port `msec`"],
    );
}

#[test]
fn literal_of_the_wrong_type() {
    let e = one("trees:\n  t:\n    Sleep: {msec: soon}\n");
    assert_has(
        &e,
        &[
            "t.yaml:3:19:",
            "port `msec` of Sleep is int",
            "found a string `soon`",
        ],
    );
    let e = one("trees:\n  t:\n    RetryUntilSuccessful:\n      num_attempts: 2.5\n      child: {AlwaysSuccess: {}}\n");
    assert_has(&e, &["t.yaml:4:21:", "num_attempts", "is int", "a float"]);
}

#[test]
fn entry_type_mismatch_is_found_at_load() {
    let e = one("trees:\n  t:\n    Sequence:\n      - SetBlackboard: {value: hello, output_key: \"{x}\"}\n      - Sleep: {msec: \"{x}\"}\n");
    assert_has(
        &e,
        &[
            "t.yaml:5:23:",
            "type mismatch",
            "port `msec` of Sleep is int",
            "entry `x` is string",
            "typed at",
        ],
    );
}

#[test]
fn entry_type_mismatch_across_subtree_remapping() {
    let e = one("main: a\ntrees:\n  a:\n    Sequence:\n      - SetBlackboard: {value: hello, output_key: \"{name}\"}\n      - SubTree: {tree: b, ms: \"{name}\"}\n  b:\n    Sleep: {msec: \"{ms}\"}\n");
    assert_has(
        &e,
        &[
            "t.yaml:8:19:",
            "port `msec` of Sleep is int",
            "entry `name` is string",
        ],
    );
}

#[test]
fn reference_to_a_tree_that_does_not_exist() {
    let e = one("main: a\ntrees:\n  a:\n    SubTree: {tree: acquire}\n  acquire_one:\n    AlwaysSuccess: {}\n");
    assert_has(
        &e,
        &[
            "t.yaml:4:21:",
            "tree `acquire`, which is not defined",
            "did you mean `acquire_one`?",
        ],
    );
    let e = one("main: nope\ntrees:\n  a:\n    AlwaysSuccess: {}\n");
    assert_has(&e, &["t.yaml:1:7:", "main tree `nope` is not defined"]);
}

#[test]
fn subtree_cycle() {
    let e = one("main: a\ntrees:\n  a:\n    SubTree: {tree: b}\n  b:\n    Sequence:\n      - SubTree: {tree: a}\n");
    assert_has(&e, &["t.yaml:7:25:", "SubTree cycle: a -> b -> a"]);
}

#[test]
fn missing_include() {
    let e = one("include: [nothere.yaml]\ntrees:\n  a:\n    AlwaysSuccess: {}\n");
    assert_has(
        &e,
        &["t.yaml:1:11:", "cannot read included file", "nothere.yaml"],
    );
}

#[test]
fn cyclic_include() {
    let e = errors(&[
        (
            "a.yaml",
            b"include: [b.yaml]\nmain: t\ntrees:\n  t:\n    AlwaysSuccess: {}\n",
        ),
        ("b.yaml", b"include: [a.yaml]\ntrees: {}\n"),
    ]);
    assert_eq!(e.len(), 1, "{e:#?}");
    assert_has(
        &e[0],
        &[
            "b.yaml:1:11:",
            "include cycle",
            "a.yaml -> ",
            "b.yaml -> ",
            "a.yaml",
        ],
    );
}

#[test]
fn alias_bomb_is_bounded() {
    let mut y = String::from("a: &a [x,x,x,x,x,x,x,x,x,x]\n");
    for (i, c) in "bcdefghij".chars().enumerate() {
        let prev = (b'a' + i as u8) as char;
        y.push_str(&format!("{c}: &{c} [*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev}]\n"));
    }
    y.push_str("trees:\n  t:\n    AlwaysSuccess: {}\n");
    let start = std::time::Instant::now();
    let e = one(&y);
    assert_has(&e, &["t.yaml:", "malformed YAML", "budget"]);
    assert!(start.elapsed().as_secs() < 10, "bounded in time too");
}

#[test]
fn very_deep_nesting_is_bounded() {
    let mut y = String::from("trees:\n  t:\n");
    let depth = 5000;
    y.push_str("    ");
    for _ in 0..depth {
        y.push_str("{Inverter: ");
    }
    y.push_str("{AlwaysSuccess: {}}");
    for _ in 0..depth {
        y.push('}');
    }
    y.push('\n');
    let e = one(&y);
    assert_has(&e, &["t.yaml:3:", "malformed YAML", "limit"]);
    // Deep but valid YAML is refused by the tree depth bound, before any stack runs out.
    let deep = |levels: usize| {
        let mut y = String::from("trees:\n  t:\n");
        let mut ind = 4;
        for _ in 0..levels {
            y.push_str(&format!("{}Inverter:\n", " ".repeat(ind)));
            ind += 2;
        }
        y.push_str(&format!("{}AlwaysSuccess: {{}}\n", " ".repeat(ind)));
        y
    };
    let e = one(&deep(100));
    assert_has(&e, &["tree is nested deeper than 64 levels"]);
    let y = deep(60);
    let path = write_files("deep", &[("t.yaml", y.as_bytes())]);
    let s = Script::new();
    // 60 levels is within both bounds: it loads and ticks.
    let mut l = TreeSource::read(&path)
        .compile(&registry(&s))
        .expect("60 levels load");
    assert_eq!(
        l.tree.tick(std::time::Duration::ZERO),
        tines_engine::Status::Success
    );
}

#[test]
fn not_utf8() {
    let e = one_bytes(b"trees:\n  t:\n    Log: {message: caf\xe9}\n");
    assert_has(&e, &["t.yaml:3:23:", "not valid UTF-8", "0xe9"]);
}

fn one_bytes(b: &[u8]) -> String {
    let e = errors(&[("t.yaml", b)]);
    assert_eq!(e.len(), 1, "{e:#?}");
    e.into_iter().next().unwrap()
}

#[test]
fn wrong_child_counts_and_shapes() {
    let e = one("trees:\n  t:\n    Inverter:\n      child: {AlwaysSuccess: {}}\n      name: x\n      AlwaysFailure: {}\n");
    assert_has(
        &e,
        &["t.yaml:3:5:", "Inverter takes exactly one child, but has 2"],
    );
    let e = one("trees:\n  t:\n    Sequence: []\n");
    assert_has(&e, &["Sequence takes at least one child, but has 0"]);
    let e =
        one("trees:\n  t:\n    Sequence:\n      - AlwaysSuccess: {}\n        AlwaysFailure: {}\n");
    assert_has(
        &e,
        &["t.yaml:4:9:", "expected a node", "a mapping with 2 keys"],
    );
    let e = one("trees:\n  t:\n    Sleep: 5\n");
    assert_has(
        &e,
        &[
            "t.yaml:3:12:",
            "Sleep takes a mapping of ports, but found an int",
        ],
    );
}

#[test]
fn output_ports_need_an_entry() {
    let e = one("trees:\n  t:\n    Emit: {value: 1.0, out: 2.0}\n");
    assert_has(
        &e,
        &["t.yaml:3:29:", "port `out` of Emit is an output", "{out}"],
    );
}

#[test]
fn unknown_top_level_key_and_duplicate_trees() {
    let e = one("mian: t\ntrees:\n  t:\n    AlwaysSuccess: {}\n");
    assert_has(
        &e,
        &[
            "t.yaml:1:1:",
            "unknown top-level key `mian`",
            "did you mean `main`?",
        ],
    );
    let e = errors(&[
        (
            "a.yaml",
            b"include: [b.yaml]\nmain: t\ntrees:\n  t:\n    AlwaysSuccess: {}\n",
        ),
        ("b.yaml", b"trees:\n  t:\n    AlwaysFailure: {}\n"),
    ]);
    assert_eq!(e.len(), 1, "{e:#?}");
    assert_has(
        &e[0],
        &[
            "a.yaml:4:3:",
            "tree `t` is defined twice (first at",
            "b.yaml:2:3",
        ],
    );
}

#[test]
fn duplicate_yaml_keys_are_refused() {
    let e = one("trees:\n  t:\n    Sleep: {msec: 1, msec: 2}\n");
    assert_has(&e, &["t.yaml:3:", "malformed YAML", "duplicate"]);
}

#[test]
fn many_problems_are_reported_at_once() {
    let e = errors(&[("t.yaml", b"trees:\n  t:\n    Sequence:\n      - Slep: {msec: 1}\n      - Sleep: {msec: x}\n      - Sleep: {}\n")]);
    assert_eq!(e.len(), 3, "{e:#?}");
    assert!(e[0].starts_with("t.yaml:4:9:"));
    assert!(e[1].starts_with("t.yaml:5:23:"), "{e:?}");
    assert!(e[2].starts_with("t.yaml:6:9:"));
}

#[test]
fn missing_file() {
    let e = errors(&[("other.yaml", b"")]);
    let _ = e;
    let s = Script::new();
    let err = TreeSource::read(std::path::Path::new("/nonexistent/tree.yaml"))
        .compile(&registry(&s))
        .err()
        .unwrap();
    let d = &err.diagnostics[0];
    assert!(
        d.to_string()
            .starts_with("/nonexistent/tree.yaml:1:1: cannot read tree file"),
        "{d}"
    );
}
