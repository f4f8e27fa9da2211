//! The ecosystem's formats: the generated JSON Schema against every shipped tree,
//! BehaviorTree.CPP v4 XML in and out (round trips, trees in the style of BT.CPP's
//! tutorials that run after conversion, errors placed in the XML file), and Groot2's
//! node palette.

use std::path::{Path, PathBuf};
use std::time::Duration;

use tines_engine::format::yaml;
use tines_engine::{Registry, Status, TreeSource};
use tines_formats::{groot, schema, xml_in, xml_out, yaml_to_json};
use tines_host::{Session, SessionOptions};

/// The registry a user gets with the simulated world's config: built-ins and every
/// plugin the shipped trees use.
fn full_registry() -> Registry {
    let root = tines_tests::workspace_root();
    let opts = SessionOptions {
        config: Some(root.join("config/sim.yaml")),
        plugin_path: vec![tines_tests::build_dir()],
        extra_plugins: ["skills", "learned", "sim"]
            .iter()
            .map(|n| tines_tests::build_dir().join(format!("libtines_{n}.so")))
            .collect(),
        ..Default::default()
    };
    Session::open_unstarted(&opts, None)
        .unwrap_or_else(|e| panic!("{e}"))
        .registry
        .clone()
}

fn shipped_trees() -> Vec<PathBuf> {
    let root = tines_tests::workspace_root();
    let mut v = Vec::new();
    for dir in ["trees", "trees/common"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "yaml") {
                v.push(p);
            }
        }
    }
    v.sort();
    assert!(v.len() >= 8, "shipped trees: {v:?}");
    v
}

struct Validator {
    schemas: boon::Schemas,
    index: boon::SchemaIndex,
}

impl Validator {
    fn new(reg: &Registry) -> Self {
        let mut schemas = boon::Schemas::new();
        let mut c = boon::Compiler::new();
        c.add_resource("tines-tree.json", schema::tree_schema(reg))
            .unwrap();
        let index = c.compile("tines-tree.json", &mut schemas).unwrap();
        Validator { schemas, index }
    }

    fn check(&self, text: &str) -> Result<(), String> {
        let y = yaml::parse(text, 0).map_err(|(_, m)| m)?;
        self.schemas
            .validate(&yaml_to_json(&y), self.index)
            .map_err(|e| e.to_string())
    }
}

