//! `VerticalSkewer`, `AngledSkewer` and `Skewer`: the skewering primitives (see the crate
//! docs); the motion itself is [`crate::primitives::PrimitiveRun`].

use tines_sdk::prelude::*;

use super::{force_port, robot, status, DEG};
use crate::motion::roll_of;
use crate::primitives::{primitive, Insertion, Primitive, PrimitiveRun};

// Ports shared by VerticalSkewer, AngledSkewer and Skewer.
const SK_POSE: u32 = 1;
const SK_PLATE_Z: u32 = 2;
const SK_CLEARANCE: u32 = 3;
const SK_MAX_DEPTH: u32 = 4;
const SK_ANG: u32 = 5;
const SK_TIMEOUT: u32 = 6;
const SK_FORCE: u32 = 7;
const SK_STOPPED_BY: u32 = 8;
// VerticalSkewer / AngledSkewer: speed, pitch. Skewer: primitive and all the speeds.
const SK_SPEED: u32 = 9;
const SK_PITCH: u32 = 10;
const SK_PRIMITIVE: u32 = 9;
const SK_VSPEED: u32 = 10;
const SK_ASPEED: u32 = 11;
const SK_APITCH: u32 = 12;
const SK_TILT: u32 = 13;

fn skewer_common(d: NodeDecl) -> NodeDecl {
    force_port(
        d.port(PortDecl::input("robot", Type::String, "robot service").default_str("robot"))
            .port(PortDecl::input(
                "pose",
                Type::Pose,
                "skewering pose (ẑ item top, roll γ̂); x/y are where the fork is",
            ))
            .port(
                PortDecl::input(
                    "plate_z",
                    Type::Float,
                    "plate surface height, m (default: pose z − max_depth)",
                )
                .optional(),
            )
            .port(
                PortDecl::input("clearance", Type::Float, "stop this far above the plate, m")
                    .default(0.002),
            )
            .port(
                PortDecl::input(
                    "max_depth",
                    Type::Float,
                    "insertion depth below the item top when plate_z is not given, m",
                )
                .default(0.03),
            )
            .port(
                PortDecl::input(
                    "angular_speed",
                    Type::Float,
                    "rotation speed of an in-place tilt, rad/s",
                )
                .default(1.0),
            )
            .port(
                PortDecl::input(
                    "timeout",
                    Type::Float,
                    "fail if not finished within this, s",
                )
                .default(10.0),
            ),
    )
    .port(PortDecl::output(
        "stopped_by",
        Type::String,
        "`plate` (reached plate height) or `force` (the force limit stopped it early)",
    ))
}

pub fn vertical_skewer_decl() -> NodeDecl {
    skewer_common(NodeDecl::new::<VerticalSkewer>(
        "VerticalSkewer",
        Kind::Action,
        "Vertical skewer: Δβ = 0°, down at 0.17 m/s to the plate or the force limit.",
    ))
    .port(PortDecl::input("speed", Type::Float, "insertion speed, m/s").default(0.17))
    .port(
        PortDecl::input(
            "pitch",
            Type::Float,
            "pitch at the end of insertion, degrees",
        )
        .default(0.0),
    )
}

pub fn angled_skewer_decl() -> NodeDecl {
    skewer_common(NodeDecl::new::<AngledSkewer>("AngledSkewer", Kind::Action, "Angled skewer: the fork tilts gradually to 65° while inserting at 0.08 m/s, to the plate or the force limit."))
        .port(PortDecl::input("speed", Type::Float, "insertion speed, m/s").default(0.08))
        .port(PortDecl::input("pitch", Type::Float, "pitch at the end of insertion, degrees").default(65.0))
}

pub fn skewer_decl() -> NodeDecl {
    skewer_common(NodeDecl::new::<Skewer>(
        "Skewer",
        Kind::Action,
        "Runs the primitive named by `primitive`: vertical | angled (HapticVisualNet) or SPANet's vertical_0/90, tilted_vertical_0/90, tilted_angled_0/90 (roll relative to the item's major axis).",
    ))
    .port(PortDecl::input("primitive", Type::String, "which primitive").default_str("vertical"))
    .port(PortDecl::input("vertical_speed", Type::Float, "speed of vertical primitives, m/s").default(0.17))
    .port(PortDecl::input("angled_speed", Type::Float, "speed of angled primitives, m/s").default(0.08))
    .port(PortDecl::input("angled_pitch", Type::Float, "final pitch of angled primitives, degrees").default(65.0))
    .port(PortDecl::input("tilt", Type::Float, "pitch held by SPANet's tilted primitives before insertion, degrees").default(25.0))
}

