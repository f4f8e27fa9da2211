//! The streaming driver: one UDP socket, one receive thread.
//!
//! # Why a dedicated thread
//!
//! At up to 7 kHz a record arrives every ~143 µs, and the kernel's UDP
//! receive buffer holds only a few tens of milliseconds of them. A consumer
//! such as a behaviour-tree tick (tens of Hz) cannot drain the socket
//! itself, so the driver owns a thread that does nothing but receive,
//! decode, timestamp, classify and hand off each record. That thread never
//! blocks on anyone: not on the consumer, not on a lock held for long.
//!
//! # Overflow policy: drop the oldest
//!
//! Samples go into a bounded `crossbeam_channel`. When it is full, the
//! receive thread removes the *oldest* queued sample and enqueues the new
//! one, counting each removal in [`DriverStats::overflow_drops`]. For force
//! control and contact detection the newest reading is the one that
//! matters; blocking would instead stall the socket and lose newer data in
//! the kernel, invisibly. [`NetFtDriver::latest`] is kept separately and is
//! never affected by overflow.
//!
//! # Sequence accounting
//!
//! Every valid record is classified by `rdt_sequence` (wrapping 32-bit):
//!
//! * skipped numbers add to [`DriverStats::gaps`] by how many were skipped;
//! * a record older than the newest one and not seen before is *delivered*
//!   (it is valid data, and consumers have its timestamp and sequence
//!   number) but counted in [`DriverStats::reordered`], and it does not
//!   replace `latest`;
//! * a record already seen is counted in [`DriverStats::duplicates`] and
//!   not delivered again;
//! * a numbering restart (box reboot, repeated start request) is counted in
//!   [`DriverStats::sequence_resets`] and tracking restarts from it.
//!
//! Counters only ever increase. A late record that fills a hole was first
//! counted as a gap when the hole was seen, and then as reordered when it
//! arrived; [`DriverStats::lost`] gives the difference.
//!
//! # Health
//!
//! [`NetFtDriver::health`] is computed on every call from the last receive
//! time, so a silent sensor turns `Stalled` even though no packet arrives to
//! trigger anything. The receive thread separately wakes at least every
//! 10 ms to log stall transitions and count them in
//! [`DriverStats::stall_events`].

use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, TrySendError};
use tracing::{debug, info, warn};

use crate::config::NetFtConfig;
use crate::error::NetFtError;
use crate::http::fetch_calibration;
use crate::protocol::{decode_record, encode_request, Command, INFINITE_SAMPLES};
use crate::sample::ForceSample;
use crate::sequence::{SeqEvent, SequenceTracker};

/// Counters describing the stream since [`NetFtDriver::start`].
///
/// All counters are cumulative and never decrease.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DriverStats {
    /// Well-formed 36-byte records received, including duplicates and
    /// reordered ones.
    pub received: u64,
    /// Sequence numbers skipped, summed over all gaps (a jump from 10 to 14
    /// adds 3).
    pub gaps: u64,
    /// Records that arrived after a newer one and had not been seen before.
    /// They are delivered.
    pub reordered: u64,
    /// Records whose sequence number had already been received. They are
    /// not delivered.
    pub duplicates: u64,
    /// Times the sequence numbering restarted and tracking resynchronised.
    pub sequence_resets: u64,
    /// Records whose status word was non-zero.
    pub nonzero_status: u64,
    /// The most recent non-zero status word, if any was ever seen.
    pub last_nonzero_status: Option<u32>,
    /// Datagrams that were not a valid 36-byte record (counted, ignored).
    pub malformed: u64,
    /// Start-streaming requests sent by [`NetFtDriver::start`].
    pub start_attempts: u32,
    /// Samples removed from the full channel to make room for newer ones.
    pub overflow_drops: u64,
    /// Transitions into the stalled state seen by the receive thread.
    pub stall_events: u64,
    /// Socket receive errors other than timeouts (e.g. ICMP port
    /// unreachable reported as "connection refused").
    pub receive_errors: u64,
}

impl DriverStats {
    /// Records that were skipped and never arrived late: `gaps - reordered`
    /// (saturating). Exact when late records are not also duplicated.
    pub fn lost(&self) -> u64 {
        self.gaps.saturating_sub(self.reordered)
    }
}

