//! The driver as a tines plugin: service type `NetFt` (interface ForceTorque).
//!
//! ```yaml
//! # config/netft.yaml
//! plugins: [netft]
//! services:
//!   ft: { type: NetFt, config: { address: "192.168.1.1", counts_per_force: 1000000 } }
//! ```
//!
//! Samples are stamped on the engine clock by age: a sample received `d` ago gets
//! `now() - d`, so stamps compare with the tree's time whether it runs in real time or
//! not. The stream's health is the driver's: a stall beyond `stall_timeout` reads as
//! stale, and nodes refuse to trust it.

use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, RecvTimeoutError};
use tines_sdk::prelude::*;
use tines_sdk::services::force_torque_service;

use crate::{Health, NetFtConfig, NetFtDriver};

/// The NetFt service: one driver, one receive thread.
pub struct NetFtService {
    driver: NetFtDriver,
    rx: Receiver<crate::ForceSample>,
    started: Instant,
}

impl ForceTorqueService for NetFtService {
    fn create(init: &Init) -> Result<Self, String> {
        let config: NetFtConfig = init.config()?;
        let driver = NetFtDriver::start(config).map_err(|e| e.to_string())?;
        let rx = driver.samples();
        Ok(NetFtService {
            driver,
            rx,
            started: Instant::now(),
        })
    }

    fn read(&self, out: &mut [FtSample], timeout: f64) -> usize {
        let mut n = 0;
        let now_engine = tines_sdk::host::now();
        let stamp = |s: &crate::ForceSample| now_engine - s.stamp.elapsed().as_secs_f64();
        let convert = |s: &crate::ForceSample| FtSample {
            stamp: stamp(s),
            force: s.force,
            torque: s.torque,
        };
        if timeout > 0.0 && !out.is_empty() {
            match self.rx.recv_timeout(Duration::from_secs_f64(timeout)) {
                Ok(s) => {
                    out[0] = convert(&s);
                    n = 1;
                }
                Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => return 0,
            }
        }
        while n < out.len() {
            match self.rx.try_recv() {
                Ok(s) => {
                    out[n] = convert(&s);
                    n += 1;
                }
                Err(_) => break,
            }
        }
        n
    }

    fn tare(&self) -> Result<(), String> {
        self.driver.tare().map_err(|e| e.to_string())
    }

    fn health(&self) -> (FtHealth, String) {
        let stats = self.driver.stats();
        let counters = format!(
            "gaps {}, reordered {}, duplicates {}, bad status {}",
            stats.gaps, stats.reordered, stats.duplicates, stats.nonzero_status
        );
        match self.driver.health() {
            Health::Healthy => (FtHealth::Healthy, counters),
            Health::Stalled { since } => (
                FtHealth::Stale,
                format!(
                    "no sample for {:.0} ms; {counters}",
                    since.elapsed().as_secs_f64() * 1e3
                ),
            ),
            Health::NotStarted => (FtHealth::NotStarted, "not streaming".into()),
            Health::Faulted(status) => (
                FtHealth::Fault,
                format!("status word 0x{status:08x}; {counters}"),
            ),
        }
    }

    fn rate_hz(&self) -> f64 {
        // The box's rate is set on the box; report what arrives.
        let s = self.driver.stats();
        let secs = self.started.elapsed().as_secs_f64();
        if secs > 0.0 {
            s.received as f64 / secs
        } else {
            0.0
        }
    }
}

tines_sdk::export_plugin! {
    name: "netft",
    version: env!("CARGO_PKG_VERSION"),
    nodes: [],
    services: [force_torque_service::<NetFtService>("NetFt", "ATI Net F/T over RDT (UDP); config: address, counts_per_force, counts_per_torque, stall_timeout, ...")],
}
