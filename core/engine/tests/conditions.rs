//! Pre- and post-conditions on every node, and the Precondition decorator, with
//! BehaviorTree.CPP's script language: its `gtest_preconditions.cpp`,
//! `gtest_postconditions.cpp` and the script cases of `gtest_enums.cpp` and
//! `script_parser_test.cpp`, in tines' words and YAML.

mod common;

use common::*;
use tines_engine::{Status, Value};

/// Ticks of `a`, `b`, `c` behind Preconditions on `A==B` (else FAILURE), `A==C` (else
/// SUCCESS) and `A!=C` (else FAILURE), after `script` set A, B and C; the tree succeeds.
fn preconditions_after(script: &str) -> (usize, usize, usize) {
    let h = Harness::new();
    let mut t = h.load(&format!(
        r#"
trees:
  main:
    Sequence:
      - Script: {{ code: "{script}" }}
      - Precondition: {{ if: "A==B", else: FAILURE, Count: {{ id: a }} }}
      - Precondition: {{ if: "A==C", else: SUCCESS, Count: {{ id: b }} }}
      - Precondition: {{ if: "A!=C", else: FAILURE, Count: {{ id: c }} }}
"#
    ));
    assert_eq!(t.run(), Status::Success);
    (h.ticks("a"), h.ticks("b"), h.ticks("c"))
}

#[test]
fn precondition_decorator_picks_children_by_script() {
    assert_eq!(preconditions_after("A:=1; B:=1; C:=3"), (1, 0, 1));
}

#[test]
fn reals_compare_equal_within_epsilon() {
    assert_eq!(
        preconditions_after(" A:=1.1; B:=(1.0+0.1); C:= 2.0 "),
        (1, 0, 1)
    );
}

#[test]
fn strings_compare_by_content() {
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: "A:='hello'" }
      - Script: { code: "B:='world'" }
      - Script: { code: "C:='world'" }
      - Precondition: { if: " A==B ", else: SUCCESS, Count: { id: a } }
      - Precondition: { if: " B==C ", else: FAILURE, Count: { id: b } }
"#,
    );
    assert_eq!(t.run(), Status::Success);
    assert_eq!((h.ticks("a"), h.ticks("b")), (0, 1));
}

#[test]
fn precondition_checks_its_condition_once_per_run_of_the_child() {
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: "A:=0" }
      - Script: { code: "B:=0" }
      - Precondition:
          if: " A==0 "
          else: FAILURE
          KeepRunning: { id: k, _while: "B==0" }
"#,
    );
    assert_eq!(t.tick(), Status::Running);
    // While the child runs, the condition is not looked at again.
    t.set("A", Value::Int(1));
    assert_eq!(t.tick(), Status::Running);
    // `_while` turns false: the child is halted and skipped, never the else branch.
    t.set("B", Value::Int(1));
    assert_eq!(t.tick(), Status::Success);
    assert_eq!(h.halts("k"), 1);
}

#[test]
fn precondition_runs_its_child_again_in_every_cycle() {
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: "A:=0" }
      - Script: { code: "B:=0" }
      - Script: { code: "C:=1" }
      - Repeat:
          num_cycles: 3
          Sequence:
            - Precondition: { if: " A==0 ", else: SUCCESS, Count: { id: a } }
            - KeepRunning: { id: k1, _while: "C==0" }
            - KeepRunning: { id: k2, _while: "B==0" }
"#,
    );
    assert_eq!(t.tick(), Status::Running);
    assert_eq!(h.ticks("a"), 1);
    // Second cycle: the precondition is false.
    t.set("A", Value::Int(1));
    t.set("B", Value::Int(1));
    t.set("C", Value::Int(0));
    assert_eq!(t.tick(), Status::Running);
    assert_eq!(h.ticks("a"), 1);
    // Last cycle: true again.
    t.set("A", Value::Int(0));
    t.set("C", Value::Int(1));
    assert_eq!(t.tick(), Status::Success);
    assert_eq!(h.ticks("a"), 2);
}

#[test]
fn success_if_and_failure_if_replace_the_tick() {
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: "A:=1" }
      - Count: { id: a, _successIf: "A==1" }
      - Count: { id: b, _successIf: "A==2" }
      - Fallback:
          - Count: { id: c, _failureIf: "A==1" }
          - Count: { id: d, _failureIf: "A!=1" }
