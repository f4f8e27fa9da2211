//! `Classify`: HapticVisualNet (Sundaresan et al., CoRL 2022) through ONNX Runtime.
//!
//! From the probe's post-contact image and its first 26 ms of contact force, choose the
//! skewering primitive: class 0 `vertical`, class 1 `angled`.

use std::sync::Arc;
use std::time::Instant;

use ort::session::RunOptions;
use tines_sdk::ports::Tensor;
use tines_sdk::prelude::*;

use crate::inference::{
    inline_below_port, literal, literal_string, literal_threads, threads_port, Inference, Progress,
};
use crate::model::{Dim, Expect, Model};

pub const SIDE: usize = 200;
pub const HAPTIC_LEN: usize = 26;

pub const IMAGE: Expect = Expect {
    name: "image",
    dims: &[
        Dim::N,
        Dim::Fixed(3),
        Dim::Fixed(SIDE as i64),
        Dim::Fixed(SIDE as i64),
    ],
};
pub const HAPTIC: Expect = Expect {
    name: "haptic",
    dims: &[Dim::N, Dim::Fixed(1), Dim::Fixed(HAPTIC_LEN as i64)],
};
pub const LOGITS: Expect = Expect {
    name: "logits",
    dims: &[Dim::N, Dim::Fixed(2)],
};

/// Which of the model's inputs carry data.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Inputs {
    Both,
    Haptic,
    Vision,
}

impl Inputs {
    pub fn parse(s: &str) -> Result<Inputs, String> {
        match s {
            "both" => Ok(Inputs::Both),
            "haptic" => Ok(Inputs::Haptic),
            "vision" => Ok(Inputs::Vision),
            other => Err(format!(
                "port `inputs` is `{other}`; expected `both`, `haptic` or `vision`"
            )),
        }
    }
}

/// The channel order the model was trained on; the `image` input is always RGB.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChannelOrder {
    Rgb,
    Bgr,
}

impl ChannelOrder {
    pub fn parse(s: &str) -> Result<ChannelOrder, String> {
        match s.to_ascii_lowercase().as_str() {
            "rgb" => Ok(ChannelOrder::Rgb),
            "bgr" => Ok(ChannelOrder::Bgr),
            other => Err(format!(
                "port `channel_order` is `{other}`; expected `bgr` or `rgb`"
            )),
        }
    }
}

/// An H×W×3 RGB image (u8 0-255, or f32 already in [0, 1]) → the model's 3×H×W float
/// planes in [0, 1], in `order` (BGR swaps the first and last planes). No mean/std
/// normalisation, as in the public code (ToTensor only).
pub fn image_to_chw(image: ImageData<'_>, order: ChannelOrder) -> Vec<f32> {
    let n = SIDE * SIDE;
    let mut out = vec![0.0f32; 3 * n];
    let plane = |c: usize| match order {
        ChannelOrder::Rgb => c,
        ChannelOrder::Bgr => 2 - c,
    };
    let (p0, p1, p2) = (plane(0) * n, plane(1) * n, plane(2) * n);
    match image {
        ImageData::U8(px) => {
            for (i, rgb) in px.chunks_exact(3).enumerate() {
                out[p0 + i] = rgb[0] as f32 / 255.0;
                out[p1 + i] = rgb[1] as f32 / 255.0;
                out[p2 + i] = rgb[2] as f32 / 255.0;
            }
        }
        ImageData::F32(px) => {
            for (i, rgb) in px.chunks_exact(3).enumerate() {
                out[p0 + i] = rgb[0];
                out[p1 + i] = rgb[1];
                out[p2 + i] = rgb[2];
            }
        }
    }
    out
}

