//! Real rclpy peers (tests/peers/peers.py, Fast DDS) for the tests, each on a domain id of
//! its own so that concurrent tests and other processes on the machine do not mix.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use serde_json::Value;

/// The workspace root (this module is also used by tools/tines's tests).
pub fn repo_root() -> PathBuf {
    let mut d = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    while !d.join("Cargo.lock").exists() {
        assert!(
            d.pop(),
            "no workspace root above {}",
            env!("CARGO_MANIFEST_DIR")
        );
    }
    d
}

/// The venv's Python, or None when PyPI was unreachable at install (the test then
/// prints why and returns). A missing venv without that note fails the test.
pub fn python() -> Option<PathBuf> {
    let root = repo_root();
    let mark = root.join(".tines/ros2-venv.unavailable");
    if let Ok(why) = std::fs::read_to_string(&mark) {
        eprintln!("SKIPPED: ROS 2 peers not installed: {why}");
        return None;
    }
    let py = root.join(".tines/ros2-venv/bin/python");
    assert!(
        py.exists(),
        "no ROS 2 venv at {}: run plugins/ros2/tools/setup-ros2-venv (tools/run-tests does)",
        py.display()
    );
    Some(py)
}

/// A domain id for test number `n` of this binary, spread by process id.
pub fn domain(n: u16) -> u16 {
    let base = (std::process::id() % 20) as u16 * 10;
    20 + base + n % 10
}

pub struct Peer {
    child: Child,
    lines: Receiver<Value>,
    pub seen: Vec<Value>,
}

impl Peer {
    pub fn spawn(py: &PathBuf, domain: u16, args: &[&str]) -> Peer {
        let script = repo_root().join("plugins/ros2/tests/peers/peers.py");
        let mut child = Command::new(py)
            .arg(script)
            .args(args)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
            .env("PYTHONUNBUFFERED", "1")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start the rclpy peer");
        let out = child.stdout.take().expect("peer stdout");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                if let Ok(v) = serde_json::from_str::<Value>(&line) {
                    if tx.send(v).is_err() {
                        break;
                    }
                }
            }
        });
        let mut p = Peer {
            child,
            lines: rx,
            seen: Vec::new(),
        };
        // rclpy's import and Fast DDS's start take a few seconds on a loaded machine.
        p.wait_for("ready", Duration::from_secs(60));
        p
    }

    /// Waits for the next line whose `event` is `event`; panics after `timeout`.
    pub fn wait_for(&mut self, event: &str, timeout: Duration) -> Value {
        self.try_wait_for(event, timeout).unwrap_or_else(|| {
            panic!(
                "peer said no `{event}` within {timeout:?}; saw {:?}",
                self.seen.last()
            )
        })
    }

    pub fn try_wait_for(&mut self, event: &str, timeout: Duration) -> Option<Value> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(v) => {
                    self.seen.push(v.clone());
                    if v["event"] == event {
                        return Some(v);
                    }
                }
                Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => return None,
            }
        }
    }

    /// The newest `state` line seen so far (draining what arrived).
    pub fn latest(&mut self, event: &str) -> Option<Value> {
        while let Ok(v) = self.lines.try_recv() {
            self.seen.push(v);
        }
        self.seen
            .iter()
            .rev()
            .find(|v| v["event"] == event)
            .cloned()
    }

    /// SIGTERM, then the `done` line.
    pub fn stop(mut self) -> Value {
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
        let done = self.try_wait_for("done", Duration::from_secs(20));
        let _ = self.child.wait();
        done.unwrap_or(Value::Null)
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Waits until `f` is true or `timeout` passes.
pub fn eventually(timeout: Duration, mut f: impl FnMut() -> bool) -> bool {
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        if f() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    f()
}

pub fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * p).round() as usize]
}
