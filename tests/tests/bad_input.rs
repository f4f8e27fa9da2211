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
    // Loose: a blow-up would take minutes, and the test shares the CPU with the
    // loader's other bombs running beside it.
    assert!(start.elapsed().as_secs() < 30, "bounded in time too");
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

// ---- Issue 13's "Inputs" cases ------------------------------------------------------

/// Fails the test if `f` takes longer than `limit` (a hang would otherwise stall CI).
fn within<T: Send + 'static>(
    limit: std::time::Duration,
    f: impl FnOnce() -> T + Send + 'static,
) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(limit)
        .unwrap_or_else(|_| panic!("took longer than {limit:?}"))
}

#[test]
fn include_of_dev_zero_or_a_fifo_is_refused_at_once() {
    let e = within(std::time::Duration::from_secs(5), || {
        errors(&[(
            "t.yaml",
            b"include: [/dev/zero]\ntrees:\n  t: {AlwaysSuccess: {}}\n",
        )])
    });
    assert_eq!(e.len(), 1, "{e:#?}");
    assert_has(
        &e[0],
        &["t.yaml:1:11:", "/dev/zero", "a device, not a regular file"],
    );
    let d = tines_tests::scratch_dir("fifo");
    let fifo = d.join("pipe.yaml");
    let ok = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(ok.success());
    let tree = d.join("t.yaml");
    std::fs::write(
        &tree,
        "include: [pipe.yaml]\ntrees:\n  t: {AlwaysSuccess: {}}\n",
    )
    .unwrap();
    let e = within(std::time::Duration::from_secs(5), move || {
        let s = Script::new();
        TreeSource::read(&tree)
            .compile(&registry(&s))
            .err()
            .expect("refused")
            .to_string()
    });
    assert_has(
        &e,
        &["t.yaml:1:11:", "a FIFO (named pipe), not a regular file"],
    );
    // The root file itself, too.
    let e = within(std::time::Duration::from_secs(5), || {
        TreeSource::read(std::path::Path::new("/dev/zero"))
            .read_errors()
            .iter()
            .map(|d| d.to_string())
            .collect::<Vec<_>>()
    });
    assert_eq!(e.len(), 1, "{e:?}");
    assert_has(&e[0], &["/dev/zero:1:1:", "a device"]);
}

#[test]
fn a_file_over_the_size_limit_is_cut_off_while_reading() {
    let big = vec![b'#'; tines_engine::format::MAX_FILE_BYTES + 10];
    let e = errors(&[("t.yaml", &big)]);
    assert_eq!(e.len(), 1, "{e:?}");
    assert_has(&e[0], &["t.yaml:1:1:", "the limit is 16777216 bytes"]);
}

#[test]
fn the_subtree_error_bomb_gives_one_error_quickly() {
    // Nine levels of ten SubTrees over one misspelt leaf: 10^9 instances if expanded.
    let mut y = String::from("main: l0\ntrees:\n");
    for i in 0..9 {
        y.push_str(&format!("  l{i}:\n    Sequence:\n"));
        for _ in 0..10 {
            y.push_str(&format!("      - SubTree: {{tree: l{}}}\n", i + 1));
        }
    }
    y.push_str("  l9:\n    AlwaysSucces: {}\n");
    let e = within(std::time::Duration::from_secs(10), move || {
        errors(&[("t.yaml", y.as_bytes())])
    });
    assert_eq!(e.len(), 1, "{e:#?}");
    assert_has(
        &e[0],
        &[
            "unknown node type `AlwaysSucces`",
            "did you mean `AlwaysSuccess`?",
        ],
    );
}

#[test]
fn the_node_count_limit_is_said_once() {
    let mut y = String::from("main: t\ntrees:\n  t:\n    Sequence:\n");
    for _ in 0..1001 {
        y.push_str("      - SubTree: {tree: k}\n");
    }
    y.push_str("  k:\n    Sequence:\n");
    for _ in 0..1000 {
        y.push_str("      - AlwaysSuccess: {}\n");
    }
    let e = within(std::time::Duration::from_secs(60), move || {
        errors(&[("t.yaml", y.as_bytes())])
    });
    assert_eq!(e.len(), 1, "{e:#?}");
    assert_has(&e[0], &["more than 1000000 nodes"]);
}

