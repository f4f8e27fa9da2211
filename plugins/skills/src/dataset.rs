//! # Recording datasets: the `RecordSample` node
//!
//! Writes the layout of HapticVisualNet's public code, so that its training scripts (and
//! `tools/train`) read a tines dataset unchanged:
//!
//! ```text
//! DATASET/
//!   manifest.jsonl               one JSON line per complete record (written last)
//!   train/images/00000.jpg       post-contact wrist crop, 200×200, colour JPEG (quality 95)
//!   train/force/00000.npy        float32 [26]: force magnitude from contact onset, N
//!   train/labels/00000.npy       int64 [1]: the class, 1-based (1 vertical, 2 angled)
//!   test/...                     the same for the held-out split
//! ```
//!
//! - **Images** are encoded from the `image` port's RGB pixels as an ordinary colour JPEG,
//!   so any viewer shows them right. The public code reads them with OpenCV, which gives
//!   BGR planes in memory; `tools/train/dataset.py` reads with Pillow (RGB) and reverses
//!   the channels, giving the same BGR planes. The `Classify` node's default
//!   `channel_order: bgr` feeds the model BGR planes too, so training and inference agree.
//! - **Force windows** are `.npy` version 1.0 files (`<f4`, C order), written here by hand:
//!   the 10-byte preamble, the header dictionary padded with spaces to a multiple of 64
//!   bytes and ended by `\n`, then the little-endian data.
//! - **Labels** are saved 1-based, as the public code saves them (its loader subtracts 1):
//!   `1` = vertical skewer (class 0), `2` = angled skewer (class 1). int64, shape `(1,)`.
//! - **Manifest** lines: `{"index", "split", "label", "class", "plate", "seed", "pose"
//!   [x,y,z,qx,qy,qz,qw], "point" [x,y,z], "peak_force", "time", "food"}`; `plate`, `seed`
//!   and `food` appear only when given. The robot never knows the food (the Annotator gives
//!   only a label), so `food` is recorded only if a tree passes it, e.g. from a human
//!   operator's console; the sim's trees do not.
//!
//! ## Crash safety
//!
//! Each file of a record is written under a temporary name (`.NAME.tmp`) and renamed into
//! place; the manifest line is appended and flushed after all three files, so **a record is
//! complete iff its manifest line exists**. On open, the writer reads the manifest, drops
//! a torn last line (no `\n`), takes per split the index after the last complete record,
//! and deletes leftover temporary files; files of a killed record that never reached the
//! manifest are simply overwritten by the next record with their index. The reader lists
//! only records in the manifest. One writer per dataset at a time (run collections one
//! after another).
//!
//! ## Splits
//!
//! `split: train|test` forces the split. Otherwise each record goes to `test` with
//! probability `test_fraction` (default 0.2, the public code's 80/20), chosen by a hash of
//! (`split_seed`, `plate`, `seed`, the record's number in this run): deterministic for a
//! given run, independent between runs.
//!
//! ## Metadata from the environment
//!
//! Trees cannot read the config's flags, so a string port whose literal starts with `$`
//! (`plate: $TINES_PLATE`) is read from that environment variable when the node is
//! created (unset: the port counts as not given).

use std::collections::BTreeMap;
use std::fs::{self, File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tines_feeding::Annotator;
use tines_sdk::prelude::*;

pub const SPLITS: [&str; 2] = ["train", "test"];
pub const CLASSES: [&str; 2] = ["vertical", "angled"];
pub const MANIFEST: &str = "manifest.jsonl";

/// One manifest line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    pub index: u64,
    pub split: String,
    /// "vertical" or "angled".
    pub label: String,
    /// 0 vertical, 1 angled (the label file holds `class + 1`).
    pub class: u8,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plate: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<String>,
    /// Where the probe touched: x, y, z, qx, qy, qz, qw (robot frame, m).
    #[serde(default)]
    pub pose: Vec<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_force: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub food: Option<String>,
}

/// What one record holds besides its manifest metadata.
pub struct Sample<'a> {
    /// u8 RGB, row-major `[height, width, 3]`.
    pub rgb: &'a [u8],
    pub width: usize,
    pub height: usize,
    /// Force magnitudes, N.
    pub force: &'a [f32],
}

