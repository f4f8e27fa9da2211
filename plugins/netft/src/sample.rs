//! Samples in physical units.

use std::time::Instant;

use crate::protocol::RawRecord;

/// One force/torque reading, converted to physical units.
///
/// The units are those the box is configured for, divided by the counts
/// per unit: newtons and newton-metres with the usual configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceSample {
    /// When the driver received the packet (monotonic clock). The Net F/T
    /// has no clock shared with the host, so receive time is the only
    /// timestamp that can be compared with other host-side events.
    pub stamp: Instant,
    /// RDT packet sequence number.
    pub rdt_sequence: u32,
    /// The box's internal sample number.
    pub ft_sequence: u32,
    /// Status word of the record; non-zero flags an error on the box.
    pub status: u32,
    /// Fx, Fy, Fz (N).
    pub force: [f64; 3],
    /// Tx, Ty, Tz (N·m).
    pub torque: [f64; 3],
}

fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

impl ForceSample {
    /// Converts a raw record: value = counts / counts_per_unit.
    pub fn from_raw(
        raw: &RawRecord,
        stamp: Instant,
        counts_per_force: f64,
        counts_per_torque: f64,
    ) -> Self {
        let f = |c: i32| f64::from(c) / counts_per_force;
        let t = |c: i32| f64::from(c) / counts_per_torque;
        ForceSample {
            stamp,
            rdt_sequence: raw.rdt_sequence,
            ft_sequence: raw.ft_sequence,
            status: raw.status,
            force: raw.force_counts.map(f),
            torque: raw.torque_counts.map(t),
        }
    }

    /// Euclidean norm of the force vector (N).
    pub fn magnitude(&self) -> f64 {
        norm(&self.force)
    }

    /// Euclidean norm of the torque vector (N·m).
    pub fn torque_magnitude(&self) -> f64 {
        norm(&self.torque)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converts_counts_with_configured_factors() {
        let raw = RawRecord {
            rdt_sequence: 1,
            ft_sequence: 2,
            status: 0,
            force_counts: [1_000_000, -2_500_000, 0],
            torque_counts: [500, -1000, 250_000],
        };
        let s = ForceSample::from_raw(&raw, Instant::now(), 1_000_000.0, 1_000.0);
        assert_eq!(s.force, [1.0, -2.5, 0.0]);
        assert_eq!(s.torque, [0.5, -1.0, 250.0]);
        assert_eq!((s.rdt_sequence, s.ft_sequence, s.status), (1, 2, 0));
    }

    #[test]
    fn extreme_counts_stay_finite() {
        let raw = RawRecord {
            force_counts: [i32::MIN, i32::MAX, 0],
            ..RawRecord::default()
        };
        let s = ForceSample::from_raw(&raw, Instant::now(), 1.0, 1.0);
        assert_eq!(s.force[0], -2_147_483_648.0);
        assert!(s.magnitude().is_finite());
    }

    #[test]
    fn magnitude_is_force_norm() {
        let raw = RawRecord {
            force_counts: [3_000_000, 4_000_000, 0],
            torque_counts: [0, 0, -2_000_000],
            ..RawRecord::default()
        };
        let s = ForceSample::from_raw(&raw, Instant::now(), 1e6, 1e6);
        assert!((s.magnitude() - 5.0).abs() < 1e-12);
        assert!((s.torque_magnitude() - 2.0).abs() < 1e-12);
    }
}
