//! `VerticalSkewer`, `AngledSkewer` and `Skewer`: the skewering primitives (see the crate
//! docs); the motion itself is [`crate::primitives::PrimitiveRun`].

use tines_sdk::prelude::*;

use super::{force_limit_port, robot, robot_port, DEG};
use crate::motion::roll_of;
use crate::primitives::{primitive, Insertion, Primitive, PrimitiveRun};

/// The ports the three skewers share.
#[derive(Clone, Copy)]
pub struct SkewerPorts {
    robot: Input<String>,
    pose: Input<Pose>,
    plate_z: OptionalInput<f64>,
    clearance: Input<f64>,
    max_depth: Input<f64>,
    angular_speed: Input<f64>,
    timeout: Input<f64>,
    force_limit: Input<f64>,
    stopped_by: Output<String>,
}

impl SkewerPorts {
    fn declare(d: &mut Declare) -> Self {
        SkewerPorts {
            robot: robot_port(d),
            pose: d
                .input::<Pose>("pose")
                .doc("skewering pose (ẑ item top, roll γ̂); x/y are where the fork is"),
            plate_z: d
                .input::<f64>("plate_z")
                .optional()
                .doc("plate surface height, m (default: pose z − max_depth)"),
            clearance: d
                .input::<f64>("clearance")
                .default(0.002)
                .doc("stop this far above the plate, m"),
            max_depth: d
                .input::<f64>("max_depth")
                .default(0.03)
                .doc("insertion depth below the item top when plate_z is not given, m"),
            angular_speed: d
                .input::<f64>("angular_speed")
                .default(1.0)
                .doc("rotation speed of an in-place tilt, rad/s"),
            timeout: d
                .input::<f64>("timeout")
                .default(10.0)
                .doc("fail if not finished within this, s"),
            force_limit: force_limit_port(d),
            stopped_by: d.output::<String>("stopped_by").doc(
                "`plate` (reached plate height) or `force` (the force limit stopped it early)",
            ),
        }
    }

    /// Where the primitive runs this tick.
    fn insertion(&self, ctx: &Ctx) -> Result<Insertion, NodeError> {
        let pose = ctx.get(self.pose)?;
        let floor = match ctx.get(self.plate_z)? {
            Some(z) => z + ctx.get(self.clearance)?,
            None => pose.translation.vector.z - ctx.get(self.max_depth)?,
        };
        Ok(Insertion {
            floor,
            item_roll: roll_of(&pose),
            tilt_speed: ctx.get(self.angular_speed)?,
            timeout: ctx.get(self.timeout)?,
        })
    }

    /// Runs the primitive `choose` gives; writes `stopped_by` when it is done.
    fn run(
        &self,
        run: &mut PrimitiveRun,
        ctx: &mut Ctx,
        kind: &str,
        choose: impl FnOnce(&Ctx) -> Result<Primitive, NodeError>,
    ) -> Result<Status, NodeError> {
        let limit = ctx.get(self.force_limit)?;
        match run.tick(
            ctx.now(),
            kind,
            limit,
            || choose(ctx),
            || self.insertion(ctx),
        )? {
            Some(stopped_by) => {
                let _ = ctx.set(self.stopped_by, stopped_by.to_string());
                Ok(Status::Success)
            }
            None => Ok(Status::Running),
        }
    }
}

/// The ports of a fixed primitive (vertical or angled): its speed and final pitch.
#[derive(Clone, Copy)]
pub struct FixedPorts {
    common: SkewerPorts,
    speed: Input<f64>,
    pitch: Input<f64>,
}

impl FixedPorts {
    fn declare(d: &mut Declare, speed: f64, pitch: f64) -> Self {
        FixedPorts {
            common: SkewerPorts::declare(d),
            speed: d
                .input::<f64>("speed")
                .default(speed)
                .doc("insertion speed, m/s"),
            pitch: d
                .input::<f64>("pitch")
                .default(pitch)
                .doc("pitch at the end of insertion, degrees"),
        }
    }

    fn tick(&self, run: &mut PrimitiveRun, ctx: &mut Ctx, kind: &str) -> Result<Status, NodeError> {
        self.common.run(run, ctx, kind, |ctx| {
            Ok(Primitive {
                start_pitch: 0.0,
                end_pitch: ctx.get(self.pitch)? * DEG,
                speed: ctx.get(self.speed)?,
                roll_offset: 0.0,
            })
        })
    }
}

