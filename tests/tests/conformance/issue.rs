//! Every example of the issue that asked for BehaviorTree.CPP 4.10 semantics, with
//! BehaviorTree.CPP's result.

use std::time::Duration;

use tines_engine::run::{run, RunOptions, RunOutcome};

use crate::harness::*;

/// Ticks until done, every `step`, and returns the status and the tick it came at.
fn finish(t: &mut Bt, max: usize) -> (tines_engine::Status, usize) {
    for i in 1..=max {
        let s = t.tick_once();
        if s != Running {
            return (s, i);
        }
    }
    panic!("still RUNNING after {max} ticks");
}

#[test]
fn reactive_sequence_with_a_compound_condition_lets_its_action_finish() {
    let (mut t, s) = bt("Sequence:
  - SetBlackboard: {value: 0, output_key: \"{n}\"}
  - ReactiveSequence:
      - Sequence:
          - Leaf: {id: ping}
          - Compare: {a: \"{n}\", op: less, b: 20}
      - Sleep: {msec: 3, name: work}");
    t.step = Duration::from_millis(1);
    assert_eq!(
        finish(&mut t, 50),
        (Success, 4),
        "Sleep 3 ms at 1 ms a tick"
    );
    assert_eq!(t.halted("work"), 0, "the action is never halted");
    assert_eq!(
        s.count("tick:ping"),
        4,
        "the condition is re-checked each tick"
    );
}

#[test]
fn reactive_sequence_with_an_inverted_condition_lets_its_action_finish() {
    let (mut t, _) = bt("Sequence:
  - SetBlackboard: {value: 0, output_key: \"{n}\"}
  - ReactiveSequence:
      - Inverter: {Compare: {a: \"{n}\", op: greater, b: 100}}
      - Sleep: {msec: 3, name: work}");
    t.step = Duration::from_millis(1);
    assert_eq!(finish(&mut t, 50), (Success, 4));
    assert_eq!(t.halted("work"), 0);
}

#[test]
fn reactive_fallback_with_compound_and_inverted_conditions_lets_its_action_finish() {
    for cond in [
        "Sequence:\n          - Leaf: {id: ping}\n          - Compare: {a: \"{n}\", op: greater, b: 100}",
        "Inverter: {Compare: {a: \"{n}\", op: less, b: 100}}",
    ] {
        let (mut t, _) = bt(&format!(
            "Sequence:
  - SetBlackboard: {{value: 0, output_key: \"{{n}}\"}}
  - ReactiveFallback:
      - {cond}
      - Sleep: {{msec: 3, name: work}}"
        ));
        t.step = Duration::from_millis(1);
        assert_eq!(finish(&mut t, 50), (Success, 4), "{cond}");
        assert_eq!(t.halted("work"), 0, "{cond}");
    }
}

#[test]
fn the_issues_built_in_tree_finishes_in_simulated_time_without_halts() {
    let (mut t, _) = bt("Sequence:
  - SetBlackboard: {value: 0, output_key: \"{n}\"}
  - ReactiveSequence:
      - Inverter: {Compare: {a: \"{n}\", op: greater, b: 100}}
      - Sleep: {msec: 30, name: work}");
    let opts = RunOptions {
        rate_hz: 1000.0,
        simulated_time: true,
        max_ticks: Some(200),
        ..RunOptions::default()
    };
    let report = run(&mut t.tree, &opts).unwrap();
    assert_eq!(report.outcome, RunOutcome::Finished(Success));
    assert_eq!(
        report.ticks, 31,
        "30 ms at 1 kHz, then the tick that sees it done"
    );
    assert_eq!(t.halted("work"), 0);
}

/// A guard over a looping decorator: BehaviorTree.CPP re-ticks the tree between
/// attempts, so the guard sees the counter the attempts advance.
fn guarded(decorator: &str, port: &str, body: &str) -> String {
    format!(
        "ReactiveSequence:
  - Compare: {{a: \"{{n}}\", op: less, b: 2}}
  - {decorator}:
      {port}
      child:
        {body}"
    )
}

fn start(body: &str) -> (Bt, std::sync::Arc<tines_tests::Script>) {
    let (mut t, s) = bt(body);
    t.set("n", tines_engine::Value::Int(0));
    (t, s)
}

#[test]
fn retry_under_a_guard_stops_when_the_guard_fails_between_attempts() {
    let (mut t, _) = start(&guarded(
        "RetryUntilSuccessful",
        "num_attempts: 5",
        "Sequence: [Increment: {entry: \"{n}\"}, AlwaysFailure]",
    ));
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(t.int("n"), Some(2), "two attempts, not five");
}

#[test]
fn repeat_under_a_guard_fails_when_the_guard_fails_between_cycles() {
    let (mut t, _) = start(&guarded(
        "Repeat",
        "num_cycles: 5",
        "Increment: {entry: \"{n}\"}",
    ));
    assert_eq!(t.tick_once(), Failure, "the guard fails after two cycles");
    assert_eq!(t.int("n"), Some(2));
}

#[test]
fn sequence_with_memory_under_a_guard_stops_before_its_third_child() {
    let (mut t, s) = start(
        "ReactiveSequence:
  - Compare: {a: \"{n}\", op: less, b: 2}
  - SequenceWithMemory:
      - Increment: {entry: \"{n}\"}
      - Increment: {entry: \"{n}\"}
      - Leaf: {id: third}",
    );
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(s.count("tick:third"), 0, "the third child is never ticked");
}

#[test]
fn zero_attempts_fail_and_zero_cycles_succeed_without_ticking_the_child() {
    let (mut t, s) = bt("RetryUntilSuccessful:\n  num_attempts: 0\n  child:\n    Leaf: {id: a}");
    assert_eq!(t.tick_once(), Failure);
    let (mut r, s2) = bt("Repeat:\n  num_cycles: 0\n  child:\n    Leaf: {id: a}");
    assert_eq!(r.tick_once(), Success);
    assert_eq!(s.count("tick:a") + s2.count("tick:a"), 0);
}

#[test]
fn counts_below_minus_one_are_refused_where_written() {
    for node in [
        "RetryUntilSuccessful:\n  num_attempts: -2",
        "Repeat:\n  num_cycles: -5",
    ] {
        let e = refused(&format!("{node}\n  child:\n    AlwaysSuccess: {{}}"));
        assert!(
            e.contains("tree.yaml:4:") && e.contains("-1 for no limit"),
            "{e}"
        );
    }
}

#[test]
fn timeout_of_zero_means_no_time_limit() {
    let (mut t, _) = bt("Timeout:\n  msec: 0\n  child:\n    Async: {id: a, ticks: 20}");
    for _ in 0..20 {
        assert_eq!(t.tick_once(), Running);
    }
    assert_eq!(t.tick_once(), Success);
}

#[test]
fn impossible_parallel_counts_are_refused() {
    let three = "\n  children: [AlwaysSuccess, AlwaysSuccess, AlwaysSuccess]";
    for (ports, needle) in [
        ("success_count: 4", "can never succeed"),
        ("failure_count: 4", "can never fail"),
        ("failure_count: 0", "no child at all"),
        ("success_count: -5", "no child at all"),
    ] {
        let e = refused(&format!("Parallel:\n  {ports}{three}"));
        assert!(
            e.contains(needle) && e.contains("tree.yaml:4:"),
            "{ports}: {e}"
        );
    }
}

#[test]
fn negative_times_and_unknown_statuses_are_refused() {
    for (node, needle) in [
        (
            "Timeout:\n  msec: -1\n  child: {AlwaysSuccess: {}}",
            "cannot be negative",
        ),
        (
            "Delay:\n  delay_msec: -10\n  child: {AlwaysSuccess: {}}",
            "cannot be negative",
        ),
        ("Sleep: {msec: -3}", "cannot be negative"),
        (
            "Loop:\n  queue: [1, 2]\n  if_empty: FAIL\n  child: {AlwaysSuccess: {}}",
            "SUCCESS, FAILURE or SKIPPED",
        ),
    ] {
        let e = refused(node);
        assert!(e.contains(needle), "{node}: {e}");
    }
}

#[test]
fn a_loop_over_an_entry_nothing_wrote_returns_if_empty() {
    // BehaviorTree.CPP reads a missing queue as empty. The application may write the
    // entry before ticking, so this is not a load error.
    let (mut t, s) =
        bt("LoopInt:\n  queue: \"{q}\"\n  if_empty: FAILURE\n  child:\n    Leaf: {id: a}");
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(s.count("tick:a"), 0);
}

#[test]
fn running_siblings_are_halted_in_index_order() {
    let (mut t, s) = bt("ReactiveSequence:
  - Cond: {id: guard}
  - Parallel:
      - Async: {id: first, ticks: 9}
      - Sequence: [Leaf: {id: x}, Async: {id: second, ticks: 9}]
      - Async: {id: third, ticks: 9}");
    assert_eq!(t.tick_once(), Running);
    s.take();
    s.set("guard", Failure);
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(
        s.take(),
        ev(&["tick:guard", "halt:first", "halt:second", "halt:third"])
    );
}

#[test]
fn at_key_is_the_main_trees_entry_from_any_subtree() {
    let (mut t, _) = bt("main: top
trees:
  top:
    Sequence:
      - SetBlackboard: {value: 7, output_key: \"{shared}\"}
      - SubTree: {tree: middle}
      - Compare: {a: \"{shared}\", op: equal, b: 8}
  middle:
    SubTree: {tree: inner}
  inner:
    Sequence:
      - Compare: {a: \"{@shared}\", op: equal, b: 7}
      - Increment: {entry: \"{@shared}\"}
      - Increment: {entry: \"{shared}\"}
");
    assert_eq!(
        t.tick_once(),
        Success,
        "the inner tree's plain `shared` is its own"
    );
    assert_eq!(t.int("shared"), Some(8));
    let private: Vec<_> = t
        .tree
        .blackboard()
        .entries()
        .filter(|(name, _, _)| name.ends_with(":shared"))
        .map(|(_, _, v)| v.cloned())
        .collect();
    assert_eq!(private, vec![Some(tines_engine::Value::Int(1))]);
}