/// Pixels of a `[200, 200, 3]` image.
#[derive(Clone, Copy, Debug)]
pub enum ImageData<'a> {
    U8(&'a [u8]),
    F32(&'a [f32]),
}

/// Softmax over two logits, numerically stable: `(p_vertical, p_angled)`.
pub fn softmax2(l: [f32; 2]) -> (f64, f64) {
    let (a, b) = (l[0] as f64, l[1] as f64);
    let m = a.max(b);
    let (ea, eb) = ((a - m).exp(), (b - m).exp());
    (ea / (ea + eb), eb / (ea + eb))
}

/// Checks an `image` input: a u8 or f32 tensor of shape [200, 200, 3] (a leading 1 is
/// allowed).
pub fn image_of<'a>(t: &TensorView<'a>) -> Result<ImageData<'a>, String> {
    let shape = t.shape();
    let dims: &[usize] = if shape.len() == 4 && shape[0] == 1 {
        &shape[1..]
    } else {
        shape
    };
    if dims != [SIDE, SIDE, 3] {
        return Err(format!("input `image` has shape {shape:?}; expected [200, 200, 3] (H×W×C, RGB: the probe's post-contact crop resized to 200×200)"));
    }
    if let Some(px) = t.as_u8() {
        Ok(ImageData::U8(px))
    } else if let Some(px) = t.as_f32() {
        Ok(ImageData::F32(px))
    } else {
        Err("input `image` must be a u8 (0-255) or f32 (0-1) tensor".into())
    }
}

/// Checks a `haptic` input: 26 finite f32 force magnitudes ([26], [1, 26] or [1, 1, 26]).
pub fn haptic_of(t: &TensorView<'_>) -> Result<Vec<f32>, String> {
    let shape = t.shape();
    let ok_shape =
        shape.iter().product::<usize>() == HAPTIC_LEN && shape.last() == Some(&HAPTIC_LEN);
    let Some(data) = t.as_f32().filter(|_| ok_shape) else {
        return Err(format!("input `haptic` must be an f32 tensor of shape [26] (the first 26 ms of contact force magnitudes, N); got {shape:?}"));
    };
    if data.iter().any(|v| !v.is_finite()) {
        return Err("input `haptic` holds NaN or infinite values".into());
    }
    Ok(data.to_vec())
}

/// What one inference gives.
#[derive(Clone, Copy, Debug)]
pub struct Outcome {
    pub p_vertical: f64,
    pub p_angled: f64,
    pub latency_ms: f64,
}

/// Runs the model on prepared inputs; `started` is when preprocessing began.
fn infer(
    model: &Model,
    image: Option<Vec<f32>>,
    haptic: Option<Vec<f32>>,
    options: &RunOptions,
    started: Instant,
) -> Result<Outcome, String> {
    let mut feeds = Vec::with_capacity(2);
    if model.has_input(IMAGE.name) {
        feeds.push((
            IMAGE.name,
            image.unwrap_or_else(|| vec![0.0; 3 * SIDE * SIDE]),
        ));
    }
    if model.has_input(HAPTIC.name) {
        feeds.push((HAPTIC.name, haptic.unwrap_or_else(|| vec![0.0; HAPTIC_LEN])));
    }
    let logits = model.run(feeds, LOGITS.name, options)?;
    let [a, b] = logits[..] else {
        return Err(format!(
            "model {}: `logits` held {} values for one example; expected 2",
            model.path.display(),
            logits.len()
        ));
    };
    let (p_vertical, p_angled) = softmax2([a, b]);
    Ok(Outcome {
        p_vertical,
        p_angled,
        latency_ms: started.elapsed().as_secs_f64() * 1e3,
    })
}

/// Preprocessed `(image, haptic)` inputs; `None` for one the node does not use.
type Prepared = (Option<Vec<f32>>, Option<Vec<f32>>);

#[derive(Clone, Copy)]
pub struct ClassifyPorts {
    image: OptionalInput<Tensor>,
    haptic: OptionalInput<Tensor>,
    model: Input<String>,
    inputs: Input<String>,
    channel_order: Input<String>,
    threads: Input<i64>,
    inline_below_ms: Input<f64>,
    p_vertical: Output<f64>,
    p_angled: Output<f64>,
    primitive: Output<String>,
    latency_ms: Output<f64>,
}

