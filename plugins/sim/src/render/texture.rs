//! Baked lookups that replace per-pixel procedural work: item albedo textures, the static
//! shadow map and the table's wood-grain noise lattice.
//!
//! Why bake: the procedural albedo of an item depends only on its local (u, v), and the
//! blob shadows of resting items only on robot-frame (x, y), so evaluating them once per
//! texel instead of once per pixel per frame moves nearly all shading cost out of the
//! frame loop. Lookups are bilinear; texel sizes are well below a pixel's footprint on
//! the plate for both cameras (see the module docs of `render`).

use super::mesh::Mesh;
use super::shade::{food_albedo_accent, Blob};
use crate::catalog::Food;
use crate::geometry::ItemGeom;
use crate::rng::hash64;
use std::sync::OnceLock;

/// Item texel edge, m.
pub const ITEM_TEXEL_M: f64 = 0.25e-3;
/// Shadow-map texel edge, m.
pub const SHADOW_TEXEL_M: f64 = 1.0e-3;

/// An item's albedo (0-255 scale, f32) over a rectangle of its local (u, v) plane.
pub struct ItemTexture {
    u0: f32,
    v0: f32,
    inv: f32,
    w: usize,
    h: usize,
    data: Vec<[f32; 3]>,
}

impl ItemTexture {
    /// Bakes `food_albedo` over the bounding rectangle of `mesh` (plus one texel).
    pub fn bake(
        food: &Food,
        base: [f64; 3],
        accent: [f64; 3],
        geom: &ItemGeom,
        damaged: bool,
        mesh: &Mesh,
    ) -> ItemTexture {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &mesh.pos {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let t = ITEM_TEXEL_M;
        let (u0, v0) = (lo[0] - t, lo[1] - t);
        let w = ((hi[0] - u0) / t).ceil() as usize + 2;
        let h = ((hi[1] - v0) / t).ceil() as usize + 2;
        let mut data = Vec::with_capacity(w * h);
        for j in 0..h {
            let v = v0 + j as f64 * t;
            for i in 0..w {
                let u = u0 + i as f64 * t;
                let layer = geom.layer_weight(u, v);
                let a =
                    food_albedo_accent(food, base, accent, geom.seed, [u, v, 0.0], layer, damaged);
                data.push([a[0] as f32, a[1] as f32, a[2] as f32]);
            }
        }
        ItemTexture {
            u0: u0 as f32,
            v0: v0 as f32,
            inv: (1.0 / t) as f32,
            w,
            h,
            data,
        }
    }

    /// Bilinear albedo at local (u, v) (clamped to the baked rectangle).
    #[inline(always)]
    pub fn sample(&self, u: f32, v: f32) -> [f32; 3] {
        let x = ((u - self.u0) * self.inv).clamp(0.0, (self.w - 2) as f32);
        let y = ((v - self.v0) * self.inv).clamp(0.0, (self.h - 2) as f32);
        let (xi, yi) = (x as usize, y as usize);
        let (fx, fy) = (x - xi as f32, y - yi as f32);
        let i = yi * self.w + xi;
        let (a, b, c, d) = (
            self.data[i],
            self.data[i + 1],
            self.data[i + self.w],
            self.data[i + self.w + 1],
        );
        let mut out = [0.0; 3];
        for k in 0..3 {
            let top = a[k] + (b[k] - a[k]) * fx;
            let bot = c[k] + (d[k] - c[k]) * fx;
            out[k] = top + (bot - top) * fy;
        }
        out
    }
}

/// Where a shadow map's texels lie: two maps on one grid sample alike where their texels
/// are equal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowGrid {
    x0: f32,
    y0: f32,
    inv: f32,
    w: usize,
    h: usize,
}

/// Product of blob shadows sampled on a grid over the blobs' combined extent; 1 outside.
pub struct ShadowMap {
    x0: f32,
    y0: f32,
    inv: f32,
    w: usize,
    h: usize,
    data: Vec<f32>,
}

