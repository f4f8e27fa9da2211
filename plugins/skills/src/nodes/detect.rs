//! `Detect`: the food items in the overhead frame (see the crate docs' Detections), and
//! the detector ports it shares with `SkeweringPose`.

use tines_sdk::prelude::*;

use super::{service_name, status};
use crate::detection::DepthParams;
use crate::perception::{find_items, DetectorParams};
use crate::vision::{Detection, SegParams};

/// The detector ports shared by `Detect` and `SkeweringPose`, from port `first` on.
pub(super) struct DetectPorts;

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
    pub(super) const COUNT: u32 = 8;
}

pub(super) fn detect_ports(d: NodeDecl) -> NodeDecl {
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

/// The detector's settings from its ports, which start at port `first`.
pub(super) fn detector_params(ctx: &Ctx, first: u32) -> DetectorParams {
    let d = DepthParams::default();
    let c = SegParams::default();
    let port_f = |i: u32, dflt: f64| ctx.f64(first + i).unwrap_or(dflt);
    let min_area = ctx
        .int(first + DetectPorts::MIN_AREA)
        .map(|v| v.max(1) as usize)
        .unwrap_or(d.min_area);
    DetectorParams {
        depth: DepthParams {
            min_area,
            min_height: port_f(DetectPorts::MIN_HEIGHT, d.min_height),
            max_height: port_f(DetectPorts::MAX_HEIGHT, d.max_height),
            split_mm: port_f(DetectPorts::SPLIT, d.split_mm),
            height_weight: port_f(DetectPorts::HEIGHT_WEIGHT, d.height_weight),
            ..d
        },
        colour: SegParams {
            plate_s_max: port_f(DetectPorts::PLATE_S_MAX, c.plate_s_max as f64) as f32,
            food_s_margin: port_f(DetectPorts::FOOD_S_MARGIN, c.food_s_margin as f64) as f32,
            ..c
        },
        use_depth: ctx.bool(first + DetectPorts::USE_DEPTH).unwrap_or(true),
    }
}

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

impl Detect {
    fn step(&mut self, ctx: &mut Ctx) -> Result<Status, String> {
        let shot = self.cam.snapshot()?;
        // An error (no plate seen, bad frame) fails without writing `count`, so a tree
        // cannot mistake it for an empty plate.
        let found = find_items(&shot, &detector_params(ctx, Self::FIRST_PORT))?;
        let dets: Vec<Detection> = found.segments.iter().map(|s| s.det).collect();
        let items = OwnedValue::List(
            dets.iter()
                .map(|d| OwnedValue::floats(&d.to_vec()))
                .collect(),
        );
        let n = dets.len() as i64;
        ctx.set(Self::ITEMS, items)?;
        ctx.set(Self::COUNT, n)?;
        if let Some(d) = dets.first() {
            ctx.set(Self::FIRST, OwnedValue::floats(&d.to_vec()))?;
        }
        tracing::info!(count = n, "detected food items");
        if n == 0 {
            return Err("no food detected on the plate".into());
        }
        Ok(Status::Success)
    }
}

impl NodeImpl for Detect {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(Detect {
            cam: init.service::<Camera>(&service_name(init, 0, "overhead_camera"))?,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let r = self.step(ctx);
        status(ctx, r)
    }
}
