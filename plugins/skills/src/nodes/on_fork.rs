//! `OnFork`: after the paper's 5 s hold, is food on the fork? (the wrist camera's share of
//! near pixels in the tine region, against the empty fork's).

use tines_sdk::prelude::*;

use crate::vision;

/// Default tine region of the wrist image (320×240 sim camera), [u0, v0, u1, v1).
pub const TINE_REGION: [f64; 4] = [130.0, 90.0, 190.0, 140.0];

#[derive(Clone, Copy)]
pub struct OnForkPorts {
    camera: Input<String>,
    hold: Input<f64>,
    region: Input<Vec<f64>>,
    near: Input<f64>,
    empty_fraction: Input<f64>,
    margin: Input<f64>,
    fraction: Output<f64>,
}

pub struct OnFork {
    p: OnForkPorts,
    cam: Camera,
    since: Option<f64>,
}

pub fn decl() -> NodeDecl {
    NodeDecl::of::<OnFork>("OnFork", Kind::Condition, "After a hold (RUNNING meanwhile), SUCCESS if the wrist camera sees food on the tines: the share of near pixels in the tine region exceeds the empty fork's by a margin.")
}

impl Node for OnFork {
    type Ports = OnForkPorts;

    fn declare(d: &mut Declare) -> OnForkPorts {
        OnForkPorts {
            camera: d
                .input::<String>("camera")
                .default("wrist_camera")
                .doc("wrist camera service"),
            hold: d
                .input::<f64>("hold")
                .default(5.0)
                .doc("seconds to hold before judging (the paper's 5 s)"),
            region: d
                .input::<Vec<f64>>("region")
                .default(TINE_REGION.to_vec())
                .doc("tine region of the wrist image, [u0, v0, u1, v1) px"),
            near: d
                .input::<f64>("near")
                .default(0.16)
                .doc("pixels nearer than this to the wrist camera are on the fork, m"),
            empty_fraction: d.input::<f64>("empty_fraction").default(0.12).doc(
                "share of near pixels in the region with an empty fork (the tines themselves)",
            ),
            margin: d
                .input::<f64>("margin")
                .default(0.1)
                .doc("food is seen when the share exceeds empty_fraction by this"),
            fraction: d
                .output::<f64>("fraction")
                .doc("the measured share of near pixels"),
        }
    }

    fn create(init: &Init, p: OnForkPorts) -> Result<Self, NodeError> {
        Ok(OnFork {
            cam: init.service_from::<Camera>(p.camera)?,
            p,
            since: None,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let (now, p) = (ctx.now(), self.p);
        let t0 = *self.since.get_or_insert(now);
        if now - t0 < ctx.get(p.hold)? {
            return Ok(Status::Running);
        }
        self.since = None;
        let shot = self.cam.snapshot()?;
        let depth = shot
            .depth
            .as_deref()
            .context("the wrist camera gave no depth image")?;
        let r = ctx.get(p.region)?;
        let &[u0, v0, u1, v1] = &r[..] else {
            fail!("`region` is {r:?}; expected [u0, v0, u1, v1] in wrist-image pixels");
        };
        let region = [u0, v0, u1, v1].map(|v| v.max(0.0) as usize);
        let near = ctx.get(p.near)? as f32;
        let frac = vision::near_fraction(depth, shot.w, shot.h, region, near);
        let _ = ctx.set(p.fraction, frac);
        let want = ctx.get(p.empty_fraction)? + ctx.get(p.margin)?;
        tracing::info!(
            fraction = frac,
            threshold = want,
            on_fork = frac > want,
            "food on fork?"
        );
        if frac > want {
            Ok(Status::Success)
        } else {
            fail!("no food on the fork (near share {frac:.2} ≤ {want:.2})")
        }
    }

    fn halt(&mut self, _ctx: &mut Ctx) -> Result<(), NodeError> {
        self.since = None;
        Ok(())
    }
}