#[test]
fn unknown_yaml_tags_are_refused() {
    let e = one("trees:\n  t:\n    Sleep: {msec: !ms 5}\n");
    assert_has(&e, &["t.yaml:3:23:", "unknown YAML tag `!ms`"]);
    // The core schema's own tags still work.
    let s = Script::new();
    let p = write_files(
        "tags",
        &[("t.yaml", b"trees:\n  t:\n    Sleep: {msec: !!int 5}\n")],
    );
    assert!(TreeSource::read(&p).compile(&registry(&s)).is_ok());
}

#[test]
fn tree_names_are_strings() {
    for y in [
        "trees:\n  [a]: {AlwaysSuccess: {}}\n",
        "trees:\n  ~: {AlwaysSuccess: {}}\n",
    ] {
        let e = one(y);
        assert_has(&e, &["t.yaml:2:3:", "a tree's name is a string"]);
    }
}

#[test]
fn children_given_as_a_mapping_are_refused() {
    let e = one("trees:\n  t:\n    Sequence: {AlwaysSuccess: {}}\n");
    assert_has(
        &e,
        &[
            "t.yaml:3:16:",
            "the children of Sequence are a list",
            "`Sequence: [AlwaysSuccess: {...}, ...]`",
        ],
    );
    let e = errors(&[(
        "t.yaml",
        b"trees:\n  t:\n    Sequence: {AlwaysSuccess: {}, AlwaysFailure: {}}\n",
    )]);
    assert_eq!(e.len(), 2, "one per child, no follow-on: {e:#?}");
}

#[test]
fn a_misspelt_subtree_setting_gets_a_suggestion() {
    let e = one("main: t\ntrees:\n  t:\n    SubTree: {tree: u, _autorempa: true}\n  u:\n    AlwaysSuccess: {}\n");
    assert_has(
        &e,
        &[
            "t.yaml:4:24:",
            "unknown SubTree setting `_autorempa`",
            "did you mean `_autoremap`?",
        ],
    );
}

#[test]
fn an_unused_subtree_remap_is_refused() {
    let e = one("main: t\ntrees:\n  t:\n    SubTree: {tree: u, tagret: \"{item}\"}\n  u:\n    Log: {message: \"{target}\"}\n");
    assert_has(
        &e,
        &[
            "t.yaml:4:24:",
            "SubTree remaps `tagret`",
            "tree `u` never uses `{tagret}`",
        ],
    );
}

#[test]
fn malformed_entry_references_are_refused() {
    for (v, col) in [("\"{item\"", 43), ("\"{{item}}\"", 43)] {
        let e = one(&format!(
            "trees:\n  t:\n    SetBlackboard: {{value: 1, output_key: {v}}}\n"
        ));
        assert_has(
            &e,
            &[
                &format!("t.yaml:3:{col}:"),
                "is not a well-formed blackboard entry",
                "did you mean \"{item}\"?",
            ],
        );
    }
    // In a SubTree remap too.
    let e = one("main: t\ntrees:\n  t:\n    SubTree: {tree: u, x: \"{item\"}\n  u:\n    Log: {message: \"{x}\"}\n");
    assert_has(&e, &["t.yaml:4:27:", "`{item` is not a well-formed"]);
}

#[test]
fn an_unquoted_entry_gets_a_hint_to_quote_it() {
    let e = one("trees:\n  t:\n    SetBlackboard: {value: 1, output_key: {item}}\n");
    assert_has(
        &e,
        &[
            "t.yaml:3:43:",
            "`{item}` without quotes is a YAML mapping",
            "write \"{item}\" in quotes",
        ],
    );
}

#[test]
fn parser_messages_are_in_the_users_terms() {
    let e = one("trees:\n  t: {AlwaysSuccess: {}}\n---\ntrees:\n  u: {AlwaysSuccess: {}}\n");
    assert_has(&e, &["t.yaml:4:1:", "a second one starts here (`---`)"]);
    assert!(!e.contains("from_str_multiple"), "{e}");
    let e = one("trees:\n  t: {AlwaysSuccess: {}}\n  t: {AlwaysFailure: {}}\n");
    assert_has(&e, &["t.yaml:3:3:", "duplicate key `t`: it appears twice"]);
    assert!(!e.contains("DuplicateKeyPolicy"), "{e}");
}

