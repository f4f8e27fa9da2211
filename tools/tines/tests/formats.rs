//! `tines schema`, `tines convert` and `tines nodes --format groot` as a user runs them.

use std::path::PathBuf;

mod common;
use common::{out, tines};

fn scratch(name: &str, text: &str) -> PathBuf {
    let p = tines_scratch::folder("formats").join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn schema_is_json_naming_the_built_in_nodes() {
    let (code, stdout, stderr) = out(tines().arg("schema"));
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let nodes = &v["definitions"]["nodeMap"]["properties"];
    assert!(nodes["ReactiveSequence"].is_object() && nodes["Script"].is_object());
}

#[test]
fn convert_goes_both_ways_and_places_errors_in_the_xml() {
    let xml = scratch(
        "t.xml",
        "<root BTCPP_format=\"4\">\n  <BehaviorTree ID=\"T\">\n    <Sequence>\n      <Sleep msec=\"5\"/>\n      <AlwaysSuccess/>\n    </Sequence>\n  </BehaviorTree>\n</root>\n",
    );
    let yaml = xml.with_extension("yaml");
    let (code, _, stderr) = out(tines().arg("convert").arg(&xml).arg("-o").arg(&yaml));
    assert_eq!(code, 0, "{stderr}");
    let text = std::fs::read_to_string(&yaml).unwrap();
    assert!(text.contains("Sleep: { msec: 5 }"), "{text}");
    let (code, _, stderr) = out(tines().arg("validate").arg(&yaml));
    assert_eq!(code, 0, "{stderr}");
    let (code, stdout, stderr) = out(tines().arg("convert").arg(&yaml));
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("<Sleep msec=\"5\"/>"), "{stdout}");

    let bad = scratch(
        "bad.xml",
        "<root BTCPP_format=\"4\">\n  <BehaviorTree ID=\"T\">\n    <Sleep mesc=\"5\"/>\n  </BehaviorTree>\n</root>\n",
    );
    let (code, _, stderr) = out(tines().arg("convert").arg(&bad));
    assert_eq!(code, 2);
    assert!(
        stderr.contains("bad.xml:3:12: unknown port `mesc` of Sleep") && stderr.contains("`msec`"),
        "{stderr}"
    );
    let (code, _, stderr) = out(tines().arg("convert").arg("README.md"));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--to"), "{stderr}");
}

#[test]
fn nodes_format_groot_is_a_tree_nodes_model() {
    let (code, stdout, stderr) = out(tines().args(["nodes", "--format", "groot"]));
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.starts_with("<?xml") && stdout.contains("<TreeNodesModel>"));
    assert!(
        stdout.contains("<Decorator ID=\"RetryUntilSuccessful\">"),
        "{stdout}"
    );
    assert!(
        stdout.contains("<input_port name=\"num_attempts\" type=\"int\""),
        "{stdout}"
    );
}
