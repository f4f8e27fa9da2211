mod common;
use common::*;
use std::f64::consts::{FRAC_PI_2, PI};
use std::time::Duration;
use tines_sim::{ForceGuard, ForkPose, MotionStatus, SimConfig, World};

fn centre_probe(food: &str, seed: u64) -> Vec<f64> {
    let mut w = world_with(food, seed);
    let it = w.annotator().items()[0].clone();
    let top = w.config().plate_surface_z + it.height_m;
    paper_probe(&mut w, [it.position[0], it.position[1]], top)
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
        assert!(ph > 3.0, "hard peak {ph}");
        assert!(ps < 2.0, "soft peak {ps}");
        assert!(ph > 2.5 * ps, "hard {ph} vs soft {ps}");
        // Rising edge: the hard item is steeper over the first 10 ms.
        assert!(hard[10] - hard[0] > 2.0 * (soft[10] - soft[0]));
    }
}

#[test]
fn compliant_fork_bounds_the_slope_of_the_stiffest_contact() {
    // Raw squash is 8 N/mm and the plate 20 N/mm, but through the 4 N/mm fork no reading
    // rises faster than the fork's spring allows at 0.2 m/s (0.8 N/ms), plus noise.
    for food in ["raw_butternut_squash", "frozen_mango"] {
        let win = centre_probe(food, 4);
        let steepest = win.windows(2).map(|p| p[1] - p[0]).fold(f64::MIN, f64::max);
        assert!(steepest < 0.8 + 0.2, "{food}: {steepest} N/ms");
        assert!(peak(&win) > 6.0, "{food}: {}", peak(&win));
    }
}

#[test]
fn the_probe_bottoms_out_on_a_thin_banana_slice_within_the_window() {
    // Thin slices read hard: the tines go through and meet the plate inside the 26 ms
    // window (paper Sec. 4.1); thick slices of the same banana read soft.
    // Thick: the probe's 6 mm press stops above the zone where the flesh under the tips
    // is trapped against the plate (tine_confinement_mm).
    let thick_from = 0.006 + SimConfig::default().tine_confinement_mm * 1e-3;
    let (mut thin, mut thick) = (0, 0);
    for seed in 0..150 {
        let mut w = world_with("banana", seed);
        let it = w.annotator().items()[0].clone();
        let h = it.height_m;
        if (0.0045..thick_from).contains(&h) {
            continue;
        }
        let top = w.config().plate_surface_z + h;
        let win = paper_probe(&mut w, [it.position[0], it.position[1]], top);
        if h < 0.0045 {
            thin += 1;
            assert!(
                peak(&win) > 4.0 && win[25] > 3.0,
                "seed {seed}: {:.1} mm slice should bottom out: {win:.2?}",
                h * 1e3
            );
        } else {
            thick += 1;
            assert!(
                peak(&win) < 1.5,
                "seed {seed}: {:.1} mm slice should read soft: {win:.2?}",
                h * 1e3
            );
        }
    }
    assert!(thin >= 4 && thick >= 2, "thin {thin}, thick {thick}");
}

/// Samples from onset until the window first reads above `f` N (26 if never).
fn samples_to(win: &[f64], f: f64) -> usize {
    win.iter().position(|&x| x > f).unwrap_or(26)
}

#[test]
fn a_thin_slice_reads_like_a_hard_item_from_the_start_of_the_window() {
    // Paper Sec. 4.1: the fork "can easily penetrate a thin banana slice and touch the
    // plate during probing, yielding high contact readings". The flesh trapped under the
    // tine tips stiffens towards the plate a tip's width (tine_confinement_mm) before the
    // tips reach it, so a slice thinner than about 3.6 mm reads from onset as a raw carrot
    // does (past 1 N within a few samples), not as a soft plateau followed by the plate;
    // without that zone the same slices read soft for several samples longer. Nothing
    // here knows "banana": the slice's thickness, its softness and the plate do it.
    let cat = catalog();
    let plate = single_food_plate("banana", &cat, 1);
    let probe = |seed: u64, confine_mm: f64| {
        let cfg = SimConfig {
            tine_confinement_mm: confine_mm,
            ..SimConfig::default()
        };
        let mut w = World::new(&cat, &plate, seed, cfg);
        let it = w.annotator().items()[0].clone();
        let top = w.config().plate_surface_z + it.height_m;
        let win = paper_probe(&mut w, [it.position[0], it.position[1]], top);
        (it.height_m, win)
    };
    let carrot_slowest = (1..6)
        .map(|seed| samples_to(&centre_probe("raw_carrot", seed), 1.0))
        .max()
        .expect("carrots");
    let mut thin = 0;
    for seed in 0..80 {
        let (h, win) = probe(seed, SimConfig::default().tine_confinement_mm);
        if h >= 0.0036 {
            continue;
        }
        thin += 1;
        let (_, plain) = probe(seed, 0.0);
        let (now, before) = (samples_to(&win, 1.0), samples_to(&plain, 1.0));
        assert!(
            now <= carrot_slowest.max(4),
            "seed {seed}: {:.1} mm slice past 1 N after {now} samples (raw carrot {carrot_slowest}): {win:.2?}",
            h * 1e3
        );
        assert!(
            before >= now + 3,
            "seed {seed}: without the trapped flesh {before} samples (with {now}): {plain:.2?}",
        );
    }
    assert!(thin >= 4, "thin slices drawn: {thin}");
}