#[test]
fn a_bare_misspelt_leaf_gets_a_suggestion() {
    let e = one("trees:\n  t:\n    Sequence:\n      - AlwaysSucces\n");
    assert_has(
        &e,
        &[
            "t.yaml:4:9:",
            "unknown node type `AlwaysSucces`",
            "did you mean `AlwaysSuccess`?",
        ],
    );
}

#[test]
fn integers_beyond_64_bits_are_called_integers() {
    let e = one("trees:\n  t:\n    Sleep: {msec: 99999999999999999999999}\n");
    assert_has(&e, &["t.yaml:3:19:", "integer does not fit in 64 bits"]);
    assert!(!e.contains("float"), "{e}");
}

// ---- Config files and the sim world's settings ---------------------------------------

/// Opens a session on config `text` (the sim plugin, the repository's foods and plates)
/// with `overrides`, and returns its diagnostics as `file:line:col: message` (or
/// `--flag: message`), file names shortened.
fn config_errors(text: &str, overrides: &[(&str, &str)]) -> Vec<String> {
    let root = tines_tests::workspace_root();
    let text = text
        .replace(
            "FOODS",
            &root.join("config/foods.yaml").display().to_string(),
        )
        .replace(
            "PLATE",
            &root.join("config/plates/plate1.yaml").display().to_string(),
        );
    let cfg = write_files("cfg", &[("c.yaml", text.as_bytes())]);
    let exe_dir = tines_tests::build_dir();
    let opts = tines_host::SessionOptions {
        config: Some(cfg.clone()),
        plugin_path: vec![exe_dir],
        overrides: overrides
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        ..Default::default()
    };
    let dir = cfg.parent().unwrap().display().to_string();
    match within(std::time::Duration::from_secs(20), move || {
        tines_host::Session::open(&opts, None)
            .map(|_| ())
            .map_err(|e| e.to_string())
    }) {
        Ok(()) => vec![],
        Err(e) => e
            .lines()
            .map(|l| l.replace(&format!("{dir}/"), ""))
            .collect(),
    }
}

fn world(sim: &str, extra: &str) -> String {
    format!(
        "plugins: [sim]\nservices:\n  world:\n    type: SimWorld\n    config:\n      foods: FOODS\n      plate: PLATE\n      print_summary: false\n{extra}      sim: {sim}\n  robot: {{type: SimRobot}}\n  cam: {{type: SimCamera, config: {{camera: wrist}}}}\nflags:\n  seed: services.world.config.seed\n  items: services.world.config.items\n"
    )
}

#[test]
fn the_sim_worlds_settings_are_range_checked_at_their_key() {
    let cases: &[(&str, &str)] = &[
        (
            "{physics_hz: 1.0e10}",
            "`sim.physics_hz` must be between 1 and 100000 Hz",
        ),
        (
            "{ft_rate_hz: 0}",
            "`sim.ft_rate_hz` must be between 1 and 100000 Hz, got 0",
        ),
        ("{ft_noise_n: -0.1}", "`sim.ft_noise_n` must be between 0"),
        ("{max_speed_m_s: -1}", "`sim.max_speed_m_s` must be between"),
        (
            "{fork_stiffness_n_per_mm: -4}",
            "`sim.fork_stiffness_n_per_mm` must be between 0 and",
        ),
        (
            "{tine_height_sd_mm: 1e9}",
            "`sim.tine_height_sd_mm` must be between 0 and 10 mm",
        ),
        (
            "{overhead: {width: 0}}",
            "`sim.overhead.width` must be between 1 and 8192 px, got 0",
        ),
        (
            "{overhead: {width: 60000, height: 60000}}",
            "`sim.overhead.width` must be between 1 and 8192 px, got 60000",
        ),
        (
            "{workspace_min: [0.8, 0.3, 0.6], workspace_max: [0.25, -0.3, 0.0]}",
            "`sim.workspace_min` must be below `sim.workspace_max` on every axis",
        ),
    ];
    for (sim, want) in cases {
        let e = config_errors(&world(sim, ""), &[]);
        assert!(
            e.iter()
                .any(|l| l.starts_with("c.yaml:9:") && l.contains(want)),
            "{sim}: want `{want}` at c.yaml:9: in {e:#?}"
        );
        // The services that need the world are counted, not reported again.
        assert!(
            e.iter()
                .any(|l| l.contains("could not start either: robot, cam need `world`")),
            "{e:#?}"
        );
        let problems = if sim.contains("height:") { 2 } else { 1 };
        assert_eq!(e.len(), problems, "one per key, with the count: {e:#?}");
    }
}

