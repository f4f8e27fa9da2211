//! Pure encoding and decoding of the RDT ("Raw Data Transfer") wire format.
//!
//! Nothing in this module touches a socket or a clock. Keeping the byte
//! layout in pure functions means it can be tested exhaustively against
//! literal byte strings, and the driver and the fake server share one
//! definition of the protocol instead of two that could drift apart.
//!
//! # Wire format
//!
//! All fields are big-endian ("network order").
//!
//! Request (host → sensor), [`REQUEST_LEN`] = 8 bytes:
//!
//! | offset | type | field                                   |
//! |--------|------|-----------------------------------------|
//! | 0      | u16  | header, always [`REQUEST_HEADER`] (0x1234) |
//! | 2      | u16  | command (see [`Command`])               |
//! | 4      | u32  | sample count, 0 = stream until stopped  |
//!
//! Record (sensor → host), [`RECORD_LEN`] = 36 bytes:
//!
//! | offset | type | field         |
//! |--------|------|---------------|
//! | 0      | u32  | rdt_sequence  |
//! | 4      | u32  | ft_sequence   |
//! | 8      | u32  | status        |
//! | 12     | i32  | Fx (counts)   |
//! | 16     | i32  | Fy (counts)   |
//! | 20     | i32  | Fz (counts)   |
//! | 24     | i32  | Tx (counts)   |
//! | 28     | i32  | Ty (counts)   |
//! | 32     | i32  | Tz (counts)   |
//!
//! `rdt_sequence` counts RDT packets of the current stream; `ft_sequence` is
//! the box's internal sample counter. The driver uses `rdt_sequence` to find
//! lost, duplicated and reordered packets (see the `driver` module).

use std::fmt;

/// Default UDP port of the RDT interface on a Net F/T box.
pub const DEFAULT_PORT: u16 = 49152;

/// Fixed first field of every request.
pub const REQUEST_HEADER: u16 = 0x1234;

/// Length in bytes of an encoded request.
pub const REQUEST_LEN: usize = 8;

/// Length in bytes of one response record.
pub const RECORD_LEN: usize = 36;

/// Sample count meaning "stream until told to stop".
pub const INFINITE_SAMPLES: u32 = 0;

/// An RDT command code.
///
/// # Provenance of the codes
///
/// The codes below (0x0000 stop streaming, 0x0002 start high-speed real-time
/// streaming, 0x0042 set software bias) and the 0x1234 header are the values
/// the project's reference notes give for the command table in ATI's
/// *Net F/T Installation and Operation Manual* (RDT interface section). The
/// manual itself could not be consulted while this crate was written; the
/// values were cross-checked only against those notes and against several
/// independent open-source RDT clients, which use the same numbers.
/// **To be re-verified on hardware** before relying on the bias command in
/// particular.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Command {
    /// 0x0000: stop streaming.
    StopStreaming,
    /// 0x0002: start high-speed real-time streaming (one record per packet).
    StartRealTime,
    /// 0x0042: set software bias, i.e. tare: the box subtracts the current
    /// reading from all following records.
    SetSoftwareBias,
    /// Any other code. Decoding never fails on an unknown command so that a
    /// fake server can log whatever it was sent.
    Other(u16),
}

impl Command {
    /// The 16-bit code sent on the wire.
    pub const fn code(self) -> u16 {
        match self {
            Command::StopStreaming => 0x0000,
            Command::StartRealTime => 0x0002,
            Command::SetSoftwareBias => 0x0042,
            Command::Other(code) => code,
        }
    }

    /// Maps a wire code to a command. Known codes always map to their named
    /// variant, never to `Other`, so decoded commands compare reliably.
    pub const fn from_code(code: u16) -> Command {
        match code {
            0x0000 => Command::StopStreaming,
            0x0002 => Command::StartRealTime,
            0x0042 => Command::SetSoftwareBias,
            other => Command::Other(other),
        }
    }
}

impl fmt::Display for Command {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Command::StopStreaming => write!(f, "stop streaming (0x0000)"),
            Command::StartRealTime => write!(f, "start real-time streaming (0x0002)"),
            Command::SetSoftwareBias => write!(f, "set software bias (0x0042)"),
            Command::Other(code) => write!(f, "command {code:#06x}"),
        }
    }
}