pub struct Classify {
    p: ClassifyPorts,
    model: Arc<Model>,
    inputs: Inputs,
    order: ChannelOrder,
    /// Inline or on a worker, as the warm-up run decided.
    run: Inference<Outcome>,
}

impl Classify {
    pub fn decl() -> NodeDecl {
        NodeDecl::of::<Classify>("Classify", Kind::Action, "HapticVisualNet: classifies the probe's post-contact image and force window into the vertical or angled skewer (ONNX model, checked when the tree loads).")
    }

    fn finish(&mut self, ctx: &mut Ctx, o: Outcome) -> Result<Status, NodeError> {
        let p = self.p;
        let primitive = if o.p_vertical >= o.p_angled {
            "vertical"
        } else {
            "angled"
        };
        tracing::debug!(
            p_vertical = o.p_vertical,
            p_angled = o.p_angled,
            primitive,
            latency_ms = o.latency_ms,
            "classified"
        );
        ctx.set(p.p_vertical, o.p_vertical)?;
        ctx.set(p.p_angled, o.p_angled)?;
        ctx.set(p.primitive, primitive.to_string())?;
        ctx.set(p.latency_ms, o.latency_ms)?;
        Ok(Status::Success)
    }

    /// Reads and converts the inputs this node uses; they are copied, so a worker can
    /// use them after the tick.
    fn read_inputs(&self, ctx: &Ctx) -> Result<Prepared, NodeError> {
        let image = if self.inputs != Inputs::Haptic {
            let t = ctx
                .get(self.p.image)?
                .context("no `image` yet (the input is unbound or its entry is empty)")?;
            Some(image_to_chw(image_of(&t)?, self.order))
        } else {
            None
        };
        let haptic = if self.inputs != Inputs::Vision {
            let t = ctx
                .get(self.p.haptic)?
                .context("no `haptic` yet (the input is unbound or its entry is empty)")?;
            Some(haptic_of(&t)?)
        } else {
            None
        };
        Ok((image, haptic))
    }
}

impl Node for Classify {
    type Ports = ClassifyPorts;

    fn declare(d: &mut Declare) -> ClassifyPorts {
        ClassifyPorts {
            image: d.input::<Tensor>("image").optional().doc("post-contact wrist-camera crop, u8 [200,200,3] H×W×C RGB (f32 in [0,1] also accepted); not read with inputs: haptic"),
            haptic: d.input::<Tensor>("haptic").optional().doc("first 26 ms of contact: f32 [26] force magnitudes in N; not read with inputs: vision"),
            model: d.input::<String>("model").doc("ONNX model file (image [N,3,200,200], haptic [N,1,26] → logits [N,2]), relative to the tree file"),
            inputs: d.input::<String>("inputs").default("both").doc("both | haptic | vision: which inputs carry data; a model input not used is fed zeros"),
            channel_order: d.input::<String>("channel_order").default("bgr").doc("channel order the model was trained on: bgr (the public code reads images with OpenCV) or rgb; the image port is always RGB"),
            threads: threads_port(d),
            inline_below_ms: inline_below_port(d),
            p_vertical: d.output::<f64>("p_vertical").doc("softmax probability of class 0, vertical skewer"),
            p_angled: d.output::<f64>("p_angled").doc("softmax probability of class 1, angled skewer"),
            primitive: d.output::<String>("primitive").doc("the more likely: \"vertical\" or \"angled\""),
            latency_ms: d.output::<f64>("latency_ms").doc("preprocessing + inference time, ms"),
        }
    }

