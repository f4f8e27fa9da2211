//! Scripts in trees: `Script`, `ScriptCondition`, enums, and load-time errors that
//! point into the script. BehaviorTree.CPP 4.10's scripting gtests
//! (`script_parser_test.cpp`, `gtest_enums.cpp`), in tines' words and YAML.

mod common;

use common::*;
use tines_engine::{Status, Value};

#[test]
fn script_creates_and_updates_entries() {
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: "A := 5; B := 6; msg := 'hello world'; r := 2.75" }
      - Script: { code: "A += B * 2; B = B - 1; msg = msg .. '!'" }
"#,
    );
    assert_eq!(t.tick(), Status::Success);
    let bb = t.tree.blackboard();
    assert_eq!(bb.get_by_name("A"), Some(&Value::Int(17)));
    assert_eq!(bb.get_by_name("B"), Some(&Value::Int(5)));
    assert_eq!(bb.get_by_name("msg"), Some(&Value::string("hello world!")));
    assert_eq!(bb.get_by_name("r"), Some(&Value::Float(2.75)));
}

#[test]
fn a_newline_separates_nothing_and_semicolons_separate_statements() {
    // BT.CPP's NewLine test: `A:=5;&#10;B:=6` in XML is a block scalar in YAML.
    let h = Harness::new();
    let mut t =
        h.load("trees:\n  main:\n    Script:\n      code: |\n        A:=5;\n        B:=6\n");
    assert_eq!(t.tick(), Status::Success);
    assert_eq!(t.get("A"), Some(Value::Int(5)));
    assert_eq!(t.get("B"), Some(Value::Int(6)));
}

#[test]
fn script_condition_follows_its_result() {
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: "x := 3; y := 5" }
      - ScriptCondition: { code: "x < y && y == 5" }
      - Fallback:
          - ScriptCondition: { code: "x > y" }
          - Count: { id: fallback }
"#,
    );
    assert_eq!(t.tick(), Status::Success);
    assert_eq!(h.ticks("fallback"), 1);
}

#[test]
fn enums_registered_by_name() {
    // BT.CPP's EnumsXML: THE_ANSWER and a Color enum registered with the factory.
    let mut h = Harness::with_enums(&[("THE_ANSWER", 42), ("RED", 1), ("BLUE", 3), ("GREEN", 5)]);
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: "A:=THE_ANSWER; color1:=RED; color2:=BLUE; color3:=GREEN" }
      - ScriptCondition: { code: "color2 == BLUE && color1 != color3" }
      - Expect: { value: BLUE, got: "{color2}" }
"#,
    );
    assert_eq!(t.tick(), Status::Success);
    assert_eq!(t.get("A"), Some(Value::Int(42)));
    assert_eq!(t.get("color1"), Some(Value::Int(1)));
    assert_eq!(t.get("color2"), Some(Value::Int(3)));
    assert_eq!(t.get("color3"), Some(Value::Int(5)));
    // The same name with another value is refused; again with the same is fine.
    assert!(h.reg.register_enum("RED", 2).is_err());
    assert!(h.reg.register_enum("RED", 1).is_ok());
}

#[test]
fn an_enum_name_in_an_int_port() {
    // BT.CPP's StrintToEnum: `color="Blue"`, `color="2"`, `color="{my_color}"`.
    let h = Harness::with_enums(&[("Red", 0), ("Blue", 1), ("Green", 2)]);
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: " my_color := Red " }
      - Expect: { value: Blue, got: 1 }
      - Expect: { value: 2, got: Green }
      - Expect: { value: Red, got: "{my_color}" }
"#,
    );
    assert_eq!(t.tick(), Status::Success);
}

#[test]
fn a_runtime_error_fails_the_node_with_its_reason() {
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: "n := 3" }
      - Fallback:
          - Script: { code: "n /= 2" }
          - Count: { id: after }
"#,
    );
    // 3 / 2 does not fit the int entry: the script fails, nothing is written.
    assert_eq!(t.tick(), Status::Success);
    assert_eq!(h.ticks("after"), 1);
    assert_eq!(t.get("n"), Some(Value::Int(3)));
}

#[test]
fn reading_an_entry_nothing_wrote_fails_when_it_runs() {
    let h = Harness::new();
    let mut t = h.load("trees:\n  main:\n    ScriptCondition: { code: \"foo > 1\" }\n");
    assert_eq!(t.tick(), Status::Failure);
    t.set("foo", Value::Int(2));
    assert_eq!(t.tick(), Status::Success);
}

/// `(yaml, line, col, words in the message)`: the column is the offending token's.
#[test]
fn load_errors_point_into_the_script() {
    let h = Harness::new();
    let cases: &[(&str, u32, u32, &str)] = &[
        (
            "trees:\n  main:\n    Script: { code: \"a := 1 +\" }\n",
            3,
            30,
            "expected a value",
        ),
        (
            "trees:\n  main:\n    Script:\n      code: a := 3foo\n",
            4,
            18,
            "number followed by letters",
        ),
        (
            "trees:\n  main:\n    Script:\n      code: \"s := 'x'; s - 1\"\n",
            4,
            26,
            "`-` cannot combine a string and an int",
        ),
        (
            "trees:\n  main:\n    Script:\n      code: 'x := ''s''; x := 2'\n",
            4,
            28,
            "holds strings",
        ),
        (
            "trees:\n  main:\n    Script: { code: \"3 = 2\" }\n",
            3,
            22,
            "must be an entry name",
        ),
        (
            "trees:\n  main:\n    Script: { code: \"  \" }\n",
            3,
            24,
            "empty",
        ),
        (
            "trees:\n  main:\n    Script: { code: \"a := 'unterminated\" }\n",
            3,
            27,
            "never closed",
        ),
        (
            "trees:\n  main:\n    ScriptCondition: { code: \"{a}\" }\n",
            3,
            30,
            "not an entry",
        ),
        (
            "trees:\n  main:\n    Sequence:\n      - Emit: { value: 1.0, out: \"{f}\" }\n      - Script: { code: \"f := 'text'\" }\n",
            5,
            28,
            "entry `f` holds a real",
        ),
    ];
    h.assert_load_errors(cases);
}

