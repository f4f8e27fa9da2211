//! `SkeweringPose`: the skewering point and fork roll of one detected item (see the crate
//! docs' Skewering pose).

use tines_sdk::prelude::*;

use super::detect::DetectorPorts;
use super::item;
use crate::motion::pose_with_roll;
use crate::perception::{find_items, match_item, skewering, ShotViews, Skewering};

#[derive(Clone, Copy)]
pub struct SkeweringPosePorts {
    camera: Input<String>,
    item: Input<Vec<f64>>,
    detector: DetectorPorts,
    pose: Output<Pose>,
    roll: Output<f64>,
    point: Output<Vec<f64>>,
    plate_z: Output<f64>,
    search_px: Input<f64>,
}

pub struct SkeweringPose {
    p: SkeweringPosePorts,
    cam: Camera,
}

pub fn decl() -> NodeDecl {
    NodeDecl::of::<SkeweringPose>("SkeweringPose", Kind::Action, "Skewering point and fork roll of one detected item: detects again, takes the item whose box matches, its innermost pixel nearest the centroid, the major axis from image moments, deprojected with overhead depth.")
}

impl Node for SkeweringPose {
    type Ports = SkeweringPosePorts;

    fn declare(d: &mut Declare) -> SkeweringPosePorts {
        SkeweringPosePorts {
            camera: d.input::<String>("camera").default("overhead_camera").doc("overhead RGB-D camera service"),
            item: d.input::<Vec<f64>>("item").doc("one detection [u_min, v_min, u_max, v_max, score, cx, cy]"),
            detector: DetectorPorts::declare(d),
            pose: d.output::<Pose>("pose").doc("skewering point (x̂, ŷ, ẑ = item top) in the robot frame; orientation = roll γ̂ about z"),
            roll: d.output::<f64>("roll").doc("fork roll γ̂, rad: the tine row along the item's major axis"),
            point: d.output::<Vec<f64>>("point").doc("[x, y, z] of the skewering point"),
            plate_z: d.output::<f64>("plate_z").doc("plate surface height under the skewering point, m"),
            search_px: d.input::<f64>("search_px").default(0.0).doc("when no item overlaps the given box, take the item whose centroid is nearest its centre within this many pixels (0: never; for the operator's removal of an item that slid away)"),
        }
    }

    fn create(init: &Init, p: SkeweringPosePorts) -> Result<Self, NodeError> {
        Ok(SkeweringPose {
            cam: init.service_from::<Camera>(p.camera)?,
            p,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let p = self.p;
        let det = item(ctx, p.item)?;
        let shot = self.cam.snapshot()?;
        let geo = shot
            .geo()
            .context("the overhead camera gave no depth image")?;
        let found = find_items(&shot, &p.detector.params(ctx)?)?;
        let seg = match_item(&found, &det, ctx.get(p.search_px)?)?;
        let Skewering {
            point: q,
            roll,
            elongation,
        } = skewering(&shot, &geo, seg)?;
        let plate_z = found.plate_z_at(q.x, q.y);
        tracing::info!(
            x = q.x,
            y = q.y,
            z = q.z,
            roll,
            elongation,
            plate_z,
            "skewering pose"
        );
        ctx.set(p.pose, pose_with_roll([q.x, q.y, q.z], roll))?;
        ctx.set(p.roll, roll)?;
        ctx.set(p.point, vec![q.x, q.y, q.z])?;
        if let Some(z) = plate_z {
            ctx.set(p.plate_z, z)?;
        }
        Ok(Status::Success)
    }
}
