//! `test-rust`: a plugin for the host's integration tests.
//!
//! One node type per feature of the ABI and the SDK (ports and defaults, zero-copy
//! tensors, panics, errors, tracing, long work with halting, services, plugin hooks),
//! plus `FakeRobot`, a robot service whose state is whatever it was last told.
//!
//! Every node declares its ports once, in `declare`, and reads and writes them by handle.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use serde::Deserialize;
use tines_sdk::ports::Tensor;
use tines_sdk::prelude::*;
use tines_sdk::services::{robot_service, Motion};
use tines_sdk::task::Poll;

/// A node that keeps nothing but its port handles.
macro_rules! ports_only {
    ($node:ident, $ports:ident) => {
        pub struct $node {
            p: $ports,
        }
    };
}

// ---- Ping ---------------------------------------------------------------------------

#[derive(Clone, Copy)]
pub struct PingPorts {
    id: Input<String>,
    count: Output<i64>,
}

/// Counts its ticks.
pub struct Ping {
    p: PingPorts,
    count: i64,
}

impl Node for Ping {
    type Ports = PingPorts;
    fn declare(d: &mut Declare) -> PingPorts {
        PingPorts {
            id: d
                .input::<String>("id")
                .default("ping")
                .doc("a label, unused"),
            count: d.output::<i64>("count").doc("ticks so far"),
        }
    }

    fn create(_: &Init, p: PingPorts) -> Result<Self, NodeError> {
        Ok(Ping { p, count: 0 })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        self.count += 1;
        tracing::debug!(id = ctx.get(self.p.id)?, count = self.count, "ping");
        ctx.set(self.p.count, self.count)?;
        Ok(Status::Success)
    }
}

// ---- Echo ---------------------------------------------------------------------------

#[derive(Clone, Copy)]
pub struct EchoPorts {
    value: Input<f64>,
    out: Output<f64>,
}

ports_only!(Echo, EchoPorts);

/// Copies `value` to `out`.
impl Node for Echo {
    type Ports = EchoPorts;
    fn declare(d: &mut Declare) -> EchoPorts {
        EchoPorts {
            value: d.input::<f64>("value").doc("the value"),
            out: d.output::<f64>("out").doc("the same value"),
        }
    }

    fn create(_: &Init, p: EchoPorts) -> Result<Self, NodeError> {
        Ok(Echo { p })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let v = ctx.get(self.p.value)?;
        ctx.set(self.p.out, v)?;
        Ok(Status::Success)
    }
}

// ---- TensorSum ----------------------------------------------------------------------

#[derive(Clone, Copy)]
pub struct TensorSumPorts {
    tensor: Input<Tensor>,
    sum: Output<f64>,
}

ports_only!(TensorSum, TensorSumPorts);

/// Sums an f32 tensor in place (through a view: the host's buffer is not copied).
impl Node for TensorSum {
    type Ports = TensorSumPorts;
    fn declare(d: &mut Declare) -> TensorSumPorts {
        TensorSumPorts {
            tensor: d.input::<Tensor>("tensor").doc("an f32 tensor"),
            sum: d.output::<f64>("sum").doc("the sum of its elements"),
        }
    }

    fn create(_: &Init, p: TensorSumPorts) -> Result<Self, NodeError> {
        Ok(TensorSum { p })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        // The view borrows `ctx`; take what we need from it before writing outputs.
        let sum = {
            let view = ctx.get(self.p.tensor)?;
            let data = view.as_f32().context("input `tensor` is not f32")?;
            data.iter().map(|&x| f64::from(x)).sum::<f64>()
        };
        ctx.set(self.p.sum, sum)?;
        Ok(if sum > 0.0 {
            Status::Success
        } else {
            Status::Failure
        })
    }
}

// ---- MakeTensor ---------------------------------------------------------------------

#[derive(Clone, Copy)]
pub struct MakeTensorPorts {
    n: Input<i64>,
    fill: Input<f64>,
    tensor: Output<Tensor>,
}

ports_only!(MakeTensor, MakeTensorPorts);

/// Writes an f32 tensor of shape [n], every element `fill`.
impl Node for MakeTensor {
    type Ports = MakeTensorPorts;
    fn declare(d: &mut Declare) -> MakeTensorPorts {
        MakeTensorPorts {
            n: d.input::<i64>("n").default(4).doc("number of elements"),
            fill: d
                .input::<f64>("fill")
                .default(1.0)
                .doc("value of every element"),
            tensor: d.output::<Tensor>("tensor").doc("the tensor"),
        }
    }

