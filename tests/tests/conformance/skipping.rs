//! SKIPPED and the engine's side of the pre/post-condition ports (BehaviorTree.CPP's
//! gtest_skipping, gtest_preconditions, gtest_postconditions), with the stand-in
//! scripting of `harness.rs`.

use tines_engine::Value;

use crate::harness::*;

#[test]
fn a_skipped_child_is_stepped_over_and_the_rest_runs() {
    // _failureIf is checked before _successIf and _skipIf.
    let (mut t, s) = bt("Sequence:
  - SetBlackboard: {value: 1, output_key: A}
  - Leaf: {id: a, _successIf: \"A == 2\", _failureIf: \"A != 1\", _skipIf: \"A == 1\"}
  - Leaf: {id: b}");
    assert_eq!(t.tick_while_running(5), Success);
    assert_eq!((s.count("tick:a"), s.count("tick:b")), (0, 1));
}

#[test]
fn a_sequence_whose_children_are_all_skipped_is_skipped() {
    let (mut t, s) = bt("Sequence:
  - Leaf: {id: a, _skipIf: \"A == 1\"}
  - Leaf: {id: b, _skipIf: \"A < 2\"}
  - Leaf: {id: c, _skipIf: \"A > 0\"}");
    t.set("A", Value::Int(1));
    assert_eq!(t.tick_while_running(5), Skipped);
    assert_eq!(s.take().len(), 0);
    assert!(
        t.tree.running_nodes().is_empty(),
        "a skipped node stays idle"
    );
}

#[test]
fn a_skipped_subtree_is_not_entered() {
    let (mut t, s) = bt("main: main
trees:
  main:
    Sequence:
      - Leaf: {id: a}
      - SetBlackboard: {value: true, output_key: data}
      - SubTree: {tree: sub, _skipIf: data}
  sub:
    Leaf: {id: b}
");
    assert_eq!(t.tick_while_running(5), Success);
    assert_eq!((s.count("tick:a"), s.count("tick:b")), (1, 0));
}

#[test]
fn a_reactive_sequence_with_its_only_child_skipped_is_skipped() {
    let (mut t, _) = bt("ReactiveSequence: [AlwaysSuccess: {_skipIf: flag}]");
    t.set("flag", Value::Bool(true));
    assert_eq!(t.tick_while_running(5), Skipped);
}

#[test]
fn a_reactive_sequence_skips_a_guarded_child_every_tick() {
    for (value, want_a) in [(50, true), (10, false)] {
        let (mut t, s) = bt(&format!(
            "ReactiveSequence:
  - SetBlackboard: {{value: {value}, output_key: v}}
  - Leaf: {{id: a, _skipIf: \"v < 25\"}}
  - Async: {{id: act, ticks: 2}}"
        ));
        let mut ticks = 0;
        for _ in 0..3 {
            loop {
                ticks += 1;
                let st = t.tick_once();
                if st != Running {
                    assert_eq!(st, Success);
                    break;
                }
            }
        }
        let want = if want_a { ticks } else { 0 };
        assert_eq!(s.count("tick:a"), want, "v = {value}");
    }
}

#[test]
fn while_false_skips_before_the_first_tick() {
    for (doit, want) in [(true, 1), (false, 0)] {
        let (mut t, s) = bt(&format!(
            "Sequence:
  - SetBlackboard: {{value: {doit}, output_key: doit}}
  - Sequence: [Leaf: {{id: a, _while: doit}}]"
        ));
        assert_eq!(t.tick_while_running(5), Success, "doit {doit}");
        assert_eq!(s.count("tick:a"), want);
    }
}

#[test]
fn success_if_and_failure_if_replace_the_tick() {
    let (mut t, s) = bt("Sequence:
  - SetBlackboard: {value: 1, output_key: A}
  - Leaf: {id: a, _successIf: \"A == 1\"}
  - Leaf: {id: b, _successIf: \"A == 2\"}
  - Fallback:
      - Leaf: {id: c, _failureIf: \"A == 1\"}
      - Leaf: {id: d, _failureIf: \"A != 1\"}");
    assert_eq!(t.tick_while_running(5), Success);
    let counts: Vec<_> = ["a", "b", "c", "d"]
        .iter()
        .map(|id| s.count(&format!("tick:{id}")))
        .collect();
    assert_eq!(counts, vec![0, 1, 0, 1]);
}

#[test]
fn on_success_scripts_pass_the_turn_from_child_to_child() {
    let (mut t, s) = bt("Sequence:
  - Leaf: {id: a, _skipIf: \"A != 1\"}
  - Leaf: {id: b, _skipIf: \"A != 2\", _onSuccess: \"A = 1\"}
  - Leaf: {id: c, _skipIf: \"A != 3\", _onSuccess: \"A = 2\"}");
    t.set("A", Value::Int(3));
    let mut seen = Vec::new();
    for _ in 0..3 {
        t.tick_once();
        seen.push(s.take());
    }
    assert_eq!(
        seen,
        vec![ev(&["tick:c"]), ev(&["tick:b"]), ev(&["tick:a"])]
    );
}

#[test]
fn a_skipped_action_is_never_started() {
    let (mut t, s) = bt("Sequence:
  - SetBlackboard: {value: 1, output_key: A}
  - Async: {id: slow, ticks: 9, _skipIf: \"A == 1\"}");
    assert_eq!(t.tick_while_running(5), Success);
    assert_eq!(s.count("tick:slow"), 0);
}

#[test]
fn skip_if_is_not_checked_while_the_node_runs() {
    let (mut t, _) =
        bt("KeepRunningUntilFailure:\n  _skipIf: \"check == true\"\n  child: {AlwaysSuccess: {}}");
    t.set("check", Value::Bool(false));
    assert_eq!(t.tick_once(), Running);
    t.set("check", Value::Bool(true));
    assert_eq!(t.tick_once(), Running);

    let (mut t, _) = bt("Async: {id: a, ticks: 9, _skipIf: \"check == false\"}");
    t.set("check", Value::Bool(false));
    assert_eq!(t.tick_once(), Skipped);
    t.set("check", Value::Bool(true));
    assert_eq!(t.tick_once(), Running);
    t.set("check", Value::Bool(false));
    assert_eq!(
        t.tick_once(),
        Running,
        "RUNNING, so _skipIf is not looked at"
    );
}

#[test]
fn a_precondition_on_a_subtree_reads_its_remapped_entry() {
    let (mut t, s) = bt("main: main
trees:
  main:
    Sequence:
      - SetBlackboard: {value: true, output_key: param}
      - SetBlackboard: {value: true, output_key: value}
      - SubTree: {tree: sub1, param: \"{param}\"}
      - SubTree: {tree: sub1, param: \"{value}\"}
      - SubTree: {tree: sub1, param: true}
      - SubTree: {tree: sub1, param: false}
      - Leaf: {id: a}
  sub1:
    Sequence:
      - SubTree: {tree: sub2, _skipIf: \"param != true\"}
  sub2:
    Leaf: {id: b}
");
    assert_eq!(t.tick_while_running(5), Success);
    assert_eq!((s.count("tick:a"), s.count("tick:b")), (1, 3));
}

#[test]
fn while_turning_false_halts_a_running_node_and_runs_on_halted() {
    let (mut t, s) =
        bt("Sequence:\n  - Async: {id: run, ticks: 99, _while: \"A == 1\", _onHalted: \"B = 69\"}");
    t.set("A", Value::Int(1));
    t.set("B", Value::Int(0));
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.int("B"), Some(0));
    t.set("A", Value::Int(0));
    assert_eq!(t.tick_once(), Skipped);
    assert_eq!(t.int("B"), Some(69));
    assert_eq!(s.count("halt:run"), 1);
}

#[test]
fn a_sequence_of_one_skippable_child_follows_it_tick_by_tick() {
    let (mut t, _) = bt("Sequence: [AlwaysSuccess: {_skipIf: skip}]");
    for (skip, want) in [
        (true, Skipped),
        (false, Success),
        (true, Skipped),
        (false, Success),
    ] {
        t.set("skip", Value::Bool(skip));
        assert_eq!(t.tick_while_running(5), want, "skip {skip}");
    }
}

#[test]
fn post_conditions_run_after_the_node_finishes() {
    let (mut t, _) = bt("Sequence:
  - SetBlackboard: {value: 0, output_key: x}
  - SetBlackboard: {value: 0, output_key: y}
  - SetBlackboard: {value: 0, output_key: z}
  - Fallback:
      - Leaf: {id: ok, _onSuccess: \"x = 1\", _onFailure: \"y = 1\", _post: \"z = 1\"}
  - ForceSuccess:
      AlwaysFailure: {_onSuccess: \"x = 2\", _onFailure: \"y = 2\", _post: \"z = 2\"}");
    assert_eq!(t.tick_while_running(5), Success);
    assert_eq!(
        (t.int("x"), t.int("y"), t.int("z")),
        (Some(1), Some(2), Some(2))
    );
}

#[test]
fn post_conditions_do_not_run_while_a_node_runs_or_when_it_is_skipped() {
    let (mut t, _) = bt("Sequence:
  - SetBlackboard: {value: 0, output_key: z}
  - AlwaysSuccess: {_skipIf: \"true\", _post: \"z = 5\"}
  - Async: {id: a, ticks: 1, _post: \"z = 7\"}");
    assert_eq!(t.tick_once(), Running);
    assert_eq!(t.int("z"), Some(0));
    assert_eq!(t.tick_once(), Success);
    assert_eq!(t.int("z"), Some(7));
}

#[test]
fn skipped_passes_through_decorators_as_in_behaviortree_cpp() {
    for (deco, want) in [
        ("Inverter", Skipped),
        ("ForceSuccess", Skipped),
        ("ForceFailure", Skipped),
        ("RetryUntilSuccessful:\n  num_attempts: 3\n  child", Skipped),
        ("Repeat:\n  num_cycles: 3\n  child", Skipped),
        ("Timeout:\n  msec: 100\n  child", Skipped),
        ("KeepRunningUntilFailure", Running),
    ] {
        let body = if deco.contains('\n') {
            format!("{deco}:\n    AlwaysSuccess: {{_skipIf: \"true\"}}")
        } else {
            format!("{deco}:\n  AlwaysSuccess: {{_skipIf: \"true\"}}")
        };
        let (mut t, _) = bt(&body);
        assert_eq!(t.tick_once(), want, "{deco}");
    }
}

#[test]
fn a_skipped_branch_of_if_then_else_skips_it() {
    let (mut t, _) =
        bt("IfThenElse: [AlwaysSuccess, AlwaysSuccess: {_skipIf: \"true\"}, AlwaysFailure]");
    assert_eq!(t.tick_once(), Skipped);
}

#[test]
fn a_fallback_steps_over_skipped_children_too() {
    let (mut t, s) = bt("Fallback:
  - AlwaysSuccess: {_skipIf: \"true\"}
  - Leaf: {id: a}");
    s.set("a", Failure);
    assert_eq!(t.tick_once(), Failure);
    let (mut t, _) =
        bt("Fallback: [AlwaysSuccess: {_skipIf: \"true\"}, AlwaysFailure: {_skipIf: \"true\"}]");
    assert_eq!(t.tick_once(), Skipped);
}

#[test]
fn the_builtin_registry_compiles_condition_ports_with_the_script_language() {
    // The harness installs a stand-in; the engine's own registry has BT.CPP's language.
    let reg = tines_engine::Registry::with_builtins();
    let p = tines_tests::write_files(
        "realscript",
        &[(
            "tree.yaml",
            b"trees:\n  t:\n    AlwaysSuccess: {_skipIf: \"x +\"}\n",
        )],
    );
    let e = tines_engine::TreeSource::read(&p)
        .compile(&reg)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("tree.yaml:3:34") && e.contains("expected a value"),
        "{e}"
    );
}

#[test]
fn a_failure_if_short_cut_still_runs_on_failure() {
    let (mut t, _) = bt("Sequence:
  - SetBlackboard: {value: 1, output_key: A}
  - SetBlackboard: {value: 1, output_key: B}
  - SetBlackboard: {value: 1, output_key: C}
  - SetBlackboard: {value: 1, output_key: D}
  - AlwaysSuccess: {_onSuccess: \"B = 42\"}
  - ForceSuccess:
      AlwaysSuccess: {_failureIf: \"A != 0\", _onFailure: \"C = 42\"}
  - ForceSuccess:
      AlwaysFailure: {_onFailure: \"D = 42\"}");
    assert_eq!(t.tick_while_running(5), Success);
    assert_eq!(
        (t.int("B"), t.int("C"), t.int("D")),
        (Some(42), Some(42), Some(42))
    );
}

#[test]
fn a_precondition_over_a_while_guarded_action_is_not_rechecked_while_it_runs() {
    let (mut t, _) = bt("Sequence:
  - SetBlackboard: {value: 0, output_key: A}
  - SetBlackboard: {value: 0, output_key: B}
  - Precondition:
      if: \"A == 0\"
      else: FAILURE
      child:
        KeepRunningUntilFailure:
          _while: \"B == 0\"
          child: {AlwaysSuccess: {}}");
    assert_eq!(t.tick_once(), Running);
    t.set("A", Value::Int(1));
    assert_eq!(
        t.tick_once(),
        Running,
        "the precondition is not looked at again"
    );
    t.set("B", Value::Int(1));
    assert_eq!(
        t.tick_once(),
        Success,
        "the skipped child ends the sequence"
    );
}

#[test]
fn post_conditions_run_after_every_failed_attempt() {
    let (mut t, _) = bt("Sequence:
  - SetBlackboard: {value: 0, output_key: x}
  - SetBlackboard: {value: 0, output_key: y}
  - RetryUntilSuccessful:
      num_attempts: 5
      child:
        AlwaysFailure: {_onFailure: \"x += 1\", _post: \"y += 1\"}");
    assert_eq!(t.tick_while_running(10), Failure);
    assert_eq!((t.int("x"), t.int("y")), (Some(5), Some(5)));
}

#[test]
fn a_halted_node_runs_on_halted_and_not_post() {
    let (mut t, _) = bt("Sequence:
  - SetBlackboard: {value: start, output_key: test}
  - Parallel:
      failure_count: 1
      success_count: -1
      children:
        - Sleep: {msec: 1000, _onHalted: \"test = 'halted'\", _post: \"test = 'post'\"}
        - AlwaysFailure");
    assert_eq!(t.tick_while_running(10), Failure);
    assert_eq!(t.get("test"), Some(Value::string("halted")));
}
