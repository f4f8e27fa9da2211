//! Parallel and ParallelAll (BehaviorTree.CPP's gtest_parallel).

use crate::harness::*;

fn four(success_count: i64, failure_count: i64) -> String {
    format!(
        "Parallel:
  success_count: {success_count}
  failure_count: {failure_count}
  children:
    - Cond: {{id: c1}}
    - Async: {{id: a1, ticks: 1}}
    - Cond: {{id: c2}}
    - Async: {{id: a2, ticks: 3}}"
    )
}

#[test]
fn parallel_waits_for_all_four_by_default() {
    let (mut t, s) = bt(&four(-1, 1));
    assert_eq!(t.tick_once(), Running);
    assert_eq!(
        t.tree.running_nodes().len(),
        3,
        "the parallel and both actions"
    );
    assert_eq!(t.tick_once(), Running, "a1 done, a2 still running");
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Success);
    assert!(t.tree.running_nodes().is_empty());
    assert_eq!(s.count("tick:c1"), 1, "finished children are not re-ticked");
}

#[test]
fn parallel_with_three_of_four_succeeds_without_the_slow_action() {
    for count in [3, -2] {
        let (mut t, s) = bt(&four(count, 1));
        assert_eq!(t.tick_once(), Running);
        assert_eq!(t.tick_once(), Success, "success_count {count}");
        assert_eq!(s.count("halt:a2"), 1, "the slow action is halted");
        assert!(t.tree.running_nodes().is_empty());
    }
}

#[test]
fn parallel_with_two_of_four_succeeds_in_its_first_tick() {
    let (mut t, s) = bt(&four(2, 1));
    assert_eq!(t.tick_once(), Success);
    assert_eq!(s.take(), ev(&["tick:c1", "tick:a1", "tick:c2", "halt:a1"]));
}

#[test]
fn parallel_fails_once_every_child_failed_with_failure_count_minus_one() {
    let (mut t, s) = bt("Parallel:
  success_count: 1
  failure_count: -1
  children:
    - Cond: {id: c1}
    - Async: {id: a1, ticks: 1, result: FAILURE}
    - Cond: {id: c2}
    - Async: {id: a2, ticks: 2, result: FAILURE}");
    s.set("c1", Failure);
    s.set("c2", Failure);
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Failure);
}

