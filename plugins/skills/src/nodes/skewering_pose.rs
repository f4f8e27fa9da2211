//! `SkeweringPose`: the skewering point and fork roll of one detected item (see the crate
//! docs' Skewering pose).

use tines_sdk::prelude::*;

use super::detect::{detect_ports, detector_params, DetectPorts};
use super::{item, service_name, status};
use crate::motion::pose_with_roll;
use crate::perception::{find_items, match_item, skewering, ShotViews, Skewering};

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

impl SkeweringPose {
    fn step(&mut self, ctx: &mut Ctx) -> Result<Status, String> {
        let det = item(ctx, Self::ITEM)?;
        let shot = self.cam.snapshot()?;
        let geo = shot
            .geo()
            .ok_or("the overhead camera gave no depth image")?;
        let found = find_items(&shot, &detector_params(ctx, Self::FIRST_PORT))?;
        let seg = match_item(&found, &det, ctx.f64(Self::SEARCH).unwrap_or(0.0))?;
        let Skewering {
            point: p,
            roll,
            elongation,
        } = skewering(&shot, &geo, seg)?;
        let plate_z = found.plate_z_at(p.x, p.y);
        tracing::info!(
            x = p.x,
            y = p.y,
            z = p.z,
            roll,
            elongation,
            plate_z,
            "skewering pose"
        );
        ctx.set(Self::POSE, pose_with_roll([p.x, p.y, p.z], roll))?;
        ctx.set(Self::ROLL, roll)?;
        ctx.set(Self::POINT, OwnedValue::floats(&[p.x, p.y, p.z]))?;
        if let Some(pz) = plate_z {
            ctx.set(Self::PLATE_Z, pz)?;
        }
        Ok(Status::Success)
    }
}

impl NodeImpl for SkeweringPose {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(SkeweringPose {
            cam: init.service::<Camera>(&service_name(init, 0, "overhead_camera"))?,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let r = self.step(ctx);
        status(ctx, r)
    }
}
