//! `OnFork`: after the paper's 5 s hold, is food on the fork? (the wrist camera's share of
//! near pixels in the tine region, against the empty fork's).

use tines_sdk::prelude::*;

use super::{numbers, service_name, status};
use crate::vision;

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

impl OnFork {
    fn step(&mut self, ctx: &mut Ctx) -> Result<Status, String> {
        let now = ctx.now();
        let t0 = *self.since.get_or_insert(now);
        if now - t0 < ctx.f64(Self::HOLD).unwrap_or(5.0) {
            return Ok(Status::Running);
        }
        self.since = None;
        let shot = self.cam.snapshot()?;
        let depth = shot
            .depth
            .as_deref()
            .ok_or("the wrist camera gave no depth image")?;
        let r = numbers(ctx, Self::REGION)
            .filter(|r| r.len() == 4)
            .unwrap_or(TINE_REGION.to_vec());
        let region = [
            r[0].max(0.0) as usize,
            r[1].max(0.0) as usize,
            r[2].max(0.0) as usize,
            r[3].max(0.0) as usize,
        ];
        let near = ctx.f64(Self::NEAR).unwrap_or(0.16) as f32;
        let frac = vision::near_fraction(depth, shot.w, shot.h, region, near);
        let _ = ctx.set(Self::FRACTION, frac);
        let want = ctx.f64(Self::EMPTY).unwrap_or(0.12) + ctx.f64(Self::MARGIN).unwrap_or(0.1);
        tracing::info!(
            fraction = frac,
            threshold = want,
            on_fork = frac > want,
            "food on fork?"
        );
        if frac > want {
            Ok(Status::Success)
        } else {
            Err(format!(
                "no food on the fork (near share {frac:.2} ≤ {want:.2})"
            ))
        }
    }
}

impl NodeImpl for OnFork {
    fn create(init: &Init) -> Result<Self, String> {
        Ok(OnFork {
            cam: init.service::<Camera>(&service_name(init, 0, "wrist_camera"))?,
            since: None,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let r = self.step(ctx);
        status(ctx, r)
    }

    fn halt(&mut self, _ctx: &mut Ctx) {
        self.since = None;
    }
}