#[test]
fn parallel_fails_as_soon_as_success_is_out_of_reach() {
    let (mut t, s) = bt("Parallel:
  success_count: 3
  failure_count: 3
  children:
    - Cond: {id: c1}
    - Async: {id: a1, ticks: 2}
    - Cond: {id: c2}
    - Async: {id: a2, ticks: 2}");
    s.set("c1", Failure);
    s.set("c2", Failure);
    assert_eq!(
        t.tick_once(),
        Failure,
        "two failures leave only two that could succeed"
    );
    assert_eq!(s.count("halt:a1"), 1);
    assert_eq!(
        s.count("tick:a2"),
        0,
        "it stops at the child that settles it"
    );
}

#[test]
fn nested_parallels_settle_by_their_own_counts() {
    let body = |right_cond_fails: bool| {
        let (mut t, s) = bt("Parallel:
  success_count: 2
  children:
    - Parallel:
        success_count: 3
        children:
          - Cond: {id: l1}
          - Async: {id: la1, ticks: 1}
          - Cond: {id: l2}
          - Async: {id: la2, ticks: 2}
    - Parallel:
        success_count: 1
        children:
          - Cond: {id: r}
          - Async: {id: ra, ticks: 4}");
        if right_cond_fails {
            s.set("r", Failure);
        }
        (t.tick_once(), t.tick_once(), s)
    };
    let (first, second, s) = body(false);
    assert_eq!((first, second), (Running, Success));
    assert_eq!(
        s.count("tick:ra"),
        0,
        "the right parallel succeeds on its condition"
    );
    let (first, _, _) = body(true);
    assert_eq!(
        first, Failure,
        "the right parallel's condition fails it at once"
    );
}

#[test]
fn parallel_with_one_success_needed_ignores_a_failure_below_its_failure_count() {
    let (mut t, s) = bt("Parallel:
  success_count: 1
  failure_count: 3
  children:
    - Async: {id: good, ticks: 4}
    - Async: {id: bad, ticks: 2, result: FAILURE}
    - Async: {id: slow, ticks: 6}");
    assert_eq!(t.tick_while_running(10), Success);
    assert_eq!(
        s.count("halt:slow"),
        1,
        "the slow child is halted, never failed"
    );
}

#[test]
fn parallel_all_waits_for_every_child_and_counts_failures() {
    for (max_failures, want) in [(1, Failure), (2, Success)] {
        let (mut t, s) = bt(&format!(
            "ParallelAll:
  max_failures: {max_failures}
  children:
    - Async: {{id: bad, ticks: 1, result: FAILURE}}
    - Async: {{id: good1, ticks: 3}}
    - Async: {{id: good2, ticks: 3}}"
        ));
        assert_eq!(
            t.tick_while_running(10),
            want,
            "max_failures {max_failures}"
        );
        assert_eq!(s.count("tick:good1"), 4, "every child runs to the end");
        assert_eq!(s.count("halt:good2"), 0);
    }
}

#[test]
fn a_skipped_child_counts_toward_all_when_success_count_is_minus_one() {
    let (mut t, s) = bt("Sequence:
  - SetBlackboard: {value: true, output_key: \"{skip}\"}
  - Parallel:
      failure_count: 1
      success_count: -1
      children:
        - Leaf: {id: a, _skipIf: skip}
        - Sleep: {msec: 30}");
    assert_eq!(t.tick_while_running(10), Success);
    assert_eq!(s.count("tick:a"), 0);
}

#[test]
fn a_parallel_whose_children_all_skip_is_skipped_unless_it_needs_all() {
    // BehaviorTree.CPP counts skipped children as successes when success_count is
    // negative, so "all of them" is met by skipping all of them.
    let children = "\n  children:\n    - AlwaysSuccess: {_skipIf: \"true\"}\n    - AlwaysFailure: {_skipIf: \"true\"}";
    let (mut t, _) = bt(&format!("Parallel:\n  success_count: 2{children}"));
    assert_eq!(t.tick_once(), Skipped);
    let (mut t, _) = bt(&format!("Parallel:\n  success_count: -1{children}"));
    assert_eq!(t.tick_once(), Success);
}

#[test]
fn a_while_condition_halts_a_retrying_branch_and_runs_its_halt_script() {
    // Like BehaviorTree.CPP's PauseWithRetry: one branch pauses the other for a while.
    let (mut t, _) = bt("Parallel:
  - Sequence:
      - Sleep: {msec: 30}
      - SetBlackboard: {value: false, output_key: \"{paused}\"}
      - Sleep: {msec: 30}
  - Sequence:
      - SetBlackboard: {value: true, output_key: \"{paused}\"}
      - SetBlackboard: {value: false, output_key: \"{done}\"}
      - RetryUntilSuccessful:
          num_attempts: -1
          _while: paused
          _onHalted: \"done = true\"
          child: {AlwaysFailure: {}}");
    let mut done_at = None;
    let mut ticks = 0;
    let status = loop {
        let s = t.tick_exactly_once();
        ticks += 1;
        let done = t.get("done").and_then(|v| v.as_bool());
        if done == Some(true) && done_at.is_none() {
            done_at = Some(ticks);
        }
        if s != Running {
            break s;
        }
        assert!(ticks < 100);
    };
    assert_eq!(status, Success);
    assert_eq!(
        done_at,
        Some(4),
        "halted when `paused` turns false, at 30 ms"
    );
    assert_eq!(ticks, 7, "the whole run takes 60 ms");
}

#[test]
fn sequences_under_a_parallel_do_not_recheck_and_reactive_ones_do() {
    for (kind, want) in [("Sequence", 1), ("ReactiveSequence", 2)] {
        let (mut t, s) = bt(&format!(
            "Parallel:
  success_count: 2
  children:
    - {kind}: [Cond: {{id: c1}}, Sleep: {{msec: 200}}]
    - {kind}: [Cond: {{id: c2}}, Sleep: {{msec: 200}}]"
        ));
        assert_eq!(t.tick_exactly_once(), Running);
        assert_eq!(t.tick_exactly_once(), Running);
        assert_eq!(s.count("tick:c1"), want, "{kind}");
        assert_eq!(s.count("tick:c2"), want, "{kind}");
    }
}
