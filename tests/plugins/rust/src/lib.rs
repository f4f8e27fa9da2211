//! `test-rust`: a plugin for the host's integration tests.
//!
//! One node type per feature of the ABI and the SDK (ports and defaults, zero-copy
//! tensors, panics, tracing, long work with halting, services), plus `FakeRobot`, a robot
//! service whose state is whatever it was last told.
//!
//! Ports are addressed by index, in the order they are declared; each node type names
//! its indices as constants so that the declaration and the tick cannot drift apart.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use serde::Deserialize;
use tines_sdk::prelude::*;
use tines_sdk::services::{robot_service, Motion};
use tines_sdk::task::Poll;
use tines_sdk::value::OwnedValue;

/// Writes an output, turning a refusal by the host into FAILURE with its reason.
fn set_or_fail(ctx: &mut Ctx, port: u32, value: impl Into<OwnedValue>, ok: Status) -> Status {
    match ctx.set(port, value) {
        Ok(()) => ok,
        Err(e) => ctx.fail(format!("writing output {port}: {e}")),
    }
}

/// An input that has a default: the host must always supply it.
fn missing(ctx: &mut Ctx, port: &str) -> Status {
    ctx.fail(format!(
        "input `{port}` has a default but the host supplied no value"
    ))
}

// ---- Ping ---------------------------------------------------------------------------

/// Counts its ticks.
struct Ping {
    count: i64,
}

impl Ping {
    const ID: u32 = 0;
    const COUNT: u32 = 1;
}

impl NodeImpl for Ping {
    fn create(_: &Init) -> Result<Self, String> {
        Ok(Ping { count: 0 })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        self.count += 1;
        tracing::debug!(
            id = ctx.str(Self::ID).unwrap_or(""),
            count = self.count,
            "ping"
        );
        set_or_fail(ctx, Self::COUNT, self.count, Status::Success)
    }
}

// ---- Echo ---------------------------------------------------------------------------

/// Copies `value` to `out`.
struct Echo;

impl Echo {
    const VALUE: u32 = 0;
    const OUT: u32 = 1;
}

impl NodeImpl for Echo {
    fn create(_: &Init) -> Result<Self, String> {
        Ok(Echo)
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        match ctx.f64(Self::VALUE) {
            Some(v) => set_or_fail(ctx, Self::OUT, v, Status::Success),
            None => ctx.fail("input `value` holds nothing"),
        }
    }
}

// ---- TensorSum ----------------------------------------------------------------------

/// Sums an f32 tensor in place (through a view: the host's buffer is not copied).
struct TensorSum;

impl TensorSum {
    const TENSOR: u32 = 0;
    const SUM: u32 = 1;
}

impl NodeImpl for TensorSum {
    fn create(_: &Init) -> Result<Self, String> {
        Ok(TensorSum)
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        // The view borrows `ctx`; take what we need from it before writing outputs.
        let sum = {
            let Some(view) = ctx.tensor(Self::TENSOR) else {
                return ctx.fail("input `tensor` holds no tensor");
            };
            let Some(data) = view.as_f32() else {
                return ctx.fail("input `tensor` is not f32");
            };
            data.iter().map(|&x| f64::from(x)).sum::<f64>()
        };
        let status = if sum > 0.0 {
            Status::Success
        } else {
            Status::Failure
        };
        set_or_fail(ctx, Self::SUM, sum, status)
    }
}

// ---- MakeTensor ---------------------------------------------------------------------

/// Writes an f32 tensor of shape [n], every element `fill`.
struct MakeTensor;

impl MakeTensor {
    const N: u32 = 0;
    const FILL: u32 = 1;
    const TENSOR: u32 = 2;
}

impl NodeImpl for MakeTensor {
    fn create(_: &Init) -> Result<Self, String> {
        Ok(MakeTensor)
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let Some(n) = ctx.int(Self::N) else {
            return missing(ctx, "n");
        };
        let Some(fill) = ctx.f64(Self::FILL) else {
            return missing(ctx, "fill");
        };
        let Ok(n) = usize::try_from(n) else {
            return ctx.fail(format!("`n` must not be negative, got {n}"));
        };
        let t = OwnedValue::TensorF32 {
            shape: vec![n],
            data: vec![fill as f32; n],
        };
        set_or_fail(ctx, Self::TENSOR, t, Status::Success)
    }
}

