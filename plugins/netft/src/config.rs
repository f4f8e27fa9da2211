//! Driver configuration, readable from YAML (or any serde format).
//!
//! Every field except `address` has a default, and each default is spelled
//! out in the field's docs, because a wrong scale factor or timeout on a
//! feeding robot is a safety problem that should never come from a silently
//! guessed value. `#[serde(deny_unknown_fields)]` turns a misspelt key into a
//! load-time error instead of a silently ignored setting.
//!
//! Durations are written as a number with a unit: `"100ms"`, `"0.5s"`,
//! `"250us"`, `"20ns"`. A bare number is rejected on purpose: "100" could
//! mean seconds or milliseconds, and guessing wrong is a 1000× error.
//!
//! ```yaml
//! address: 192.168.1.1          # port defaults to 49152
//! counts_per_force: 1000000
//! counts_per_torque: 1000000
//! stall_timeout: 100ms
//! http_calibration: {}          # read cfgcpf/cfgcpt from the box instead
//! ```

use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr};
use std::time::Duration;

use serde::{Deserialize, Deserializer};

use crate::error::NetFtError;
use crate::protocol::DEFAULT_PORT;

/// Counts per unit used when the configuration gives none: 1 000 000, the
/// value typical Net F/T calibrations report for both force and torque.
/// Check your box's `cfgcpf`/`cfgcpt` (or enable `http_calibration`).
pub const DEFAULT_COUNTS_PER_UNIT: f64 = 1_000_000.0;

/// Configuration of a [`NetFtDriver`](crate::NetFtDriver).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetFtConfig {
    /// **Required.** The sensor's RDT endpoint, e.g. `"192.168.1.1:49152"`.
    /// A bare IP address (`"192.168.1.1"`) gets the default RDT port 49152.
    /// Host names are not resolved: resolution can block and can change
    /// under a running robot; give the address.
    #[serde(deserialize_with = "deserialize_address")]
    pub address: SocketAddr,

    /// Local address to bind the UDP socket to. Default: none, meaning the
    /// unspecified address of the sensor's IP family with an ephemeral port
    /// (`0.0.0.0:0` or `[::]:0`).
    #[serde(default)]
    pub bind: Option<SocketAddr>,

    /// Counts per unit of force (N when the box is configured for newtons):
    /// newtons = counts / counts_per_force. Default
    /// [`DEFAULT_COUNTS_PER_UNIT`]. Overridden by `http_calibration` when
    /// that is set. Must be finite and positive.
    #[serde(default = "default_counts_per_unit")]
    pub counts_per_force: f64,

    /// Counts per unit of torque (N·m when the box is configured for N·m):
    /// newton-metres = counts / counts_per_torque. Default
    /// [`DEFAULT_COUNTS_PER_UNIT`]. Overridden by `http_calibration` when
    /// that is set. Must be finite and positive.
    #[serde(default = "default_counts_per_unit")]
    pub counts_per_torque: f64,

    /// How long without a valid record before the sensor is reported
    /// [`Health::Stalled`](crate::Health::Stalled). Default `100ms`
    /// (700 missed records at 7 kHz). Must be non-zero.
    #[serde(
        default = "default_stall_timeout",
        deserialize_with = "deserialize_duration"
    )]
    pub stall_timeout: Duration,

    /// How many times the start-streaming request is *re*-sent when no
    /// record arrives within `start_retry_interval` (so up to
    /// `1 + start_retries` requests in total). Default 4. UDP requests can
    /// be lost, and a box that has just booted may ignore the first ones.
    #[serde(default = "default_start_retries")]
    pub start_retries: u32,

    /// How long to wait for the first record after each start request.
    /// Default `250ms`. Must be non-zero.
    #[serde(
        default = "default_start_retry_interval",
        deserialize_with = "deserialize_duration"
    )]
    pub start_retry_interval: Duration,

    /// Capacity of the sample channel returned by
    /// [`NetFtDriver::samples`](crate::NetFtDriver::samples). When it is full
    /// the *oldest* sample is dropped (and counted in `overflow_drops`).
    /// Default 8192 (over one second at 7 kHz). Must be non-zero.
    #[serde(default = "default_channel_capacity")]
    pub channel_capacity: usize,

    /// When set, read `cfgcpf`/`cfgcpt` from the box's `netftapi2.xml` at
    /// start-up and use them instead of `counts_per_force` /
    /// `counts_per_torque`. If the page cannot be read, start-up fails
    /// rather than falling back to possibly wrong factors. Default: unset.
    #[serde(default)]
    pub http_calibration: Option<HttpCalibrationConfig>,
}

