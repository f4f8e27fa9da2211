//! End-to-end tests of the driver against the fake Net F/T on loopback.
//!
//! Every wait is a bounded poll on a condition, never a fixed long sleep,
//! and fault counts are compared with what the fake reports it actually
//! did, so the tests stay exact on a slow or loaded machine.

use std::thread;
use std::time::{Duration, Instant};

use tines_netft::fake::{FakeConfig, FakeNetFt, FakeStats, Faults};
use tines_netft::{
    Command, DriverStats, ForceSample, Health, HttpCalibrationConfig, NetFtConfig, NetFtDriver,
    NetFtError,
};

/// Polls `cond` every millisecond until it holds or `timeout` passes.
fn wait_until(timeout: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let deadline = Instant::now() + timeout;
    loop {
        if cond() {
            return true;
        }
        if Instant::now() >= deadline {
            return false;
        }
        thread::sleep(Duration::from_millis(1));
    }
}

const LONG: Duration = Duration::from_secs(3);

fn start(fake: &FakeNetFt) -> NetFtDriver {
    NetFtDriver::start(fake.driver_config()).expect("driver starts against the fake")
}

/// Lets `ms` of clean stream pass (faults off) so that any fault at the
/// very end is followed by a record, then freezes the fake and waits until
/// the driver has received everything it sent.
fn settle(fake: &FakeNetFt, driver: &NetFtDriver) -> (FakeStats, DriverStats) {
    fake.set_faults(Faults::none());
    let before = fake.stats().generated;
    assert!(wait_until(LONG, || fake.stats().generated >= before + 20));
    let sent = fake.freeze();
    assert!(sent.stalled, "fake did not freeze: {sent:?}");
    let ok = wait_until(LONG, || driver.stats().received >= sent.sent);
    let got = driver.stats();
    assert!(ok, "driver received {} of {} sent", got.received, sent.sent);
    (sent, got)
}

fn drain(driver: &NetFtDriver) -> Vec<ForceSample> {
    driver.samples().try_iter().collect()
}

fn assert_sequential(samples: &[ForceSample]) {
    for pair in samples.windows(2) {
        assert_eq!(
            pair[1].rdt_sequence,
            pair[0].rdt_sequence.wrapping_add(1),
            "samples out of order"
        );
    }
}

fn stream_without_loss(rate_hz: f64, duration: Duration) {
    let fake = FakeNetFt::spawn(FakeConfig::default().with_rate(rate_hz));
    let driver = start(&fake);
    let begun = Instant::now();
    thread::sleep(duration);
    let sent = fake.freeze();
    let elapsed = begun.elapsed();
    assert!(wait_until(LONG, || driver.stats().received >= sent.sent));
    let stats = driver.stats();

    assert_eq!(
        stats.received, sent.sent,
        "driver must receive all sent records"
    );
    assert_eq!(stats.gaps, 0);
    assert_eq!(stats.reordered, 0);
    assert_eq!(stats.duplicates, 0);
    assert_eq!(stats.malformed, 0);
    assert_eq!(stats.overflow_drops, 0);
    // The fake kept (close to) its rate; the schedule may slip on a
    // loaded machine, but never by much.
    let nominal = rate_hz * elapsed.as_secs_f64();
    assert!(
        (sent.sent as f64) > 0.6 * nominal && (sent.sent as f64) < 1.05 * nominal + 70.0,
        "sent {} records in {elapsed:?}, nominal {nominal:.0}",
        sent.sent
    );
    let samples = drain(&driver);
    assert_eq!(samples.len() as u64, sent.sent);
    assert_sequential(&samples);
    assert!(samples.windows(2).all(|p| p[1].stamp >= p[0].stamp));
}

#[test]
fn streams_1khz_without_loss() {
    stream_without_loss(1000.0, Duration::from_millis(400));
}

#[test]
fn streams_7khz_without_loss() {
    stream_without_loss(7000.0, Duration::from_millis(500));
}

#[test]
fn dropped_packets_are_counted_as_gaps() {
    let fake = FakeNetFt::spawn(FakeConfig::default());
    let driver = start(&fake);
    fake.set_faults(Faults::drop(40, 3));
    assert!(wait_until(LONG, || fake.stats().dropped >= 15));
    let (sent, got) = settle(&fake, &driver);

    assert!(sent.dropped >= 15);
    assert_eq!(got.gaps, sent.dropped, "gaps = skipped sequence numbers");
    assert_eq!(got.lost(), sent.dropped);
    assert_eq!((got.reordered, got.duplicates), (0, 0));
    assert_eq!(got.received, sent.sent);
    assert_eq!(sent.generated, sent.sent + sent.dropped);
}