    fn create(init: &Init, p: ClassifyPorts) -> Result<Self, NodeError> {
        let model = literal_string(init, p.model)?;
        let inputs = Inputs::parse(&literal_string(init, p.inputs)?)?;
        let order = ChannelOrder::parse(&literal_string(init, p.channel_order)?)?;
        let threads = literal_threads(init, p.threads)?;
        let path = init.resolve_path(&model);
        let (required, hint): (&[&str], &str) = match inputs {
            Inputs::Both => (&["image", "haptic"], "; `inputs: both` needs both `image` and `haptic`: set `inputs: haptic` or `inputs: vision` for a one-input model"),
            Inputs::Haptic => (&["haptic"], "; `inputs: haptic` needs the `haptic` input"),
            Inputs::Vision => (&["image"], "; `inputs: vision` needs the `image` input"),
        };
        let model = Arc::new(Model::load(
            &path,
            threads,
            &[IMAGE, HAPTIC],
            required,
            hint,
            &[LOGITS],
        )?);
        // Warm up (the first run allocates) and time a second run to choose where
        // inference runs; both also prove the model really runs on this contract.
        // A check-only process (tines validate) has no session and runs nothing.
        let inline_below = literal(init, p.inline_below_ms)?;
        let inline = model.unbuilt() || {
            let options = RunOptions::new().map_err(|e| e.to_string())?;
            infer(&model, None, None, &options, Instant::now())?;
            let warm = infer(&model, None, None, &options, Instant::now())?;
            warm.latency_ms < inline_below
        };
        tracing::info!(model = %path.display(), inline, "Classify model loaded");
        Ok(Classify {
            p,
            model,
            inputs,
            order,
            run: Inference::new(inline),
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let progress = if self.run.busy() {
            self.run.poll()
        } else {
            let started = Instant::now();
            let (image, haptic) = self.read_inputs(ctx)?;
            let model = self.model.clone();
            self.run.start("classify", move |options| {
                infer(&model, image, haptic, options, started)
            })
        };
        match progress {
            Progress::Running => Ok(Status::Running),
            Progress::Done(r) => self.finish(ctx, r?),
        }
    }

    fn halt(&mut self, _ctx: &mut Ctx) -> Result<(), NodeError> {
        self.run.halt();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bgr_swaps_the_first_and_last_planes() {
        let mut px = vec![0u8; SIDE * SIDE * 3];
        px[..3].copy_from_slice(&[10, 20, 30]); // pixel (0, 0): R 10, G 20, B 30
        let n = SIDE * SIDE;
        let bgr = image_to_chw(ImageData::U8(&px), ChannelOrder::Bgr);
        assert_eq!(
            [bgr[0], bgr[n], bgr[2 * n]],
            [30.0 / 255.0, 20.0 / 255.0, 10.0 / 255.0]
        );
        let rgb = image_to_chw(ImageData::U8(&px), ChannelOrder::Rgb);
        assert_eq!(
            [rgb[0], rgb[n], rgb[2 * n]],
            [10.0 / 255.0, 20.0 / 255.0, 30.0 / 255.0]
        );
        assert_eq!(rgb.len(), 3 * n);
    }

    #[test]
    fn softmax_is_stable_and_sums_to_one() {
        let (a, b) = softmax2([0.0, 0.0]);
        assert_eq!((a, b), (0.5, 0.5));
        let (a, b) = softmax2([1000.0, -1000.0]);
        assert!(a == 1.0 && b == 0.0 && (a + b - 1.0).abs() < 1e-12);
        let (a, b) = softmax2([1.0, 3.0]);
        assert!((b - 1.0 / (1.0 + (-2.0f64).exp())).abs() < 1e-12 && (a + b - 1.0).abs() < 1e-12);
    }

    #[test]
    fn port_words_parse() {
        assert_eq!(Inputs::parse("vision"), Ok(Inputs::Vision));
        assert!(Inputs::parse("both ").is_err());
        assert_eq!(ChannelOrder::parse("BGR"), Ok(ChannelOrder::Bgr));
    }
}
