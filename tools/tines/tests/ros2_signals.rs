//! Interrupting a run on a ROS 2 arm (the ros2 plugin, config/ros2.yaml) with SIGINT or
//! SIGTERM leaves the arm stopped: a real rclpy arm node (plugins/ros2/tests/peers) sees a
//! zero twist and a hold at its pose, and stays where it is. Meanwhile the run's node
//! statuses reach a ROS 2 subscriber through `tines_ros2::status` (status out).

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::plugin_dir;

#[path = "../../../plugins/ros2/tests/common/mod.rs"]
mod ros2_peers;
use ros2_peers::{domain, python, Peer};

#[test]
fn sigint_and_sigterm_leave_the_ros2_arm_stopped() {
    let Some(py) = python() else { return };
    let d = domain(9);
    let root = ros2_peers::repo_root();
    let dir = tines_scratch::fresh("ros2-signals");
    // A slow move across the workspace: 0.3 m at 2 cm/s, guarded (the default 20 N).
    let tree = dir.join("slow.yaml");
    std::fs::write(
        &tree,
        "plugins: [skills]\nmain: go\ntrees:\n  go:\n    MoveTo: { pose: [0.7, 0.0, 0.3, 0, 0, 0, 1], height: 0.0, speed: 0.02, timeout: 60 }\n",
    )
    .unwrap();
    let mut arm = Peer::spawn(
        &py,
        d,
        &["arm", "--speed", "0.5", "--start", "0.4", "0.0", "0.3"],
    );
    let wrench = Peer::spawn(&py, d, &["wrench", "--rate", "500"]);
    let mut echo = Peer::spawn(&py, d, &["echo", "/tines/status", "std_msgs/String"]);
    for (sig, code) in [("INT", 130), ("TERM", 143)] {
        let trace = dir.join(format!("trace-{sig}.jsonl"));
        let _ = std::fs::remove_file(&trace);
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_tines"));
        cmd.current_dir(&root)
            .env("NO_COLOR", "1")
            .arg("run")
            .arg(&tree)
            .arg("--config")
            .arg(root.join("config/ros2.yaml"))
            .arg("--plugin-path")
            .arg(plugin_dir())
            .arg("--trace-json")
            .arg(&trace);
        for s in ["ft", "robot", "overhead_camera", "wrist_camera", "operator"] {
            cmd.arg("--set")
                .arg(format!("services.{s}.config.link.domain_id={d}"));
        }
        let mut run = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let status = status_out(d, trace.clone());
        // Wait until the arm is moving under the run's setpoints, then interrupt.
        let t0 = Instant::now();
        loop {
            let s = arm.wait_for("state", Duration::from_secs(30));
            if s["moving"] == true && s["targets"].as_u64().unwrap_or(0) > 50 {
                break;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "the run never moved the arm: {s}"
            );
            if let Ok(Some(st)) = run.try_wait() {
                let out = run.wait_with_output().unwrap();
                panic!(
                    "tines exited early ({st}): {}",
                    String::from_utf8_lossy(&out.stderr)
                );
            }
        }
        std::thread::sleep(Duration::from_millis(300));
        Command::new("kill")
            .args([&format!("-{sig}"), &run.id().to_string()])
            .status()
            .unwrap();
        let hold = arm.wait_for("hold", Duration::from_secs(10));
        let out = run.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "SIG{sig}: {err}");
        // Stopped where it was when interrupted, and stays there.
        std::thread::sleep(Duration::from_millis(500));
        let a = arm.latest("state").unwrap();
        assert_eq!(
            a["moving"], false,
            "SIG{sig}: arm moving after the run ended: {a}"
        );
        let x = a["p"][0].as_f64().unwrap();
        let x_hold = hold["p"][0].as_f64().unwrap();
        assert!(
            (x - x_hold).abs() < 0.002,
            "SIG{sig}: arm drifted from its hold {x_hold} to {x}"
        );
        assert!(
            x < 0.69,
            "SIG{sig}: the arm finished the move instead of stopping (x {x})"
        );
        eprintln!("SIG{sig}: tines exited {code}, arm held at x = {x:.4} m");
        // Status out: the running MoveTo, then its halt, as a ROS 2 subscriber saw them.
        let mut seen = Vec::new();
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(10) {
            if let Some(m) = echo.try_wait_for("msg", Duration::from_secs(1)) {
                let v: serde_json::Value =
                    serde_json::from_str(m["data"].as_str().unwrap()).unwrap();
                seen.push((
                    v["path"].as_str().unwrap().to_string(),
                    v["status"].as_str().unwrap().to_string(),
                ));
                if seen
                    .iter()
                    .any(|(p, s)| p.ends_with("MoveTo") && s != "running")
                {
                    break;
                }
            }
        }
        drop(status);
        eprintln!("SIG{sig}: status out: {seen:?}");
        assert!(
            seen.iter()
                .any(|(p, s)| p.ends_with("MoveTo") && s == "running"),
            "SIG{sig}: status out: {seen:?}"
        );
    }
    wrench.stop();
    arm.stop();
    echo.stop();
}

/// Publishes the statuses in `trace` on /tines/status until dropped.
struct StatusOut(
    std::sync::Arc<std::sync::atomic::AtomicBool>,
    Option<std::thread::JoinHandle<()>>,
);

fn status_out(domain: u16, trace: std::path::PathBuf) -> StatusOut {
    use std::sync::atomic::{AtomicBool, Ordering};
    let run = std::sync::Arc::new(AtomicBool::new(true));
    let r = run.clone();
    let t = std::thread::spawn(move || {
        let cfg = tines_ros2::config::StatusConfig {
            link: tines_ros2::config::LinkConfig {
                domain_id: domain,
                node: "tines_status".into(),
                namespace: "/".into(),
            },
            topic: "/tines/status".into(),
            qos: tines_ros2::config::QosConfig::STATUS,
        };
        let publisher = tines_ros2::StatusPublisher::start(&cfg).unwrap();
        while !trace.exists() && r.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(10));
        }
        let Ok(mut f) = tines_ros2::status::TraceFollower::open(&trace) else {
            return;
        };
        while r.load(Ordering::SeqCst) {
            for s in f.poll() {
                publisher.publish(0.0, &s.path, &s.status).unwrap();
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        for s in f.poll() {
            let _ = publisher.publish(0.0, &s.path, &s.status);
        }
        // Reliable delivery of the last changes before the publisher goes.
        std::thread::sleep(Duration::from_millis(300));
    });
    StatusOut(run, Some(t))
}

impl Drop for StatusOut {
    fn drop(&mut self) {
        self.0.store(false, std::sync::atomic::Ordering::SeqCst);
        if let Some(t) = self.1.take() {
            let _ = t.join();
        }
    }
}