// ---- Panicker -----------------------------------------------------------------------

/// Panics on tick: the SDK must turn that into FAILURE with the message as reason.
struct Panicker;

impl NodeImpl for Panicker {
    fn create(_: &Init) -> Result<Self, String> {
        Ok(Panicker)
    }

    fn tick(&mut self, _: &mut Ctx) -> Status {
        panic!("deliberate test panic");
    }
}

/// A tick that never returns (a plugin stuck in a driver call): for the tick deadline.
struct Hang;

impl NodeImpl for Hang {
    fn create(_: &Init) -> Result<Self, String> {
        Ok(Hang)
    }

    fn tick(&mut self, _: &mut Ctx) -> Status {
        loop {
            std::thread::sleep(std::time::Duration::from_secs(3600));
        }
    }
}

// ---- Traced -------------------------------------------------------------------------

/// Emits a span and an event inside it, to check that tracing reaches the host.
struct Traced;

impl Traced {
    const LABEL: u32 = 0;
}

impl NodeImpl for Traced {
    fn create(_: &Init) -> Result<Self, String> {
        Ok(Traced)
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let Some(label) = ctx.str(Self::LABEL) else {
            return missing(ctx, "label");
        };
        let span = tracing::info_span!("plugin_work", label = label);
        let _entered = span.enter();
        tracing::info!(answer = 42, "plugin says {}", label);
        Status::Success
    }
}

// ---- Slow ---------------------------------------------------------------------------

/// How many times any `Slow` was halted, in this process.
static SLOW_HALTS: AtomicUsize = AtomicUsize::new(0);

/// Waits `millis` on a worker thread, RUNNING meanwhile; halt cancels the wait.
struct Slow {
    task: Option<Task<bool>>,
}

impl Slow {
    const MILLIS: u32 = 0;
}

impl NodeImpl for Slow {
    fn create(_: &Init) -> Result<Self, String> {
        Ok(Slow { task: None })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        if self.task.is_none() {
            let Some(millis) = ctx.int(Self::MILLIS) else {
                return missing(ctx, "millis");
            };
            let total = Duration::from_millis(millis.max(0) as u64);
            // Returns true when the time ran out, false when cancelled first.
            self.task = Some(Task::spawn("slow", move |cancel| {
                let start = Instant::now();
                while start.elapsed() < total {
                    if cancel.is_cancelled() {
                        tracing::info!("slow cancelled early");
                        return false;
                    }
                    std::thread::sleep(Duration::from_millis(5));
                }
                true
            }));
        }
        let polled = match self.task.as_mut() {
            Some(task) => task.poll(),
            None => return ctx.fail("no task"),
        };
        match polled {
            Poll::Pending => Status::Running,
            Poll::Ready(finished) => {
                self.task = None;
                if finished {
                    Status::Success
                } else {
                    ctx.fail("cancelled")
                }
            }
            Poll::Panicked(msg) => {
                self.task = None;
                ctx.fail(format!("task panicked: {msg}"))
            }
        }
    }

    fn halt(&mut self, _: &mut Ctx) {
        if let Some(task) = self.task.take() {
            // Wait for the worker, so that its "cancelled early" event precedes ours and
            // nothing of this node outlives the halt.
            task.cancel_and_wait();
        }
        let halts = SLOW_HALTS.fetch_add(1, Ordering::Relaxed) + 1;
        tracing::info!(halts, "slow halted");
    }
}

// ---- NeedsRobot ---------------------------------------------------------------------

/// Looks a robot service up by name when created; reports its x on tick.
struct NeedsRobot {
    robot: Robot,
}

impl NeedsRobot {
    const ROBOT: u32 = 0;
    const X: u32 = 1;
}

impl NodeImpl for NeedsRobot {
    fn create(init: &Init) -> Result<Self, String> {
        let name = init
            .literal_str(Self::ROBOT)
            .ok_or("port `robot` must be a literal service name")?;
        let robot = init.service::<Robot>(&name)?;
        Ok(NeedsRobot { robot })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        match self.robot.state() {
            Ok(s) => set_or_fail(ctx, Self::X, s.pose.position[0], Status::Success),
            Err(e) => ctx.fail(format!("robot state: {e}")),
        }
    }
}