/// Whether the sensor stream can be trusted right now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Health {
    /// Records arrive and the newest one has status 0.
    Healthy,
    /// No record for longer than `stall_timeout`. `since` is when the last
    /// record was received. Takes precedence over `Faulted`, whose status
    /// word would be stale.
    Stalled {
        /// Receive time of the last record.
        since: Instant,
    },
    /// The driver is not streaming (it has been stopped).
    NotStarted,
    /// Records arrive but the newest one has this non-zero status word.
    Faulted(u32),
}

impl Health {
    /// `true` only for [`Health::Healthy`].
    pub fn is_healthy(&self) -> bool {
        matches!(self, Health::Healthy)
    }
}

/// State shared between the receive thread and the handle.
struct State {
    stats: DriverStats,
    latest: Option<ForceSample>,
    last_rx: Option<Instant>,
}

struct Shared {
    running: AtomicBool,
    state: Mutex<State>,
}

impl Shared {
    /// Locks the state, ignoring poisoning: the state is plain counters that
    /// stay meaningful even if a holder panicked.
    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// Longest the receive thread sleeps in one `recv` call; bounds how late
/// stall transitions are logged and how long `stop` waits for the thread.
const MAX_POLL: Duration = Duration::from_millis(10);

/// A running Net F/T stream. See the [module docs](crate::driver) for the policies.
///
/// The handle is `Send + Sync`; all methods take `&self`, so it can be
/// shared in an `Arc` between a behaviour tree and monitoring code.
pub struct NetFtDriver {
    address: SocketAddr,
    local: SocketAddr,
    socket: UdpSocket,
    shared: Arc<Shared>,
    samples: Receiver<ForceSample>,
    thread: Mutex<Option<JoinHandle<()>>>,
    stall_timeout: Duration,
    counts_per_force: f64,
    counts_per_torque: f64,
}

impl std::fmt::Debug for NetFtDriver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NetFtDriver")
            .field("address", &self.address)
            .field("local", &self.local)
            .field("running", &self.shared.running.load(Ordering::Relaxed))
            .finish_non_exhaustive()
    }
}