pub fn class_of(label: &str) -> Option<u8> {
    CLASSES.iter().position(|c| *c == label).map(|k| k as u8)
}

fn file_name(index: u64, ext: &str) -> String {
    format!("{index:05}.{ext}")
}

/// Paths of record `index` in `split`: (image, force, label).
pub fn record_paths(root: &Path, split: &str, index: u64) -> (PathBuf, PathBuf, PathBuf) {
    let s = root.join(split);
    (
        s.join("images").join(file_name(index, "jpg")),
        s.join("force").join(file_name(index, "npy")),
        s.join("labels").join(file_name(index, "npy")),
    )
}

// ---- .npy ----------------------------------------------------------------------------------

/// A complete `.npy` v1.0 file: `descr` (e.g. `<f4`), C order, `shape`, little-endian `data`.
pub fn npy_bytes(descr: &str, shape: &[usize], data: &[u8]) -> Vec<u8> {
    let shape_txt = match shape.len() {
        0 => "()".to_string(),
        1 => format!("({},)", shape[0]),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut header =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_txt}, }}");
    // 6 magic + 2 version + 2 length + header + '\n' ≡ 0 (mod 64).
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(data);
    out
}

pub fn npy_f32(shape: &[usize], data: &[f32]) -> Vec<u8> {
    let raw: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
    npy_bytes("<f4", shape, &raw)
}

pub fn npy_i64(shape: &[usize], data: &[i64]) -> Vec<u8> {
    let raw: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
    npy_bytes("<i8", shape, &raw)
}

/// A parsed `.npy` (versions 1 and 2, C order, little-endian only).
#[derive(Debug, Clone, PartialEq)]
pub struct Npy {
    pub descr: String,
    pub shape: Vec<usize>,
    pub data: Vec<u8>,
}

impl Npy {
    pub fn parse(b: &[u8]) -> Result<Npy, String> {
        if b.len() < 10 || &b[..6] != b"\x93NUMPY" {
            return Err("not a .npy file (bad magic)".into());
        }
        let (hlen, start) = match b[6] {
            1 => (u16::from_le_bytes([b[8], b[9]]) as usize, 10),
            2 | 3 if b.len() >= 12 => (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize, 12),
            v => return Err(format!(".npy version {v} not supported")),
        };
        let header =
            std::str::from_utf8(b.get(start..start + hlen).ok_or("truncated .npy header")?)
                .map_err(|_| "header is not text")?;
        let field = |key: &str| -> Result<&str, String> {
            let at = header
                .find(&format!("'{key}'"))
                .ok_or(format!("header lacks '{key}'"))?;
            let rest = header[at + key.len() + 2..]
                .trim_start()
                .strip_prefix(':')
                .ok_or("bad header")?
                .trim_start();
            Ok(rest)
        };
        let descr_rest = field("descr")?;
        let descr = descr_rest
            .strip_prefix('\'')
            .and_then(|r| r.split('\'').next())
            .ok_or("bad descr")?
            .to_string();
        if field("fortran_order")?.starts_with("True") {
            return Err("Fortran order not supported".into());
        }
        let shape_rest = field("shape")?;
        let inner = shape_rest
            .strip_prefix('(')
            .and_then(|r| r.split(')').next())
            .ok_or("bad shape")?;
        let shape = inner
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| {
                s.parse::<usize>()
                    .map_err(|_| format!("bad shape entry `{s}`"))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let data = b[start + hlen..].to_vec();
        let itemsize: usize = descr
            .get(2..)
            .and_then(|s| s.parse().ok())
            .ok_or(format!("unsupported dtype {descr}"))?;
        let want = shape.iter().product::<usize>() * itemsize;
        if data.len() != want {
            return Err(format!(
                "data is {} bytes; shape {shape:?} of {descr} needs {want}",
                data.len()
            ));
        }
        Ok(Npy { descr, shape, data })
    }

    pub fn read(path: &Path) -> Result<Npy, String> {
        let b = fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Npy::parse(&b).map_err(|e| format!("{}: {e}", path.display()))
    }

    pub fn to_f32(&self) -> Result<Vec<f32>, String> {
        match self.descr.as_str() {
            "<f4" => Ok(self
                .data
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect()),
            "<f8" => Ok(self
                .data
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap()) as f32)
                .collect()),
            d => Err(format!("dtype {d} is not float")),
        }
    }

    pub fn to_i64(&self) -> Result<Vec<i64>, String> {
        match self.descr.as_str() {
            "<i8" => Ok(self
                .data
                .chunks_exact(8)
                .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
                .collect()),
            "<i4" => Ok(self
                .data
                .chunks_exact(4)
                .map(|c| i32::from_le_bytes(c.try_into().unwrap()) as i64)
                .collect()),
            d => Err(format!("dtype {d} is not integer")),
        }
    }
}

