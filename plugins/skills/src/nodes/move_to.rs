//! `MoveTo`: a guarded move of the tine tips to a height above a pose.

use tines_sdk::prelude::*;

use super::{force_limit_port, robot, robot_port, DEG};
use crate::motion::{fork_pose, roll_of, Guarded};

#[derive(Clone, Copy)]
pub struct MoveToPorts {
    robot: Input<String>,
    pose: Input<Pose>,
    height: Input<f64>,
    speed: Input<f64>,
    angular_speed: Input<f64>,
    pitch: Input<f64>,
    timeout: Input<f64>,
    force_limit: Input<f64>,
}

pub struct MoveTo {
    p: MoveToPorts,
    m: Guarded,
}

pub fn decl() -> NodeDecl {
    NodeDecl::of::<MoveTo>("MoveTo", Kind::Action, "Guarded move of the tine tips to `height` above `pose` (roll from the pose); RUNNING until reached.")
}

impl Node for MoveTo {
    type Ports = MoveToPorts;

    fn declare(d: &mut Declare) -> MoveToPorts {
        MoveToPorts {
            robot: robot_port(d),
            pose: d
                .input::<Pose>("pose")
                .doc("target; roll γ is its rotation about z"),
            height: d
                .input::<f64>("height")
                .default(0.05)
                .doc("height above the pose, m"),
            speed: d
                .input::<f64>("speed")
                .default(0.1)
                .doc("max linear speed, m/s"),
            angular_speed: d
                .input::<f64>("angular_speed")
                .default(1.0)
                .doc("max angular speed, rad/s"),
            pitch: d
                .input::<f64>("pitch")
                .default(0.0)
                .doc("fork pitch β at the target, degrees"),
            timeout: d
                .input::<f64>("timeout")
                .default(20.0)
                .doc("fail if not reached within this, s"),
            force_limit: force_limit_port(d),
        }
    }

    fn create(init: &Init, p: MoveToPorts) -> Result<Self, NodeError> {
        Ok(MoveTo {
            m: robot(init, p.robot)?,
            p,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let (now, p) = (ctx.now(), self.p);
        let limit = ctx.get(p.force_limit)?;
        if self.m.active() {
            let reached = self.m.poll_reached(now, "MoveTo", limit)?;
            return Ok(if reached {
                Status::Success
            } else {
                Status::Running
            });
        }
        let pose = ctx.get(p.pose)?;
        let t = pose.translation.vector;
        let target = fork_pose(
            [t.x, t.y, t.z + ctx.get(p.height)?],
            roll_of(&pose),
            ctx.get(p.pitch)? * DEG,
        );
        let (speed, turn, timeout) = (
            ctx.get(p.speed)?,
            ctx.get(p.angular_speed)?,
            ctx.get(p.timeout)?,
        );
        self.m.start(now, target, speed, turn, limit, timeout)?;
        Ok(Status::Running)
    }

    fn halt(&mut self, _ctx: &mut Ctx) -> Result<(), NodeError> {
        self.m.stop();
        Ok(())
    }
}
