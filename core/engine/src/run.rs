//! Ticking a tree at a rate, in real or simulated time, until it finishes or is stopped.
//!
//! Real time paces ticks against absolute deadlines (so error does not accumulate),
//! sleeping until shortly before each deadline and spinning the rest: an OS sleep alone
//! overshoots by tens of microseconds, too much for a 1 kHz loop. Simulated time
//! advances the clock by exactly one period per tick, so a run is reproducible and
//! runs as fast as the nodes allow.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::status::Status;
use crate::tree::Tree;

/// How to run a tree.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Ticks per second (BehaviorTree.CPP-style trees and the paper's controller: 20 Hz).
    pub rate_hz: f64,
    pub max_ticks: Option<u64>,
    pub simulated_time: bool,
    /// How long before a deadline to stop sleeping and spin (real time only).
    pub spin: Duration,
    /// Set (e.g. by Ctrl-C) to halt the running nodes and stop.
    pub stop: Option<Arc<AtomicBool>>,
    /// Receives each tick's time in nanoseconds before the tick, for code outside the
    /// tree (drivers, plugin services) that needs the engine clock.
    pub clock: Option<Arc<AtomicU64>>,
    /// Watches each tick against a wall-clock deadline (see [`Watchdog`]).
    pub watchdog: Option<Watchdog>,
}

/// A per-tick deadline, checked from a thread of its own so that a node whose tick
/// never returns is still noticed (and a stop request is still answered).
#[derive(Clone)]
pub struct Watchdog {
    /// Longest a tick (or the final halt) may take, in wall time, before it overruns.
    pub deadline: Duration,
    /// How long after an overrun, or after a stop request made during a tick, the tick
    /// may still take to return before it is given up on.
    pub grace: Duration,
    /// Called on the watchdog's thread when a tick overruns, while it still runs, with
    /// the path of the leaf ticking and the time so far: stop motion here. If the tick
    /// then returns, the run ends as interrupted with [`RunReport::overrun`] set.
    pub on_overrun: OverrunHook,
    /// Called on the watchdog's thread when the tick is given up on: the run cannot end
    /// normally, so this ends the process.
    pub on_stuck: StuckHook,
}

/// See [`Watchdog::on_overrun`]: (leaf path, time the tick has run).
pub type OverrunHook = Arc<dyn Fn(&str, Duration) + Send + Sync>;
/// See [`Watchdog::on_stuck`].
pub type StuckHook = Arc<dyn Fn(Stuck<'_>) + Send + Sync>;

impl std::fmt::Debug for Watchdog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Watchdog")
            .field("deadline", &self.deadline)
            .field("grace", &self.grace)
            .finish_non_exhaustive()
    }
}

/// A tick that did not return in time.
#[derive(Clone, Copy, Debug)]
pub struct Stuck<'a> {
    /// Path of the leaf that is ticking (or halting).
    pub node: &'a str,
    /// How long the tick has run.
    pub elapsed: Duration,
    /// True when a stop request went unanswered; false for a deadline overrun.
    pub stop_requested: bool,
}

/// A tick that overran the watchdog's deadline but returned.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Overrun {
    pub node: String,
    pub tick: u64,
    pub elapsed: Duration,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            rate_hz: 20.0,
            max_ticks: None,
            simulated_time: false,
            spin: Duration::from_micros(200),
            stop: None,
            clock: None,
            watchdog: None,
        }
    }
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunOutcome {
    Finished(Status),
    /// `max_ticks` reached with the tree still RUNNING; running nodes were halted.
    TickLimit {
        halted: usize,
    },
    /// Stopped from outside; running nodes were halted.
    Interrupted {
        halted: usize,
    },
}

#[derive(Clone, Debug)]
pub struct RunReport {
    pub outcome: RunOutcome,
    pub ticks: u64,
    /// Time on the run's clock (simulated time when simulated).
    pub clock: Duration,
    pub wall: Duration,
    /// Set when the run ended because a tick overran the watchdog's deadline.
    pub overrun: Option<Overrun>,
}

/// The clock a run uses; also the source of `now` for the first tick.
pub struct Pacer {
    period: Duration,
    simulated: bool,
    spin: Duration,
    start: Instant,
    ticks: u64,
    overruns: u64,
    /// Decaying peak of how late sleeps wake; see [`Pacer::wait_next`].
    oversleep: Duration,
}

