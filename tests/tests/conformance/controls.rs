//! IfThenElse, WhileDoElse, Switch, TryCatch, Precondition and the entry-update nodes
//! (BehaviorTree.CPP's gtest_if_then_else, gtest_while_do_else, gtest_switch,
//! gtest_try_catch, gtest_updates).

use tines_engine::{Status, Value};

use crate::harness::*;

/// `(condition, then, else, status, ticks of a, ticks of b)`: the cases IfThenElse and
/// WhileDoElse agree on.
const BRANCHES: [(&str, &str, &str, Status, usize, usize); 3] = [
    (
        "AlwaysSuccess",
        "Leaf: {id: a}",
        "Leaf: {id: b}",
        Success,
        1,
        0,
    ),
    (
        "AlwaysFailure",
        "Leaf: {id: a}",
        "Leaf: {id: b}",
        Success,
        0,
        1,
    ),
    (
        "AlwaysSuccess",
        "AlwaysFailure",
        "Leaf: {id: b}",
        Failure,
        0,
        0,
    ),
];

/// Runs `node: [cond, then, else]` for each case and checks its status and the ticks.
fn takes_the_branches(node: &str, cases: &[(&str, &str, &str, Status, usize, usize)]) {
    for &(cond, then_, else_, want, a, b) in cases {
        let (mut t, s) = bt(&format!("{node}: [{cond}, {then_}, {else_}]"));
        assert_eq!(
            t.tick_while_running(5),
            want,
            "{node} {cond} {then_} {else_}"
        );
        assert_eq!(
            (s.count("tick:a"), s.count("tick:b")),
            (a, b),
            "{node} {cond}"
        );
    }
}

#[test]
fn if_then_else_takes_one_branch() {
    takes_the_branches("IfThenElse", &BRANCHES);
    let (mut t, s) = bt("IfThenElse: [AlwaysFailure, Leaf: {id: a}]");
    assert_eq!(t.tick_once(), Failure, "no else branch");
    assert_eq!(s.count("tick:a"), 0);
}

#[test]
fn if_then_else_does_not_recheck_its_condition_while_a_branch_runs() {
    let (mut t, s) = bt("IfThenElse: [Cond: {id: c}, Async: {id: a, ticks: 2}, Leaf: {id: b}]");
    assert_eq!(t.tick_once(), Running);
    s.set("c", Failure);
    assert_eq!(t.tick_while_running(5), Success);
    assert_eq!(s.count("tick:c"), 1);
    assert_eq!(s.count("tick:b"), 0);
}

#[test]
fn while_do_else_runs_the_branch_its_condition_picks() {
    takes_the_branches("WhileDoElse", &BRANCHES);
    takes_the_branches(
        "WhileDoElse",
        &[(
            "AlwaysFailure",
            "Leaf: {id: a}",
            "AlwaysFailure",
            Failure,
            0,
            0,
        )],
    );
    let (mut t, _) = bt("WhileDoElse: [AlwaysFailure, AlwaysSuccess]");
    assert_eq!(t.tick_once(), Failure, "no else branch");
}

#[test]
fn while_do_else_halts_the_branch_that_no_longer_applies() {
    let (mut t, s) =
        bt("WhileDoElse: [Cond: {id: c}, Async: {id: a, ticks: 5}, Async: {id: b, ticks: 1}]");
    s.set("c", Failure);
    assert_eq!(t.tick_once(), Running);
    s.set("c", Success);
    assert_eq!(t.tick_once(), Running);
    assert_eq!(s.count("halt:b"), 1);
    s.set("c", Failure);
    s.take();
    assert_eq!(t.tick_once(), Running);
    assert_eq!(s.take(), ev(&["tick:c", "halt:a", "tick:b"]));
    assert_eq!(t.tick_once(), Success);
}

#[test]
fn while_do_else_waits_for_a_running_condition() {
    let (mut t, s) = bt("WhileDoElse: [Async: {id: c, ticks: 1}, Leaf: {id: a}, Leaf: {id: b}]");
    assert_eq!(t.tick_once(), Running);
    assert_eq!(s.count("tick:a") + s.count("tick:b"), 0);
    assert_eq!(t.tick_once(), Success);
    assert_eq!(s.count("tick:a"), 1);
}

