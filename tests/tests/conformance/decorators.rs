//! Decorators (BehaviorTree.CPP's gtest_decorator and gtest_loop).

use tines_engine::{Status, Value};

use crate::harness::*;

#[test]
fn timeout_halts_a_slow_action_and_fails() {
    let (mut t, s) = bt("Timeout:\n  msec: 30\n  child:\n    Async: {id: slow, ticks: 5}");
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Failure, "at 30 ms");
    assert_eq!(s.count("halt:slow"), 1);
    assert!(t.tree.running_nodes().is_empty());
}

#[test]
fn timeout_lets_a_fast_action_finish() {
    let (mut t, s) = bt("Timeout:\n  msec: 50\n  child:\n    Async: {id: fast, ticks: 2}");
    assert_eq!(t.tick_while_running(10), Success);
    assert_eq!(s.count("halt:fast"), 0);
}

/// `node` (its text up to `child:`) over `Leaf a`, ticked once while `a` fails and once
/// while it succeeds: the status and `a`'s ticks each time.
fn over_a_failing_then_a_succeeding_leaf(node: &str) -> [(Status, usize); 2] {
    let (mut t, s) = bt(&format!("{node}\n  child:\n    Leaf: {{id: a}}"));
    [Failure, Success].map(|result| {
        s.take();
        s.set("a", result);
        (t.tick_once(), s.count("tick:a"))
    })
}

#[test]
fn retry_tries_three_times_then_fails_and_a_success_stops_it() {
    assert_eq!(
        over_a_failing_then_a_succeeding_leaf("RetryUntilSuccessful:\n  num_attempts: 3"),
        [(Failure, 3), (Success, 1)]
    );
}

#[test]
fn retry_over_an_async_child_starts_the_next_attempt_in_the_same_tick() {
    // The child was RUNNING before it failed, so there is no wake-up in between.
    let (mut t, s) = bt(
        "RetryUntilSuccessful:\n  num_attempts: 2\n  child:\n    Async: {id: a, ticks: 1, result: FAILURE}",
    );
    assert_eq!(t.tick_exactly_once(), Running);
    assert_eq!(t.tick_exactly_once(), Running);
    assert!(!t.tree.wake_requested());
    assert_eq!(s.count("tick:a"), 3);
    assert_eq!(t.tick_exactly_once(), Failure);
}

#[test]
fn repeat_over_an_async_child_counts_its_successes() {
    let (mut t, s) = bt("Repeat:\n  num_cycles: 3\n  child:\n    Async: {id: a, ticks: 1}");
    assert_eq!(t.tick_while_running(20), Success);
    assert_eq!(s.count("tick:a"), 6);
    let (mut t, s) =
        bt("Repeat:\n  num_cycles: 3\n  child:\n    Async: {id: a, ticks: 1, result: FAILURE}");
    assert_eq!(t.tick_while_running(20), Failure);
    assert_eq!(s.count("tick:a"), 2, "the first failure ends it");
}

#[test]
fn repeat_fails_at_the_first_failure_and_repeats_a_success() {
    assert_eq!(
        over_a_failing_then_a_succeeding_leaf("Repeat:\n  num_cycles: 3"),
        [(Failure, 1), (Success, 3)]
    );
}

#[test]
fn repeat_forever_yields_between_cycles_and_never_hangs_a_tick() {
    let (mut t, s) = bt("Repeat:\n  num_cycles: -1\n  child:\n    Leaf: {id: a}");
    for _ in 0..5 {
        assert_eq!(t.tick_exactly_once(), Running);
        assert!(t.tree.wake_requested());
    }
    assert_eq!(s.count("tick:a"), 5);
}