"#,
    );
    assert_eq!(t.run(), Status::Success);
    assert_eq!(
        (h.ticks("a"), h.ticks("b"), h.ticks("c"), h.ticks("d")),
        (0, 1, 0, 1)
    );
}

#[test]
fn skip_if_and_on_success_walk_a_sequence_over_ticks() {
    // BT.CPP issue 533: the application sets A before the first tick.
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Count: { id: a, _skipIf: "A!=1" }
      - Count: { id: b, _skipIf: "A!=2", _onSuccess: "A=1" }
      - Count: { id: c, _skipIf: "A!=3", _onSuccess: "A=2" }
"#,
    );
    t.set("A", Value::Int(3));
    t.tick();
    assert_eq!((h.ticks("a"), h.ticks("b"), h.ticks("c")), (0, 0, 1));
    t.tick();
    assert_eq!((h.ticks("a"), h.ticks("b"), h.ticks("c")), (0, 1, 1));
    t.tick();
    assert_eq!((h.ticks("a"), h.ticks("b"), h.ticks("c")), (1, 1, 1));
}

#[test]
fn a_skipped_node_is_never_ticked() {
    // BT.CPP issue 585, with an asynchronous action.
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: "A:=1" }
      - Async: { id: coro, ticks: 10, _skipIf: "A==1" }
"#,
    );
    assert_eq!(t.run(), Status::Success);
    assert_eq!(h.ticks("coro"), 0);
}

#[test]
fn skip_if_is_not_checked_while_a_decorator_runs() {
    // BT.CPP issue 615, A.
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    KeepRunningUntilFailure:
      _skipIf: "check == true"
      AlwaysSuccess: {}
"#,
    );
    t.set("check", Value::Bool(false));
    assert_eq!(t.tick(), Status::Running);
    t.set("check", Value::Bool(true));
    assert_eq!(t.tick(), Status::Running);
}

#[test]
fn skip_if_is_not_checked_while_a_leaf_runs() {
    // BT.CPP issue 615, B.
    let h = Harness::new();
    let mut t = h.load("trees:\n  main:\n    KeepRunning: { id: k, _skipIf: \"check==false\" }\n");
    t.set("check", Value::Bool(false));
    assert_eq!(t.tick(), Status::Skipped);
    t.set("check", Value::Bool(true));
    assert_eq!(t.tick(), Status::Running);
    t.set("check", Value::Bool(false));
    assert_eq!(t.tick(), Status::Running);
}

#[test]
fn conditions_on_a_subtree_read_the_scope_they_are_written_in() {
    let h = Harness::new();
    let mut t = h.load(
        r#"
main: Main
trees:
  Main:
    Sequence:
      - SetBool: { out: "{param}" }
      - Script: { code: "value:=true" }
      - SubTree: { tree: Sub1, param: "{param}" }
      - SubTree: { tree: Sub1, param: "{value}" }
      - SubTree: { tree: Sub1, param: true }
      - Count: { id: a }
  Sub1:
    Sequence:
      - SubTree: { tree: Sub2, _skipIf: "param != true" }
  Sub2:
    Count: { id: b }
"#,
    );
    assert_eq!(t.run(), Status::Success);
    assert_eq!((h.ticks("a"), h.ticks("b")), (1, 3));
}

#[test]
fn while_false_halts_a_running_node_and_runs_on_halted() {
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - KeepRunning: { id: k, _while: "A==1", _onHalted: "B=69" }
"#,
    );
    t.set("A", Value::Int(1));
    t.set("B", Value::Int(0));
    assert_eq!(t.tick(), Status::Running);
    assert_eq!(t.get("B"), Some(Value::Int(0)));
    t.set("A", Value::Int(0));
    assert_eq!(t.tick(), Status::Skipped);
    assert_eq!(t.get("B"), Some(Value::Int(69)));
    assert_eq!(h.halts("k"), 1);
}

#[test]
fn a_sequence_of_skipped_children_is_skipped() {
    let h = Harness::new();
    let mut t =
        h.load("trees:\n  main:\n    Sequence:\n      - AlwaysSuccess: { _skipIf: skip }\n");
    for (skip, want) in [
        (true, Status::Skipped),
        (false, Status::Success),
        (true, Status::Skipped),
        (false, Status::Success),
    ] {
        t.set("skip", Value::Bool(skip));
        assert_eq!(t.run_any(), want);
    }
}