// ---- JPEG ----------------------------------------------------------------------------------

pub fn encode_jpeg(
    rgb: &[u8],
    width: usize,
    height: usize,
    quality: u8,
) -> Result<Vec<u8>, String> {
    if rgb.len() != width * height * 3 {
        return Err(format!(
            "image is {} bytes, not {width}×{height}×3",
            rgb.len()
        ));
    }
    let mut out = Vec::new();
    jpeg_encoder::Encoder::new(&mut out, quality)
        .encode(
            rgb,
            width as u16,
            height as u16,
            jpeg_encoder::ColorType::Rgb,
        )
        .map_err(|e| format!("JPEG encoding: {e}"))?;
    Ok(out)
}

/// Decodes a JPEG to RGB: (pixels, width, height).
pub fn decode_jpeg(bytes: &[u8]) -> Result<(Vec<u8>, usize, usize), String> {
    let mut d = jpeg_decoder::Decoder::new(bytes);
    let px = d.decode().map_err(|e| format!("JPEG decoding: {e}"))?;
    let info = d.info().ok_or("JPEG without header")?;
    let (w, h) = (info.width as usize, info.height as usize);
    match info.pixel_format {
        jpeg_decoder::PixelFormat::RGB24 => Ok((px, w, h)),
        jpeg_decoder::PixelFormat::L8 => Ok((px.iter().flat_map(|&v| [v, v, v]).collect(), w, h)),
        f => Err(format!("JPEG pixel format {f:?} not supported")),
    }
}

// ---- writer ----------------------------------------------------------------------------------

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or("bad file name")?;
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    let io = |e: std::io::Error| format!("{}: {e}", tmp.display());
    let mut f = File::create(&tmp).map_err(io)?;
    f.write_all(bytes).map_err(io)?;
    f.flush().map_err(io)?;
    drop(f);
    fs::rename(&tmp, path).map_err(|e| format!("{} → {}: {e}", tmp.display(), path.display()))
}