#[test]
fn every_shipped_tree_validates_against_the_generated_schema() {
    let v = Validator::new(&full_registry());
    let mut bad = vec![];
    for f in shipped_trees() {
        let text = std::fs::read_to_string(&f).unwrap();
        if let Err(e) = v.check(&text) {
            bad.push(format!("{}: {e}", f.display()));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n\n"));
}

#[test]
fn a_misspelt_node_type_or_port_fails_the_schema() {
    let v = Validator::new(&full_registry());
    let root = tines_tests::workspace_root();
    let text = std::fs::read_to_string(root.join("trees/common/acquire.yaml")).unwrap();
    assert!(v.check(&text).is_ok());
    for (from, to) in [
        ("RetryUntilSuccessful:", "RetryUntilSucessful:"), // a control node's type
        ("num_attempts:", "num_atempts:"),                 // a control node's port
        ("MoveTo:", "MoveTO:"),                            // a plugin leaf's type
        ("height: 0.08", "heigth: 0.08"),                  // a plugin leaf's port
        ("trees:", "tress:"),                              // a top-level key
    ] {
        assert!(text.contains(from), "{from}");
        let broken = text.replacen(from, to, 1);
        assert!(
            v.check(&broken).is_err(),
            "`{to}` passed the schema, but should not"
        );
    }
    // Wrong types: a string where the port takes an int; and an unquoted entry (a mapping).
    let t = "trees:\n  t:\n    RetryUntilSuccessful:\n      num_attempts: many\n      child: AlwaysSuccess\n";
    assert!(v.check(t).is_err());
    let t = "trees:\n  t:\n    Sleep: { msec: {n} }\n";
    assert!(v.check(t).is_err());
    let ok = "trees:\n  t:\n    Sequence:\n      - AlwaysSuccess\n      - Sleep: { msec: \"{n}\", _skipIf: \"n > 3\" }\n";
    assert!(v.check(ok).is_ok(), "{:?}", v.check(ok));
}

fn scratch(tag: &str) -> PathBuf {
    tines_tests::scratch_dir(tag)
}

/// The XML without its first comment, which names the file converted.
fn body(xml: &str) -> String {
    xml.lines()
        .filter(|l| !l.starts_with("<!-- Converted by"))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn shipped_trees_survive_yaml_to_xml_to_yaml() {
    let reg = full_registry();
    let dir = scratch("formats-roundtrip");
    for f in shipped_trees() {
        let xml1 = xml_out::to_xml(&f, &reg).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        roxmltree::Document::parse(&xml1).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let y = xml_in::to_yaml(Path::new("x.xml"), &xml1, &reg)
            .unwrap_or_else(|e| panic!("{}: {e:?}", f.display()));
        let back = dir.join(f.file_name().unwrap());
        std::fs::write(&back, &y).unwrap();
        let xml2 = xml_out::to_xml(&back, &reg).unwrap_or_else(|e| panic!("{y}\n{e}"));
        assert_eq!(body(&xml1), body(&xml2), "{}", f.display());
    }
}

/// A tree in the style of BehaviorTree.CPP's tutorials, in XML, using built-in nodes:
/// several BehaviorTree elements, SubTree remapping and _autoremap, Script, pre- and
/// post-conditions, explicit `<Action ID=...>`, vectors with `;`, decorators with ports,
/// reactive and parallel nodes, Switch, and a `<TreeNodesModel>`.
const TUTORIAL: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4" main_tree_to_execute="MainTree">
  <BehaviorTree ID="MainTree">
    <Sequence name="root">
      <Script code="count := 0; door := 'closed'; tries := 0"/>
      <SetBlackboard output_key="goal" value="1;2;3"/>
      <SubTree ID="OpenDoor" door="{door}" tries="{tries}"/>
      <ScriptCondition code="door == 'open' &amp;&amp; tries == 2"/>
      <Repeat num_cycles="3">
        <Script code="count += 1"/>
      </Repeat>
      <Fallback>
        <AlwaysFailure _skipIf="count != 3"/>
        <Inverter>
          <AlwaysFailure/>
        </Inverter>
      </Fallback>
      <ReactiveSequence>
        <ScriptCondition code="count &lt; 10"/>
        <Sleep msec="20" _while="count &lt; 10" _failureIf="count &gt; 100"/>
      </ReactiveSequence>
      <Parallel success_count="2" failure_count="1">
        <Sleep msec="10"/>
        <Action ID="AlwaysSuccess" _onSuccess="parallel_done := true"/>
      </Parallel>
      <Switch2 variable="{door}" case_1="closed" case_2="open">
        <AlwaysFailure/>
        <Script code="switched := 2"/>
        <AlwaysFailure/>
      </Switch2>
      <Timeout msec="500">
        <SubTree ID="Tail" _autoremap="true"/>
      </Timeout>
      <ScriptCondition code="parallel_done &amp;&amp; switched == 2 &amp;&amp; tail == 'done'"/>
      <Compare a="{seen}" op="equal" b="7"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="OpenDoor">
    <RetryUntilSuccessful num_attempts="5">
      <Sequence>
        <Script code="tries += 1"/>
        <ScriptCondition code="tries >= 2"/>
        <Script code="door = 'open'"/>
      </Sequence>
    </RetryUntilSuccessful>
  </BehaviorTree>
  <BehaviorTree ID="Tail">
    <Sequence>
      <Delay delay_msec="10">
        <Script code="tail := 'done'"/>
      </Delay>
      <SetBlackboard output_key="{@seen}" value="7"/>
    </Sequence>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="SaySomething">
      <input_port name="message" type="std::string">what to say</input_port>
    </Action>
  </TreeNodesModel>
</root>
"#;

fn run_to_end(path: &Path, reg: &Registry) -> Status {
    let mut loaded = TreeSource::read(path)
        .compile(reg)
        .unwrap_or_else(|e| panic!("{}\n{e}", std::fs::read_to_string(path).unwrap()));
    let mut t = Duration::ZERO;
    for _ in 0..10_000 {
        let s = loaded.tree.tick(t);
        loaded.tree.tidy();
        if s != Status::Running {
            return s;
        }
        t += Duration::from_millis(1);
    }
    panic!("still RUNNING after 10 s of simulated time");
}

#[test]
fn a_btcpp_tutorial_style_tree_converts_runs_and_round_trips() {
    let reg = Registry::with_builtins();
    let dir = scratch("formats-tutorial");
    let y = xml_in::to_yaml(Path::new("tutorial.xml"), TUTORIAL, &reg).unwrap_or_else(|e| {
        panic!(
            "{}",
            e.iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join("\n")
        )
    });
    // Typed by the ports they fill: numbers stay numbers, vectors become lists.
    assert!(y.contains("num_cycles: 3"), "{y}");
    assert!(
        y.contains("value: [1, 2, 3]") || y.contains("value: \"1;2;3\""),
        "{y}"
    );
    assert!(y.contains("_skipIf: \"count != 3\""), "{y}");
    assert!(
        y.contains("SubTree: { tree: \"OpenDoor\", door: \"{door}\""),
        "{y}"
    );
    let f = dir.join("tutorial.yaml");
    std::fs::write(&f, &y).unwrap();
    assert_eq!(run_to_end(&f, &reg), Status::Success, "{y}");

    // YAML -> XML -> YAML is a fixed point, and the XML runs the same.
    let xml = xml_out::to_xml(&f, &reg).unwrap_or_else(|e| panic!("{e}"));
    let y2 = xml_in::to_yaml(Path::new("tutorial.xml"), &xml, &reg).unwrap();
    let f2 = dir.join("tutorial2.yaml");
    std::fs::write(&f2, &y2).unwrap();
    assert_eq!(run_to_end(&f2, &reg), Status::Success);
    let xml2 = xml_out::to_xml(&f2, &reg).unwrap();
    assert_eq!(body(&xml), body(&xml2));
}

fn errors(xml: &str, reg: &Registry) -> Vec<String> {
    match xml_in::to_yaml(Path::new("bad.xml"), xml, reg) {
        Ok(y) => panic!("accepted:\n{y}"),
        Err(d) => d.iter().map(|d| d.to_string()).collect(),
    }
}

#[test]
fn xml_errors_point_into_the_xml_file() {
    let reg = Registry::with_builtins();
    let head = "<root BTCPP_format=\"4\">\n  <BehaviorTree ID=\"T\">\n";
    let tail = "  </BehaviorTree>\n</root>\n";
    // Not well-formed: the position of the parser's complaint.
    let e = errors(
        &format!("{head}    <Sequence>\n      <AlwaysSuccess/>\n{tail}"),
        &reg,
    );
    assert!(e[0].starts_with("bad.xml:5:3:"), "{e:?}");
    // A misspelt port: the attribute, with a suggestion.
    let e = errors(
        &format!("{head}    <RetryUntilSuccessful num_atempts=\"3\">\n      <AlwaysSuccess/>\n    </RetryUntilSuccessful>\n{tail}"),
        &reg,
    );
    assert!(e[0].starts_with("bad.xml:3:27:"), "{e:?}");
    assert!(e[0].contains("did you mean `num_attempts`"), "{e:?}");
    // A decorator with two children.
    let e = errors(
        &format!("{head}    <Inverter>\n      <AlwaysSuccess/>\n      <AlwaysFailure/>\n    </Inverter>\n{tail}"),
        &reg,
    );
    assert!(
        e[0].starts_with("bad.xml:3:5:") && e[0].contains("exactly one child"),
        "{e:?}"
    );
    // An unknown type with children, a leaf with children.
    let e = errors(&format!("{head}    <Sequense>\n      <AlwaysSuccess/>\n      <AlwaysSuccess/>\n    </Sequense>\n{tail}"), &reg);
    assert!(
        e[0].starts_with("bad.xml:3:5:") && e[0].contains("did you mean `Sequence`"),
        "{e:?}"
    );
    let e = errors(
        &format!("{head}    <AlwaysSuccess>\n      <AlwaysSuccess/>\n    </AlwaysSuccess>\n{tail}"),
        &reg,
    );
    assert!(e[0].contains("is a leaf"), "{e:?}");
    // Version 3 files, and a tree without an ID.
    let e = errors("<root BTCPP_format=\"3\">\n</root>\n", &reg);
    assert!(
        e[0].starts_with("bad.xml:1:7:") && e[0].contains("version 4"),
        "{e:?}"
    );
    let e = errors("<root BTCPP_format=\"4\">\n  <BehaviorTree>\n    <AlwaysSuccess/>\n  </BehaviorTree>\n</root>\n", &reg);
    assert!(
        e[0].starts_with("bad.xml:2:3:") && e[0].contains("ID"),
        "{e:?}"
    );
}

#[test]
fn the_groot_palette_describes_every_node_with_its_ports() {
    let reg = full_registry();
    let xml = groot::palette(&reg, groot::Palette::All);
    let doc = roxmltree::Document::parse(&xml).unwrap();
    let model = doc
        .root_element()
        .children()
        .find(|n| n.has_tag_name("TreeNodesModel"))
        .unwrap();
    let find = |id: &str| {
        model
            .children()
            .find(|n| n.attribute("ID") == Some(id))
            .unwrap_or_else(|| panic!("{id} missing from the palette"))
    };
    assert_eq!(find("Sequence").tag_name().name(), "Control");
    assert_eq!(find("Inverter").tag_name().name(), "Decorator");
    assert_eq!(find("SubTree").tag_name().name(), "SubTree");
    let retry = find("RetryUntilSuccessful");
    let port = retry
        .children()
        .find(|p| p.attribute("name") == Some("num_attempts"))
        .unwrap();
    assert_eq!(port.tag_name().name(), "input_port");
    assert_eq!(port.attribute("type"), Some("int"));
    // Every registered type is there, the plugins' too.
    for r in reg.iter() {
        find(&r.spec.name);
    }
    let probe = find("Probe");
    assert_eq!(probe.tag_name().name(), "Action");
    assert!(probe.children().any(|p| p.has_tag_name("output_port")));
    // Without BT.CPP's own types: only what Groot2 does not already know.
    let xml = groot::palette(&reg, groot::Palette::NotInBtcpp);
    assert!(!xml.contains("ID=\"Sequence\"") && xml.contains("ID=\"Probe\""));
}

#[test]
fn an_xml_include_becomes_a_yaml_include_and_runs() {
    // BT.CPP's "multiple XML files" tutorial: one file includes another's trees.
    let reg = Registry::with_builtins();
    let dir = scratch("formats-include");
    let sub = "<root BTCPP_format=\"4\">\n  <BehaviorTree ID=\"Greet\">\n    <Script code=\"greeted := msg == 'hi'\"/>\n  </BehaviorTree>\n</root>\n";
    let main = "<root BTCPP_format=\"4\" main_tree_to_execute=\"Main\">\n  <include path=\"greet.xml\"/>\n  <BehaviorTree ID=\"Main\">\n    <Sequence>\n      <SubTree ID=\"Greet\" msg=\"hi\" greeted=\"{ok}\"/>\n      <ScriptCondition code=\"ok\"/>\n    </Sequence>\n  </BehaviorTree>\n</root>\n";
    for (name, xml) in [("greet", sub), ("main", main)] {
        let y = xml_in::to_yaml(Path::new(&format!("{name}.xml")), xml, &reg)
            .unwrap_or_else(|e| panic!("{e:?}"));
        std::fs::write(dir.join(format!("{name}.yaml")), y).unwrap();
    }
    let text = std::fs::read_to_string(dir.join("main.yaml")).unwrap();
    assert!(text.contains("include: [\"greet.yaml\"]"), "{text}");
    assert_eq!(run_to_end(&dir.join("main.yaml"), &reg), Status::Success);
    // Back to XML: one document with both trees.
    let xml = xml_out::to_xml(&dir.join("main.yaml"), &reg).unwrap();
    assert!(
        xml.contains("<BehaviorTree ID=\"Greet\">") && xml.contains("<BehaviorTree ID=\"Main\">")
    );
}