/// A decoded request, as seen by a sensor (used by the fake server).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Request {
    /// What the host asked for.
    pub command: Command,
    /// Number of records to stream; [`INFINITE_SAMPLES`] = until stopped.
    pub sample_count: u32,
}

/// One record exactly as it travels on the wire, before unit conversion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RawRecord {
    /// Sequence number of this RDT packet within the stream.
    pub rdt_sequence: u32,
    /// The box's internal sample number.
    pub ft_sequence: u32,
    /// Status word; 0 means no error is flagged.
    pub status: u32,
    /// Fx, Fy, Fz in counts.
    pub force_counts: [i32; 3],
    /// Tx, Ty, Tz in counts.
    pub torque_counts: [i32; 3],
}

/// Why bytes could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ProtocolError {
    /// The buffer is not exactly the size of the expected message.
    WrongLength {
        /// What was being decoded ("record" or "request").
        what: &'static str,
        /// Required length in bytes.
        expected: usize,
        /// Length that was received.
        actual: usize,
    },
    /// A request did not start with [`REQUEST_HEADER`].
    BadHeader {
        /// The 16-bit value found instead.
        found: u16,
    },
}

impl fmt::Display for ProtocolError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ProtocolError::WrongLength {
                what,
                expected,
                actual,
            } => write!(
                f,
                "RDT {what} must be exactly {expected} bytes, got {actual}"
            ),
            ProtocolError::BadHeader { found } => write!(
                f,
                "RDT request header must be {REQUEST_HEADER:#06x}, got {found:#06x}"
            ),
        }
    }
}

impl std::error::Error for ProtocolError {}

/// Encodes a request: header, command, sample count (0 = infinite).
pub fn encode_request(command: Command, sample_count: u32) -> [u8; REQUEST_LEN] {
    let mut out = [0u8; REQUEST_LEN];
    out[0..2].copy_from_slice(&REQUEST_HEADER.to_be_bytes());
    out[2..4].copy_from_slice(&command.code().to_be_bytes());
    out[4..8].copy_from_slice(&sample_count.to_be_bytes());
    out
}

/// Decodes a request (the sensor side of [`encode_request`]).
pub fn decode_request(bytes: &[u8]) -> Result<Request, ProtocolError> {
    let b: &[u8; REQUEST_LEN] = bytes.try_into().map_err(|_| ProtocolError::WrongLength {
        what: "request",
        expected: REQUEST_LEN,
        actual: bytes.len(),
    })?;
    let header = u16::from_be_bytes([b[0], b[1]]);
    if header != REQUEST_HEADER {
        return Err(ProtocolError::BadHeader { found: header });
    }
    Ok(Request {
        command: Command::from_code(u16::from_be_bytes([b[2], b[3]])),
        sample_count: u32::from_be_bytes([b[4], b[5], b[6], b[7]]),
    })
}

