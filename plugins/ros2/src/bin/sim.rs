//! The simulated feeding cell as ROS 2 topics (see `tines_ros2::sim_bridge`):
//!
//!   tines-ros2-sim [--plate config/plates/plate1.yaml] [--foods config/foods.yaml]
//!                  [--seed N] [--items K] [--domain-id N] [--camera-hz 10]
//!
//! then, in another shell: `tines run trees/hapticvis.yaml --config config/ros2.yaml`.
//! Ctrl-C, SIGTERM or SIGHUP stops it and prints `items acquired / total attempts`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use tines_ros2::sim_bridge::{run, SimBridgeOptions};

fn fail(msg: &str) -> ! {
    eprintln!("tines-ros2-sim: {msg}");
    std::process::exit(2)
}

fn main() {
    let mut o = SimBridgeOptions {
        foods: "config/foods.yaml".into(),
        plate: "config/plates/plate1.yaml".into(),
        seed: 0,
        items: None,
        domain_id: 0,
        camera_hz: 10.0,
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let v = args
            .next()
            .unwrap_or_else(|| fail(&format!("{a} needs a value")));
        let num = |what: &str| -> f64 {
            v.parse()
                .unwrap_or_else(|_| fail(&format!("{a}: expected {what}, got `{v}`")))
        };
        match a.as_str() {
            "--plate" => o.plate = v.clone().into(),
            "--foods" => o.foods = v.clone().into(),
            "--seed" => o.seed = num("a whole number") as u64,
            "--items" => o.items = Some(num("a whole number") as usize),
            "--domain-id" => o.domain_id = num("0 to 232") as u16,
            "--camera-hz" => o.camera_hz = num("a rate in Hz"),
            _ => fail(&format!("unknown flag {a}")),
        }
    }
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    if let Err(e) = ctrlc::set_handler(move || s.store(true, Ordering::SeqCst)) {
        fail(&format!("cannot handle signals: {e}"));
    }
    match run(&o, &stop) {
        Ok(r) => println!(
            "items acquired / total attempts: {}/{}; items left on the plate: {}; {:.1} s simulated",
            r.summary.0, r.summary.1, r.items_left, r.sim_seconds
        ),
        Err(e) => fail(&e.to_string()),
    }
}
