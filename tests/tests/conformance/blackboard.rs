//! Blackboard entries, SetBlackboard and the root blackboard (BehaviorTree.CPP's
//! gtest_blackboard).

use tines_engine::Value;

use crate::harness::*;

#[test]
fn ports_read_entries_and_literals_and_write_entries() {
    let (mut t, _) = bt("Sequence:
  - Emit: {value: 2.5, out: \"{x}\"}
  - Emit: {value: \"{x}\", out: \"{y}\"}
  - Compare: {a: \"{y}\", op: equal, b: 2.5}");
    assert_eq!(t.tick_once(), Success);
}

#[test]
fn a_misspelt_port_is_refused_with_the_right_name_offered() {
    let e = refused("Emit: {valeu: 1.0, out: \"{x}\"}");
    assert!(
        e.contains("tree.yaml:3:12") && e.contains("did you mean `value`"),
        "{e}"
    );
}

#[test]
fn an_entry_used_as_two_types_is_refused() {
    let e = refused(
        "Sequence:
  - SetBlackboard: {value: hello, output_key: x}
  - Emit: {value: \"{x}\", out: \"{y}\"}",
    );
    assert!(
        e.contains("type mismatch") && e.contains("tree.yaml:5:"),
        "{e}"
    );
}

#[test]
fn set_blackboard_takes_a_bare_name_or_an_entry_and_copies_entries() {
    let (mut t, _) = bt("main: main
trees:
  main:
    Sequence:
      - SetBlackboard: {value: 42, output_key: value}
      - SetBlackboard: {value: \"{value}\", output_key: \"{copy}\"}
      - SubTree: {tree: check, value: \"{copy}\"}
  check:
    Compare: {a: \"{value}\", op: equal, b: 42}
");
    assert_eq!(t.tick_once(), Success);
    assert_eq!(t.int("copy"), Some(42));
}

#[test]
fn set_blackboard_copies_an_entry_the_application_wrote() {
    let (mut t, _) = bt("SetBlackboard: {value: \"{first}\", output_key: other}");
    t.set("first", Value::Int(7));
    assert_eq!(t.tick_once(), Success);
    assert_eq!(t.int("other"), Some(7));
}

#[test]
fn set_blackboard_from_an_empty_entry_fails() {
    let (mut t, _) = bt("SetBlackboard: {value: \"{nothing}\", output_key: other}");
    assert_eq!(t.tick_once(), Failure);
}

#[test]
fn at_entries_reach_the_root_from_nested_subtrees() {
    let (mut t, _) = bt("main: main
trees:
  main:
    Sequence:
      - SetBlackboard: {value: hello, output_key: msg}
      - SubTree: {tree: sub_a}
      - SetBlackboard: {value: 1, output_key: var1}
      - SetBlackboard: {value: 2, output_key: \"@var2\"}
  sub_a:
    Sequence:
      - SubTree: {tree: sub_b}
      - SetBlackboard: {value: 3, output_key: \"{@var3}\"}
  sub_b:
    Sequence:
      - Compare: {a: \"{@msg}\", op: equal, b: hello}
      - SetBlackboard: {value: 4, output_key: \"@var4\"}
");
    assert_eq!(t.tick_once(), Success);
    for (name, v) in [("var1", 1), ("var2", 2), ("var3", 3), ("var4", 4)] {
        assert_eq!(t.int(name), Some(v), "{name}");
    }
}

#[test]
fn a_doubled_at_is_refused() {
    let e = refused("SetBlackboard: {value: 1, output_key: \"{@@x}\"}");
    assert!(e.contains("`@` marks a root entry once"), "{e}");
}

#[test]
fn every_write_counts_for_was_entry_updated() {
    // Each WasEntryUpdated remembers what it saw last; writing the same value again
    // is an update.
    let (mut t, _) = bt("Repeat:
  num_cycles: 2
  child:
    Sequence:
      - SetBlackboard: {value: 1, output_key: x}
      - WasEntryUpdated: {entry: x}");
    assert_eq!(t.tick_while_running(5), Success);
    let (mut t, _) = bt("Sequence:
  - SetBlackboard: {value: 1, output_key: x}
  - Repeat:
      num_cycles: 2
      child: {WasEntryUpdated: {entry: \"{x}\"}}");
    assert_eq!(
        t.tick_while_running(5),
        Failure,
        "not written between the two looks"
    );
}

#[test]
fn a_subtree_remapped_entry_is_the_parents_entry() {
    let (mut t, _) = bt("main: main
trees:
  main:
    Sequence:
      - SetBlackboard: {value: 0, output_key: pos}
      - Repeat:
          num_cycles: 3
          child:
            Sequence:
              - Increment: {entry: \"{pos}\"}
              - SubTree: {tree: bump, _autoremap: true}
  bump:
    Increment: {entry: \"{pos}\"}
");
    assert_eq!(t.tick_while_running(10), Success);
    assert_eq!(t.int("pos"), Some(6));
}