fn be_u32(b: &[u8; RECORD_LEN], at: usize) -> u32 {
    u32::from_be_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

/// Decodes one 36-byte record.
///
/// Only the exact length is accepted: the driver asks for real-time mode, in
/// which every datagram carries one record, so any other size means the
/// packet is not what we asked for and must be counted, not guessed at.
pub fn decode_record(bytes: &[u8]) -> Result<RawRecord, ProtocolError> {
    let b: &[u8; RECORD_LEN] = bytes.try_into().map_err(|_| ProtocolError::WrongLength {
        what: "record",
        expected: RECORD_LEN,
        actual: bytes.len(),
    })?;
    let i = |at: usize| be_u32(b, at) as i32;
    Ok(RawRecord {
        rdt_sequence: be_u32(b, 0),
        ft_sequence: be_u32(b, 4),
        status: be_u32(b, 8),
        force_counts: [i(12), i(16), i(20)],
        torque_counts: [i(24), i(28), i(32)],
    })
}

/// Encodes one record (the sensor side of [`decode_record`]).
pub fn encode_record(record: &RawRecord) -> [u8; RECORD_LEN] {
    let mut out = [0u8; RECORD_LEN];
    out[0..4].copy_from_slice(&record.rdt_sequence.to_be_bytes());
    out[4..8].copy_from_slice(&record.ft_sequence.to_be_bytes());
    out[8..12].copy_from_slice(&record.status.to_be_bytes());
    let values = record
        .force_counts
        .iter()
        .chain(record.torque_counts.iter());
    for (k, v) in values.enumerate() {
        let at = 12 + 4 * k;
        out[at..at + 4].copy_from_slice(&v.to_be_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn start_request_bytes() {
        assert_eq!(
            encode_request(Command::StartRealTime, INFINITE_SAMPLES),
            [0x12, 0x34, 0x00, 0x02, 0x00, 0x00, 0x00, 0x00]
        );
    }

    #[test]
    fn stop_request_bytes() {
        assert_eq!(
            encode_request(Command::StopStreaming, 0),
            [0x12, 0x34, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00]
        );
    }

    #[test]
    fn bias_request_bytes() {
        assert_eq!(
            encode_request(Command::SetSoftwareBias, 0),
            [0x12, 0x34, 0x00, 0x42, 0x00, 0x00, 0x00, 0x00]
        );
    }

    #[test]
    fn sample_count_is_big_endian() {
        assert_eq!(
            encode_request(Command::StartRealTime, 0x0102_0304),
            [0x12, 0x34, 0x00, 0x02, 0x01, 0x02, 0x03, 0x04]
        );
    }

    #[test]
    fn command_codes_round_trip() {
        for code in [0x0000u16, 0x0002, 0x0042, 0x0003, 0xffff] {
            assert_eq!(Command::from_code(code).code(), code);
        }
        assert_eq!(Command::from_code(0x0042), Command::SetSoftwareBias);
        assert_eq!(Command::from_code(0x0003), Command::Other(3));
    }

    #[test]
    fn request_round_trip_and_errors() {
        let bytes = encode_request(Command::SetSoftwareBias, 7);
        assert_eq!(
            decode_request(&bytes),
            Ok(Request {
                command: Command::SetSoftwareBias,
                sample_count: 7
            })
        );
        assert_eq!(
            decode_request(&[0x43, 0x21, 0, 2, 0, 0, 0, 0]),
            Err(ProtocolError::BadHeader { found: 0x4321 })
        );
        assert_eq!(
            decode_request(&bytes[..7]),
            Err(ProtocolError::WrongLength {
                what: "request",
                expected: 8,
                actual: 7
            })
        );
    }

    #[test]
    fn record_exact_layout() {
        let bytes: [u8; RECORD_LEN] = [
            0x00, 0x00, 0x00, 0x2a, // rdt_sequence = 42
            0x01, 0x02, 0x03, 0x04, // ft_sequence = 0x01020304
            0x80, 0x00, 0x00, 0x01, // status = 0x80000001
            0x00, 0x0f, 0x42, 0x40, // Fx = 1_000_000
            0xff, 0xff, 0xff, 0xff, // Fy = -1
            0x7f, 0xff, 0xff, 0xff, // Fz = i32::MAX
            0x80, 0x00, 0x00, 0x00, // Tx = i32::MIN
            0x00, 0x00, 0x00, 0x00, // Ty = 0
            0xff, 0xf0, 0xbd, 0xc0, // Tz = -1_000_000
        ];
        let rec = decode_record(&bytes).unwrap();
        assert_eq!(
            rec,
            RawRecord {
                rdt_sequence: 42,
                ft_sequence: 0x0102_0304,
                status: 0x8000_0001,
                force_counts: [1_000_000, -1, i32::MAX],
                torque_counts: [i32::MIN, 0, -1_000_000],
            }
        );
        assert_eq!(encode_record(&rec), bytes);
    }

    #[test]
    fn record_wrong_lengths_are_errors_not_panics() {
        for len in [0usize, 1, 8, 35, 37, 72, 1500] {
            let buf = vec![0u8; len];
            assert_eq!(
                decode_record(&buf),
                Err(ProtocolError::WrongLength {
                    what: "record",
                    expected: 36,
                    actual: len
                })
            );
        }
    }

    #[test]
    fn error_messages_say_what_was_expected() {
        let e = decode_record(&[0u8; 5]).unwrap_err();
        assert_eq!(e.to_string(), "RDT record must be exactly 36 bytes, got 5");
        let e = ProtocolError::BadHeader { found: 0xbeef };
        assert_eq!(
            e.to_string(),
            "RDT request header must be 0x1234, got 0xbeef"
        );
    }
}
