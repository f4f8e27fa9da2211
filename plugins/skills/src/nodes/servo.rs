//! `Servo`: classical visual servoing on the wrist camera (see the crate docs; the learned
//! `ServoNet` makes the same moves from a network's heatmaps).

use tines_feeding::servo::{self, ServoLimits, ServoStep};
use tines_sdk::prelude::*;

use super::{force_port, robot, service_name, status};
use crate::motion::{fork_pose, pose_with_roll, roll_of, Guarded};
use crate::wrist::servo_measure;

pub struct Servo {
    m: Guarded,
    cam: Camera,
    iteration: i64,
}

impl Servo {
    const POSE: u32 = 2;
    const PLATE_Z: u32 = 3;
    const MAX_IT: u32 = 4;
    const TOL: u32 = 5;
    const MAX_STEP: u32 = 6;
    const RADIUS: u32 = 7;
    const SPEED: u32 = 8;
    const NEAR: u32 = 9;
    const STRICT: u32 = 10;
    const FORCE: u32 = 11;
    const OUT_POSE: u32 = 12;
    const ERROR: u32 = 13;
}

pub fn servo_decl() -> NodeDecl {
    force_port(
        NodeDecl::new::<Servo>(
            "Servo",
            Kind::Action,
            "Visual servoing on the wrist camera: finds the tine tips and the item, moves the fork in x/y until the tip midpoint is over the item (see the crate docs for the ServoNet contract).",
        )
        .port(PortDecl::input("robot", Type::String, "robot service").default_str("robot"))
        .port(PortDecl::input("camera", Type::String, "wrist RGB-D camera service").default_str("wrist_camera"))
        .port(PortDecl::input("pose", Type::Pose, "the item's skewering pose"))
        .port(PortDecl::input("plate_z", Type::Float, "plate surface height, m (default: the lowest point near the item)").optional())
        .port(PortDecl::input("max_iterations", Type::Int, "corrections at most").default(5i64))
        .port(PortDecl::input("tolerance_px", Type::Float, "done when the tip midpoint is this close to the item in the wrist image, px").default(3.0))
        .port(PortDecl::input("max_step", Type::Float, "largest correction per iteration, m").default(0.01))
        .port(PortDecl::input("search_radius", Type::Float, "the item is looked for this far around the pose, m").default(0.02))
        .port(PortDecl::input("speed", Type::Float, "correction speed, m/s").default(0.05))
        .port(PortDecl::input("fork_near", Type::Float, "tine pixels are nearer to the wrist camera than this, m").default(0.15))
        .port(PortDecl::input("strict", Type::Bool, "fail when not converged after max_iterations (else succeed with a warning)").default(false)),
    )
    .port(PortDecl::output("corrected", Type::Pose, "the pose shifted by the corrections made"))
    .port(PortDecl::output("error_px", Type::Float, "the last measured error, px"))
}

impl Servo {
    fn step(&mut self, ctx: &mut Ctx) -> Result<Status, String> {
        let now = ctx.now();
        let limit = ctx.f64(Self::FORCE).unwrap_or(20.0);
        if self.m.active() && !self.m.poll_reached(now, "Servo", limit)? {
            return Ok(Status::Running);
        }
        let p = ctx.pose(Self::POSE).ok_or("no pose given")?;
        let t = p.translation.vector;
        let shot = self.cam.snapshot()?;
        let (dx, dy, err) = servo_measure(
            &shot,
            [t.x, t.y, t.z],
            ctx.f64(Self::PLATE_Z),
            ctx.f64(Self::RADIUS).unwrap_or(0.02),
            ctx.f64(Self::NEAR).unwrap_or(0.15) as f32,
        )?;
        let st = self.m.state()?;
        let _ = ctx.set(Self::ERROR, err);
        let _ = ctx.set(
            Self::OUT_POSE,
            pose_with_roll([st.pose.position[0], st.pose.position[1], t.z], roll_of(&p)),
        );
        tracing::info!(
            iteration = self.iteration,
            error_px = err,
            dx_mm = dx * 1e3,
            dy_mm = dy * 1e3,
            "servo"
        );
        let limits =
            ServoLimits::from_ports(ctx, Self::TOL, Self::MAX_IT, Self::STRICT, Self::MAX_STEP);
        let (mx, my) = match servo::decide(&mut self.iteration, err, dx, dy, &limits) {
            ServoStep::Done => return Ok(Status::Success),
            ServoStep::Failed(why) => return Err(why),
            ServoStep::Move(mx, my) => (mx, my),
        };
        let q = st.pose.position;
        let target = fork_pose([q[0] + mx, q[1] + my, q[2]], st.pose.roll, st.pose.pitch);
        let speed = ctx.f64(Self::SPEED).unwrap_or(0.05);
        self.m.start(now, target, speed, 1.0, limit, 10.0)?;
        Ok(Status::Running)
    }
}

impl NodeImpl for Servo {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(Servo {
            m: robot(init, 0)?,
            cam: init.service::<Camera>(&service_name(init, 1, "wrist_camera"))?,
            iteration: 0,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let r = self.step(ctx);
        if r.is_err() {
            // A failed servo starts its count afresh next time.
            self.iteration = 0;
        }
        status(ctx, r)
    }

    fn halt(&mut self, _ctx: &mut Ctx) {
        self.iteration = 0;
        self.m.stop();
    }
}
