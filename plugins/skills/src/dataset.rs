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
//!   [x,y,z,qx,qy,qz,qw], "point" [x,y,z], "peak_force", "time", "food",
//!   "item_height_mm"}`; `plate`, `seed`, `food` and `item_height_mm` appear only when
//!   known. The food and the item's height are the annotator's, like the label, written at
//!   data-creation time (the sim's world names them; a person asked only "hard or soft"
//!   may not; a tree's `food` port overrides): they let `tools/train/evaluate.py` report
//!   held-out accuracy per food. No node or model reads them; the robot never knows the
//!   food. Datasets recorded before they existed read as before (both absent).
//!
//! ## Crash safety
//!
//! Each file of a record is written under a temporary name (`.NAME.tmp`) and renamed into
//! place; the manifest line is appended and flushed after all three files, so **a record is
//! complete iff its manifest line exists**. On open, the writer reads the manifest, drops
//! a torn last line (no `\n`), takes per split the index after the last complete record,
//! and deletes leftover temporary files; files of a killed record that never reached the
//! manifest are simply overwritten by the next record with their index. The reader lists
//! only records in the manifest.
//!
//! ## One writer, and runs that resume
//!
//! A writer holds an exclusive lock (`flock`) on `DATASET/.lock` for as long as it is open,
//! with its pid, host, command and start time written in the file; a second writer (in
//! this process or another) is refused with the holder named. The kernel releases the
//! lock of a process that dies, so a lock left by a killed writer is taken over (its
//! stale holder line is logged and replaced); the file itself is never deleted, which
//! would let two writers lock two different files.
//!
//! A recording run is identified by its (`plate`, `seed`) metadata. `runs.jsonl` (created
//! with the dataset) holds one line per run that finished (`RecordingDone` at the end of the tree writes it, with the
//! run's record count). When a writer starts a run, records of the same (plate, seed) that
//! no finished run owns are the leftovers of a killed run: they are dropped (manifest
//! rewritten through a rename, their files deleted) and the run records again from its
//! start, so a resumed collection holds each record once. Starting a run that already
//! finished is refused: re-recording it would duplicate it. A dataset recorded before runs
//! were tracked (records but no `runs.jsonl`) takes no runs: nothing of it is dropped.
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
//! created (unset: the port counts as not given); `${VAR:-default}` gives a default.

use std::collections::BTreeMap;
use std::fs::{self, File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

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
    /// The annotated item's highest point above the plate, mm (thin banana slices).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub item_height_mm: Option<f64>,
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

pub const LOCK: &str = ".lock";
pub const RUNS: &str = "runs.jsonl";

/// Who holds a dataset's lock (the lock file's content).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Holder {
    pub pid: u32,
    pub host: String,
    pub command: String,
    /// Unix time, s.
    pub since: f64,
}

impl std::fmt::Display for Holder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "pid {} on {} (`{}`, since unix time {:.0})",
            self.pid, self.host, self.command, self.since
        )
    }
}

fn this_holder() -> Holder {
    let host = fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| fs::read_to_string("/etc/hostname"))
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "unknown host".into());
    Holder {
        pid: std::process::id(),
        host,
        command: std::env::args().collect::<Vec<_>>().join(" "),
        since: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs_f64())
            .unwrap_or(0.0),
    }
}

/// The exclusive lock on a dataset folder, held while the writer lives.
struct DatasetLock {
    file: File,
}

