//! Surface appearance: procedural food textures, lighting and blob shadows.
//!
//! Why procedural: every item gets its own deterministic pattern from the catalog's
//! (pattern, scale, contrast, sheen) description, so two items of one food look alike but
//! not identical, and look-alikes (raw vs boiled squash, firm vs silken tofu) differ only
//! as much as the catalog says they do.

use crate::catalog::{Food, Pattern};
use crate::geometry::value_noise;
use crate::rng::{hash64, Rng};

/// Per-seed lighting of the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Lighting {
    /// Unit vector towards the main light, robot frame.
    pub dir: [f64; 3],
    pub intensity: f64,
    pub ambient: f64,
    pub tint: [f64; 3],
}

impl Lighting {
    pub fn draw(rng: &mut Rng, var: f64) -> Lighting {
        let tilt = rng.range(0.15, 0.45) * (1.0 + var);
        let az = rng.range(0.0, std::f64::consts::TAU);
        let d = [tilt * az.cos(), tilt * az.sin(), 1.0];
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let warm = rng.normal(0.0, 0.04 * var / 0.15);
        Lighting {
            dir: [d[0] / n, d[1] / n, d[2] / n],
            intensity: 0.75 * (1.0 + rng.normal(0.0, var * 0.6)).clamp(0.6, 1.4),
            ambient: 0.35 * (1.0 + rng.normal(0.0, var * 0.5)).clamp(0.6, 1.4),
            tint: [1.0 + warm, 1.0, 1.0 - warm],
        }
    }
}

/// A soft elliptical darkening on the plate and table beneath an object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Blob {
    pub x: f64,
    pub y: f64,
    pub inv_r2: f64,
    pub strength: f64,
}

pub fn shadow(blobs: &[Blob], x: f64, y: f64) -> f64 {
    let mut s = 1.0;
    for b in blobs {
        let d2 = ((x - b.x).powi(2) + (y - b.y).powi(2)) * b.inv_r2;
        if d2 < 4.0 {
            // Smooth falloff: full strength at the centre, zero at 2 radii.
            let t = 1.0 - d2 * 0.25;
            s *= 1.0 - b.strength * t * t;
        }
    }
    s
}

fn fbm(x: f64, y: f64, seed: u64) -> f64 {
    0.65 * value_noise(x, y, seed)
        + 0.35 * value_noise(x * 2.3 + 17.0, y * 2.3 - 5.0, seed ^ 0xABCD)
}

/// Albedo (0-255 RGB) of an item's surface at local (u, v, w) (metres).
pub fn food_albedo(
    food: &Food,
    base: [f64; 3],
    seed: u64,
    local: [f64; 3],
    layer: f64,
    damaged: bool,
) -> [f64; 3] {
    food_albedo_accent(food, base, food.accent, seed, local, layer, damaged)
}

/// [`food_albedo`] with the accent colour given explicitly (a sauce tints it like the base).
pub fn food_albedo_accent(
    food: &Food,
    base: [f64; 3],
    acc: [f64; 3],
    seed: u64,
    local: [f64; 3],
    layer: f64,
    damaged: bool,
) -> [f64; 3] {
    let s = food.texture_scale_mm * 1e-3;
    let (u, v, w) = (local[0], local[1], local[2]);
    let c = food.texture_contrast;
    let mix = |t: f64| -> [f64; 3] {
        let t = t.clamp(0.0, 1.0);
        [
            base[0] + (acc[0] - base[0]) * t,
            base[1] + (acc[1] - base[1]) * t,
            base[2] + (acc[2] - base[2]) * t,
        ]
    };
    let mut col = match food.pattern {
        Pattern::Smooth => {
            let n = value_noise(u / (s * 3.0), v / (s * 3.0), seed);
            let k = 1.0 + 0.25 * c * n;
            [base[0] * k, base[1] * k, base[2] * k]
        }
        Pattern::Speckle => {
            let n = value_noise(u / s, v / s, seed);
            let spot = ((n - 0.35) / 0.3).clamp(0.0, 1.0);
            mix(spot * c)
        }
        Pattern::Stripes => {
            let wob = 1.5 * value_noise(u / (s * 4.0), v / (s * 4.0), seed);
            let t = 0.5 + 0.5 * (std::f64::consts::TAU * v / s + wob).sin();
            mix(t * t * t * c)
        }
        Pattern::Fibrous => {
            let n = value_noise(u / (s * 6.0), v / (s * 0.7), seed);
            mix((0.5 + 0.5 * n) * c)
        }
        Pattern::Seeds => {
            let gx = (u / s).floor();
            let gy = (v / s).floor();
            let h = hash64(
                seed ^ ((gx as i64 as u64).wrapping_mul(73_856_093))
                    ^ ((gy as i64 as u64).wrapping_mul(19_349_663)),
            );
            let present = (h & 0xFF) < 90;
            let jx = ((h >> 8) & 0xFF) as f64 / 255.0 * 0.5 + 0.25;
            let jy = ((h >> 16) & 0xFF) as f64 / 255.0 * 0.5 + 0.25;
            let dx = u / s - gx - jx;
            let dy = v / s - gy - jy;
            let seed_here = present && dx * dx + dy * dy * 2.2 < 0.045;
            let n = value_noise(u / (s * 3.0), v / (s * 3.0), seed);
            let b = 1.0 + 0.12 * n;
            if seed_here {
                acc
            } else {
                [base[0] * b, base[1] * b, base[2] * b]
            }
        }
        Pattern::Florets => {
            if layer < 0.5 {
                // Stem: smooth, paler accent colour.
                let n = value_noise(u / (s * 5.0), v / (s * 1.5), seed);
                let k = 1.0 + 0.1 * n;
                [acc[0] * k, acc[1] * k, acc[2] * k]
            } else {
                let n = fbm(u / s, v / s, seed);
                let k = 0.72 + c * 0.55 * (0.5 + 0.5 * n);
                [base[0] * k, base[1] * k, base[2] * k]
            }
        }
        Pattern::Mottled => {
            let n = fbm(u / s, v / s, seed);
            mix((0.5 + 0.6 * n) * c)
        }
        Pattern::Net => {
            let n = value_noise(u / s, v / s, seed);
            let line = (1.0 - n.abs() / 0.12).clamp(0.0, 1.0);
            mix(line * c)
        }
    };
    // Tops catch a bit more colour saturation than sides; keeps low items readable.
    let _ = w;
    if damaged {
        let n = value_noise(u / 0.003, v / 0.003, seed ^ 99);
        let k = 0.72 + 0.1 * n;
        col = [col[0] * k, col[1] * k * 0.95, col[2] * k * 0.85];
    }
    col
}

