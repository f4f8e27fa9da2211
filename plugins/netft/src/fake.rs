//! A scriptable, in-process fake Net F/T box for tests (feature
//! `fake-server`).
//!
//! Tests of force-dependent behaviour need a sensor that can be told to
//! misbehave on cue, deterministically: drop, reorder or duplicate packets,
//! go silent, raise status bits. Real hardware can do none of that on
//! demand, so this module implements the sensor side of RDT on a loopback
//! UDP socket, reusing the crate's own [`protocol`](crate::protocol)
//! encoding.
//!
//! ```no_run
//! use tines_netft::fake::{FakeConfig, FakeNetFt, Faults};
//! use tines_netft::NetFtDriver;
//!
//! let fake = FakeNetFt::spawn(FakeConfig::default().with_rate(7000.0));
//! let driver = NetFtDriver::start(fake.driver_config()).unwrap();
//! fake.set_faults(Faults::drop(100, 2)); // lose 2 of every 100 records
//! ```
//!
//! # Behaviour
//!
//! * Listens on `127.0.0.1:<ephemeral>` ([`FakeNetFt::addr`]).
//! * A start request (0x0002) from some address makes the fake stream to
//!   that address, with `rdt_sequence` restarting at 1; a non-zero sample
//!   count stops the stream after that many records. The first
//!   [`FakeConfig::ignore_first_starts`] start requests are ignored.
//!   Stop (0x0000) stops streaming. Bias (0x0042) makes the current signal
//!   value the zero of all following records, like the real box.
//! * Records are generated on an absolute schedule at
//!   [`FakeConfig::rate_hz`] and sent in bursts of whatever is due, waking
//!   about once per millisecond: this keeps the long-run rate exact without
//!   needing sub-millisecond sleeps. If the server falls behind by more
//!   than [`FakeConfig::max_burst`] records (a loaded machine), it skips the
//!   backlog instead of flooding the receiver, and counts a
//!   [`FakeStats::schedule_slips`]; skipped records are never generated, so
//!   they do not consume sequence numbers.
//! * `ft_sequence` increases by one per generated record for the lifetime
//!   of the fake, across restarts of the stream.
//! * The signal is a function of the time in seconds since the fake was
//!   spawned, returning `[Fx, Fy, Fz, Tx, Ty, Tz]` in N and N·m, which the
//!   fake converts to counts with its own counts-per-unit.
//! * Optionally ([`FakeConfig::with_http`]) serves `/netftapi2.xml` with
//!   its `cfgcpf`/`cfgcpt` over HTTP on another loopback port.
//!
//! [`FakeStats`] reports exactly what was sent and which faults were
//! applied, so tests can compare the driver's counters with the truth.

use std::fmt;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use crate::config::NetFtConfig;
use crate::protocol::{decode_request, encode_record, Command, RawRecord, Request, RECORD_LEN};

/// The fake's signal: seconds since spawn → `[Fx, Fy, Fz, Tx, Ty, Tz]`.
pub type Signal = Arc<dyn Fn(f64) -> [f64; 6] + Send + Sync>;

/// How the fake behaves when spawned.
#[derive(Clone)]
pub struct FakeConfig {
    /// Records per second while streaming. Default 1000.
    pub rate_hz: f64,
    /// Counts per force unit used to encode the signal. Default 1e6.
    pub counts_per_force: f64,
    /// Counts per torque unit used to encode the signal. Default 1e6.
    pub counts_per_torque: f64,
    /// The wrench to report over time. Default: constant
    /// `[1, 2, 3, 0.1, 0.2, 0.3]`.
    pub signal: Signal,
    /// Number of start requests to ignore before obeying one. Default 0.
    pub ignore_first_starts: u32,
    /// Initial status word of every record. Default 0.
    pub status: u32,
    /// Initial faults. Default none.
    pub faults: Faults,
    /// Whether to serve `/netftapi2.xml` over HTTP. Default false.
    pub serve_http: bool,
    /// Most records sent in one burst before the schedule is allowed to
    /// slip. Default 64.
    pub max_burst: u32,
}

