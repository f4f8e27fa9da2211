//! `MoveTo`: a guarded move of the tine tips to a height above a pose.

use tines_sdk::prelude::*;

use super::{force_port, robot, status, DEG};
use crate::motion::{fork_pose, roll_of, Guarded};

pub struct MoveTo {
    m: Guarded,
}

impl MoveTo {
    const POSE: u32 = 1;
    const HEIGHT: u32 = 2;
    const SPEED: u32 = 3;
    const ANG: u32 = 4;
    const PITCH: u32 = 5;
    const TIMEOUT: u32 = 6;
    const FORCE: u32 = 7;
}

pub fn move_to_decl() -> NodeDecl {
    force_port(
        NodeDecl::new::<MoveTo>("MoveTo", Kind::Action, "Guarded move of the tine tips to `height` above `pose` (roll from the pose); RUNNING until reached.")
            .port(PortDecl::input("robot", Type::String, "robot service").default_str("robot"))
            .port(PortDecl::input("pose", Type::Pose, "target; roll γ is its rotation about z"))
            .port(PortDecl::input("height", Type::Float, "height above the pose, m").default(0.05))
            .port(PortDecl::input("speed", Type::Float, "max linear speed, m/s").default(0.1))
            .port(PortDecl::input("angular_speed", Type::Float, "max angular speed, rad/s").default(1.0))
            .port(PortDecl::input("pitch", Type::Float, "fork pitch β at the target, degrees").default(0.0))
            .port(PortDecl::input("timeout", Type::Float, "fail if not reached within this, s").default(20.0)),
    )
}

impl MoveTo {
    fn step(&mut self, ctx: &mut Ctx) -> Result<Status, String> {
        let now = ctx.now();
        let limit = ctx.f64(Self::FORCE).unwrap_or(20.0);
        if self.m.active() {
            let reached = self.m.poll_reached(now, "MoveTo", limit)?;
            return Ok(if reached {
                Status::Success
            } else {
                Status::Running
            });
        }
        let p = ctx.pose(Self::POSE).ok_or("no pose given")?;
        let t = p.translation.vector;
        let target = fork_pose(
            [t.x, t.y, t.z + ctx.f64(Self::HEIGHT).unwrap_or(0.05)],
            roll_of(&p),
            ctx.f64(Self::PITCH).unwrap_or(0.0) * DEG,
        );
        self.m.start(
            now,
            target,
            ctx.f64(Self::SPEED).unwrap_or(0.1),
            ctx.f64(Self::ANG).unwrap_or(1.0),
            limit,
            ctx.f64(Self::TIMEOUT).unwrap_or(20.0),
        )?;
        Ok(Status::Running)
    }
}

impl NodeImpl for MoveTo {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(MoveTo { m: robot(init, 0)? })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let r = self.step(ctx);
        status(ctx, r)
    }

    fn halt(&mut self, _ctx: &mut Ctx) {
        self.m.stop();
    }
}
