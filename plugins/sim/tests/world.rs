mod common;
use common::*;
use std::time::Duration;
use tines_sim::{
    Catalog, FailureMode, ForceGuard, ForkPose, Outcome, Plate, Primitive, SimConfig, World,
};

/// Probe, skewer with `prim`, scoop to 80 deg, lift, hold 5 s. Returns the probe trace.
fn skewer(w: &mut World, xy: [f64; 2], top: f64, prim: Primitive) -> Vec<f64> {
    let trace = descend(
        w,
        xy,
        top,
        top - 0.03,
        PROBE_SPEED,
        Some(ForceGuard { max_force_n: 1.0 }),
    );
    let pz = w.config().plate_surface_z;
    let (pitch, speed) = match prim {
        Primitive::Vertical => (0.0, 0.17),
        Primitive::Angled => (65f64.to_radians(), 0.08),
    };
    let dur_to = |w: &World, z: f64, v: f64| {
        Duration::from_secs_f64((w.robot_state().pose.position[2] - z).abs() / v + 0.3)
    };
    let down = ForkPose {
        position: [xy[0], xy[1], pz + 0.002],
        roll: 0.0,
        pitch,
    };
    let d = dur_to(w, pz + 0.002, speed);
    w.move_to(down, speed, 3.0, Some(ForceGuard { max_force_n: 30.0 }));
    w.step_for(d);
    let p = w.robot_state().pose;
    w.move_to(
        ForkPose {
            pitch: 80f64.to_radians(),
            ..p
        },
        0.1,
        2.0,
        None,
    );
    w.step_for(Duration::from_millis(800));
    let p = w.robot_state().pose;
    w.move_to(
        ForkPose {
            position: [p.position[0], p.position[1], p.position[2] + 0.06],
            ..p
        },
        0.1,
        2.0,
        None,
    );
    w.step_for(Duration::from_secs(5));
    trace.iter().map(|s| s.1).collect()
}

fn run(food: &str, seed: u64, prim: Primitive) -> (World, Vec<f64>) {
    let mut w = world_with(food, seed);
    let it = w.annotator().items()[0].clone();
    let top = w.config().plate_surface_z + it.height_m;
    let tr = skewer(&mut w, [it.position[0], it.position[1]], top, prim);
    (w, tr)
}

#[test]
fn skewer_attempts_are_judged_and_recorded() {
    let mut successes = 0;
    for seed in 0..12 {
        let (mut w, _) = run("raw_carrot", seed, Primitive::Vertical);
        let rec = w.experimenter_record().clone();
        assert_eq!(rec.attempts.len(), 1, "seed {seed}: {:?}", rec.attempts);
        let a = &rec.attempts[0];
        assert_eq!(a.primitive, Primitive::Vertical);
        assert_eq!(a.food, "raw_carrot");
        assert!(a.scooped);
        assert!(a.tines_inserted >= 2, "{a:?}");
        // Success means still on the fork 5 s after the scoop.
        assert_eq!(w.operator().fork_has_item(), a.success, "{a:?}");
        if a.success {
            successes += 1;
            let with = w.wrist_frame().rgb;
            assert_eq!(
                w.operator().remove_from_fork().as_deref(),
                Some("raw_carrot")
            );
            let without = w.wrist_frame().rgb;
            let diff = with
                .data
                .iter()
                .zip(&without.data)
                .filter(|(a, b)| a != b)
                .count();
            assert!(
                diff > 500,
                "an item on the fork is visible in the wrist camera ({diff} px)"
            );
            assert!(w.annotator().items().is_empty());
        }
    }
    assert!(successes >= 6, "{successes}/12 vertical carrot successes");

    let (w, _) = run("banana", 3, Primitive::Angled);
    let a = &w.experimenter_record().attempts[0];
    assert_eq!(a.primitive, Primitive::Angled);
    assert_eq!(a.label, Some(Primitive::Angled));
}

