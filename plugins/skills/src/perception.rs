//! Perception nodes: Detect, SkeweringPose, SpanetChoose, OnFork.

use tines_sdk::prelude::*;
use tines_sdk::value::ValueRef;

use crate::motion::{pose_with_roll, wrap_half_turn};
use crate::vision::{self, Detection, Geometry, Rgb, SegParams};

/// A frame copied out of the camera (the SDK's [`Snapshot`](tines_sdk::services::Snapshot)),
/// with the views the classical vision code works on.
pub use tines_sdk::services::Snapshot as Shot;

pub trait ShotViews {
    fn img(&self) -> Rgb<'_>;
    fn geo(&self) -> Option<Geometry<'_>>;
}

impl ShotViews for Shot {
    fn img(&self) -> Rgb<'_> {
        Rgb {
            w: self.w,
            h: self.h,
            data: &self.rgb,
        }
    }

    fn geo(&self) -> Option<Geometry<'_>> {
        self.depth.as_deref().map(|d| Geometry {
            depth: d,
            k: self.k,
            cam_to_robot: self.cam_to_robot,
        })
    }
}

/// The service-name port `i`, or `default`.
pub fn service_name(init: &Init, i: u32, default: &str) -> String {
    init.literal_str(i).unwrap_or_else(|| default.to_string())
}

/// A list of numbers from port `i`.
pub fn numbers(ctx: &Ctx, i: u32) -> Option<Vec<f64>> {
    let v = ctx.input(i)?;
    match v {
        ValueRef::List(_) => Some(v.list_items().iter().filter_map(|x| x.as_f64()).collect()),
        _ => None,
    }
}

fn seg_params(ctx: &Ctx, first: u32) -> SegParams {
    let d = SegParams::default();
    SegParams {
        min_area: ctx
            .int(first)
            .map(|v| v.max(1) as usize)
            .unwrap_or(d.min_area),
        plate_s_max: ctx
            .f64(first + 1)
            .map(|v| v as f32)
            .unwrap_or(d.plate_s_max),
        food_s_margin: ctx
            .f64(first + 2)
            .map(|v| v as f32)
            .unwrap_or(d.food_s_margin),
        min_height: ctx.f64(first + 3).unwrap_or(d.min_height),
        max_height: ctx.f64(first + 4).unwrap_or(d.max_height),
        ..d
    }
}

fn seg_ports(d: NodeDecl) -> NodeDecl {
    let p = SegParams::default();
    d.port(
        PortDecl::input("min_area", Type::Int, "smallest item, pixels").default(p.min_area as i64),
    )
    .port(
        PortDecl::input(
            "plate_s_max",
            Type::Float,
            "plate pixels: saturation at most this (with value ≥ 0.55)",
        )
        .default(p.plate_s_max as f64),
    )
    .port(
        PortDecl::input(
            "food_s_margin",
            Type::Float,
            "food by colour: saturation above the plate's median plus this",
        )
        .default(p.food_s_margin as f64),
    )
    .port(
        PortDecl::input(
            "min_height",
            Type::Float,
            "food by depth: at least this high above the plate surface, m",
        )
        .default(p.min_height),
    )
    .port(
        PortDecl::input(
            "max_height",
            Type::Float,
            "anything higher above the plate than this (the fork) is not food, m",
        )
        .default(p.max_height),
    )
    .port(
        PortDecl::input(
            "use_depth",
            Type::Bool,
            "use the depth image (plate height, white foods, ignoring the fork)",
        )
        .default(true),
    )
}

fn segment(shot: &Shot, ctx: &Ctx, first: u32) -> Result<vision::Scene, String> {
    let use_depth = ctx.bool(first + 5).unwrap_or(true);
    let geo = if use_depth { shot.geo() } else { None };
    vision::segment(&shot.img(), geo.as_ref(), &seg_params(ctx, first))
}

// ---- Detect ------------------------------------------------------------------------------

pub struct Detect {
    cam: Camera,
}

impl Detect {
    const ITEMS: u32 = 7;
    const COUNT: u32 = 8;
    const FIRST: u32 = 9;
}