#[test]
fn while_do_else_needs_two_or_three_children() {
    for kids in [
        "[AlwaysSuccess]",
        "[AlwaysSuccess, AlwaysSuccess, AlwaysSuccess, AlwaysSuccess]",
    ] {
        let e = refused(&format!("WhileDoElse: {kids}"));
        assert!(e.contains("2 or 3 children"), "{e}");
    }
}

fn switch2() -> (Bt, std::sync::Arc<tines_tests::Script>) {
    bt("Switch2:
  variable: \"{my_var}\"
  case_1: \"1\"
  case_2: \"42\"
  children:
    - Async: {id: one, ticks: 2}
    - Async: {id: forty_two, ticks: 2}
    - Async: {id: default, ticks: 2}")
}

#[test]
fn switch_ticks_the_matching_case_or_the_default() {
    for (value, child) in [
        (Some(Value::string("1")), "one"),
        (Some(Value::string("42")), "forty_two"),
        (Some(Value::string("666")), "default"),
        (Some(Value::string("")), "default"),
        (Some(Value::Int(42)), "forty_two"),
        (Some(Value::string("1abc")), "default"),
        (None, "default"),
    ] {
        let (mut t, s) = switch2();
        if let Some(v) = value.clone() {
            t.set("my_var", v);
        }
        assert_eq!(t.tick_once(), Running);
        assert_eq!(s.take(), ev(&[&format!("tick:{child}")]), "{value:?}");
    }
}

#[test]
fn switch_halts_a_running_case_that_no_longer_matches() {
    let (mut t, s) = switch2();
    t.set("my_var", Value::string("1"));
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Running);
    t.set("my_var", Value::string("42"));
    s.take();
    assert_eq!(t.tick_once(), Running);
    assert_eq!(s.take(), ev(&["halt:one", "tick:forty_two"]));
    assert_eq!(t.tick_while_running(5), Success);
    assert!(t.tree.running_nodes().is_empty());
}

#[test]
fn switch_returns_a_failing_case_and_compares_enum_names_by_value() {
    let (mut t, _) = bt("Switch2:
  variable: \"{colour}\"
  case_1: RED
  case_2: GREEN
  children: [AlwaysFailure, AlwaysSuccess, AlwaysFailure]");
    t.set("colour", Value::Int(2));
    assert_eq!(t.tick_once(), Success, "GREEN is 2");
    t.set("colour", Value::string("RED"));
    assert_eq!(t.tick_once(), Failure);
}

#[test]
fn switch_needs_one_child_per_case_and_a_default() {
    let e = refused("Switch3:\n  variable: x\n  children: [AlwaysSuccess, AlwaysSuccess]");
    assert!(e.contains("4 children"), "{e}");
}

#[test]
fn try_catch_runs_the_catch_only_after_a_failure_and_fails() {
    for (kids, want, a, b) in [
        (
            "[Leaf: {id: a}, Leaf: {id: x}, Leaf: {id: b}]",
            Success,
            1,
            0,
        ),
        (
            "[AlwaysFailure, Leaf: {id: a}, Leaf: {id: b}]",
            Failure,
            0,
            1,
        ),
        (
            "[Leaf: {id: a}, AlwaysFailure, Leaf: {id: b}]",
            Failure,
            1,
            1,
        ),
        ("[AlwaysFailure, AlwaysSuccess]", Failure, 0, 0),
        ("[AlwaysFailure, AlwaysFailure]", Failure, 0, 0),
    ] {
        let (mut t, s) = bt(&format!("TryCatch: {kids}"));
        assert_eq!(t.tick_while_running(5), want, "{kids}");
        assert_eq!((s.count("tick:a"), s.count("tick:b")), (a, b), "{kids}");
    }
}

#[test]
fn try_catch_waits_for_a_running_catch() {
    let (mut t, s) = bt("TryCatch: [Async: {id: a, ticks: 1}, Leaf: {id: catch}]");
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Success);
    assert_eq!(s.count("tick:catch"), 0);
    let (mut t, s) = bt("TryCatch: [AlwaysFailure, Async: {id: catch, ticks: 1, result: FAILURE}]");
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(s.count("tick:catch"), 2);
}