// ---- FakeRobot ----------------------------------------------------------------------

#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
struct FakeRobotConfig {
    /// Initial x of the fork tip, metres.
    x: f64,
}

impl Default for FakeRobotConfig {
    fn default() -> Self {
        FakeRobotConfig { x: 0.25 }
    }
}

/// A robot that is wherever it was last sent, at once.
struct FakeRobot {
    state: Mutex<RobotState>,
}

impl FakeRobot {
    fn lock(&self) -> std::sync::MutexGuard<'_, RobotState> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

impl RobotService for FakeRobot {
    fn create(init: &Init) -> Result<Self, String> {
        // The host passes `null` when the service has no `config`.
        let cfg = init
            .config::<Option<FakeRobotConfig>>()?
            .unwrap_or_default();
        let state = RobotState {
            pose: ForkPose {
                position: [cfg.x, 0.0, 0.1],
                roll: 0.0,
                pitch: 0.0,
            },
            motion: Motion::Idle.to_abi(),
            workspace_min: [-1.0, -1.0, 0.0],
            workspace_max: [1.0, 1.0, 1.0],
            max_speed: 0.1,
            max_angular_speed: 1.0,
            ..RobotState::default()
        };
        Ok(FakeRobot {
            state: Mutex::new(state),
        })
    }

    fn state(&self) -> Result<RobotState, String> {
        let mut s = *self.lock();
        s.stamp = tines_sdk::host::now();
        Ok(s)
    }

    fn move_to(
        &self,
        target: &ForkPose,
        _max_speed: f64,
        _max_angular_speed: f64,
        _force_limit: Option<f64>,
    ) -> Result<(), String> {
        let mut s = self.lock();
        s.pose = *target;
        s.linear_velocity = [0.0; 3];
        s.motion = Motion::Reached.to_abi();
        Ok(())
    }

    fn move_velocity(
        &self,
        linear: [f64; 3],
        roll_rate: f64,
        pitch_rate: f64,
        duration: f64,
        _force_limit: Option<f64>,
    ) -> Result<(), String> {
        let mut s = self.lock();
        for (p, v) in s.pose.position.iter_mut().zip(linear) {
            *p += v * duration;
        }
        s.pose.roll += roll_rate * duration;
        s.pose.pitch += pitch_rate * duration;
        s.linear_velocity = [0.0; 3];
        s.motion = Motion::Reached.to_abi();
        Ok(())
    }