    fn create(_: &Init, p: MakeTensorPorts) -> Result<Self, NodeError> {
        Ok(MakeTensor { p })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let n = ctx.get(self.p.n)?;
        let fill = ctx.get(self.p.fill)?;
        let Ok(n) = usize::try_from(n) else {
            fail!("`n` must not be negative, got {n}");
        };
        let t = Tensor::f32(vec![n], vec![fill as f32; n])?;
        ctx.set(self.p.tensor, t)?;
        Ok(Status::Success)
    }
}

// ---- Panicker, Hang, Fails ------------------------------------------------------------

/// Panics on tick: the SDK must turn that into FAILURE with the message as reason.
pub struct Panicker;

impl Node for Panicker {
    type Ports = ();
    fn declare(_: &mut Declare) {}
    fn create(_: &Init, _: ()) -> Result<Self, NodeError> {
        Ok(Panicker)
    }
    fn tick(&mut self, _: &mut Ctx) -> Result<Status, NodeError> {
        panic!("deliberate test panic");
    }
}

/// A tick that never returns (a plugin stuck in a driver call): for the tick deadline.
pub struct Hang;

impl Node for Hang {
    type Ports = ();
    fn declare(_: &mut Declare) {}
    fn create(_: &Init, _: ()) -> Result<Self, NodeError> {
        Ok(Hang)
    }
    fn tick(&mut self, _: &mut Ctx) -> Result<Status, NodeError> {
        loop {
            std::thread::sleep(std::time::Duration::from_secs(3600));
        }
    }
}

#[derive(Clone, Copy)]
pub struct FailsPorts {
    why: Input<String>,
    wanted: OptionalInput<f64>,
}

ports_only!(Fails, FailsPorts);

/// Returns an error from its tick (FAILURE with the error as the reason); with `wanted`
/// bound, first reads it, so a bad or empty entry fails with the SDK's message instead.
impl Node for Fails {
    type Ports = FailsPorts;
    fn declare(d: &mut Declare) -> FailsPorts {
        FailsPorts {
            why: d
                .input::<String>("why")
                .default("deliberate test error")
                .doc("the error's message"),
            wanted: d
                .input::<f64>("wanted")
                .optional()
                .doc("read first when bound (a float)"),
        }
    }
    fn create(_: &Init, p: FailsPorts) -> Result<Self, NodeError> {
        Ok(Fails { p })
    }
    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        if let Some(v) = ctx.get(self.p.wanted)? {
            tracing::info!(wanted = v, "fails read its input");
        }
        fail!("{}", ctx.get(self.p.why)?)
    }
}

// ---- Traced -------------------------------------------------------------------------

#[derive(Clone, Copy)]
pub struct TracedPorts {
    label: Input<String>,
}

ports_only!(Traced, TracedPorts);

/// Emits a span and an event inside it, to check that tracing reaches the host.
impl Node for Traced {
    type Ports = TracedPorts;
    fn declare(d: &mut Declare) -> TracedPorts {
        TracedPorts {
            label: d
                .input::<String>("label")
                .default("hello")
                .doc("shown in the span and the event"),
        }
    }

    fn create(_: &Init, p: TracedPorts) -> Result<Self, NodeError> {
        Ok(Traced { p })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let label = ctx.get(self.p.label)?;
        let span = tracing::info_span!("plugin_work", label = label);
        let _entered = span.enter();
        tracing::info!(answer = 42, "plugin says {}", label);
        // A typed event: the run record keeps each field's type.
        ctx.event("traced")
            .field("label", label)
            .field("answer", 42i64)
            .field("ratio", 0.5)
            .field("ok", true)
            .field("point", OwnedValue::floats(&[1.0, 2.0]))
            .emit();
        Ok(Status::Success)
    }
}

// ---- Slow ---------------------------------------------------------------------------

/// How many times any `Slow` was halted, in this process.
static SLOW_HALTS: AtomicUsize = AtomicUsize::new(0);

#[derive(Clone, Copy)]
pub struct SlowPorts {
    millis: Input<i64>,
}

/// Waits `millis` on a worker thread, RUNNING meanwhile; halt cancels the wait.
pub struct Slow {
    p: SlowPorts,
    task: Option<Task<bool>>,
}

