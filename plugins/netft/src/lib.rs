//! Driver for the ATI Net F/T force/torque sensor over RDT (UDP).
//!
//! # Why this crate looks the way it does
//!
//! In robot-assisted feeding, the force/torque sensor at the wrist is what
//! tells the behaviour tree that the utensil touched food, or a person.
//! The tree ticks at tens of hertz, the sensor streams at up to 7 kHz over
//! UDP, and UDP may lose, duplicate or reorder packets without telling
//! anyone. So the crate is split along those lines:
//!
//! * [`protocol`]: pure encode/decode of the RDT wire format, testable
//!   byte-for-byte, shared by the driver and the fake sensor.
//! * [`NetFtDriver`]: owns the socket and a dedicated receive thread that
//!   never blocks, timestamps each record on arrival, and accounts for
//!   every sequence anomaly in [`DriverStats`] instead of hiding it.
//!   Consumers read either every sample from a bounded channel
//!   ([`NetFtDriver::samples`]) or just the newest one
//!   ([`NetFtDriver::latest`]).
//! * [`Health`]: one answer to "can I trust the force reading right now?",
//!   computed from the last receive time so that a silent sensor is
//!   noticed even though silence produces no event.
//! * [`NetFtConfig`]: serde-deserialisable, strict about unknown keys, with
//!   every default documented, because scale factors and timeouts are
//!   safety-relevant.
//! * `fake` (feature `fake-server`): a scriptable fake box, so every fault
//!   the driver claims to handle is exercised in tests on loopback.
//!
//! Bad data is never an error or a panic: malformed packets are counted.
//! Errors ([`NetFtError`]) come only from operations: start, tare, stop and
//! reading calibration.
//!
//! ```no_run
//! use tines_netft::{NetFtConfig, NetFtDriver};
//!
//! let config = NetFtConfig::new("192.168.1.1:49152".parse().unwrap());
//! let driver = NetFtDriver::start(config)?;
//! driver.tare()?;
//! if driver.health().is_healthy() {
//!     if let Some(s) = driver.latest() {
//!         println!("|F| = {:.2} N", s.magnitude());
//!     }
//! }
//! println!("{:?}", driver.stats());
//! # Ok::<(), tines_netft::NetFtError>(())
//! ```

#![warn(missing_docs)]

pub mod config;
pub mod driver;
mod error;
#[cfg(feature = "fake-server")]
pub mod fake;
pub mod http;
pub mod plugin;
pub mod protocol;
mod sample;
mod sequence;

pub use config::{HttpCalibrationConfig, NetFtConfig, DEFAULT_COUNTS_PER_UNIT};
pub use driver::{DriverStats, Health, NetFtDriver};
pub use error::NetFtError;
pub use http::Calibration;
pub use protocol::{Command, ProtocolError, RawRecord};
pub use sample::ForceSample;
