//! Sequence, SequenceWithMemory, AsyncSequence, Fallback, AsyncFallback
//! (BehaviorTree.CPP's gtest_sequence and gtest_fallback).

use crate::harness::*;

#[test]
fn sequence_runs_its_action_after_a_true_condition() {
    let (mut t, s) = bt("Sequence: [Cond: {id: c}, Async: {id: act, ticks: 5}]");
    assert_eq!(t.tick_once(), Running);
    // The action, and the Sequence waiting on it.
    assert_eq!(t.tree.running_nodes().len(), 2);
    assert_eq!(s.take(), ev(&["tick:c", "tick:act"]));
}

#[test]
fn sequence_fails_with_a_false_condition_and_leaves_the_action_idle() {
    let (mut t, s) = bt("Sequence: [Cond: {id: c}, Async: {id: act, ticks: 5}]");
    s.set("c", Failure);
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(s.count("tick:act"), 0);
    assert!(t.tree.running_nodes().is_empty());
}

#[test]
fn a_reactive_guard_of_conditions_halts_the_action_when_either_turns_false() {
    for which in ["c1", "c2"] {
        let (mut t, s) = bt("ReactiveSequence:
  - Sequence: [Cond: {id: c1}, Cond: {id: c2}]
  - Async: {id: act, ticks: 9}");
        assert_eq!(t.tick_once(), Running);
        s.set(which, Failure);
        assert_eq!(t.tick_once(), Failure, "{which}");
        assert_eq!(s.count("halt:act"), 1, "{which}");
        assert!(t.tree.running_nodes().is_empty());
    }
}

#[test]
fn sequence_of_three_actions_runs_them_one_after_another() {
    let (mut t, s) = bt("Sequence:
  - Cond: {id: c}
  - Async: {id: a1, ticks: 1}
  - Async: {id: a2, ticks: 1}
  - Async: {id: a3, ticks: 1}");
    assert_eq!(t.tick_once(), Running);
    assert_eq!(
        t.tree.running_nodes(),
        vec!["t/Sequence", "t/Sequence[1]/Async"]
    );
    assert_eq!(t.tick_while_running(10), Success);
    assert_eq!(s.count("tick:c"), 1, "the condition is not re-checked");
    for a in ["a1", "a2", "a3"] {
        assert_eq!(s.count(&format!("tick:{a}")), 2, "{a}");
    }
    assert!(t.tree.running_nodes().is_empty());
}

#[test]
fn nested_sequences_reach_the_second_only_after_the_first_succeeds() {
    let (mut t, s) = bt("Sequence:
  - Sequence: [Cond: {id: c1}, Async: {id: a1, ticks: 2}]
  - Sequence: [Cond: {id: c2}, Async: {id: a2, ticks: 2}]");
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Running);
    assert_eq!(s.count("tick:c2"), 0);
    assert_eq!(
        t.tick_once(),
        Running,
        "a1 done, a2 started in the same tick"
    );
    assert_eq!(s.count("tick:c2"), 1);
    assert_eq!(s.count("tick:c1"), 1);
    assert_eq!(t.tick_while_running(5), Success);
}

#[test]
fn sequence_with_memory_does_not_recheck_a_condition_while_its_action_runs() {
    let (mut t, s) = bt("SequenceWithMemory: [Cond: {id: c}, Async: {id: act, ticks: 3}]");
    assert_eq!(t.tick_once(), Running);
    s.set("c", Failure);
    assert_eq!(t.tick_once(), Running);
    assert_eq!(s.count("tick:c"), 1);
}

#[test]
fn nested_sequences_with_memory_keep_going_when_a_finished_condition_changes() {
    let (mut t, s) = bt("SequenceWithMemory:
  - SequenceWithMemory: [Cond: {id: c1}, Cond: {id: c2}]
  - SequenceWithMemory: [Async: {id: a1, ticks: 2}, Async: {id: a2, ticks: 2}]");
    assert_eq!(t.tick_once(), Running);
    s.set("c1", Failure);
    assert_eq!(t.tick_once(), Running);
    assert_eq!(
        t.tree.running_nodes().len(),
        3,
        "both memory sequences and a1"
    );
    assert_eq!(s.count("tick:c1"), 1);
    assert_eq!(s.count("tick:a2"), 0);
}

#[test]
fn sequence_with_memory_retries_only_its_failing_condition() {
    // As BehaviorTree.CPP's issue 636: the setup and first action run once, the
    // condition until it holds (a tick each), then the rest.
    let (mut t, s) = bt("SequenceWithMemory:
  - SetBlackboard: {value: 0, output_key: \"{var}\"}
  - Leaf: {id: a}
  - Sequence:
      - Increment: {entry: \"{var}\"}
      - Compare: {a: \"{var}\", op: greater_equal, b: 5}
  - Leaf: {id: b}
  - Leaf: {id: c}");
    let mut ticks = 1;
    while t.tick_once() != Success {
        ticks += 1;
        assert!(ticks < 20);
    }
    assert_eq!(ticks, 5);
    for id in ["a", "b", "c"] {
        assert_eq!(s.count(&format!("tick:{id}")), 1, "{id}");
    }
}

#[test]
fn sequence_with_memory_resumes_where_it_was_halted() {
    let (mut t, s) = bt("ReactiveSequence:
  - Cond: {id: guard}
  - SequenceWithMemory: [Leaf: {id: a}, Async: {id: b, ticks: 5}]");
    assert_eq!(t.tick_once(), Running);
    s.set("guard", Failure);
    assert_eq!(t.tick_once(), Failure);
    s.set("guard", Success);
    s.take();
    assert_eq!(t.tick_once(), Running);
    assert_eq!(
        s.take(),
        ev(&["tick:guard", "tick:b"]),
        "a is not run again"
    );
}

#[test]
fn async_sequence_yields_between_children_and_plain_sequence_does_not() {
    let (mut t, s) = bt("AsyncSequence: [Leaf: {id: a}, Leaf: {id: b}]");
    assert_eq!(t.tick_exactly_once(), Running);
    assert!(t.tree.wake_requested());
    assert_eq!(t.tick_exactly_once(), Success);
    assert_eq!(s.take(), ev(&["tick:a", "tick:b"]));
    let (mut t, _) = bt("Sequence: [Leaf: {id: a}, Leaf: {id: b}]");
    assert_eq!(t.tick_exactly_once(), Success);
}

#[test]
fn fallback_stops_at_a_true_condition() {
    let (mut t, s) = bt("Fallback: [Cond: {id: c}, Async: {id: act}]");
    assert_eq!(t.tick_once(), Success);
    assert_eq!(s.count("tick:act"), 0);
}

#[test]
fn fallback_does_not_recheck_a_condition_while_its_action_runs() {
    let (mut t, s) = bt("Fallback: [Cond: {id: c}, Async: {id: act, ticks: 3}]");
    s.set("c", Failure);
    assert_eq!(t.tick_once(), Running);
    s.set("c", Success);
    assert_eq!(t.tick_once(), Running);
    assert_eq!(s.count("tick:c"), 1);
    assert_eq!(t.tick_while_running(5), Success);
}

#[test]
fn reactive_fallback_halts_its_action_when_an_earlier_condition_turns_true() {
    for which in ["c1", "c2"] {
        let (mut t, s) =
            bt("ReactiveFallback: [Cond: {id: c1}, Cond: {id: c2}, Async: {id: act, ticks: 9}]");
        s.set("c1", Failure);
        s.set("c2", Failure);
        assert_eq!(t.tick_once(), Running);
        s.set(which, Success);
        assert_eq!(t.tick_once(), Success, "{which}");
        assert_eq!(s.count("halt:act"), 1, "{which}");
    }
}

#[test]
fn nested_fallbacks_try_conditions_then_actions_in_order() {
    let body = "Fallback:
  - Fallback: [Cond: {id: c1}, Cond: {id: c2}]
  - Fallback: [Async: {id: a1, ticks: 1, result: FAILURE}, Async: {id: a2, ticks: 1}]";
    // Both conditions true, then only the second.
    let (mut t, s) = bt(body);
    assert_eq!(t.tick_once(), Success);
    s.set("c1", Failure);
    assert_eq!(t.tick_once(), Success);
    assert_eq!(s.count("tick:c2"), 1);
    // Both false: the first action runs, fails, and the second takes over.
    s.set("c2", Failure);
    s.take();
    assert_eq!(t.tick_once(), Running);
    s.set("c1", Success);
    assert_eq!(
        t.tick_once(),
        Running,
        "a1 failed; a2 starts, conditions unchecked"
    );
    assert_eq!(
        s.take(),
        ev(&["tick:c1", "tick:c2", "tick:a1", "tick:a1", "tick:a2"])
    );
    assert_eq!(t.tick_once(), Success);
}

#[test]
fn async_fallback_yields_after_each_failing_child() {
    let (mut t, s) = bt("AsyncFallback: [AlwaysFailure, AlwaysFailure, Leaf: {id: a}]");
    assert_eq!(t.tick_exactly_once(), Running);
    assert_eq!(t.tick_exactly_once(), Running);
    assert_eq!(t.tick_exactly_once(), Success);
    assert_eq!(s.count("tick:a"), 1);
}
