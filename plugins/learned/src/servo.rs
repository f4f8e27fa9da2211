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

use crate::inference::{load_model, threads_port};
use tines_feeding::servo::{self, ServoPorts, ServoStep};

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

/// ServoNet's ports: the servo nodes' shared set, then the model and its crop.
#[derive(Clone, Copy)]
pub struct ServoNetPorts {
    servo: ServoPorts,
    model: Input<String>,
    crop_x: Input<i64>,
    crop_y: Input<i64>,
    crop_size: Input<i64>,
    threads: Input<i64>,
    tine_px: Output<Vec<f64>>,
    food_px: Output<Vec<f64>>,
}

pub struct ServoNet {
    p: ServoNetPorts,
    robot: Robot,
    cam: Camera,
    model: Arc<Model>,
    iteration: i64,
    /// Engine time the current correction started, while one runs.
    moving_since: Option<f64>,
}

impl ServoNet {
    pub fn decl() -> NodeDecl {
        NodeDecl::of::<ServoNet>("ServoNet", Kind::Action, "Visual servoing with ServoNet through ONNX (wrist crop [N,3,200,200] → heatmaps [N,2,200,200]: tine midpoint, food): moves the fork in x/y until the tine midpoint is over the food; same ports, outputs and motion as Servo.")
    }

    fn stop(&mut self) {
        if self.moving_since.take().is_some() {
            if let Err(e) = self.robot.stop() {
                tracing::warn!(error = %e, "robot stop failed");
            }
        }
    }

    /// Whether the correction under way is over (`Ok(false)`: still moving).
    fn correction_done(&mut self, now: f64, t0: f64, limit: f64) -> Result<bool, NodeError> {
        let st = self.robot.state().context("robot state unavailable")?;
        match Motion::from_abi(st.motion) {
            Motion::Moving if now - t0 <= 10.0 => return Ok(false),
            Motion::Moving => fail!("correction did not finish within 10.0 s"),
            Motion::Idle if now - t0 <= 0.0 => return Ok(false),
            _ => {}
        }
        self.moving_since = None;
        match Motion::from_abi(st.motion) {
            Motion::Reached => Ok(true),
            Motion::GuardTripped => fail!(
                "force guard tripped during ServoNet: {:.1} N exceeds the {limit:.1} N limit",
                st.guard_force
            ),
            other => fail!("robot did not finish the correction ({other:?})"),
        }
    }

    fn step(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let (now, p, s) = (ctx.now(), self.p, self.p.servo);
        let limit = ctx.get(s.force_limit)?;
        if let Some(t0) = self.moving_since {
            if !self.correction_done(now, t0, limit)? {
                return Ok(Status::Running);
            }
        }
        let pose = ctx.get(s.pose)?;
        let t = pose.translation.vector;
        let shot = self.cam.snapshot()?;
        let crop = Square {
            x0: ctx.get(p.crop_x)? as f64,
            y0: ctx.get(p.crop_y)? as f64,
            side: ctx.get(p.crop_size)?.max(1) as f64,
        };
        let options = RunOptions::new().context("ONNX Runtime")?;
        let m = measure(
            &self.model,
            &shot,
            crop,
            ctx.get(s.fork_near)? as f32,
            &options,
        )?;
        let radius = ctx.get(s.search_radius)?;
        let off = (m.food.x - t.x).hypot(m.food.y - t.y);
        if off > radius {
            fail!("ServoNet's food point is {:.1} mm from the pose (search_radius {:.1} mm): not this item", off * 1e3, radius * 1e3);
        }
        let st = self.robot.state().context("robot state unavailable")?;
        let (dx, dy, err) = (m.food.x - m.tip.x, m.food.y - m.tip.y, m.error_px);
        let _ = ctx.set(s.error_px, err);
        let here = [st.pose.position[0], st.pose.position[1], t.z];
        let _ = ctx.set(s.corrected, pose_with_roll(here, roll_of(&pose)));
        let _ = ctx.set(p.tine_px, vec![m.tine_px.0, m.tine_px.1]);
        let _ = ctx.set(p.food_px, vec![m.food_px.0, m.food_px.1]);
        tracing::info!(
            iteration = self.iteration,
            error_px = err,
            dx_mm = dx * 1e3,
            dy_mm = dy * 1e3,
            "servo (ServoNet)"
        );
        let (mx, my) = match servo::decide(&mut self.iteration, err, dx, dy, &s.limits(ctx)?) {
            ServoStep::Done => return Ok(Status::Success),
            ServoStep::Failed(why) => return Err(why.into()),
            ServoStep::Move(mx, my) => (mx, my),
        };
        // The correction is a translation: the tool keeps its orientation.
        let q = st.pose.position;
        let target = ToolPose {
            position: [q[0] + mx, q[1] + my, q[2]],
            ..st.pose
        };
        let guard = (limit > 0.0).then_some(limit);
        self.robot
            .move_to(&target, ctx.get(s.speed)?, 1.0, guard)
            .context("robot refused the move")?;
        self.moving_since = Some(now);
        Ok(Status::Running)
    }
}

impl Node for ServoNet {
    type Ports = ServoNetPorts;

    fn declare(d: &mut Declare) -> ServoNetPorts {
        ServoNetPorts {
            servo: ServoPorts::declare(d),
            model: d.input::<String>("model").doc("ONNX ServoNet (image [N,3,200,200] → heatmaps [N,2,200,200]), relative to the tree file; loaded and checked when the tree loads"),
            crop_x: d.input::<i64>("crop_x").default(60).doc("wrist crop fed to the network: left, px (as Probe's)"),
            crop_y: d.input::<i64>("crop_y").default(20).doc("wrist crop: top, px"),
            crop_size: d.input::<i64>("crop_size").default(200).doc("wrist crop: side, px (resized to 200)"),
            threads: threads_port(d),
            tine_px: d.output::<Vec<f64>>("tine_px").doc("the last tine midpoint, [u, v] wrist-frame px"),
            food_px: d.output::<Vec<f64>>("food_px").doc("the last food pixel, [u, v] wrist-frame px"),
        }
    }

    fn create(init: &Init, p: ServoNetPorts) -> Result<Self, NodeError> {
        let model = load_model(init, p.model, p.threads, &[IMAGE], &[HEATMAPS])?;
        // (Not in a check-only process, which has no session: tines validate.)
        if !model.unbuilt() {
            let options = RunOptions::new().map_err(|e| e.to_string())?;
            run_servonet(&model, vec![0.0; 3 * SIDE * SIDE], &options)?;
        }
        let robot = init.service_from::<Robot>(p.servo.robot)?;
        let cam = init.service_from::<Camera>(p.servo.camera)?;
        tracing::info!(model = %model.path.display(), "ServoNet model loaded");
        Ok(ServoNet {
            p,
            robot,
            cam,
            model,
            iteration: 0,
            moving_since: None,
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
        self.iteration = 0;
        self.stop();
        Ok(())
    }
}