impl NetFtDriver {
    /// Validates `config`, optionally reads calibration over HTTP, binds a
    /// UDP socket, and requests streaming until the first record arrives
    /// (sending up to `1 + start_retries` start requests, each followed by
    /// a wait of `start_retry_interval`). Then hands the socket to the
    /// receive thread and returns.
    pub fn start(config: NetFtConfig) -> Result<Self, NetFtError> {
        config.validate()?;
        let address = config.address;

        let (counts_per_force, counts_per_torque) = match &config.http_calibration {
            None => (config.counts_per_force, config.counts_per_torque),
            Some(http) => {
                let web = SocketAddr::new(address.ip(), http.port);
                let cal = fetch_calibration(web, &http.path, http.timeout)?;
                info!(
                    %address,
                    counts_per_force = cal.counts_per_force,
                    counts_per_torque = cal.counts_per_torque,
                    force_units = cal.force_units.as_deref().unwrap_or("?"),
                    torque_units = cal.torque_units.as_deref().unwrap_or("?"),
                    "Net F/T calibration read over HTTP"
                );
                (cal.counts_per_force, cal.counts_per_torque)
            }
        };

        let local = config.bind_address();
        let socket = UdpSocket::bind(local).map_err(|source| NetFtError::Bind { local, source })?;
        let local = socket.local_addr().unwrap_or(local);
        // Connecting filters out datagrams from anyone but the sensor.
        socket
            .connect(address)
            .map_err(|source| NetFtError::Connect { address, source })?;
        let poll = (config.stall_timeout / 4).clamp(Duration::from_millis(1), MAX_POLL);
        let setup = |source| NetFtError::Bind { local, source };
        socket.set_read_timeout(Some(poll)).map_err(setup)?;
        let rx_socket = socket.try_clone().map_err(setup)?;

        let (tx, samples) = crossbeam_channel::bounded(config.channel_capacity);
        let shared = Arc::new(Shared {
            running: AtomicBool::new(true),
            state: Mutex::new(State {
                stats: DriverStats::default(),
                latest: None,
                last_rx: None,
            }),
        });
        let mut worker = Worker {
            socket: rx_socket,
            address,
            shared: Arc::clone(&shared),
            tx,
            oldest: samples.clone(),
            tracker: SequenceTracker::new(),
            counts_per_force,
            counts_per_torque,
            stall_timeout: config.stall_timeout,
            stalled: false,
            last_status: 0,
            gap_log: RateLimit::new(Duration::from_secs(1)),
            malformed_log: RateLimit::new(Duration::from_secs(1)),
            error_log: RateLimit::new(Duration::from_secs(1)),
            buf: vec![0u8; 2048],
        };

        let driver = NetFtDriver {
            address,
            local,
            socket,
            shared,
            samples,
            thread: Mutex::new(None),
            stall_timeout: config.stall_timeout,
            counts_per_force,
            counts_per_torque,
        };

        let attempts = 1 + config.start_retries;
        let mut started = false;
        for attempt in 1..=attempts {
            driver.shared.lock().stats.start_attempts = attempt;
            if attempt > 1 {
                warn!(%address, attempt, "no Net F/T data yet; re-sending start request");
            }
            if let Err(e) = driver.send(Command::StartRealTime) {
                // Nothing was started; skip the stop request in `Drop`.
                driver.shared.running.store(false, Ordering::Release);
                return Err(e);
            }
            let deadline = Instant::now() + config.start_retry_interval;
            while Instant::now() < deadline {
                if worker.receive_one() {
                    started = true;
                    break;
                }
            }
            if started {
                break;
            }
        }
        if !started {
            // In case the box is just slow: do not leave it streaming at us.
            let _ = driver.send(Command::StopStreaming);
            driver.shared.running.store(false, Ordering::Release);
            return Err(NetFtError::StartTimeout {
                address,
                attempts,
                interval: config.start_retry_interval,
            });
        }
        info!(%address, %local, "Net F/T streaming");

        let handle = thread::Builder::new()
            .name(format!("netft-rx-{address}"))
            .spawn(move || worker.run())
            .map_err(|e| {
                let _ = driver.send(Command::StopStreaming);
                driver.shared.running.store(false, Ordering::Release);
                NetFtError::Spawn(e)
            })?;
        *driver.thread.lock().unwrap_or_else(|p| p.into_inner()) = Some(handle);
        Ok(driver)
    }

    fn send(&self, command: Command) -> Result<(), NetFtError> {
        self.socket
            .send(&encode_request(command, INFINITE_SAMPLES))
            .map(|_| ())
            .map_err(|source| NetFtError::Send {
                address: self.address,
                command,
                source,
            })
    }

    /// A receiver of all delivered samples, in arrival order.
    ///
    /// All clones share one queue: each sample goes to exactly one of the
    /// receivers, so use a single consumer (or [`latest`](Self::latest)).
    /// When nobody drains it, the oldest samples are discarded (see
    /// [`DriverStats::overflow_drops`]).
    pub fn samples(&self) -> Receiver<ForceSample> {
        self.samples.clone()
    }

    /// The newest sample by sequence number, regardless of the channel.
    pub fn latest(&self) -> Option<ForceSample> {
        self.shared.lock().latest
    }

    /// Sends the set-software-bias (tare) command: the box subtracts its
    /// current reading from all following records. Takes effect a few
    /// records later; there is no acknowledgement in RDT.
    pub fn tare(&self) -> Result<(), NetFtError> {
        if !self.shared.running.load(Ordering::Acquire) {
            return Err(NetFtError::Stopped {
                address: self.address,
            });
        }
        info!(address = %self.address, "Net F/T tare (software bias)");
        self.send(Command::SetSoftwareBias)
    }

    /// A snapshot of the counters.
    pub fn stats(&self) -> DriverStats {
        self.shared.lock().stats
    }

    /// The current health, computed now from the last receive time.
    pub fn health(&self) -> Health {
        self.health_at(Instant::now())
    }

