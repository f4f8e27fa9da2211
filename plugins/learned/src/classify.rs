//! `Classify`: HapticVisualNet (Sundaresan et al., CoRL 2022) through ONNX Runtime.
//!
//! From the probe's post-contact image and its first 26 ms of contact force, choose the
//! skewering primitive: class 0 `vertical`, class 1 `angled`.
//!
//! A split model (`image_model`: the image encoder, `model`: the head; tools/train/split.py
//! cuts both out of one exported network) lets the image branch run as soon as the image
//! is there. Ticked beside a `Probe` that takes its image at contact (`image_at: contact`)
//! the encoder runs while the 26 force samples arrive, and only the haptic branch and the
//! head are left after the window (trees/hapticvis_w64.yaml).

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use ort::session::RunOptions;
use tines_sdk::ports::Tensor;
use tines_sdk::prelude::*;

use crate::inference::{
    inline_below_port, literal, literal_string, literal_threads, threads_port, Inference, Progress,
};
use crate::model::{show_shape, Dim, Expect, Model};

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

/// The image features between a split model's two graphs: `features` float32 [N, F].
pub const FEATURES: Expect = Expect {
    name: "features",
    dims: &[Dim::N, Dim::Any("F")],
};

/// Softmax of one example's logits, as an [`Outcome`]; `started` is where its latency
/// counts from.
fn outcome(model: &Model, logits: Vec<f32>, started: Instant) -> Result<Outcome, String> {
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

/// Runs the whole model on prepared inputs; `started` is when preprocessing began.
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
    outcome(model, logits, started)
}

/// A split model's image encoder on one preprocessed image: its `features`.
fn encode(model: &Model, image: Vec<f32>, options: &RunOptions) -> Result<Vec<f32>, String> {
    let shape = vec![1, 3, SIDE, SIDE];
    let mut out = model.run_shaped(vec![(IMAGE.name, shape, image)], &[FEATURES.name], options)?;
    Ok(out.pop().map(|(_, d)| d).unwrap_or_default())
}

/// A split model's head on the force window and the image's features.
fn infer_head(
    model: &Model,
    haptic: Vec<f32>,
    features: Vec<f32>,
    options: &RunOptions,
    started: Instant,
) -> Result<Outcome, String> {
    let f = features.len();
    let feeds = vec![
        (HAPTIC.name, vec![1, 1, HAPTIC_LEN], haptic),
        (FEATURES.name, vec![1, f], features),
    ];
    let mut out = model.run_shaped(feeds, &[LOGITS.name], options)?;
    let logits = out.pop().map(|(_, d)| d).unwrap_or_default();
    outcome(model, logits, started)
}

/// Warms a model up (the first run allocates) and times a second run: whether its runs
/// go inside the tick. A check-only process (tines validate) has no session and runs
/// nothing.
fn warm_inline(
    model: &Model,
    inline_below_ms: f64,
    run: impl Fn(&RunOptions) -> Result<(), String>,
) -> Result<bool, String> {
    if model.unbuilt() {
        return Ok(true);
    }
    let options = RunOptions::new().map_err(|e| e.to_string())?;
    run(&options)?;
    let started = Instant::now();
    run(&options)?;
    Ok(started.elapsed().as_secs_f64() * 1e3 < inline_below_ms)
}

/// The image half of a split model (`image_model`): image → features, run as soon as the
/// image is there, while the force window may still be arriving.
struct Encoder {
    model: Arc<Model>,
    run: Inference<Vec<f32>>,
    /// This classification's features, once the encoder has run.
    features: Option<Vec<f32>>,
}