    fn stop(&self) -> Result<(), String> {
        // Said on stderr so the command-line tests can see that a stop reached the robot.
        eprintln!("FakeRobot: stop");
        let mut s = self.lock();
        s.linear_velocity = [0.0; 3];
        s.motion = Motion::Stopped.to_abi();
        Ok(())
    }
}

/// Reads the F/T service `sensor`: waits up to 0.5 s for `n` samples and writes their
/// mean force magnitude; fails when the sensor reports anything but healthy.
struct ReadForce {
    ft: tines_sdk::services::ForceTorque,
    n: usize,
}

impl NodeImpl for ReadForce {
    fn create(init: &Init) -> Result<Self, String> {
        let name = init.literal_str(0).ok_or("`sensor` must be a literal")?;
        let n = init.literal_int(1).unwrap_or(10).max(1) as usize;
        Ok(ReadForce {
            ft: init.service(&name)?,
            n,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let (health, detail) = self.ft.health();
        if health != tines_sdk::services::FtHealth::Healthy {
            return ctx.fail(format!("sensor is {health:?}: {detail}"));
        }
        let mut got = Vec::new();
        let deadline = std::time::Instant::now() + std::time::Duration::from_millis(500);
        while got.len() < self.n && std::time::Instant::now() < deadline {
            let want = self.n - got.len();
            self.ft.read(&mut got, want, 0.05);
        }
        if got.len() < self.n {
            return ctx.fail(format!("only {} of {} samples arrived", got.len(), self.n));
        }
        let mean = got
            .iter()
            .map(|s| (s.force[0].powi(2) + s.force[1].powi(2) + s.force[2].powi(2)).sqrt())
            .sum::<f64>()
            / got.len() as f64;
        if let Err(e) = ctx.set(2, mean) {
            return ctx.fail(e);
        }
        Status::Success
    }
}

/// Returns a fixed status: the benchmark's plugin leaves.
struct Fixed<const S: u8>;

impl<const S: u8> NodeImpl for Fixed<S> {
    fn create(_: &Init) -> Result<Self, String> {
        Ok(Fixed)
    }

    fn tick(&mut self, _: &mut Ctx) -> Status {
        match S {
            0 => Status::Success,
            1 => Status::Failure,
            _ => Status::Running,
        }
    }
}

tines_sdk::export_plugin! {
    name: "test-rust",
    version: env!("CARGO_PKG_VERSION"),
    nodes: [
        NodeDecl::new::<Ping>("Ping", Kind::Action, "Counts its ticks and writes the count.")
            .port(PortDecl::input("id", Type::String, "a label, unused").default_str("ping"))
            .port(PortDecl::output("count", Type::Int, "ticks so far").optional()),
        NodeDecl::new::<Echo>("Echo", Kind::Action, "Copies `value` to `out`.")
            .port(PortDecl::input("value", Type::Float, "the value"))
            .port(PortDecl::output("out", Type::Float, "the same value")),
        NodeDecl::new::<TensorSum>("TensorSum", Kind::Condition, "Sums an f32 tensor without copying it; SUCCESS if the sum is positive.")
            .port(PortDecl::input("tensor", Type::Tensor, "an f32 tensor"))
            .port(PortDecl::output("sum", Type::Float, "the sum of its elements").optional()),
        NodeDecl::new::<MakeTensor>("MakeTensor", Kind::Action, "Writes an f32 tensor of shape [n] filled with `fill`.")
            .port(PortDecl::input("n", Type::Int, "number of elements").default(4i64))
            .port(PortDecl::input("fill", Type::Float, "value of every element").default(1.0f64))
            .port(PortDecl::output("tensor", Type::Tensor, "the tensor")),
        NodeDecl::new::<Panicker>("Panicker", Kind::Action, "Panics when ticked."),
        NodeDecl::new::<Hang>("Hang", Kind::Action, "Never returns from its tick."),
        NodeDecl::new::<Traced>("Traced", Kind::Action, "Emits a `plugin_work` span holding an event with answer=42.")
            .port(PortDecl::input("label", Type::String, "shown in the span and the event").default_str("hello")),
        NodeDecl::new::<Slow>("Slow", Kind::Action, "RUNNING for `millis` ms of wall time, on a worker thread; halt cancels it.")
            .port(PortDecl::input("millis", Type::Int, "how long, in ms").default(200i64)),
        NodeDecl::new::<ReadForce>("ReadForce", Kind::Action, "Reads `n` samples from the F/T service `sensor` and writes their mean force magnitude; fails unless the sensor is healthy.")
            .port(PortDecl::input("sensor", Type::String, "service name, a literal").default_str("ft"))
            .port(PortDecl::input("n", Type::Int, "samples to average").default(10i64))
            .port(PortDecl::output("mean", Type::Float, "mean |F|, N")),
        NodeDecl::new::<Fixed<0>>("PluginSuccess", Kind::Action, "Returns SUCCESS (for benchmarks)."),
        NodeDecl::new::<Fixed<1>>("PluginFailure", Kind::Condition, "Returns FAILURE (for benchmarks)."),
        NodeDecl::new::<Fixed<2>>("PluginRunning", Kind::Action, "Returns RUNNING (for benchmarks)."),
        NodeDecl::new::<NeedsRobot>("NeedsRobot", Kind::Action, "Needs a Robot service; writes the fork tip's x.")
            .port(PortDecl::input("robot", Type::String, "service name, a literal").default_str("robot"))
            .port(PortDecl::output("x", Type::Float, "fork tip x, metres")),
    ],
    services: [
        robot_service::<FakeRobot>("FakeRobot", "A robot that is wherever it was last sent; config: {x: initial x in m, default 0.25}."),
    ],
}

// Enum names for ports, Switch and scripts (the engine's enum tests use them).
tines_sdk::export_enums!(("TestRed", 1), ("TestGreen", 2), ("TestBlue", 4));