impl ShadowMap {
    pub fn bake(blobs: &[Blob]) -> ShadowMap {
        if blobs.is_empty() {
            return ShadowMap {
                x0: 0.0,
                y0: 0.0,
                inv: 1.0,
                w: 0,
                h: 0,
                data: Vec::new(),
            };
        }
        let t = SHADOW_TEXEL_M;
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for b in blobs {
            let r = 2.0 / b.inv_r2.sqrt();
            lo = [lo[0].min(b.x - r), lo[1].min(b.y - r)];
            hi = [hi[0].max(b.x + r), hi[1].max(b.y + r)];
        }
        let (x0, y0) = (lo[0] - 2.0 * t, lo[1] - 2.0 * t);
        let w = ((hi[0] - x0) / t).ceil() as usize + 3;
        let h = ((hi[1] - y0) / t).ceil() as usize + 3;
        let mut data = vec![1.0f32; w * h];
        // Blob by blob over its own square, in blob order (same product as `shade::shadow`).
        for b in blobs {
            let r = 2.0 / b.inv_r2.sqrt();
            let i0 = (((b.x - r - x0) / t).floor().max(0.0)) as usize;
            let i1 = (((b.x + r - x0) / t).ceil() as usize).min(w - 1);
            let j0 = (((b.y - r - y0) / t).floor().max(0.0)) as usize;
            let j1 = (((b.y + r - y0) / t).ceil() as usize).min(h - 1);
            for j in j0..=j1 {
                let y = y0 + j as f64 * t;
                for i in i0..=i1 {
                    let x = x0 + i as f64 * t;
                    data[j * w + i] *= super::shade::shadow(std::slice::from_ref(b), x, y) as f32;
                }
            }
        }
        ShadowMap {
            x0: x0 as f32,
            y0: y0 as f32,
            inv: (1.0 / t) as f32,
            w,
            h,
            data,
        }
    }

    pub fn grid(&self) -> ShadowGrid {
        ShadowGrid {
            x0: self.x0,
            y0: self.y0,
            inv: self.inv,
            w: self.w,
            h: self.h,
        }
    }

    #[inline(always)]
    pub fn sample(&self, x: f32, y: f32) -> f32 {
        let fx = (x - self.x0) * self.inv;
        let fy = (y - self.y0) * self.inv;
        if !(fx >= 0.0
            && fy >= 0.0
            && fx < self.w.saturating_sub(1) as f32
            && fy < self.h.saturating_sub(1) as f32)
        {
            return 1.0;
        }
        let (xi, yi) = (fx as usize, fy as usize);
        let (tx, ty) = (fx - xi as f32, fy - yi as f32);
        let i = yi * self.w + xi;
        let (a, b, c, d) = (
            self.data[i],
            self.data[i + 1],
            self.data[i + self.w],
            self.data[i + self.w + 1],
        );
        let top = a + (b - a) * tx;
        let bot = c + (d - c) * tx;
        top + (bot - top) * ty
    }
}

/// Wood-grain noise of the table: `geometry::value_noise(x * 40, y * 400, 5)` with the
/// lattice values of the cell range around the cell precomputed (shared by all worlds).
pub struct TableNoise {
    lat: Vec<f32>,
}

const TN_SEED: u64 = 5;
const TN_IX0: i64 = -20; // x in [-0.5, 2.1) m
const TN_NX: usize = 104;
const TN_IY0: i64 = -600; // y in [-1.5, 1.5) m
const TN_NY: usize = 1200;

fn lattice(i: i64, j: i64) -> f32 {
    let h = hash64(
        TN_SEED
            ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F),
    );
    ((h >> 11) as f64 * (2.0 / (1u64 << 53) as f64) - 1.0) as f32
}

impl TableNoise {
    pub fn get() -> &'static TableNoise {
        static T: OnceLock<TableNoise> = OnceLock::new();
        T.get_or_init(|| {
            let mut lat = Vec::with_capacity(TN_NX * TN_NY);
            for j in 0..TN_NY as i64 {
                for i in 0..TN_NX as i64 {
                    lat.push(lattice(TN_IX0 + i, TN_IY0 + j));
                }
            }
            TableNoise { lat }
        })
    }

    /// Noise in [-1, 1] at table point (x, y), m.
    #[inline(always)]
    pub fn at(&self, x: f32, y: f32) -> f32 {
        let (x, y) = (x * 40.0, y * 400.0);
        // floor() without the libm call (|x|, |y| are far below 2^31 on any table point).
        let fl = |v: f32| -> f32 {
            let t = v as i32 as f32;
            if t > v {
                t - 1.0
            } else {
                t
            }
        };
        let (xf, yf) = (fl(x), fl(y));
        let (fx, fy) = (x - xf, y - yf);
        let sx = fx * fx * (3.0 - 2.0 * fx);
        let sy = fy * fy * (3.0 - 2.0 * fy);
        let (ix, iy) = (xf as i64, yf as i64);
        let (li, lj) = (ix - TN_IX0, iy - TN_IY0);
        let (a, b, c, d) =
            if li >= 0 && lj >= 0 && (li as usize) < TN_NX - 1 && (lj as usize) < TN_NY - 1 {
                let k = lj as usize * TN_NX + li as usize;
                (
                    self.lat[k],
                    self.lat[k + 1],
                    self.lat[k + TN_NX],
                    self.lat[k + TN_NX + 1],
                )
            } else {
                (
                    lattice(ix, iy),
                    lattice(ix + 1, iy),
                    lattice(ix, iy + 1),
                    lattice(ix + 1, iy + 1),
                )
            };
        let top = a + (b - a) * sx;
        let bot = c + (d - c) * sx;
        top + (bot - top) * sy
    }
}