impl Default for FakeConfig {
    fn default() -> Self {
        FakeConfig {
            rate_hz: 1000.0,
            counts_per_force: 1_000_000.0,
            counts_per_torque: 1_000_000.0,
            signal: Arc::new(|_| [1.0, 2.0, 3.0, 0.1, 0.2, 0.3]),
            ignore_first_starts: 0,
            status: 0,
            faults: Faults::default(),
            serve_http: false,
            max_burst: 64,
        }
    }
}

impl fmt::Debug for FakeConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FakeConfig")
            .field("rate_hz", &self.rate_hz)
            .field("counts_per_force", &self.counts_per_force)
            .field("counts_per_torque", &self.counts_per_torque)
            .field("ignore_first_starts", &self.ignore_first_starts)
            .field("status", &self.status)
            .field("faults", &self.faults)
            .field("serve_http", &self.serve_http)
            .field("max_burst", &self.max_burst)
            .finish_non_exhaustive()
    }
}

impl FakeConfig {
    /// Sets the streaming rate (records per second).
    pub fn with_rate(mut self, hz: f64) -> Self {
        self.rate_hz = hz;
        self
    }

    /// Sets the signal (seconds since spawn → wrench in N, N·m).
    pub fn with_signal(mut self, f: impl Fn(f64) -> [f64; 6] + Send + Sync + 'static) -> Self {
        self.signal = Arc::new(f);
        self
    }

    /// Sets the counts per unit used to encode the signal.
    pub fn with_counts(mut self, counts_per_force: f64, counts_per_torque: f64) -> Self {
        self.counts_per_force = counts_per_force;
        self.counts_per_torque = counts_per_torque;
        self
    }

    /// Ignores the first `n` start requests.
    pub fn ignoring_first_starts(mut self, n: u32) -> Self {
        self.ignore_first_starts = n;
        self
    }

    /// Sets the initial status word.
    pub fn with_status(mut self, status: u32) -> Self {
        self.status = status;
        self
    }

    /// Sets the initial faults.
    pub fn with_faults(mut self, faults: Faults) -> Self {
        self.faults = faults;
        self
    }

    /// Also serves `/netftapi2.xml` over HTTP.
    pub fn with_http(mut self) -> Self {
        self.serve_http = true;
        self
    }
}

/// Periodic packet faults, counted over the records generated since they
/// were set (the first is record 1). A period of 0 disables that fault.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Faults {
    /// Every `drop_every` records, drop `drop_count` consecutive ones
    /// (records `n·drop_every .. n·drop_every + drop_count - 1`). Dropped
    /// records consume sequence numbers, like packets lost on the wire.
    pub drop_every: u32,
    /// How many to drop each period; at most `drop_every - 1`.
    pub drop_count: u32,
    /// Every `reorder_every`-th record is held back and sent right after
    /// the next record that is sent.
    pub reorder_every: u32,
    /// Every `duplicate_every`-th record is sent twice.
    pub duplicate_every: u32,
}

impl Faults {
    /// No faults.
    pub fn none() -> Self {
        Faults::default()
    }

    /// Drops `count` consecutive records every `every` records.
    pub fn drop(every: u32, count: u32) -> Self {
        Faults {
            drop_every: every,
            drop_count: count,
            ..Faults::default()
        }
    }

    /// Swaps every `every`-th record with the one after it.
    pub fn reorder(every: u32) -> Self {
        Faults {
            reorder_every: every,
            ..Faults::default()
        }
    }

    /// Sends every `every`-th record twice.
    pub fn duplicate(every: u32) -> Self {
        Faults {
            duplicate_every: every,
            ..Faults::default()
        }
    }

    fn hits(period: u32, k: u64) -> bool {
        period > 0 && k.is_multiple_of(u64::from(period))
    }