#[test]
fn try_catch_can_run_its_catch_when_halted() {
    for (catch_on_halt, want) in [(true, 1), (false, 0)] {
        let (mut t, s) = bt(&format!(
            "ReactiveSequence:
  - Cond: {{id: guard}}
  - TryCatch:
      catch_on_halt: {catch_on_halt}
      children: [Async: {{id: work, ticks: 9}}, Leaf: {{id: cleanup}}]"
        ));
        assert_eq!(t.tick_once(), Running);
        s.set("guard", Failure);
        assert_eq!(t.tick_once(), Failure);
        assert_eq!(s.count("halt:work"), 1);
        assert_eq!(
            s.count("tick:cleanup"),
            want,
            "catch_on_halt {catch_on_halt}"
        );
    }
}

#[test]
fn try_catch_needs_a_catch_child() {
    let e = refused("TryCatch: [AlwaysSuccess]");
    assert!(e.contains("at least 2 children"), "{e}");
}

#[test]
fn precondition_ticks_its_child_only_while_its_script_holds() {
    let (mut t, s) = bt("Sequence:
  - SetBlackboard: {value: 1, output_key: \"{a}\"}
  - Precondition:
      if: \"a == 1\"
      else: SKIPPED
      child:
        Async: {id: work, ticks: 1}");
    assert_eq!(t.tick_once(), Running);
    t.set("a", Value::Int(2));
    assert_eq!(t.tick_once(), Success, "not rechecked while the child runs");
    assert_eq!(s.count("tick:work"), 2);
    let (mut t, s) = bt("Precondition:\n  if: \"a == 1\"\n  child:\n    Leaf: {id: work}");
    assert_eq!(t.tick_once(), Failure, "else defaults to FAILURE");
    assert_eq!(s.count("tick:work"), 0);
    let (mut t, _) =
        bt("Precondition:\n  if: \"a == 1\"\n  else: SKIPPED\n  child:\n    Leaf: {id: w}");
    assert_eq!(t.tick_once(), Skipped);
}

const CHECK: &str = "
  check:
    Sequence:
      - Fallback:
          - WasEntryUpdated: {entry: A}
          - Leaf: {id: not_updated}
      - SkipUnlessUpdated:
          entry: A
          child: {Leaf: {id: updated}}
";

fn updates(main: &str) -> (Bt, std::sync::Arc<tines_tests::Script>) {
    bt(&format!("main: main\ntrees:\n  main:\n{main}{CHECK}"))
}

#[test]
fn an_entry_never_written_is_not_updated() {
    let (mut t, s) = updates("    SubTree: {tree: check, _autoremap: true}\n");
    assert_eq!(t.tick_while_running(5), Success);
    assert_eq!(
        (s.count("tick:not_updated"), s.count("tick:updated")),
        (1, 0)
    );
}

#[test]
fn an_entry_written_once_is_updated_once() {
    let (mut t, s) = updates(
        "    Sequence:
      - SetBlackboard: {value: 1, output_key: A}
      - SubTree: {tree: check, _autoremap: true}
",
    );
    assert_eq!(t.tick_while_running(5), Success);
    assert_eq!(
        (s.count("tick:not_updated"), s.count("tick:updated")),
        (0, 1)
    );
    let (mut t, s) = updates(
        "    Sequence:
      - SetBlackboard: {value: 1, output_key: A}
      - Repeat:
          num_cycles: 2
          child: {SubTree: {tree: check, _autoremap: true}}
",
    );
    assert_eq!(t.tick_while_running(5), Success);
    assert_eq!(
        (s.count("tick:not_updated"), s.count("tick:updated")),
        (1, 1)
    );
}

#[test]
fn an_entry_written_before_each_look_is_updated_each_time() {
    let (mut t, s) = updates(
        "    Repeat:
      num_cycles: 2
      child:
        Sequence:
          - SetBlackboard: {value: 1, output_key: A}
          - SubTree: {tree: check, _autoremap: true}
",
    );
    assert_eq!(t.tick_while_running(5), Success);
    assert_eq!(
        (s.count("tick:not_updated"), s.count("tick:updated")),
        (0, 2)
    );
}

#[test]
fn wait_value_update_stays_running_until_the_entry_is_written() {
    let (mut t, s) = bt("WaitValueUpdate:\n  entry: \"{x}\"\n  child: {Leaf: {id: a}}");
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Running);
    t.set("x", Value::Int(3));
    assert_eq!(t.tick_once(), Success);
    assert_eq!(t.tick_once(), Running, "not written again since");
    assert_eq!(s.count("tick:a"), 1);
}

#[test]
fn unset_blackboard_empties_an_entry() {
    let (mut t, _) = bt("Sequence:
  - SetBlackboard: {value: 5, output_key: \"{x}\"}
  - UnsetBlackboard: {key: x}
  - WasEntryUpdated: {entry: x}");
    assert_eq!(
        t.tick_once(),
        Failure,
        "an emptied entry reads as never written"
    );
    assert_eq!(t.int("x"), None);
}

#[test]
fn if_then_else_fails_with_a_failing_else_waits_for_a_running_condition_and_forgets_on_halt() {
    let (mut t, s) = bt("IfThenElse: [AlwaysFailure, Leaf: {id: a}, AlwaysFailure]");
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(s.count("tick:a"), 0);
    let (mut t, s) = bt("IfThenElse: [Async: {id: c, ticks: 1}, Leaf: {id: a}, Leaf: {id: b}]");
    assert_eq!(t.tick_once(), Running);
    assert_eq!(s.count("tick:a"), 0);
    assert_eq!(t.tick_once(), Success);
    assert_eq!(s.count("tick:a"), 1);
    // Halted in a branch, it starts again from the condition.
    let (mut t, s) = bt("ReactiveSequence:
  - Cond: {id: guard}
  - IfThenElse: [Leaf: {id: c}, Async: {id: a, ticks: 5}, Leaf: {id: b}]");
    assert_eq!(t.tick_once(), Running);
    s.set("guard", Failure);
    assert_eq!(t.tick_once(), Failure);
    s.set("guard", Success);
    s.take();
    assert_eq!(t.tick_once(), Running);
    assert_eq!(s.take(), ev(&["tick:guard", "tick:c", "tick:a"]));
}

#[test]
fn if_then_else_needs_two_or_three_children() {
    for kids in [
        "[AlwaysSuccess]",
        "[AlwaysSuccess, AlwaysSuccess, AlwaysSuccess, AlwaysSuccess]",
    ] {
        let e = refused(&format!("IfThenElse: {kids}"));
        assert!(e.contains("2 or 3 children"), "{e}");
    }
}

#[test]
fn try_catch_starts_over_after_success_and_after_failure() {
    let (mut t, s) = bt("TryCatch: [Leaf: {id: a}, Leaf: {id: b}, Leaf: {id: catch}]");
    assert_eq!(t.tick_once(), Success);
    assert_eq!(t.tick_once(), Success);
    assert_eq!((s.count("tick:a"), s.count("tick:b")), (2, 2));
    s.set("b", Failure);
    assert_eq!(t.tick_once(), Failure);
    s.set("b", Success);
    assert_eq!(t.tick_once(), Success, "the catch does not stick");
    assert_eq!(s.count("tick:catch"), 1);
}

#[test]
fn try_catch_stops_at_the_failing_try_child_and_one_try_child_is_enough() {
    let (mut t, s) = bt(
        "TryCatch: [Leaf: {id: a}, Leaf: {id: b}, AlwaysFailure, Leaf: {id: d}, Leaf: {id: catch}]",
    );
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(s.take(), ev(&["tick:a", "tick:b", "tick:catch"]));
    let (mut t, _) = bt("TryCatch: [AlwaysSuccess, AlwaysFailure]");
    assert_eq!(t.tick_once(), Success);
}

#[test]
fn a_try_catch_halted_inside_its_catch_does_not_run_the_catch_again() {
    let (mut t, s) = bt("ReactiveSequence:
  - Cond: {id: guard}
  - TryCatch:
      catch_on_halt: true
      children: [AlwaysFailure, Async: {id: catch, ticks: 9}]");
    assert_eq!(t.tick_once(), Running);
    s.set("guard", Failure);
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(s.count("tick:catch"), 1);
    assert_eq!(s.count("halt:catch"), 1);
}

#[test]
fn an_async_catch_completes_inside_a_sequence() {
    let (mut t, s) = bt("Sequence:
  - TryCatch: [AlwaysFailure, Async: {id: catch, ticks: 2}]
  - Leaf: {id: after}");
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(s.count("tick:after"), 0);
}
