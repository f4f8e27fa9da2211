//! Force/torque from `geometry_msgs/WrenchStamped`.
//!
//! Like the Net F/T driver: a receive thread stamps every message on arrival, keeps the
//! newest for [`FtDriver::latest`] and queues all for [`FtDriver::samples`]; health is
//! computed from the last arrival so that silence is noticed; every anomaly is counted in
//! [`FtStats`] rather than hidden. Loss is counted from the DDS writer sequence numbers,
//! which number every sample a publisher writes: a jump of k means k-1 samples lost.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender};
use ros2_client::{Gid, MessageInfo};

use crate::config::{Check, FtConfig, TareConfig};
use crate::link::{Link, Reader};
use crate::msgs::{Time, TriggerRequest, TriggerResponse, WrenchStamped};
use crate::Ros2Error;

/// One reading, tare applied.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FtSample {
    /// The message's header stamp (the sensor's clock).
    pub stamp: Time,
    /// When this process received it.
    pub received: Instant,
    pub force: [f64; 3],
    pub torque: [f64; 3],
}

impl FtSample {
    pub fn magnitude(&self) -> f64 {
        self.force.iter().map(|f| f * f).sum::<f64>().sqrt()
    }
}

/// Counters of the stream since start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FtStats {
    /// Messages received.
    pub received: u64,
    /// Samples the publisher wrote that never arrived (sequence-number gaps).
    pub lost: u64,
    /// Samples that arrived after a newer one from the same publisher.
    pub reordered: u64,
    /// Samples dropped here because nobody read the queue in time (oldest first).
    pub overflowed: u64,
    /// Times the publishing writer changed (a sensor driver restarted).
    pub publishers_seen: u64,
}

/// Can the force reading be trusted right now?
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Health {
    /// Nothing received yet.
    NotStarted,
    Healthy,
    /// Nothing for longer than `stale_after_s`, since `since`.
    Stalled {
        since: Instant,
    },
}

impl Health {
    pub fn is_healthy(&self) -> bool {
        matches!(self, Health::Healthy)
    }
}

#[derive(Default)]
struct TareAcc {
    want: usize,
    n: usize,
    sum: [f64; 6],
}

#[derive(Default)]
struct State {
    latest: Option<FtSample>,
    first: Option<Instant>,
    stats: FtStats,
    last: Option<(Gid, i64)>,
    bias: [f64; 6],
    tare: Option<TareAcc>,
}

struct Shared {
    state: Mutex<State>,
    tared: crossbeam_channel::Sender<()>,
}

/// The F/T stream of one WrenchStamped topic.
pub struct FtDriver {
    cfg: FtConfig,
    shared: Arc<Shared>,
    samples: Receiver<FtSample>,
    tared: Receiver<()>,
    tare_client: Option<ros2_client::dds::Client<TriggerRequest, TriggerResponse>>,
    _reader: Reader,
    _link: Arc<Link>,
}

impl FtDriver {
    pub fn start(cfg: FtConfig) -> Result<FtDriver, Ros2Error> {
        cfg.check()?;
        let link = Link::open(&cfg.link)?;
        let sub = link.subscribe::<WrenchStamped>(
            &cfg.topic,
            ("geometry_msgs", "WrenchStamped"),
            &cfg.qos,
        )?;
        let tare_client = match &cfg.tare {
            TareConfig::Service { name, .. } => Some(link.client(name, ("std_srvs", "Trigger"))?),
            TareConfig::Local { .. } => None,
        };
        let (tx, rx) = crossbeam_channel::bounded(cfg.queue);
        let (tared_tx, tared_rx) = crossbeam_channel::bounded(1);
        let shared = Arc::new(Shared {
            state: Mutex::new(State::default()),
            tared: tared_tx,
        });
        let reader = {
            let shared = shared.clone();
            let drain = rx.clone();
            Reader::spawn(&cfg.topic, sub, move |m, info, at| {
                on_wrench(&shared, &tx, &drain, m, &info, at)
            })?
        };
        Ok(FtDriver {
            cfg,
            shared,
            samples: rx,
            tared: tared_rx,
            tare_client,
            _reader: reader,
            _link: link,
        })
    }

    pub fn config(&self) -> &FtConfig {
        &self.cfg
    }