/// Where and how to fetch calibration factors over HTTP.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HttpCalibrationConfig {
    /// TCP port of the box's web server, at the IP of `address`.
    /// Default 80.
    #[serde(default = "default_http_port")]
    pub port: u16,

    /// Path of the XML document. Default `/netftapi2.xml`.
    #[serde(default = "default_http_path")]
    pub path: String,

    /// Limit for connecting, and separately for the whole exchange.
    /// Default `1s`.
    #[serde(
        default = "default_http_timeout",
        deserialize_with = "deserialize_duration"
    )]
    pub timeout: Duration,
}

impl Default for HttpCalibrationConfig {
    fn default() -> Self {
        HttpCalibrationConfig {
            port: default_http_port(),
            path: default_http_path(),
            timeout: default_http_timeout(),
        }
    }
}

fn default_counts_per_unit() -> f64 {
    DEFAULT_COUNTS_PER_UNIT
}
fn default_stall_timeout() -> Duration {
    Duration::from_millis(100)
}
fn default_start_retries() -> u32 {
    4
}
fn default_start_retry_interval() -> Duration {
    Duration::from_millis(250)
}
fn default_channel_capacity() -> usize {
    8192
}
fn default_http_port() -> u16 {
    80
}
fn default_http_path() -> String {
    "/netftapi2.xml".to_owned()
}
fn default_http_timeout() -> Duration {
    Duration::from_secs(1)
}

impl NetFtConfig {
    /// A configuration for `address` with every other field at its default.
    pub fn new(address: SocketAddr) -> Self {
        NetFtConfig {
            address,
            bind: None,
            counts_per_force: default_counts_per_unit(),
            counts_per_torque: default_counts_per_unit(),
            stall_timeout: default_stall_timeout(),
            start_retries: default_start_retries(),
            start_retry_interval: default_start_retry_interval(),
            channel_capacity: default_channel_capacity(),
            http_calibration: None,
        }
    }

    /// The local address the driver binds to (see [`NetFtConfig::bind`]).
    pub fn bind_address(&self) -> SocketAddr {
        self.bind.unwrap_or(match self.address.ip() {
            IpAddr::V4(_) => SocketAddr::from((Ipv4Addr::UNSPECIFIED, 0)),
            IpAddr::V6(_) => SocketAddr::from((Ipv6Addr::UNSPECIFIED, 0)),
        })
    }

    /// Checks the values serde cannot check by type alone.
    pub fn validate(&self) -> Result<(), NetFtError> {
        let invalid =
            |field: &'static str, reason: String| Err(NetFtError::InvalidConfig { field, reason });
        for (field, value) in [
            ("counts_per_force", self.counts_per_force),
            ("counts_per_torque", self.counts_per_torque),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return invalid(field, format!("must be finite and > 0, got {value}"));
            }
        }
        if self.stall_timeout.is_zero() {
            return invalid("stall_timeout", "must be non-zero".into());
        }
        if self.start_retry_interval.is_zero() {
            return invalid("start_retry_interval", "must be non-zero".into());
        }
        if self.channel_capacity == 0 {
            return invalid("channel_capacity", "must be at least 1".into());
        }
        if self.address.port() == 0 {
            return invalid("address", format!("{} has no port", self.address));
        }
        if let Some(http) = &self.http_calibration {
            if !http.path.starts_with('/') {
                return invalid(
                    "http_calibration.path",
                    format!("must start with '/', got {:?}", http.path),
                );
            }
            if http.timeout.is_zero() {
                return invalid("http_calibration.timeout", "must be non-zero".into());
            }
        }
        Ok(())
    }
}

/// Parses `"192.168.1.1:49152"`, `"[::1]:49152"`, or a bare IP (which gets
/// [`DEFAULT_PORT`]).
pub fn parse_address(text: &str) -> Result<SocketAddr, String> {
    let text = text.trim();
    if let Ok(addr) = text.parse::<SocketAddr>() {
        return Ok(addr);
    }
    if let Ok(ip) = text.parse::<IpAddr>() {
        return Ok(SocketAddr::new(ip, DEFAULT_PORT));
    }
    Err(format!(
        "expected an IP address with optional port (e.g. \"192.168.1.1\" or \
         \"192.168.1.1:{DEFAULT_PORT}\"), got {text:?}"
    ))
}