/// Final pixel colour from albedo, normal, view direction and lighting.
pub fn light(
    albedo: [f64; 3],
    n: [f64; 3],
    view: [f64; 3],
    lt: &Lighting,
    sheen: f64,
    shade: f64,
) -> [u8; 3] {
    let nn = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-9);
    let n = [n[0] / nn, n[1] / nn, n[2] / nn];
    let ndl = (n[0] * lt.dir[0] + n[1] * lt.dir[1] + n[2] * lt.dir[2]).max(0.0);
    let diffuse = lt.ambient + lt.intensity * ndl * shade;
    let mut spec = 0.0;
    if sheen > 0.0 {
        let h = [
            lt.dir[0] + view[0],
            lt.dir[1] + view[1],
            lt.dir[2] + view[2],
        ];
        let hn = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt().max(1e-9);
        let ndh = ((n[0] * h[0] + n[1] * h[1] + n[2] * h[2]) / hn).max(0.0);
        let p = ndh * ndh;
        let p = p * p;
        let p = p * p;
        let p = p * p; // ndh^16
        spec = sheen * 200.0 * p * p * shade; // ndh^32
    }
    let mut out = [0u8; 3];
    for k in 0..3 {
        out[k] = (albedo[k] * diffuse * lt.tint[k] + spec)
            .round()
            .clamp(0.0, 255.0) as u8;
    }
    out
}

/// Lighting constants in the form the per-pixel shader uses (f32).
#[derive(Clone, Copy, Debug)]
pub(crate) struct LightF {
    pub dir: [f32; 3],
    pub ambient: f32,
    pub intensity: f32,
    pub tint: [f32; 3],
}

impl LightF {
    pub fn new(lt: &Lighting) -> Self {
        let f = |v: [f64; 3]| [v[0] as f32, v[1] as f32, v[2] as f32];
        LightF {
            dir: f(lt.dir),
            ambient: lt.ambient as f32,
            intensity: lt.intensity as f32,
            tint: f(lt.tint),
        }
    }

    /// [`light`] in f32 for a unit normal `n` and unit view vector `view`, plus a glaze
    /// (sauce or oil film): a sharp highlight lobe (exponent 256) of strength `glaze`. A
    /// film is smooth, so its sheen shows as small bright spots on curved surfaces rather
    /// than a broad wash that bleaches the tint.
    ///
    /// Without branches (both lobes computed, then chosen), so that a loop of it over a
    /// run of pixels vectorises; the operations and their order are those of the per-pixel
    /// form it replaced, so the colours are the same bit for bit.
    #[inline(always)]
    pub fn shade_glazed(
        &self,
        albedo: [f32; 3],
        n: [f32; 3],
        view: [f32; 3],
        sheen: f32,
        glaze: f32,
        shade: f32,
    ) -> [u8; 3] {
        let l = self.dir;
        let ndl = (n[0] * l[0] + n[1] * l[1] + n[2] * l[2]).max(0.0);
        let diffuse = self.ambient + self.intensity * ndl * shade;
        let h = [l[0] + view[0], l[1] + view[1], l[2] + view[2]];
        let hh = h[0] * h[0] + h[1] * h[1] + h[2] * h[2];
        let ndh = (n[0] * h[0] + n[1] * h[1] + n[2] * h[2]).max(0.0) / hh.max(1e-18).sqrt();
        let p = ndh * ndh;
        let p = p * p;
        let p = p * p;
        let p = p * p;
        let p32 = p * p;
        let p256 = p32 * p32;
        let p256 = p256 * p256;
        let p256 = p256 * p256;
        // Only a plate modifier glazes; without one the lobe is left out, not added as +0.
        let lobes = if glaze > 0.0 {
            sheen * p32 + glaze * p256
        } else {
            sheen * p32
        };
        let spec = if sheen > 0.0 || glaze > 0.0 {
            lobes * 200.0 * shade
        } else {
            0.0
        };
        // `as u8` saturates, so this is round-half-up clamped to 0..=255.
        [
            (albedo[0] * diffuse * self.tint[0] + spec + 0.5) as u8,
            (albedo[1] * diffuse * self.tint[1] + spec + 0.5) as u8,
            (albedo[2] * diffuse * self.tint[2] + spec + 0.5) as u8,
        ]
    }
}