#[test]
fn reordered_packets_are_counted_and_delivered() {
    let fake = FakeNetFt::spawn(FakeConfig::default());
    let driver = start(&fake);
    fake.set_faults(Faults::reorder(20));
    assert!(wait_until(LONG, || fake.stats().reordered >= 8));
    let (sent, got) = settle(&fake, &driver);

    assert!(sent.reordered >= 8);
    assert_eq!(got.reordered, sent.reordered);
    // Each swap first shows up as one skipped number, then fills it.
    assert_eq!(got.gaps, sent.reordered);
    assert_eq!(got.lost(), 0);
    assert_eq!(got.duplicates, 0);
    // Reordered records are delivered, not discarded.
    let samples = drain(&driver);
    assert_eq!(samples.len() as u64, sent.sent);
    // ...but `latest` follows the newest record.
    let newest = samples.iter().map(|s| s.rdt_sequence).max().unwrap();
    assert_eq!(driver.latest().unwrap().rdt_sequence, newest);
}

#[test]
fn duplicated_packets_are_counted_and_not_delivered_twice() {
    let fake = FakeNetFt::spawn(FakeConfig::default());
    let driver = start(&fake);
    fake.set_faults(Faults::duplicate(25));
    assert!(wait_until(LONG, || fake.stats().duplicated >= 8));
    let (sent, got) = settle(&fake, &driver);

    assert!(sent.duplicated >= 8);
    assert_eq!(got.duplicates, sent.duplicated);
    assert_eq!((got.gaps, got.reordered), (0, 0));
    assert_eq!(got.received, sent.sent);
    let samples = drain(&driver);
    assert_eq!(samples.len() as u64, sent.sent - sent.duplicated);
    assert_sequential(&samples);
}

#[test]
fn stall_turns_health_stalled_then_healthy() {
    let fake = FakeNetFt::spawn(FakeConfig::default());
    let driver = start(&fake);
    assert!(wait_until(LONG, || driver.stats().received > 20));
    assert_eq!(driver.health(), Health::Healthy);

    let stall = Duration::from_millis(400);
    let timeout = driver_stall_timeout();
    let began = Instant::now();
    fake.stall(stall);
    assert!(wait_until(LONG, || matches!(
        driver.health(),
        Health::Stalled { .. }
    )));
    let detected = Instant::now();
    let Health::Stalled { since } = driver.health() else {
        panic!("expected Stalled");
    };
    // `since` is the last receive time; the flip happened once the silence
    // exceeded stall_timeout, and promptly after that.
    let silent = detected - since;
    assert!(
        silent > timeout && silent < timeout + Duration::from_millis(150),
        "stalled after {silent:?} of silence, stall_timeout {timeout:?}"
    );
    assert!(
        since <= began + Duration::from_millis(50),
        "stall began at the fault"
    );

    assert!(wait_until(LONG, || driver.health() == Health::Healthy));
    let recovered = began.elapsed();
    assert!(
        recovered >= stall - Duration::from_millis(5)
            && recovered < stall + Duration::from_millis(300),
        "healthy again after {recovered:?}, stall {stall:?}"
    );
    let stats = driver.stats();
    assert_eq!(stats.stall_events, 1);
    assert_eq!(stats.gaps, 0, "a frozen box uses no sequence numbers");
}

fn driver_stall_timeout() -> Duration {
    NetFtConfig::new("127.0.0.1:1".parse().unwrap()).stall_timeout
}

#[test]
fn status_bits_are_surfaced_in_stats_and_health() {
    let fake = FakeNetFt::spawn(FakeConfig::default());
    let driver = start(&fake);
    assert!(wait_until(LONG, || driver.stats().received > 5));
    assert_eq!(driver.stats().last_nonzero_status, None);

    fake.set_status(0x8000_0042);
    assert!(wait_until(LONG, || driver.health() == Health::Faulted(0x8000_0042)));
    let stats = driver.stats();
    assert!(stats.nonzero_status > 0);
    assert_eq!(stats.last_nonzero_status, Some(0x8000_0042));
    assert_eq!(driver.latest().unwrap().status, 0x8000_0042);

    fake.set_status(0);
    assert!(wait_until(LONG, || driver.health() == Health::Healthy));
    let after = driver.stats();
    assert_eq!(
        after.last_nonzero_status,
        Some(0x8000_0042),
        "last word is kept"
    );
    let n = after.nonzero_status;
    assert!(wait_until(LONG, || driver.stats().received > after.received + 10));
    assert_eq!(driver.stats().nonzero_status, n, "no new non-zero records");
}

