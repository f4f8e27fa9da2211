//! `Scoop`: pitch the fork about the tine tips to β = 80°, then lift the bite.

use tines_sdk::prelude::*;

use super::{force_limit_port, robot, robot_port, DEG};
use crate::motion::{fork_pose, Guarded, Step};

#[derive(Clone, Copy)]
pub struct ScoopPorts {
    robot: Input<String>,
    pitch: Input<f64>,
    angular_speed: Input<f64>,
    rise: Input<f64>,
    lift: Input<f64>,
    lift_speed: Input<f64>,
    force_limit: Input<f64>,
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum Phase {
    Idle,
    Rotate,
    Lift,
}

pub struct Scoop {
    p: ScoopPorts,
    m: Guarded,
    phase: Phase,
}

pub fn decl() -> NodeDecl {
    NodeDecl::of::<Scoop>("Scoop", Kind::Action, "Scoops: pitches the fork about the tine tips to β = 80° (nearly horizontal), then lifts the bite off the plate.")
}

impl Node for Scoop {
    type Ports = ScoopPorts;

    fn declare(d: &mut Declare) -> ScoopPorts {
        ScoopPorts {
            robot: robot_port(d),
            pitch: d
                .input::<f64>("pitch")
                .default(80.0)
                .doc("final pitch β, degrees"),
            angular_speed: d
                .input::<f64>("angular_speed")
                .default(1.0)
                .doc("pitch rate, rad/s"),
            rise: d
                .input::<f64>("rise")
                .default(0.005)
                .doc("rise during the rotation, m"),
            lift: d
                .input::<f64>("lift")
                .default(0.05)
                .doc("lift after the rotation, m"),
            lift_speed: d
                .input::<f64>("lift_speed")
                .default(0.05)
                .doc("lift speed, m/s"),
            force_limit: force_limit_port(d),
        }
    }

    fn create(init: &Init, p: ScoopPorts) -> Result<Self, NodeError> {
        Ok(Scoop {
            m: robot(init, p.robot)?,
            p,
            phase: Phase::Idle,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let r = self.step(ctx);
        if r.is_err() {
            self.halt(ctx)?;
        }
        r
    }

    fn halt(&mut self, _ctx: &mut Ctx) -> Result<(), NodeError> {
        self.phase = Phase::Idle;
        self.m.stop();
        Ok(())
    }
}

impl Scoop {
    fn step(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let (now, p) = (ctx.now(), self.p);
        let limit = ctx.get(p.force_limit)?;
        let st = self.m.state()?;
        let q = st.pose.position;
        match self.phase {
            Phase::Idle => {
                let (pitch, rise) = (ctx.get(p.pitch)? * DEG, ctx.get(p.rise)?);
                let w = ctx.get(p.angular_speed)?;
                let dur = ((pitch - st.pose.pitch).abs() / w.max(1e-3)).max(0.05);
                let target = fork_pose([q[0], q[1], q[2] + rise], st.pose.roll, pitch);
                self.m
                    .start(now, target, (rise / dur).max(1e-3), w, limit, 15.0)?;
                self.phase = Phase::Rotate;
            }
            Phase::Rotate => match self.m.poll(now) {
                Step::Running => {}
                // A guard trip while rotating against the plate ends the rotation early.
                Step::Reached | Step::GuardTripped(_) => {
                    let z = q[2] + ctx.get(p.lift)?;
                    let target = fork_pose([q[0], q[1], z], st.pose.roll, st.pose.pitch);
                    self.m
                        .start(now, target, ctx.get(p.lift_speed)?, 1.0, limit, 15.0)?;
                    self.phase = Phase::Lift;
                }
                Step::Failed(e) => return Err(e.into()),
            },
            Phase::Lift => {
                if self.m.poll_reached(now, "the scoop's lift", limit)? {
                    self.phase = Phase::Idle;
                    return Ok(Status::Success);
                }
            }
        }
        Ok(Status::Running)
    }
}
