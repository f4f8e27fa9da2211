//! # SPANet trials: `ItemCrop`, `ExplorePrimitive`, `RecordTrial`
//!
//! SPANet (Feng et al. 2019) learns, from an image of an item taken before the fork
//! touches it, the success rate of each of its 6 primitives (`tines_feeding::
//! SPANET_PRIMITIVES`). Its training data are real skewering trials: try a primitive on an
//! item, note whether the bite was acquired. These nodes record such trials
//! (`trees/collect_spanet.yaml`):
//!
//! - `ItemCrop` cuts the item out of the overhead frame (fork parked out of view): a square
//!   centred on the detection box, side `max(box w, box h) × (1 + margin)` (at least
//!   `min_side` px), resized to `size`×`size` (144, SPANet's input) by nearest neighbour at
//!   pixel centres; what lies outside the frame is black. The same crop feeds the learned
//!   `Spanet` node at run time, so training and inference see the same pixels.
//! - `ExplorePrimitive` picks the primitive to try: uniformly, in shuffled blocks of 6 so
//!   that every primitive is tried equally often, seeded by (`explore_seed`, plate, seed).
//!   Uniform logging is what makes the held-out success of a learned choice an unbiased
//!   estimate (`tools/train/evaluate_spanet.py`).
//! - `RecordTrial` appends (crop, primitive, the trial's time window) to a dataset.
//!
//! ## Labels come from the experimenter, not from the robot
//!
//! Whether a trial succeeded is what the experimenter notes (in the paper: at least 2 tines
//! in, still on the fork 5 s after the scoop); the robot does not know it. In the sim that
//! sheet is the world's experimenter record (`--record FILE`: one JSON line per judged
//! attempt, `t_s`, `success`, ...). `tools/train/collect_spanet.sh` gives every run its
//! own record file inside the dataset, `experimenter/<run>.jsonl`, and the training tools
//! label a trial with the attempt judged inside its window (`t_start`, `t_end`]. Nothing
//! here reads ground truth.
//!
//! ## Layout
//!
//! ```text
//! DATASET/
//!   manifest.jsonl             one JSON line per complete trial (written last)
//!   train/images/00000.jpg     the item crop, size×size colour JPEG (quality 95), RGB
//!   test/images/...            the same for the held-out split
//!   experimenter/<run>.jsonl   the world's record of each run (written by the world)
//!   runs.jsonl                 one line per finished run (written by collect_spanet.sh)
//! ```
//!
//! Manifest lines: `{"index", "split", "primitive", "action" (0-5, the order of
//! SPANET_PRIMITIVES), "plate", "seed", "run", "t_start", "t_end", "bbox" [u_min, v_min,
//! u_max, v_max], "pose" [x, y, z, qx, qy, qz, qw], "size"}`. Crash safety is
//! `RecordSample`'s: files under a temporary name then renamed, the manifest line last, so
//! a trial is complete iff its line exists; numbering resumes per split.
//!
//! **Split by run**: unless `split` is given, a whole run goes to `test` with probability
//! `test_fraction` (hash of `split_seed`, plate, seed), so held-out trials come from
//! layouts and lightings that training never saw.