/// Parses a duration written as a non-negative number and a unit
/// (`ns`, `us`, `ms`, `s`), e.g. `"100ms"` or `"1.5 s"`.
pub fn parse_duration(text: &str) -> Result<Duration, String> {
    let t = text.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = (&t[..split], t[split..].trim());
    let scale = match unit {
        "ns" => 1e-9,
        "us" | "µs" => 1e-6,
        "ms" => 1e-3,
        "s" => 1.0,
        "" => {
            return Err(format!(
                "duration {text:?} needs a unit (ns, us, ms or s), e.g. \"100ms\""
            ))
        }
        other => return Err(format!("unknown duration unit {other:?} in {text:?}")),
    };
    let value: f64 = number
        .parse()
        .map_err(|_| format!("invalid number in duration {text:?}"))?;
    Duration::try_from_secs_f64(value * scale)
        .map_err(|_| format!("duration {text:?} is out of range"))
}

fn deserialize_address<'de, D: Deserializer<'de>>(d: D) -> Result<SocketAddr, D::Error> {
    let text = String::deserialize(d)?;
    parse_address(&text).map_err(serde::de::Error::custom)
}

fn deserialize_duration<'de, D: Deserializer<'de>>(d: D) -> Result<Duration, D::Error> {
    let text = String::deserialize(d)?;
    parse_duration(&text).map_err(serde::de::Error::custom)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_need_units() {
        assert_eq!(parse_duration("100ms"), Ok(Duration::from_millis(100)));
        assert_eq!(parse_duration(" 1.5 s "), Ok(Duration::from_millis(1500)));
        assert_eq!(parse_duration("250us"), Ok(Duration::from_micros(250)));
        assert_eq!(parse_duration("20ns"), Ok(Duration::from_nanos(20)));
        assert!(parse_duration("100").unwrap_err().contains("needs a unit"));
        assert!(parse_duration("5min").unwrap_err().contains("unknown"));
        assert!(parse_duration("ms").is_err());
        assert!(parse_duration("-1s").is_err());
        assert!(parse_duration("1.2.3s").is_err());
    }

    #[test]
    fn addresses_default_the_port() {
        assert_eq!(
            parse_address("192.168.1.1"),
            Ok("192.168.1.1:49152".parse().unwrap())
        );
        assert_eq!(
            parse_address("10.0.0.2:5000"),
            Ok("10.0.0.2:5000".parse().unwrap())
        );
        assert_eq!(parse_address("::1"), Ok("[::1]:49152".parse().unwrap()));
        assert!(parse_address("netft.local").is_err());
    }

    #[test]
    fn new_has_documented_defaults_and_validates() {
        let c = NetFtConfig::new("127.0.0.1:49152".parse().unwrap());
        assert_eq!(c.counts_per_force, 1_000_000.0);
        assert_eq!(c.counts_per_torque, 1_000_000.0);
        assert_eq!(c.stall_timeout, Duration::from_millis(100));
        assert_eq!(c.start_retries, 4);
        assert_eq!(c.start_retry_interval, Duration::from_millis(250));
        assert_eq!(c.channel_capacity, 8192);
        assert_eq!(c.http_calibration, None);
        assert_eq!(c.bind_address(), "0.0.0.0:0".parse().unwrap());
        c.validate().unwrap();
    }

    #[test]
    fn validate_rejects_bad_values() {
        let base = NetFtConfig::new("127.0.0.1:49152".parse().unwrap());
        let cases: Vec<(&str, NetFtConfig)> = vec![
            (
                "counts_per_force",
                NetFtConfig {
                    counts_per_force: 0.0,
                    ..base.clone()
                },
            ),
            (
                "counts_per_torque",
                NetFtConfig {
                    counts_per_torque: f64::NAN,
                    ..base.clone()
                },
            ),
            (
                "stall_timeout",
                NetFtConfig {
                    stall_timeout: Duration::ZERO,
                    ..base.clone()
                },
            ),
            (
                "channel_capacity",
                NetFtConfig {
                    channel_capacity: 0,
                    ..base.clone()
                },
            ),
            (
                "address",
                NetFtConfig {
                    address: "127.0.0.1:0".parse().unwrap(),
                    ..base.clone()
                },
            ),
            (
                "http_calibration.path",
                NetFtConfig {
                    http_calibration: Some(HttpCalibrationConfig {
                        path: "netftapi2.xml".into(),
                        ..Default::default()
                    }),
                    ..base.clone()
                },
            ),
        ];
        for (field, cfg) in cases {
            match cfg.validate() {
                Err(NetFtError::InvalidConfig { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: expected InvalidConfig, got {other:?}"),
            }
        }
    }
}