/// Where the primitive runs, from the ports all three share.
fn insertion(ctx: &Ctx) -> Result<Insertion, String> {
    let p = ctx.pose(SK_POSE).ok_or("no pose given")?;
    let floor = match ctx.f64(SK_PLATE_Z) {
        Some(z) => z + ctx.f64(SK_CLEARANCE).unwrap_or(0.002),
        None => p.translation.vector.z - ctx.f64(SK_MAX_DEPTH).unwrap_or(0.03),
    };
    Ok(Insertion {
        floor,
        item_roll: roll_of(&p),
        tilt_speed: ctx.f64(SK_ANG).unwrap_or(1.0),
        timeout: ctx.f64(SK_TIMEOUT).unwrap_or(10.0),
    })
}

/// Runs the primitive `choose` gives and writes `stopped_by` when it is done.
fn tick_primitive(
    run: &mut PrimitiveRun,
    ctx: &mut Ctx,
    kind: &str,
    choose: impl FnOnce(&Ctx) -> Result<Primitive, String>,
) -> Status {
    let limit = ctx.f64(SK_FORCE).unwrap_or(20.0);
    let r = run.tick(ctx.now(), kind, limit, || choose(ctx), || insertion(ctx));
    let r = r.map(|done| match done {
        Some(stopped_by) => {
            let _ = ctx.set(SK_STOPPED_BY, stopped_by);
            Status::Success
        }
        None => Status::Running,
    });
    status(ctx, r)
}

pub struct VerticalSkewer(PrimitiveRun);
pub struct AngledSkewer(PrimitiveRun);
pub struct Skewer(PrimitiveRun);

impl NodeImpl for VerticalSkewer {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(VerticalSkewer(PrimitiveRun::new(robot(init, 0)?)))
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        tick_primitive(&mut self.0, ctx, "Vertical", |ctx| {
            Ok(Primitive {
                start_pitch: 0.0,
                end_pitch: ctx.f64(SK_PITCH).unwrap_or(0.0) * DEG,
                speed: ctx.f64(SK_SPEED).unwrap_or(0.17),
                roll_offset: 0.0,
            })
        })
    }

    fn halt(&mut self, _ctx: &mut Ctx) {
        self.0.stop()
    }
}

impl NodeImpl for AngledSkewer {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(AngledSkewer(PrimitiveRun::new(robot(init, 0)?)))
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        tick_primitive(&mut self.0, ctx, "Angled", |ctx| {
            Ok(Primitive {
                start_pitch: 0.0,
                end_pitch: ctx.f64(SK_PITCH).unwrap_or(65.0) * DEG,
                speed: ctx.f64(SK_SPEED).unwrap_or(0.08),
                roll_offset: 0.0,
            })
        })
    }

    fn halt(&mut self, _ctx: &mut Ctx) {
        self.0.stop()
    }
}

impl NodeImpl for Skewer {
    fn create(init: &Init) -> Result<Self, String> {
        let run = PrimitiveRun::new(robot(init, 0)?);
        // A literal name is checked when the tree loads.
        if let Some(name) = init.literal_str(SK_PRIMITIVE) {
            primitive(&name, 0.17, 0.08, 1.0, 0.4)?;
        }
        Ok(Skewer(run))
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        tick_primitive(&mut self.0, ctx, "Dispatch", |ctx| {
            let name = ctx.str(SK_PRIMITIVE).ok_or("no primitive given")?;
            primitive(
                name,
                ctx.f64(SK_VSPEED).unwrap_or(0.17),
                ctx.f64(SK_ASPEED).unwrap_or(0.08),
                ctx.f64(SK_APITCH).unwrap_or(65.0) * DEG,
                ctx.f64(SK_TILT).unwrap_or(25.0) * DEG,
            )
        })
    }

    fn halt(&mut self, _ctx: &mut Ctx) {
        self.0.stop()
    }
}