#[test]
fn item_counts_are_range_checked_for_the_key_and_the_flag() {
    for n in ["100000", "10000000000", "9223372036854775807"] {
        let e = within(std::time::Duration::from_secs(20), move || {
            config_errors(&world("{}", &format!("      items: {n}\n")), &[])
        });
        assert!(
            e.iter().any(|l| l.starts_with("c.yaml:9:7:")
                && l.contains(&format!("`items` must be between 0 and 500, got {n}"))),
            "{n}: {e:#?}"
        );
        let e = config_errors(&world("{}", ""), &[("items", n)]);
        assert!(
            e.iter()
                .any(|l| l.starts_with("--items: ")
                    && l.contains("`items` must be between 0 and 500")),
            "--items {n}: {e:#?}"
        );
    }
}

#[test]
fn a_bad_flag_value_names_the_flag_not_the_config_line() {
    let e = config_errors(&world("{}", ""), &[("seed", "-1")]);
    assert!(
        e[0].starts_with("--seed: service `world`: `seed`: "),
        "{e:#?}"
    );
    assert!(!e[0].contains("line 1 column"), "{e:#?}");
    assert_eq!(e.len(), 1, "{e:#?}");
    let e = config_errors(&world("{}", ""), &[("services.world.config.seed", "x")]);
    assert!(
        e[0].starts_with("--set services.world.config.seed: "),
        "{e:#?}"
    );
    let e = config_errors(&world("{}", ""), &[("services.nope.config.seed", "1")]);
    assert!(
        e[0].starts_with("--set services.nope.config.seed: ") && e[0].contains("no service `nope`"),
        "{e:#?}"
    );
}

#[test]
fn a_sim_camera_must_say_which_camera() {
    let text = world("{}", "").replace(
        "cam: {type: SimCamera, config: {camera: wrist}}",
        "cam: {type: SimCamera}",
    );
    let e = config_errors(&text, &[]);
    assert_eq!(e.len(), 1, "{e:#?}");
    assert!(
        e[0].starts_with("c.yaml:11:3: service `cam`: `camera` is required: overhead or wrist"),
        "{e:#?}"
    );
}

#[test]
fn config_typos_and_null_service_names_are_refused() {
    let e = config_errors("plugins: [sim]\nservces:\n  world: {type: SimWorld}\n", &[]);
    assert!(
        e[0].starts_with("c.yaml:2:1: unknown top-level key `servces`; did you mean `services`?"),
        "{e:#?}"
    );
    let e = config_errors("plugin: [sim]\n", &[]);
    assert!(
        e[0].starts_with("c.yaml:1:1: unknown top-level key `plugin`; did you mean `plugins`?"),
        "{e:#?}"
    );
    let e = config_errors("plugins: [sim]\nservices:\n  ~: {type: SimWorld}\n", &[]);
    assert!(
        e[0].starts_with("c.yaml:3:3: a service needs a name"),
        "{e:#?}"
    );
    let e = config_errors("plugins: [sim]\nservices:\n  w: {tpye: SimWorld}\n", &[]);
    assert!(
        e[0].contains("unknown key `tpye` (expected type, config); did you mean `type`?"),
        "{e:#?}"
    );
    let e = config_errors("plugins: [sim]\nservices:\n  w: {type: SimWrold}\n", &[]);
    assert!(e[0].contains("did you mean `SimWorld`?"), "{e:#?}");
    let e = config_errors("engine: {tick_deadline_s: 0}\n", &[]);
    assert!(
        e[0].starts_with(
            "c.yaml:1:27: `tick_deadline_s` is between 0.001 and 86400 seconds, got 0"
        ),
        "{e:#?}"
    );
    let e = config_errors("---\nplugins: []\n---\nplugins: []\n", &[]);
    assert!(e[0].contains("a second one starts here"), "{e:#?}");
}

