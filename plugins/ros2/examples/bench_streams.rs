//! Measures the bridge against real rclpy publishers (Fast DDS) on loopback: F/T sample
//! loss and latency at 1 kHz, image latency at 30 Hz (colour + depth, 640x480). Needs the
//! venv of tools/setup-ros2-venv. The README's figures come from
//!
//!   cargo run --release -p tines-ros2 --example bench_streams [-- SECONDS]
//!
//! Latency is the wall time at receipt minus the message's header stamp (both processes
//! on one clock).

use std::time::{Duration, Instant};

#[path = "../tests/common/mod.rs"]
mod common;

use common::{percentile, python, Peer};
use tines_ros2::config::{CameraConfig, FtConfig};
use tines_ros2::{CameraDriver, FtDriver};

fn main() {
    let secs: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(10.0);
    let Some(py) = python() else { return };
    let d = 200 + (std::process::id() % 30) as u16;

    let cfg: FtConfig = serde_saphyr::from_str(&format!(
        "link: {{ domain_id: {d} }}\ntopic: /ft/wrench\nqos: {{ reliability: best_effort, depth: 100 }}\nqueue: 1000000\n"
    ))
    .unwrap();
    let ft = FtDriver::start(cfg).unwrap();
    let secs_arg = format!("{secs}");
    let peer = Peer::spawn(
        &py,
        d,
        &["wrench", "--rate", "1000", "--seconds", &secs_arg],
    );
    let mut samples = Vec::new();
    let deadline = Instant::now() + Duration::from_secs_f64(secs + 30.0);
    while Instant::now() < deadline {
        while let Ok(s) = ft.samples().try_recv() {
            samples.push(s);
        }
        if !samples.is_empty() && !ft.health().is_healthy() {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let done = peer.stop();
    let st = ft.stats();
    let mut lat: Vec<f64> = samples
        .iter()
        .map(|s| s.stamp.age_s() - s.received.elapsed().as_secs_f64())
        .collect();
    let span = samples
        .last()
        .zip(samples.first())
        .map_or(0.0, |(a, b)| (a.received - b.received).as_secs_f64());
    println!(
        "F/T 1 kHz, {secs} s: published {}, received {}, lost {} ({:.3} %), reordered {}, {:.0} Hz received; latency p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        done["published"],
        st.received,
        st.lost,
        100.0 * st.lost as f64 / (st.received + st.lost).max(1) as f64,
        st.reordered,
        st.received as f64 / span.max(1e-9),
        percentile(&mut lat, 0.5) * 1e3,
        percentile(&mut lat, 0.99) * 1e3,
        percentile(&mut lat, 1.0) * 1e3,
    );

    let cfg: CameraConfig = serde_saphyr::from_str(&format!(
        "link: {{ domain_id: {} }}\ncolor_topic: /camera/color/image_raw\ndepth_topic: /camera/aligned_depth_to_color/image_raw\ninfo_topic: /camera/color/camera_info\ncapture_timeout_s: 30\ncamera_to_robot: {{ translation: [0, 0, 0.5], rotation: [1, 0, 0, 0] }}\n",
        d + 1
    ))
    .unwrap();
    let cam = CameraDriver::start(cfg).unwrap();
    let peer = Peer::spawn(
        &py,
        d + 1,
        &[
            "camera", "--rate", "30", "--width", "640", "--height", "480", "--fx", "615",
        ],
    );
    cam.capture().unwrap();
    let mut lat = Vec::new();
    let mut last = None;
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs_f64(secs) {
        if let Ok(f) = cam.capture() {
            if last != Some(f.stamp) {
                last = Some(f.stamp);
                lat.push(f.stamp.age_s() - f.received.elapsed().as_secs_f64());
            }
        }
        std::thread::sleep(Duration::from_millis(3));
    }
    let done = peer.stop();
    let s = cam.stats();
    println!(
        "RGB-D 640x480 rgb8 + 16UC1 at 30 Hz, {secs} s: published {} pairs, received {} colour / {} depth, {} distinct pairs captured; latency (later image of the pair) p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
        done["published"],
        s.color_received,
        s.depth_received,
        lat.len(),
        percentile(&mut lat, 0.5) * 1e3,
        percentile(&mut lat, 0.99) * 1e3,
        percentile(&mut lat, 1.0) * 1e3,
    );
}
