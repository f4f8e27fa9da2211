//! `ServoNet`: wrist-camera visual servoing with ServoNet (Sundaresan et al., CoRL 2022: a
//! fully convolutional ResNet-18 giving two heatmaps) through ONNX Runtime. Same ports,
//! outputs and motion as the classical `Servo` of the skills plugin, so a tree swaps one
//! for the other by editing YAML (adding `model:`).
//!
//! ## The contract, checked when the tree loads
//!
//! | tensor | type and shape |
//! |---|---|
//! | input `image` | float32 `[N, 3, 200, 200]`: the wrist frame cropped to `[crop_x, crop_y, crop_size]` (as `Probe` crops it) and resized to 200×200 (nearest neighbour), RGB planes in [0, 1] |
//! | output `heatmaps` | float32 `[N, 2, 200, 200]`: channel 0 the fork-tine midpoint, channel 1 the nearest food pixel |
//!
//! ## Each iteration
//!
//! The argmax of each channel is mapped back through the crop to wrist-frame pixels. The
//! tine midpoint is deprojected with the median depth of the pixels nearer than
//! `fork_near` in the 9×9 window around it (the tines are thin), the food pixel with the
//! median valid depth of its 5×5 window. The fork moves in x/y by the difference (at most
//! `max_step` per iteration, at `speed`, under `force_limit`) until the tine midpoint,
//! projected to the food's height, is within `tolerance_px` of the food pixel, or
//! `max_iterations` corrections were made (then SUCCESS with a warning, or FAILURE if
//! `strict`). A food point farther than `search_radius` from `pose` in x/y fails the node
//! (the network looked at another item). `corrected` is the pose moved to where the fork
//! is, `error_px` the last error.

use std::sync::Arc;

use nalgebra::Point3;
use ort::session::RunOptions;
use tines_sdk::prelude::*;

use crate::detect::load_model;
use tines_feeding::servo::{self, ServoLimits, ServoStep};

use crate::frame::{argmax, depth_near, pose_with_roll, region_to_chw, roll_of, Shot, Square};
use crate::model::{Dim, Expect, Model};

pub const SIDE: usize = 200;
pub const IMAGE: Expect = Expect {
    name: "image",
    dims: &[
        Dim::N,
        Dim::Fixed(3),
        Dim::Fixed(SIDE as i64),
        Dim::Fixed(SIDE as i64),
    ],
};
pub const HEATMAPS: Expect = Expect {
    name: "heatmaps",
    dims: &[
        Dim::N,
        Dim::Fixed(2),
        Dim::Fixed(SIDE as i64),
        Dim::Fixed(SIDE as i64),
    ],
};

/// A pixel position (u, v).
pub type Pixel = (f64, f64);

/// The two argmax pixels of ServoNet's heatmaps, in the 200×200 crop (continuous
/// coordinates, pixel centres): (tine midpoint, food).
pub fn run_servonet(
    model: &Model,
    planes: Vec<f32>,
    options: &RunOptions,
) -> Result<(Pixel, Pixel), String> {
    let out = model.run(vec![(IMAGE.name, planes)], HEATMAPS.name, options)?;
    let n = SIDE * SIDE;
    if out.len() != 2 * n {
        return Err(format!(
            "model {}: `heatmaps` held {} values; expected 2 × 200 × 200",
            model.path.display(),
            out.len()
        ));
    }
    let px = |c: usize| -> Result<(f64, f64), String> {
        let i = argmax(&out[c * n..(c + 1) * n])
            .ok_or(format!("heatmap channel {c} holds no finite value"))?;
        Ok(((i % SIDE) as f64 + 0.5, (i / SIDE) as f64 + 0.5))
    };
    Ok((px(0)?, px(1)?))
}

/// One measurement, all in the wrist frame's terms.
#[derive(Clone, Copy, Debug)]
pub struct Targets {
    pub tine_px: (f64, f64),
    pub food_px: (f64, f64),
    pub tip: Point3<f64>,
    pub food: Point3<f64>,
    pub error_px: f64,
}

