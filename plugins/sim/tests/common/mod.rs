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
    let start = ForkPose {
        position: [xy[0], xy[1], top_z + 0.01],
        roll: 0.0,
        pitch: 0.0,
    };
    world.move_to(start, 0.3, 2.0, None);
    world.step_for(Duration::from_secs(1));
    world.step_for(Duration::from_millis(50));
    world.tare_ft();
    world.drain_ft_samples();
    let end = ForkPose {
        position: [xy[0], xy[1], z_end],
        roll: 0.0,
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

pub fn world_with(food: &str, seed: u64) -> World {
    let cat = catalog();
    let plate = single_food_plate(food, &cat, 1);
    World::new(&cat, &plate, seed, SimConfig::default())
}
