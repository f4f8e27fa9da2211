//! The dataset's on-disk format, read only: what the viewer needs and nothing of the
//! skills plugin that writes it (the public HapticVisualNet layout, see
//! plugins/skills/src/dataset.rs and docs):
//!
//! - `manifest.jsonl`: one JSON object per record (`index`, `split`, `label`, `class`,
//!   optional `plate`, `seed`, `pose`, ...); a line not ended by `\n` is a record being
//!   written and is ignored; for a repeated (split, index) the last line wins;
//! - `SPLIT/images/NNNNN.jpg` (RGB), `SPLIT/force/NNNNN.npy` (force magnitudes, N, `<f4`),
//!   `SPLIT/labels/NNNNN.npy` (`class + 1`, `<i8`).

use std::path::{Path, PathBuf};

use serde::Deserialize;

pub const MANIFEST: &str = "manifest.jsonl";

/// One manifest line (the fields the viewer shows; others are ignored).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct Record {
    pub index: u64,
    pub split: String,
    /// "vertical" or "angled".
    pub label: String,
    /// 0 vertical, 1 angled.
    pub class: u8,
    #[serde(default)]
    pub plate: Option<String>,
    #[serde(default)]
    pub seed: Option<String>,
    /// Where the probe touched: x, y, z, qx, qy, qz, qw (robot frame, m).
    #[serde(default)]
    pub pose: Vec<f64>,
}

/// A record's files read back.
pub struct Loaded {
    pub rgb: Vec<u8>,
    pub width: usize,
    pub height: usize,
    pub force: Vec<f32>,
    /// As stored: 1-based.
    pub label_file: i64,
}

pub struct Dataset {
    root: PathBuf,
    /// Complete records, in manifest order.
    records: Vec<Record>,
}

impl Dataset {
    pub fn open(root: &Path) -> Result<Dataset, String> {
        let p = root.join(MANIFEST);
        let raw = match std::fs::read(&p) {
            Ok(raw) => raw,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(format!("{}: no {MANIFEST}: not a dataset", root.display()))
            }
            Err(e) => return Err(format!("{}: {e}", p.display())),
        };
        let text = String::from_utf8_lossy(&raw);
        let complete = text.rfind('\n').map(|k| k + 1).unwrap_or(0);
        let mut records: Vec<Record> = Vec::new();
        for line in text[..complete].lines().filter(|l| !l.trim().is_empty()) {
            let Ok(r) = serde_json::from_str::<Record>(line) else {
                continue;
            };
            match records
                .iter_mut()
                .find(|o| o.split == r.split && o.index == r.index)
            {
                Some(old) => *old = r,
                None => records.push(r),
            }
        }
        Ok(Dataset {
            root: root.to_path_buf(),
            records,
        })
    }

    pub fn split<'a>(&'a self, split: &'a str) -> impl Iterator<Item = &'a Record> {
        self.records.iter().filter(move |r| r.split == split)
    }

    pub fn find(&self, split: &str, index: u64) -> Option<&Record> {
        self.records
            .iter()
            .find(|r| r.split == split && r.index == index)
    }

    pub fn load(&self, rec: &Record) -> Result<Loaded, String> {
        let dir = self.root.join(&rec.split);
        let name = |ext: &str| format!("{:05}.{ext}", rec.index);
        let img = dir.join("images").join(name("jpg"));
        let jpg = std::fs::read(&img).map_err(|e| format!("{}: {e}", img.display()))?;
        let (rgb, width, height) =
            decode_jpeg(&jpg).map_err(|e| format!("{}: {e}", img.display()))?;
        let force = read_npy(&dir.join("force").join(name("npy")), "<f4")?
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        let label_path = dir.join("labels").join(name("npy"));
        let label = read_npy(&label_path, "<i8")?;
        let label_file = label
            .first_chunk::<8>()
            .map(|b| i64::from_le_bytes(*b))
            .ok_or_else(|| format!("{}: empty label file", label_path.display()))?;
        Ok(Loaded {
            rgb,
            width,
            height,
            force,
            label_file,
        })
    }
}

fn decode_jpeg(bytes: &[u8]) -> Result<(Vec<u8>, usize, usize), String> {
    let mut d = jpeg_decoder::Decoder::new(bytes);
    let px = d.decode().map_err(|e| e.to_string())?;
    let info = d.info().ok_or("no image info")?;
    let (w, h) = (info.width as usize, info.height as usize);
    match info.pixel_format {
        jpeg_decoder::PixelFormat::RGB24 => Ok((px, w, h)),
        jpeg_decoder::PixelFormat::L8 => Ok((px.iter().flat_map(|&v| [v, v, v]).collect(), w, h)),
        f => Err(format!("pixel format {f:?} not supported")),
    }
}

/// The data of a `.npy` file (version 1-3, C order) whose dtype is `descr`, checked
/// against its shape.
fn read_npy(path: &Path, descr: &str) -> Result<Vec<u8>, String> {
    let at = |e: String| format!("{}: {e}", path.display());
    let b = std::fs::read(path).map_err(|e| at(e.to_string()))?;
    if b.len() < 10 || &b[..6] != b"\x93NUMPY" {
        return Err(at("not a .npy file (bad magic)".into()));
    }
    let (len, start) = match b[6] {
        1 => (u16::from_le_bytes([b[8], b[9]]) as usize, 10),
        2 | 3 if b.len() >= 12 => (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize, 12),
        v => return Err(at(format!(".npy version {v} not supported"))),
    };
    let header = b
        .get(start..start + len)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or_else(|| at("truncated .npy header".into()))?;
    // The header is a Python dict literal: 'descr': '<f4', 'fortran_order': False, 'shape': (n,)
    let value = |key: &str| {
        header
            .split_once(&format!("'{key}':"))
            .map(|(_, rest)| rest.trim_start())
            .ok_or_else(|| at(format!(".npy header lacks '{key}'")))
    };
    let found = value("descr")?
        .strip_prefix('\'')
        .and_then(|r| r.split('\'').next())
        .ok_or_else(|| at("bad descr".into()))?;
    if found != descr {
        return Err(at(format!("dtype {found}; expected {descr}")));
    }
    if value("fortran_order")?.starts_with("True") {
        return Err(at("Fortran order not supported".into()));
    }
    let shape = value("shape")?
        .strip_prefix('(')
        .and_then(|r| r.split(')').next())
        .ok_or_else(|| at("bad shape".into()))?;
    let mut n = 1usize;
    for d in shape.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        n = n
            .checked_mul(
                d.parse()
                    .map_err(|_| at(format!("bad shape entry `{d}`")))?,
            )
            .ok_or_else(|| at("shape too large".into()))?;
    }
    let data = &b[start + len..];
    let item: usize = descr[2..].parse().unwrap_or(1);
    if Some(data.len()) != n.checked_mul(item) {
        return Err(at(format!(
            "data is {} bytes; shape ({shape}) of {descr} needs {}",
            data.len(),
            n.saturating_mul(item)
        )));
    }
    Ok(data.to_vec())
}