/// Runs ServoNet on a wrist frame cropped to `crop` and deprojects both pixels.
pub fn measure(
    model: &Model,
    shot: &Shot,
    crop: Square,
    fork_near: f32,
    options: &RunOptions,
) -> Result<Targets, String> {
    let depth = shot
        .depth
        .as_deref()
        .ok_or("the wrist camera gave no depth image")?;
    let planes = region_to_chw(
        &shot.rgb, shot.w, shot.h, crop.x0, crop.y0, crop.side, crop.side, SIDE, SIDE,
    );
    let (t, f) = run_servonet(model, planes, options)?;
    let s = crop.side / SIDE as f64;
    let tine_px = (crop.x0 + t.0 * s, crop.y0 + t.1 * s);
    let food_px = (crop.x0 + f.0 * s, crop.y0 + f.1 * s);
    let inside =
        |p: (f64, f64)| p.0 >= 0.0 && p.1 >= 0.0 && p.0 < shot.w as f64 && p.1 < shot.h as f64;
    if !inside(tine_px) || !inside(food_px) {
        return Err(format!(
            "ServoNet's pixels {tine_px:?} / {food_px:?} are outside the wrist frame"
        ));
    }
    let tz = depth_near(
        depth,
        shot.w,
        shot.h,
        tine_px.0 as usize,
        tine_px.1 as usize,
        4,
        Some(fork_near),
    )
    .ok_or("no depth nearer than fork_near at ServoNet's tine midpoint")?;
    let fz = depth_near(
        depth,
        shot.w,
        shot.h,
        food_px.0 as usize,
        food_px.1 as usize,
        2,
        None,
    )
    .ok_or("no valid depth at ServoNet's food pixel")?;
    let tip = shot
        .deproject(tine_px.0, tine_px.1, tz)
        .ok_or("cannot deproject the tine midpoint")?;
    let food = shot
        .deproject(food_px.0, food_px.1, fz)
        .ok_or("cannot deproject the food pixel")?;
    // Error in pixels: where the tips would land at the food's height vs the food pixel.
    let error_px = match shot.project(&Point3::new(tip.x, tip.y, food.z)) {
        Some(a) => (a.0 - food_px.0).hypot(a.1 - food_px.1),
        None => f64::INFINITY,
    };
    Ok(Targets {
        tine_px,
        food_px,
        tip,
        food,
        error_px,
    })
}

pub struct ServoNet {
    robot: Robot,
    cam: Camera,
    model: Arc<Model>,
    iteration: i64,
    /// Engine time the current correction started, while one runs.
    moving_since: Option<f64>,
}

impl ServoNet {
    const POSE: u32 = 2;
    const MAX_IT: u32 = 4;
    const TOL: u32 = 5;
    const MAX_STEP: u32 = 6;
    const RADIUS: u32 = 7;
    const SPEED: u32 = 8;
    const NEAR: u32 = 9;
    const STRICT: u32 = 10;
    const FORCE: u32 = 11;
    const MODEL: u32 = 12;
    const CROP_X: u32 = 13;
    const CROP_Y: u32 = 14;
    const CROP_SIZE: u32 = 15;
    const THREADS: u32 = 16;
    const OUT_POSE: u32 = 17;
    const ERROR: u32 = 18;
    const TINE_PX: u32 = 19;
    const FOOD_PX: u32 = 20;

