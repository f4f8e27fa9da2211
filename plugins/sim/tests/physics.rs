mod common;
use common::*;
use std::time::Duration;
use tines_sim::{ForceGuard, ForkPose, MotionStatus, World};

fn top_probe(world: &mut World, xy: [f64; 2], top: f64, speed: f64) -> Vec<f64> {
    let trace = descend(world, xy, top, top - 0.008, speed, None);
    contact_window(&trace, 0.3)
}

fn centre_probe(food: &str, seed: u64) -> Vec<f64> {
    let mut w = world_with(food, seed);
    let it = w.annotator().items()[0].clone();
    let top = w.config().plate_surface_z + it.height_m;
    top_probe(&mut w, [it.position[0], it.position[1]], top, PROBE_SPEED)
}

fn peak(v: &[f64]) -> f64 {
    v.iter().cloned().fold(0.0, f64::max)
}

#[test]
fn hard_item_peak_far_above_soft_item_in_26ms_window() {
    for seed in [1, 2, 3] {
        let hard = centre_probe("raw_carrot", seed);
        let soft = centre_probe("boiled_carrot", seed);
        assert_eq!(hard.len(), 26);
        assert_eq!(soft.len(), 26);
        let (ph, ps) = (peak(&hard), peak(&soft));
        assert!(ph > 6.0, "hard peak {ph}");
        assert!(ps < 2.5, "soft peak {ps}");
        assert!(ph > 4.0 * ps, "hard {ph} vs soft {ps}");
        // Rising edge: the hard item is steeper over the first 5 ms.
        assert!(hard[5] - hard[0] > 3.0 * (soft[5] - soft[0]));
    }
}

#[test]
fn thin_banana_slice_reads_hard() {
    for seed in [1, 2, 3, 4] {
        let banana = centre_probe("banana", seed);
        let soft = centre_probe("boiled_carrot", seed);
        assert!(
            peak(&banana) > 6.0,
            "banana peak {} should look hard (tines reach the plate)",
            peak(&banana)
        );
        assert!(peak(&banana) > 3.0 * peak(&soft));
    }
}

#[test]
fn broccoli_head_reads_soft_stem_reads_harder() {
    for seed in [1, 2, 3] {
        let mut w = world_with("raw_broccoli", seed);
        let it = w.annotator().items()[0].clone();
        let (a, b) = (it.size_m[0] / 2.0, it.size_m[1] / 2.0);
        let (s, c) = it.yaw.sin_cos();
        let u = a - b; // head centre in the item frame
        let head = [it.position[0] + c * u, it.position[1] + s * u];
        let top = w.config().plate_surface_z + it.height_m;
        let win = top_probe(&mut w, head, top, PROBE_SPEED);
        assert!(
            peak(&win) < 3.0,
            "broccoli head peak {} should read soft",
            peak(&win)
        );
        let hard = centre_probe("raw_carrot", seed);
        assert!(peak(&hard) > 2.5 * peak(&win));
    }
}

#[test]
fn frozen_fruit_can_slip_on_probe() {
    let mut slips = 0;
    for seed in 0..16 {
        let mut w = world_with("frozen_strawberry", seed);
        let it = w.annotator().items()[0].clone();
        let top = w.config().plate_surface_z + it.height_m;
        let trace = descend(
            &mut w,
            [it.position[0], it.position[1]],
            top,
            top - 0.002,
            0.05,
            Some(ForceGuard { max_force_n: 25.0 }),
        );
        let after = w.annotator().items()[0].clone();
        let moved = ((after.position[0] - it.position[0]).powi(2)
            + (after.position[1] - it.position[1]).powi(2))
        .sqrt();
        if moved > 0.002 {
            slips += 1;
            // The force does not rise monotonically: it drops while the item skates away.
            let k = trace.iter().position(|s| s.1 > 1.5).unwrap();
            let max_before = trace[..k + 5].iter().map(|s| s.1).fold(0.0, f64::max);
            let min_after = trace[k..(k + 15).min(trace.len())]
                .iter()
                .map(|s| s.1)
                .fold(f64::MAX, f64::min);
            assert!(
                min_after < max_before * 0.8,
                "force should drop during a slip"
            );
        }
    }
    assert!((2..=14).contains(&slips), "slips {slips}/16");
}

