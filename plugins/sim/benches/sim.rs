//! Throughput of the simulated world: physics seconds and camera frames, wall-clock.
//!
//! Why: skills and learning runs need the sim much faster than real time; this prints the
//! figures the target (>= 50x real time with 20 Hz wrist frames) is judged on.
//! Run: `cargo bench --bench sim` (release profile).

use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tines_sim::{Catalog, ForkPose, Plate, SimConfig, World};

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let cat = Catalog::load(root.join("config/foods.yaml")).expect("catalog");
    let plate = Plate::load(root.join("config/plates/plate1.yaml"), &cat).expect("plate");
    let mut w = World::new(&cat, &plate, 1, SimConfig::default());
    let item = w.annotator().items()[0].clone();
    let pz = w.config().plate_surface_z;
    // Keep the fork busy over an item so contact code runs part of the time.
    let mut up = true;
    let mut cmd = |w: &mut World| {
        let z = if up {
            pz + item.height_m + 0.02
        } else {
            pz + item.height_m - 0.002
        };
        up = !up;
        w.move_to(
            ForkPose {
                position: [item.position[0], item.position[1], z],
                roll: 0.0,
                pitch: 0.0,
            },
            0.2,
            2.0,
            None,
        );
    };

    let secs = 20u64;
    let t0 = Instant::now();
    for s in 0..secs {
        cmd(&mut w);
        w.step_to(Duration::from_secs(s + 1));
        black_box(w.drain_ft_samples());
    }
    let physics = t0.elapsed().as_secs_f64() / secs as f64;
    println!(
        "physics: {:.3} ms wall per simulated second (1000 steps + 1000 F/T samples)",
        physics * 1e3
    );

    let n = 100;
    let t0 = Instant::now();
    for _ in 0..n {
        black_box(w.wrist_frame());
    }
    let wrist = t0.elapsed().as_secs_f64() / n as f64;
    let c = &w.config().wrist;
    println!(
        "wrist frame ({}x{} RGB-D): {:.3} ms",
        c.width,
        c.height,
        wrist * 1e3
    );

    let n = 30;
    let t0 = Instant::now();
    for _ in 0..n {
        black_box(w.overhead_frame());
    }
    let over = t0.elapsed().as_secs_f64() / n as f64;
    let c = &w.config().overhead;
    println!(
        "overhead frame ({}x{} RGB-D): {:.3} ms",
        c.width,
        c.height,
        over * 1e3
    );

    // The same frames while the fork moves: every frame is rendered (no frame-cache hits).
    let p0 = w.robot_state().pose;
    let far = ForkPose {
        position: [
            p0.position[0] + 0.05,
            p0.position[1] + 0.05,
            p0.position[2] + 0.03,
        ],
        ..p0
    };
    w.move_to(far, 0.02, 1.0, None);
    let n = 100;
    let t0 = Instant::now();
    for _ in 0..n {
        w.step_for(Duration::from_millis(1));
        black_box(w.wrist_frame());
    }
    let wrist_moving = t0.elapsed().as_secs_f64() / n as f64;
    println!("wrist frame, fork moving: {:.3} ms", wrist_moving * 1e3);
    let n = 30;
    let t0 = Instant::now();
    for _ in 0..n {
        w.step_for(Duration::from_millis(1));
        black_box(w.overhead_frame());
    }
    println!(
        "overhead frame, fork moving: {:.3} ms",
        t0.elapsed().as_secs_f64() / n as f64 * 1e3
    );

    // Mixed load: 1 s of physics with 20 wrist frames and 1 overhead frame per second.
    let secs = 10u64;
    let start = w.time();
    let t0 = Instant::now();
    for s in 0..secs {
        cmd(&mut w);
        for k in 0..20u64 {
            w.step_to(start + Duration::from_millis(s * 1000 + (k + 1) * 50));
            black_box(w.wrist_frame());
        }
        black_box(w.overhead_frame());
        black_box(w.drain_ft_samples());
    }
    let mixed = t0.elapsed().as_secs_f64() / secs as f64;
    println!("mixed (physics + 20 Hz wrist + 1 Hz overhead): {:.2} ms per simulated second = {:.1}x real time", mixed * 1e3, 1.0 / mixed);
    // Worst case: the fork never stops, so no frame repeats.
    let start = w.time();
    let t0 = Instant::now();
    for s in 0..secs {
        for k in 0..20u64 {
            let a = (s * 20 + k) as f64 * 0.3;
            let target = [
                item.position[0] + 0.03 * a.cos(),
                item.position[1] + 0.03 * a.sin(),
                pz + item.height_m + 0.03,
            ];
            w.move_to(
                ForkPose {
                    position: target,
                    roll: 0.0,
                    pitch: 0.0,
                },
                0.1,
                2.0,
                None,
            );
            w.step_to(start + Duration::from_millis(s * 1000 + (k + 1) * 50));
            black_box(w.wrist_frame());
        }
        black_box(w.overhead_frame());
        black_box(w.drain_ft_samples());
    }
    let mixed = t0.elapsed().as_secs_f64() / secs as f64;
    println!(
        "mixed, fork always moving: {:.2} ms per simulated second = {:.1}x real time",
        mixed * 1e3,
        1.0 / mixed
    );
    let ft7 = SimConfig {
        ft_rate_hz: 7000.0,
        ..SimConfig::default()
    };
    let mut w7 = World::new(&cat, &plate, 1, ft7);
    let t0 = Instant::now();
    for s in 0..secs {
        w7.step_to(Duration::from_secs(s + 1));
        black_box(w7.drain_ft_samples());
    }
    println!(
        "physics at 7 kHz F/T: {:.3} ms wall per simulated second",
        t0.elapsed().as_secs_f64() / secs as f64 * 1e3
    );
}