#[test]
fn a_script_types_the_entries_it_creates() {
    // `:=` fixes the entry's type, so a port wanting another type is refused at load.
    let h = Harness::new();
    let e = h
        .try_load(
            r#"
trees:
  main:
    Sequence:
      - Script: { code: "label := 'x'" }
      - Emit: { value: "{label}", out: "{f}" }
"#,
        )
        .err()
        .expect("a string entry fed to a float port");
    assert!(e.to_string().contains("label"), "{e}");
    // Ints widen into float ports.
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: "n := 2" }
      - Emit: { value: "{n}", out: "{f}" }
      - ScriptCondition: { code: "f == 2.0" }
"#,
    );
    assert_eq!(t.tick(), Status::Success);
}

#[test]
fn scripts_in_a_subtree_use_its_scope_and_at_names_the_main_tree() {
    let h = Harness::new();
    let mut t = h.load(
        r#"
main: Main
trees:
  Main:
    Sequence:
      - Script: { code: "count := 0; x := 1" }
      - SubTree: { tree: Inc, n: "{count}" }
      - SubTree: { tree: Inc, n: "{count}" }
      - ScriptCondition: { code: "count == 2 && total == 2 && x == 1" }
  Inc:
    Sequence:
      - Script: { code: "n += 1; x := 10; @total := n" }
      - ScriptCondition: { code: "x == 10 && @x == 1" }
"#,
    );
    assert_eq!(t.run(), Status::Success);
    assert_eq!(t.get("count"), Some(Value::Int(2)));
    assert_eq!(t.get("total"), Some(Value::Int(2)));
    // The subtree's own `x` is private to each instance.
    assert_eq!(t.get("x"), Some(Value::Int(1)));
}

#[test]
fn assigning_an_entry_nothing_created_fails_until_one_is_created() {
    // BT.CPP: `=` needs an existing entry; `:=` creates one.
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Fallback:
      - Script: { code: "b = 1" }
      - Sequence:
          - Script: { code: "b := 2" }
          - Script: { code: "b = b + 1" }
"#,
    );
    assert_eq!(t.run(), Status::Success);
    assert_eq!(t.get("b"), Some(Value::Int(3)));
}

#[test]
fn scripts_with_condition_ports_of_their_own() {
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: "n := 0" }
      - Script: { code: "n += 100", _skipIf: "n == 0" }
      - Script: { code: "n += 1", _onSuccess: "done := true" }
      - ScriptCondition: { code: "n == 1 && done" }
"#,
    );
    assert_eq!(t.run(), Status::Success);
}

#[test]
fn the_format_reference_example_runs() {
    // docs/format.md, "Scripts", with `state` set and DONE registered.
    let doc = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/format.md"),
    )
    .unwrap();
    let section = &doc[doc.find("## Scripts").unwrap()..];
    let start = section.find("```yaml\n").unwrap() + 8;
    let end = start + section[start..].find("```").unwrap();
    let items: String = section[start..end]
        .lines()
        .map(|l| format!("      {l}\n"))
        .collect();
    let h = Harness::with_enums(&[("DONE", 7)]);
    let yaml = format!(
        "trees:\n  main:\n    Sequence:\n      - Script: {{ code: \"state := 0\" }}\n{items}"
    );
    let mut t = h.load(&yaml);
    assert_eq!(t.run(), Status::Success);
    assert_eq!(t.get("attempts"), Some(Value::Int(2)));
    assert_eq!(t.get("label"), Some(Value::string("start#1")));
    assert_eq!(t.get("mode"), Some(Value::string("tilted")));
    assert_eq!(t.get("done"), Some(Value::Bool(false)));
}

#[test]
fn a_switch_on_an_enum_a_script_set() {
    // gtest_enums SwitchNodeWithEnum.
    let h = Harness::with_enums(&[("Red", 0), ("Blue", 1), ("Green", 2), ("Undefined", 3)]);
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: " my_color := Blue " }
      - Switch4:
          variable: "{my_color}"
          case_1: Red
          case_2: Blue
          case_3: Green
          case_4: Undefined
          children:
            - AlwaysFailure: { name: case_red }
            - AlwaysSuccess: { name: case_blue }
            - AlwaysFailure: { name: case_green }
            - AlwaysFailure: { name: case_undefined }
            - AlwaysFailure: { name: default_case }
"#,
    );
    assert_eq!(t.run(), Status::Success);
}

#[test]
fn columns_count_characters_not_bytes() {
    let h = Harness::new();
    let e = h
        .try_load("trees:\n  main:\n    Script: { code: \"s := 'é…'; s - 1\" }\n")
        .err()
        .expect("a string minus a number");
    let d = &e.diagnostics[0];
    // `    Script: { code: "s := 'é…'; s - 1" }`: the `-` is character 35.
    assert_eq!((d.line, d.col), (3, 35), "{d}");
}

#[test]
fn a_bare_at_sign_is_refused_not_a_crash() {
    let h = Harness::new();
    for code in ["@ := 1", "x := @", "@ + 1"] {
        let yaml = format!("trees:\n  main:\n    Script: {{ code: \"{code}\" }}\n");
        assert!(h.try_load(&yaml).is_err(), "{code}");
    }
}