#[test]
fn force_guard_trips_within_one_physics_step() {
    let mut w = world_with("raw_carrot", 5);
    let it = w.annotator().items()[0].clone();
    let top = w.config().plate_surface_z + it.height_m;
    let start = ForkPose {
        position: [it.position[0], it.position[1], top + 0.01],
        roll: 0.0,
        pitch: 0.0,
    };
    w.move_to(start, 0.3, 2.0, None);
    w.step_for(Duration::from_secs(1));
    w.tare_ft();
    w.drain_ft_samples();
    let limit = 3.0;
    let end = ForkPose {
        position: [it.position[0], it.position[1], top - 0.01],
        roll: 0.0,
        pitch: 0.0,
    };
    w.move_to(
        end,
        PROBE_SPEED,
        2.0,
        Some(ForceGuard { max_force_n: limit }),
    );
    let mut last_mag = 0.0;
    let mut tripped = None;
    for _ in 0..200 {
        w.step_for(Duration::from_millis(1));
        let s = w.drain_ft_samples();
        assert_eq!(s.len(), 1);
        let st = w.robot_state();
        if let MotionStatus::GuardTripped { force } = st.status {
            tripped = Some((force, st.pose, last_mag, s[0].force_magnitude()));
            break;
        }
        assert_eq!(st.status, MotionStatus::Moving);
        last_mag = s[0].force_magnitude();
    }
    let (force, pose, before, at) = tripped.expect("guard tripped");
    assert!(force > limit);
    // One step earlier the reading was still at or below the limit (allowing sensor noise).
    assert!(before < limit + 0.2, "previous sample {before}");
    assert!(at > limit - 0.2);
    w.step_for(Duration::from_millis(50));
    assert_eq!(
        w.robot_state().pose,
        pose,
        "robot stays where the guard stopped it"
    );
}

#[test]
fn stop_acts_immediately() {
    let mut w = world_with("raw_carrot", 1);
    let p = w.robot_state().pose;
    let target = ForkPose {
        position: [p.position[0] + 0.1, p.position[1], p.position[2]],
        ..p
    };
    w.move_to(target, 0.1, 1.0, None);
    w.step_for(Duration::from_millis(100));
    w.stop();
    let here = w.robot_state().pose;
    assert_eq!(w.robot_state().status, MotionStatus::Stopped);
    w.step_for(Duration::from_millis(100));
    assert_eq!(w.robot_state().pose, here);
    assert!((here.position[0] - p.position[0] - 0.01).abs() < 1e-6);
}

#[test]
fn overhead_depth_matches_geometry() {
    let mut w = world_with("raw_butternut_squash", 2);
    let it = w.annotator().items()[0].clone();
    let f = w.overhead_frame();
    let cam = f.extrinsics;
    let project = |p: [f64; 3]| {
        let c = cam.inverse() * nalgebra::Point3::new(p[0], p[1], p[2]);
        let k = f.intrinsics;
        (
            (k.fx * c.x / c.z + k.cx).round() as u32,
            (k.fy * c.y / c.z + k.cy).round() as u32,
            c.z,
        )
    };
    let pz = w.config().plate_surface_z;
    let (u, v, z) = project([it.position[0], it.position[1], pz + it.height_m]);
    assert!(
        (f.depth.get(u, v) as f64 - z).abs() < 0.0015,
        "item top depth {} vs {}",
        f.depth.get(u, v),
        z
    );
    // A bare plate point on the far side of the plate from the item.
    let c = w.config().plate_center;
    let dir = [c[0] - it.position[0], c[1] - it.position[1]];
    let n = (dir[0] * dir[0] + dir[1] * dir[1]).sqrt().max(1e-9);
    let q = [c[0] + dir[0] / n * 0.07, c[1] + dir[1] / n * 0.07, pz];
    let (u, v, z) = project(q);
    assert!(
        (f.depth.get(u, v) as f64 - z).abs() < 0.001,
        "plate depth {} vs {}",
        f.depth.get(u, v),
        z
    );
    let _ = &mut w;
}