impl DatasetLock {
    fn take(root: &Path) -> Result<DatasetLock, String> {
        let path = root.join(LOCK);
        let io = |e: std::io::Error| format!("{}: {e}", path.display());
        let mut file = OpenOptions::new()
            .create(true)
            .read(true)
            .write(true)
            .truncate(false)
            .open(&path)
            .map_err(io)?;
        let mut before = String::new();
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let _ = file.read_to_string(&mut before);
                let who = serde_json::from_str::<Holder>(before.trim())
                    .map(|h| h.to_string())
                    .unwrap_or_else(|_| "another writer".into());
                return Err(format!(
                    "dataset {} is being written by {who}; one writer per dataset: wait for it to finish or stop it",
                    root.display()
                ));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
        }
        let _ = file.read_to_string(&mut before);
        if let Ok(h) = serde_json::from_str::<Holder>(before.trim()) {
            tracing::warn!(dataset = %root.display(), "taking over the lock of a writer that did not release it: {h} is gone");
        }
        use std::io::Seek;
        let mut line = serde_json::to_string(&this_holder()).map_err(|e| e.to_string())?;
        line.push('\n');
        file.set_len(0)
            .and_then(|_| file.seek(std::io::SeekFrom::Start(0)).map(|_| ()))
            .and_then(|_| file.write_all(line.as_bytes()))
            .and_then(|_| file.flush())
            .map_err(io)?;
        Ok(DatasetLock { file })
    }
}

impl Drop for DatasetLock {
    fn drop(&mut self) {
        // Empty means "released cleanly"; the flock goes with the file.
        let _ = self.file.set_len(0);
    }
}

/// One line of `runs.jsonl`: a recording run that finished.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunDone {
    pub plate: String,
    pub seed: String,
    /// Records the run wrote.
    pub records: u64,
}

/// The finished runs of the dataset at `root` (complete lines only).
pub fn finished_runs(root: &Path) -> Vec<RunDone> {
    let text = fs::read_to_string(root.join(RUNS)).unwrap_or_default();
    let complete = text.rfind('\n').map(|k| k + 1).unwrap_or(0);
    text[..complete]
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

pub struct DatasetWriter {
    root: PathBuf,
    next: BTreeMap<String, u64>,
    manifest: File,
    written: u64,
    /// The run being recorded, (plate, seed), and its records so far.
    run: Option<(String, String, u64)>,
    _lock: DatasetLock,
}

impl DatasetWriter {
    /// Opens (creating if needed) the dataset at `root` and continues its numbering.
    pub fn open(root: &Path) -> Result<DatasetWriter, String> {
        fs::create_dir_all(root).map_err(|e| format!("{}: {e}", root.display()))?;
        let lock = DatasetLock::take(root)?;
        // A manifest rewrite (`begin_run`) killed before its rename.
        let _ = fs::remove_file(root.join(format!(".{MANIFEST}.tmp")));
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
        // A new dataset tracks its runs from the start; one recorded before runs were
        // tracked (records, no runs.jsonl) cannot tell a killed run from a finished one.
        let runs = root.join(RUNS);
        if records.is_empty() && !runs.exists() {
            File::create(&runs).map_err(|e| format!("{}: {e}", runs.display()))?;
        }
        Ok(DatasetWriter {
            root: root.to_path_buf(),
            next: next_indices(&records),
            manifest,
            written: 0,
            run: None,
            _lock: lock,
        })
    }

    /// Starts recording run (`plate`, `seed`): refused when that run already finished;
    /// records a killed attempt at it left behind are dropped first. Returns how many.
    pub fn begin_run(&mut self, plate: &str, seed: &str) -> Result<u64, String> {
        if let Some((p, s, _)) = &self.run {
            if p == plate && s == seed {
                return Ok(0);
            }
            return Err(format!(
                "this writer is recording plate {p} seed {s}; finish it before starting plate {plate} seed {seed}"
            ));
        }
        if !self.root.join(RUNS).exists() {
            return Err(format!(
                "{} was recorded before runs were tracked (it has records but no {RUNS}), so a killed run cannot be told from a finished one; record into a new folder",
                self.root.display()
            ));
        }
        if let Some(r) = finished_runs(&self.root)
            .into_iter()
            .find(|r| r.plate == plate && r.seed == seed)
        {
            return Err(format!(
                "plate {plate} seed {seed} is already recorded in {} ({} records); recording it again would duplicate them",
                self.root.display(),
                r.records
            ));
        }
        // Kept lines are copied as they are: parsing and printing floats again could
        // change their last digit.
        let mp = self.root.join(MANIFEST);
        let raw = fs::read_to_string(&mp).map_err(|e| format!("{}: {e}", mp.display()))?;
        let complete = raw.rfind('\n').map(|k| k + 1).unwrap_or(0);
        let mut text = String::new();
        let (mut left, mut keep) = (Vec::new(), Vec::new());
        for line in raw[..complete].lines().filter(|l| !l.trim().is_empty()) {
            let Ok(r) = serde_json::from_str::<Record>(line) else {
                continue;
            };
            if r.plate.as_deref() == Some(plate) && r.seed.as_deref() == Some(seed) {
                left.push(r);
            } else {
                text.push_str(line);
                text.push('\n');
                keep.push(r);
            }
        }
        if !left.is_empty() {
            write_atomic(&mp, text.as_bytes())?;
            self.manifest = OpenOptions::new()
                .read(true)
                .write(true)
                .open(&mp)
                .map_err(|e| format!("{}: {e}", mp.display()))?;
            for r in &left {
                let (a, b, c) = record_paths(&self.root, &r.split, r.index);
                for f in [a, b, c] {
                    let _ = fs::remove_file(f);
                }
            }
            self.next = next_indices(&keep);
            tracing::warn!(dataset = %self.root.display(), plate, seed, dropped = left.len(), "dropped the records of an unfinished run of this plate and seed; recording it again from the start");
        }
        self.run = Some((plate.to_string(), seed.to_string(), 0));
        Ok(left.len() as u64)
    }

    /// Marks the run begun last as finished (a line in `runs.jsonl`).
    pub fn finish_run(&mut self) -> Result<RunDone, String> {
        let (plate, seed, records) = self
            .run
            .take()
            .ok_or("no recording run was started (RecordSample needs plate and seed)")?;
        let done = RunDone {
            plate,
            seed,
            records,
        };
        let p = self.root.join(RUNS);
        let mut line = serde_json::to_string(&done).map_err(|e| e.to_string())?;
        line.push('\n');
        let mut f = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&p)
            .map_err(|e| format!("{}: {e}", p.display()))?;
        f.write_all(line.as_bytes())
            .and_then(|_| f.sync_data())
            .map_err(|e| format!("{}: {e}", p.display()))?;
        Ok(done)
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
        if let Some((_, _, n)) = &mut self.run {
            *n += 1;
        }
        Ok(rec)
    }
}