    pub fn decl() -> NodeDecl {
        NodeDecl::new::<ServoNet>(
            "ServoNet",
            Kind::Action,
            "Visual servoing with ServoNet through ONNX (wrist crop [N,3,200,200] → heatmaps [N,2,200,200]: tine midpoint, food): moves the fork in x/y until the tine midpoint is over the food; same ports, outputs and motion as Servo.",
        )
        .port(PortDecl::input("robot", Type::String, "robot service").default_str("robot"))
        .port(PortDecl::input("camera", Type::String, "wrist RGB-D camera service").default_str("wrist_camera"))
        .port(PortDecl::input("pose", Type::Pose, "the item's skewering pose"))
        .port(PortDecl::input("plate_z", Type::Float, "accepted for compatibility with Servo; unused (the food pixel comes from the network)").optional())
        .port(PortDecl::input("max_iterations", Type::Int, "corrections at most").default(5i64))
        .port(PortDecl::input("tolerance_px", Type::Float, "done when the tine midpoint is this close to the food pixel in the wrist image, px").default(3.0))
        .port(PortDecl::input("max_step", Type::Float, "largest correction per iteration, m").default(0.01))
        .port(PortDecl::input("search_radius", Type::Float, "fail if the food point is farther than this from the pose in x/y, m").default(0.02))
        .port(PortDecl::input("speed", Type::Float, "correction speed, m/s").default(0.05))
        .port(PortDecl::input("fork_near", Type::Float, "tine pixels are nearer to the wrist camera than this, m").default(0.15))
        .port(PortDecl::input("strict", Type::Bool, "fail when not converged after max_iterations (else succeed with a warning)").default(false))
        .port(PortDecl::input("force_limit", Type::Float, "force guard passed to the robot, N (≤ 0: unguarded)").default(20.0))
        .port(PortDecl::input("model", Type::String, "ONNX ServoNet (image [N,3,200,200] → heatmaps [N,2,200,200]), relative to the tree file; loaded and checked when the tree loads"))
        .port(PortDecl::input("crop_x", Type::Int, "wrist crop fed to the network: left, px (as Probe's)").default(60i64))
        .port(PortDecl::input("crop_y", Type::Int, "wrist crop: top, px").default(20i64))
        .port(PortDecl::input("crop_size", Type::Int, "wrist crop: side, px (resized to 200)").default(200i64))
        .port(PortDecl::input("threads", Type::Int, "ONNX Runtime intra-op threads").default(1i64))
        .port(PortDecl::output("corrected", Type::Pose, "the pose shifted by the corrections made"))
        .port(PortDecl::output("error_px", Type::Float, "the last measured error, px"))
        .port(PortDecl::output("tine_px", Type::List, "the last tine midpoint, [u, v] wrist-frame px"))
        .port(PortDecl::output("food_px", Type::List, "the last food pixel, [u, v] wrist-frame px"))
    }

    fn stop(&mut self) {
        if self.moving_since.take().is_some() {
            if let Err(e) = self.robot.stop() {
                tracing::warn!(error = %e, "robot stop failed");
            }
        }
    }

    fn fail(&mut self, ctx: &mut Ctx, why: impl AsRef<str>) -> Status {
        self.iteration = 0;
        self.stop();
        ctx.fail(why)
    }
}

