//! Detection recall and precision against the simulated world's annotation.
//!
//! ```sh
//! cargo run --release -p tines-sim --example detect_eval -- \
//!     --seeds 1000..1050 config/plates/plate{1,2,3,4,5,6}.yaml plugins/sim/examples/detect_plates/*.yaml
//! ```
//!
//! For each plate and seed: a fresh world, the fork parked out of view as the trees park
//! it, one overhead frame, the detector on it (sensor data only), then the ground truth
//! read from the world's annotator here, in the measuring tool, never in a node. A
//! detection is a true positive when its skewering point (the pixel `SkeweringPose` would
//! skewer) lies on an item no earlier detection claimed; a second detection on the same
//! item, or one on bare plate, is a false positive; an item no detection claims is missed
//! (two touching items merged into one detection leave one of them missed).
//! `--detector colour` measures the previous colour-threshold detector instead.

use std::path::PathBuf;

use tines_sdk::services::Intrinsics;
use tines_sim::{Catalog, ForkPose, Plate, SimConfig, World};
// The skills plugin's detector, its own source compiled in here: the skills never depend
// on the simulator (tests/plugin.rs checks), and the ground truth lives on this side.
#[allow(dead_code)]
#[path = "../../skills/src/detection.rs"]
mod detection;
// (Lints that exempt a library's public API apply to a private module.)
#[allow(dead_code, clippy::wrong_self_convention)]
#[path = "../../skills/src/vision.rs"]
mod vision;

use detection::{detect_depth, DepthParams};
use vision::{Geometry, Rgb, SegParams};

struct Tally {
    items: usize,
    tp: usize,
    fp: usize,
    frames: usize,
    perfect: usize,
    secs: f64,
}

fn main() -> Result<(), String> {
    let mut seeds = 1000u64..1050;
    let mut colour = false;
    let mut plates = Vec::new();
    let mut foods = PathBuf::from("config/foods.yaml");
    let mut dump: Option<PathBuf> = None;
    let mut params = DepthParams::default();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seeds" => {
                let v = args.next().ok_or("--seeds needs A..B")?;
                let (lo, hi) = v.split_once("..").ok_or("--seeds needs A..B")?;
                seeds = lo.parse().map_err(|_| "bad --seeds")?
                    ..hi.parse().map_err(|_| "bad --seeds")?;
            }
            "--detector" => colour = args.next().as_deref() == Some("colour"),
            "--dump" => dump = Some(PathBuf::from(args.next().ok_or("--dump needs a folder")?)),
            "--split" => {
                params.split_mm = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .ok_or("--split needs mm")?
            }
            "--height-weight" => {
                params.height_weight = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .ok_or("--height-weight needs a number")?
            }
            "--min-height" => {
                params.min_height = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .ok_or("--min-height needs m")?
            }
            "--foods" => foods = PathBuf::from(args.next().ok_or("--foods needs a file")?),
            _ => plates.push(PathBuf::from(a)),
        }
    }
    let catalog = Catalog::load(&foods).map_err(|e| e.to_string())?;
    println!("| plate | items | found | recall | precision | frames all found | CPU ms/frame |");
    println!("|---|---|---|---|---|---|---|");
    let mut all = Tally {
        items: 0,
        tp: 0,
        fp: 0,
        frames: 0,
        perfect: 0,
        secs: 0.0,
    };
    for path in &plates {
        let plate = Plate::load(path, &catalog).map_err(|e| e.to_string())?;
        let mut t = Tally {
            items: 0,
            tp: 0,
            fp: 0,
            frames: 0,
            perfect: 0,
            secs: 0.0,
        };
        for seed in seeds.clone() {
            let (tp, fp, n, secs) =
                one_frame(&catalog, &plate, seed, colour, &params, dump.as_deref())?;
            t.items += n;
            t.tp += tp;
            t.fp += fp;
            t.frames += 1;
            t.perfect += usize::from(tp == n && fp == 0);
            t.secs += secs;
            if tp < n || fp > 0 {
                eprintln!("{} seed {seed}: {tp}/{n} found, {fp} false", plate.name);
            }
        }
        row(&plate.name, &t);
        all.items += t.items;
        all.tp += t.tp;
        all.fp += t.fp;
        all.frames += t.frames;
        all.perfect += t.perfect;
        all.secs += t.secs;
    }
    row("**all**", &all);
    Ok(())
}

