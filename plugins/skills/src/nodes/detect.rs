//! `Detect`: the food items in the overhead frame (see the crate docs' Detections), and
//! the detector ports it shares with `SkeweringPose`.

use tines_sdk::prelude::*;

use crate::detection::DepthParams;
use crate::perception::{find_items, DetectorParams};
use crate::vision::{Detection, SegParams};

/// The detector's ports, shared by `Detect` and `SkeweringPose`; their defaults are the
/// detectors' own ([`DepthParams`], [`SegParams`]).
#[derive(Clone, Copy)]
pub struct DetectorPorts {
    min_area: Input<i64>,
    min_height: Input<f64>,
    max_height: Input<f64>,
    split_mm: Input<f64>,
    height_weight: Input<f64>,
    use_depth: Input<bool>,
    plate_s_max: Input<f64>,
    food_s_margin: Input<f64>,
}

impl DetectorPorts {
    pub fn declare(d: &mut Declare) -> Self {
        let (p, c) = (DepthParams::default(), SegParams::default());
        DetectorPorts {
            min_area: d.input::<i64>("min_area").default(p.min_area as i64).doc("smallest item, pixels"),
            min_height: d.input::<f64>("min_height").default(p.min_height).doc("food: at least this high above the plate surface, m"),
            max_height: d.input::<f64>("max_height").default(p.max_height).doc("anything higher above the plate than this (the fork) is not food, m"),
            split_mm: d.input::<f64>("split_mm").default(p.split_mm).doc("touching items stay apart when both rise this much above their meeting point (mm of edge distance + weighted mm of height)"),
            height_weight: d.input::<f64>("height_weight").default(p.height_weight).doc("weight of height against edge distance when separating touching items"),
            use_depth: d.input::<bool>("use_depth").default(true).doc("detect by height above the plate (false, or a camera without depth: the colour detector)"),
            plate_s_max: d.input::<f64>("plate_s_max").default(c.plate_s_max as f64).doc("colour detector: plate pixels have saturation at most this (and value ≥ 0.55)"),
            food_s_margin: d.input::<f64>("food_s_margin").default(c.food_s_margin as f64).doc("colour detector: food is more saturated than the plate's median by this"),
        }
    }

    /// The detector's settings as the ports give them this tick.
    pub fn params(&self, ctx: &Ctx) -> Result<DetectorParams, NodeError> {
        let (d, c) = (DepthParams::default(), SegParams::default());
        Ok(DetectorParams {
            depth: DepthParams {
                min_area: ctx.get(self.min_area)?.max(1) as usize,
                min_height: ctx.get(self.min_height)?,
                max_height: ctx.get(self.max_height)?,
                split_mm: ctx.get(self.split_mm)?,
                height_weight: ctx.get(self.height_weight)?,
                ..d
            },
            colour: SegParams {
                plate_s_max: ctx.get(self.plate_s_max)? as f32,
                food_s_margin: ctx.get(self.food_s_margin)? as f32,
                ..c
            },
            use_depth: ctx.get(self.use_depth)?,
        })
    }
}

#[derive(Clone, Copy)]
pub struct DetectPorts {
    camera: Input<String>,
    detector: DetectorPorts,
    items: Output<Vec<Vec<f64>>>,
    count: Output<i64>,
    first: Output<Vec<f64>>,
}

pub struct Detect {
    p: DetectPorts,
    cam: Camera,
}

pub fn decl() -> NodeDecl {
    NodeDecl::of::<Detect>("Detect", Kind::Action, "Food detection in the overhead RGB-D frame by height above the plate, touching items separated; FAILURE (count 0) when the plate is seen empty, or with the reason when no plate is seen.")
}

impl Node for Detect {
    type Ports = DetectPorts;

    fn declare(d: &mut Declare) -> DetectPorts {
        DetectPorts {
            camera: d
                .input::<String>("camera")
                .default("overhead_camera")
                .doc("overhead camera service"),
            detector: DetectorPorts::declare(d),
            items: d
                .output::<Vec<Vec<f64>>>("items")
                .doc("one [u_min, v_min, u_max, v_max, score, cx, cy] per item, largest first"),
            count: d
                .output::<i64>("count")
                .doc("number of items (0: the plate is empty)"),
            first: d
                .output::<Vec<f64>>("first")
                .doc("the first (largest) item, [u_min, v_min, u_max, v_max, score, cx, cy]"),
        }
    }

    fn create(init: &Init, p: DetectPorts) -> Result<Self, NodeError> {
        Ok(Detect {
            cam: init.service_from::<Camera>(p.camera)?,
            p,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let p = self.p;
        let shot = self.cam.snapshot()?;
        // An error (no plate seen, bad frame) fails without writing `count`, so a tree
        // cannot mistake it for an empty plate.
        let found = find_items(&shot, &p.detector.params(ctx)?)?;
        let dets: Vec<Detection> = found.segments.iter().map(|s| s.det).collect();
        ctx.set(
            p.items,
            dets.iter().map(Detection::to_vec).collect::<Vec<_>>(),
        )?;
        ctx.set(p.count, dets.len() as i64)?;
        if let Some(d) = dets.first() {
            ctx.set(p.first, d.to_vec())?;
        }
        tracing::info!(count = dets.len(), "detected food items");
        if dets.is_empty() {
            fail!("no food detected on the plate");
        }
        Ok(Status::Success)
    }
}