impl Encoder {
    /// Loads `path` and checks it against the head's `features` input ([N, F], F fixed).
    fn load(path: &Path, threads: usize, head: &Model) -> Result<(Encoder, usize), String> {
        let model = Model::load(path, threads, &[IMAGE], &["image"], "", &[FEATURES])?;
        let f = match head.input_shape(FEATURES.name) {
            Some(&[_, f]) if f > 0 => f,
            other => {
                return Err(format!(
                "model {}: input `features` is {}; a split model's head needs a fixed F in [N, F]",
                head.path.display(),
                other.map(show_shape).unwrap_or_default()
            ))
            }
        };
        let out = &model.output_shapes[0];
        if out[1] != f {
            return Err(format!(
                "model {}: output `features` is {}, but the head {} takes [N, {f}]: the two files are not halves of one model (tools/train/split.py writes both)",
                path.display(),
                show_shape(out),
                head.path.display()
            ));
        }
        let encoder = Encoder {
            model: Arc::new(model),
            run: Inference::new(true),
            features: None,
        };
        Ok((encoder, f as usize))
    }

    /// Starts the encoder on `image` (inline: done at once), unless it ran or runs
    /// already; then collects its features once they are in.
    fn advance(
        &mut self,
        image: impl FnOnce() -> Result<Option<Vec<f32>>, NodeError>,
    ) -> Result<(), NodeError> {
        if self.features.is_some() {
            return Ok(());
        }
        let progress = if self.run.busy() {
            self.run.poll()
        } else if let Some(image) = image()? {
            let model = self.model.clone();
            self.run
                .start("classify-image", move |o| encode(&model, image, o))
        } else {
            return Ok(());
        };
        if let Progress::Done(r) = progress {
            self.features = Some(r?);
        }
        Ok(())
    }

    /// Whether this classification's image has been taken (encoded or being encoded).
    fn has_image(&self) -> bool {
        self.features.is_some() || self.run.busy()
    }

    fn reset(&mut self) {
        self.run.halt();
        self.features = None;
    }
}

#[derive(Clone, Copy)]
pub struct ClassifyPorts {
    image: OptionalInput<Tensor>,
    haptic: OptionalInput<Tensor>,
    model: Input<String>,
    image_model: Input<String>,
    inputs: Input<String>,
    channel_order: Input<String>,
    threads: Input<i64>,
    inline_below_ms: Input<f64>,
    wait_s: Input<f64>,
    p_vertical: Output<f64>,
    p_angled: Output<f64>,
    primitive: Output<String>,
    latency_ms: Output<f64>,
}

pub struct Classify {
    p: ClassifyPorts,
    /// The whole model, or a split model's head (`image_model` set).
    model: Arc<Model>,
    /// A split model's image encoder.
    encoder: Option<Encoder>,
    inputs: Inputs,
    order: ChannelOrder,
    wait_s: f64,
    /// Inline or on a worker, as the warm-up run decided.
    run: Inference<Outcome>,
    /// Engine time of this classification's first tick, for `wait_s`.
    since: Option<f64>,
    /// When the tick that found every input began: `latency_ms` counts from there.
    ready_at: Option<Instant>,
}

