//! Calibration aid: the paper's probe (descend at 0.2 m/s from 1 cm above the item until
//! contact, keep pressing to 6 mm below the top or 10 N) on many items of each food, at
//! skewering points spread over the footprint; prints the 26-sample window's peak force
//! per food (10th, 50th, 90th percentile) and the fraction that reads above 3 N.
//!
//! `cargo run --release -p tines-sim --example probe_stats [N]`

use std::path::PathBuf;
use std::time::Duration;
use tines_sim::rng::Rng;
use tines_sim::{Catalog, ForceGuard, ForkPose, Plate, SimConfig, World};

fn main() {
    let n: u64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(40);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let cat = Catalog::load(root.join("config/foods.yaml")).expect("catalog");
    // A food name as the second argument prints that food's windows instead.
    let only = std::env::args().nth(2);
    println!(
        "{:<24} {:>6} {:>6} {:>6} {:>7}",
        "food", "p10", "p50", "p90", ">3N"
    );
    for food in &cat.foods {
        if only.as_ref().is_some_and(|o| *o != food.name) {
            continue;
        }
        let text = format!(
            "name: t\nitems: 1\nfoods:\n  - {{food: {}, count: 1}}\n",
            food.name
        );
        let plate = Plate::from_yaml_str(&text, "t.yaml", &cat).expect("plate");
        let mut peaks = Vec::new();
        for seed in 0..n {
            let mut w = World::new(&cat, &plate, seed, SimConfig::default());
            let it = w.annotator().items()[0].clone();
            let mut rng = Rng::stream(seed, "probe-stats");
            // Where a mask centroid lands (a floret's wide head pulls it ~6% of the
            // length towards the head), give or take the servo's few millimetres.
            let (s, c) = it.yaw.sin_cos();
            let u = 0.06 * it.size_m[0] + rng.range(-0.003, 0.003);
            let v = rng.range(-0.003, 0.003);
            let xy = [
                it.position[0] + c * u - s * v,
                it.position[1] + s * u + c * v,
            ];
            let top = w.config().plate_surface_z + it.height_m;
            let start = ForkPose {
                position: [xy[0], xy[1], top + 0.01],
                roll: 0.0,
                pitch: 0.0,
            };
            w.move_to(start, 0.3, 2.0, None);
            w.step_for(Duration::from_millis(1100));
            w.tare_ft();
            w.drain_ft_samples();
            let end = ForkPose {
                position: [xy[0], xy[1], top - 0.01],
                roll: 0.0,
                pitch: 0.0,
            };
            w.move_to(end, 0.2, 2.0, Some(ForceGuard { max_force_n: 10.0 }));
            w.step_for(Duration::from_millis(200));
            let m: Vec<f64> = w
                .drain_ft_samples()
                .iter()
                .map(|s| s.force_magnitude())
                .collect();
            let Some(o) = m.windows(2).position(|p| p[0] > 0.25 && p[1] > 0.25) else {
                continue;
            };
            let win = &m[o..(o + 26).min(m.len())];
            if only.is_some() {
                let cells: Vec<String> =
                    win.iter().step_by(2).map(|f| format!("{f:4.1}")).collect();
                println!("  h {:4.1} mm  {}", it.height_m * 1e3, cells.join(" "));
            }
            peaks.push(win.iter().cloned().fold(0.0, f64::max));
        }
        peaks.sort_by(f64::total_cmp);
        let q = |f: f64| peaks[((peaks.len() - 1) as f64 * f) as usize];
        let hi = peaks.iter().filter(|p| **p > 3.0).count() as f64 / peaks.len() as f64;
        println!(
            "{:<24} {:>6.2} {:>6.2} {:>6.2} {:>7.2}  {:?}",
            food.name,
            q(0.1),
            q(0.5),
            q(0.9),
            hi,
            food.label
        );
    }
}