#[test]
fn broccoli_head_reads_soft_stem_reads_hard() {
    for seed in [1, 2, 3, 4] {
        let mut w = world_with("raw_broccoli", seed);
        let it = w.annotator().items()[0].clone();
        let (a, b) = (it.size_m[0] / 2.0, it.size_m[1] / 2.0);
        let top_at = |w: &World, u: f64| {
            w.config().plate_surface_z + floret_top(&it, u).expect("on the floret")
        };
        // The crown's far end, where the florets are deepest.
        let u_head = a - 0.35 * b;
        let z = top_at(&w, u_head);
        // Tines across the item (roll = yaw; the fork is symmetric under a half turn), as
        // a skewering pose's roll puts them.
        let roll = (it.yaw + FRAC_PI_2).rem_euclid(PI) - FRAC_PI_2;
        let head = paper_probe_rolled(&mut w, item_point(&it, u_head, 0.0), roll, z);
        let mut w = world_with("raw_broccoli", seed);
        // Halfway between the stem's end (-a) and where the head begins (a - 2b).
        let u_stem = -b;
        let z = top_at(&w, u_stem);
        let stem = paper_probe_rolled(&mut w, item_point(&it, u_stem, 0.0), roll, z);
        assert!(peak(&head) < 3.2, "seed {seed}: head {head:.2?}");
        assert!(peak(&stem) > 4.0, "seed {seed}: stem {stem:.2?}");
        assert!(peak(&stem) > 1.4 * peak(&head));
    }
}

#[test]
fn a_raw_crown_reads_firmer_than_a_boiled_one_and_softer_than_a_stem() {
    // Raw florets are springy, boiled ones mushy (plate 4's haptic cue for the fusion):
    // probed at the crown's far end, every raw head of these seeds reads above the firmest
    // boiled head, yet below 3.2 N, where soft foods and grapes overlap.
    let head_peak = |food: &str, seed: u64| {
        let mut w = world_with(food, seed);
        let it = w.annotator().items()[0].clone();
        let (a, b) = (it.size_m[0] / 2.0, it.size_m[1] / 2.0);
        let u = a - 0.35 * b;
        let z = w.config().plate_surface_z + floret_top(&it, u).expect("on the floret");
        let roll = (it.yaw + FRAC_PI_2).rem_euclid(PI) - FRAC_PI_2;
        // Pressed 10 mm deep, as `probe_stats` does: a mushy crown may take more than
        // the paper probe's 6 mm to reach the contact threshold.
        let trace = descend_rolled(
            &mut w,
            item_point(&it, u, 0.0),
            roll,
            z,
            z - 0.010,
            PROBE_SPEED,
            Some(ForceGuard { max_force_n: 10.0 }),
        );
        let m: Vec<f64> = trace.iter().map(|s| s.1).collect();
        let onset = m.windows(2).position(|p| p[0] > 0.25 && p[1] > 0.25);
        onset.map_or(0.0, |o| peak(&m[o..(o + 26).min(m.len())]))
    };
    let seeds = 1..9;
    let raw: Vec<f64> = seeds
        .clone()
        .map(|s| head_peak("raw_broccoli", s))
        .collect();
    let boiled: Vec<f64> = seeds.map(|s| head_peak("boiled_broccoli", s)).collect();
    let softest_raw = raw.iter().cloned().fold(f64::MAX, f64::min);
    let firmest_boiled = peak(&boiled);
    assert!(
        softest_raw > firmest_boiled + 0.2,
        "raw heads {raw:.2?}, boiled heads {boiled:.2?}"
    );
    assert!(peak(&raw) < 3.2, "raw heads {raw:.2?}");
}

#[test]
fn a_boiled_cube_with_a_firm_middle_reads_where_hard_foods_read() {
    // Boiling cooks from the outside in: every boiled cube has a soft outside, but on the
    // cubes the heat did not get far into, the tines meet a firmer middle inside the
    // window (the haptic ambiguity of the paper's plate 3); a raw cube reads far above.
    let (mut firm, mut soft) = (0, 0);
    for seed in 0..40 {
        let p = peak(&centre_probe("boiled_butternut_squash", seed));
        assert!(p < 6.5, "seed {seed}: boiled cube reads {p:.2} N");
        if p > 2.5 {
            firm += 1;
        } else if p < 2.2 {
            soft += 1;
        }
        let raw = peak(&centre_probe("raw_butternut_squash", seed));
        assert!(raw > 7.0, "seed {seed}: raw cube reads {raw:.2} N");
    }
    assert!(
        firm >= 8 && soft >= 8,
        "firm middle {firm}/40, soft through {soft}/40"
    );
}

/// Height of a floret's top at item-frame (u, 0), from the world's own geometry.
fn floret_top(it: &tines_sim::ItemTruth, u: f64) -> Option<f64> {
    let g = tines_sim::geometry::ItemGeom {
        shape: tines_sim::Shape::Floret,
        a: it.size_m[0] / 2.0,
        b: it.size_m[1] / 2.0,
        h: it.height_m,
        seed: 0,
    };
    g.top(u, 0.0)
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
