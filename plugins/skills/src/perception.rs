//! Perception nodes: Detect, SkeweringPose, SpanetChoose, OnFork.

use tines_sdk::prelude::*;
use tines_sdk::value::ValueRef;

use crate::detection::{detect_depth, distance_transform, iou, DepthParams, Segment};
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

/// The detector ports shared by `Detect` and `SkeweringPose`, from port `first` on.
struct DetectPorts;

impl DetectPorts {
    const MIN_AREA: u32 = 0;
    const MIN_HEIGHT: u32 = 1;
    const MAX_HEIGHT: u32 = 2;
    const SPLIT: u32 = 3;
    const HEIGHT_WEIGHT: u32 = 4;
    const USE_DEPTH: u32 = 5;
    const PLATE_S_MAX: u32 = 6;
    const FOOD_S_MARGIN: u32 = 7;
    /// How many ports [`detect_ports`] declares.
    const COUNT: u32 = 8;
}

fn detect_ports(d: NodeDecl) -> NodeDecl {
    let p = DepthParams::default();
    let c = SegParams::default();
    d.port(
        PortDecl::input("min_area", Type::Int, "smallest item, pixels").default(p.min_area as i64),
    )
    .port(
        PortDecl::input(
            "min_height",
            Type::Float,
            "food: at least this high above the plate surface, m",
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
            "split_mm",
            Type::Float,
            "touching items stay apart when both rise this much above their meeting point (mm of edge distance + weighted mm of height)",
        )
        .default(p.split_mm),
    )
    .port(
        PortDecl::input(
            "height_weight",
            Type::Float,
            "weight of height against edge distance when separating touching items",
        )
        .default(p.height_weight),
    )
    .port(
        PortDecl::input(
            "use_depth",
            Type::Bool,
            "detect by height above the plate (false, or a camera without depth: the colour detector)",
        )
        .default(true),
    )
    .port(
        PortDecl::input(
            "plate_s_max",
            Type::Float,
            "colour detector: plate pixels have saturation at most this (and value ≥ 0.55)",
        )
        .default(c.plate_s_max as f64),
    )
    .port(
        PortDecl::input(
            "food_s_margin",
            Type::Float,
            "colour detector: food is more saturated than the plate's median by this",
        )
        .default(c.food_s_margin as f64),
    )
}

/// Items in an overhead frame, from whichever detector applies.
pub struct Items {
    pub segments: Vec<Segment>,
    /// Plate surface plane z = a·x + b·y + c (depth detector), or a level plate (colour).
    pub plane: Option<[f64; 3]>,
}

impl Items {
    pub fn plate_z_at(&self, x: f64, y: f64) -> Option<f64> {
        self.plane.map(|p| p[0] * x + p[1] * y + p[2])
    }
}

/// Runs the depth detector on `shot` (the colour detector when it has no depth or the
/// `use_depth` port says so), with the detector ports from `first`.
fn find_items(shot: &Shot, ctx: &Ctx, first: u32) -> Result<Items, String> {
    let d = DepthParams::default();
    let port_f = |i: u32, dflt: f64| ctx.f64(first + i).unwrap_or(dflt);
    let min_area = ctx
        .int(first + DetectPorts::MIN_AREA)
        .map(|v| v.max(1) as usize)
        .unwrap_or(d.min_area);
    let use_depth = ctx.bool(first + DetectPorts::USE_DEPTH).unwrap_or(true);
    let img = shot.img();
    match shot.geo().filter(|_| use_depth) {
        Some(geo) => {
            let p = DepthParams {
                min_area,
                min_height: port_f(DetectPorts::MIN_HEIGHT, d.min_height),
                max_height: port_f(DetectPorts::MAX_HEIGHT, d.max_height),
                split_mm: port_f(DetectPorts::SPLIT, d.split_mm),
                height_weight: port_f(DetectPorts::HEIGHT_WEIGHT, d.height_weight),
                ..d
            };
            let scene = detect_depth(&img, &geo, &p)?;
            Ok(Items {
                plane: Some(scene.plane),
                segments: scene.segments,
            })
        }
        None => {
            let c = SegParams::default();
            let p = SegParams {
                min_area,
                plate_s_max: port_f(DetectPorts::PLATE_S_MAX, c.plate_s_max as f64) as f32,
                food_s_margin: port_f(DetectPorts::FOOD_S_MARGIN, c.food_s_margin as f64) as f32,
                ..c
            };
            let scene = vision::segment(&img, None, &p)?;
            Ok(Items {
                plane: scene.plate_z.map(|z| [0.0, 0.0, z]),
                segments: colour_segments(&scene, min_area),
            })
        }
    }
}

/// The colour detector's blobs as segments (each pixel's distance to the blob's edge).
fn colour_segments(scene: &vision::Scene, min_area: usize) -> Vec<Segment> {
    let dist = distance_transform(&scene.food, scene.w, scene.h);
    vision::detect(scene, min_area)
        .into_iter()
        .map(|det| {
            let pixels = vision::item_pixels(scene, &det);
            let inner = pixels.iter().map(|&i| dist[i as usize]).collect();
            Segment { pixels, det, inner }
        })
        .collect()
}

// ---- Detect ------------------------------------------------------------------------------

pub struct Detect {
    cam: Camera,
}

