//! The driver's error type.
//!
//! Errors only come from *operations* (start, tare, stop, calibration).
//! Bad data on the wire is never an error: a malformed packet is counted in
//! [`DriverStats`](crate::DriverStats) and the stream goes on, because one
//! corrupt datagram must not take down a robot's force monitoring.

use std::fmt;
use std::io;
use std::net::SocketAddr;
use std::time::Duration;

use crate::protocol::Command;

/// What went wrong, with the address involved and what was expected.
#[derive(Debug)]
pub enum NetFtError {
    /// A configuration value is out of range.
    InvalidConfig {
        /// Name of the offending field, as written in the config file.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// The local UDP socket could not be bound or set up.
    Bind {
        /// Local address we tried to bind.
        local: SocketAddr,
        /// Underlying error.
        source: io::Error,
    },
    /// The UDP socket could not be associated with the sensor's address.
    Connect {
        /// Sensor address.
        address: SocketAddr,
        /// Underlying error.
        source: io::Error,
    },
    /// A request could not be sent.
    Send {
        /// Sensor address.
        address: SocketAddr,
        /// The request that failed.
        command: Command,
        /// Underlying error.
        source: io::Error,
    },
    /// No record arrived after every start attempt.
    StartTimeout {
        /// Sensor address.
        address: SocketAddr,
        /// Number of start requests sent.
        attempts: u32,
        /// How long we waited after each one.
        interval: Duration,
    },
    /// Calibration factors could not be read over HTTP.
    Calibration {
        /// Web server address.
        address: SocketAddr,
        /// Path requested.
        path: String,
        /// What failed.
        reason: String,
    },
    /// The receive thread could not be started.
    Spawn(io::Error),
    /// The driver has been stopped; no more requests can be sent.
    Stopped {
        /// Sensor address.
        address: SocketAddr,
    },
}

impl fmt::Display for NetFtError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NetFtError::InvalidConfig { field, reason } => {
                write!(f, "invalid Net F/T config: `{field}` {reason}")
            }
            NetFtError::Bind { local, source } => {
                write!(f, "cannot bind UDP socket for Net F/T at {local}: {source}")
            }
            NetFtError::Connect { address, source } => {
                write!(f, "cannot set Net F/T peer address {address}: {source}")
            }
            NetFtError::Send {
                address,
                command,
                source,
            } => write!(f, "cannot send {command} to Net F/T at {address}: {source}"),
            NetFtError::StartTimeout {
                address,
                attempts,
                interval,
            } => write!(
                f,
                "Net F/T at {address} sent no 36-byte RDT record after {attempts} start \
                 request(s), waiting {interval:?} after each; check the address, that RDT \
                 is enabled on the box, and that no firewall drops UDP from it"
            ),
            NetFtError::Calibration {
                address,
                path,
                reason,
            } => write!(
                f,
                "cannot read calibration from http://{address}{path}: {reason}"
            ),
            NetFtError::Spawn(e) => write!(f, "cannot start Net F/T receive thread: {e}"),
            NetFtError::Stopped { address } => {
                write!(f, "Net F/T driver for {address} has been stopped")
            }
        }
    }
}

impl std::error::Error for NetFtError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            NetFtError::Bind { source, .. }
            | NetFtError::Connect { source, .. }
            | NetFtError::Send { source, .. } => Some(source),
            NetFtError::Spawn(e) => Some(e),
            _ => None,
        }
    }
}
