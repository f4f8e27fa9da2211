//! Prints what the F/T driver receives for a few seconds: `cargo run --example ft_probe -- DOMAIN TOPIC`.
use std::time::Duration;
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let yaml = format!(
        "link: {{ domain_id: {} }}\ntopic: {}\nqos: {{ reliability: best_effort, depth: 100 }}\n",
        args.get(1).map_or("0", |s| s.as_str()),
        args.get(2).map_or("/ft/wrench", |s| s.as_str())
    );
    let cfg: tines_ros2::config::FtConfig = serde_saphyr::from_str(&yaml)?;
    let d = tines_ros2::FtDriver::start(cfg)?;
    for _ in 0..5 {
        std::thread::sleep(Duration::from_secs(1));
        println!("{:?} {:?} {:?}", d.health(), d.stats(), d.latest());
    }
    Ok(())
}