    fn drops(&self, k: u64) -> bool {
        if self.drop_every == 0 {
            return false;
        }
        let count = self.drop_count.min(self.drop_every - 1);
        k >= u64::from(self.drop_every) && k % u64::from(self.drop_every) < u64::from(count)
    }
}

/// What the fake has done so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FakeStats {
    /// Records generated (sequence numbers used), sent or not.
    pub generated: u64,
    /// Record datagrams actually sent, duplicates included.
    pub sent: u64,
    /// Records dropped by [`Faults`] (or held for reordering when the stream
    /// stopped).
    pub dropped: u64,
    /// Records sent late, after a newer one.
    pub reordered: u64,
    /// Extra copies sent.
    pub duplicated: u64,
    /// Start requests ignored because of `ignore_first_starts`.
    pub starts_ignored: u32,
    /// Times the schedule slipped because the fake fell behind.
    pub schedule_slips: u64,
    /// HTTP requests served.
    pub http_requests: u64,
    /// Whether the fake is currently streaming.
    pub streaming: bool,
    /// Whether the RDT thread has observed an ongoing [`FakeNetFt::stall`].
    /// Once this is true, `sent` and the fault counts no longer change
    /// until the stall ends, so tests can compare them with a driver.
    pub stalled: bool,
}

struct Control {
    faults: Faults,
    faults_generation: u64,
    status: u32,
    stall_until: Option<Instant>,
    signal: Signal,
    requests: Vec<Request>,
    client: Option<SocketAddr>,
    stats: FakeStats,
}

fn lock(control: &Mutex<Control>) -> MutexGuard<'_, Control> {
    control.lock().unwrap_or_else(|p| p.into_inner())
}

/// A running fake Net F/T. Stops its threads when dropped.
pub struct FakeNetFt {
    addr: SocketAddr,
    inject: UdpSocket,
    http_addr: Option<SocketAddr>,
    counts: (f64, f64),
    control: Arc<Mutex<Control>>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
}

impl fmt::Debug for FakeNetFt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FakeNetFt")
            .field("addr", &self.addr)
            .field("http_addr", &self.http_addr)
            .finish_non_exhaustive()
    }
}

impl FakeNetFt {
    /// Starts the fake. Panics if no loopback socket can be bound, which
    /// only happens on a broken test machine.
    pub fn spawn(config: FakeConfig) -> FakeNetFt {
        FakeNetFt::try_spawn(config).expect("fake Net F/T: cannot bind a loopback socket")
    }

    /// Starts the fake, returning socket errors instead of panicking.
    pub fn try_spawn(config: FakeConfig) -> std::io::Result<FakeNetFt> {
        assert!(
            config.rate_hz.is_finite() && config.rate_hz > 0.0,
            "fake Net F/T: rate_hz must be > 0"
        );
        let socket = UdpSocket::bind("127.0.0.1:0")?;
        let addr = socket.local_addr()?;
        let inject = socket.try_clone()?;
        let epoch = Instant::now();
        let stop = Arc::new(AtomicBool::new(false));
        let control = Arc::new(Mutex::new(Control {
            faults: config.faults,
            faults_generation: 0,
            status: config.status,
            stall_until: None,
            signal: Arc::clone(&config.signal),
            requests: Vec::new(),
            client: None,
            stats: FakeStats::default(),
        }));

        let mut threads = Vec::new();
        let mut http_addr = None;
        if config.serve_http {
            let listener = TcpListener::bind("127.0.0.1:0")?;
            listener.set_nonblocking(true)?;
            http_addr = Some(listener.local_addr()?);
            let xml = format!(
                "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<netft>\n\
                 <cfgcpf>{}</cfgcpf>\n<cfgcpt>{}</cfgcpt>\n\
                 <scfgfu>N</scfgfu>\n<scfgtu>Nm</scfgtu>\n</netft>\n",
                config.counts_per_force, config.counts_per_torque
            );
            let (stop, control) = (Arc::clone(&stop), Arc::clone(&control));
            threads.push(
                thread::Builder::new()
                    .name("fake-netft-http".into())
                    .spawn(move || serve_http(listener, xml, stop, control))?,
            );
        }

        let server = Server {
            socket,
            control: Arc::clone(&control),
            stop: Arc::clone(&stop),
            epoch,
            rate_hz: config.rate_hz,
            counts_per_force: config.counts_per_force,
            counts_per_torque: config.counts_per_torque,
            max_burst: u64::from(config.max_burst.max(1)),
            starts_to_ignore: config.ignore_first_starts,
            client: None,
            streaming: false,
            remaining: None,
            rdt_sequence: 0,
            ft_sequence: 0,
            segment_start: epoch,
            segment_sent: 0,
            paused: false,
            held: None,
            bias: [0; 6],
            faults_generation: 0,
            fault_index: 0,
        };
        threads.push(
            thread::Builder::new()
                .name("fake-netft-rdt".into())
                .spawn(move || server.run())?,
        );
        Ok(FakeNetFt {
            addr,
            inject,
            http_addr,
            counts: (config.counts_per_force, config.counts_per_torque),
            control,
            stop,
            threads,
        })
    }