impl Pacer {
    pub fn new(rate_hz: f64, simulated: bool, spin: Duration) -> Result<Self, String> {
        if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= 100_000.0) {
            return Err(format!(
                "tick rate must be between 0 and 100000 Hz, got {rate_hz}"
            ));
        }
        Ok(Pacer {
            period: Duration::from_secs_f64(1.0 / rate_hz),
            simulated,
            spin,
            start: Instant::now(),
            ticks: 0,
            overruns: 0,
            oversleep: Duration::ZERO,
        })
    }

    /// Waits for the next tick's deadline (real time) and returns the tick's time.
    ///
    /// A tick that starts more than a whole period late skips the deadlines it missed
    /// (counted in [`Pacer::overruns`]) rather than firing a burst of catch-up ticks.
    pub fn wait_next(&mut self) -> Duration {
        let mut due = self.period.mul_f64(self.ticks as f64);
        self.ticks += 1;
        if self.simulated {
            return due;
        }
        let mut now = Instant::now();
        let elapsed = now - self.start;
        if elapsed > due + self.period {
            let behind = ((elapsed - due).as_secs_f64() / self.period.as_secs_f64()).floor() as u64;
            self.overruns += behind;
            self.ticks += behind;
            due = self.period.mul_f64((self.ticks - 1) as f64);
            now = Instant::now();
        }
        let deadline = self.start + due;
        let margin = self.spin.max(self.oversleep);
        if deadline > now + margin {
            let wake = deadline - margin;
            std::thread::sleep(wake - now);
            // How late the OS woke us, as a slowly decaying peak: the margin grows to cover
            // this machine's sleep overshoot (virtual machines overshoot by far more than
            // bare metal), capped below the period.
            let late = Instant::now().saturating_duration_since(wake);
            self.oversleep = late
                .max(self.oversleep.mul_f64(0.995))
                .min(self.period.mul_f64(0.9));
        }
        while Instant::now() < deadline {
            std::hint::spin_loop();
        }
        self.start.elapsed()
    }

    /// Deadlines skipped because a tick ran more than a period late.
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// Time of the last tick on this clock.
    pub fn clock(&self) -> Duration {
        if self.simulated {
            self.period.mul_f64(self.ticks.saturating_sub(1) as f64)
        } else {
            self.start.elapsed()
        }
    }

    pub fn start(&self) -> Instant {
        self.start
    }

    pub fn period(&self) -> Duration {
        self.period
    }
}

/// Re-ticks at once, without waiting for the next period, at most this many times in a
/// row: a tree that asks for a wake-up forever (Repeat -1 over a synchronous child) still
/// sees time pass, in simulated time too.
pub const MAX_WAKEUPS_PER_PERIOD: u32 = 1000;

/// Ticks `tree` until it returns SUCCESS, FAILURE or SKIPPED, the tick limit, or a stop
/// request. A tick that asks for a wake-up (see [`Tree::wake_requested`]) is followed by
/// another at once, at the same clock time in simulated time; every tick counts toward
/// `max_ticks`.
pub fn run(tree: &mut Tree, opts: &RunOptions) -> Result<RunReport, String> {
    let pacer = Pacer::new(opts.rate_hz, opts.simulated_time, opts.spin)?;
    match &opts.watchdog {
        None => Ok(run_loop(tree, opts, pacer, None)),
        Some(w) => {
            if w.deadline.is_zero() {
                return Err("the tick deadline must be longer than 0 s".into());
            }
            let watch = Watch::default();
            let activity = tree.activity();
            std::thread::scope(|scope| {
                let watcher = std::thread::Builder::new()
                    .name("tines-watchdog".into())
                    .spawn_scoped(scope, || watch.guard(w, &activity, opts.stop.as_deref()))
                    .map_err(|e| format!("cannot start the tick watchdog: {e}"))?;
                let report = run_loop(tree, opts, pacer, Some(&watch));
                watch.finished.store(true, Ordering::SeqCst);
                watcher.thread().unpark();
                let _ = watcher.join();
                Ok(report)
            })
        }
    }
}

/// What the run loop shares with its watchdog.
#[derive(Default)]
struct Watch {
    /// Wall time (ns since `epoch`) the current tick or halt began; 0 when none runs.
    busy_since: AtomicU64,
    /// Bumped at every tick, so the watchdog reports each overrun once.
    tick: AtomicU64,
    /// The tick the watchdog reported as overrun, and how long it had taken (ns).
    overrun_tick: AtomicU64,
    overrun_ns: AtomicU64,
    finished: AtomicBool,
    epoch: std::sync::OnceLock<Instant>,
}

impl Watch {
    fn now_ns(&self) -> u64 {
        (self.epoch.get_or_init(Instant::now).elapsed().as_nanos() as u64).max(1)
    }

    fn enter(&self) {
        self.tick.fetch_add(1, Ordering::SeqCst);
        self.busy_since.store(self.now_ns(), Ordering::SeqCst);
    }

    fn leave(&self) {
        self.busy_since.store(0, Ordering::SeqCst);
    }

