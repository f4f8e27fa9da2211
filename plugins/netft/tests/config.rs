//! The configuration as it will be read from YAML.

use std::time::Duration;

use tines_netft::{HttpCalibrationConfig, NetFtConfig};

fn parse(yaml: &str) -> Result<NetFtConfig, String> {
    serde_saphyr::from_str::<NetFtConfig>(yaml).map_err(|e| e.to_string())
}

#[test]
fn minimal_yaml_uses_documented_defaults() {
    let c = parse("address: 192.168.1.1\n").unwrap();
    assert_eq!(c, NetFtConfig::new("192.168.1.1:49152".parse().unwrap()));
    c.validate().unwrap();
}

#[test]
fn full_yaml() {
    let c = parse(
        "address: 10.0.0.5:5000\n\
         bind: 10.0.0.2:0\n\
         counts_per_force: 1000000\n\
         counts_per_torque: 1000.5\n\
         stall_timeout: 50ms\n\
         start_retries: 2\n\
         start_retry_interval: 0.5s\n\
         channel_capacity: 64\n\
         http_calibration:\n\
        \x20 port: 8080\n\
        \x20 timeout: 250ms\n",
    )
    .unwrap();
    assert_eq!(
        c,
        NetFtConfig {
            address: "10.0.0.5:5000".parse().unwrap(),
            bind: Some("10.0.0.2:0".parse().unwrap()),
            counts_per_force: 1_000_000.0,
            counts_per_torque: 1000.5,
            stall_timeout: Duration::from_millis(50),
            start_retries: 2,
            start_retry_interval: Duration::from_millis(500),
            channel_capacity: 64,
            http_calibration: Some(HttpCalibrationConfig {
                port: 8080,
                path: "/netftapi2.xml".into(),
                timeout: Duration::from_millis(250),
            }),
        }
    );
}

#[test]
fn empty_http_section_means_all_defaults() {
    let c = parse("address: 127.0.0.1\nhttp_calibration: {}\n").unwrap();
    assert_eq!(c.http_calibration, Some(HttpCalibrationConfig::default()));
}

#[test]
fn unknown_keys_are_rejected() {
    let err = parse("address: 127.0.0.1\nstall_timout: 10ms\n").unwrap_err();
    assert!(err.contains("stall_timout"), "{err}");
    let err = parse("address: 127.0.0.1\nhttp_calibration: { prt: 80 }\n").unwrap_err();
    assert!(err.contains("prt"), "{err}");
}

#[test]
fn address_is_required() {
    let err = parse("counts_per_force: 1000000\n").unwrap_err();
    assert!(err.contains("address"), "{err}");
}

#[test]
fn durations_without_units_are_rejected() {
    let err = parse("address: 127.0.0.1\nstall_timeout: 100\n").unwrap_err();
    assert!(err.contains("unit") || err.contains("string"), "{err}");
}

#[test]
fn host_names_are_rejected() {
    let err = parse("address: netft.local\n").unwrap_err();
    assert!(err.contains("IP address"), "{err}");
}