    /// The RDT (UDP) address to point a driver at.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The HTTP address, when spawned [`with_http`](FakeConfig::with_http).
    pub fn http_addr(&self) -> Option<SocketAddr> {
        self.http_addr
    }

    /// A driver configuration for this fake: loopback bind, the fake's
    /// counts per unit, and a short start-retry interval. Other fields
    /// have their defaults.
    pub fn driver_config(&self) -> NetFtConfig {
        NetFtConfig {
            bind: Some(SocketAddr::from(([127, 0, 0, 1], 0))),
            counts_per_force: self.counts.0,
            counts_per_torque: self.counts.1,
            start_retry_interval: Duration::from_millis(100),
            ..NetFtConfig::new(self.addr)
        }
    }

    /// Replaces the faults; their periods count from the next record.
    pub fn set_faults(&self, faults: Faults) {
        let mut c = lock(&self.control);
        c.faults = faults;
        c.faults_generation += 1;
    }

    /// Sends nothing for `duration` from now (the box freezes: no sequence
    /// numbers are used meanwhile), then resumes on a fresh schedule.
    pub fn stall(&self, duration: Duration) {
        lock(&self.control).stall_until = Some(Instant::now() + duration);
    }

    /// Sets the status word of all following records.
    pub fn set_status(&self, status: u32) {
        lock(&self.control).status = status;
    }

    /// Replaces the signal (seconds since spawn → wrench).
    pub fn set_signal(&self, f: impl Fn(f64) -> [f64; 6] + Send + Sync + 'static) {
        lock(&self.control).signal = Arc::new(f);
    }

    /// Every well-formed request received, in order.
    pub fn requests_seen(&self) -> Vec<Request> {
        lock(&self.control).requests.clone()
    }

    /// A snapshot of what the fake has done.
    pub fn stats(&self) -> FakeStats {
        lock(&self.control).stats
    }

    /// Sends `bytes` as one datagram from the RDT socket to the current
    /// client (the sender of the last obeyed start request), e.g. to test
    /// how a driver handles malformed packets. Returns whether it was sent.
    pub fn send_raw(&self, bytes: &[u8]) -> bool {
        let client = lock(&self.control).client;
        client.is_some_and(|c| self.inject.send_to(bytes, c).is_ok())
    }

    /// Starts a stall long enough for any test and waits until the RDT
    /// thread has observed it, so that [`stats`](Self::stats) is final.
    /// End it with `stall(Duration::ZERO)`.
    pub fn freeze(&self) -> FakeStats {
        self.stall(Duration::from_secs(3600));
        let deadline = Instant::now() + Duration::from_secs(5);
        loop {
            let stats = self.stats();
            if stats.stalled || !stats.streaming || Instant::now() > deadline {
                return stats;
            }
            thread::sleep(TICK);
        }
    }