/// A skewer that comes down on the plate just beside an item (a thin pod the fork slid
/// past) is the experimenter's miss of that item; well away from every item it is a miss
/// of no item, and the item keeps 0 attempts.
#[test]
fn a_plate_hit_beside_an_item_is_a_miss_of_that_item() {
    let gap_of = |gap_m: f64| {
        let mut w = world_with("grape", 2);
        let it = w.annotator().items()[0].clone();
        let radius = it.size_m[0].max(it.size_m[1]) / 2.0;
        let xy = [it.position[0] + radius + gap_m, it.position[1]];
        let top = w.config().plate_surface_z + it.height_m;
        skewer(&mut w, xy, top, Primitive::Vertical);
        let rec = w.experimenter_record().clone();
        assert_eq!(rec.attempts.len(), 1, "{:?}", rec.attempts);
        let a = rec.attempts[0].clone();
        assert_eq!(a.outcome, Outcome::Failure(FailureMode::Miss), "{a:?}");
        assert_eq!(a.tines_inserted, 0, "the tines touched the grape: {a:?}");
        (a, it.id, w.annotator().items()[0].attempts)
    };
    let reach = SimConfig::default().miss_attribution_mm * 1e-3;
    let (beside, id, attempts) = gap_of(reach / 2.0);
    assert_eq!(beside.item, Some(id), "{beside:?}");
    assert_eq!(beside.food, "grape");
    assert_eq!(beside.label, Some(Primitive::Vertical));
    assert_eq!((beside.attempts_on_item, attempts), (1, 1));
    let (away, _, attempts) = gap_of(reach * 3.0);
    assert_eq!(away.item, None, "{away:?}");
    assert_eq!(
        (away.food.as_str(), away.attempts_on_item, attempts),
        ("", 0, 0)
    );
}

/// SPANet's open-loop skewer without a probe: from 5 cm above `xy`, the fork rolled by
/// `roll`, straight down at 0.17 m/s to `floor`, held there about a second, then back up.
fn skewer_down_to(w: &mut World, xy: [f64; 2], roll: f64, floor: f64) {
    let above = ForkPose {
        position: [xy[0], xy[1], floor + 0.05],
        roll,
        pitch: 0.0,
    };
    w.move_to(above, 0.3, 2.0, None);
    w.step_for(Duration::from_secs(2));
    let down = ForkPose {
        position: [xy[0], xy[1], floor],
        ..above
    };
    w.move_to(down, 0.17, 2.0, Some(ForceGuard { max_force_n: 30.0 }));
    w.step_for(Duration::from_millis(1300));
    w.move_to(above, 0.1, 2.0, None);
    w.step_for(Duration::from_secs(1));
}

/// A skewer that stops at its clearance above the plate (2 mm, as the skills' skewers
/// do) beside a 5 mm snow pea, its tines along the pod, touches neither the pod nor the
/// plate, yet the fork came down beside the pod below its top: the experimenter's miss of
/// the pod, judged once. Across the pod the outer tines graze its edge without pressing
/// it: a miss of the pod too. The same descent well away from every item, or one that
/// stops above the pod's top, is no attempt at all.
#[test]
fn a_skewer_that_comes_down_beside_a_pod_is_a_miss_of_the_pod() {
    let reach = SimConfig::default().miss_attribution_mm * 1e-3;
    let attempt_beside = |gap_m: f64, along: bool, floor_above_plate: f64| {
        let mut w = world_with("snow_pea", 4);
        let it = w.annotator().items()[0].clone();
        // Beside the pod's long side: its half-width plus the gap, across its axis; the
        // fork's tines (its y axis) along the pod or across it.
        let xy = item_point(&it, 0.0, it.size_m[1] / 2.0 + gap_m);
        let roll = if along {
            it.yaw - std::f64::consts::FRAC_PI_2
        } else {
            it.yaw
        };
        let plate_z = w.config().plate_surface_z;
        skewer_down_to(&mut w, xy, roll, plate_z + floor_above_plate);
        let rec = w.experimenter_record().clone();
        (rec.attempts, it.id, w.annotator().items()[0].attempts)
    };
    let (beside, id, attempts) = attempt_beside(reach / 2.0, true, 0.002);
    assert_eq!(beside.len(), 1, "judged once: {beside:?}");
    let a = &beside[0];
    assert_eq!(a.item, Some(id), "{a:?}");
    assert_eq!(a.outcome, Outcome::Failure(FailureMode::Miss), "{a:?}");
    assert_eq!(
        (a.food.as_str(), a.tines_inserted),
        ("snow_pea", 0),
        "{a:?}"
    );
    assert_eq!((a.attempts_on_item, attempts), (1, 1));
    assert!(a.peak_force_n < 1e-9, "touched something: {a:?}");

    let (grazed, _, attempts) = attempt_beside(reach / 2.0, false, 0.002);
    assert_eq!(grazed.len(), 1, "judged once: {grazed:?}");
    assert_eq!((grazed[0].item, attempts), (Some(id), 1), "{grazed:?}");
    let g = &grazed[0];
    assert!(
        g.peak_force_n > 0.0,
        "the tines across touched the pod: {g:?}"
    );
    assert!(
        matches!(
            g.outcome,
            Outcome::Failure(FailureMode::Miss | FailureMode::FailToPierce)
        ),
        "{g:?}"
    );

    let (away, _, attempts) = attempt_beside(reach * 3.0, true, 0.002);
    assert!(away.is_empty(), "no item near, no plate: {away:?}");
    assert_eq!(attempts, 0);
    let (high, _, attempts) = attempt_beside(reach / 2.0, true, 0.009);
    assert!(high.is_empty(), "stopped above the pod's top: {high:?}");
    assert_eq!(attempts, 0);
}

