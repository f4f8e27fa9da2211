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

use crate::dataset::{encode_jpeg, mix, write_atomic, SPLITS};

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
        let root = tines_scratch::path("trials");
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
