//! The C plugin of `docs/plugins.md`, built the way an outsider would: the code blocks of
//! "A C plugin, step by step" pasted into one file, compiled with the command the guide
//! gives against the header alone, then loaded and ticked. If the guide drifts from the
//! header or the host, this fails.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use tines_engine::{Status, TreeSource};
use tines_host::{Session, SessionOptions};
use tines_tests::{scratch_dir, workspace_root, write_files};

/// The ```c blocks of the guide between the headings `from` and `to`.
fn c_blocks(from: &str, to: &str) -> String {
    let doc = std::fs::read_to_string(workspace_root().join("docs/plugins.md")).unwrap();
    let start = doc
        .find(from)
        .unwrap_or_else(|| panic!("`{from}` in the guide"));
    let end = doc[start..]
        .find(to)
        .map(|e| start + e)
        .unwrap_or(doc.len());
    let mut code = String::new();
    let mut inside = false;
    for line in doc[start..end].lines() {
        match (inside, line.trim_start()) {
            (false, "```c") => inside = true,
            (true, "```") => inside = false,
            (true, l) => {
                code.push_str(l);
                code.push('\n');
            }
            _ => {}
        }
    }
    assert!(!code.is_empty(), "C code between `{from}` and `{to}`");
    code
}

fn cc(src: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()))
        // The guide's command, with warnings made errors.
        .args([
            "-std=c11", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC",
        ])
        .args(extra)
        .arg("-I")
        .arg(tines_abi::HEADER_DIR)
        .arg(src)
        .arg("-o")
        .arg(out)
        .output()
        .expect("a C compiler (cc) on PATH")
}

#[test]
fn the_guide_s_c_plugin_builds_loads_and_ticks() {
    let dir = scratch_dir("guide");
    let src = dir.join("my_c_nodes.c");
    std::fs::write(
        &src,
        c_blocks("### 2. The node functions", "### 4. Compile"),
    )
    .unwrap();
    let lib = dir.join("libmy_c_nodes.so");
    let o = cc(&src, &lib, &[]);
    assert!(
        o.status.success(),
        "the guide's C plugin compiles:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // Found by name from a tree in the same folder, as the guide says.
    let tree = write_files(
        "guide-tree",
        &[(
            "tree.yaml",
            b"plugins: [my_c_nodes]\ntrees:\n  t:\n    Sequence:\n      - Above: {value: 0.7}\n      - Inverter:\n          Above: {value: 0.2, threshold: 0.5}\n",
        )],
    );
    std::fs::copy(&lib, tree.parent().unwrap().join("libmy_c_nodes.so")).unwrap();
    let source = TreeSource::read(&tree);
    let s =
        Session::open(&SessionOptions::default(), Some(&source)).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.plugins[0].name, "my_c_nodes");
    let mut l = s.compile(source).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.tick(&mut l.tree, Duration::ZERO), Status::Success);
    // The required port is checked when the tree loads.
    let bad = write_files(
        "guide-bad",
        &[(
            "tree.yaml",
            b"plugins: [my_c_nodes]\ntrees:\n  t:\n    Above: {}\n",
        )],
    );
    std::fs::copy(&lib, bad.parent().unwrap().join("libmy_c_nodes.so")).unwrap();
    let source = TreeSource::read(&bad);
    let s = Session::open(&SessionOptions::default(), Some(&source)).unwrap();
    let e = s.compile(source).err().unwrap().to_string();
    assert!(e.contains("missing required port `value`"), "{e}");
}

#[test]
fn the_guide_s_c_service_client_compiles() {
    let dir = scratch_dir("guide-svc");
    let src = dir.join("reach.c");
    let code = format!(
        "#include <stdlib.h>\n#include \"tines_plugin.h\"\n{}",
        c_blocks(
            "### Using a service from C",
            "To **provide** a service from C"
        )
    );
    std::fs::write(&src, code).unwrap();
    let o = cc(
        &src,
        &dir.join("reach.o"),
        &["-fsyntax-only", "-Wno-unused-function"],
    );
    assert!(
        o.status.success(),
        "the guide's service client compiles:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn the_guide_s_logging_snippet_compiles() {
    let dir = scratch_dir("guide-log");
    let src = dir.join("log.c");
    let code = format!(
        "#include \"tines_plugin.h\"\nvoid example(const tines_host_api *host);\nvoid example(const tines_host_api *host) {{\n{}}}\n",
        c_blocks("### Logging and spans", "### Using a service from C")
    );
    std::fs::write(&src, code).unwrap();
    let o = cc(&src, &dir.join("log.o"), &["-fsyntax-only"]);
    assert!(
        o.status.success(),
        "the guide's logging snippet compiles:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The guide's and the README's Rust nodes are compiled as part of the Rust test plugin
/// (`tests/plugins/rust/src/guide.rs`): each block, less its `use` lines and
/// `export_plugin!`, must still appear there word for word.
#[test]
fn the_guide_s_rust_examples_are_the_ones_compiled() {
    let guide =
        std::fs::read_to_string(workspace_root().join("tests/plugins/rust/src/guide.rs")).unwrap();
    let squash = |t: &str| t.split_whitespace().collect::<Vec<_>>().join(" ");
    let compiled = squash(&guide);
    let mut found = 0;
    for file in ["docs/plugins.md", "README.md"] {
        let text = std::fs::read_to_string(workspace_root().join(file)).unwrap();
        for block in text.split("```rust\n").skip(1) {
            let block = &block[..block.find("```").unwrap()];
            let names_a_guide_node = ["Scale", "Wait", "ReadX", "Lift"]
                .iter()
                .any(|n| block.contains(&format!("impl Node for {n} ")))
                || block.contains("impl RobotService for MyRobot ");
            if !names_a_guide_node {
                continue;
            }
            let mut code = String::new();
            let mut in_export = false;
            for line in block.lines() {
                if line.starts_with("use ") {
                    continue;
                }
                if line.starts_with("tines_sdk::export_plugin!") {
                    in_export = true;
                }
                if !in_export {
                    code.push_str(line);
                    code.push('\n');
                }
                if in_export && line == "}" {
                    in_export = false;
                }
            }
            assert!(
                compiled.contains(&squash(&code)),
                "{file}: this example is not the one compiled in guide.rs:\n{code}"
            );
            found += 1;
        }
    }
    assert_eq!(
        found, 5,
        "Scale, Wait, ReadX and MyRobot in the guide, Lift in the README"
    );
}