impl Node for Slow {
    type Ports = SlowPorts;
    fn declare(d: &mut Declare) -> SlowPorts {
        SlowPorts {
            millis: d.input::<i64>("millis").default(200).doc("how long, in ms"),
        }
    }

    fn create(_: &Init, p: SlowPorts) -> Result<Self, NodeError> {
        Ok(Slow { p, task: None })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let task = match self.task.as_mut() {
            Some(task) => task,
            None => {
                let total = Duration::from_millis(ctx.get(self.p.millis)?.max(0) as u64);
                // Returns true when the time ran out, false when cancelled first.
                self.task.insert(Task::spawn("slow", move |cancel| {
                    let start = Instant::now();
                    while start.elapsed() < total {
                        if cancel.is_cancelled() {
                            tracing::info!("slow cancelled early");
                            return false;
                        }
                        std::thread::sleep(Duration::from_millis(5));
                    }
                    true
                }))
            }
        };
        match task.poll() {
            Poll::Pending => Ok(Status::Running),
            Poll::Ready(finished) => {
                self.task = None;
                if finished {
                    Ok(Status::Success)
                } else {
                    fail!("cancelled")
                }
            }
            Poll::Panicked(msg) => {
                self.task = None;
                fail!("task panicked: {msg}")
            }
        }
    }

    fn halt(&mut self, _: &mut Ctx) -> Result<(), NodeError> {
        if let Some(task) = self.task.take() {
            // Wait for the worker, so that its "cancelled early" event precedes ours and
            // nothing of this node outlives the halt.
            task.cancel_and_wait();
        }
        let halts = SLOW_HALTS.fetch_add(1, Ordering::Relaxed) + 1;
        tracing::info!(halts, "slow halted");
        Ok(())
    }
}

// ---- The guide's examples ---------------------------------------------------------------

include!("guide.rs");

// ---- Plugin hooks -----------------------------------------------------------------------

/// Set by the plugin's init hook; `Started` reports it.
static STARTED: AtomicBool = AtomicBool::new(false);

/// The plugin's init: refuses to start when `TINES_TEST_REFUSE_INIT` is set (for the
/// loader's test of a refusing plugin).
fn plugin_init() -> Result<(), NodeError> {
    if let Ok(why) = std::env::var("TINES_TEST_REFUSE_INIT") {
        fail!("refusing to start: {why}");
    }
    STARTED.store(true, Ordering::SeqCst);
    tracing::info!("test-rust plugin initialised");
    Ok(())
}

/// The plugin's shutdown: the next load initialises it again.
fn plugin_shutdown() {
    STARTED.store(false, Ordering::SeqCst);
}

/// SUCCESS when the plugin's init hook ran before this node was created.
pub struct Started;

impl Node for Started {
    type Ports = ();
    fn declare(_: &mut Declare) {}
    fn create(_: &Init, _: ()) -> Result<Self, NodeError> {
        if !STARTED.load(Ordering::SeqCst) {
            fail!("created before the plugin's init hook ran");
        }
        Ok(Started)
    }
    fn tick(&mut self, _: &mut Ctx) -> Result<Status, NodeError> {
        Ok(Status::Success)
    }
}

// ---- NeedsRobot ---------------------------------------------------------------------

#[derive(Clone, Copy)]
pub struct NeedsRobotPorts {
    robot: Input<String>,
    x: Output<f64>,
}

/// Looks a robot service up by name when created; reports its x on tick.
pub struct NeedsRobot {
    p: NeedsRobotPorts,
    robot: Robot,
}

impl Node for NeedsRobot {
    type Ports = NeedsRobotPorts;
    fn declare(d: &mut Declare) -> NeedsRobotPorts {
        NeedsRobotPorts {
            robot: d
                .input::<String>("robot")
                .default("robot")
                .doc("service name, a literal"),
            x: d.output::<f64>("x").doc("fork tip x, metres"),
        }
    }

    fn create(init: &Init, p: NeedsRobotPorts) -> Result<Self, NodeError> {
        let robot = init.service_from::<Robot>(p.robot)?;
        Ok(NeedsRobot { p, robot })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let s = self.robot.state().context("robot state")?;
        ctx.set(self.p.x, s.pose.position[0])?;
        Ok(Status::Success)
    }
}

/// A client of a Robot interface version this tines does not have: looking a robot up
/// with it must fail, naming both versions.
pub struct RobotV99;

