//! `tines-dataset-view DATASET [--split train|test] [--index N] [--out rec.png]`
//!
//! Draws one record of a dataset written by `RecordSample` (read by its own reader of
//! the format, [`dataset`], not the skills plugin) (the public HapticVisualNet
//! layout) as a PNG: the post-contact image (scaled ×2) beside its force curve, force
//! magnitude in N against the sample number (1 kHz: ms from contact onset), on the paper's
//! 0-12 N axis (values above 12 N are clipped at the top and marked red). A bar above the
//! image gives the label: green = vertical, orange = angled. Also prints the record's
//! manifest line and its force values.

use std::path::PathBuf;
use std::process::ExitCode;

mod dataset;

use dataset::Dataset;

const SCALE: usize = 2;
const PLOT_W: usize = 440;
const MARGIN: usize = 36;
const BAR: usize = 14;
const Y_MAX: f32 = 12.0;

struct Canvas {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

impl Canvas {
    fn new(w: usize, h: usize) -> Canvas {
        Canvas {
            w,
            h,
            px: vec![255; w * h * 3],
        }
    }

    fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let k = (y as usize * self.w + x as usize) * 3;
            self.px[k..k + 3].copy_from_slice(&c);
        }
    }

    fn rect(&mut self, x0: usize, y0: usize, w: usize, h: usize, c: [u8; 3]) {
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                self.set(x as i64, y as i64, c);
            }
        }
    }

    /// A line of width `t` (Bresenham, with a square pen).
    fn line(&mut self, (x0, y0): (f32, f32), (x1, y1): (f32, f32), t: i64, c: [u8; 3]) {
        let (mut x, mut y) = (x0.round() as i64, y0.round() as i64);
        let (xe, ye) = (x1.round() as i64, y1.round() as i64);
        let (dx, dy) = ((xe - x).abs(), -(ye - y).abs());
        let (sx, sy) = (if x < xe { 1 } else { -1 }, if y < ye { 1 } else { -1 });
        let mut err = dx + dy;
        loop {
            for oy in -(t / 2)..=(t - 1) / 2 {
                for ox in -(t / 2)..=(t - 1) / 2 {
                    self.set(x + ox, y + oy, c);
                }
            }
            if x == xe && y == ye {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    /// Digits (and '.') in a 3×5 pixel font, scaled by `s`, top-left at (x, y).
    fn text(&mut self, x: usize, y: usize, s: usize, txt: &str, c: [u8; 3]) {
        const GLYPHS: [(char, [u8; 5]); 11] = [
            ('0', [7, 5, 5, 5, 7]),
            ('1', [2, 6, 2, 2, 7]),
            ('2', [7, 1, 7, 4, 7]),
            ('3', [7, 1, 7, 1, 7]),
            ('4', [5, 5, 7, 1, 1]),
            ('5', [7, 4, 7, 1, 7]),
            ('6', [7, 4, 7, 5, 7]),
            ('7', [7, 1, 1, 1, 1]),
            ('8', [7, 5, 7, 5, 7]),
            ('9', [7, 5, 7, 1, 7]),
            ('.', [0, 0, 0, 0, 2]),
        ];
        for (k, ch) in txt.chars().enumerate() {
            let Some((_, rows)) = GLYPHS.iter().find(|(g, _)| *g == ch) else {
                continue;
            };
            for (r, bits) in rows.iter().enumerate() {
                for col in 0..3 {
                    if bits & (4 >> col) != 0 {
                        self.rect(x + k * 4 * s + col * s, y + r * s, s, s, c);
                    }
                }
            }
        }
    }

    fn save(&self, path: &PathBuf) -> Result<(), String> {
        let f = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(f), self.w as u32, self.h as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header().map_err(|e| e.to_string())?;
        wr.write_image_data(&self.px).map_err(|e| e.to_string())
    }
}

fn draw(rgb: &[u8], iw: usize, ih: usize, force: &[f32], label: &str) -> Canvas {
    let img_w = iw * SCALE;
    let img_h = ih * SCALE;
    let h = img_h + BAR + 2 * MARGIN;
    let w = MARGIN + img_w + MARGIN + PLOT_W + MARGIN;
    let mut c = Canvas::new(w, h);
    let colour = if label == "vertical" {
        [40, 160, 60]
    } else {
        [230, 130, 20]
    };
    c.rect(MARGIN, MARGIN, img_w, BAR - 4, colour);
    let top = MARGIN + BAR;
    for y in 0..img_h {
        for x in 0..img_w {
            let k = ((y / SCALE) * iw + x / SCALE) * 3;
            c.set(
                (MARGIN + x) as i64,
                (top + y) as i64,
                [rgb[k], rgb[k + 1], rgb[k + 2]],
            );
        }
    }
    // Plot area.
    let px0 = MARGIN + img_w + MARGIN + 16;
    let pw = PLOT_W - 16;
    let py0 = top;
    let ph = img_h;
    let grey = [200, 200, 200];
    let black = [0, 0, 0];
    let yof = |f: f32| py0 as f32 + ph as f32 * (1.0 - f.clamp(0.0, Y_MAX) / Y_MAX);
    let n = force.len().max(2);
    let xof = |i: usize| px0 as f32 + pw as f32 * i as f32 / (n - 1) as f32;
    for t in 0..=6 {
        let f = t as f32 * 2.0;
        let y = yof(f);
        c.line((px0 as f32, y), ((px0 + pw) as f32, y), 1, grey);
        c.text(px0 - 14, y as usize - 4, 2, &format!("{}", t * 2), black);
    }
    for i in (0..n).step_by(5) {
        let x = xof(i);
        c.line((x, py0 as f32), (x, (py0 + ph) as f32), 1, grey);
        c.text(x as usize - 3, py0 + ph + 6, 2, &format!("{i}"), black);
    }
    c.line(
        (px0 as f32, py0 as f32),
        (px0 as f32, (py0 + ph) as f32),
        2,
        black,
    );
    c.line(
        (px0 as f32, (py0 + ph) as f32),
        ((px0 + pw) as f32, (py0 + ph) as f32),
        2,
        black,
    );
    for i in 1..force.len() {
        c.line(
            (xof(i - 1), yof(force[i - 1])),
            (xof(i), yof(force[i])),
            3,
            [30, 80, 200],
        );
    }
    for (i, f) in force.iter().enumerate() {
        let col = if *f > Y_MAX {
            [220, 0, 0]
        } else {
            [30, 80, 200]
        };
        let (x, y) = (xof(i) as i64, yof(*f) as i64);
        for o in -3..=3 {
            c.set(x + o, y, col);
            c.set(x, y + o, col);
        }
    }
    c
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let mut dataset = None;
    let (mut split, mut index, mut out) = ("train".to_string(), 0u64, PathBuf::from("record.png"));
    while let Some(a) = args.next() {
        let mut val = |what: &str| args.next().ok_or(format!("{what} needs a value"));
        match a.as_str() {
            "--split" => split = val("--split")?,
            "--index" => {
                index = val("--index")?
                    .parse()
                    .map_err(|_| "--index takes a number")?
            }
            "--out" => out = PathBuf::from(val("--out")?),
            "-h" | "--help" => {
                println!("usage: tines-dataset-view DATASET [--split train|test] [--index N] [--out rec.png]");
                return Ok(());
            }
            s if s.starts_with('-') => return Err(format!("unknown option {s}")),
            s => dataset = Some(PathBuf::from(s)),
        }
    }
    let dataset = dataset.ok_or(
        "usage: tines-dataset-view DATASET [--split train|test] [--index N] [--out rec.png]",
    )?;
    let r = Dataset::open(&dataset)?;
    let rec = r.find(&split, index).ok_or_else(|| {
        format!(
            "no complete record {split}/{index:05} in {} ({} in {split})",
            dataset.display(),
            r.split(&split).count()
        )
    })?;
    let l = r.load(rec)?;
    println!("{}", serde_line(rec));
    println!(
        "force (N): {}",
        l.force
            .iter()
            .map(|f| format!("{f:.2}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    println!("label file: {} (1-based)", l.label_file);
    draw(&l.rgb, l.width, l.height, &l.force, &rec.label).save(&out)?;
    println!("wrote {}", out.display());
    Ok(())
}

fn serde_line(r: &dataset::Record) -> String {
    format!(
        "{}/{:05}: label {} (class {}), plate {}, seed {}, pose {:?}",
        r.split,
        r.index,
        r.label,
        r.class,
        r.plate.as_deref().unwrap_or("-"),
        r.seed.as_deref().unwrap_or("-"),
        r.pose
            .iter()
            .map(|v| (v * 1e4).round() / 1e4)
            .collect::<Vec<_>>()
    )
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tines-dataset-view: {e}");
            ExitCode::from(2)
        }
    }
}