/// A fixed primitive: vertical (`ANGLED` false) or angled.
pub struct FixedSkewer<const ANGLED: bool>(FixedPorts, PrimitiveRun);
pub type VerticalSkewer = FixedSkewer<false>;
pub type AngledSkewer = FixedSkewer<true>;

pub fn vertical_decl() -> NodeDecl {
    NodeDecl::of::<VerticalSkewer>(
        "VerticalSkewer",
        Kind::Action,
        "Vertical skewer: Δβ = 0°, down at 0.17 m/s to the plate or the force limit.",
    )
}

pub fn angled_decl() -> NodeDecl {
    NodeDecl::of::<AngledSkewer>("AngledSkewer", Kind::Action, "Angled skewer: the fork tilts gradually to 65° while inserting at 0.08 m/s, to the plate or the force limit.")
}

impl<const ANGLED: bool> Node for FixedSkewer<ANGLED> {
    type Ports = FixedPorts;

    fn declare(d: &mut Declare) -> FixedPorts {
        // The paper's speeds (m/s) and final pitches (degrees).
        let (speed, pitch) = if ANGLED { (0.08, 65.0) } else { (0.17, 0.0) };
        FixedPorts::declare(d, speed, pitch)
    }

    fn create(init: &Init, p: FixedPorts) -> Result<Self, NodeError> {
        Ok(FixedSkewer(
            p,
            PrimitiveRun::new(robot(init, p.common.robot)?),
        ))
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let kind = if ANGLED { "Angled" } else { "Vertical" };
        self.0.tick(&mut self.1, ctx, kind)
    }

    fn halt(&mut self, _ctx: &mut Ctx) -> Result<(), NodeError> {
        self.1.stop();
        Ok(())
    }
}

/// `Skewer`'s ports: the primitive by name, and the speeds and angles names stand for.
#[derive(Clone, Copy)]
pub struct NamedPorts {
    common: SkewerPorts,
    primitive: Input<String>,
    vertical_speed: Input<f64>,
    angled_speed: Input<f64>,
    angled_pitch: Input<f64>,
    tilt: Input<f64>,
}

pub struct Skewer(NamedPorts, PrimitiveRun);

pub fn decl() -> NodeDecl {
    NodeDecl::of::<Skewer>("Skewer", Kind::Action, "Runs the primitive named by `primitive`: vertical | angled (HapticVisualNet) or SPANet's vertical_0/90, tilted_vertical_0/90, tilted_angled_0/90 (roll relative to the item's major axis).")
}

impl Node for Skewer {
    type Ports = NamedPorts;

    fn declare(d: &mut Declare) -> NamedPorts {
        NamedPorts {
            common: SkewerPorts::declare(d),
            primitive: d
                .input::<String>("primitive")
                .default("vertical")
                .doc("which primitive"),
            vertical_speed: d
                .input::<f64>("vertical_speed")
                .default(0.17)
                .doc("speed of vertical primitives, m/s"),
            angled_speed: d
                .input::<f64>("angled_speed")
                .default(0.08)
                .doc("speed of angled primitives, m/s"),
            angled_pitch: d
                .input::<f64>("angled_pitch")
                .default(65.0)
                .doc("final pitch of angled primitives, degrees"),
            tilt: d
                .input::<f64>("tilt")
                .default(25.0)
                .doc("pitch held by SPANet's tilted primitives before insertion, degrees"),
        }
    }

    fn create(init: &Init, p: NamedPorts) -> Result<Self, NodeError> {
        let run = PrimitiveRun::new(robot(init, p.common.robot)?);
        // A literal name is checked when the tree loads.
        if let Some(name) = init.literal(p.primitive)? {
            primitive(name, 0.17, 0.08, 1.0, 0.4)?;
        }
        Ok(Skewer(p, run))
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let p = self.0;
        p.common.run(&mut self.1, ctx, "Dispatch", |ctx| {
            Ok(primitive(
                ctx.get(p.primitive)?,
                ctx.get(p.vertical_speed)?,
                ctx.get(p.angled_speed)?,
                ctx.get(p.angled_pitch)? * DEG,
                ctx.get(p.tilt)? * DEG,
            )?)
        })
    }

    fn halt(&mut self, _ctx: &mut Ctx) -> Result<(), NodeError> {
        self.1.stop();
        Ok(())
    }
}
