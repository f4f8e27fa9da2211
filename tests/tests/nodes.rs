//! Tick-level behaviour of every node type, with BehaviorTree.CPP v4's semantics.
//! The cases follow the spirit of BehaviorTree.CPP's own gtests (gtest_sequence,
//! gtest_reactive, gtest_decorator, gtest_parallel, gtest_subtree).

use tines_engine::Status::{self, Failure, Running, Success};
use tines_tests::{Script, Ticker};

fn ticker(body: &str) -> (Ticker, std::sync::Arc<Script>) {
    let s = Script::new();
    let yaml = format!("trees:\n  t:\n{}", indent(body, 4));
    (Ticker::new(&yaml, &s), s)
}

fn indent(text: &str, n: usize) -> String {
    text.lines()
        .map(|l| format!("{}{l}\n", " ".repeat(n)))
        .collect()
}

fn ev(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

// ---- Sequence family -------------------------------------------------------------

#[test]
fn sequence_ticks_in_order_and_resumes_the_running_child() {
    let (mut t, s) =
        ticker("Sequence:\n  - Cond: {id: c}\n  - Async: {id: a, ticks: 2}\n  - Leaf: {id: b}");
    assert_eq!(t.tick(), Running);
    assert_eq!(s.take(), ev(&["tick:c", "tick:a"]));
    // The condition before a RUNNING child is not re-ticked (non-reactive).
    assert_eq!(t.tick(), Running);
    assert_eq!(s.take(), ev(&["tick:a"]));
    assert_eq!(t.tick(), Success);
    assert_eq!(s.take(), ev(&["tick:a", "tick:b"]));
}

#[test]
fn sequence_fails_at_first_failure_and_restarts_from_the_first_child() {
    let (mut t, s) = ticker("Sequence:\n  - Leaf: {id: a}\n  - Leaf: {id: b}\n  - Leaf: {id: c}");
    s.set("b", Failure);
    assert_eq!(t.tick(), Failure);
    assert_eq!(s.take(), ev(&["tick:a", "tick:b"]));
    assert_eq!(t.tick(), Failure);
    assert_eq!(s.take(), ev(&["tick:a", "tick:b"]));
}

#[test]
fn sequence_with_memory_resumes_at_the_failed_child() {
    let (mut t, s) =
        ticker("SequenceWithMemory:\n  - Leaf: {id: a}\n  - Leaf: {id: b}\n  - Leaf: {id: c}");
    s.set("b", Failure);
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(s.take(), ev(&["tick:a", "tick:b"]));
    s.set("b", Success);
    assert_eq!(t.tick_once(), Success);
    assert_eq!(
        s.take(),
        ev(&["tick:b", "tick:c"]),
        "a already succeeded and is not re-ticked"
    );
    assert_eq!(
        t.tick(),
        Running,
        "a wake-up after each child that succeeds at once"
    );
    assert!(t.loaded.tree.wake_requested());
    assert_eq!(t.tick_once(), Success);
    assert_eq!(
        s.take(),
        ev(&["tick:a", "tick:b", "tick:c"]),
        "after success it starts over"
    );
}

#[test]
fn reactive_sequence_halts_the_running_child_when_a_condition_fails() {
    let (mut t, s) = ticker("ReactiveSequence:\n  - Cond: {id: c}\n  - Async: {id: a, ticks: 5}");
    assert_eq!(t.tick(), Running);
    assert_eq!(t.tick(), Running);
    assert_eq!(
        s.take(),
        ev(&["tick:c", "tick:a", "tick:c", "tick:a"]),
        "the condition is re-ticked every tick"
    );
    s.set("c", Failure);
    assert_eq!(t.tick(), Failure);
    assert_eq!(
        s.take(),
        ev(&["tick:c", "halt:a"]),
        "halted in the same tick"
    );
    assert_eq!(t.loaded.tree.halted_last(), 1);
    // A halted node starts over.
    s.set("c", Success);
    assert_eq!(t.tick(), Running);
    assert_eq!(s.take(), ev(&["tick:c", "tick:a"]));
}

#[test]
fn reactive_sequence_halts_a_later_running_child_when_an_earlier_one_starts_running() {
    // The fallback's condition fails, so its action x starts RUNNING before y.
    let (mut t, s) = ticker("ReactiveSequence:\n  - Cond: {id: c}\n  - ReactiveFallback:\n      - Cond: {id: d}\n      - Async: {id: x, ticks: 9}\n  - Async: {id: y, ticks: 9}");
    s.set("d", Success);
    assert_eq!(t.tick(), Running);
    assert_eq!(s.take(), ev(&["tick:c", "tick:d", "tick:y"]));
    s.set("d", Failure);
    assert_eq!(t.tick(), Running);
    assert_eq!(
        s.take(),
        ev(&["tick:c", "tick:d", "tick:x", "halt:y"]),
        "y is halted once x runs before it"
    );
}

// ---- Fallback family -------------------------------------------------------------

#[test]
fn fallback_stops_at_first_success_and_resumes_running_child() {
    let (mut t, s) =
        ticker("Fallback:\n  - Cond: {id: c}\n  - Async: {id: a, ticks: 1}\n  - Leaf: {id: b}");
    s.set("c", Failure);
    assert_eq!(t.tick(), Running);
    assert_eq!(s.take(), ev(&["tick:c", "tick:a"]));
    assert_eq!(t.tick(), Success);
    assert_eq!(
        s.take(),
        ev(&["tick:a"]),
        "the condition is not re-checked and b is never reached"
    );
}

#[test]
fn fallback_fails_when_all_fail() {
    let (mut t, s) = ticker("Fallback:\n  - Leaf: {id: a}\n  - Leaf: {id: b}");
    s.set("a", Failure);
    s.set("b", Failure);
    assert_eq!(t.tick(), Failure);
    assert_eq!(s.take(), ev(&["tick:a", "tick:b"]));
}

#[test]
fn reactive_fallback_halts_the_running_child_when_a_condition_succeeds() {
    let (mut t, s) =
        ticker("ReactiveFallback:\n  - Cond: {id: done}\n  - Async: {id: work, ticks: 5}");
    s.set("done", Failure);
    assert_eq!(t.tick(), Running);
    assert_eq!(t.tick(), Running);
    s.take();
    s.set("done", Success);
    assert_eq!(t.tick(), Success);
    assert_eq!(s.take(), ev(&["tick:done", "halt:work"]));
}

// ---- Parallel --------------------------------------------------------------------

#[test]
fn parallel_default_needs_all_successes() {
    let (mut t, s) =
        ticker("Parallel:\n  - Async: {id: a, ticks: 1}\n  - Async: {id: b, ticks: 2}");
    assert_eq!(t.tick(), Running);
    assert_eq!(t.tick(), Running);
    s.take();
    assert_eq!(t.tick(), Success);
    assert_eq!(
        s.take(),
        ev(&["tick:b"]),
        "a finished already and is not re-ticked"
    );
}

#[test]
fn parallel_success_count_halts_the_rest() {
    let (mut t, s) = ticker("Parallel:\n  success_count: 2\n  children:\n    - Leaf: {id: a}\n    - Async: {id: slow, ticks: 9}\n    - Async: {id: b, ticks: 1}");
    assert_eq!(t.tick(), Running);
    s.take();
    assert_eq!(t.tick(), Success);
    assert_eq!(s.take(), ev(&["tick:slow", "tick:b", "halt:slow"]));
    assert_eq!(s.count("halt:slow"), 0, "halted exactly once");
}

#[test]
fn parallel_failure_count_and_impossible_success() {
    let (mut t, s) = ticker("Parallel:\n  success_count: 1\n  failure_count: 2\n  children:\n    - Leaf: {id: a}\n    - Leaf: {id: b}\n    - Async: {id: c, ticks: 9}");
    s.set("a", Failure);
    s.set("b", Failure);
    assert_eq!(t.tick(), Failure);
    assert_eq!(
        s.take(),
        ev(&["tick:a", "tick:b"]),
        "fails at the second failure, before c is ticked"
    );
    // success_count 3 of 3 is impossible after one failure.
    let (mut t, s) = ticker("Parallel:\n  success_count: 3\n  failure_count: 3\n  children:\n    - Async: {id: x, ticks: 9}\n    - Leaf: {id: y}\n    - Async: {id: z, ticks: 9}");
    s.set("y", Failure);
    assert_eq!(t.tick(), Failure);
    assert_eq!(s.take(), ev(&["tick:x", "tick:y", "halt:x"]));
}

#[test]
fn parallel_negative_counts_are_relative_to_children() {
    let (mut t, s) = ticker("Parallel:\n  success_count: -2\n  children:\n    - Leaf: {id: a}\n    - Leaf: {id: b}\n    - Async: {id: c, ticks: 9}");
    assert_eq!(t.tick(), Success, "-2 of 3 children means 2");
    assert_eq!(s.take(), ev(&["tick:a", "tick:b"]));
}

// ---- Conditionals ----------------------------------------------------------------

#[test]
fn if_then_else_picks_a_branch_and_does_not_recheck_the_condition() {
    let (mut t, s) = ticker(
        "IfThenElse:\n  - Cond: {id: c}\n  - Async: {id: then, ticks: 1}\n  - Leaf: {id: else}",
    );
    assert_eq!(t.tick(), Running);
    assert_eq!(s.take(), ev(&["tick:c", "tick:then"]));
    s.set("c", Failure);
    assert_eq!(t.tick(), Success);
    assert_eq!(s.take(), ev(&["tick:then"]));
    assert_eq!(t.tick(), Success);
    assert_eq!(s.take(), ev(&["tick:c", "tick:else"]));
}

#[test]
fn if_then_else_without_else_fails() {
    let (mut t, s) = ticker("IfThenElse:\n  - Cond: {id: c}\n  - Leaf: {id: then}");
    s.set("c", Failure);
    assert_eq!(t.tick(), Failure);
    assert_eq!(s.take(), ev(&["tick:c"]));
}

#[test]
fn while_do_else_rechecks_and_halts_the_branch_that_no_longer_applies() {
    let (mut t, s) = ticker("WhileDoElse:\n  - Cond: {id: c}\n  - Async: {id: do, ticks: 9}\n  - Async: {id: else, ticks: 9}");
    assert_eq!(t.tick(), Running);
    s.take();
    s.set("c", Failure);
    assert_eq!(t.tick(), Running);
    assert_eq!(s.take(), ev(&["tick:c", "halt:do", "tick:else"]));
    s.set("c", Success);
    assert_eq!(t.tick(), Running);
    assert_eq!(s.take(), ev(&["tick:c", "halt:else", "tick:do"]));
}

// ---- Decorators ------------------------------------------------------------------

#[test]
fn inverter_force_success_force_failure() {
    for (body, leaf, want) in [
        ("Inverter:\n  Leaf: {id: a}", Success, Failure),
        ("Inverter:\n  Leaf: {id: a}", Failure, Success),
        ("ForceSuccess:\n  Leaf: {id: a}", Failure, Success),
        ("ForceFailure:\n  Leaf: {id: a}", Success, Failure),
        ("ForceFailure:\n  Leaf: {id: a}", Failure, Failure),
        ("Inverter:\n  Leaf: {id: a}", Running, Running),
        ("ForceSuccess:\n  Leaf: {id: a}", Running, Running),
        ("ForceFailure:\n  Leaf: {id: a}", Running, Running),
    ] {
        let (mut t, s) = ticker(body);
        s.set("a", leaf);
        assert_eq!(t.tick(), want, "{body} over {leaf}");
    }
}

#[test]
fn retry_counts_attempts_with_a_wake_up_between_them() {
    let (mut t, s) =
        ticker("RetryUntilSuccessful:\n  num_attempts: 3\n  child:\n    Leaf: {id: a}");
    s.set("a", Failure);
    // One attempt per root tick, each asking for an immediate re-tick.
    assert_eq!(t.tick(), Running);
    assert!(t.loaded.tree.wake_requested());
    assert_eq!(s.take(), ev(&["tick:a"]));
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(s.count("tick:a"), 2, "three attempts in all");
    s.take();
    // The count starts over next time.
    assert_eq!(t.tick_once(), Failure);
    assert_eq!(s.take().len(), 3);
}

#[test]
fn retry_with_async_child_keeps_running_and_then_succeeds() {
    let (mut t, s) = ticker("RetryUntilSuccessful:\n  num_attempts: 2\n  child:\n    Async: {id: a, ticks: 1, result: FAILURE}");
    assert_eq!(t.tick(), Running);
    assert_eq!(
        t.tick(),
        Running,
        "first attempt failed; second started in the same tick"
    );
    assert_eq!(t.tick(), Failure, "second attempt failed: gives up");
    assert_eq!(s.count("tick:a"), 4);
}

#[test]
fn retry_forever_takes_one_attempt_per_tick_instead_of_hanging() {
    let (mut t, s) =
        ticker("RetryUntilSuccessful:\n  num_attempts: -1\n  child:\n    Leaf: {id: a}");
    s.set("a", Failure);
    for _ in 0..5 {
        assert_eq!(t.tick(), Running);
    }
    assert_eq!(s.count("tick:a"), 5);
    s.set("a", Success);
    assert_eq!(t.tick(), Success);
}

#[test]
fn repeat_runs_the_child_num_cycles_times() {
    let (mut t, s) = ticker("Repeat:\n  num_cycles: 3\n  child:\n    Leaf: {id: a}");
    assert_eq!(t.tick_once(), Success);
    assert_eq!(s.count("tick:a"), 3);
    s.take();
    s.set("a", Failure);
    assert_eq!(t.tick(), Failure);
    assert_eq!(s.count("tick:a"), 1);
}

#[test]
fn keep_running_until_failure() {
    let (mut t, s) = ticker("KeepRunningUntilFailure:\n  Leaf: {id: a}");
    assert_eq!(t.tick(), Running);
    assert_eq!(t.tick(), Running);
    s.set("a", Failure);
    assert_eq!(t.tick(), Failure);
    assert_eq!(s.count("tick:a"), 3);
}

#[test]
fn timeout_halts_a_slow_child_once_and_fails() {
    // Ticks are 50 ms apart; the child would need 10 ticks.
    let (mut t, s) = ticker("Timeout:\n  msec: 120\n  child:\n    Async: {id: slow, ticks: 10}");
    assert_eq!(t.tick(), Running); // t = 0
    assert_eq!(t.tick(), Running); // 50
    assert_eq!(t.tick(), Running); // 100
    assert_eq!(t.tick(), Failure); // 150 ≥ 120
    assert_eq!(s.count("halt:slow"), 1);
    assert_eq!(
        s.count("tick:slow"),
        3,
        "not ticked on the tick it timed out"
    );
}

#[test]
fn timeout_passes_through_a_fast_child() {
    let (mut t, _s) = ticker("Timeout:\n  msec: 500\n  child:\n    Async: {id: a, ticks: 2}");
    assert_eq!(t.tick(), Running);
    assert_eq!(t.tick(), Running);
    assert_eq!(t.tick(), Success);
}

#[test]
fn delay_waits_before_ticking_the_child() {
    let (mut t, s) = ticker("Delay:\n  delay_msec: 100\n  child:\n    Leaf: {id: a}");
    assert_eq!(t.tick(), Running); // 0
    assert_eq!(t.tick(), Running); // 50
    assert!(s.take().is_empty());
    assert_eq!(t.tick(), Success); // 100
    assert_eq!(s.take(), ev(&["tick:a"]));
}

#[test]
fn run_once_skips_after_the_first_completion() {
    let (mut t, s) = ticker("RunOnce:\n  Leaf: {id: a}");
    s.set("a", Failure);
    assert_eq!(t.tick(), Failure);
    assert_eq!(t.tick(), Status::Skipped, "then_skip defaults to true");
    assert_eq!(s.count("tick:a"), 1);
    let (mut t, s) = ticker("RunOnce:\n  then_skip: false\n  child:\n    Leaf: {id: a}");
    s.set("a", Failure);
    assert_eq!(t.tick(), Failure);
    assert_eq!(t.tick(), Failure, "the first result is kept");
    assert_eq!(s.count("tick:a"), 1);
}

#[test]
fn loop_pops_each_element_into_the_output_port() {
    let s = Script::new();
    let yaml = "trees:\n  t:\n    Sequence:\n      - SetBlackboard: {value: [3, 1, 2], output_key: \"{q}\"}\n      - Loop:\n          queue: \"{q}\"\n          value: \"{x}\"\n          child:\n            Sequence:\n              - Log: {message: item, value: \"{x}\"}\n              - Leaf: {id: body}\n";
    let mut t = Ticker::new(yaml, &s);
    let mut seen = vec![];
    for _ in 0..3 {
        assert_eq!(t.tick(), Running);
        seen.push(
            t.loaded
                .tree
                .blackboard()
                .get_by_name("x")
                .cloned()
                .unwrap()
                .as_int()
                .unwrap(),
        );
    }
    assert_eq!(seen, vec![3, 1, 2]);
    assert_eq!(t.tick(), Success, "queue empty: if_empty = SUCCESS");
    assert_eq!(s.count("tick:body"), 3);
    let q = t
        .loaded
        .tree
        .blackboard()
        .get_by_name("q")
        .unwrap()
        .as_list()
        .unwrap()
        .len();
    assert_eq!(q, 0, "the blackboard queue was consumed");
}

#[test]
fn loop_stops_on_child_failure_and_honours_if_empty() {
    let (mut t, s) = ticker("Loop:\n  queue: [a, b]\n  value: \"{x}\"\n  if_empty: FAILURE\n  child:\n    Leaf: {id: body}");
    assert_eq!(t.tick(), Running);
    assert_eq!(t.tick(), Running);
    assert_eq!(t.tick(), Failure, "empty with if_empty FAILURE");
    assert_eq!(s.count("tick:body"), 2);
    let (mut t, s) =
        ticker("Loop:\n  queue: [a, b]\n  value: \"{x}\"\n  child:\n    Leaf: {id: body}");
    s.set("body", Failure);
    assert_eq!(t.tick(), Failure);
}

// ---- Leaves ------------------------------------------------------------------------

#[test]
fn always_success_and_failure() {
    let (mut t, _) = ticker("AlwaysSuccess: {}");
    assert_eq!(t.tick(), Success);
    let (mut t, _) = ticker("AlwaysFailure: {}");
    assert_eq!(t.tick(), Failure);
}

#[test]
fn sleep_follows_the_engine_clock() {
    let (mut t, _) = ticker("Sleep: {msec: 100}");
    assert_eq!(t.tick(), Running); // 0
    assert_eq!(t.tick(), Running); // 50
    assert_eq!(t.tick(), Success); // 100
}

#[test]
fn compare_numbers_and_strings() {
    let cases: &[(&str, Status)] = &[
        ("{a: 2, op: greater, b: 1}", Success),
        ("{a: 2, op: less, b: 1}", Failure),
        ("{a: 2, op: equal, b: 2.0}", Success),
        ("{a: 1.5, op: greater_equal, b: 1}", Success),
        ("{a: apple, op: less, b: banana}", Success),
        ("{a: apple, op: equal, b: apple}", Success),
        ("{a: apple, op: not_equal, b: apple}", Failure),
        ("{a: apple, op: equal, b: 3}", Failure),
    ];
    for (ports, want) in cases {
        let (mut t, _) = ticker(&format!("Compare: {ports}"));
        assert_eq!(t.tick(), *want, "Compare {ports}");
    }
}

#[test]
fn set_blackboard_and_compare_entries() {
    let (mut t, _) = ticker("Sequence:\n  - SetBlackboard: {value: 7, output_key: \"{n}\"}\n  - SetBlackboard: {value: \"{n}\", output_key: \"{m}\"}\n  - Compare: {a: \"{m}\", op: equal, b: 7}");
    assert_eq!(t.tick(), Success);
    assert_eq!(
        t.loaded
            .tree
            .blackboard()
            .get_by_name("m")
            .unwrap()
            .as_int(),
        Some(7)
    );
}

// ---- SubTree -----------------------------------------------------------------------

#[test]
fn subtree_remaps_ports_and_keeps_its_own_scope() {
    let s = Script::new();
    let yaml = r#"
main: top
trees:
  top:
    Sequence:
      - SetBlackboard: {value: 2.5, output_key: "{speed}"}
      - SubTree: {tree: inner, input: "{speed}", result: "{answer}"}
      - SubTree: {tree: inner, input: 4.0, result: "{other}"}
  inner:
    Sequence:
      - Emit: {value: "{input}", out: "{result}"}
      - Emit: {value: 1.0, out: "{private}"}
"#;
    let mut t = Ticker::new(yaml, &s);
    assert_eq!(t.tick(), Success);
    let bb = t.loaded.tree.blackboard();
    assert_eq!(bb.get_by_name("answer").unwrap().as_f64(), Some(2.5));
    assert_eq!(bb.get_by_name("other").unwrap().as_f64(), Some(4.0));
    assert!(
        bb.get_by_name("private").is_none(),
        "a subtree's own entries do not leak into the parent"
    );
    assert!(bb
        .entries()
        .any(|(name, _, v)| name.ends_with(":private") && v.is_some()));
}

#[test]
fn subtree_autoremap_shares_same_named_entries() {
    let s = Script::new();
    let yaml = "main: top\ntrees:\n  top:\n    Sequence:\n      - SubTree: {tree: inner, _autoremap: true}\n      - Compare: {a: \"{shared}\", op: equal, b: 1.0}\n  inner:\n    Emit: {value: 1.0, out: \"{shared}\"}\n";
    let mut t = Ticker::new(yaml, &s);
    assert_eq!(t.tick(), Success);
}

// ---- Halting -----------------------------------------------------------------------

#[test]
fn halting_is_deepest_first_and_exactly_once() {
    // A Timeout over a Parallel of two sequences with RUNNING leaves.
    let (mut t, s) = ticker(
        "Timeout:\n  msec: 60\n  child:\n    Parallel:\n      - Sequence:\n          - Leaf: {id: a}\n          - Async: {id: deep1, ticks: 9}\n      - ReactiveSequence:\n          - Cond: {id: c}\n          - Async: {id: deep2, ticks: 9}",
    );
    assert_eq!(t.tick(), Running);
    assert_eq!(t.tick(), Running);
    s.take();
    assert_eq!(t.tick(), Failure);
    let log = s.take();
    assert_eq!(
        log,
        ev(&["halt:deep1", "halt:deep2"]),
        "siblings in index order, each once"
    );
    let halted: Vec<_> = t
        .loaded
        .tree
        .node_stats()
        .filter(|(_, _, st)| st.halted > 0)
        .map(|(p, _, st)| (p.to_string(), st.halted))
        .collect();
    // Each RUNNING node (two leaves, the Sequence, the ReactiveSequence, the Parallel) is
    // halted once.
    assert!(halted.iter().all(|(_, n)| *n == 1), "{halted:?}");
    assert_eq!(halted.len(), 5, "{halted:?}");
    assert!(t.loaded.tree.running_nodes().is_empty());
}

#[test]
fn halting_the_whole_tree_stops_running_nodes() {
    let (mut t, s) = ticker("Sequence:\n  - Leaf: {id: a}\n  - Async: {id: long, ticks: 100}");
    assert_eq!(t.tick(), Running);
    // `long` and the Sequence waiting on it.
    assert_eq!(t.loaded.tree.running_nodes().len(), 2);
    assert_eq!(t.loaded.tree.halt(), 2);
    assert_eq!(s.count("halt:long"), 1);
    assert_eq!(t.loaded.tree.halt(), 0, "nothing left to halt");
    // After a halt the tree starts over from the beginning.
    s.take();
    assert_eq!(t.tick(), Running);
    assert_eq!(s.take(), ev(&["tick:a", "tick:long"]));
}

#[test]
fn a_halted_node_that_restarts_in_the_same_tick_is_halted_first() {
    // Retry over a reactive sequence whose condition fails once: the running action is
    // halted, then started again by the next attempt within the same tick.
    let (mut t, s) = ticker("RetryUntilSuccessful:\n  num_attempts: 2\n  child:\n    ReactiveSequence:\n      - Cond: {id: c}\n      - Async: {id: act, ticks: 5}");
    assert_eq!(t.tick(), Running);
    s.take();
    s.set("c", Failure);
    assert_eq!(t.tick(), Failure);
    assert_eq!(s.take(), ev(&["tick:c", "halt:act", "tick:c"]));
}
