//! The drivers against real rclpy peers over Fast DDS on loopback (see tests/peers/peers.py).

mod common;

use std::time::{Duration, Instant};

use common::{domain, eventually, percentile, python, Peer};
use tines_ros2::config::{CameraConfig, FtConfig, RobotConfig};
use tines_ros2::pose::ForkPose;
use tines_ros2::{ArmDriver, CameraDriver, FtDriver, Health, MotionState};

fn yaml<T: serde::de::DeserializeOwned>(s: &str) -> T {
    serde_saphyr::from_str(s).unwrap_or_else(|e| panic!("{e}\n{s}"))
}

fn ft_config(domain: u16, extra: &str) -> FtConfig {
    yaml(&format!(
        "link: {{ domain_id: {domain} }}\ntopic: /ft/wrench\n{extra}"
    ))
}

/// 1 kHz WrenchStamped: every sample the publisher wrote is received or counted lost, in
/// order; the header stamps are kept; latency (receipt minus header stamp) is measured.
#[test]
fn wrench_at_1khz_is_received_in_order_with_loss_counted() {
    let Some(py) = python() else { return };
    let d = domain(0);
    let driver = FtDriver::start(ft_config(d, "queue: 100000")).unwrap();
    let peer = Peer::spawn(&py, d, &["wrench", "--rate", "1000", "--seconds", "4"]);
    assert!(
        eventually(Duration::from_secs(20), || driver.stats().received > 0),
        "no wrench arrived from rclpy"
    );
    let mut samples = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(8);
    while Instant::now() < deadline {
        while let Ok(s) = driver.samples().try_recv() {
            samples.push(s);
        }
        if driver.health() != Health::Healthy && !samples.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let done = peer.stop();
    while let Ok(s) = driver.samples().try_recv() {
        samples.push(s);
    }
    let st = driver.stats();
    let idx: Vec<u64> = samples.iter().map(|s| s.torque[0] as u64).collect();
    assert!(idx.windows(2).all(|w| w[0] < w[1]), "samples out of order");
    let span = idx.last().unwrap() - idx.first().unwrap() + 1;
    assert_eq!(
        st.received + st.lost,
        span,
        "every written sample is received or counted lost: {st:?}"
    );
    assert_eq!(samples.len() as u64, st.received);
    assert_eq!(st.reordered, 0);
    // The header stamp survives: wall time at receipt minus stamp is small and positive.
    let mut lat: Vec<f64> = samples
        .iter()
        .map(|s| s.stamp.age_s() - s.received.elapsed().as_secs_f64())
        .collect();
    let (p50, p99) = (percentile(&mut lat, 0.5), percentile(&mut lat, 0.99));
    let secs = samples.last().unwrap().received - samples[0].received;
    eprintln!(
        "ros2 F/T: published {}, received {}, lost {} ({:.3} %), {:.0} Hz, latency p50 {:.3} ms p99 {:.3} ms",
        done["published"],
        st.received,
        st.lost,
        100.0 * st.lost as f64 / span as f64,
        st.received as f64 / secs.as_secs_f64(),
        p50 * 1e3,
        p99 * 1e3
    );
    assert!(p50 > -0.001 && p50 < 0.1, "median latency {p50} s");
    // A silent sensor reads as stale within stale_after (0.1 s) of its last sample.
    assert!(matches!(driver.health(), Health::Stalled { .. }));
}

/// Local tare zeroes the readings; a configured std_srvs/Trigger is called instead when
/// set, and its refusal or silence is an error naming the service.
#[test]
fn tare_locally_and_through_a_trigger_service() {
    let Some(py) = python() else { return };
    let d = domain(1);
    let peer = Peer::spawn(
        &py,
        d,
        &[
            "wrench",
            "--rate",
            "500",
            "--bias-z",
            "5.0",
            "--tare-service",
            "/ft/tare",
        ],
    );
    let local = FtDriver::start(ft_config(d, "tare: { local: { samples: 50 } }")).unwrap();
    assert!(eventually(Duration::from_secs(20), || local
        .health()
        .is_healthy()));
    assert!((local.latest().unwrap().force[2] - 5.0).abs() < 1e-9);
    local.tare().unwrap();
    assert!(local.latest().unwrap().force[2].abs() < 1e-9);

    let mut peer = peer;
    let remote = FtDriver::start(ft_config(
        d,
        "tare: { service: { name: /ft/tare, timeout_s: 20 } }",
    ))
    .unwrap();
    assert!(eventually(Duration::from_secs(20), || remote
        .health()
        .is_healthy()));
    remote.tare().unwrap();
    peer.wait_for("tared", Duration::from_secs(5));
    // The sensor now publishes zeroed readings itself.
    assert!(eventually(Duration::from_secs(2), || remote
        .latest()
        .is_some_and(|s| s.force[2].abs() < 1e-9)));

    let missing = FtDriver::start(ft_config(
        d,
        "tare: { service: { name: /ft/no_such_tare, timeout_s: 0.5 } }",
    ))
    .unwrap();
    let e = missing.tare().unwrap_err().to_string();
    assert!(
        e.contains("/ft/no_such_tare") && e.contains("no answer"),
        "{e}"
    );
    peer.stop();
}

fn camera_config(domain: u16, depth: bool) -> CameraConfig {
    let depth = if depth {
        "depth_topic: /camera/aligned_depth_to_color/image_raw\n"
    } else {
        ""
    };
    yaml(&format!(
        "link: {{ domain_id: {domain} }}\ncolor_topic: /camera/color/image_raw\n{depth}info_topic: /camera/color/camera_info\ncapture_timeout_s: 10\ncamera_to_robot: {{ translation: [0.1, 0, 0.5], rotation: [1, 0, 0, 0] }}\n"
    ))
}

fn check_frame(f: &tines_ros2::CameraFrame, depth: bool) {
    assert_eq!((f.width, f.height), (64, 48));
    assert_eq!(f.rgb.len(), 64 * 48 * 3);
    // The peer's pattern: red = x·255/63, green = y·255/47, blue = 77.
    for &(x, y) in &[(0usize, 0usize), (63, 0), (10, 20), (63, 47)] {
        let p = &f.rgb[(y * 64 + x) * 3..][..3];
        assert_eq!(
            p,
            [(x * 255 / 63) as u8, (y * 255 / 47) as u8, 77],
            "pixel {x},{y}"
        );
    }
    if depth {
        assert_eq!(f.depth.len(), 64 * 48);
        for &(x, y) in &[(0usize, 0usize), (40, 30)] {
            let z = f.depth[y * 64 + x];
            assert!(
                (z - (0.5 + 0.001 * x as f32)).abs() < 1e-6,
                "depth {x},{y} = {z}"
            );
        }
    } else {
        assert!(f.depth.is_empty());
    }
    let i = f.intrinsics;
    assert_eq!((i.fx, i.fy, i.cx, i.cy), (60.0, 60.0, 32.0, 24.0));
}

/// 30 Hz colour + depth: rgb8 with 16UC1 (mm) and bgr8 with 32FC1 (m) decode to the same
/// RGB and metres; colour and depth pair by stamp; intrinsics come from CameraInfo.
#[test]
fn rgbd_at_30hz_decodes_and_pairs_by_stamp() {
    let Some(py) = python() else { return };
    for (n, (color, depth)) in [("rgb8", "16UC1"), ("bgr8", "32FC1")]
        .into_iter()
        .enumerate()
    {
        let d = domain(2 + n as u16);
        let cam = CameraDriver::start(camera_config(d, true)).unwrap();
        let peer = Peer::spawn(
            &py,
            d,
            &["camera", "--rate", "30", "--color", color, "--depth", depth],
        );
        let first = cam.capture().unwrap();
        check_frame(&first, true);
        let mut lat = Vec::new();
        let mut last = first.stamp;
        let t0 = Instant::now();
        while lat.len() < 30 && t0.elapsed() < Duration::from_secs(20) {
            let f = cam.capture().unwrap();
            if f.stamp != last {
                last = f.stamp;
                lat.push(f.stamp.age_s() - f.received.elapsed().as_secs_f64());
            }
            std::thread::sleep(Duration::from_millis(15));
        }
        peer.stop();
        let p50 = percentile(&mut lat, 0.5);
        let p99 = percentile(&mut lat, 0.99);
        eprintln!(
            "ros2 camera {color}+{depth} 64x48: {} frames, latency p50 {:.2} ms p99 {:.2} ms, {:?}",
            lat.len(),
            p50 * 1e3,
            p99 * 1e3,
            cam.stats()
        );
        assert!(lat.len() >= 10, "too few distinct frames: {}", lat.len());
        // A stopped camera: captures fail, naming the topic, instead of returning old frames.
        std::thread::sleep(Duration::from_millis(600));
        let e = cam.capture().unwrap_err().to_string();
        assert!(e.contains("/camera/"), "{e}");
    }
}

fn robot_config(domain: u16, extra: &str) -> RobotConfig {
    yaml(&format!(
        "link: {{ domain_id: {domain} }}\nworkspace_min: [-0.5, -0.5, 0.0]\nworkspace_max: [0.5, 0.5, 0.6]\nmax_speed: 0.4\nmax_angular_speed: 2.0\n{extra}"
    ))
}

fn wait_motion(arm: &ArmDriver, timeout: Duration) -> MotionState {
    let deadline = Instant::now() + timeout;
    loop {
        let m = arm.state().map(|s| s.motion);
        if let Ok(m) = m {
            if m != MotionState::Moving || Instant::now() >= deadline {
                return m;
            }
        }
        assert!(Instant::now() < deadline, "no state: {m:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// An arm node that tracks setpoints: move_to ends Reached at the (clamped) target;
/// stop holds it where it is; dropping the driver holds it too.
#[test]
fn arm_reaches_targets_stops_and_holds_on_shutdown() {
    let Some(py) = python() else { return };
    let d = domain(4);
    let mut peer = Peer::spawn(&py, d, &["arm", "--speed", "1.0"]);
    let wrench = Peer::spawn(&py, d, &["wrench", "--rate", "500"]);
    let arm = ArmDriver::start(robot_config(d, "")).unwrap();
    let start = arm.wait_for_pose(Duration::from_secs(20)).unwrap();
    assert!((start.position[2] - 0.3).abs() < 1e-9);
    // A guarded move is refused until the guard has a wrench (a loaded machine may take a
    // while to start the peer's stream).
    assert!(
        arm.wait_for_wrench(Duration::from_secs(20)),
        "no wrench from the peer"
    );
    // Beyond the workspace in x: clamped to 0.5, as the simulated robot does.
    let target = ForkPose {
        position: [0.9, 0.1, 0.3],
        roll: 0.5,
        pitch: 0.3,
    };
    arm.move_to(target, 0.2, 1.0, Some(15.0)).unwrap();
    assert_eq!(
        wait_motion(&arm, Duration::from_secs(20)),
        MotionState::Reached
    );
    let s = arm.state().unwrap();
    assert!((s.pose.position[0] - 0.5).abs() < 0.003, "{:?}", s.pose);
    assert!((s.pose.roll - 0.5).abs() < 0.02 && (s.pose.pitch - 0.3).abs() < 0.02);

    // A slow move, stopped halfway: Stopped, and the arm holds (zero twist, no motion).
    arm.move_to(
        ForkPose {
            position: [-0.4, 0.1, 0.3],
            ..target
        },
        0.05,
        1.0,
        None,
    )
    .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    arm.stop().unwrap();
    assert_eq!(arm.state().unwrap().motion, MotionState::Stopped);
    peer.wait_for("hold", Duration::from_secs(5));
    let x0 = arm.state().unwrap().pose.position[0];
    std::thread::sleep(Duration::from_millis(400));
    let x1 = arm.state().unwrap().pose.position[0];
    assert!(
        (x1 - x0).abs() < 0.002,
        "arm kept moving after stop: {x0} -> {x1}"
    );
    assert!(x1 > 0.2, "stop came too late: x = {x1}");

    // Servoing, then shutdown: dropping the driver sends the hold.
    arm.move_velocity(
        tines_ros2::ForkVelocity {
            linear: [0.0, 0.0, -0.02],
            ..Default::default()
        },
        30.0,
        None,
    )
    .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    drop(arm);
    let hold = peer.wait_for("hold", Duration::from_secs(5));
    std::thread::sleep(Duration::from_millis(300));
    let after = peer.latest("state").unwrap();
    assert_eq!(
        after["moving"], false,
        "arm still moving after shutdown: {after}"
    );
    assert_eq!(after["p"], hold["p"]);
    peer.stop();
    wrench.stop();
}

/// The force guard trips on the wrench stream within a sample or two, and holds the arm;
/// a guarded motion is refused while the stream is stale and faults when it goes stale.
#[test]
fn force_guard_trips_and_refuses_a_stale_sensor() {
    let Some(py) = python() else { return };
    let d = domain(5);
    let mut peer = Peer::spawn(&py, d, &["arm", "--speed", "1.0"]);
    let arm = ArmDriver::start(robot_config(d, "")).unwrap();
    arm.wait_for_pose(Duration::from_secs(20)).unwrap();
    let down = ForkPose {
        position: [0.0, 0.0, 0.05],
        roll: 0.0,
        pitch: 0.0,
    };
    // No wrench at all: the guarded move is refused, an unguarded one is not.
    let e = arm
        .move_to(down, 0.01, 1.0, Some(5.0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/ft/wrench") && e.contains("refusing"), "{e}");

    // Contact of 20 N from 1.5 s on; the guard (5 N) is tared at the start of the motion.
    let wrench = Peer::spawn(
        &py,
        d,
        &[
            "wrench",
            "--rate",
            "1000",
            "--bias-z",
            "3.0",
            "--push-after",
            "1.5",
            "--push-n",
            "20",
        ],
    );
    assert!(
        arm.wait_for_wrench(Duration::from_secs(20)),
        "no wrench from the peer"
    );
    arm.move_to(down, 0.01, 1.0, Some(5.0)).unwrap();
    let m = wait_motion(&arm, Duration::from_secs(20));
    match m {
        MotionState::GuardTripped { force } => assert!(force > 5.0 && force < 25.0, "{force}"),
        other => panic!("expected a guard trip, got {other:?}"),
    }
    peer.wait_for("hold", Duration::from_secs(5));

    // The sensor dies during a guarded motion: Fault, and the arm holds.
    let up = ForkPose {
        position: [0.0, 0.0, 0.5],
        ..down
    };
    std::thread::sleep(Duration::from_millis(100));
    // The contact is still on: tare it out by starting the motion under it.
    arm.move_to(up, 0.01, 1.0, Some(50.0)).unwrap();
    wrench.stop();
    let m = wait_motion(&arm, Duration::from_secs(10));
    assert!(
        matches!(m, MotionState::Fault { .. }),
        "expected a stale-sensor fault, got {m:?}"
    );
    peer.wait_for("hold", Duration::from_secs(5));
    peer.stop();
}