    /// Whether the fake is currently streaming.
    pub fn is_streaming(&self) -> bool {
        lock(&self.control).stats.streaming
    }
}

impl Drop for FakeNetFt {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// Longest the RDT thread waits for a request before checking its state.
const IDLE_WAIT: Duration = Duration::from_millis(5);
/// Shortest wait: the burst granularity.
const TICK: Duration = Duration::from_millis(1);

struct Server {
    socket: UdpSocket,
    control: Arc<Mutex<Control>>,
    stop: Arc<AtomicBool>,
    epoch: Instant,
    rate_hz: f64,
    counts_per_force: f64,
    counts_per_torque: f64,
    max_burst: u64,
    starts_to_ignore: u32,
    client: Option<SocketAddr>,
    streaming: bool,
    remaining: Option<u32>,
    rdt_sequence: u32,
    ft_sequence: u32,
    segment_start: Instant,
    segment_sent: u64,
    paused: bool,
    held: Option<[u8; RECORD_LEN]>,
    bias: [i64; 6],
    faults_generation: u64,
    fault_index: u64,
}

/// What the generator needs from [`Control`] for one burst.
struct Snapshot {
    faults: Faults,
    status: u32,
    signal: Signal,
}

impl Server {
    fn run(mut self) {
        let mut buf = [0u8; 512];
        while !self.stop.load(Ordering::Acquire) {
            self.stream_due();
            let wait = self.wait_time();
            if self.socket.set_read_timeout(Some(wait)).is_err() {
                thread::sleep(wait);
            }
            if let Ok((n, from)) = self.socket.recv_from(&mut buf) {
                self.handle_request(&buf[..n], from);
            }
        }
    }

    fn wait_time(&self) -> Duration {
        if !self.streaming || self.paused {
            return IDLE_WAIT;
        }
        let next =
            self.segment_start + Duration::from_secs_f64(self.segment_sent as f64 / self.rate_hz);
        next.saturating_duration_since(Instant::now())
            .clamp(TICK, IDLE_WAIT)
    }

    fn counts(&self, t: f64, signal: &Signal) -> [i64; 6] {
        let v = signal(t);
        let mut out = [0i64; 6];
        for (k, value) in v.iter().enumerate() {
            let scale = if k < 3 {
                self.counts_per_force
            } else {
                self.counts_per_torque
            };
            // `as` saturates for out-of-range floats and maps NaN to 0.
            out[k] = (value * scale).round() as i64;
        }
        out
    }

    fn handle_request(&mut self, bytes: &[u8], from: SocketAddr) {
        let Ok(request) = decode_request(bytes) else {
            return;
        };
        let mut c = lock(&self.control);
        c.requests.push(request);
        match request.command {
            Command::StartRealTime => {
                if self.starts_to_ignore > 0 {
                    self.starts_to_ignore -= 1;
                    c.stats.starts_ignored += 1;
                    return;
                }
                if self.held.take().is_some() {
                    c.stats.dropped += 1;
                }
                self.client = Some(from);
                c.client = Some(from);
                self.streaming = true;
                self.remaining = (request.sample_count > 0).then_some(request.sample_count);
                self.rdt_sequence = 0;
                self.segment_start = Instant::now();
                self.segment_sent = 0;
                self.paused = false;
                c.stats.streaming = true;
            }
            Command::StopStreaming => {
                self.streaming = false;
                if self.held.take().is_some() {
                    c.stats.dropped += 1;
                }
                c.stats.streaming = false;
            }
            Command::SetSoftwareBias => {
                let signal = Arc::clone(&c.signal);
                drop(c);
                let t = self.epoch.elapsed().as_secs_f64();
                self.bias = self.counts(t, &signal);
            }
            Command::Other(_) => {}
        }
    }

