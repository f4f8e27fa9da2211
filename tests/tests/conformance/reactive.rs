//! ReactiveSequence and ReactiveFallback (BehaviorTree.CPP's gtest_reactive).

use crate::harness::*;

#[test]
fn a_plain_sequence_is_rerun_each_tick_while_an_async_sequence_advances() {
    let (mut t, s) = bt("ReactiveSequence:
  - Sequence: [Leaf: {id: a}, Leaf: {id: b}, Leaf: {id: c}]
  - AsyncSequence: [Leaf: {id: d}, Leaf: {id: e}, Leaf: {id: f}]");
    let mut n = 0;
    let mut status = Running;
    while status == Running && n < 100 {
        n += 1;
        status = t.tick_exactly_once();
    }
    assert_eq!(status, Success);
    assert_eq!(n, 3, "the async sequence yields after each of its children");
    for (id, want) in [("a", 3), ("b", 3), ("c", 3), ("d", 1), ("e", 1), ("f", 1)] {
        assert_eq!(s.count(&format!("tick:{id}")), want, "{id}");
    }
}

#[test]
fn a_skipped_retry_is_not_rerun_after_it_succeeded_once() {
    // The first retry's success sets `done`; when the second retry's attempts re-tick
    // the tree, the first is skipped instead of running again.
    let (mut t, s) = bt("Sequence:
  - SetBlackboard: {value: false, output_key: \"{done}\"}
  - ReactiveSequence:
      - RetryUntilSuccessful:
          num_attempts: -1
          _skipIf: done
          child:
            Leaf: {id: a, _onSuccess: \"done = true\"}
      - RetryUntilSuccessful:
          num_attempts: 5
          child: {AlwaysFailure: {}}");
    assert_eq!(t.tick_while_running(10), Failure);
    assert_eq!(s.count("tick:a"), 1);
}

#[test]
fn two_async_sequences_under_one_reactive_sequence_are_refused() {
    let e = refused(
        "ReactiveSequence:
  - AsyncSequence: [AlwaysSuccess, AlwaysSuccess]
  - AsyncSequence: [AlwaysSuccess, AlwaysSuccess]",
    );
    assert!(
        e.contains("tree.yaml:3:5") && e.contains("more than one AsyncSequence"),
        "{e}"
    );
}

#[test]
fn reactive_sequence_fails_at_its_first_child_without_ticking_the_rest() {
    let (mut t, s) = bt("ReactiveSequence: [AlwaysFailure, Leaf: {id: a}]");
    assert_eq!(t.tick_while_running(5), Failure);
    assert_eq!(s.count("tick:a"), 0);
}

#[test]
fn reactive_sequence_halts_its_action_when_the_condition_changes() {
    let (mut t, s) = bt("ReactiveSequence: [Cond: {id: c}, Async: {id: act, ticks: 99}]");
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Running);
    assert_eq!(s.count("halt:act"), 0);
    s.set("c", Failure);
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(s.count("halt:act"), 1);
}

#[test]
fn reactive_fallback_succeeds_at_its_first_child_without_ticking_the_rest() {
    let (mut t, s) = bt("ReactiveFallback: [AlwaysSuccess, Leaf: {id: a}]");
    assert_eq!(t.tick_while_running(5), Success);
    assert_eq!(s.count("tick:a"), 0);
}

#[test]
fn reactive_fallback_fails_when_every_child_fails() {
    let (mut t, _) = bt("ReactiveFallback: [AlwaysFailure, AlwaysFailure, AlwaysFailure]");
    assert_eq!(t.tick_while_running(5), Failure);
}

#[test]
fn reactive_fallback_succeeds_with_its_second_child() {
    let (mut t, s) = bt("ReactiveFallback: [AlwaysFailure, Leaf: {id: a}]");
    assert_eq!(t.tick_while_running(5), Success);
    assert_eq!(s.count("tick:a"), 1);
}

#[test]
fn reactive_sequence_of_succeeding_children_ticks_each_once() {
    let (mut t, s) = bt("ReactiveSequence: [Leaf: {id: a}, Leaf: {id: b}, Leaf: {id: c}]");
    assert_eq!(t.tick_while_running(5), Success);
    assert_eq!(s.take(), ev(&["tick:a", "tick:b", "tick:c"]));
}

#[test]
fn reactive_sequence_rechecks_its_conditions_every_tick() {
    let (mut t, s) = bt("ReactiveSequence: [Cond: {id: c}, Leaf: {id: ok}, Sleep: {msec: 50}]");
    assert_eq!(t.tick_while_running(20), Success);
    assert_eq!(s.count("tick:c"), 6, "ticks at 0, 10, ..., 50 ms");
    assert_eq!(s.count("tick:ok"), 6);
}

#[test]
fn nested_reactive_nodes_halt_the_inner_action_when_the_outer_guard_fails() {
    let (mut t, s) = bt("ReactiveSequence:
  - Cond: {id: outer}
  - ReactiveFallback:
      - Cond: {id: inner}
      - Async: {id: act, ticks: 99}");
    s.set("inner", Failure);
    assert_eq!(t.tick_once(), Running);
    assert_eq!(s.take(), ev(&["tick:outer", "tick:inner", "tick:act"]));
    // The inner condition turning true halts the action from inside ...
    s.set("inner", Success);
    assert_eq!(t.tick_once(), Success);
    assert_eq!(s.take(), ev(&["tick:outer", "tick:inner", "halt:act"]));
    // ... and the outer guard failing halts it from outside.
    s.set("inner", Failure);
    assert_eq!(t.tick_once(), Running);
    s.take();
    s.set("outer", Failure);
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(s.take(), ev(&["tick:outer", "halt:act"]));
}

#[test]
fn a_later_child_that_runs_halts_an_earlier_running_one() {
    // BehaviorTree.CPP halts every other child when one returns RUNNING.
    let (mut t, s) = bt("ReactiveSequence:
  - ReactiveFallback: [Cond: {id: c}, Async: {id: early, ticks: 99}]
  - Async: {id: late, ticks: 99}");
    s.set("c", Failure);
    assert_eq!(t.tick_once(), Running, "the fallback's action runs");
    s.set("c", Success);
    assert_eq!(
        t.tick_once(),
        Running,
        "now the condition holds and the late action runs"
    );
    assert_eq!(
        s.take(),
        ev(&["tick:c", "tick:early", "tick:c", "halt:early", "tick:late"])
    );
}

#[test]
fn a_guard_over_a_compound_condition_does_not_restart_its_action() {
    let (mut t, s) = bt("ReactiveSequence:
  - Fallback: [Cond: {id: a}, Cond: {id: b}]
  - Async: {id: act, ticks: 3}");
    s.set("a", Failure);
    for _ in 0..3 {
        assert_eq!(t.tick_once(), Running);
    }
    assert_eq!(t.tick_once(), Success);
    assert_eq!(s.count("halt:act"), 0);
    assert_eq!(s.count("tick:act"), 4);
}
