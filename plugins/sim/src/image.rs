//! Image containers and PNG output.
//!
//! Why plain row-major buffers: they match what a camera driver hands over (HxWx3 u8 RGB,
//! HxW f32 depth in metres) and what the perception side converts to tensors, with no
//! image-library types leaking into the service interfaces.

use std::io::BufWriter;
use std::path::Path;

/// 8-bit RGB, row-major, `data.len() == width * height * 3`.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    pub data: Vec<u8>,
}

/// Depth along the optical axis in metres, row-major; 0 = no return.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthImage {
    pub width: u32,
    pub height: u32,
    pub data: Vec<f32>,
}

impl RgbImage {
    pub fn new(width: u32, height: u32) -> Self {
        RgbImage {
            width,
            height,
            data: vec![0; (width * height * 3) as usize],
        }
    }

    pub fn get(&self, x: u32, y: u32) -> [u8; 3] {
        let i = ((y * self.width + x) * 3) as usize;
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }

    /// Square (or rectangular) crop; the rectangle is clamped to the image.
    pub fn crop(&self, x0: u32, y0: u32, w: u32, h: u32) -> RgbImage {
        let x0 = x0.min(self.width.saturating_sub(1));
        let y0 = y0.min(self.height.saturating_sub(1));
        let w = w.min(self.width - x0);
        let h = h.min(self.height - y0);
        let mut out = RgbImage::new(w, h);
        for y in 0..h {
            let src = (((y0 + y) * self.width + x0) * 3) as usize;
            let dst = (y * w * 3) as usize;
            out.data[dst..dst + (w * 3) as usize]
                .copy_from_slice(&self.data[src..src + (w * 3) as usize]);
        }
        out
    }

    /// Bilinear resize.
    pub fn resize(&self, w: u32, h: u32) -> RgbImage {
        if w == self.width && h == self.height {
            return self.clone();
        }
        let mut out = RgbImage::new(w, h);
        let sx = self.width as f64 / w as f64;
        let sy = self.height as f64 / h as f64;
        for y in 0..h {
            let fy = ((y as f64 + 0.5) * sy - 0.5).clamp(0.0, (self.height - 1) as f64);
            let y0 = fy.floor() as u32;
            let y1 = (y0 + 1).min(self.height - 1);
            let ty = fy - y0 as f64;
            for x in 0..w {
                let fx = ((x as f64 + 0.5) * sx - 0.5).clamp(0.0, (self.width - 1) as f64);
                let x0 = fx.floor() as u32;
                let x1 = (x0 + 1).min(self.width - 1);
                let tx = fx - x0 as f64;
                let (a, b, c, d) = (
                    self.get(x0, y0),
                    self.get(x1, y0),
                    self.get(x0, y1),
                    self.get(x1, y1),
                );
                let o = ((y * w + x) * 3) as usize;
                for k in 0..3 {
                    let top = a[k] as f64 * (1.0 - tx) + b[k] as f64 * tx;
                    let bot = c[k] as f64 * (1.0 - tx) + d[k] as f64 * tx;
                    out.data[o + k] = (top * (1.0 - ty) + bot * ty).round() as u8;
                }
            }
        }
        out
    }

    pub fn write_png(&self, path: impl AsRef<Path>) -> std::io::Result<()> {
        let f = std::fs::File::create(path)?;
        let mut enc = png::Encoder::new(BufWriter::new(f), self.width, self.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(std::io::Error::other)?;
        w.write_image_data(&self.data)
            .map_err(std::io::Error::other)
    }

    /// FNV-1a hash of the pixels (for determinism checks).
    pub fn hash(&self) -> u64 {
        let mut h: u64 = 0xCBF2_9CE4_8422_2325;
        for b in &self.data {
            h ^= *b as u64;
            h = h.wrapping_mul(0x0100_0000_01B3);
        }
        h
    }
}

impl DepthImage {
    pub fn get(&self, x: u32, y: u32) -> f32 {
        self.data[(y * self.width + x) as usize]
    }

    /// 16-bit grayscale PNG in millimetres (the RealSense convention).
    pub fn write_png_mm(&self, path: impl AsRef<Path>) -> std::io::Result<()> {
        let f = std::fs::File::create(path)?;
        let mut enc = png::Encoder::new(BufWriter::new(f), self.width, self.height);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Sixteen);
        let mut bytes = Vec::with_capacity(self.data.len() * 2);
        for d in &self.data {
            let mm = (d * 1000.0).round().clamp(0.0, 65535.0) as u16;
            bytes.extend_from_slice(&mm.to_be_bytes());
        }
        let mut w = enc.write_header().map_err(std::io::Error::other)?;
        w.write_image_data(&bytes).map_err(std::io::Error::other)
    }

    /// False-colour rendering between `near` and `far` metres (near = warm, far = cool).
    pub fn colourise(&self, near: f32, far: f32) -> RgbImage {
        let mut out = RgbImage::new(self.width, self.height);
        for (i, d) in self.data.iter().enumerate() {
            let c = if *d <= 0.0 {
                [0, 0, 0]
            } else {
                let t = ((d - near) / (far - near)).clamp(0.0, 1.0);
                let r = (255.0 * (1.0 - t)).round() as u8;
                let g = (255.0 * (1.0 - (2.0 * t - 1.0).abs())).round() as u8;
                let b = (255.0 * t).round() as u8;
                [r, g, b]
            };
            out.data[i * 3..i * 3 + 3].copy_from_slice(&c);
        }
        out
    }
}