    fn stream_due(&mut self) {
        if !self.streaming {
            return;
        }
        let Some(client) = self.client else {
            return;
        };
        let now = Instant::now();
        let snapshot = {
            let mut c = lock(&self.control);
            if c.stall_until.is_some_and(|until| now < until) {
                self.paused = true;
                c.stats.stalled = true;
                return;
            }
            c.stall_until = None;
            c.stats.stalled = false;
            if c.faults_generation != self.faults_generation {
                self.faults_generation = c.faults_generation;
                self.fault_index = 0;
            }
            Snapshot {
                faults: c.faults,
                status: c.status,
                signal: Arc::clone(&c.signal),
            }
        };
        if std::mem::take(&mut self.paused) {
            self.segment_start = now;
            self.segment_sent = 0;
        }

        let elapsed = now
            .saturating_duration_since(self.segment_start)
            .as_secs_f64();
        let due_total = (elapsed * self.rate_hz).floor() as u64 + 1;
        let mut due = due_total.saturating_sub(self.segment_sent);
        let mut delta = FakeStats::default();
        if due > self.max_burst {
            delta.schedule_slips += 1;
            due = self.max_burst;
            self.segment_sent = due_total - due;
        }

        // Time base of the segment, relative to the signal's epoch.
        let t0 = self
            .segment_start
            .saturating_duration_since(self.epoch)
            .as_secs_f64();
        for _ in 0..due {
            // Evaluate the signal at the record's scheduled time, so a
            // burst carries a smooth signal rather than one repeated value.
            let t = t0 + self.segment_sent as f64 / self.rate_hz;
            let values = self.counts(t, &snapshot.signal);
            self.segment_sent += 1;
            self.generate(client, &snapshot, &values, &mut delta);
            if let Some(left) = self.remaining.as_mut() {
                *left -= 1;
                if *left == 0 {
                    self.streaming = false;
                    if self.held.take().is_some() {
                        delta.dropped += 1;
                    }
                    break;
                }
            }
        }

        let mut c = lock(&self.control);
        let s = &mut c.stats;
        s.generated += delta.generated;
        s.sent += delta.sent;
        s.dropped += delta.dropped;
        s.reordered += delta.reordered;
        s.duplicated += delta.duplicated;
        s.schedule_slips += delta.schedule_slips;
        s.streaming = self.streaming;
    }

    fn send(&self, client: SocketAddr, bytes: &[u8]) -> bool {
        self.socket.send_to(bytes, client).is_ok()
    }