#[test]
fn post_conditions_run_by_result() {
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: "A:=1; B:=1; C:=1; D:=1" }
      - AlwaysSuccess: { _onSuccess: "B=42" }
      - ForceSuccess:
          AlwaysSuccess: { _failureIf: "A!=0", _onFailure: "C=42" }
      - ForceSuccess:
          AlwaysFailure: { _onFailure: "D=42" }
"#,
    );
    assert_eq!(t.run(), Status::Success);
    for e in ["B", "C", "D"] {
        assert_eq!(t.get(e), Some(Value::Int(42)), "{e}");
    }
}

#[test]
fn post_conditions_run_after_every_attempt() {
    // BT.CPP issue 539.
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: "x:=0; y:=0" }
      - RetryUntilSuccessful:
          num_attempts: 5
          AlwaysFailure: { _onFailure: "x  += 1", _post: "y  += 1" }
"#,
    );
    assert_eq!(t.run(), Status::Failure);
    assert_eq!(t.get("x"), Some(Value::Int(5)));
    assert_eq!(t.get("y"), Some(Value::Int(5)));
}

#[test]
fn a_halted_node_runs_on_halted_and_not_post() {
    // BT.CPP issue 601.
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: "test := 'start'" }
      - Parallel:
          failure_count: 1
          success_count: -1
          children:
            - Sleep: { msec: 1000, _onHalted: "test = 'halted'", _post: "test = 'post'" }
            - AlwaysFailure: {}
"#,
    );
    assert_eq!(t.run(), Status::Failure);
    assert_eq!(t.get("test"), Some(Value::string("halted")));
}

#[test]
fn an_enum_passes_through_a_subtree_remap() {
    // gtest_enums SubtreeRemapping: a literal enum name remapped into a subtree is
    // assigned to an int entry by name.
    let h = Harness::with_enums(&[("NO_FAULT", 0), ("LOW_BATTERY", 1)]);
    let mut t = h.load(
        r#"
main: MainTree
trees:
  MainTree:
    Sequence:
      - Script: { code: " fault_status := NO_FAULT " }
      - Expect: { value: NO_FAULT, got: "{fault_status}" }
      - SubTree:
          tree: FailsafeCheck
          health: false
          trigger_fault_status: LOW_BATTERY
          fault_status: "{=}"
      - Expect: { value: LOW_BATTERY, got: "{fault_status}" }
  FailsafeCheck:
    ForceSuccess:
      Check: { ok: "{health}", _onFailure: "fault_status = trigger_fault_status" }
"#,
    );
    assert_eq!(t.run(), Status::Success);
    assert_eq!(t.get("fault_status"), Some(Value::Int(1)));
}

#[test]
fn enums_feed_ports_and_skip_conditions_in_a_reactive_sequence() {
    // script_parser_test Enums_Issue_523.
    let h = Harness::with_enums(&[("BATT", 1), ("CONTROLLER", 2)]);
    let mut t = h.load(
        r#"
trees:
  main:
    ReactiveSequence:
      - Script: { code: " deviceA:=BATT; deviceB:=CONTROLLER; battery_level:=30 " }
      - CheckLevel: { device: "{deviceA}", percentage: "{battery_level}", low: "{isLowBattery}" }
      - Count: { id: first, _skipIf: "!isLowBattery" }
      - Script: { code: " battery_level:=20 " }
      - CheckLevel: { device: "{deviceA}", percentage: "{battery_level}", low: "{isLowBattery}" }
      - Count: { id: second, _skipIf: "!isLowBattery" }
"#,
    );
    assert_eq!(t.run(), Status::Success);
    assert_eq!(t.get("deviceA"), Some(Value::Int(1)));
    assert_eq!(t.get("deviceB"), Some(Value::Int(2)));
    assert_eq!(t.get("isLowBattery"), Some(Value::Bool(true)));
    assert_eq!((h.ticks("first"), h.ticks("second")), (0, 1));
}

#[test]
fn skip_if_on_an_int_output() {
    // script_parser_test Issue595.
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - SetBlackboard: { value: 0, output_key: "{find_enemy}" }
      - Count: { id: a, _skipIf: "find_enemy==0" }
"#,
    );
    assert_eq!(t.run(), Status::Success);
    assert_eq!(h.ticks("a"), 0);
}