impl tines_sdk::services::Service for RobotV99 {
    const INTERFACE: &'static str = "Robot";
    const VERSION: u32 = 99;
    type Vtable = tines_sdk::abi::tines_robot_vtable;
    unsafe fn from_ref(_: tines_sdk::abi::tines_service_ref) -> Result<Self, String> {
        Ok(RobotV99)
    }
}

/// Looks up `robot` as a Robot of interface version 99 when created.
pub struct NeedsRobotV99;

impl Node for NeedsRobotV99 {
    type Ports = Input<String>;
    fn declare(d: &mut Declare) -> Input<String> {
        d.input::<String>("robot")
            .default("robot")
            .doc("service name, a literal")
    }
    fn create(init: &Init, robot: Input<String>) -> Result<Self, NodeError> {
        init.service_from::<RobotV99>(robot)?;
        Ok(NeedsRobotV99)
    }
    fn tick(&mut self, _: &mut Ctx) -> Result<Status, NodeError> {
        Ok(Status::Success)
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
            pose: ToolPose {
                position: [cfg.x, 0.0, 0.1],
                orientation: [0.0, 0.0, 0.0, 1.0],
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
        target: &ToolPose,
        _max_speed: f64,
        _max_angular_speed: f64,
        _force_limit: Option<f64>,
    ) -> Result<(), String> {
        let mut s = self.lock();
        s.pose = *target;
        s.velocity = Twist::default();
        s.motion = Motion::Reached.to_abi();
        Ok(())
    }

    fn move_velocity(
        &self,
        twist: &Twist,
        duration: f64,
        _force_limit: Option<f64>,
    ) -> Result<(), String> {
        use tines_sdk::value::{pose_from_abi, pose_to_abi};
        let mut s = self.lock();
        // The whole twist at once: a translation, and a turn by angular × duration about
        // the robot frame's axes.
        let mut pose = pose_from_abi(&s.pose);
        let w: [f64; 3] = twist.angular.map(|w| w * duration);
        let turn = nalgebra::UnitQuaternion::from_scaled_axis(nalgebra::Vector3::from(w));
        pose.rotation = turn * pose.rotation;
        pose.translation.vector += nalgebra::Vector3::from(twist.linear) * duration;
        s.pose = pose_to_abi(&pose);
        s.velocity = Twist::default();
        s.motion = Motion::Reached.to_abi();
        Ok(())
    }

    fn stop(&self) -> Result<(), String> {
        // Said on stderr so the command-line tests can see that a stop reached the robot.
        eprintln!("FakeRobot: stop");
        let mut s = self.lock();
        s.velocity = Twist::default();
        s.motion = Motion::Stopped.to_abi();
        Ok(())
    }
}

#[derive(Clone, Copy)]
pub struct ReadForcePorts {
    sensor: Input<String>,
    n: Input<i64>,
    mean: Output<f64>,
}

/// Reads the F/T service `sensor`: waits up to 0.5 s for `n` samples and writes their
/// mean force magnitude; fails when the sensor reports anything but healthy.
pub struct ReadForce {
    p: ReadForcePorts,
    ft: ForceTorque,
    n: usize,
}

impl Node for ReadForce {
    type Ports = ReadForcePorts;
    fn declare(d: &mut Declare) -> ReadForcePorts {
        ReadForcePorts {
            sensor: d
                .input::<String>("sensor")
                .default("ft")
                .doc("service name, a literal"),
            n: d.input::<i64>("n").default(10).doc("samples to average"),
            mean: d.output::<f64>("mean").doc("mean |F|, N"),
        }
    }

