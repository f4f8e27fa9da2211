//! The HapticVis tree, unchanged, clearing a simulated plate through ROS 2: the simulated
//! world runs in this test's process as a ROS 2 cell (tines_ros2::sim_bridge: wrench,
//! pose, two RGB-D cameras, setpoint and twist tracking, operator services), and `tines
//! run` consumes it through config/ros2.yaml, as it would a real cell. The direct
//! simulated run on the same plate and seed is run beside it and both results printed.

use std::process::Command;
use std::time::{Duration, Instant};

mod common;
use common::plugin_dir;

#[path = "../../../plugins/ros2/tests/common/mod.rs"]
mod ros2_peers;

use tines_ros2::sim_bridge::{SimBridge, SimBridgeOptions};

fn summary(stdout: &str) -> Option<String> {
    stdout
        .lines()
        .find(|l| l.contains("items acquired / total attempts"))
        .map(|l| l.trim().to_string())
}

/// Real time on a possibly loaded machine: the simulated cell (a debug build) may fall
/// behind real time in contact and renders, so the run widens the staleness limits and
/// stamps F/T samples on arrival (see below); the outcome need not equal the direct run's
/// (timing differs), but the plate must be cleared with at least one judged attempt.
#[test]
fn hapticvis_clears_a_simulated_plate_through_ros2() {
    let root = ros2_peers::repo_root();
    let (seed, items) = (3u64, 1usize);
    let plate = "config/plates/plate1.yaml";
    // The direct run, in simulated time.
    let direct = Command::new(env!("CARGO_BIN_EXE_tines"))
        .current_dir(&root)
        .env("NO_COLOR", "1")
        .args([
            "run",
            "trees/hapticvis.yaml",
            "--config",
            "config/sim.yaml",
            "--simulated-time",
        ])
        .args([
            "--plate",
            plate,
            "--seed",
            &seed.to_string(),
            "--items",
            &items.to_string(),
        ])
        .arg("--plugin-path")
        .arg(plugin_dir())
        .output()
        .unwrap();
    let direct_out = String::from_utf8_lossy(&direct.stdout);
    assert!(
        direct.status.success(),
        "direct run: {}\n{direct_out}",
        String::from_utf8_lossy(&direct.stderr)
    );

    // Through ROS 2, in real time.
    let d = ros2_peers::domain(8);
    let bridge = SimBridge::spawn(SimBridgeOptions {
        foods: root.join("config/foods.yaml"),
        plate: root.join(plate),
        seed,
        items: Some(items),
        domain_id: d,
        camera_hz: 10.0,
    });
    assert!(
        bridge.wait_ready(Duration::from_secs(60)),
        "the sim bridge did not start"
    );
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_tines"));
    cmd.current_dir(&root)
        .env("NO_COLOR", "1")
        .args([
            "run",
            "trees/hapticvis.yaml",
            "--config",
            "config/ros2.yaml",
        ])
        .arg("--plugin-path")
        .arg(plugin_dir());
    for s in ["ft", "robot", "overhead_camera", "wrist_camera", "operator"] {
        cmd.arg("--set")
            .arg(format!("services.{s}.config.link.domain_id={d}"));
    }
    // This machine may be loaded many times over (CI, other jobs): real-time streams stall
    // for hundreds of ms there, which a robot's safety settings rightly treat as stale. The
    // test widens them (a cell keeps config/ros2.yaml's 100 ms).
    for set in [
        "services.ft.config.stale_after_s=2.0",
        "services.ft.config.stamps=arrival",
        "services.robot.config.wrench_stale_after_s=2.0",
        "services.robot.config.pose_stale_after_s=2.0",
        "services.overhead_camera.config.stale_after_s=2.0",
        "services.wrist_camera.config.stale_after_s=2.0",
        "services.overhead_camera.config.capture_timeout_s=10.0",
        "services.wrist_camera.config.capture_timeout_s=10.0",
    ] {
        cmd.arg("--set").arg(set);
    }
    let t0 = Instant::now();
    let ros = cmd.output().unwrap();
    let wall = t0.elapsed();
    let report = bridge.stop().unwrap();
    let ros_err = String::from_utf8_lossy(&ros.stderr);
    eprintln!(
        "direct (simulated time): {}\nROS 2 (real time, {:.0} s wall): items acquired / total attempts: {}/{}, items left {}, {:.1} s simulated",
        summary(&direct_out).unwrap_or_default(),
        wall.as_secs_f64(),
        report.summary.0,
        report.summary.1,
        report.items_left,
        report.sim_seconds
    );
    for l in ros_err.lines().filter(|l| {
        l.contains("outcome")
            || l.contains("WARN")
            || l.contains("operator")
            || l.contains("SUCCESS")
    }) {
        eprintln!("  ros2 run: {l}");
    }
    assert!(ros.status.success(), "ROS 2 run failed:\n{ros_err}");
    assert_eq!(report.items_left, 0, "the plate is not clear:\n{ros_err}");
    assert!(report.summary.1 >= 1, "no attempt was judged");
    assert!(wall < Duration::from_secs(600));
}
