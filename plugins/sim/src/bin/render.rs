//! `tines-sim-render`: writes overhead RGB, depth and a wrist image of a seeded plate.
//!
//! Why: looking at the pictures is the quickest review of the catalog's colours, sizes and
//! textures and of the cameras' placement.

use std::path::PathBuf;
use std::process::ExitCode;
use tines_sim::{Catalog, ForkPose, Plate, SimConfig, World};

fn usage() -> ExitCode {
    eprintln!("usage: tines-sim-render --plate FILE --seed N --out DIR [--foods FILE]");
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let mut plate = None;
    let mut seed = 0u64;
    let mut out = None;
    let mut foods = PathBuf::from("config/foods.yaml");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut val = || args.next();
        match a.as_str() {
            "--plate" => plate = val().map(PathBuf::from),
            "--seed" => match val().and_then(|s| s.parse().ok()) {
                Some(s) => seed = s,
                None => return usage(),
            },
            "--out" => out = val().map(PathBuf::from),
            "--foods" => match val() {
                Some(f) => foods = PathBuf::from(f),
                None => return usage(),
            },
            "-h" | "--help" => return usage(),
            _ => return usage(),
        }
    }
    let (Some(plate), Some(out)) = (plate, out) else {
        return usage();
    };
    let catalog = match Catalog::load(&foods) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let plate = match Plate::load(&plate, &catalog) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    if let Err(e) = std::fs::create_dir_all(&out) {
        eprintln!("error: cannot create {}: {e}", out.display());
        return ExitCode::FAILURE;
    }
    let mut world = World::new(&catalog, &plate, seed, SimConfig::default());
    let over = world.overhead_frame();
    // Hover the fork 4 cm above the first item, as before a probe.
    let items = world.annotator().items();
    if let Some(first) = items.first() {
        let z = world.config().plate_surface_z + first.height_m + 0.04;
        world.move_to(
            ForkPose {
                position: [first.position[0], first.position[1], z],
                roll: 0.3,
                pitch: 0.0,
            },
            0.3,
            1.0,
            None,
        );
        world.step_for(std::time::Duration::from_secs(2));
    }
    let wrist = world.wrist_frame();
    let post = world.post_contact_image(&wrist.rgb);
    let res = (|| -> std::io::Result<()> {
        over.rgb.write_png(out.join("overhead_rgb.png"))?;
        over.depth.write_png_mm(out.join("overhead_depth_mm.png"))?;
        let far = world.config().overhead.position[2] as f32
            - world.config().plate_surface_z as f32
            + 0.015;
        over.depth
            .colourise(far - 0.06, far)
            .write_png(out.join("overhead_depth_colour.png"))?;
        wrist.rgb.write_png(out.join("wrist_rgb.png"))?;
        post.write_png(out.join("wrist_post_contact_200.png"))?;
        Ok(())
    })();
    if let Err(e) = res {
        eprintln!("error: writing images: {e}");
        return ExitCode::FAILURE;
    }
    for it in &items {
        println!(
            "item {:2} {:<24} label={:?} at ({:.3}, {:.3})",
            it.id, it.food, it.label, it.position[0], it.position[1]
        );
    }
    println!("wrote {}", out.display());
    ExitCode::SUCCESS
}