    fn health_at(&self, now: Instant) -> Health {
        if !self.shared.running.load(Ordering::Acquire) {
            return Health::NotStarted;
        }
        let state = self.shared.lock();
        let Some(last) = state.last_rx else {
            return Health::NotStarted;
        };
        if now.saturating_duration_since(last) > self.stall_timeout {
            return Health::Stalled { since: last };
        }
        match state.latest {
            Some(s) if s.status != 0 => Health::Faulted(s.status),
            _ => Health::Healthy,
        }
    }

    /// The sensor address.
    pub fn address(&self) -> SocketAddr {
        self.address
    }

    /// The local address of the UDP socket.
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    /// Counts per force unit in use (from config or HTTP).
    pub fn counts_per_force(&self) -> f64 {
        self.counts_per_force
    }

    /// Counts per torque unit in use (from config or HTTP).
    pub fn counts_per_torque(&self) -> f64 {
        self.counts_per_torque
    }

    /// Sends stop-streaming and joins the receive thread (within ~10 ms).
    /// Idempotent; later calls return `Ok(())`. Samples already queued stay
    /// readable from [`samples`](Self::samples).
    ///
    /// The thread is stopped even when sending the request fails; the error
    /// is returned afterwards.
    pub fn stop(&self) -> Result<(), NetFtError> {
        if !self.shared.running.swap(false, Ordering::AcqRel) {
            return Ok(());
        }
        let sent = self.send(Command::StopStreaming);
        let handle = self.thread.lock().unwrap_or_else(|p| p.into_inner()).take();
        if let Some(handle) = handle {
            let _ = handle.join();
        }
        info!(address = %self.address, "Net F/T stopped");
        sent
    }
}

impl Drop for NetFtDriver {
    fn drop(&mut self) {
        if let Err(e) = self.stop() {
            warn!("{e}");
        }
    }
}

/// Lets a log line through at most once per period, counting the rest.
struct RateLimit {
    period: Duration,
    last: Option<Instant>,
    suppressed: u64,
}

impl RateLimit {
    fn new(period: Duration) -> Self {
        RateLimit {
            period,
            last: None,
            suppressed: 0,
        }
    }

    /// `Some(number suppressed since the last emitted line)` when a line may
    /// be emitted now.
    fn ready(&mut self, now: Instant) -> Option<u64> {
        match self.last {
            Some(last) if now.saturating_duration_since(last) < self.period => {
                self.suppressed += 1;
                None
            }
            _ => {
                self.last = Some(now);
                Some(std::mem::take(&mut self.suppressed))
            }
        }
    }
}

/// The receive side; owned by the receive thread after start-up.
struct Worker {
    socket: UdpSocket,
    address: SocketAddr,
    shared: Arc<Shared>,
    tx: Sender<ForceSample>,
    /// A receiver on the same channel, used only to discard the oldest
    /// sample when the channel is full.
    oldest: Receiver<ForceSample>,
    tracker: SequenceTracker,
    counts_per_force: f64,
    counts_per_torque: f64,
    stall_timeout: Duration,
    stalled: bool,
    last_status: u32,
    gap_log: RateLimit,
    malformed_log: RateLimit,
    error_log: RateLimit,
    buf: Vec<u8>,
}

impl Worker {
    fn run(mut self) {
        while self.shared.running.load(Ordering::Acquire) {
            self.receive_one();
        }
    }