    fn state(&self) -> std::sync::MutexGuard<'_, State> {
        self.shared.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Every sample, oldest first (bounded: `queue` samples; older ones are dropped and
    /// counted as `overflowed`).
    pub fn samples(&self) -> &Receiver<FtSample> {
        &self.samples
    }

    /// The newest sample, tare applied.
    pub fn latest(&self) -> Option<FtSample> {
        self.state().latest
    }

    pub fn stats(&self) -> FtStats {
        self.state().stats
    }

    /// Messages a second since the first arrived.
    pub fn rate_hz(&self) -> f64 {
        let st = self.state();
        match st.first {
            Some(t0) if st.stats.received > 1 => {
                let secs = t0.elapsed().as_secs_f64();
                if secs > 0.0 {
                    (st.stats.received - 1) as f64 / secs
                } else {
                    0.0
                }
            }
            _ => 0.0,
        }
    }

    pub fn health(&self) -> Health {
        let stale = Duration::from_secs_f64(self.cfg.stale_after_s);
        match self.state().latest {
            None => Health::NotStarted,
            Some(s) if s.received.elapsed() > stale => Health::Stalled { since: s.received },
            Some(_) => Health::Healthy,
        }
    }

    /// Zeroes the readings: locally by averaging the next samples, or through the
    /// configured Trigger service. Fails if the stream is not healthy or the service
    /// refuses or does not answer.
    pub fn tare(&self) -> Result<(), Ros2Error> {
        match &self.cfg.tare {
            TareConfig::Local { samples } => self.tare_local(*samples),
            TareConfig::Service { name, timeout_s } => {
                let client = self
                    .tare_client
                    .as_ref()
                    .ok_or_else(|| Ros2Error::Service {
                        service: name.clone(),
                        reason: "no client".into(),
                    })?;
                call_trigger(client, name, *timeout_s)
            }
        }
    }

    fn tare_local(&self, samples: usize) -> Result<(), Ros2Error> {
        match self.health() {
            Health::Healthy => {}
            Health::NotStarted => {
                return Err(Ros2Error::Silent {
                    topic: self.cfg.topic.clone(),
                })
            }
            Health::Stalled { since } => {
                return Err(Ros2Error::NoData {
                    topic: self.cfg.topic.clone(),
                    waited_s: since.elapsed().as_secs_f64(),
                })
            }
        }
        while self.tared.try_recv().is_ok() {}
        self.state().tare = Some(TareAcc {
            want: samples,
            ..TareAcc::default()
        });
        // Long enough for `samples` at 100 Hz, and never less than a second.
        let wait = (samples as f64 / 100.0).max(1.0) + self.cfg.stale_after_s;
        match self.tared.recv_timeout(Duration::from_secs_f64(wait)) {
            Ok(()) => Ok(()),
            Err(_) => {
                self.state().tare = None;
                Err(Ros2Error::NoData {
                    topic: self.cfg.topic.clone(),
                    waited_s: wait,
                })
            }
        }
    }
}

fn on_wrench(
    shared: &Shared,
    tx: &Sender<FtSample>,
    drain: &Receiver<FtSample>,
    m: WrenchStamped,
    info: &MessageInfo,
    at: Instant,
) {
    let raw = [
        m.wrench.force.x,
        m.wrench.force.y,
        m.wrench.force.z,
        m.wrench.torque.x,
        m.wrench.torque.y,
        m.wrench.torque.z,
    ];
    let sample = {
        let mut st = shared.state.lock().unwrap_or_else(|p| p.into_inner());
        st.stats.received += 1;
        st.first.get_or_insert(at);
        let (gid, sn) = (info.publisher_gid(), info.sequence_number());
        match st.last {
            Some((g, last)) if g == gid => {
                if sn > last {
                    st.stats.lost += (sn - last - 1) as u64;
                    st.last = Some((gid, sn));
                } else {
                    st.stats.reordered += 1;
                }
            }
            _ => {
                st.stats.publishers_seen += 1;
                st.last = Some((gid, sn));
            }
        }
        if let Some(acc) = st.tare.as_mut() {
            for (s, r) in acc.sum.iter_mut().zip(raw) {
                *s += r;
            }
            acc.n += 1;
            if acc.n >= acc.want {
                let n = acc.n as f64;
                let bias = acc.sum.map(|s| s / n);
                st.bias = bias;
                st.tare = None;
                let _ = shared.tared.try_send(());
            }
        }
        let b = st.bias;
        let sample = FtSample {
            stamp: m.header.stamp,
            received: at,
            force: [raw[0] - b[0], raw[1] - b[1], raw[2] - b[2]],
            torque: [raw[3] - b[3], raw[4] - b[4], raw[5] - b[5]],
        };
        st.latest = Some(sample);
        sample
    };
    // A full queue loses its oldest sample, not the newest.
    let mut s = sample;
    while let Err(e) = tx.try_send(s) {
        s = e.into_inner();
        if drain.try_recv().is_ok() {
            let mut st = shared.state.lock().unwrap_or_else(|p| p.into_inner());
            st.stats.overflowed += 1;
        }
    }
}

/// Calls a `std_srvs/Trigger` service and waits up to `timeout_s` for its answer.
pub(crate) fn call_trigger(
    client: &ros2_client::dds::Client<TriggerRequest, TriggerResponse>,
    name: &str,
    timeout_s: f64,
) -> Result<(), Ros2Error> {
    crate::operator::call(client, name, timeout_s, TriggerRequest::default)
}