#[test]
fn failure_if_with_a_negative_literal() {
    // script_parser_test CompareWithNegativeNumber_Issue832.
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: " A:=0 " }
      - AlwaysSuccess: { _failureIf: "A!=-1" }
"#,
    );
    assert_eq!(t.run(), Status::Failure);
}

#[test]
fn conditions_are_checked_in_bt_cpp_order() {
    // _failureIf before _successIf before _skipIf before _while.
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Count: { id: a, _skipIf: "true", _successIf: "s", _failureIf: "f", _while: "w" }
"#,
    );
    for (f, s, w, want) in [
        (true, true, true, Status::Failure),
        (false, true, true, Status::Success),
        (false, false, true, Status::Skipped),
    ] {
        t.set("f", Value::Bool(f));
        t.set("s", Value::Bool(s));
        t.set("w", Value::Bool(w));
        assert_eq!(t.tick(), want);
    }
    assert_eq!(h.ticks("a"), 0);
    // `_while` false skips an idle node too.
    let mut t = h.load("trees:\n  main:\n    Count: { id: b, _while: \"false\" }\n");
    assert_eq!(t.tick(), Status::Skipped);
    assert_eq!(h.ticks("b"), 0);
}

#[test]
fn a_failing_condition_script_fails_the_node() {
    // `missing` holds nothing: BT.CPP throws; tines fails the node with the reason.
    let h = Harness::new();
    let mut t = h.load("trees:\n  main:\n    Count: { id: a, _skipIf: \"missing > 1\" }\n");
    assert_eq!(t.tick(), Status::Failure);
    assert_eq!(h.ticks("a"), 0);
}

#[test]
fn condition_port_errors_point_into_the_script() {
    let h = Harness::new();
    h.assert_load_errors(&[
        (
            "trees:\n  main:\n    Count: { id: a, _skipIf: \"x ==\" }\n",
            3,
            35,
            "expected a value",
        ),
        (
            "trees:\n  main:\n    Count:\n      id: a\n      _onSuccess: \"n := 'a' * 2\"\n",
            5,
            29,
            "`*` cannot combine",
        ),
        (
            "trees:\n  main:\n    Precondition:\n      if: \"1 +\"\n      AlwaysSuccess: {}\n",
            4,
            15,
            "expected a value",
        ),
        (
            "trees:\n  main:\n    Count: { id: a, _skipIff: \"x\" }\n",
            3,
            21,
            "did you mean `_skipIf`?",
        ),
    ]);
}

#[test]
fn halting_the_whole_tree_runs_on_halted() {
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: "state := 'idle'" }
      - KeepRunning: { id: k, _onHalted: "state = 'halted'", _post: "state = 'post'" }
"#,
    );
    assert_eq!(t.tick(), Status::Running);
    assert_eq!(t.get("state"), Some(Value::string("idle")));
    // The RUNNING Sequence and `k`.
    assert_eq!(t.tree.halt(), 2);
    assert_eq!(t.get("state"), Some(Value::string("halted")));
}

#[test]
fn a_failing_post_condition_leaves_the_status() {
    // `missing` holds nothing, so `_onSuccess` cannot run; the node still succeeded.
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Count: { id: a, _onSuccess: "x := missing + 1" }
      - Count: { id: b }
"#,
    );
    assert_eq!(t.run(), Status::Success);
    assert_eq!(h.ticks("b"), 1);
    assert_eq!(t.get("x"), None);
}

#[test]
fn a_while_condition_on_a_control_node_halts_its_children() {
    let h = Harness::new();
    let mut t = h.load(
        r#"
trees:
  main:
    Sequence:
      - Script: { code: "go := true" }
      - Sequence:
          _while: go
          _onHalted: "stopped := true"
          children:
            - Count: { id: a }
            - KeepRunning: { id: k }
"#,
    );
    assert_eq!(t.tick(), Status::Running);
    t.set("go", Value::Bool(false));
    // The inner Sequence is skipped, so the outer one succeeds.
    assert_eq!(t.tick(), Status::Success);
    assert_eq!(h.halts("k"), 1);
    assert_eq!(t.get("stopped"), Some(Value::Bool(true)));
}
