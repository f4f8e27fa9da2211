//! Wake-ups in the run loop (BehaviorTree.CPP's gtest_wakeup, and `tickWhileRunning`'s
//! immediate re-tick after a wake-up signal), in real and simulated time.

use std::time::Duration;

use tines_engine::run::{run, RunOptions, RunOutcome, MAX_WAKEUPS_PER_PERIOD};

use crate::harness::*;

fn opts(rate_hz: f64, simulated_time: bool, max_ticks: Option<u64>) -> RunOptions {
    RunOptions {
        rate_hz,
        simulated_time,
        max_ticks,
        ..RunOptions::default()
    }
}

#[test]
fn a_wake_up_is_served_at_once_in_real_time() {
    // At 2 Hz, three cycles one period apart would take a second; with wake-ups they all
    // happen at the first deadline.
    let (mut t, s) = bt("Repeat:\n  num_cycles: 3\n  child:\n    Leaf: {id: a}");
    let report = run(&mut t.tree, &opts(2.0, false, None)).unwrap();
    assert_eq!(report.outcome, RunOutcome::Finished(Success));
    assert_eq!(report.ticks, 3);
    assert_eq!(s.count("tick:a"), 3);
    assert!(
        report.wall < Duration::from_millis(400),
        "{:?}",
        report.wall
    );
}

#[test]
fn wake_ups_share_the_simulated_clock_of_their_period() {
    let (mut t, _) = bt("Repeat:\n  num_cycles: 3\n  child:\n    Leaf: {id: a}");
    let report = run(&mut t.tree, &opts(10.0, true, None)).unwrap();
    assert_eq!(report.outcome, RunOutcome::Finished(Success));
    assert_eq!(
        report.clock,
        Duration::ZERO,
        "all three at the first tick's time"
    );
}

#[test]
fn a_tree_that_wakes_itself_forever_still_sees_time_pass() {
    // Without the bound, simulated time would stand still and the Timeout never fire.
    let (mut t, _) = bt("Timeout:
  msec: 20
  child:
    Repeat:
      num_cycles: -1
      child: {AlwaysSuccess: {}}");
    let report = run(&mut t.tree, &opts(1000.0, true, None)).unwrap();
    assert_eq!(report.outcome, RunOutcome::Finished(Failure));
    assert_eq!(report.clock, Duration::from_millis(20));
    assert_eq!(report.ticks, 20 * (MAX_WAKEUPS_PER_PERIOD as u64 + 1) + 1);
}

#[test]
fn wake_up_ticks_count_toward_the_tick_limit() {
    let (mut t, s) = bt("Repeat:\n  num_cycles: -1\n  child:\n    Leaf: {id: a}");
    let report = run(&mut t.tree, &opts(20.0, false, Some(50))).unwrap();
    assert!(matches!(report.outcome, RunOutcome::TickLimit { .. }));
    assert_eq!(report.ticks, 50);
    assert_eq!(s.count("tick:a"), 50);
    assert!(
        report.wall < Duration::from_millis(400),
        "{:?}",
        report.wall
    );
}

#[test]
fn a_root_that_skips_finishes_the_run_with_skipped() {
    let (mut t, _) = bt("Sequence: [AlwaysSuccess: {_skipIf: \"true\"}]");
    let report = run(&mut t.tree, &opts(20.0, true, Some(5))).unwrap();
    assert_eq!(report.outcome, RunOutcome::Finished(Skipped));
    assert_eq!(report.ticks, 1);
}

#[test]
fn an_int_port_reads_a_registered_enum_by_name() {
    let (mut t, s) = bt("Repeat:\n  num_cycles: GREEN\n  child:\n    Leaf: {id: a}");
    assert_eq!(t.tick_while_running(5), Success);
    assert_eq!(s.count("tick:a"), 2, "GREEN is 2");
    let e = refused("Repeat:\n  num_cycles: PURPLE\n  child:\n    Leaf: {id: a}");
    assert!(
        e.contains("tree.yaml:4:19") && e.contains("not a registered enum"),
        "{e}"
    );
}