impl Classify {
    pub fn decl() -> NodeDecl {
        NodeDecl::of::<Classify>("Classify", Kind::Action, "HapticVisualNet: classifies the probe's post-contact image and force window into the vertical or angled skewer (ONNX model, checked when the tree loads). With `image_model` (a split model) the image branch runs as soon as the image is there, so it can overlap the force window.")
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

    /// The image, converted (copied, so a worker can use it after the tick); `None`
    /// while its entry is empty.
    fn image(&self, ctx: &Ctx) -> Result<Option<Vec<f32>>, NodeError> {
        match ctx.get(self.p.image)? {
            Some(t) => Ok(Some(image_to_chw(image_of(&t)?, self.order))),
            None => Ok(None),
        }
    }

    /// The force window, checked and copied; `None` while its entry is empty.
    fn haptic(&self, ctx: &Ctx) -> Result<Option<Vec<f32>>, NodeError> {
        match ctx.get(self.p.haptic)? {
            Some(t) => Ok(Some(haptic_of(&t)?)),
            None => Ok(None),
        }
    }

    /// One tick of a classification: wait for the inputs (at most `wait_s`), encode the
    /// image as soon as it is there (split model), run the rest once all are in.
    fn step(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let tick_began = Instant::now();
        if self.run.busy() {
            return match self.run.poll() {
                Progress::Running => Ok(Status::Running),
                Progress::Done(r) => self.finish(ctx, r?),
            };
        }
        let now = ctx.now();
        let since = *self.since.get_or_insert(now);
        let mut image = None;
        let image_in = match self.encoder.as_mut() {
            Some(enc) => {
                let (p, order) = (self.p, self.order);
                enc.advance(|| {
                    Ok(match ctx.get(p.image)? {
                        Some(t) => Some(image_to_chw(image_of(&t)?, order)),
                        None => None,
                    })
                })?;
                enc.has_image()
            }
            None if self.inputs != Inputs::Haptic => {
                image = self.image(ctx)?;
                image.is_some()
            }
            None => true,
        };
        let haptic = match self.inputs {
            Inputs::Vision => None,
            _ => self.haptic(ctx)?,
        };
        let haptic_in = self.inputs == Inputs::Vision || haptic.is_some();
        if !(image_in && haptic_in) {
            if self.wait_s > 0.0 && now - since < self.wait_s {
                return Ok(Status::Running);
            }
            let missing = if image_in { "haptic" } else { "image" };
            if self.wait_s > 0.0 {
                fail!("no `{missing}` within wait_s = {} s (the input is unbound or its entry stayed empty)", self.wait_s);
            }
            fail!("no `{missing}` yet (the input is unbound or its entry is empty)");
        }
        let started = *self.ready_at.get_or_insert(tick_began);
        let model = self.model.clone();
        let progress = match self.encoder.as_mut() {
            Some(enc) => {
                // The window is in; the image's features may still be on their way.
                let Some(features) = enc.features.take() else {
                    return Ok(Status::Running);
                };
                let haptic = haptic.unwrap_or_default();
                self.run.start("classify", move |o| {
                    infer_head(&model, haptic, features, o, started)
                })
            }
            None => self.run.start("classify", move |o| {
                infer(&model, image, haptic, o, started)
            }),
        };
        match progress {
            Progress::Running => Ok(Status::Running),
            Progress::Done(r) => self.finish(ctx, r?),
        }
    }

    /// Forgets the classification under way (after its result, a failure or a halt).
    fn reset(&mut self) {
        self.run.halt();
        if let Some(enc) = self.encoder.as_mut() {
            enc.reset();
        }
        self.since = None;
        self.ready_at = None;
    }
}

impl Node for Classify {
    type Ports = ClassifyPorts;

    fn declare(d: &mut Declare) -> ClassifyPorts {
        ClassifyPorts {
            image: d.input::<Tensor>("image").optional().doc("post-contact wrist-camera crop, u8 [200,200,3] H×W×C RGB (f32 in [0,1] also accepted); not read with inputs: haptic"),
            haptic: d.input::<Tensor>("haptic").optional().doc("first 26 ms of contact: f32 [26] force magnitudes in N; not read with inputs: vision"),
            model: d.input::<String>("model").doc("ONNX model file (image [N,3,200,200], haptic [N,1,26] → logits [N,2]), relative to the tree file; with image_model, the split model's head (haptic [N,1,26], features [N,F] → logits [N,2])"),
            image_model: d.input::<String>("image_model").default("").doc("a split model's image encoder (image [N,3,200,200] → features [N,F]; tools/train/split.py writes both halves), relative to the tree file: it runs as soon as `image` is there, so ticked beside Probe (a Parallel, with wait_s) it overlaps the force window and only the head runs after it; needs inputs: both. Empty: `model` is the whole network"),
            inputs: d.input::<String>("inputs").default("both").doc("both | haptic | vision: which inputs carry data; a model input not used is fed zeros"),
            channel_order: d.input::<String>("channel_order").default("bgr").doc("channel order the model was trained on: bgr (the public code reads images with OpenCV) or rgb; the image port is always RGB"),
            threads: threads_port(d),
            inline_below_ms: inline_below_port(d),
            wait_s: d.input::<f64>("wait_s").default(0.0).doc("how long (engine time, s) the node waits, RUNNING, for an empty `image` or `haptic` entry before it fails; 0: an empty entry fails at once"),
            p_vertical: d.output::<f64>("p_vertical").doc("softmax probability of class 0, vertical skewer"),
            p_angled: d.output::<f64>("p_angled").doc("softmax probability of class 1, angled skewer"),
            primitive: d.output::<String>("primitive").doc("the more likely: \"vertical\" or \"angled\""),
            latency_ms: d.output::<f64>("latency_ms").doc("from the tick that found every input to the result, ms: preprocessing + inference (with image_model: the head, and whatever of the image encoder was still running)"),
        }
    }