    fn create(init: &Init, p: ReadForcePorts) -> Result<Self, NodeError> {
        let n = init.literal(p.n)?.context("`n` must be a literal")?;
        Ok(ReadForce {
            p,
            ft: init.service_from(p.sensor)?,
            n: n.max(1) as usize,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let (health, detail) = self.ft.health();
        if health != FtHealth::Healthy {
            fail!("sensor is {health:?}: {detail}");
        }
        let mut got = Vec::new();
        let deadline = Instant::now() + Duration::from_millis(500);
        while got.len() < self.n && Instant::now() < deadline {
            let want = self.n - got.len();
            self.ft.read(&mut got, want, 0.05);
        }
        if got.len() < self.n {
            fail!("only {} of {} samples arrived", got.len(), self.n);
        }
        let mean = got
            .iter()
            .map(|s| (s.force[0].powi(2) + s.force[1].powi(2) + s.force[2].powi(2)).sqrt())
            .sum::<f64>()
            / got.len() as f64;
        ctx.set(self.p.mean, mean)?;
        Ok(Status::Success)
    }
}

/// Returns a fixed status: the benchmark's plugin leaves (and SKIPPED, which a leaf may not).
pub struct Fixed<const S: u8>;

impl<const S: u8> Node for Fixed<S> {
    type Ports = ();
    fn declare(_: &mut Declare) {}

    fn create(_: &Init, _: ()) -> Result<Self, NodeError> {
        Ok(Fixed)
    }

    fn tick(&mut self, _: &mut Ctx) -> Result<Status, NodeError> {
        Ok(match S {
            0 => Status::Success,
            1 => Status::Failure,
            2 => Status::Running,
            _ => Status::Skipped,
        })
    }
}

tines_sdk::export_plugin! {
    name: "test-rust",
    version: env!("CARGO_PKG_VERSION"),
    init: plugin_init,
    shutdown: plugin_shutdown,
    nodes: [
        NodeDecl::of::<Ping>("Ping", Kind::Action, "Counts its ticks and writes the count."),
        NodeDecl::of::<Echo>("Echo", Kind::Action, "Copies `value` to `out`."),
        NodeDecl::of::<TensorSum>("TensorSum", Kind::Condition, "Sums an f32 tensor without copying it; SUCCESS if the sum is positive."),
        NodeDecl::of::<MakeTensor>("MakeTensor", Kind::Action, "Writes an f32 tensor of shape [n] filled with `fill`."),
        NodeDecl::of::<Panicker>("Panicker", Kind::Action, "Panics when ticked."),
        NodeDecl::of::<Hang>("Hang", Kind::Action, "Never returns from its tick."),
        NodeDecl::of::<Fails>("Fails", Kind::Action, "Returns an error (FAILURE with `why` as the reason); reads `wanted` first when bound."),
        NodeDecl::of::<Started>("Started", Kind::Condition, "SUCCESS when the plugin's init hook ran before the node was created."),
        NodeDecl::of::<Traced>("Traced", Kind::Action, "Emits a `plugin_work` span holding an event with answer=42."),
        NodeDecl::of::<Slow>("Slow", Kind::Action, "RUNNING for `millis` ms of wall time, on a worker thread; halt cancels it."),
        NodeDecl::of::<ReadForce>("ReadForce", Kind::Action, "Reads `n` samples from the F/T service `sensor` and writes their mean force magnitude; fails unless the sensor is healthy."),
        NodeDecl::of::<Fixed<0>>("PluginSuccess", Kind::Action, "Returns SUCCESS (for benchmarks)."),
        NodeDecl::of::<Fixed<1>>("PluginFailure", Kind::Condition, "Returns FAILURE (for benchmarks)."),
        NodeDecl::of::<Fixed<2>>("PluginRunning", Kind::Action, "Returns RUNNING (for benchmarks)."),
        NodeDecl::of::<Fixed<3>>("PluginSkipped", Kind::Action, "Returns SKIPPED, which a leaf may not: the host fails it with the reason."),
        NodeDecl::of::<NeedsRobot>("NeedsRobot", Kind::Action, "Needs a Robot service; writes the tool's x."),
        NodeDecl::of::<Scale>("Scale", Kind::Action, "out = value * gain (docs/plugins.md)."),
        NodeDecl::of::<Wait>("Wait", Kind::Action, "Waits `steps` × 5 ms on a task (docs/plugins.md)."),
        NodeDecl::of::<ReadX>("ReadX", Kind::Action, "Writes the tool's x (docs/plugins.md)."),
        NodeDecl::of::<Lift>("Lift", Kind::Action, "Waits until the fork is `height` higher (README)."),
        NodeDecl::of::<NeedsRobotV99>("NeedsRobotV99", Kind::Action, "Looks up a Robot of interface version 99 (which does not exist) when created."),
    ],
    services: [
        robot_service::<FakeRobot>("FakeRobot", "A robot that is wherever it was last sent; config: {x: initial x in m, default 0.25}."),
        robot_service::<MyRobot>("MyRobot", "The guide's robot (docs/plugins.md): reaches any target at once; config: {x}."),
    ],
}

// Enum names for ports, Switch and scripts (the engine's enum tests use them).
tines_sdk::export_enums!(("TestRed", 1), ("TestGreen", 2), ("TestBlue", 4));