    /// The watchdog thread's loop.
    fn guard(&self, w: &Watchdog, activity: &crate::tree::Activity, stop: Option<&AtomicBool>) {
        let poll = (w.deadline / 4).clamp(Duration::from_millis(1), Duration::from_millis(20));
        let mut reported: Option<(u64, u64)> = None; // (tick, when)
        let mut stop_seen: Option<(u64, u64)> = None;
        while !self.finished.load(Ordering::SeqCst) {
            std::thread::park_timeout(poll);
            let since = self.busy_since.load(Ordering::SeqCst);
            if since == 0 {
                continue;
            }
            let tick = self.tick.load(Ordering::SeqCst);
            let now = self.now_ns();
            let elapsed = Duration::from_nanos(now.saturating_sub(since));
            let grace = w.grace.as_nanos() as u64;
            if elapsed > w.deadline && reported.is_none_or(|(t, _)| t != tick) {
                self.overrun_ns
                    .store(elapsed.as_nanos() as u64, Ordering::SeqCst);
                self.overrun_tick.store(tick, Ordering::SeqCst);
                reported = Some((tick, now));
                (w.on_overrun)(activity.node(), elapsed);
            }
            if stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
                if stop_seen.is_none_or(|(t, _)| t != tick) {
                    stop_seen = Some((tick, now));
                }
            } else {
                stop_seen = None;
            }
            let stuck_after_overrun = reported.is_some_and(|(t, at)| t == tick && now - at > grace);
            let stuck_after_stop = stop_seen.is_some_and(|(t, at)| t == tick && now - at > grace);
            if stuck_after_overrun || stuck_after_stop {
                (w.on_stuck)(Stuck {
                    node: activity.node(),
                    elapsed,
                    stop_requested: stuck_after_stop && !stuck_after_overrun,
                });
                return;
            }
        }
    }

    /// The overrun of the tick that just returned, if the watchdog saw one.
    fn overrun_of_last_tick(&self, activity: &crate::tree::Activity) -> Option<Overrun> {
        let t = self.tick.load(Ordering::SeqCst);
        (self.overrun_tick.load(Ordering::SeqCst) == t && t > 0).then(|| Overrun {
            node: activity.node().to_string(),
            tick: t,
            elapsed: Duration::from_nanos(self.overrun_ns.load(Ordering::SeqCst)),
        })
    }
}

fn run_loop(
    tree: &mut Tree,
    opts: &RunOptions,
    mut pacer: Pacer,
    watch: Option<&Watch>,
) -> RunReport {
    let wall = Instant::now();
    let stopped = || opts.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst));
    let activity = watch.map(|_| tree.activity());
    let halt = |tree: &mut Tree| {
        if let Some(w) = watch {
            w.enter();
        }
        let n = tree.halt();
        if let Some(w) = watch {
            w.leave();
        }
        n
    };
    let mut ticks = 0;
    let mut overrun = None;
    let mut wakeups = 0;
    let mut woke = false;
    let outcome = loop {
        if stopped() {
            break RunOutcome::Interrupted { halted: halt(tree) };
        }
        if opts.max_ticks.is_some_and(|m| ticks >= m) {
            break RunOutcome::TickLimit { halted: halt(tree) };
        }
        let now = if woke && wakeups < MAX_WAKEUPS_PER_PERIOD {
            wakeups += 1;
            pacer.clock()
        } else {
            wakeups = 0;
            pacer.wait_next()
        };
        if let Some(c) = &opts.clock {
            c.store(now.as_nanos() as u64, Ordering::Release);
        }
        ticks += 1;
        if let Some(w) = watch {
            w.enter();
        }
        let s = tree.tick(now);
        if let (Some(w), Some(a)) = (watch, &activity) {
            w.leave();
            overrun = w.overrun_of_last_tick(a);
        }
        tree.tidy();
        if overrun.is_some() {
            break RunOutcome::Interrupted { halted: halt(tree) };
        }
        if s != Status::Running {
            break RunOutcome::Finished(s);
        }
        woke = tree.wake_requested();
    };
    RunReport {
        outcome,
        ticks,
        clock: pacer.clock(),
        wall: wall.elapsed(),
        overrun,
    }
}

/// Lateness of tick starts against their deadlines, in microseconds.
#[derive(Clone, Debug)]
pub struct Jitter {
    pub ticks: usize,
    pub overruns: u64,
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

/// Runs an empty real-time loop at `rate_hz` for `seconds` and reports how late each
/// tick started. This is the pacing a tree gets from [`run`].
pub fn measure_jitter(rate_hz: f64, seconds: f64, spin: Duration) -> Result<Jitter, String> {
    let mut pacer = Pacer::new(rate_hz, false, spin)?;
    let n = (rate_hz * seconds).round().max(1.0) as usize;
    let mut late = Vec::with_capacity(n);
    for _ in 0..n {
        let t = pacer.wait_next();
        let due = pacer.period().mul_f64((pacer.ticks - 1) as f64);
        late.push(t.saturating_sub(due).as_secs_f64() * 1e6);
    }
    late.sort_by(f64::total_cmp);
    let q = |p: f64| late[((late.len() - 1) as f64 * p).round() as usize];
    Ok(Jitter {
        ticks: n,
        overruns: pacer.overruns(),
        p50_us: q(0.5),
        p99_us: q(0.99),
        max_us: *late.last().unwrap_or(&0.0),
    })
}
