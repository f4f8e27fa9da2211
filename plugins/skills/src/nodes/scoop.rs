//! `Scoop`: pitch the fork about the tine tips to β = 80°, then lift the bite.

use tines_sdk::prelude::*;

use super::{force_port, robot, status, DEG};
use crate::motion::{fork_pose, Guarded, Step};

#[derive(Clone, Copy, PartialEq, Debug)]
enum ScoopPhase {
    Idle,
    Rotate,
    Lift,
}

pub struct Scoop {
    m: Guarded,
    phase: ScoopPhase,
}

impl Scoop {
    const PITCH: u32 = 1;
    const ANG: u32 = 2;
    const RISE: u32 = 3;
    const LIFT: u32 = 4;
    const LIFT_SPEED: u32 = 5;
    const FORCE: u32 = 6;
}

pub fn scoop_decl() -> NodeDecl {
    force_port(
        NodeDecl::new::<Scoop>("Scoop", Kind::Action, "Scoops: pitches the fork about the tine tips to β = 80° (nearly horizontal), then lifts the bite off the plate.")
            .port(PortDecl::input("robot", Type::String, "robot service").default_str("robot"))
            .port(PortDecl::input("pitch", Type::Float, "final pitch β, degrees").default(80.0))
            .port(PortDecl::input("angular_speed", Type::Float, "pitch rate, rad/s").default(1.0))
            .port(PortDecl::input("rise", Type::Float, "rise during the rotation, m").default(0.005))
            .port(PortDecl::input("lift", Type::Float, "lift after the rotation, m").default(0.05))
            .port(PortDecl::input("lift_speed", Type::Float, "lift speed, m/s").default(0.05)),
    )
}

impl Scoop {
    fn step(&mut self, ctx: &mut Ctx) -> Result<Status, String> {
        let now = ctx.now();
        let limit = ctx.f64(Self::FORCE).unwrap_or(20.0);
        let st = self.m.state()?;
        let q = st.pose.position;
        match self.phase {
            ScoopPhase::Idle => {
                let pitch = ctx.f64(Self::PITCH).unwrap_or(80.0) * DEG;
                let rise = ctx.f64(Self::RISE).unwrap_or(0.005);
                let w = ctx.f64(Self::ANG).unwrap_or(1.0);
                let dur = ((pitch - st.pose.pitch).abs() / w.max(1e-3)).max(0.05);
                let target = fork_pose([q[0], q[1], q[2] + rise], st.pose.roll, pitch);
                self.m
                    .start(now, target, (rise / dur).max(1e-3), w, limit, 15.0)?;
                self.phase = ScoopPhase::Rotate;
            }
            ScoopPhase::Rotate => match self.m.poll(now) {
                Step::Running => {}
                Step::Reached | Step::GuardTripped(_) => {
                    // A guard trip while rotating against the plate ends the rotation early.
                    let lift = ctx.f64(Self::LIFT).unwrap_or(0.05);
                    let target = fork_pose([q[0], q[1], q[2] + lift], st.pose.roll, st.pose.pitch);
                    let speed = ctx.f64(Self::LIFT_SPEED).unwrap_or(0.05);
                    self.m.start(now, target, speed, 1.0, limit, 15.0)?;
                    self.phase = ScoopPhase::Lift;
                }
                Step::Failed(e) => return Err(e),
            },
            ScoopPhase::Lift => {
                if self.m.poll_reached(now, "the scoop's lift", limit)? {
                    self.phase = ScoopPhase::Idle;
                    return Ok(Status::Success);
                }
            }
        }
        Ok(Status::Running)
    }
}

impl NodeImpl for Scoop {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(Scoop {
            m: robot(init, 0)?,
            phase: ScoopPhase::Idle,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let r = self.step(ctx);
        if r.is_err() {
            self.phase = ScoopPhase::Idle;
            self.m.stop();
        }
        status(ctx, r)
    }

    fn halt(&mut self, _ctx: &mut Ctx) {
        self.phase = ScoopPhase::Idle;
        self.m.stop();
    }
}