fn row(name: &str, t: &Tally) {
    println!(
        "| {name} | {} | {} | {:.1}% | {:.1}% | {}/{} | {:.2} |",
        t.items,
        t.tp,
        100.0 * t.tp as f64 / t.items.max(1) as f64,
        100.0 * t.tp as f64 / (t.tp + t.fp).max(1) as f64,
        t.perfect,
        t.frames,
        1e3 * t.secs / t.frames.max(1) as f64
    );
}

/// (true positives, false positives, items, detector seconds) on one seeded plate.
fn one_frame(
    catalog: &Catalog,
    plate: &Plate,
    seed: u64,
    colour: bool,
    params: &DepthParams,
    dump: Option<&std::path::Path>,
) -> Result<(usize, usize, usize, f64), String> {
    let mut world = World::new(catalog, plate, seed, SimConfig::default());
    // Park the fork where the trees park it (trees/common/acquire.yaml, `park`).
    world.move_to(
        ForkPose {
            position: [0.32, 0.22, 0.15],
            roll: 0.0,
            pitch: 0.0,
        },
        0.3,
        1.0,
        None,
    );
    world.step_for(std::time::Duration::from_secs(3));
    let f = world.overhead_frame();
    let (w, h) = (f.rgb.width as usize, f.rgb.height as usize);
    let img = Rgb::new(w, h, &f.rgb.data)?;
    let geo = Geometry {
        depth: &f.depth.data,
        k: Intrinsics {
            fx: f.intrinsics.fx,
            fy: f.intrinsics.fy,
            cx: f.intrinsics.cx,
            cy: f.intrinsics.cy,
            width: w as u32,
            height: h as u32,
        },
        cam_to_robot: f.extrinsics,
    };
    let t0 = cpu_seconds();
    let points: Vec<u32> = if colour {
        let scene = vision::segment(&img, Some(&geo), &SegParams::default())?;
        vision::detect(&scene, SegParams::default().min_area)
            .iter()
            .filter_map(|d| {
                let px = vision::item_pixels(&scene, d);
                let m = vision::moments(&px, w)?;
                vision::nearest_pixel(&px, w, m.cu, m.cv)
            })
            .collect()
    } else {
        let scene = detect_depth(&img, &geo, params)?;
        if let Some(dir) = dump {
            // The frame with each item's pixels tinted and its skewering point marked.
            let mut out = f.rgb.clone();
            for (k, s) in scene.segments.iter().enumerate() {
                let c = [
                    (k * 97 % 255) as u8,
                    (k * 57 % 255) as u8,
                    255 - (k * 31 % 255) as u8,
                ];
                for &i in &s.pixels {
                    let px = &mut out.data[3 * i as usize..3 * i as usize + 3];
                    for (o, c) in px.iter_mut().zip(c) {
                        *o = ((*o as u16 + c as u16) / 2) as u8;
                    }
                }
                if let Some(i) = s.skewering_pixel(w) {
                    out.data[3 * i as usize..3 * i as usize + 3].copy_from_slice(&[255, 0, 0]);
                }
            }
            std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
            out.write_png(dir.join(format!("{}-s{seed}.png", plate.name)))
                .map_err(|e| e.to_string())?;
        }
        scene
            .segments
            .iter()
            .filter_map(|s| s.skewering_pixel(w))
            .collect()
    };
    let secs = cpu_seconds() - t0;
    // Ground truth, in the measuring tool only.
    let truth = world.annotator();
    let n = truth.items().len();
    let mut claimed = std::collections::HashSet::new();
    let (mut tp, mut fp) = (0, 0);
    for i in points {
        let on = geo
            .point(i as usize, w)
            .and_then(|q| truth.item_at([q.x, q.y, q.z]))
            .map(|it| it.id);
        match on {
            Some(id) if claimed.insert(id) => tp += 1,
            _ => fp += 1,
        }
    }
    Ok((tp, fp, n, secs))
}

/// CPU time this thread has run, s (Linux: /proc/thread-self/schedstat), so that the
/// figure does not count time other processes took on a shared machine.
fn cpu_seconds() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map(|ns| ns * 1e-9)
        .unwrap_or(f64::NAN)
}
