//! `Servo`: classical visual servoing on the wrist camera (see the crate docs; the learned
//! `ServoNet` shares its ports and moves, measuring from a network's heatmaps instead).

use tines_feeding::servo::{self, ServoPorts, ServoStep};
use tines_sdk::prelude::*;

use super::robot;
use crate::motion::{fork_pose, pose_with_roll, roll_of, Guarded};
use crate::wrist::servo_measure;

pub struct Servo {
    p: ServoPorts,
    m: Guarded,
    cam: Camera,
    iteration: i64,
}

pub fn decl() -> NodeDecl {
    NodeDecl::of::<Servo>("Servo", Kind::Action, "Visual servoing on the wrist camera: finds the tine tips and the item, moves the fork in x/y until the tip midpoint is over the item (see the crate docs for the ServoNet contract).")
}

impl Node for Servo {
    type Ports = ServoPorts;

    fn declare(d: &mut Declare) -> ServoPorts {
        ServoPorts::declare(d)
    }

    fn create(init: &Init, p: ServoPorts) -> Result<Self, NodeError> {
        let (m, cam) = (
            robot(init, p.robot)?,
            init.service_from::<Camera>(p.camera)?,
        );
        Ok(Servo {
            p,
            m,
            cam,
            iteration: 0,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let r = self.step(ctx);
        if r.is_err() {
            // A failed servo starts its count afresh next time.
            self.iteration = 0;
        }
        r
    }

    fn halt(&mut self, _ctx: &mut Ctx) -> Result<(), NodeError> {
        self.iteration = 0;
        self.m.stop();
        Ok(())
    }
}

impl Servo {
    fn step(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let (now, p) = (ctx.now(), self.p);
        let limit = ctx.get(p.force_limit)?;
        if self.m.active() && !self.m.poll_reached(now, "Servo", limit)? {
            return Ok(Status::Running);
        }
        let pose = ctx.get(p.pose)?;
        let t = pose.translation.vector;
        let shot = self.cam.snapshot()?;
        let (plate_z, radius) = (ctx.get(p.plate_z)?, ctx.get(p.search_radius)?);
        let near = ctx.get(p.fork_near)? as f32;
        let (dx, dy, err) = servo_measure(&shot, [t.x, t.y, t.z], plate_z, radius, near)?;
        let st = self.m.state()?;
        let _ = ctx.set(p.error_px, err);
        let here = [st.pose.position[0], st.pose.position[1], t.z];
        let _ = ctx.set(p.corrected, pose_with_roll(here, roll_of(&pose)));
        tracing::info!(
            iteration = self.iteration,
            error_px = err,
            dx_mm = dx * 1e3,
            dy_mm = dy * 1e3,
            "servo"
        );
        let (mx, my) = match servo::decide(&mut self.iteration, err, dx, dy, &p.limits(ctx)?) {
            ServoStep::Done => return Ok(Status::Success),
            ServoStep::Failed(why) => return Err(why.into()),
            ServoStep::Move(mx, my) => (mx, my),
        };
        let q = st.pose.position;
        let target = fork_pose([q[0] + mx, q[1] + my, q[2]], st.pose.roll, st.pose.pitch);
        self.m
            .start(now, target, ctx.get(p.speed)?, 1.0, limit, 10.0)?;
        Ok(Status::Running)
    }
}
