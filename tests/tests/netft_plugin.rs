//! The Net F/T driver as a plugin service, against the fake sensor on loopback: a node
//! of another plugin reads it through the ForceTorque interface, and a stalled stream
//! makes that node fail instead of trusting stale data.

use std::time::Duration;

use tines_engine::{Status, TreeSource};
use tines_host::{Session, SessionOptions};
use tines_netft::fake::{FakeConfig, FakeNetFt};
use tines_tests::write_files;

#[test]
fn probe_style_node_reads_the_fake_net_ft_and_fails_on_a_stall() {
    // 2 N along z, as a resting fork might read.
    let fake = FakeNetFt::spawn(
        FakeConfig::default()
            .with_rate(1000.0)
            .with_signal(|_| [0.0, 0.0, 2.0, 0.0, 0.0, 0.0]),
    );
    let cfg = format!(
        "plugins:\n  - {:?}\n  - {:?}\nservices:\n  ft:\n    type: NetFt\n    config: {{ address: \"{}\", stall_timeout: \"100ms\" }}\n",
        tines_tests::built_plugin("tines_netft").display().to_string(),
        tines_tests::built_plugin("tines_test_plugin").display().to_string(),
        fake.addr()
    );
    let cfg = write_files("netft", &[("netft.yaml", cfg.as_bytes())]);
    let session = Session::open(
        &SessionOptions {
            config: Some(cfg),
            ..Default::default()
        },
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let tree = write_files(
        "netft-tree",
        &[(
            "t.yaml",
            b"trees:\n  t:\n    ReadForce: {sensor: ft, n: 50, mean: \"{f}\"}\n",
        )],
    );
    let mut l = session
        .compile(TreeSource::read(&tree))
        .unwrap_or_else(|e| panic!("{e}"));
    // Let the stream start (the driver retries start until data flows).
    let mut ok = false;
    for i in 0..20 {
        if session.tick(&mut l.tree, Duration::from_millis(50 * i)) == Status::Success {
            ok = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(ok, "samples arrive through the plugin");
    let f = l
        .tree
        .blackboard()
        .get_by_name("f")
        .unwrap()
        .as_f64()
        .unwrap();
    assert!((f - 2.0).abs() < 1e-3, "counts converted to newtons: {f}");
    fake.stall(Duration::from_millis(600));
    std::thread::sleep(Duration::from_millis(250));
    assert_eq!(
        session.tick(&mut l.tree, Duration::from_secs(2)),
        Status::Failure,
        "a stalled sensor fails the node"
    );
    let stats = l
        .tree
        .node_stats()
        .find(|(_, ty, _)| *ty == "ReadForce")
        .unwrap()
        .2;
    assert!(stats.failure >= 1);
    // Shutting the session down (as every end of `tines run` does, signals included)
    // sends stop-streaming: the sensor does not keep streaming at a dead host.
    std::thread::sleep(Duration::from_millis(500));
    assert!(fake.stats().streaming, "streaming again after the stall");
    drop(l);
    drop(session);
    let until = std::time::Instant::now() + Duration::from_secs(2);
    while fake.stats().streaming && std::time::Instant::now() < until {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        !fake.stats().streaming,
        "the driver told the sensor to stop"
    );
}