use std::collections::BTreeMap;
use std::fs::{self, File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tines_feeding::SPANET_PRIMITIVES;
use tines_sdk::prelude::*;

use crate::dataset::{choose_test, encode_jpeg, hash_str, mix, write_atomic, SPLITS};
use crate::perception::{numbers, service_name};
use crate::vision::Detection;

/// SPANet's input side, px.
pub const CROP_SIDE: usize = 144;

/// The source square `(x0, y0, side)` of an item crop: centred on `bbox`'s centre, side
/// `max(w, h) × (1 + margin)`, at least `min_side`.
pub fn crop_square(bbox: [f64; 4], margin: f64, min_side: f64) -> (f64, f64, f64) {
    let (w, h) = (bbox[2] - bbox[0], bbox[3] - bbox[1]);
    let side = (w.max(h) * (1.0 + margin)).max(min_side);
    let (cx, cy) = ((bbox[0] + bbox[2]) / 2.0, (bbox[1] + bbox[3]) / 2.0);
    (cx - side / 2.0, cy - side / 2.0, side)
}

/// The `out`×`out` nearest-neighbour resize of the square `(x0, y0, side)` of a row-major
/// `w`×`h` RGB image, sampled at output pixel centres; u8 `[out, out, 3]`, black outside.
pub fn crop_rgb(
    rgb: &[u8],
    w: usize,
    h: usize,
    (x0, y0, side): (f64, f64, f64),
    out: usize,
) -> Vec<u8> {
    let mut o = vec![0u8; out * out * 3];
    let s = side / out as f64;
    for row in 0..out {
        let v = (y0 + (row as f64 + 0.5) * s).floor();
        if v < 0.0 || v >= h as f64 {
            continue;
        }
        for col in 0..out {
            let u = (x0 + (col as f64 + 0.5) * s).floor();
            if u < 0.0 || u >= w as f64 {
                continue;
            }
            let src = 3 * (v as usize * w + u as usize);
            let dst = 3 * (row * out + col);
            o[dst..dst + 3].copy_from_slice(&rgb[src..src + 3]);
        }
    }
    o
}

/// A literal string port, `$VAR` read from the environment (unset or empty: none).
fn meta(init: &Init, i: u32) -> Option<String> {
    let v = init.literal_str(i)?;
    match v.strip_prefix('$') {
        Some(var) => std::env::var(var).ok().filter(|s| !s.is_empty()),
        None => Some(v),
    }
}

// ---- ItemCrop ------------------------------------------------------------------------------

pub struct ItemCrop {
    cam: Camera,
    size: usize,
    margin: f64,
    min_side: f64,
}

impl ItemCrop {
    const ITEM: u32 = 1;
    const SIZE: u32 = 2;
    const MARGIN: u32 = 3;
    const MIN_SIDE: u32 = 4;
    const IMAGE: u32 = 5;
    const TIME: u32 = 6;
}

pub fn item_crop_decl() -> NodeDecl {
    NodeDecl::new::<ItemCrop>(
        "ItemCrop",
        Kind::Action,
        "The item's pre-contact image for SPANet: a square crop of the overhead frame around the detection, resized to size×size (park the fork out of view first).",
    )
    .port(PortDecl::input("camera", Type::String, "overhead camera service").default_str("overhead_camera"))
    .port(PortDecl::input("item", Type::List, "one detection [u_min, v_min, u_max, v_max, ...]"))
    .port(PortDecl::input("size", Type::Int, "output side, px (SPANet: 144)").default(CROP_SIDE as i64))
    .port(PortDecl::input("margin", Type::Float, "crop side = max(box width, height) × (1 + margin)").default(0.2))
    .port(PortDecl::input("min_side", Type::Float, "smallest crop side in the frame, px").default(24.0))
    .port(PortDecl::output("image", Type::Tensor, "u8 [size, size, 3] RGB"))
    .port(PortDecl::output("time", Type::Float, "engine time of the frame, s (a trial's start)"))
}

impl NodeImpl for ItemCrop {
    fn create(init: &Init) -> Result<Self, String> {
        let size = init.literal_int(Self::SIZE).unwrap_or(CROP_SIDE as i64);
        if !(8..=1024).contains(&size) {
            return Err(format!("port `size` is {size}; expected 8 to 1024 px"));
        }
        let margin = init.literal_f64(Self::MARGIN).unwrap_or(0.2);
        if !(0.0..=4.0).contains(&margin) {
            return Err(format!("port `margin` is {margin}; expected 0 to 4"));
        }
        let min_side = init.literal_f64(Self::MIN_SIDE).unwrap_or(24.0);
        if !(1.0..=4096.0).contains(&min_side) {
            return Err(format!(
                "port `min_side` is {min_side}; expected 1 to 4096 px"
            ));
        }
        Ok(ItemCrop {
            cam: init.service::<Camera>(&service_name(init, 0, "overhead_camera"))?,
            size: size as usize,
            margin,
            min_side,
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
        let b = det.bbox;
        if !b.iter().all(|v| v.is_finite()) || b[2] <= b[0] || b[3] <= b[1] {
            return ctx.fail(format!("the item's box {b:?} is empty or not finite"));
        }
        let shot = match self.cam.snapshot() {
            Ok(s) => s,
            Err(e) => return ctx.fail(e),
        };
        let sq = crop_square(b, self.margin, self.min_side);
        let px = crop_rgb(&shot.rgb, shot.w, shot.h, sq, self.size);
        let now = ctx.now();
        let r = ctx
            .set(
                Self::IMAGE,
                OwnedValue::TensorU8 {
                    shape: vec![self.size, self.size, 3],
                    data: px,
                },
            )
            .and_then(|_| ctx.set(Self::TIME, now));
        match r {
            Ok(()) => Status::Success,
            Err(e) => ctx.fail(e),
        }
    }
}

// ---- ExplorePrimitive ------------------------------------------------------------------------

/// The primitive of trial `n` (0-based) of a run keyed `key`: blocks of 6 trials, each a
/// seeded shuffle of the 6 primitives. Returns an index into SPANET_PRIMITIVES.
pub fn explore_choice(key: u64, n: u64) -> usize {
    let mut order: [usize; 6] = [0, 1, 2, 3, 4, 5];
    let mut state = mix(key ^ mix(n / 6));
    for i in (1..6).rev() {
        state = mix(state);
        let j = (state % (i as u64 + 1)) as usize;
        order.swap(i, j);
    }
    order[(n % 6) as usize]
}

pub struct ExplorePrimitive {
    key: u64,
    n: u64,
}

impl ExplorePrimitive {
    const EXPLORE_SEED: u32 = 0;
    const PLATE: u32 = 1;
    const SEED: u32 = 2;
    const PRIMITIVE: u32 = 3;
    const TRIAL: u32 = 4;
}

pub fn explore_primitive_decl() -> NodeDecl {
    NodeDecl::new::<ExplorePrimitive>(
        "ExplorePrimitive",
        Kind::Action,
        "Data collection for SPANet: the primitive to try next, uniformly in seeded shuffled blocks of the 6 (each tried equally often).",
    )
    .port(PortDecl::input("explore_seed", Type::Int, "seed of the choice").default(0i64))
    .port(PortDecl::input("plate", Type::String, "run key: plate name (or $VAR)").optional())
    .port(PortDecl::input("seed", Type::String, "run key: run seed (or $VAR)").optional())
    .port(PortDecl::output("primitive", Type::String, "vertical_0 | vertical_90 | tilted_vertical_0 | tilted_vertical_90 | tilted_angled_0 | tilted_angled_90"))
    .port(PortDecl::output("trial", Type::Int, "0-based number of this choice in the run"))
}

impl NodeImpl for ExplorePrimitive {
    fn create(init: &Init) -> Result<Self, String> {
        let s = init.literal_int(Self::EXPLORE_SEED).unwrap_or(0);
        let plate = meta(init, Self::PLATE).unwrap_or_default();
        let seed = meta(init, Self::SEED).unwrap_or_default();
        Ok(ExplorePrimitive {
            key: hash_str(hash_str(mix(s as u64), &plate), &seed),
            n: 0,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let k = explore_choice(self.key, self.n);
        let trial = self.n as i64;
        self.n += 1;
        let r = ctx
            .set(Self::PRIMITIVE, SPANET_PRIMITIVES[k])
            .and_then(|_| ctx.set(Self::TRIAL, trial));
        match r {
            Ok(()) => Status::Success,
            Err(e) => ctx.fail(e),
        }
    }
}

// ---- the trial dataset ----------------------------------------------------------------------

/// One manifest line of a trial dataset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    pub index: u64,
    pub split: String,
    /// One of SPANET_PRIMITIVES.
    pub primitive: String,
    /// Its index in SPANET_PRIMITIVES.
    pub action: u8,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plate: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<String>,
    /// Names the run's experimenter record, `experimenter/<run>.jsonl`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<String>,
    /// Engine time of the crop (the trial starts), s.
    pub t_start: f64,
    /// Engine time of the recording (the trial is over), s.
    pub t_end: f64,
    /// The detection box in overhead pixels; empty if not given.
    #[serde(default)]
    pub bbox: Vec<f64>,
    /// The skewering pose x, y, z, qx, qy, qz, qw; empty if not given.
    #[serde(default)]
    pub pose: Vec<f64>,
    /// Side of the crop, px.
    pub size: usize,
}

pub const TRIAL_MANIFEST: &str = "manifest.jsonl";

/// Path of trial `index`'s image in `split`.
pub fn trial_image_path(root: &Path, split: &str, index: u64) -> PathBuf {
    root.join(split)
        .join("images")
        .join(format!("{index:05}.jpg"))
}

/// The manifest's complete trial lines and the byte length they span (a torn last line is
/// not counted; lines that do not parse are skipped).
fn read_trials(root: &Path) -> Result<(Vec<TrialRecord>, u64), String> {
    let p = root.join(TRIAL_MANIFEST);
    let mut raw = Vec::new();
    match File::open(&p) {
        Ok(mut f) => {
            f.read_to_end(&mut raw)
                .map_err(|e| format!("{}: {e}", p.display()))?;
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(format!("{}: {e}", p.display())),
    }
    let complete = raw.iter().rposition(|&b| b == b'\n').map_or(0, |k| k + 1);
    let text = String::from_utf8_lossy(&raw[..complete]);
    let recs = text
        .lines()
        .filter_map(|l| serde_json::from_str::<TrialRecord>(l).ok())
        .collect();
    Ok((recs, complete as u64))
}

/// The complete trials of a dataset, in manifest order.
pub fn trials(root: &Path) -> Result<Vec<TrialRecord>, String> {
    if !root.join(TRIAL_MANIFEST).exists() {
        return Err(format!(
            "{}: no {TRIAL_MANIFEST}: not a trial dataset",
            root.display()
        ));
    }
    Ok(read_trials(root)?.0)
}

pub struct TrialWriter {
    root: PathBuf,
    next: BTreeMap<String, u64>,
    manifest: File,
}

impl TrialWriter {
    /// Opens (creating if needed) the trial dataset at `root` and continues its numbering.
    pub fn open(root: &Path) -> Result<TrialWriter, String> {
        for s in SPLITS {
            let d = root.join(s).join("images");
            fs::create_dir_all(&d).map_err(|e| format!("{}: {e}", d.display()))?;
            for e in fs::read_dir(&d).into_iter().flatten().flatten() {
                let n = e.file_name();
                let n = n.to_string_lossy();
                if n.starts_with('.') && n.ends_with(".tmp") {
                    let _ = fs::remove_file(e.path());
                }
            }
        }
        let ex = root.join("experimenter");
        fs::create_dir_all(&ex).map_err(|e| format!("{}: {e}", ex.display()))?;
        let (records, complete) = read_trials(root)?;
        let mp = root.join(TRIAL_MANIFEST);
        let manifest = OpenOptions::new()
            .create(true)
            .read(true)
            .write(true)
            .truncate(false)
            .open(&mp)
            .map_err(|e| format!("{}: {e}", mp.display()))?;
        if manifest.metadata().map(|m| m.len()).unwrap_or(0) != complete {
            manifest
                .set_len(complete)
                .map_err(|e| format!("{}: {e}", mp.display()))?;
        }
        let mut next: BTreeMap<String, u64> = SPLITS.iter().map(|s| (s.to_string(), 0)).collect();
        for r in &records {
            let n = next.entry(r.split.clone()).or_insert(0);
            *n = (*n).max(r.index + 1);
        }
        Ok(TrialWriter {
            root: root.to_path_buf(),
            next,
            manifest,
        })
    }

    pub fn next_index(&self, split: &str) -> u64 {
        self.next.get(split).copied().unwrap_or(0)
    }

    /// Writes one trial: the crop `rgb` (`size`×`size`×3); `rec.index`, `rec.action` and
    /// `rec.size` are set here.
    pub fn write(
        &mut self,
        mut rec: TrialRecord,
        rgb: &[u8],
        size: usize,
    ) -> Result<TrialRecord, String> {
        if !SPLITS.contains(&rec.split.as_str()) {
            return Err(format!("split `{}`; expected train or test", rec.split));
        }
        rec.action = SPANET_PRIMITIVES
            .iter()
            .position(|p| *p == rec.primitive)
            .ok_or_else(|| {
                format!(
                    "primitive `{}` is not one of SPANet's: {}",
                    rec.primitive,
                    SPANET_PRIMITIVES.join(", ")
                )
            })? as u8;
        rec.size = size;
        rec.index = self.next_index(&rec.split);
        let img = trial_image_path(&self.root, &rec.split, rec.index);
        write_atomic(&img, &encode_jpeg(rgb, size, size, 95)?)?;
        let mut line = serde_json::to_string(&rec).map_err(|e| e.to_string())?;
        line.push('\n');
        self.manifest
            .seek(std::io::SeekFrom::End(0))
            .and_then(|_| self.manifest.write_all(line.as_bytes()))
            .and_then(|_| self.manifest.flush())
            .map_err(|e| format!("{}: {e}", self.root.join(TRIAL_MANIFEST).display()))?;
        self.next.insert(rec.split.clone(), rec.index + 1);
        Ok(rec)
    }
}

// ---- RecordTrial ------------------------------------------------------------------------------

pub struct RecordTrial {
    writer: TrialWriter,
    split: String,
    plate: Option<String>,
    seed: Option<String>,
    run: Option<String>,
}

impl RecordTrial {
    const IMAGE: u32 = 0;
    const PRIMITIVE: u32 = 1;
    const SINCE: u32 = 2;
    const ITEM: u32 = 3;
    const POSE: u32 = 4;
    const DATASET: u32 = 5;
    const SPLIT: u32 = 6;
    const TEST_FRACTION: u32 = 7;
    const SPLIT_SEED: u32 = 8;
    const PLATE: u32 = 9;
    const SEED: u32 = 10;
    const RUN: u32 = 11;
    const INDEX: u32 = 12;
    const OUT_SPLIT: u32 = 13;
}

pub fn record_trial_decl() -> NodeDecl {
    NodeDecl::new::<RecordTrial>(
        "RecordTrial",
        Kind::Action,
        "Appends one SPANet trial (pre-contact item crop, primitive tried, time window) to a trial dataset; its outcome comes from the experimenter's record of the run (see the crate docs).",
    )
    .port(PortDecl::input("image", Type::Tensor, "u8 [S, S, 3] RGB item crop (ItemCrop's `image`)"))
    .port(PortDecl::input("primitive", Type::String, "the primitive tried (one of SPANet's 6)"))
    .port(PortDecl::input("since", Type::Float, "engine time the trial started (ItemCrop's `time`), s"))
    .port(PortDecl::input("item", Type::List, "manifest metadata: the detection").optional())
    .port(PortDecl::input("pose", Type::Pose, "manifest metadata: the skewering pose").optional())
    .port(PortDecl::input("dataset", Type::String, "dataset directory (literal, relative to the tree file; or $VAR)"))
    .port(PortDecl::input("split", Type::String, "train or test; unset: the whole run drawn with test_fraction").optional())
    .port(PortDecl::input("test_fraction", Type::Float, "probability that a run is held out").default(0.2))
    .port(PortDecl::input("split_seed", Type::Int, "seed of the split choice").default(0i64))
    .port(PortDecl::input("plate", Type::String, "manifest metadata: plate name (or $VAR)").optional())
    .port(PortDecl::input("seed", Type::String, "manifest metadata: run seed (or $VAR)").optional())
    .port(PortDecl::input("run", Type::String, "the run's id: its experimenter record is experimenter/<run>.jsonl (or $VAR)").optional())
    .port(PortDecl::output("index", Type::Int, "the trial's index in its split"))
    .port(PortDecl::output("split_out", Type::String, "the split it went to"))
}

impl NodeImpl for RecordTrial {
    fn create(init: &Init) -> Result<Self, String> {
        let dir = meta(init, Self::DATASET)
            .ok_or("port `dataset` must be a literal directory (or $VAR)")?;
        let root = init.resolve_path(&dir);
        let writer = TrialWriter::open(&root)?;
        let plate = meta(init, Self::PLATE);
        let seed = meta(init, Self::SEED);
        let run = meta(init, Self::RUN);
        if let Some(r) = &run {
            if r.is_empty()
                || r.starts_with('.')
                || !r
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
            {
                return Err(format!(
                    "port `run` is `{r}`; a run id is a file name: letters, digits, - _ ."
                ));
            }
        }
        let split = match meta(init, Self::SPLIT) {
            Some(s) if SPLITS.contains(&s.as_str()) => s,
            Some(s) => return Err(format!("port `split` is `{s}`; expected train or test")),
            None => {
                let f = init.literal_f64(Self::TEST_FRACTION).unwrap_or(0.2);
                if !(0.0..=1.0).contains(&f) {
                    return Err(format!("test_fraction {f} is not in [0, 1]"));
                }
                let seed_ = init.literal_int(Self::SPLIT_SEED).unwrap_or(0);
                let test = choose_test(
                    seed_,
                    plate.as_deref().unwrap_or(""),
                    seed.as_deref().unwrap_or(""),
                    0,
                    f,
                );
                (if test { "test" } else { "train" }).to_string()
            }
        };
        tracing::info!(dataset = %root.display(), split = %split, run = ?run, "recording SPANet trials");
        Ok(RecordTrial {
            writer,
            split,
            plate,
            seed,
            run,
        })
    }

    fn tick(&mut self, ctx: &mut Ctx) -> Status {
        let Some(img) = ctx.tensor(Self::IMAGE) else {
            return ctx.fail("no image");
        };
        let shape = img.shape().to_vec();
        let Some(rgb) = img.as_u8().map(|s| s.to_vec()) else {
            return ctx.fail("image is not a u8 tensor");
        };
        if shape.len() != 3 || shape[2] != 3 || shape[0] != shape[1] || shape[0] == 0 {
            return ctx.fail(format!(
                "image shape {shape:?}; expected a square [S, S, 3] crop"
            ));
        }
        let Some(primitive) = ctx.str(Self::PRIMITIVE).map(str::to_string) else {
            return ctx.fail("no primitive");
        };
        let now = ctx.now();
        let Some(since) = ctx.f64(Self::SINCE).filter(|t| t.is_finite() && *t <= now) else {
            return ctx.fail("`since` must be the engine time the trial started, not after now");
        };
        let bbox = numbers(ctx, Self::ITEM)
            .map(|v| v.into_iter().take(4).collect())
            .unwrap_or_default();
        let pose = ctx
            .pose(Self::POSE)
            .map(|p| {
                let (t, q) = (p.translation.vector, p.rotation.coords);
                vec![t.x, t.y, t.z, q[0], q[1], q[2], q[3]]
            })
            .unwrap_or_default();
        let rec = TrialRecord {
            index: 0,
            split: self.split.clone(),
            primitive,
            action: 0,
            plate: self.plate.clone(),
            seed: self.seed.clone(),
            run: self.run.clone(),
            t_start: since,
            t_end: now,
            bbox,
            pose,
            size: 0,
        };
        match self.writer.write(rec, &rgb, shape[0]) {
            Ok(r) => {
                tracing::info!(split = %r.split, index = r.index, primitive = %r.primitive, "recorded trial");
                let _ = ctx.set(Self::INDEX, r.index as i64);
                let _ = ctx.set(Self::OUT_SPLIT, r.split.as_str());
                Status::Success
            }
            Err(e) => ctx.fail(format!("recording failed: {e}")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crops_are_centred_squares_with_a_margin_and_a_floor() {
        assert_eq!(
            crop_square([10.0, 20.0, 50.0, 40.0], 0.5, 1.0),
            (0.0, 0.0, 60.0)
        );
        assert_eq!(
            crop_square([10.0, 10.0, 12.0, 12.0], 0.2, 24.0),
            (-1.0, -1.0, 24.0)
        );
    }

    #[test]
    fn crop_samples_pixel_centres_and_blacks_out_the_outside() {
        // 4×2 image, pixel (u, v) has R = 10u + v + 1.
        let (w, h) = (4, 2);
        let mut rgb = vec![0u8; w * h * 3];
        for v in 0..h {
            for u in 0..w {
                rgb[3 * (v * w + u)] = (10 * u + v + 1) as u8;
            }
        }
        let o = crop_rgb(&rgb, w, h, (2.0, 0.0, 2.0), 2);
        let reds: Vec<u8> = o.chunks(3).map(|p| p[0]).collect();
        assert_eq!(reds, vec![21, 31, 22, 32]);
        let o = crop_rgb(&rgb, w, h, (3.0, 1.0, 2.0), 2);
        let reds: Vec<u8> = o.chunks(3).map(|p| p[0]).collect();
        assert_eq!(reds, vec![32, 0, 0, 0]);
        // Upsampling repeats pixels.
        let o = crop_rgb(&rgb, w, h, (0.0, 0.0, 1.0), 3);
        assert!(o.chunks(3).all(|p| p[0] == 1));
    }

    #[test]
    fn exploration_tries_every_primitive_once_per_block() {
        for key in [0u64, 1, 0xDEAD_BEEF] {
            for block in 0..20u64 {
                let mut seen: Vec<usize> =
                    (0..6).map(|i| explore_choice(key, block * 6 + i)).collect();
                seen.sort();
                assert_eq!(seen, vec![0, 1, 2, 3, 4, 5]);
            }
        }
        // Different runs, different orders; the same run, the same order.
        let a: Vec<usize> = (0..12).map(|n| explore_choice(1, n)).collect();
        let b: Vec<usize> = (0..12).map(|n| explore_choice(2, n)).collect();
        assert_ne!(a, b);
        assert_eq!(a, (0..12).map(|n| explore_choice(1, n)).collect::<Vec<_>>());
        // The first choice of a run is spread over all 6.
        let mut first = [0usize; 6];
        for key in 0..600u64 {
            first[explore_choice(mix(key), 0)] += 1;
        }
        assert!(first.iter().all(|&c| c > 60), "{first:?}");
    }

    #[test]
    fn trial_writer_round_trips_and_resumes_after_a_torn_line() {
        let root = std::env::temp_dir().join(format!("tines-trials-{}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        let rec = |split: &str, prim: &str| TrialRecord {
            index: 99,
            split: split.into(),
            primitive: prim.into(),
            action: 9,
            plate: Some("p".into()),
            seed: Some("3".into()),
            run: Some("p-3".into()),
            t_start: 1.0,
            t_end: 2.0,
            bbox: vec![1.0, 2.0, 3.0, 4.0],
            pose: vec![],
            size: 0,
        };
        let px = vec![128u8; 16 * 16 * 3];
        {
            let mut w = TrialWriter::open(&root).unwrap();
            let a = w.write(rec("train", "tilted_angled_90"), &px, 16).unwrap();
            assert_eq!((a.index, a.action, a.size), (0, 5, 16));
            let b = w.write(rec("test", "vertical_0"), &px, 16).unwrap();
            assert_eq!((b.index, b.action), (0, 0));
            let e = w.write(rec("train", "angled"), &px, 16).unwrap_err();
            assert!(e.contains("not one of SPANet's"), "{e}");
        }
        // A killed writer's torn line and temporary file.
        let mut f = OpenOptions::new()
            .append(true)
            .open(root.join(TRIAL_MANIFEST))
            .unwrap();
        f.write_all(b"{\"index\": 1, \"split\": \"tr").unwrap();
        fs::write(root.join("train/images/.00001.jpg.tmp"), b"x").unwrap();
        let mut w = TrialWriter::open(&root).unwrap();
        assert!(!root.join("train/images/.00001.jpg.tmp").exists());
        assert_eq!((w.next_index("train"), w.next_index("test")), (1, 1));
        w.write(rec("train", "vertical_90"), &px, 16).unwrap();
        let all = trials(&root).unwrap();
        assert_eq!(all.len(), 3);
        assert_eq!(all[2].index, 1);
        assert_eq!(all[2].primitive, "vertical_90");
        let jpg = fs::read(trial_image_path(&root, "train", 1)).unwrap();
        let (back, bw, bh) = crate::dataset::decode_jpeg(&jpg).unwrap();
        assert_eq!((bw, bh), (16, 16));
        assert!(back.iter().all(|&v| (v as i32 - 128).abs() <= 3));
        let _ = fs::remove_dir_all(&root);
    }
}