    /// Waits up to the poll interval for one datagram and processes it.
    /// Returns whether a valid record was received.
    fn receive_one(&mut self) -> bool {
        let got = match self.socket.recv(&mut self.buf) {
            Ok(n) => {
                let now = Instant::now();
                self.handle_datagram(n, now)
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                false
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => false,
            Err(e) => {
                self.shared.lock().stats.receive_errors += 1;
                if let Some(more) = self.error_log.ready(Instant::now()) {
                    debug!(address = %self.address, error = %e, more, "Net F/T receive error");
                }
                // Do not spin if the socket keeps failing immediately.
                thread::sleep(Duration::from_millis(1));
                false
            }
        };
        if !got {
            self.check_stall(Instant::now());
        }
        got
    }

    fn check_stall(&mut self, now: Instant) {
        if self.stalled {
            return;
        }
        let last = self.shared.lock().last_rx;
        if let Some(last) = last {
            let silent = now.saturating_duration_since(last);
            if silent > self.stall_timeout {
                self.stalled = true;
                self.shared.lock().stats.stall_events += 1;
                warn!(
                    address = %self.address,
                    silent_ms = silent.as_millis() as u64,
                    stall_timeout_ms = self.stall_timeout.as_millis() as u64,
                    "Net F/T stream stalled"
                );
            }
        }
    }

    fn handle_datagram(&mut self, len: usize, now: Instant) -> bool {
        let raw = match decode_record(&self.buf[..len]) {
            Ok(raw) => raw,
            Err(e) => {
                self.shared.lock().stats.malformed += 1;
                if let Some(more) = self.malformed_log.ready(now) {
                    warn!(address = %self.address, error = %e, more, "malformed Net F/T packet ignored");
                }
                return false;
            }
        };
        let event = self.tracker.observe(raw.rdt_sequence, raw.ft_sequence);
        let sample =
            ForceSample::from_raw(&raw, now, self.counts_per_force, self.counts_per_torque);
        let overflowed = event != SeqEvent::Duplicate && self.deliver(sample);

        let was_stalled = std::mem::take(&mut self.stalled);
        {
            let mut state = self.shared.lock();
            let silent = state.last_rx.map(|t| now.saturating_duration_since(t));
            state.last_rx = Some(now);
            let stats = &mut state.stats;
            stats.received += 1;
            stats.overflow_drops += u64::from(overflowed);
            match event {
                SeqEvent::First | SeqEvent::InOrder => {}
                SeqEvent::Gap(n) => stats.gaps += u64::from(n),
                SeqEvent::Reordered => stats.reordered += 1,
                SeqEvent::Duplicate => stats.duplicates += 1,
                SeqEvent::Reset => stats.sequence_resets += 1,
            }
            if raw.status != 0 {
                stats.nonzero_status += 1;
                stats.last_nonzero_status = Some(raw.status);
            }
            if event.is_newest() {
                state.latest = Some(sample);
            }
            drop(state);
            if was_stalled {
                info!(
                    address = %self.address,
                    silent_ms = silent.map_or(0, |d| d.as_millis() as u64),
                    "Net F/T stream resumed"
                );
            }
        }

        match event {
            SeqEvent::Gap(n) => {
                if let Some(more) = self.gap_log.ready(now) {
                    warn!(
                        address = %self.address,
                        skipped = n,
                        at_sequence = raw.rdt_sequence,
                        earlier_gaps_not_logged = more,
                        "Net F/T packets lost"
                    );
                }
            }
            SeqEvent::Reset => warn!(
                address = %self.address,
                sequence = raw.rdt_sequence,
                "Net F/T sequence numbering restarted"
            ),
            _ => {}
        }
        if event.is_newest() && raw.status != self.last_status {
            if raw.status != 0 {
                warn!(address = %self.address, status = format_args!("{:#010x}", raw.status), "Net F/T reports non-zero status");
            } else {
                info!(address = %self.address, "Net F/T status back to 0");
            }
            self.last_status = raw.status;
        }
        true
    }

    /// Enqueues without ever blocking; returns whether an old sample had to
    /// be discarded to make room.
    fn deliver(&self, sample: ForceSample) -> bool {
        match self.tx.try_send(sample) {
            Ok(()) => false,
            Err(TrySendError::Full(sample)) => {
                // Only this thread sends, so after removing one there is room
                // (unless a consumer raced us to it, which also makes room).
                let _ = self.oldest.try_recv();
                let _ = self.tx.try_send(sample);
                true
            }
            // Cannot happen while `self.oldest` is alive; nothing to do.
            Err(TrySendError::Disconnected(_)) => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_limit_counts_suppressed_lines() {
        let mut r = RateLimit::new(Duration::from_secs(1));
        let t0 = Instant::now();
        assert_eq!(r.ready(t0), Some(0));
        assert_eq!(r.ready(t0 + Duration::from_millis(10)), None);
        assert_eq!(r.ready(t0 + Duration::from_millis(20)), None);
        assert_eq!(r.ready(t0 + Duration::from_millis(1500)), Some(2));
    }

    #[test]
    fn lost_is_gaps_minus_reordered() {
        let s = DriverStats {
            gaps: 5,
            reordered: 2,
            ..Default::default()
        };
        assert_eq!(s.lost(), 3);
        assert_eq!(DriverStats { reordered: 1, ..s }.lost(), 4);
        assert_eq!(DriverStats { gaps: 0, ..s }.lost(), 0);
    }

    #[test]
    fn start_against_silent_port_times_out_with_clear_error() {
        // A bound socket that never answers.
        let silent = UdpSocket::bind("127.0.0.1:0").unwrap();
        let address = silent.local_addr().unwrap();
        let config = NetFtConfig {
            start_retries: 2,
            start_retry_interval: Duration::from_millis(30),
            bind: Some("127.0.0.1:0".parse().unwrap()),
            ..NetFtConfig::new(address)
        };
        let started = Instant::now();
        let err = NetFtDriver::start(config).unwrap_err();
        assert!(started.elapsed() < Duration::from_secs(2));
        match &err {
            NetFtError::StartTimeout { attempts, .. } => assert_eq!(*attempts, 3),
            other => panic!("expected StartTimeout, got {other:?}"),
        }
        let msg = err.to_string();
        assert!(msg.contains(&address.to_string()), "{msg}");
        assert!(msg.contains("3 start request"), "{msg}");
        // Three starts then one stop reached the socket.
        silent
            .set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
        let mut buf = [0u8; 64];
        let mut commands = Vec::new();
        while let Ok(n) = silent.recv(&mut buf) {
            commands.push(crate::protocol::decode_request(&buf[..n]).unwrap().command);
            if commands.len() == 4 {
                break;
            }
        }
        assert_eq!(
            commands,
            [
                Command::StartRealTime,
                Command::StartRealTime,
                Command::StartRealTime,
                Command::StopStreaming
            ]
        );
    }

    #[test]
    fn start_rejects_invalid_config_before_touching_the_network() {
        let config = NetFtConfig {
            counts_per_force: -1.0,
            ..NetFtConfig::new("127.0.0.1:1".parse().unwrap())
        };
        assert!(matches!(
            NetFtDriver::start(config),
            Err(NetFtError::InvalidConfig {
                field: "counts_per_force",
                ..
            })
        ));
    }

    #[test]
    fn health_is_computed_from_last_receive_time() {
        // Build a driver by hand around a loopback socket to test health
        // transitions without any timing dependence.
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let (_tx, rx) = crossbeam_channel::bounded(1);
        let t0 = Instant::now();
        let driver = NetFtDriver {
            address: socket.local_addr().unwrap(),
            local: socket.local_addr().unwrap(),
            socket,
            shared: Arc::new(Shared {
                running: AtomicBool::new(true),
                state: Mutex::new(State {
                    stats: DriverStats::default(),
                    latest: None,
                    last_rx: Some(t0),
                }),
            }),
            samples: rx,
            thread: Mutex::new(None),
            stall_timeout: Duration::from_millis(100),
            counts_per_force: 1.0,
            counts_per_torque: 1.0,
        };
        assert_eq!(
            driver.health_at(t0 + Duration::from_millis(100)),
            Health::Healthy
        );
        assert_eq!(
            driver.health_at(t0 + Duration::from_millis(101)),
            Health::Stalled { since: t0 }
        );
        let raw = crate::protocol::RawRecord {
            status: 0x8000_0000,
            ..Default::default()
        };
        driver.shared.lock().latest = Some(ForceSample::from_raw(&raw, t0, 1.0, 1.0));
        assert_eq!(
            driver.health_at(t0 + Duration::from_millis(1)),
            Health::Faulted(0x8000_0000)
        );
        // Stall wins over a stale status word.
        assert!(matches!(
            driver.health_at(t0 + Duration::from_secs(1)),
            Health::Stalled { .. }
        ));
        driver.shared.running.store(false, Ordering::Release);
        assert_eq!(driver.health_at(t0), Health::NotStarted);
    }
}