impl NodeImpl for ServoNet {
    fn create(init: &Init) -> Result<Self, String> {
        let model = load_model(init, Self::MODEL, Self::THREADS, &[IMAGE], &[HEATMAPS])?;
        if !model.unbuilt() {
            let options = RunOptions::new().map_err(|e| e.to_string())?;
            run_servonet(&model, vec![0.0; 3 * SIDE * SIDE], &options)?;
        }
        let robot =
            init.service::<Robot>(&init.literal_str(0).unwrap_or_else(|| "robot".into()))?;
        let cam =
            init.service::<Camera>(&init.literal_str(1).unwrap_or_else(|| "wrist_camera".into()))?;
        tracing::info!(model = %model.path.display(), "ServoNet model loaded");
        Ok(ServoNet {
            robot,
            cam,
            model,
            iteration: 0,
            moving_since: None,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let now = ctx.now();
        let limit = ctx.f64(Self::FORCE).unwrap_or(20.0);
        if let Some(t0) = self.moving_since {
            let st = match self.robot.state() {
                Ok(s) => s,
                Err(e) => return self.fail(ctx, format!("robot state unavailable: {e}")),
            };
            match Motion::from_abi(st.motion) {
                Motion::Moving if now - t0 <= 10.0 => return Status::Running,
                Motion::Moving => return self.fail(ctx, "correction did not finish within 10.0 s"),
                Motion::Idle if now - t0 <= 0.0 => return Status::Running,
                Motion::Reached => self.moving_since = None,
                Motion::GuardTripped => {
                    self.moving_since = None;
                    return self.fail(ctx, format!("force guard tripped during ServoNet: {:.1} N exceeds the {limit:.1} N limit", st.guard_force));
                }
                other => {
                    self.moving_since = None;
                    return self.fail(
                        ctx,
                        format!("robot did not finish the correction ({other:?})"),
                    );
                }
            }
        }
        let Some(p) = ctx.pose(Self::POSE) else {
            return self.fail(ctx, "no pose given");
        };
        let t = p.translation.vector;
        let shot = match self.cam.snapshot() {
            Ok(s) => s,
            Err(e) => return self.fail(ctx, e),
        };
        let crop = Square {
            x0: ctx.int(Self::CROP_X).unwrap_or(60) as f64,
            y0: ctx.int(Self::CROP_Y).unwrap_or(20) as f64,
            side: ctx.int(Self::CROP_SIZE).unwrap_or(200).max(1) as f64,
        };
        let options = match RunOptions::new() {
            Ok(o) => o,
            Err(e) => return self.fail(ctx, format!("ONNX Runtime: {e}")),
        };
        let m = match measure(
            &self.model,
            &shot,
            crop,
            ctx.f64(Self::NEAR).unwrap_or(0.15) as f32,
            &options,
        ) {
            Ok(m) => m,
            Err(e) => return self.fail(ctx, e),
        };
        let radius = ctx.f64(Self::RADIUS).unwrap_or(0.02);
        let off = (m.food.x - t.x).hypot(m.food.y - t.y);
        if off > radius {
            return self.fail(ctx, format!("ServoNet's food point is {:.1} mm from the pose (search_radius {:.1} mm): not this item", off * 1e3, radius * 1e3));
        }
        let st = match self.robot.state() {
            Ok(s) => s,
            Err(e) => return self.fail(ctx, format!("robot state unavailable: {e}")),
        };
        let (dx, dy, err) = (m.food.x - m.tip.x, m.food.y - m.tip.y, m.error_px);
        let _ = ctx.set(Self::ERROR, err);
        let _ = ctx.set(
            Self::OUT_POSE,
            pose_with_roll([st.pose.position[0], st.pose.position[1], t.z], roll_of(&p)),
        );
        let _ = ctx.set(
            Self::TINE_PX,
            OwnedValue::floats(&[m.tine_px.0, m.tine_px.1]),
        );
        let _ = ctx.set(
            Self::FOOD_PX,
            OwnedValue::floats(&[m.food_px.0, m.food_px.1]),
        );
        tracing::info!(
            iteration = self.iteration,
            error_px = err,
            dx_mm = dx * 1e3,
            dy_mm = dy * 1e3,
            "servo (ServoNet)"
        );
        let limits =
            ServoLimits::from_ports(ctx, Self::TOL, Self::MAX_IT, Self::STRICT, Self::MAX_STEP);
        let (mx, my) = match servo::decide(&mut self.iteration, err, dx, dy, &limits) {
            ServoStep::Done => return Status::Success,
            ServoStep::Failed(why) => return ctx.fail(why),
            ServoStep::Move(mx, my) => (mx, my),
        };
        let q = st.pose.position;
        let target = ForkPose {
            position: [q[0] + mx, q[1] + my, q[2]],
            roll: st.pose.roll,
            pitch: st.pose.pitch,
        };
        let guard = (limit > 0.0).then_some(limit);
        if let Err(e) =
            self.robot
                .move_to(&target, ctx.f64(Self::SPEED).unwrap_or(0.05), 1.0, guard)
        {
            return self.fail(ctx, format!("robot refused the move: {e}"));
        }
        self.moving_since = Some(now);
        Status::Running
    }

    fn halt(&mut self, _ctx: &mut Ctx) {
        self.iteration = 0;
        self.stop();
    }
}
