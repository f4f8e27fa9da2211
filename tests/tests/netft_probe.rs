//! Issue 8's end-to-end check: the skills' Probe node, unchanged, against the Net F/T
//! driver with the fake sensor as its force/torque source. The robot and cameras come
//! from the simulated world; only the `ft` service is swapped, by config.

use std::time::Duration;

use tines_engine::run::{RunOptions, RunOutcome};
use tines_engine::{Status, TreeSource};
use tines_host::{Session, SessionOptions};
use tines_netft::fake::{FakeConfig, FakeNetFt};

#[test]
fn probe_runs_unchanged_against_the_fake_net_ft() {
    let _ = tracing_subscriber::fmt()
        .with_test_writer()
        .with_env_filter("warn")
        .try_init();
    let root = tines_tests::workspace_root();
    // The fake knows nothing of the robot, so it "touches" periodically: 0 N for 0.6 s,
    // then 3 N for 0.4 s. Whenever the probe tares, the next step is a 3 N contact, and
    // it comes within the probe's travel (slowed to 0.02 m/s here so that its 2 cm take
    // longer than the fake's 0.6 s of no contact).
    let fake = FakeNetFt::spawn(FakeConfig::default().with_rate(1000.0).with_signal(|t| {
        [
            0.0,
            0.0,
            if t % 1.0 > 0.6 { 3.0 } else { 0.0 },
            0.0,
            0.0,
            0.0,
        ]
    }));
    let sim = std::fs::read_to_string(root.join("config/sim.yaml")).unwrap();
    // config/netft.yaml's service, pointed at the fake, in place of the simulated sensor.
    let netft = std::fs::read_to_string(root.join("config/netft.yaml")).unwrap();
    assert!(netft.contains("type: NetFt"));
    let mut cfg = String::new();
    let mut skip = false;
    for line in sim.lines() {
        if line.starts_with("  ft:") {
            skip = true;
            cfg.push_str(&format!("  ft:\n    type: NetFt\n    config: {{ address: \"{}\", stall_timeout: \"200ms\" }}\n", fake.addr()));
            continue;
        }
        if skip
            && (line.starts_with("    ")
                || line.trim().is_empty()
                || line.trim_start().starts_with('#'))
        {
            continue;
        }
        skip = false;
        cfg.push_str(line);
        cfg.push('\n');
    }
    cfg = cfg.replacen("plugins: [sim]", "plugins: [sim, netft]", 1);
    let dir = tines_tests::scratch_dir("netft-probe");
    let cfg_path = dir.join("sim_netft.yaml");
    std::fs::write(
        &cfg_path,
        cfg.replace(
            "foods: foods.yaml",
            &format!(
                "foods: {:?}",
                root.join("config/foods.yaml").display().to_string()
            ),
        )
        .replace(
            "plate: plates/plate1.yaml",
            &format!(
                "plate: {:?}",
                root.join("config/plates/plate4.yaml").display().to_string()
            ),
        ),
    )
    .unwrap();
    let tree = dir.join("probe.yaml");
    std::fs::write(
        &tree,
        "plugins: [skills]\ntrees:\n  t:\n    Sequence:\n      - Detect: {items: \"{items}\", first: \"{item}\"}\n      - SkeweringPose: {item: \"{item}\", pose: \"{pose}\"}\n      - MoveTo: {pose: \"{pose}\", height: 0.012}\n      - Probe: {pose: \"{pose}\", speed: 0.02, force_window: \"{forces}\", peak_force: \"{peak}\"}\n      - Log: {message: \"force window\", value: \"{forces}\"}\n",
    )
    .unwrap();
    let exe_dir = tines_tests::build_dir();
    let source = TreeSource::read(&tree);
    let opts = SessionOptions {
        config: Some(cfg_path),
        plugin_path: vec![exe_dir],
        overrides: vec![("services.world.config.print_summary".into(), "false".into())],
        ..Default::default()
    };
    let session = Session::open(&opts, Some(&source)).unwrap_or_else(|e| panic!("{e}"));
    let mut l = session.compile(source).unwrap_or_else(|e| panic!("{e}"));
    // Real time: the fake streams on the wall clock.
    let report = session
        .run(
            &mut l.tree,
            &RunOptions {
                rate_hz: 100.0,
                simulated_time: false,
                max_ticks: Some(1500),
                ..Default::default()
            },
        )
        .unwrap();
    let failed: Vec<String> = l
        .tree
        .node_stats()
        .filter(|(_, _, st)| st.failure > 0)
        .map(|(p, _, _)| p.to_string())
        .collect();
    assert_eq!(
        report.outcome,
        RunOutcome::Finished(Status::Success),
        "the probe finds contact through the Net F/T; failed: {failed:?}"
    );
    let w = l
        .tree
        .blackboard()
        .get_by_name("forces")
        .unwrap()
        .as_tensor()
        .unwrap()
        .clone();
    let v = w.as_f32().unwrap();
    assert_eq!(v.len(), 26, "26 samples of 1 kHz force magnitude");
    assert!(
        v.iter().all(|f| (f - 3.0).abs() < 0.05),
        "the window is the fake's 3 N: {v:?}"
    );
    assert!(fake.stats().sent > 0);
    let _ = Duration::ZERO;
}
