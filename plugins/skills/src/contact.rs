//! The probe's contact: the force/torque stream read with its health and freshness
//! checked, the onset of contact, and the force window from it (see the crate docs'
//! Probe section).

use tines_sdk::prelude::*;

/// The magnitude of a sample's force, N.
pub fn magnitude(s: &FtSample) -> f64 {
    (s.force[0] * s.force[0] + s.force[1] * s.force[1] + s.force[2] * s.force[2]).sqrt()
}

/// Index of contact onset: the first of two successive samples above `threshold`.
pub fn contact_onset(mags: &[f64], threshold: f64) -> Option<usize> {
    mags.windows(2)
        .position(|w| w[0] > threshold && w[1] > threshold)
}

/// The samples a sensor gave since the last [`FtStream::clear`].
pub struct FtStream {
    pub ft: ForceTorque,
    pub samples: Vec<FtSample>,
    /// Since when (engine time) the sensor has given nothing: a sensor is allowed
    /// `stale_after` seconds to deliver its first sample after a tare, not one tick.
    waiting_since: Option<f64>,
}

impl FtStream {
    pub fn new(ft: ForceTorque) -> Self {
        FtStream {
            ft,
            samples: Vec::new(),
            waiting_since: None,
        }
    }

    /// Drops the samples read so far.
    pub fn clear(&mut self) {
        self.samples.clear();
    }

    /// Drops the samples and forgets any wait for the first one.
    pub fn reset(&mut self) {
        self.samples.clear();
        self.waiting_since = None;
    }

    /// Fails unless the sensor reports itself healthy.
    pub fn healthy(&self) -> Result<(), String> {
        match self.ft.health() {
            (FtHealth::Healthy, _) => Ok(()),
            (h, detail) => Err(format!("F/T sensor unhealthy ({h:?}): {detail}")),
        }
    }

    /// Reads new samples and checks the sensor's health and freshness at engine time
    /// `now`: the newest sample (or the wait for a first one) must be at most `stale` s old.
    pub fn read(&mut self, now: f64, stale: f64) -> Result<(), String> {
        self.healthy()?;
        while self.ft.read(&mut self.samples, 4096, 0.0) >= 4096 {}
        match self.samples.last() {
            Some(s) if now - s.stamp > stale => Err(format!(
                "F/T stream is stale: newest sample {:.3} s old",
                now - s.stamp
            )),
            None => {
                let since = *self.waiting_since.get_or_insert(now);
                if now - since > stale {
                    Err(format!(
                        "F/T sensor gave no samples for {:.3} s",
                        now - since
                    ))
                } else {
                    Ok(())
                }
            }
            _ => {
                self.waiting_since = None;
                Ok(())
            }
        }
    }
}

/// A complete force window: `n` magnitudes from contact onset.
pub struct Window {
    /// The magnitudes, N.
    pub forces: Vec<f32>,
    /// The largest of them, N.
    pub peak: f64,
    /// Sensor time of the onset sample, s.
    pub onset_stamp: f64,
}

/// Where the samples stand: the onset index once contact began, and the window once `n`
/// samples from onset are in.
pub fn window(samples: &[FtSample], threshold: f64, n: usize) -> (Option<usize>, Option<Window>) {
    let mags: Vec<f64> = samples.iter().map(magnitude).collect();
    let onset = contact_onset(&mags, threshold);
    let full = onset.filter(|&o| o + n <= mags.len()).map(|o| {
        let forces: Vec<f32> = mags[o..o + n].iter().map(|&m| m as f32).collect();
        let peak = forces.iter().cloned().fold(0.0f32, f32::max) as f64;
        Window {
            forces,
            peak,
            onset_stamp: samples[o].stamp,
        }
    });
    (onset, full)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn onset_needs_two_samples() {
        assert_eq!(
            contact_onset(&[0.1, 0.4, 0.1, 0.3, 0.5, 2.0], 0.25),
            Some(3)
        );
        assert_eq!(contact_onset(&[0.1, 0.2], 0.25), None);
    }
}