    fn generate(
        &mut self,
        client: SocketAddr,
        snapshot: &Snapshot,
        values: &[i64; 6],
        delta: &mut FakeStats,
    ) {
        self.rdt_sequence = self.rdt_sequence.wrapping_add(1);
        self.ft_sequence = self.ft_sequence.wrapping_add(1);
        self.fault_index += 1;
        let k = self.fault_index;
        let c =
            |i: usize| (values[i] - self.bias[i]).clamp(i32::MIN.into(), i32::MAX.into()) as i32;
        let record = RawRecord {
            rdt_sequence: self.rdt_sequence,
            ft_sequence: self.ft_sequence,
            status: snapshot.status,
            force_counts: [c(0), c(1), c(2)],
            torque_counts: [c(3), c(4), c(5)],
        };
        let bytes = encode_record(&record);
        delta.generated += 1;

        let faults = &snapshot.faults;
        if faults.drops(k) {
            delta.dropped += 1;
            return;
        }
        if Faults::hits(faults.reorder_every, k) && self.held.is_none() {
            self.held = Some(bytes);
            return;
        }
        if self.send(client, &bytes) {
            delta.sent += 1;
        }
        if Faults::hits(faults.duplicate_every, k) && self.send(client, &bytes) {
            delta.sent += 1;
            delta.duplicated += 1;
        }
        if let Some(late) = self.held.take() {
            if self.send(client, &late) {
                delta.sent += 1;
                delta.reordered += 1;
            }
        }
    }
}

fn serve_http(
    listener: TcpListener,
    xml: String,
    stop: Arc<AtomicBool>,
    control: Arc<Mutex<Control>>,
) {
    while !stop.load(Ordering::Acquire) {
        match listener.accept() {
            Ok((conn, _)) => {
                if answer_http(conn, &xml).is_ok() {
                    lock(&control).stats.http_requests += 1;
                }
            }
            Err(_) => thread::sleep(IDLE_WAIT),
        }
    }
}

fn answer_http(mut conn: TcpStream, xml: &str) -> std::io::Result<()> {
    conn.set_nonblocking(false)?;
    conn.set_read_timeout(Some(Duration::from_secs(1)))?;
    conn.set_write_timeout(Some(Duration::from_secs(1)))?;
    let mut request = Vec::new();
    let mut buf = [0u8; 1024];
    while !request.windows(4).any(|w| w == b"\r\n\r\n") && request.len() < 16 * 1024 {
        let n = conn.read(&mut buf)?;
        if n == 0 {
            break;
        }
        request.extend_from_slice(&buf[..n]);
    }
    let head = String::from_utf8_lossy(&request);
    let mut words = head.split_whitespace();
    let (method, target) = (words.next().unwrap_or(""), words.next().unwrap_or(""));
    let path = target.split('?').next().unwrap_or("");
    let response = if method == "GET" && path == "/netftapi2.xml" {
        format!(
            "HTTP/1.0 200 OK\r\nContent-Type: text/xml\r\nContent-Length: {}\r\n\r\n{xml}",
            xml.len()
        )
    } else {
        "HTTP/1.0 404 Not Found\r\nContent-Length: 0\r\n\r\n".to_owned()
    };
    conn.write_all(response.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drop_schedule() {
        let f = Faults::drop(10, 3);
        let dropped: Vec<u64> = (1..=35).filter(|&k| f.drops(k)).collect();
        assert_eq!(dropped, [10, 11, 12, 20, 21, 22, 30, 31, 32]);
        // Never drops everything.
        let all = Faults::drop(1, 5);
        assert!((1..100).all(|k| !all.drops(k)));
        let capped = Faults::drop(3, 9);
        assert_eq!((1..=9).filter(|&k| capped.drops(k)).count(), 5);
    }

    #[test]
    fn answers_requests_and_streams_counted_samples() {
        let fake = FakeNetFt::spawn(FakeConfig::default().with_rate(2000.0));
        let client = UdpSocket::bind("127.0.0.1:0").unwrap();
        client
            .set_read_timeout(Some(Duration::from_secs(2)))
            .unwrap();
        client
            .send_to(
                &crate::protocol::encode_request(Command::StartRealTime, 5),
                fake.addr(),
            )
            .unwrap();
        let mut buf = [0u8; 64];
        let mut seqs = Vec::new();
        for _ in 0..5 {
            let n = client.recv(&mut buf).unwrap();
            let rec = crate::protocol::decode_record(&buf[..n]).unwrap();
            assert_eq!(rec.force_counts, [1_000_000, 2_000_000, 3_000_000]);
            assert_eq!(rec.torque_counts, [100_000, 200_000, 300_000]);
            seqs.push(rec.rdt_sequence);
        }
        assert_eq!(seqs, [1, 2, 3, 4, 5]);
        let deadline = Instant::now() + Duration::from_secs(2);
        while fake.is_streaming() && Instant::now() < deadline {
            thread::sleep(Duration::from_millis(1));
        }
        let stats = fake.stats();
        assert!(!stats.streaming);
        assert_eq!((stats.generated, stats.sent), (5, 5));
        assert_eq!(
            fake.requests_seen(),
            [Request {
                command: Command::StartRealTime,
                sample_count: 5
            }]
        );
    }
}