/// A skewer straight down on a thin pod that stops at its 2 mm clearance pushes on the
/// pod through the compliant fork but never reaches the force that breaks its skin: a
/// failure to pierce the pod (the paper's snow peas, "difficult to pierce"), not a
/// graze, and the pod stays on the plate.
#[test]
fn a_skewer_that_stops_on_a_thin_pod_fails_to_pierce_it() {
    let mut w = world_with("snow_pea", 4);
    let it = w.annotator().items()[0].clone();
    assert!(it.height_m < 0.0065, "a thin pod: {it:?}");
    let xy = item_point(&it, 0.0, 0.0);
    let plate_z = w.config().plate_surface_z;
    skewer_down_to(&mut w, xy, it.yaw, plate_z + 0.002);
    let rec = w.experimenter_record();
    assert_eq!(rec.attempts.len(), 1, "{:?}", rec.attempts);
    let a = &rec.attempts[0];
    assert_eq!(a.item, Some(it.id), "{a:?}");
    assert_eq!(a.tines_inserted, 0, "{a:?}");
    assert_eq!(
        a.outcome,
        Outcome::Failure(FailureMode::FailToPierce),
        "{a:?}"
    );
    assert!(!w.annotator().items()[0].on_fork);
}

/// A fork hovering below a tall item's top beside it (the probe's start 1 cm above a low
/// neighbour) and moving off sideways never came down: no attempt.
#[test]
fn a_fork_that_hovers_beside_an_item_makes_no_attempt() {
    let mut w = world_with("ice_cream_mochi", 1);
    let it = w.annotator().items()[0].clone();
    let plate_z = w.config().plate_surface_z;
    let xy = item_point(&it, 0.0, it.size_m[1] / 2.0 + 0.002);
    let z = plate_z + it.height_m * 0.6;
    // Far off to the side first, then sideways in at that height, and away again.
    let side = [xy[0], xy[1] + 0.06];
    let at = |p: [f64; 2]| ForkPose {
        position: [p[0], p[1], z],
        roll: 0.0,
        pitch: 0.0,
    };
    w.move_to(at(side), 0.3, 2.0, None);
    w.step_for(Duration::from_secs(1));
    w.move_to(at(xy), 0.05, 2.0, None);
    w.step_for(Duration::from_secs(2));
    w.move_to(at(side), 0.05, 2.0, None);
    w.step_for(Duration::from_secs(2));
    let rec = w.experimenter_record();
    assert!(rec.attempts.is_empty(), "{:?}", rec.attempts);
}

#[test]
fn failed_items_stay_and_operator_removes_after_three() {
    let cat = catalog();
    let plate = single_food_plate("raw_butternut_squash", &cat, 1);
    let mut fails = 0;
    for seed in 0..40 {
        let mut w = World::new(&cat, &plate, seed, SimConfig::default());
        for _ in 0..3 {
            let Some(it) = w.annotator().items().into_iter().find(|i| !i.on_fork) else {
                break;
            };
            let top = w.config().plate_surface_z + it.height_m;
            skewer(
                &mut w,
                [it.position[0], it.position[1]],
                top,
                Primitive::Angled,
            );
            if w.operator().fork_has_item() {
                break;
            }
        }
        let items = w.annotator().items();
        if items.len() == 1 && items[0].failed_attempts >= 3 {
            fails += 1;
            assert_eq!(w.experimenter_record().attempts.len(), 3);
            assert_eq!(
                w.operator().remove_failed_item().as_deref(),
                Some("raw_butternut_squash")
            );
            assert!(w.annotator().items().is_empty());
            break;
        }
    }
    assert!(
        fails >= 1,
        "angled on a hard item should fail three times for some seed"
    );
}

#[test]
fn annotator_labels_items_under_a_point() {
    let cat = catalog();
    let w = World::new(&cat, &plate("plate1", &cat), 3, SimConfig::default());
    for it in w.annotator().items() {
        let label = w.annotator().annotate_at(it.position);
        assert_eq!(label, Some(cat.get(&it.food).unwrap().label));
    }
    assert_eq!(w.annotator().annotate_at([0.0, 0.0, 0.0]), None);
}