/// Reads the manifest's complete lines; returns them and the byte length they span (a
/// torn last line, without `\n`, is not counted). Lines that do not parse are skipped.
fn read_manifest(root: &Path) -> Result<(Vec<Record>, u64), String> {
    let p = root.join(MANIFEST);
    let mut text = String::new();
    match File::open(&p) {
        Ok(mut f) => {
            let mut raw = Vec::new();
            f.read_to_end(&mut raw)
                .map_err(|e| format!("{}: {e}", p.display()))?;
            text = String::from_utf8_lossy(&raw).into_owned();
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(format!("{}: {e}", p.display())),
    }
    let complete = text.rfind('\n').map(|k| k + 1).unwrap_or(0);
    let records = text[..complete]
        .lines()
        .filter(|l| !l.trim().is_empty())
        .filter_map(|l| serde_json::from_str::<Record>(l).ok())
        .collect();
    Ok((records, complete as u64))
}

pub struct DatasetWriter {
    root: PathBuf,
    next: BTreeMap<String, u64>,
    manifest: File,
    written: u64,
}

impl DatasetWriter {
    /// Opens (creating if needed) the dataset at `root` and continues its numbering.
    pub fn open(root: &Path) -> Result<DatasetWriter, String> {
        for s in SPLITS {
            for sub in ["images", "force", "labels"] {
                let d = root.join(s).join(sub);
                fs::create_dir_all(&d).map_err(|e| format!("{}: {e}", d.display()))?;
                // Leftover temporaries of a killed writer.
                if let Ok(entries) = fs::read_dir(&d) {
                    for e in entries.flatten() {
                        let n = e.file_name();
                        let n = n.to_string_lossy();
                        if n.starts_with('.') && n.ends_with(".tmp") {
                            let _ = fs::remove_file(e.path());
                        }
                    }
                }
            }
        }
        let (records, complete) = read_manifest(root)?;
        let mp = root.join(MANIFEST);
        let manifest = OpenOptions::new()
            .create(true)
            .read(true)
            .write(true)
            .truncate(false)
            .open(&mp)
            .map_err(|e| format!("{}: {e}", mp.display()))?;
        // Drop a torn last line so the next one starts on a line of its own.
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
        Ok(DatasetWriter {
            root: root.to_path_buf(),
            next,
            manifest,
            written: 0,
        })
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The index the next record of `split` gets.
    pub fn next_index(&self, split: &str) -> u64 {
        self.next.get(split).copied().unwrap_or(0)
    }

    /// Records written by this writer.
    pub fn written(&self) -> u64 {
        self.written
    }

    /// Writes one record; `rec.index` is assigned here (and returned in the record).
    pub fn write(&mut self, mut rec: Record, s: &Sample) -> Result<Record, String> {
        if !SPLITS.contains(&rec.split.as_str()) {
            return Err(format!("split `{}`; expected train or test", rec.split));
        }
        rec.class = class_of(&rec.label)
            .ok_or_else(|| format!("label `{}`; expected vertical or angled", rec.label))?;
        rec.index = self.next_index(&rec.split);
        let (img, force, label) = record_paths(&self.root, &rec.split, rec.index);
        write_atomic(&img, &encode_jpeg(s.rgb, s.width, s.height, 95)?)?;
        write_atomic(&force, &npy_f32(&[s.force.len()], s.force))?;
        write_atomic(&label, &npy_i64(&[1], &[rec.class as i64 + 1]))?;
        let mut line = serde_json::to_string(&rec).map_err(|e| e.to_string())?;
        line.push('\n');
        // One write call for the whole line, appended at the end.
        use std::io::Seek;
        self.manifest
            .seek(std::io::SeekFrom::End(0))
            .map_err(|e| e.to_string())?;
        self.manifest
            .write_all(line.as_bytes())
            .and_then(|_| self.manifest.flush())
            .map_err(|e| format!("{}: {e}", self.root.join(MANIFEST).display()))?;
        self.next.insert(rec.split.clone(), rec.index + 1);
        self.written += 1;
        Ok(rec)
    }
}

// ---- reader ----------------------------------------------------------------------------------

/// A complete record read back.
pub struct Loaded {
    pub record: Record,
    pub rgb: Vec<u8>,
    pub width: usize,
    pub height: usize,
    pub force: Vec<f32>,
    /// As stored: 1-based.
    pub label_file: i64,
}

pub struct DatasetReader {
    pub root: PathBuf,
    /// Complete records, in manifest order (for a repeated (split, index) the last wins).
    pub records: Vec<Record>,
}

impl DatasetReader {
    pub fn open(root: &Path) -> Result<DatasetReader, String> {
        if !root.join(MANIFEST).exists() {
            return Err(format!("{}: no {MANIFEST}: not a dataset", root.display()));
        }
        let (all, _) = read_manifest(root)?;
        let mut by_key: BTreeMap<(String, u64), usize> = BTreeMap::new();
        let mut records: Vec<Record> = Vec::new();
        for r in all {
            match by_key.get(&(r.split.clone(), r.index)) {
                Some(&k) => records[k] = r,
                None => {
                    by_key.insert((r.split.clone(), r.index), records.len());
                    records.push(r);
                }
            }
        }
        Ok(DatasetReader {
            root: root.to_path_buf(),
            records,
        })
    }

    pub fn split(&self, split: &str) -> impl Iterator<Item = &Record> {
        let s = split.to_string();
        self.records.iter().filter(move |r| r.split == s)
    }

    pub fn find(&self, split: &str, index: u64) -> Option<&Record> {
        self.records
            .iter()
            .find(|r| r.split == split && r.index == index)
    }

    pub fn load(&self, rec: &Record) -> Result<Loaded, String> {
        let (img, force, label) = record_paths(&self.root, &rec.split, rec.index);
        let jpg = fs::read(&img).map_err(|e| format!("{}: {e}", img.display()))?;
        let (rgb, width, height) =
            decode_jpeg(&jpg).map_err(|e| format!("{}: {e}", img.display()))?;
        let force = Npy::read(&force)?.to_f32()?;
        let label_file = *Npy::read(&label)?
            .to_i64()?
            .first()
            .ok_or("empty label file")?;
        Ok(Loaded {
            record: rec.clone(),
            rgb,
            width,
            height,
            force,
            label_file,
        })
    }
}

// ---- the node ----------------------------------------------------------------------------------

/// SplitMix64, for the deterministic split choice.
pub(crate) fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

pub(crate) fn hash_str(h: u64, s: &str) -> u64 {
    s.bytes().fold(mix(h ^ 0xA5), |h, b| mix(h ^ b as u64))
}

/// Chooses test (true) or train for record number `n` of a run.
pub fn choose_test(split_seed: i64, plate: &str, seed: &str, n: u64, test_fraction: f64) -> bool {
    let h = mix(hash_str(hash_str(mix(split_seed as u64), plate), seed) ^ mix(n));
    ((h >> 11) as f64 / (1u64 << 53) as f64) < test_fraction
}

pub struct RecordSample {
    writer: DatasetWriter,
    annotator: Annotator,
    split: Option<String>,
    test_fraction: f64,
    split_seed: i64,
    plate: Option<String>,
    seed: Option<String>,
    food: Option<String>,
    n: u64,
}

impl RecordSample {
    const IMAGE: u32 = 0;
    const FORCE: u32 = 1;
    const POSE: u32 = 2;
    const DATASET: u32 = 3;
    const SPLIT: u32 = 4;
    const TEST_FRACTION: u32 = 5;
    const SPLIT_SEED: u32 = 6;
    const ANNOTATOR: u32 = 7;
    const PLATE: u32 = 8;
    const SEED: u32 = 9;
    const FOOD: u32 = 10;
    const PEAK: u32 = 11;
    const INDEX: u32 = 12;
    const LABEL: u32 = 13;
    const OUT_SPLIT: u32 = 14;

    /// A literal string port, `$VAR` read from the environment.
    fn meta(init: &Init, i: u32) -> Option<String> {
        let v = init.literal_str(i)?;
        match v.strip_prefix('$') {
            Some(var) => std::env::var(var).ok().filter(|s| !s.is_empty()),
            None => Some(v),
        }
    }
}

impl NodeImpl for RecordSample {
    fn create(init: &Init) -> Result<Self, String> {
        let dir = Self::meta(init, Self::DATASET)
            .ok_or("port `dataset` must be a literal directory (or $VAR)")?;
        let root = init.resolve_path(&dir);
        let writer = DatasetWriter::open(&root)?;
        let split = Self::meta(init, Self::SPLIT);
        if let Some(s) = &split {
            if !SPLITS.contains(&s.as_str()) {
                return Err(format!("port `split` is `{s}`; expected train or test"));
            }
        }
        let test_fraction = init.literal_f64(Self::TEST_FRACTION).unwrap_or(0.2);
        if !(0.0..=1.0).contains(&test_fraction) {
            return Err(format!("test_fraction {test_fraction} is not in [0, 1]"));
        }
        let annotator = init.service::<Annotator>(
            &init
                .literal_str(Self::ANNOTATOR)
                .unwrap_or_else(|| "annotator".into()),
        )?;
        tracing::info!(dataset = %root.display(), next_train = writer.next_index("train"), next_test = writer.next_index("test"), "recording");
        Ok(RecordSample {
            writer,
            annotator,
            split,
            test_fraction,
            split_seed: init.literal_int(Self::SPLIT_SEED).unwrap_or(0),
            plate: Self::meta(init, Self::PLATE),
            seed: Self::meta(init, Self::SEED),
            food: Self::meta(init, Self::FOOD),
            n: 0,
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
        if shape.len() != 3 || shape[2] != 3 {
            return ctx.fail(format!("image shape {shape:?}; expected [H, W, 3]"));
        }
        let Some(fw) = ctx.tensor(Self::FORCE) else {
            return ctx.fail("no force_window");
        };
        let Some(force) = fw.as_f32().map(|s| s.to_vec()) else {
            return ctx.fail("force_window is not an f32 tensor");
        };
        if fw.shape().len() != 1 || force.iter().any(|v| !v.is_finite()) {
            return ctx.fail(format!(
                "force_window shape {:?} or values not finite (the public code drops such traces)",
                fw.shape()
            ));
        }
        let Some(pose) = ctx.pose(Self::POSE) else {
            return ctx.fail("no pose");
        };
        let t = pose.translation.vector;
        let q = pose.rotation.coords; // i, j, k, w
        let point = [t.x, t.y, t.z];
        let label = match self.annotator.label_at(point) {
            Ok(l) => l,
            Err(e) => return ctx.fail(format!("annotator gave no label at {point:?}: {e}")),
        };
        let split = match &self.split {
            Some(s) => s.clone(),
            None => {
                let test = choose_test(
                    self.split_seed,
                    self.plate.as_deref().unwrap_or(""),
                    self.seed.as_deref().unwrap_or(""),
                    self.n,
                    self.test_fraction,
                );
                (if test { "test" } else { "train" }).to_string()
            }
        };
        self.n += 1;
        let rec = Record {
            index: 0,
            split,
            label,
            class: 0,
            plate: self.plate.clone(),
            seed: self.seed.clone(),
            pose: vec![t.x, t.y, t.z, q[0], q[1], q[2], q[3]],
            peak_force: ctx
                .f64(Self::PEAK)
                .or_else(|| Some(force.iter().cloned().fold(0.0f32, f32::max) as f64)),
            time: Some(ctx.now()),
            food: self.food.clone(),
        };
        let sample = Sample {
            rgb: &rgb,
            width: shape[1],
            height: shape[0],
            force: &force,
        };
        match self.writer.write(rec, &sample) {
            Ok(r) => {
                tracing::info!(split = %r.split, index = r.index, label = %r.label, "recorded sample");
                let _ = ctx.set(Self::INDEX, r.index as i64);
                let _ = ctx.set(Self::LABEL, r.label.as_str());
                let _ = ctx.set(Self::OUT_SPLIT, r.split.as_str());
                Status::Success
            }
            Err(e) => ctx.fail(format!("recording failed: {e}")),
        }
    }
}

pub fn record_sample_decl() -> NodeDecl {
    NodeDecl::new::<RecordSample>(
        "RecordSample",
        Kind::Action,
        "Asks the Annotator for the label at `pose` and appends (image, force window, label) to a dataset in the public HapticVisualNet layout ({train,test}/{images,force,labels}/%05d, manifest.jsonl); crash-safe, resumes numbering.",
    )
    .port(PortDecl::input("image", Type::Tensor, "u8 [H, W, 3] RGB post-contact image (Probe's `image`)"))
    .port(PortDecl::input("force_window", Type::Tensor, "f32 [26] force magnitudes, N (Probe's `force_window`)"))
    .port(PortDecl::input("pose", Type::Pose, "where the probe touched: the annotator labels the item there"))
    .port(PortDecl::input("dataset", Type::String, "dataset directory (literal, relative to the tree file; or $VAR)"))
    .port(PortDecl::input("split", Type::String, "train or test; unset: drawn with test_fraction").optional())
    .port(PortDecl::input("test_fraction", Type::Float, "probability of the test split when `split` is unset").default(0.2))
    .port(PortDecl::input("split_seed", Type::Int, "seed of the split choice").default(0i64))
    .port(PortDecl::input("annotator", Type::String, "annotator service").default_str("annotator"))
    .port(PortDecl::input("plate", Type::String, "manifest metadata: plate name (or $VAR)").optional())
    .port(PortDecl::input("seed", Type::String, "manifest metadata: run seed (or $VAR)").optional())
    .port(PortDecl::input("food", Type::String, "manifest metadata: the food, if someone knows it (or $VAR)").optional())
    .port(PortDecl::input("peak_force", Type::Float, "manifest metadata: Probe's peak force, N").optional())
    .port(PortDecl::output("index", Type::Int, "the record's index in its split"))
    .port(PortDecl::output("label", Type::String, "the annotator's label"))
    .port(PortDecl::output("split_out", Type::String, "the split it went to"))
}
