//! SubTree scopes and remapping (BehaviorTree.CPP's gtest_subtree).

use crate::harness::*;

#[test]
fn explicit_remapping_literals_and_autoremapping_each_feed_the_subtree() {
    let (mut t, _) = bt("main: main
trees:
  main:
    Sequence:
      - SetBlackboard: {value: hello, output_key: my_param}
      - SubTree: {tree: say, param: \"{my_param}\", want: hello}
      - SubTree: {tree: say, param: world, want: world}
      - SetBlackboard: {value: auto, output_key: param}
      - SetBlackboard: {value: auto, output_key: want}
      - SubTree: {tree: say, _autoremap: true}
  say:
    Compare: {a: \"{param}\", op: equal, b: \"{want}\"}
");
    assert_eq!(t.tick_while_running(5), Success);
}

#[test]
fn autoremapping_and_explicit_remaps_combine() {
    let (mut t, _) = bt("main: main
trees:
  main:
    Sequence:
      - SetBlackboard: {value: 3, output_key: p3}
      - SetBlackboard: {value: 1, output_key: mine}
      - SubTree: {tree: sub, _autoremap: true, p1: \"{mine}\", p2: 2}
  sub:
    Sequence:
      - Compare: {a: \"{p1}\", op: equal, b: 1}
      - Compare: {a: \"{p2}\", op: equal, b: 2}
      - Compare: {a: \"{p3}\", op: equal, b: 3}
");
    assert_eq!(t.tick_while_running(5), Success);
}

#[test]
fn private_entries_are_not_autoremapped() {
    let (mut t, _) = bt("main: main
trees:
  main:
    Sequence:
      - SubTree: {tree: sub, _autoremap: true}
      - Compare: {a: \"{public_value}\", op: equal, b: hello}
      - Compare: {a: \"{_private_value}\", op: equal, b: world}
  sub:
    Sequence:
      - SetBlackboard: {output_key: public_value, value: hello}
      - SetBlackboard: {output_key: _private_value, value: world}
");
    assert_eq!(
        t.tick_while_running(5),
        Failure,
        "the parent's `_private_value` is its own, never written"
    );
}

#[test]
fn a_subtree_without_remapping_keeps_its_entries_to_itself() {
    let (mut t, _) = bt("main: main
trees:
  main:
    Sequence:
      - SubTree: {tree: sub}
      - Compare: {a: \"{x}\", op: equal, b: 1}
  sub:
    SetBlackboard: {value: 1, output_key: x}
");
    assert_eq!(t.tick_while_running(5), Failure);
}

#[test]
fn a_subtree_writes_back_through_a_remapped_entry() {
    let (mut t, _) = bt("main: main
trees:
  main:
    Sequence:
      - SubTree: {tree: sub, out: \"{result}\"}
      - Compare: {a: \"{result}\", op: equal, b: 41}
  sub:
    SetBlackboard: {value: 41, output_key: \"{out}\"}
");
    assert_eq!(t.tick_while_running(5), Success);
}

#[test]
fn an_undefined_subtree_and_a_recursive_one_are_refused() {
    let e = refused("SubTree: {tree: nowhere}");
    assert!(
        e.contains("tree.yaml:3:21") && e.contains("not defined"),
        "{e}"
    );
    let e = refused(
        "main: a
trees:
  a:
    SubTree: {tree: b}
  b:
    Sequence: [SubTree: {tree: a}]
",
    );
    assert!(e.contains("SubTree cycle: a -> b -> a"), "{e}");
}

#[test]
fn a_tree_whose_name_contains_anothers_is_not_recursive() {
    let (mut t, _) = bt("main: main
trees:
  main:
    SubTree: {tree: main_sub}
  main_sub:
    AlwaysSuccess: {}
");
    assert_eq!(t.tick_once(), Success);
}

#[test]
fn literal_numbers_remapped_into_a_subtree_keep_their_type() {
    let (mut t, _) = bt("main: main
trees:
  main:
    SubTree: {tree: sub, n: 42, x: 1.5}
  sub:
    Sequence:
      - Compare: {a: \"{n}\", op: equal, b: 42}
      - Emit: {value: \"{x}\", out: \"{y}\"}
");
    assert_eq!(t.tick_once(), Success);
}

#[test]
fn a_subtree_with_a_skipped_child_is_skipped_in_its_parent() {
    let (mut t, s) = bt("main: main
trees:
  main:
    Sequence:
      - SubTree: {tree: sub}
      - Leaf: {id: after}
  sub:
    Leaf: {id: inner, _skipIf: \"true\"}
");
    assert_eq!(t.tick_once(), Success);
    assert_eq!((s.count("tick:inner"), s.count("tick:after")), (0, 1));
    let (mut t, _) = bt("main: main
trees:
  main:
    SubTree: {tree: sub}
  sub:
    Leaf: {id: inner, _skipIf: \"true\"}
");
    assert_eq!(t.tick_once(), Skipped, "the root's SKIPPED is reported");
}
