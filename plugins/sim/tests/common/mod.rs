#![allow(dead_code)]
use std::path::PathBuf;
use std::time::Duration;
use tines_sim::{Catalog, ForceGuard, ForkPose, Plate, SimConfig, World};

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn catalog() -> Catalog {
    Catalog::load(root().join("config/foods.yaml")).expect("catalog loads")
}

pub fn plate(name: &str, cat: &Catalog) -> Plate {
    Plate::load(root().join(format!("config/plates/{name}.yaml")), cat).expect("plate loads")
}

/// A plate holding only `food`.
pub fn single_food_plate(food: &str, cat: &Catalog, n: usize) -> Plate {
    let text = format!("name: test\nitems: {n}\nfoods:\n  - {{food: {food}, count: {n}}}\n");
    Plate::from_yaml_str(&text, "test.yaml", cat).expect("test plate")
}

pub const PROBE_SPEED: f64 = 0.2;

/// Moves above `xy` at `hover` m over the plate, tares, then descends at `speed` to `z_end`.
/// Returns the force-magnitude trace sampled during the descent, with timestamps.
pub fn descend(
    world: &mut World,
    xy: [f64; 2],
    top_z: f64,
    z_end: f64,
    speed: f64,
    guard: Option<ForceGuard>,
) -> Vec<(Duration, f64)> {
    descend_rolled(world, xy, 0.0, top_z, z_end, speed, guard)
}

/// [`descend`] with the fork rolled by `roll` (rad) about the vertical.
pub fn descend_rolled(
    world: &mut World,
    xy: [f64; 2],
    roll: f64,
    top_z: f64,
    z_end: f64,
    speed: f64,
    guard: Option<ForceGuard>,
) -> Vec<(Duration, f64)> {
    let start = ForkPose {
        position: [xy[0], xy[1], top_z + 0.01],
        roll,
        pitch: 0.0,
    };
    world.move_to(start, 0.3, 2.0, None);
    world.step_for(Duration::from_secs_f64(1.0 + roll.abs() / 2.0));
    world.step_for(Duration::from_millis(50));
    world.tare_ft();
    world.drain_ft_samples();
    let end = ForkPose {
        position: [xy[0], xy[1], z_end],
        roll,
        pitch: 0.0,
    };
    world.move_to(end, speed, 2.0, guard);
    let dur = ((top_z + 0.01 - z_end) / speed * 1000.0) as u64 + 30;
    world.step_for(Duration::from_millis(dur));
    world
        .drain_ft_samples()
        .iter()
        .map(|s| (s.t, s.force_magnitude()))
        .collect()
}

/// The 26 samples starting at the first one above `thresh`.
pub fn contact_window(trace: &[(Duration, f64)], thresh: f64) -> Vec<f64> {
    let k = trace
        .iter()
        .position(|s| s.1 > thresh)
        .expect("contact found");
    trace[k..(k + 26).min(trace.len())]
        .iter()
        .map(|s| s.1)
        .collect()
}

/// The paper's probe as the skills' `Probe` runs it: from 1 cm above `top_z`, descend at
/// 0.2 m/s until contact and keep pressing (to 6 mm below the top, or until the tared
/// force passes 10 N) while the 26 samples after contact onset (two successive samples
/// above 0.25 N) come in. Returns the window.
pub fn paper_probe(world: &mut World, xy: [f64; 2], top_z: f64) -> Vec<f64> {
    paper_probe_rolled(world, xy, 0.0, top_z)
}

/// [`paper_probe`] with the fork rolled by `roll` (rad).
pub fn paper_probe_rolled(world: &mut World, xy: [f64; 2], roll: f64, top_z: f64) -> Vec<f64> {
    let trace = descend_rolled(
        world,
        xy,
        roll,
        top_z,
        top_z - 0.006,
        PROBE_SPEED,
        Some(ForceGuard { max_force_n: 10.0 }),
    );
    let m: Vec<f64> = trace.iter().map(|s| s.1).collect();
    let o = m
        .windows(2)
        .position(|w| w[0] > 0.25 && w[1] > 0.25)
        .expect("contact found");
    m[o..(o + 26).min(m.len())].to_vec()
}

/// Robot-frame point at item-frame (u, v) of an item.
pub fn item_point(it: &tines_sim::ItemTruth, u: f64, v: f64) -> [f64; 2] {
    let (s, c) = it.yaw.sin_cos();
    [
        it.position[0] + c * u - s * v,
        it.position[1] + s * u + c * v,
    ]
}

pub fn world_with(food: &str, seed: u64) -> World {
    let cat = catalog();
    let plate = single_food_plate(food, &cat, 1);
    World::new(&cat, &plate, seed, SimConfig::default())
}