pub fn detect_decl() -> NodeDecl {
    let d = NodeDecl::new::<Detect>(
        "Detect",
        Kind::Action,
        "Classical food detection in the overhead RGB-D frame; FAILURE when the plate is empty.",
    )
    .port(
        PortDecl::input("camera", Type::String, "overhead camera service")
            .default_str("overhead_camera"),
    );
    seg_ports(d)
        .port(PortDecl::output(
            "items",
            Type::List,
            "one [u_min, v_min, u_max, v_max, score, cx, cy] per item, largest first",
        ))
        .port(PortDecl::output("count", Type::Int, "number of items"))
        .port(PortDecl::output(
            "first",
            Type::List,
            "the first (largest) item, [u_min, v_min, u_max, v_max, score, cx, cy]",
        ))
}

impl NodeImpl for Detect {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(Detect {
            cam: init.service::<Camera>(&service_name(init, 0, "overhead_camera"))?,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let shot = match self.cam.snapshot() {
            Ok(s) => s,
            Err(e) => return ctx.fail(e),
        };
        let scene = match segment(&shot, ctx, 1) {
            Ok(s) => s,
            Err(e) => return ctx.fail(e),
        };
        let min_area = seg_params(ctx, 1).min_area;
        let dets = vision::detect(&scene, min_area);
        let items = OwnedValue::List(
            dets.iter()
                .map(|d| OwnedValue::floats(&d.to_vec()))
                .collect(),
        );
        let n = dets.len() as i64;
        if let Err(e) = ctx
            .set(Self::ITEMS, items)
            .and_then(|_| ctx.set(Self::COUNT, n))
        {
            return ctx.fail(e);
        }
        if let Some(d) = dets.first() {
            if let Err(e) = ctx.set(Self::FIRST, OwnedValue::floats(&d.to_vec())) {
                return ctx.fail(e);
            }
        }
        tracing::info!(count = n, "detected food items");
        if n == 0 {
            return ctx.fail("no food detected on the plate");
        }
        Status::Success
    }
}

// ---- SkeweringPose -----------------------------------------------------------------------

pub struct SkeweringPose {
    cam: Camera,
}

impl SkeweringPose {
    const ITEM: u32 = 1;
    const POSE: u32 = 8;
    const ROLL: u32 = 9;
    const POINT: u32 = 10;
    const PLATE_Z: u32 = 11;
}

pub fn skewering_pose_decl() -> NodeDecl {
    let d = NodeDecl::new::<SkeweringPose>(
        "SkeweringPose",
        Kind::Action,
        "Skewering point and fork roll of one detected item: mask centroid, major axis from image moments, deprojected with overhead depth.",
    )
    .port(PortDecl::input("camera", Type::String, "overhead RGB-D camera service").default_str("overhead_camera"))
    .port(PortDecl::input("item", Type::List, "one detection [u_min, v_min, u_max, v_max, score, cx, cy]"));
    seg_ports(d)
        .port(PortDecl::output(
            "pose",
            Type::Pose,
            "skewering point (x̂, ŷ, ẑ = item top) in the robot frame; orientation = roll γ̂ about z",
        ))
        .port(PortDecl::output(
            "roll",
            Type::Float,
            "fork roll γ̂, rad: the tine row along the item's major axis",
        ))
        .port(PortDecl::output(
            "point",
            Type::List,
            "[x, y, z] of the skewering point",
        ))
        .port(PortDecl::output(
            "plate_z",
            Type::Float,
            "plate surface height, m",
        ))
}

impl NodeImpl for SkeweringPose {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(SkeweringPose {
            cam: init.service::<Camera>(&service_name(init, 0, "overhead_camera"))?,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let Some(item) = numbers(ctx, Self::ITEM) else {
            return ctx.fail("no item given");
        };
        let det = match Detection::from_slice(&item) {
            Ok(d) => d,
            Err(e) => return ctx.fail(e),
        };
        let shot = match self.cam.snapshot() {
            Ok(s) => s,
            Err(e) => return ctx.fail(e),
        };
        let Some(geo) = shot.geo() else {
            return ctx.fail("the overhead camera gave no depth image");
        };
        let scene = match segment(&shot, ctx, 2) {
            Ok(s) => s,
            Err(e) => return ctx.fail(e),
        };
        let px = vision::item_pixels(&scene, &det);
        let Some(m) = vision::moments(&px, shot.w) else {
            return ctx.fail("no food pixels inside the item's box (the item moved or went)");
        };
        let Some(key) = vision::nearest_pixel(&px, shot.w, m.cu, m.cv) else {
            return ctx.fail("empty item mask");
        };
        let mask = &scene.food;
        let Some(z) = vision::depth_around(geo.depth, shot.w, shot.h, key as usize, 2, Some(mask))
        else {
            return ctx.fail("no valid depth at the skewering point");
        };
        let (ku, kv) = (
            (key as usize % shot.w) as f64 + 0.5,
            (key as usize / shot.w) as f64 + 0.5,
        );
        let Some(p) = tines_sdk::geometry::deproject(&geo.k, &geo.cam_to_robot, ku, kv, z) else {
            return ctx.fail("cannot deproject the skewering point");
        };
        // The major axis in the robot frame: deproject a point one step along it.
        let (du, dv) = (m.angle.cos() * 5.0, m.angle.sin() * 5.0);
        let axis = tines_sdk::geometry::deproject(&geo.k, &geo.cam_to_robot, ku + du, kv + dv, z)
            .map(|q| (q.x - p.x, q.y - p.y));
        let theta = axis.map(|(ax, ay)| ay.atan2(ax)).unwrap_or(0.0);
        // The fork's tine row is its y axis; roll γ turns it onto the major axis.
        let roll = wrap_half_turn(theta - std::f64::consts::FRAC_PI_2);
        let pose = pose_with_roll([p.x, p.y, p.z], roll);
        tracing::info!(
            x = p.x,
            y = p.y,
            z = p.z,
            roll,
            elongation = m.elongation,
            "skewering pose"
        );
        let mut r = ctx
            .set(Self::POSE, pose)
            .and_then(|_| ctx.set(Self::ROLL, roll))
            .and_then(|_| ctx.set(Self::POINT, OwnedValue::floats(&[p.x, p.y, p.z])));
        if let (Ok(()), Some(pz)) = (&r, scene.plate_z) {
            r = ctx.set(Self::PLATE_Z, pz);
        }
        match r {
            Ok(()) => Status::Success,
            Err(e) => ctx.fail(e),
        }
    }
}

// ---- SpanetChoose ------------------------------------------------------------------------

pub struct SpanetChoose {
    cam: Camera,
}

impl SpanetChoose {
    const ITEM: u32 = 1;
    const TEXTURE: u32 = 2;
    const PALE: u32 = 3;
    const ELONG: u32 = 4;
    const PRIMITIVE: u32 = 5;
}

pub fn spanet_choose_decl() -> NodeDecl {
    NodeDecl::new::<SpanetChoose>(
        "SpanetChoose",
        Kind::Action,
        "Open-loop SPANet-style baseline without a network: one of 6 primitives from the item's overhead appearance (see the crate docs).",
    )
    .port(PortDecl::input("camera", Type::String, "overhead camera service").default_str("overhead_camera"))
    .port(PortDecl::input("item", Type::List, "one detection"))
    .port(PortDecl::input("texture_min", Type::Float, "brightness SD at or above this: a textured, irregular item → vertical").default(0.12))
    .port(PortDecl::input("pale_max", Type::Float, "mean saturation below this on a smooth item: soft-looking → tilted_angled").default(0.35))
    .port(PortDecl::input("elongation_min", Type::Float, "major/minor axis ratio at or above this: elongated → roll _0 (tines along the axis)").default(1.6))
    .port(PortDecl::output("primitive", Type::String, "vertical_0 | vertical_90 | tilted_vertical_0 | tilted_vertical_90 | tilted_angled_0 | tilted_angled_90"))
}

/// The baseline's rule; see the crate docs.
pub fn spanet_rule(
    a: &vision::Appearance,
    texture_min: f64,
    pale_max: f64,
    elongation_min: f64,
) -> String {
    let family = if a.texture >= texture_min {
        "vertical"
    } else if a.saturation < pale_max {
        "tilted_angled"
    } else {
        "tilted_vertical"
    };
    let roll = if a.elongation >= elongation_min {
        "0"
    } else {
        "90"
    };
    format!("{family}_{roll}")
}

impl NodeImpl for SpanetChoose {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(SpanetChoose {
            cam: init.service::<Camera>(&service_name(init, 0, "overhead_camera"))?,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let Some(item) = numbers(ctx, Self::ITEM) else {
            return ctx.fail("no item given");
        };
        let det = match Detection::from_slice(&item) {
            Ok(d) => d,
            Err(e) => return ctx.fail(e),
        };
        let shot = match self.cam.snapshot() {
            Ok(s) => s,
            Err(e) => return ctx.fail(e),
        };
        let scene = match vision::segment(&shot.img(), shot.geo().as_ref(), &SegParams::default()) {
            Ok(s) => s,
            Err(e) => return ctx.fail(e),
        };
        let px = vision::item_pixels(&scene, &det);
        let Some(a) = vision::appearance(&shot.img(), &px) else {
            return ctx.fail("no food pixels inside the item's box");
        };
        let prim = spanet_rule(
            &a,
            ctx.f64(Self::TEXTURE).unwrap_or(0.12),
            ctx.f64(Self::PALE).unwrap_or(0.35),
            ctx.f64(Self::ELONG).unwrap_or(1.6),
        );
        tracing::info!(primitive = %prim, saturation = a.saturation, texture = a.texture, elongation = a.elongation, "SPANet baseline choice");
        match ctx.set(Self::PRIMITIVE, prim) {
            Ok(()) => Status::Success,
            Err(e) => ctx.fail(e),
        }
    }
}

// ---- OnFork ------------------------------------------------------------------------------

pub struct OnFork {
    cam: Camera,
    since: Option<f64>,
}

impl OnFork {
    const HOLD: u32 = 1;
    const REGION: u32 = 2;
    const NEAR: u32 = 3;
    const EMPTY: u32 = 4;
    const MARGIN: u32 = 5;
    const FRACTION: u32 = 6;
}

/// Default tine region of the wrist image (320×240 sim camera), [u0, v0, u1, v1).
pub const TINE_REGION: [f64; 4] = [130.0, 90.0, 190.0, 140.0];

pub fn on_fork_decl() -> NodeDecl {
    NodeDecl::new::<OnFork>(
        "OnFork",
        Kind::Condition,
        "After a hold (RUNNING meanwhile), SUCCESS if the wrist camera sees food on the tines: the share of near pixels in the tine region exceeds the empty fork's by a margin.",
    )
    .port(PortDecl::input("camera", Type::String, "wrist camera service").default_str("wrist_camera"))
    .port(PortDecl::input("hold", Type::Float, "seconds to hold before judging (the paper's 5 s)").default(5.0))
    .port(PortDecl::input("region", Type::List, "tine region of the wrist image, [u0, v0, u1, v1) px").default(OwnedValue::floats(&TINE_REGION)))
    .port(PortDecl::input("near", Type::Float, "pixels nearer than this to the wrist camera are on the fork, m").default(0.16))
    .port(PortDecl::input("empty_fraction", Type::Float, "share of near pixels in the region with an empty fork (the tines themselves)").default(0.12))
    .port(PortDecl::input("margin", Type::Float, "food is seen when the share exceeds empty_fraction by this").default(0.1))
    .port(PortDecl::output("fraction", Type::Float, "the measured share of near pixels"))
}

impl NodeImpl for OnFork {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(OnFork {
            cam: init.service::<Camera>(&service_name(init, 0, "wrist_camera"))?,
            since: None,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let now = ctx.now();
        let t0 = *self.since.get_or_insert(now);
        if now - t0 < ctx.f64(Self::HOLD).unwrap_or(5.0) {
            return Status::Running;
        }
        self.since = None;
        let shot = match self.cam.snapshot() {
            Ok(s) => s,
            Err(e) => return ctx.fail(e),
        };
        let Some(depth) = shot.depth.as_deref() else {
            return ctx.fail("the wrist camera gave no depth image");
        };
        let r = numbers(ctx, Self::REGION)
            .filter(|r| r.len() == 4)
            .unwrap_or(TINE_REGION.to_vec());
        let region = [
            r[0].max(0.0) as usize,
            r[1].max(0.0) as usize,
            r[2].max(0.0) as usize,
            r[3].max(0.0) as usize,
        ];
        let frac = vision::near_fraction(
            depth,
            shot.w,
            shot.h,
            region,
            ctx.f64(Self::NEAR).unwrap_or(0.16) as f32,
        );
        let _ = ctx.set(Self::FRACTION, frac);
        let want = ctx.f64(Self::EMPTY).unwrap_or(0.12) + ctx.f64(Self::MARGIN).unwrap_or(0.1);
        tracing::info!(
            fraction = frac,
            threshold = want,
            on_fork = frac > want,
            "food on fork?"
        );
        if frac > want {
            Status::Success
        } else {
            ctx.fail(format!(
                "no food on the fork (near share {frac:.2} ≤ {want:.2})"
            ))
        }
    }

    fn halt(&mut self, _ctx: &mut Ctx) {
        self.since = None;
    }
}