/// Per split, the index after the last of `records`.
fn next_indices(records: &[Record]) -> BTreeMap<String, u64> {
    let mut next: BTreeMap<String, u64> = SPLITS.iter().map(|s| (s.to_string(), 0)).collect();
    for r in records {
        let n = next.entry(r.split.clone()).or_insert(0);
        *n = (*n).max(r.index + 1);
    }
    next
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

// ---- shared by the recording nodes ----------------------------------------------------------------------------------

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

pub(crate) type SharedWriter = std::sync::Arc<std::sync::Mutex<DatasetWriter>>;

/// The writer of the dataset at `root`, shared by every node of this process that writes
/// it (RecordSample, RecordingDone): one lock holder per dataset, even within a tree.
pub(crate) fn shared_writer(root: &Path) -> Result<SharedWriter, String> {
    use std::sync::{Arc, Mutex, Weak};
    static OPEN: Mutex<Vec<(PathBuf, Weak<Mutex<DatasetWriter>>)>> = Mutex::new(Vec::new());
    fs::create_dir_all(root).map_err(|e| format!("{}: {e}", root.display()))?;
    let key = root
        .canonicalize()
        .map_err(|e| format!("{}: {e}", root.display()))?;
    let mut open = OPEN.lock().unwrap_or_else(|e| e.into_inner());
    open.retain(|(_, w)| w.strong_count() > 0);
    if let Some(w) = open
        .iter()
        .find(|(k, _)| *k == key)
        .and_then(|(_, w)| w.upgrade())
    {
        return Ok(w);
    }
    let w = Arc::new(Mutex::new(DatasetWriter::open(&key)?));
    open.push((key, Arc::downgrade(&w)));
    Ok(w)
}

pub(crate) fn lock_writer(w: &SharedWriter) -> std::sync::MutexGuard<'_, DatasetWriter> {
    w.lock().unwrap_or_else(|e| e.into_inner())
}