#[test]
fn a_timeout_over_a_retry_of_a_failing_action_always_has_a_status() {
    // BehaviorTree.CPP's issue 57: a fast-failing child retried under a short deadline.
    let (mut t, _) = bt("Timeout:
  msec: 9
  child:
    RetryUntilSuccessful:
      num_attempts: 1000
      child: {AlwaysFailure: {}}");
    t.step = std::time::Duration::from_millis(1);
    let mut seen = Vec::new();
    for _ in 0..40 {
        seen.push(t.tick_exactly_once());
    }
    assert!(seen.contains(&Failure), "the deadline ends the retries");
    assert!(seen.contains(&Running));
}

#[test]
fn run_once_runs_its_child_once_and_then_skips() {
    let (mut t, s) = bt("Sequence:\n  - RunOnce: {Leaf: {id: a}}\n  - Leaf: {id: b}");
    for _ in 0..5 {
        assert_eq!(t.tick_while_running(5), Success);
    }
    assert_eq!(s.count("tick:a"), 1);
    assert_eq!(s.count("tick:b"), 5);
}

#[test]
fn run_once_without_skipping_repeats_its_first_result() {
    let (mut t, s) = bt("RunOnce:\n  then_skip: false\n  child:\n    Leaf: {id: a}");
    s.set("a", Failure);
    assert_eq!(t.tick_once(), Failure);
    s.set("a", Success);
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(s.count("tick:a"), 1);
}

#[test]
fn delay_waits_then_ticks_its_child() {
    let (mut t, s) = bt("Delay:\n  delay_msec: 100\n  child:\n    Leaf: {id: a}");
    let mut ticks = 0;
    while t.tick_once() == Running {
        ticks += 1;
        assert!(ticks < 50);
    }
    assert_eq!(ticks, 10, "RUNNING at 0 .. 90 ms, the child at 100 ms");
    assert_eq!(s.count("tick:a"), 1);
}

#[test]
fn force_success_and_force_failure_replace_a_finished_result_only() {
    for (deco, child, want) in [
        ("ForceFailure", "AlwaysSuccess", Failure),
        ("ForceFailure", "AlwaysFailure", Failure),
        ("ForceSuccess", "AlwaysFailure", Success),
        ("ForceSuccess", "AlwaysSuccess", Success),
        ("Inverter", "AlwaysSuccess", Failure),
        ("Inverter", "AlwaysFailure", Success),
    ] {
        let (mut t, _) = bt(&format!("{deco}: {{{child}: {{}}}}"));
        assert_eq!(t.tick_once(), want, "{deco} over {child}");
    }
    for deco in ["ForceFailure", "ForceSuccess", "Inverter"] {
        let (mut t, _) = bt(&format!("{deco}: {{Async: {{id: a, ticks: 1}}}}"));
        assert_eq!(t.tick_once(), Running, "{deco} passes RUNNING through");
    }
}

#[test]
fn an_inverter_in_a_sequence_turns_a_failing_condition_into_progress() {
    let (mut t, s) = bt("Sequence: [Inverter: {Cond: {id: c}}, Leaf: {id: a}]");
    s.set("c", Failure);
    assert_eq!(t.tick_once(), Success);
    assert_eq!(s.count("tick:a"), 1);
}

#[test]
fn keep_running_until_failure_restarts_a_succeeding_child_once_per_tick() {
    let (mut t, s) = bt("KeepRunningUntilFailure: {Leaf: {id: a}}");
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Running);
    assert_eq!(s.count("tick:a"), 2);
    s.set("a", Failure);
    assert_eq!(t.tick_once(), Failure);
}

#[test]
fn typed_loops_read_a_string_queue_one_element_per_tick() {
    for (node, queue, want) in [
        ("LoopInt", "\"1;2;3\"", vec![1.0, 2.0, 3.0]),
        ("LoopDouble", "\"1.5;2.5\"", vec![1.5, 2.5]),
        ("LoopInt", "[4, 5]", vec![4.0, 5.0]),
    ] {
        let (mut t, _) = bt(&format!(
            "{node}:\n  queue: {queue}\n  value: \"{{v}}\"\n  child:\n    Emit: {{value: \"{{v}}\", out: \"{{seen}}\"}}"
        ));
        let mut got = Vec::new();
        while t.tick_once() == Running {
            got.push(t.get("seen").and_then(|v| v.as_f64()).unwrap());
        }
        assert_eq!(got, want, "{node} {queue}");
    }
}

#[test]
fn loop_string_and_loop_bool_convert_their_elements() {
    let (mut t, _) = bt(
        "LoopString:\n  queue: \"hello;world\"\n  value: \"{w}\"\n  child:\n    AlwaysSuccess: {}",
    );
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.get("w"), Some(Value::string("hello")));
    let (mut t, _) =
        bt("LoopBool:\n  queue: \"true;false\"\n  value: \"{b}\"\n  child:\n    AlwaysSuccess: {}");
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.get("b"), Some(Value::Bool(true)));
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.get("b"), Some(Value::Bool(false)));
    assert_eq!(t.tick_once(), Success);
}

#[test]
fn an_empty_loop_returns_if_empty() {
    for (status, want) in [
        ("SUCCESS", Success),
        ("FAILURE", Failure),
        ("SKIPPED", Skipped),
    ] {
        let (mut t, s) = bt(&format!(
            "LoopInt:\n  queue: \"\"\n  if_empty: {status}\n  child:\n    Leaf: {{id: a}}"
        ));
        assert_eq!(t.tick_once(), want);
        assert_eq!(s.count("tick:a"), 0);
    }
}

#[test]
fn a_loop_stops_when_its_child_fails() {
    let (mut t, s) = bt("LoopInt:\n  queue: [1, 2, 3]\n  child:\n    Leaf: {id: a}");
    assert_eq!(t.tick_once(), Running);
    s.set("a", Failure);
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(s.count("tick:a"), 2);
}

#[test]
fn a_loop_over_an_entry_consumes_it_and_restarts_on_a_refill() {
    let (mut t, _) = bt("Sequence:
  - SetBlackboard: {value: [1, 2], output_key: \"{q}\"}
  - Loop:
      queue: \"{q}\"
      value: \"{v}\"
      child: {AlwaysSuccess: {}}");
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.tick_once(), Success);
    assert_eq!(t.int("v"), Some(2));
    // The next run starts from the SetBlackboard, which refills the queue.
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.int("v"), Some(1));
}

#[test]
fn a_typed_loop_refuses_elements_of_another_type() {
    let e = refused("LoopInt:\n  queue: \"1;two;3\"\n  child:\n    AlwaysSuccess: {}");
    assert!(
        e.contains("tree.yaml:4:14") && e.contains("element \"two\", which is not an int"),
        "{e}"
    );
}