#[test]
fn start_is_retried_until_the_box_answers() {
    let fake = FakeNetFt::spawn(FakeConfig::default().ignoring_first_starts(2));
    let config = NetFtConfig {
        start_retries: 3,
        start_retry_interval: Duration::from_millis(50),
        ..fake.driver_config()
    };
    let driver = NetFtDriver::start(config).unwrap();
    assert_eq!(driver.stats().start_attempts, 3);
    assert_eq!(fake.stats().starts_ignored, 2);
    let starts = fake
        .requests_seen()
        .iter()
        .filter(|r| r.command == Command::StartRealTime)
        .count();
    assert_eq!(starts, 3);
    assert!(wait_until(LONG, || driver.stats().received > 20));
    assert_eq!(driver.health(), Health::Healthy);
}

#[test]
fn start_gives_up_after_the_configured_retries() {
    let fake = FakeNetFt::spawn(FakeConfig::default().ignoring_first_starts(10));
    let config = NetFtConfig {
        start_retries: 1,
        start_retry_interval: Duration::from_millis(30),
        ..fake.driver_config()
    };
    let err = NetFtDriver::start(config).unwrap_err();
    assert!(
        matches!(err, NetFtError::StartTimeout { attempts: 2, .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains(&fake.addr().to_string()));
    assert!(wait_until(LONG, || fake.requests_seen().len() == 3));
    let commands: Vec<Command> = fake.requests_seen().iter().map(|r| r.command).collect();
    assert_eq!(
        commands,
        [
            Command::StartRealTime,
            Command::StartRealTime,
            Command::StopStreaming
        ]
    );
}

#[test]
fn tare_reaches_the_box_and_zeroes_following_samples() {
    let fake = FakeNetFt::spawn(FakeConfig::default());
    let driver = start(&fake);
    assert!(wait_until(LONG, || driver.latest().is_some()));
    let before = driver.latest().unwrap();
    assert!((before.magnitude() - 14f64.sqrt()).abs() < 1e-9);

    driver.tare().unwrap();
    assert!(wait_until(LONG, || fake
        .requests_seen()
        .iter()
        .any(|r| r.command == Command::SetSoftwareBias)));
    assert!(wait_until(LONG, || {
        driver
            .latest()
            .is_some_and(|s| s.magnitude() < 1e-6 && s.torque_magnitude() < 1e-6)
    }));
    // And it stays zero.
    let at = driver.stats().received;
    assert!(wait_until(LONG, || driver.stats().received > at + 20));
    assert!(driver.latest().unwrap().magnitude() < 1e-6);
}

#[test]
fn counts_are_converted_with_configured_factors() {
    let fake = FakeNetFt::spawn(
        FakeConfig::default()
            .with_counts(1_000_000.0, 1_000.0)
            .with_signal(|_| [1.5, -2.0, 10.0, 0.25, -0.5, 1.0]),
    );
    let driver = start(&fake);
    assert!(wait_until(LONG, || driver.latest().is_some()));
    let s = driver.latest().unwrap();
    let close = |a: [f64; 3], b: [f64; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9);
    assert!(close(s.force, [1.5, -2.0, 10.0]), "{:?}", s.force);
    assert!(close(s.torque, [0.25, -0.5, 1.0]), "{:?}", s.torque);
    drop(driver);

    // A driver configured with other factors scales accordingly: the
    // factors come from the config, not from the data.
    let config = NetFtConfig {
        counts_per_force: 2_000_000.0,
        counts_per_torque: 500.0,
        ..fake.driver_config()
    };
    let driver = NetFtDriver::start(config).unwrap();
    assert!(wait_until(LONG, || driver.latest().is_some()));
    let s = driver.latest().unwrap();
    assert!(close(s.force, [0.75, -1.0, 5.0]), "{:?}", s.force);
    assert!(close(s.torque, [0.5, -1.0, 2.0]), "{:?}", s.torque);
}

#[test]
fn calibration_is_read_over_http_when_configured() {
    let fake = FakeNetFt::spawn(
        FakeConfig::default()
            .with_counts(123_456.0, 7_890.0)
            .with_signal(|_| [1.0, 0.0, 0.0, 0.0, 0.0, 2.0])
            .with_http(),
    );
    let config = NetFtConfig {
        // Deliberately wrong; HTTP must override them.
        counts_per_force: 1.0,
        counts_per_torque: 1.0,
        http_calibration: Some(HttpCalibrationConfig {
            port: fake.http_addr().unwrap().port(),
            ..HttpCalibrationConfig::default()
        }),
        ..fake.driver_config()
    };
    let driver = NetFtDriver::start(config).unwrap();
    assert_eq!(driver.counts_per_force(), 123_456.0);
    assert_eq!(driver.counts_per_torque(), 7_890.0);
    assert_eq!(fake.stats().http_requests, 1);
    assert!(wait_until(LONG, || driver.latest().is_some()));
    let s = driver.latest().unwrap();
    assert!((s.force[0] - 1.0).abs() < 1e-5 && (s.torque[2] - 2.0).abs() < 1e-3);
}

#[test]
fn http_calibration_failure_fails_start() {
    let fake = FakeNetFt::spawn(FakeConfig::default());
    // Nothing listens on this port.
    let port = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap().port()
    };
    let config = NetFtConfig {
        http_calibration: Some(HttpCalibrationConfig {
            port,
            timeout: Duration::from_millis(300),
            ..HttpCalibrationConfig::default()
        }),
        ..fake.driver_config()
    };
    let err = NetFtDriver::start(config).unwrap_err();
    assert!(matches!(err, NetFtError::Calibration { .. }), "{err:?}");
    assert!(err.to_string().contains("/netftapi2.xml"), "{err}");
    assert!(
        fake.requests_seen().is_empty(),
        "no streaming without calibration"
    );
}

#[test]
fn malformed_packets_are_counted_not_fatal() {
    let fake = FakeNetFt::spawn(FakeConfig::default());
    let driver = start(&fake);
    assert!(wait_until(LONG, || driver.stats().received > 5));
    for len in [0usize, 1, 35, 37, 72] {
        assert!(fake.send_raw(&vec![0xab; len]));
    }
    assert!(wait_until(LONG, || driver.stats().malformed == 5));
    let at = driver.stats().received;
    assert!(wait_until(LONG, || driver.stats().received > at + 10));
    assert_eq!(driver.health(), Health::Healthy);
    assert_eq!(driver.stats().gaps, 0);
}

#[test]
fn full_channel_drops_oldest_and_counts_it() {
    let fake = FakeNetFt::spawn(FakeConfig::default());
    let config = NetFtConfig {
        channel_capacity: 16,
        ..fake.driver_config()
    };
    let driver = NetFtDriver::start(config).unwrap();
    assert!(wait_until(LONG, || driver.stats().received > 60));
    let sent = fake.freeze();
    assert!(wait_until(LONG, || driver.stats().received >= sent.sent));
    let stats = driver.stats();
    assert_eq!(stats.overflow_drops, stats.received - 16);
    let samples = drain(&driver);
    assert_eq!(samples.len(), 16);
    assert_sequential(&samples);
    // The newest samples were kept.
    assert_eq!(
        samples.last().unwrap().rdt_sequence,
        driver.latest().unwrap().rdt_sequence
    );
}

#[test]
fn stop_sends_stop_and_is_idempotent() {
    let fake = FakeNetFt::spawn(FakeConfig::default());
    let driver = start(&fake);
    assert!(wait_until(LONG, || driver.stats().received > 5));
    let began = Instant::now();
    driver.stop().unwrap();
    assert!(began.elapsed() < Duration::from_millis(500));
    assert!(wait_until(LONG, || !fake.is_streaming()));
    assert_eq!(driver.health(), Health::NotStarted);
    assert!(matches!(driver.tare(), Err(NetFtError::Stopped { .. })));
    driver.stop().unwrap();
    let stops = fake
        .requests_seen()
        .iter()
        .filter(|r| r.command == Command::StopStreaming)
        .count();
    assert_eq!(stops, 1);
    // Samples received before stopping remain readable.
    assert!(!drain(&driver).is_empty());
}

#[test]
fn drop_sends_stop() {
    let fake = FakeNetFt::spawn(FakeConfig::default());
    let driver = start(&fake);
    assert!(wait_until(LONG, || fake.is_streaming()));
    drop(driver);
    assert!(wait_until(LONG, || !fake.is_streaming()));
    assert_eq!(
        fake.requests_seen().last().map(|r| r.command),
        Some(Command::StopStreaming)
    );
}

#[test]
fn driver_is_shareable_across_threads() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<NetFtDriver>();
    let fake = FakeNetFt::spawn(FakeConfig::default());
    let driver = std::sync::Arc::new(start(&fake));
    let reader = {
        let driver = std::sync::Arc::clone(&driver);
        thread::spawn(move || {
            let rx = driver.samples();
            (0..10).filter_map(|_| rx.recv_timeout(LONG).ok()).count()
        })
    };
    assert_eq!(reader.join().unwrap(), 10);
}