impl Detect {
    const FIRST_PORT: u32 = 1;
    const ITEMS: u32 = Self::FIRST_PORT + DetectPorts::COUNT;
    const COUNT: u32 = Self::ITEMS + 1;
    const FIRST: u32 = Self::ITEMS + 2;
}

pub fn detect_decl() -> NodeDecl {
    let d = NodeDecl::new::<Detect>(
        "Detect",
        Kind::Action,
        "Food detection in the overhead RGB-D frame by height above the plate, touching items separated; FAILURE (count 0) when the plate is seen empty, or with the reason when no plate is seen.",
    )
    .port(
        PortDecl::input("camera", Type::String, "overhead camera service")
            .default_str("overhead_camera"),
    );
    detect_ports(d)
        .port(PortDecl::output(
            "items",
            Type::List,
            "one [u_min, v_min, u_max, v_max, score, cx, cy] per item, largest first",
        ))
        .port(PortDecl::output(
            "count",
            Type::Int,
            "number of items (0: the plate is empty)",
        ))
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
        // An error (no plate seen, bad frame) fails without writing `count`, so a tree
        // cannot mistake it for an empty plate.
        let found = match find_items(&shot, ctx, Self::FIRST_PORT) {
            Ok(s) => s,
            Err(e) => return ctx.fail(e),
        };
        let dets: Vec<Detection> = found.segments.iter().map(|s| s.det).collect();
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
    const FIRST_PORT: u32 = 2;
    const POSE: u32 = Self::FIRST_PORT + DetectPorts::COUNT;
    const ROLL: u32 = Self::POSE + 1;
    const POINT: u32 = Self::POSE + 2;
    const PLATE_Z: u32 = Self::POSE + 3;
    const SEARCH: u32 = Self::POSE + 4;
}

/// A detection box and a segment's box must overlap this much (IoU) to be one item, or
/// the segment's box must hold the detection's centre.
const SAME_ITEM_IOU: f64 = 0.15;

pub fn skewering_pose_decl() -> NodeDecl {
    let d = NodeDecl::new::<SkeweringPose>(
        "SkeweringPose",
        Kind::Action,
        "Skewering point and fork roll of one detected item: detects again, takes the item whose box matches, its innermost pixel nearest the centroid, the major axis from image moments, deprojected with overhead depth.",
    )
    .port(PortDecl::input("camera", Type::String, "overhead RGB-D camera service").default_str("overhead_camera"))
    .port(PortDecl::input("item", Type::List, "one detection [u_min, v_min, u_max, v_max, score, cx, cy]"));
    detect_ports(d)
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
            "plate surface height under the skewering point, m",
        ))
        .port(
            PortDecl::input(
                "search_px",
                Type::Float,
                "when no item overlaps the given box, take the item whose centroid is nearest its centre within this many pixels (0: never; for the operator's removal of an item that slid away)",
            )
            .default(0.0),
        )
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
        let found = match find_items(&shot, ctx, Self::FIRST_PORT) {
            Ok(s) => s,
            Err(e) => return ctx.fail(e),
        };
        // The item as detected now: the best box overlap, or (after a failed attempt
        // pushed, squashed or partly hid it) the item under the detection's centre.
        let best = found
            .segments
            .iter()
            .map(|s| {
                let [u0, v0, u1, v1] = s.det.bbox;
                let under = (u0..u1).contains(&det.cx) && (v0..v1).contains(&det.cy);
                (
                    s,
                    iou(&s.det.bbox, &det.bbox) + if under { SAME_ITEM_IOU } else { 0.0 },
                )
            })
            .max_by(|a, b| a.1.total_cmp(&b.1));
        let search = ctx.f64(Self::SEARCH).unwrap_or(0.0);
        let nearest = found
            .segments
            .iter()
            .map(|s| (s, (s.det.cx - det.cx).hypot(s.det.cy - det.cy)))
            .filter(|(_, d)| *d <= search)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(s, _)| s);
        let seg = match (best, nearest) {
            (Some((s, o)), _) if o >= SAME_ITEM_IOU => s,
            (_, Some(s)) => s,
            _ => {
                return ctx.fail(format!(
                    "no item where it was detected (best box overlap {:.2} < {SAME_ITEM_IOU}, none under its centre): it moved or went",
                    best.map(|b| b.1).unwrap_or(0.0)
                ))
            }
        };
        let Some(m) = vision::moments(&seg.pixels, shot.w) else {
            return ctx.fail("empty item mask");
        };
        let Some(key) = seg.skewering_pixel(shot.w) else {
            return ctx.fail("empty item mask");
        };
        let mut mask = vec![false; shot.w * shot.h];
        for &i in &seg.pixels {
            mask[i as usize] = true;
        }
        let Some(z) = vision::depth_around(geo.depth, shot.w, shot.h, key as usize, 2, Some(&mask))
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
        let plate_z = found.plate_z_at(p.x, p.y);
        tracing::info!(
            x = p.x,
            y = p.y,
            z = p.z,
            roll,
            elongation = m.elongation,
            plate_z,
            "skewering pose"
        );
        let mut r = ctx
            .set(Self::POSE, pose)
            .and_then(|_| ctx.set(Self::ROLL, roll))
            .and_then(|_| ctx.set(Self::POINT, OwnedValue::floats(&[p.x, p.y, p.z])));
        if let (Ok(()), Some(pz)) = (&r, plate_z) {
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