    fn create(init: &Init, p: ClassifyPorts) -> Result<Self, NodeError> {
        let model = literal_string(init, p.model)?;
        let image_model = literal_string(init, p.image_model)?;
        let inputs = Inputs::parse(&literal_string(init, p.inputs)?)?;
        let order = ChannelOrder::parse(&literal_string(init, p.channel_order)?)?;
        let threads = literal_threads(init, p.threads)?;
        let wait_s = literal(init, p.wait_s)?;
        if !(wait_s.is_finite() && wait_s >= 0.0) {
            fail!("port `wait_s` is {wait_s}; expected 0 or more seconds");
        }
        let inline_below = literal(init, p.inline_below_ms)?;
        let path = init.resolve_path(&model);
        let split = !image_model.is_empty();
        if split && inputs != Inputs::Both {
            fail!("`image_model` (a split model) needs `inputs: both`; for a one-input model leave image_model out");
        }
        let (allowed, required, hint): (&[Expect], &[&str], &str) = match inputs {
            _ if split => (&[HAPTIC, FEATURES], &["haptic", "features"], "; with `image_model`, `model` is the split model's head (haptic, features → logits): tools/train/split.py writes it beside the image encoder"),
            Inputs::Both => (&[IMAGE, HAPTIC], &["image", "haptic"], "; `inputs: both` needs both `image` and `haptic`: set `inputs: haptic` or `inputs: vision` for a one-input model"),
            Inputs::Haptic => (&[IMAGE, HAPTIC], &["haptic"], "; `inputs: haptic` needs the `haptic` input"),
            Inputs::Vision => (&[IMAGE, HAPTIC], &["image"], "; `inputs: vision` needs the `image` input"),
        };
        let model = Arc::new(Model::load(
            &path,
            threads,
            allowed,
            required,
            hint,
            &[LOGITS],
        )?);
        // Warm-up runs (the first allocates) also prove each model runs on its contract,
        // and a second, timed, chooses where its runs go.
        let (inline, encoder) = if split {
            let image_path = init.resolve_path(&image_model);
            let (mut enc, f) = Encoder::load(&image_path, threads, &model)?;
            let enc_inline = warm_inline(&enc.model, inline_below, |o| {
                encode(&enc.model, vec![0.0; 3 * SIDE * SIDE], o).map(drop)
            })?;
            enc.run = Inference::new(enc_inline);
            let inline = warm_inline(&model, inline_below, |o| {
                infer_head(
                    &model,
                    vec![0.0; HAPTIC_LEN],
                    vec![0.0; f],
                    o,
                    Instant::now(),
                )
                .map(drop)
            })?;
            tracing::info!(model = %path.display(), image_model = %image_path.display(), inline, image_inline = enc_inline, "Classify split model loaded");
            (inline, Some(enc))
        } else {
            let inline = warm_inline(&model, inline_below, |o| {
                infer(&model, None, None, o, Instant::now()).map(drop)
            })?;
            tracing::info!(model = %path.display(), inline, "Classify model loaded");
            (inline, None)
        };
        Ok(Classify {
            p,
            model,
            encoder,
            inputs,
            order,
            wait_s,
            run: Inference::new(inline),
            since: None,
            ready_at: None,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Result<Status, NodeError> {
        let r = self.step(ctx);
        if !matches!(r, Ok(Status::Running)) {
            self.reset();
        }
        r
    }

    fn halt(&mut self, _ctx: &mut Ctx) -> Result<(), NodeError> {
        self.reset();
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
