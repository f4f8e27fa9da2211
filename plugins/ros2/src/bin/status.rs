//! Status out for a tines run: follows the run's `--trace-json` file and publishes each
//! node status change on a ROS 2 topic as `{"t", "path", "status"}` JSON (std_msgs/String),
//! so `ros2 topic echo /tines/status` and rqt show what the robot is doing.
//!
//!   tines run TREE --config config/ros2.yaml --trace-json run.jsonl &
//!   tines-ros2-status run.jsonl [--domain-id N] [--topic /tines/status]
//!
//! Runs until killed; it waits for the file to appear.

use std::time::{Duration, Instant};

use tines_ros2::config::{LinkConfig, StatusConfig};
use tines_ros2::status::{StatusPublisher, TraceFollower};

fn usage() -> ! {
    eprintln!("usage: tines-ros2-status TRACE.jsonl [--domain-id N] [--topic NAME] [--node NAME]");
    std::process::exit(2)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut trace = None;
    let mut cfg = StatusConfig {
        link: LinkConfig {
            node: "tines_status".into(),
            ..LinkConfig::default()
        },
        topic: "/tines/status".into(),
        qos: tines_ros2::config::QosConfig::STATUS,
    };
    while let Some(a) = args.next() {
        let mut value = |flag: &str| {
            args.next().unwrap_or_else(|| {
                eprintln!("tines-ros2-status: {flag} needs a value");
                usage()
            })
        };
        match a.as_str() {
            "--domain-id" => {
                let v = value("--domain-id");
                cfg.link.domain_id = v.parse().unwrap_or_else(|_| {
                    eprintln!("tines-ros2-status: --domain-id: expected 0 to 232, got `{v}`");
                    usage()
                })
            }
            "--topic" => cfg.topic = value("--topic"),
            "--node" => cfg.link.node = value("--node"),
            "-h" | "--help" => usage(),
            f if f.starts_with("--") => {
                eprintln!("tines-ros2-status: unknown flag {f}");
                usage()
            }
            f => trace = Some(std::path::PathBuf::from(f)),
        }
    }
    let Some(trace) = trace else { usage() };
    let publisher = StatusPublisher::start(&cfg).unwrap_or_else(|e| {
        eprintln!("tines-ros2-status: {e}");
        std::process::exit(1)
    });
    while !trace.exists() {
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut follower = TraceFollower::open(&trace).unwrap_or_else(|e| {
        eprintln!("tines-ros2-status: {e}");
        std::process::exit(1)
    });
    let t0 = Instant::now();
    loop {
        for s in follower.poll() {
            if let Err(e) = publisher.publish(t0.elapsed().as_secs_f64(), &s.path, &s.status) {
                eprintln!("tines-ros2-status: {e}");
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}