fn scripted(seed: u64) -> (Vec<tines_sim::FtSample>, u64, u64, String) {
    let cat = catalog();
    let p = plate("plate1", &cat);
    let mut w = World::new(&cat, &p, seed, SimConfig::default());
    let it = w.annotator().items()[0].clone();
    let top = w.config().plate_surface_z + it.height_m;
    let _ = skewer(
        &mut w,
        [it.position[0], it.position[1]],
        top,
        Primitive::Vertical,
    );
    let ft = {
        let p0 = w.robot_state().pose;
        w.move_to(
            ForkPose {
                position: [p0.position[0], p0.position[1], p0.position[2] - 0.01],
                ..p0
            },
            0.1,
            1.0,
            None,
        );
        w.step_for(Duration::from_millis(300));
        w.drain_ft_samples()
    };
    let over = w.overhead_frame().rgb.hash();
    let wrist = w.wrist_frame().rgb.hash();
    (ft, over, wrist, format!("{:?}", w.experimenter_record()))
}

#[test]
fn same_seed_reproduces_bit_for_bit_and_other_seeds_differ() {
    let a = scripted(11);
    let b = scripted(11);
    assert_eq!(a, b);
    let c = scripted(12);
    assert_ne!(a.0, c.0);
    assert_ne!(a.1, c.1);
    assert_ne!(a.2, c.2);
}

#[test]
fn ft_stream_holds_its_rate() {
    for rate in [1000.0, 7000.0, 2500.0] {
        let cat = catalog();
        let p = plate("plate1", &cat);
        let cfg = SimConfig {
            ft_rate_hz: rate,
            ..SimConfig::default()
        };
        let mut w = World::new(&cat, &p, 1, cfg);
        w.step_to(Duration::from_secs(1));
        let s = w.drain_ft_samples();
        assert_eq!(
            s.len(),
            rate as usize,
            "samples in one simulated second at {rate} Hz"
        );
        assert_eq!(w.ft_rate_hz(), rate as u64);
        let period = 1e9 / rate;
        for pair in s.windows(2) {
            let dt = (pair[1].t - pair[0].t).as_nanos() as f64;
            assert!((dt - period).abs() <= 1.0, "spacing {dt} ns at {rate} Hz");
        }
        assert_eq!(s.last().unwrap().t, Duration::from_secs(1));
        w.step_to(Duration::from_millis(1500));
        assert_eq!(w.drain_ft_samples().len(), rate as usize / 2);
    }
}

#[test]
fn tare_zeroes_and_tilt_moves_tool_weight() {
    let mut w = world_with("grape", 1);
    w.step_for(Duration::from_millis(20));
    let raw = w.drain_ft_samples();
    assert!(
        raw.last().unwrap().force_magnitude() > 0.3,
        "untared reading includes bias and tool weight"
    );
    w.tare_ft();
    w.step_for(Duration::from_millis(100));
    let s = w.drain_ft_samples();
    let mean: f64 = s.iter().map(|x| x.force[2]).sum::<f64>() / s.len() as f64;
    assert!(mean.abs() < 0.05, "tared mean {mean}");
    let p = w.robot_state().pose;
    w.move_to(ForkPose { pitch: 1.2, ..p }, 0.1, 2.0, None);
    w.step_for(Duration::from_secs(1));
    w.drain_ft_samples();
    w.step_for(Duration::from_millis(50));
    let s = w.drain_ft_samples();
    assert!(
        s.last().unwrap().force_magnitude() > 0.2,
        "tilting moves the tool weight between axes"
    );
}

#[test]
fn fork_shift_is_invisible_in_pose_but_visible_in_wrist_image() {
    let cfg = SimConfig {
        fork_drift_mm: 2.0,
        ..SimConfig::default()
    };
    let cat: Catalog = catalog();
    let p: Plate = single_food_plate("raw_carrot", &cat, 1);
    let mut w = World::new(&cat, &p, 4, cfg);
    let before = w.wrist_frame().rgb;
    let pose0 = w.robot_state().pose;
    let it = w.annotator().items()[0].clone();
    let top = w.config().plate_surface_z + it.height_m;
    skewer(
        &mut w,
        [it.position[0], it.position[1]],
        top,
        Primitive::Vertical,
    );
    w.operator().remove_from_fork();
    w.move_to(pose0, 0.3, 2.0, None);
    w.step_for(Duration::from_secs(2));
    assert_eq!(w.robot_state().pose, pose0);
    let shift = w.annotator().fork_shift();
    assert!(shift[0].abs() + shift[1].abs() > 0.0);
    let after = w.wrist_frame().rgb;
    assert_ne!(
        before.hash(),
        after.hash(),
        "the tines moved in the wrist image"
    );
    assert_eq!(w.post_contact_image(&after).width, 200);
}