#[test]
fn checks_open_no_service() {
    // A world whose record file would be created if the service started.
    let d = tines_tests::scratch_dir("unstarted");
    let record = d.join("record.jsonl");
    let text = world("{}", &format!("      record: {}\n", record.display()));
    let root = tines_tests::workspace_root();
    let text = text
        .replace(
            "FOODS",
            &root.join("config/foods.yaml").display().to_string(),
        )
        .replace(
            "PLATE",
            &root.join("config/plates/plate1.yaml").display().to_string(),
        );
    let cfg = d.join("c.yaml");
    std::fs::write(&cfg, text).unwrap();
    let exe_dir = tines_tests::build_dir();
    let opts = tines_host::SessionOptions {
        config: Some(cfg),
        plugin_path: vec![exe_dir],
        ..Default::default()
    };
    let s = tines_host::Session::open_unstarted(&opts, None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.services.list().len(), 3, "declared");
    drop(s);
    assert!(!record.exists(), "nothing was started");
    let s = tines_host::Session::open(&opts, None).unwrap_or_else(|e| panic!("{e}"));
    assert!(record.exists(), "a started world opens its record");
    drop(s);
}

/// Every shipped tree and config, cut short at many lengths and with bytes flipped (a
/// copy interrupted mid-write, a bad disk, an editor's crash): each load either succeeds
/// or gives diagnostics that name the file and a line and column inside it. None panics.
#[test]
fn truncated_and_corrupted_shipped_files_give_placed_errors() {
    let root = tines_tests::workspace_root();
    let mut files: Vec<std::path::PathBuf> = ["trees", "trees/common", "config"]
        .iter()
        .flat_map(|d| std::fs::read_dir(root.join(d)).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
        .collect();
    files.sort();
    assert!(files.len() >= 8, "{files:?}");
    let dir = tines_tests::scratch_dir("corrupt");
    let mut x = 0x2545_f491_4f6c_dd1d_u64;
    let mut loads = 0;
    for f in &files {
        let text = std::fs::read(f).unwrap();
        let is_config = f.parent().unwrap().ends_with("config");
        let mut variants: Vec<Vec<u8>> = (1..24)
            .map(|k| text[..text.len() * k / 24].to_vec())
            .collect();
        for _ in 0..8 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let mut v = text.clone();
            for j in 0..3 {
                let at = (x >> (j * 16)) as usize % v.len();
                v[at] ^= 1 << ((x >> (48 + j)) % 8);
            }
            variants.push(v);
        }
        for v in variants {
            // Same folder layout as the original, so includes resolve alike.
            let copy = dir.join(f.file_name().unwrap());
            std::fs::write(&copy, &v).unwrap();
            let lines = (v.split(|b| *b == b'\n').count() + 1) as u32;
            let diags = std::panic::catch_unwind(|| {
                if is_config {
                    tines_host::Config::load(&copy).err().map(|e| e.diagnostics)
                } else {
                    let s = Script::new();
                    TreeSource::read(&copy)
                        .compile(&registry(&s))
                        .err()
                        .map(|e| e.diagnostics)
                }
            })
            .unwrap_or_else(|_| {
                panic!(
                    "{} panicked on {:?}",
                    f.display(),
                    String::from_utf8_lossy(&v)
                )
            });
            loads += 1;
            for d in diags.unwrap_or_default() {
                assert!(!d.file.as_os_str().is_empty(), "a file is named: {d}");
                if d.file == copy {
                    assert!(
                        d.line >= 1 && d.line <= lines && d.col >= 1,
                        "placed inside the file ({lines} lines): {d}"
                    );
                }
            }
        }
    }
    assert!(loads > 200, "{loads}");
}
