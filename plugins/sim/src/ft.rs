//! The simulated 6-axis force/torque sensor (an ATI Mini45 behind a Net F/T box).
//!
//! Why model bias, drift, tool weight and tare: the real sensor never reads zero, its
//! offset wanders over minutes and the fork's own weight moves between axes as it tilts.
//! Skills that forget to re-tare before a phase, or that threshold raw readings, should
//! fail in the sim as they would on hardware. Samples carry explicit timestamps on the
//! sensor's own clock (`k / rate`), so rate and spacing are exact and testable.
//!
//! Why the stall lives here and not in the service: the robot's force guard reads this
//! sensor too, so a stream that stops (`stop_streaming_at`) must starve the guard as it
//! starves the nodes. The guard then sees the last delivered reading, and once that is
//! older than `stale_after` it has no reading at all: the robot stops with a fault.

use crate::rng::Rng;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::time::Duration;

/// One F/T reading in the sensor frame (aligned with the fork: z up the handle).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FtSample {
    pub t: Duration,
    /// N
    pub force: [f64; 3],
    /// N·m
    pub torque: [f64; 3],
}

impl FtSample {
    pub fn force_magnitude(&self) -> f64 {
        (self.force[0].powi(2) + self.force[1].powi(2) + self.force[2].powi(2)).sqrt()
    }
}

pub(crate) struct FtSensor {
    rate_hz: u64,
    next_index: u64,
    noise_n: f64,
    noise_nm: f64,
    bias: [f64; 6],
    drift: [f64; 6],
    drift_sd: f64,
    tare: [f64; 6],
    rng: Rng,
    buffer: VecDeque<FtSample>,
    cap: usize,
    /// True wrench (sensor frame) at the end of the previous physics step.
    prev: [f64; 6],
    prev_t_ns: u64,
    /// Fault injection: no sample is delivered from this time on (ns).
    stop_at_ns: Option<u64>,
    /// A reading older than this is no reading (ns).
    stale_after_ns: u64,
    /// Stamp of the newest delivered sample (ns; 0 before the first).
    newest_ns: u64,
    /// Noise-free reading at the newest delivered sample: what a guard filtering the stream
    /// last knew.
    newest_filtered: [f64; 6],
}

/// Default `stale_after` of the stream, s (the `SimForceTorque` service's default).
pub const DEFAULT_STALE_AFTER_S: f64 = 0.1;

impl FtSensor {
    pub fn new(
        rate_hz: f64,
        noise_n: f64,
        noise_nm: f64,
        bias_n: [f64; 3],
        bias_nm: [f64; 3],
        drift_sd: f64,
        seed: u64,
    ) -> Self {
        let rate_hz = rate_hz.round().clamp(1.0, 7000.0) as u64;
        FtSensor {
            rate_hz,
            next_index: 1,
            noise_n,
            noise_nm,
            bias: [
                bias_n[0], bias_n[1], bias_n[2], bias_nm[0], bias_nm[1], bias_nm[2],
            ],
            drift: [0.0; 6],
            drift_sd,
            tare: [0.0; 6],
            rng: Rng::stream(seed, "ft"),
            buffer: VecDeque::new(),
            cap: (rate_hz as usize) * 60,
            prev: [0.0; 6],
            prev_t_ns: 0,
            stop_at_ns: None,
            stale_after_ns: (DEFAULT_STALE_AFTER_S * 1e9) as u64,
            newest_ns: 0,
            newest_filtered: [0.0; 6],
        }
    }

    /// Sets the stream's fault injection (no samples from `stop_at` on) and staleness bound.
    pub fn set_stream(&mut self, stop_at: Option<Duration>, stale_after: Duration) {
        self.stop_at_ns = stop_at.map(|t| t.as_nanos() as u64);
        self.stale_after_ns = stale_after.as_nanos() as u64;
    }

    /// How old the newest delivered sample is at `t_ns`, s (since the start when none was).
    pub fn age_at(&self, t_ns: u64) -> f64 {
        t_ns.saturating_sub(self.newest_ns) as f64 * 1e-9
    }

    /// The stream's staleness bound, s.
    pub fn stale_after(&self) -> f64 {
        self.stale_after_ns as f64 * 1e-9
    }

    /// The newest reading is older than the staleness bound.
    pub fn stale_at(&self, t_ns: u64) -> bool {
        t_ns.saturating_sub(self.newest_ns) > self.stale_after_ns
    }

    /// What a force guard reading this stream knows at `t_ns`, where the true wrench is
    /// `wrench`: the current filtered reading while samples flow, the last delivered one
    /// once they stop, and nothing once that is stale.
    pub fn guard_reading(&self, wrench: &[f64; 6], t_ns: u64) -> Option<[f64; 6]> {
        if self.stale_at(t_ns) {
            None
        } else if self.stop_at_ns.is_some_and(|s| t_ns >= s) {
            Some(self.newest_filtered)
        } else {
            Some(self.filtered(wrench))
        }
    }

    pub fn rate_hz(&self) -> u64 {
        self.rate_hz
    }

    fn offset(&self, i: usize) -> f64 {
        self.bias[i] + self.drift[i] - self.tare[i]
    }

    /// Reading without white noise, as a filtered controller-side signal would see it.
    pub fn filtered(&self, wrench: &[f64; 6]) -> [f64; 6] {
        let mut out = [0.0; 6];
        for (i, o) in out.iter_mut().enumerate() {
            *o = wrench[i] + self.offset(i);
        }
        out
    }

    /// Zeroes the current (noise-free) reading.
    pub fn tare(&mut self) {
        for i in 0..6 {
            self.tare[i] = self.prev[i] + self.bias[i] + self.drift[i];
        }
    }

    /// Advances from the previous physics step to `t_ns`, where the true wrench is
    /// `wrench`; emits every sample whose timestamp falls in (prev, t_ns], linearly
    /// interpolating the true wrench between the two physics steps.
    pub fn advance(&mut self, t_ns: u64, wrench: [f64; 6]) {
        let dt = (t_ns - self.prev_t_ns) as f64 * 1e-9;
        let step = self.drift_sd * dt.sqrt();
        for i in 0..6 {
            let scale = if i < 3 { 1.0 } else { 0.05 };
            self.drift[i] += step * scale * self.rng.gaussian();
        }
        loop {
            let ts = self.next_index * 1_000_000_000 / self.rate_hz;
            if ts > t_ns {
                break;
            }
            let f = if t_ns == self.prev_t_ns {
                1.0
            } else {
                (ts - self.prev_t_ns) as f64 / (t_ns - self.prev_t_ns) as f64
            };
            if self.stop_at_ns.is_some_and(|s| ts >= s) {
                self.next_index += 1;
                continue;
            }
            let mut v = [0.0; 6];
            for (i, vi) in v.iter_mut().enumerate() {
                let sd = if i < 3 { self.noise_n } else { self.noise_nm };
                let clean = self.prev[i] + (wrench[i] - self.prev[i]) * f + self.offset(i);
                self.newest_filtered[i] = clean;
                *vi = clean + sd * self.rng.gaussian();
            }
            self.newest_ns = ts;
            if self.buffer.len() >= self.cap {
                self.buffer.pop_front();
            }
            self.buffer.push_back(FtSample {
                t: Duration::from_nanos(ts),
                force: [v[0], v[1], v[2]],
                torque: [v[3], v[4], v[5]],
            });
            self.next_index += 1;
        }
        self.prev = wrench;
        self.prev_t_ns = t_ns;
    }

    pub fn drain(&mut self) -> Vec<FtSample> {
        self.buffer.drain(..).collect()
    }
}
