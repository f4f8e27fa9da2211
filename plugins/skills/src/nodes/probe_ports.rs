//! The ports of `Probe` ([`super::probe`]), declared once with their defaults and docs,
//! and the probe's parameters read from them.

use tines_sdk::ports::Tensor;
use tines_sdk::prelude::*;

use super::{force_limit_port, robot_port};
use crate::probing::ProbeParams;

/// The ports of `Probe`.
#[derive(Clone, Copy)]
pub struct ProbePorts {
    pub(super) robot: Input<String>,
    pub(super) sensor: Input<String>,
    pub(super) camera: Input<String>,
    pub(super) pose: Input<Pose>,
    pub(super) approach_height: Input<f64>,
    pub(super) speed: Input<f64>,
    pub(super) approach_speed: Input<f64>,
    pub(super) press_depth: Input<f64>,
    pub(super) contact_threshold: Input<f64>,
    pub(super) samples: Input<i64>,
    pub(super) stale_after: Input<f64>,
    pub(super) tare: Input<bool>,
    pub(super) crop_x: Input<i64>,
    pub(super) crop_y: Input<i64>,
    pub(super) crop_size: Input<i64>,
    pub(super) force_limit: Input<f64>,
    pub(super) force_window: Output<Tensor>,
    pub(super) image: Output<Tensor>,
    pub(super) contact_z: Output<f64>,
    pub(super) peak_force: Output<f64>,
    pub(super) press_limit: Input<f64>,
    pub(super) image_at: Input<String>,
}

impl ProbePorts {
    pub(super) fn declare(d: &mut Declare) -> Self {
        ProbePorts {
            robot: robot_port(d),
            sensor: d.input::<String>("sensor").default("ft").doc("force/torque service"),
            camera: d.input::<String>("camera").default("wrist_camera").doc("wrist camera service"),
            pose: d.input::<Pose>("pose").doc("skewering pose: its z is the item top; x/y are where the fork is (after Servo)"),
            approach_height: d.input::<f64>("approach_height").default(0.01).doc("start this far above the item, m (APPROACH_HEIGHT)"),
            speed: d.input::<f64>("speed").default(0.2).doc("descent speed, m/s (the paper's probe covers APPROACH_HEIGHT in one 20 Hz control step: 0.2 m/s)"),
            approach_speed: d.input::<f64>("approach_speed").default(0.05).doc("speed to the start point, m/s"),
            press_depth: d.input::<f64>("press_depth").default(0.006).doc("the press goes this far below the item top (unless press_limit stops it first): about the 26 ms window's travel at 0.2 m/s plus a millimetre, so the press ends about when the window does; no contact by then is a failure, m"),
            contact_threshold: d.input::<f64>("contact_threshold").default(0.25).doc("contact: two successive force magnitudes above this, N (after tare)"),
            samples: d.input::<i64>("samples").default(26).doc("window length, samples (26 ms at 1 kHz)"),
            stale_after: d.input::<f64>("stale_after").default(0.5).doc("fail if the newest F/T sample is older than this, s"),
            tare: d.input::<bool>("tare").default(true).doc("tare the sensor at the start point"),
            crop_x: d.input::<i64>("crop_x").default(60).doc("post-contact crop of the wrist image: left, px"),
            crop_y: d.input::<i64>("crop_y").default(20).doc("post-contact crop: top, px"),
            crop_size: d.input::<i64>("crop_size").default(200).doc("post-contact crop: side, px (resized to 200)"),
            force_limit: force_limit_port(d),
            force_window: d.output::<Tensor>("force_window").doc("f32 [samples]: force magnitude from contact onset, N"),
            image: d.output::<Tensor>("image").doc("u8 [200, 200, 3] post-contact wrist crop, RGB"),
            contact_z: d.output::<f64>("contact_z").doc("tine-tip height at contact onset, m"),
            peak_force: d.output::<f64>("peak_force").doc("largest force magnitude in the window, N"),
            image_at: d.input::<String>("image_at").default("window_end").doc("when the post-contact image is taken: window_end (the paper's: once the 26 samples are in) or contact (at the window's first sample, written at once while the probe still runs, so a classifier ticked beside it can start on the image during the window)"),
            press_limit: d.input::<f64>("press_limit").default(10.0).doc("the press stops when the tared force exceeds this, N; after contact that ends the press normally (≤ force_limit)"),
        }
    }

    /// Whether the image is taken at contact onset (`image_at: contact`).
    pub(super) fn image_at_contact(&self, ctx: &Ctx) -> Result<bool, NodeError> {
        match ctx.get(self.image_at)? {
            "window_end" => Ok(false),
            "contact" => Ok(true),
            other => fail!("port `image_at` is `{other}`; expected `window_end` or `contact`"),
        }
    }

    /// What the probe does, from the ports.
    pub(super) fn params(&self, ctx: &Ctx) -> Result<ProbeParams, NodeError> {
        Ok(ProbeParams {
            approach_height: ctx.get(self.approach_height)?,
            approach_speed: ctx.get(self.approach_speed)?,
            speed: ctx.get(self.speed)?,
            press_depth: ctx.get(self.press_depth)?,
            contact_threshold: ctx.get(self.contact_threshold)?,
            samples: ctx.get(self.samples)?.max(1) as usize,
            stale_after: ctx.get(self.stale_after)?,
            tare: ctx.get(self.tare)?,
            force_limit: ctx.get(self.force_limit)?,
            press_limit: ctx.get(self.press_limit)?,
        })
    }
}
