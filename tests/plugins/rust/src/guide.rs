// The Rust examples of docs/plugins.md and the README, verbatim but for their `use` lines
// and `export_plugin!` (the `tines-tests` test `plugin_docs` checks that each block still
// appears here), included into this plugin's root so that the guide's code compiles and its
// nodes load and tick.

/// The ports of Scale, as handles.
#[derive(Clone, Copy)]
struct ScalePorts {
    value: Input<f64>,
    gain: Input<f64>,
    out: Output<f64>,
}

/// Scales a number: out = value * gain.
struct Scale {
    p: ScalePorts,
    calls: u64,
}

impl Node for Scale {
    type Ports = ScalePorts;

    fn declare(d: &mut Declare) -> ScalePorts {
        ScalePorts {
            value: d.input::<f64>("value").doc("the input"),
            gain: d.input::<f64>("gain").default(2.0).doc("the factor"),
            out: d.output::<f64>("out").doc("the product"),
        }
    }

    fn create(init: &Init, p: ScalePorts) -> Result<Self, NodeError> {
        // Literal ports (and defaults) can be checked when the tree loads.
        if init.literal(p.gain)? == Some(0.0) {
            fail!("gain 0 makes no sense"); // a load-time error naming the node
        }
        Ok(Scale { p, calls: 0 })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        self.calls += 1;
        let value = ctx.get(self.p.value)?; // an error naming `value` if its entry is empty
        let gain = ctx.get(self.p.gain)?; // 2.0 when the tree leaves it out
        tracing::debug!(value, gain, calls = self.calls, "scaling");
        ctx.set(self.p.out, value * gain)?;
        Ok(Status::Success)
    }
}

struct Wait {
    steps: Input<i64>,
    task: Option<Task<bool>>,
}

impl Node for Wait {
    type Ports = Input<i64>; // a single port can be its own port set

    fn declare(d: &mut Declare) -> Input<i64> {
        d.input::<i64>("steps").default(100).doc("5 ms steps to wait")
    }

    fn create(_: &Init, steps: Input<i64>) -> Result<Self, NodeError> {
        Ok(Wait { steps, task: None })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        if self.task.is_none() {
            let steps = ctx.get(self.steps)?;
            self.task = Some(Task::spawn("wait", move |cancel| {
                for _ in 0..steps {
                    if cancel.is_cancelled() {
                        return false; // halted: stop promptly
                    }
                    std::thread::sleep(Duration::from_millis(5));
                }
                true
            }));
        }
        let Some(task) = self.task.as_mut() else { fail!("no task") };
        match task.poll() {
            Poll::Pending => Ok(Status::Running),
            Poll::Ready(done) => {
                self.task = None;
                if done { Ok(Status::Success) } else { fail!("cancelled") }
            }
            Poll::Panicked(m) => {
                self.task = None;
                fail!("the wait panicked: {m}")
            }
        }
    }

    fn halt(&mut self, _: &mut Ctx) -> Result<(), NodeError> {
        if let Some(t) = self.task.take() {
            t.cancel_and_wait(); // or t.cancel() not to wait; dropping a Task cancels it too
        }
        Ok(())
    }
}

#[derive(Clone, Copy)]
struct ReadXPorts {
    robot: Input<String>,
    x: Output<f64>,
}

struct ReadX {
    p: ReadXPorts,
    robot: Robot,
}

impl Node for ReadX {
    type Ports = ReadXPorts;
    fn declare(d: &mut Declare) -> ReadXPorts {
        ReadXPorts {
            robot: d.input::<String>("robot").default("robot").doc("robot service"),
            x: d.output::<f64>("x").doc("tool x, m"),
        }
    }
    fn create(init: &Init, p: ReadXPorts) -> Result<Self, NodeError> {
        // The port's literal (or default) names the service.
        Ok(ReadX { robot: init.service_from::<Robot>(p.robot)?, p })
    }
    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let s = self.robot.state().context("robot state")?;
        ctx.set(self.p.x, s.pose.position[0])?;
        Ok(Status::Success)
    }
}

#[derive(Clone, Copy)]
struct LiftPorts {
    robot: Input<String>,
    height: Input<f64>,
    z: Output<f64>,
}

/// Succeeds once the fork tip is `height` above where it started.
struct Lift {
    p: LiftPorts,
    robot: Robot,
    start_z: Option<f64>,
}

impl Node for Lift {
    type Ports = LiftPorts;
    fn declare(d: &mut Declare) -> LiftPorts {
        LiftPorts {
            robot: d.input::<String>("robot").default("robot").doc("robot service"),
            height: d.input::<f64>("height").default(0.05).doc("how far up, m"),
            z: d.output::<f64>("z").doc("fork tip height now, m"),
        }
    }
    fn create(init: &Init, p: LiftPorts) -> Result<Self, NodeError> {
        Ok(Lift { robot: init.service_from::<Robot>(p.robot)?, p, start_z: None })
    }
    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let z = self.robot.state().context("robot state")?.pose.position[2];
        let start = *self.start_z.get_or_insert(z);
        ctx.set(self.p.z, z)?;
        if z - start >= ctx.get(self.p.height)? {
            self.start_z = None;
            return Ok(Status::Success);
        }
        Ok(Status::Running)
    }
}

// The guide's Rust service (docs/plugins.md, "A Rust service"), exported as `MyRobot`.
#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Config {
    x: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config { x: 0.25 }
    }
}

struct MyRobot {
    state: Mutex<RobotState>,
}

impl RobotService for MyRobot {
    fn create(init: &Init) -> Result<Self, String> {
        // The configuration is JSON `null` when the config file gives none: read an Option.
        let cfg = init.config::<Option<Config>>()?.unwrap_or_default();
        let pose = ToolPose { position: [cfg.x, 0.0, 0.1], orientation: [0.0, 0.0, 0.0, 1.0] };
        let s = RobotState { pose, ..RobotState::default() };
        Ok(MyRobot { state: Mutex::new(s) })
    }
    fn state(&self) -> Result<RobotState, String> {
        Ok(*self.state.lock().unwrap())
    }
    // `target` has passed `check_tool_pose` (finite, unit quaternion) before it gets here.
    fn move_to(&self, target: &ToolPose, _v: f64, _w: f64, _force_limit: Option<f64>) -> Result<(), String> {
        let mut s = self.state.lock().unwrap();
        s.pose = *target;
        s.motion = Motion::Reached.to_abi();
        Ok(())
    }
    fn move_velocity(&self, _twist: &Twist, _duration: f64, _f: Option<f64>) -> Result<(), String> {
        Err("MyRobot moves only to targets".into())
    }
    fn stop(&self) -> Result<(), String> {
        Ok(())
    }
}

// in export_plugin!:
//     services: [ tines_sdk::services::robot_service::<MyRobot>("MyRobot", "a robot") ],
