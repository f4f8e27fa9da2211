//! Item geometry: every food is a height field over the plate in its own frame.
//!
//! Why a height field: food rests on the plate and is approached from above, so "how high
//! is the top surface at (u, v)" answers both the contact question (how far a tine is
//! inside) and the rendering question (one mesh grown from the same function), which keeps
//! depth images and forces consistent by construction.

use crate::catalog::Shape;
use crate::rng::hash64;

/// Sampled dimensions of one item (metres) plus a per-item seed for bumps.
#[derive(Clone, Debug, PartialEq)]
pub struct ItemGeom {
    pub shape: Shape,
    /// Half extents along local u (length) and v (width), m.
    pub a: f64,
    pub b: f64,
    /// Height (thickness) above the plate, m.
    pub h: f64,
    pub seed: u64,
}

/// Smooth value noise in [-1, 1] at (x, y) (lattice units), deterministic per `seed`.
pub fn value_noise(x: f64, y: f64, seed: u64) -> f64 {
    let xi = x.floor();
    let yi = y.floor();
    let fx = x - xi;
    let fy = y - yi;
    let sx = fx * fx * (3.0 - 2.0 * fx);
    let sy = fy * fy * (3.0 - 2.0 * fy);
    let (ix, iy) = (xi as i64, yi as i64);
    let lat = |i: i64, j: i64| -> f64 {
        let h = hash64(
            seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
                ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F),
        );
        (h >> 11) as f64 * (2.0 / (1u64 << 53) as f64) - 1.0
    };
    let a = lat(ix, iy);
    let b = lat(ix + 1, iy);
    let c = lat(ix, iy + 1);
    let d = lat(ix + 1, iy + 1);
    let top = a + (b - a) * sx;
    let bot = c + (d - c) * sx;
    top + (bot - top) * sy
}

impl ItemGeom {
    /// Radius of a circle containing the footprint, m.
    pub fn bound_radius(&self) -> f64 {
        self.a.max(self.b)
    }

    /// Height of the top surface above the plate at local (u, v) (m), or None outside
    /// the footprint.
    pub fn top(&self, u: f64, v: f64) -> Option<f64> {
        let (a, b, h) = (self.a, self.b, self.h);
        match self.shape {
            Shape::Ellipsoid => {
                let r2 = (u / a).powi(2) + (v / b).powi(2);
                (r2 < 1.0).then(|| h * (1.0 - r2).sqrt())
            }
            Shape::Sphere => {
                let r = a.min(b);
                let d2 = u * u + v * v;
                (d2 < r * r).then(|| h * 0.5 + (h * 0.5) * (1.0 - d2 / (r * r)).sqrt())
            }
            Shape::Slab | Shape::Cylinder => {
                let r = ((u / a).powi(2) + (v / b).powi(2)).sqrt();
                let edge = if self.shape == Shape::Slab {
                    0.15
                } else {
                    0.06
                };
                (r < 1.0).then(|| h * ((1.0 - r) / edge).min(1.0).sqrt())
            }
            Shape::Cube => {
                let s = (u / a).abs().powi(6) + (v / b).abs().powi(6);
                (s < 1.0).then(|| h * ((1.0 - s) / 0.25).min(1.0).sqrt())
            }
            Shape::Stick => {
                if u.abs() >= a || v.abs() >= b {
                    return None;
                }
                let end = ((a - u.abs()) / b.min(a)).min(1.0);
                let across = (1.0 - (v / b).powi(2)).sqrt() * end.sqrt();
                Some(h * (0.35 + 0.65 * across) * end.sqrt().max(0.3))
            }
            Shape::Pod => {
                let r2 = (u / a).powi(2) + (v / b).powi(2);
                (r2 < 1.0).then(|| h * (1.0 - r2).powf(0.35))
            }
            Shape::Irregular => {
                let ang = v.atan2(u);
                let wob = 1.0
                    + 0.14 * value_noise(ang.cos() * 1.7 + 3.0, ang.sin() * 1.7 + 3.0, self.seed);
                let r2 = (u / (a * wob)).powi(2) + (v / (b * wob)).powi(2);
                (r2 < 1.0).then(|| {
                    let bump = 1.0 + 0.12 * value_noise(u / a * 1.5, v / b * 1.5, self.seed ^ 77);
                    h * (1.0 - r2).powf(0.45) * bump
                })
            }
            Shape::Floret => {
                let head = self.floret_head(u, v);
                let stem = self.floret_stem(u, v);
                match (head, stem) {
                    (Some(x), Some(y)) => Some(x.max(y)),
                    (x, y) => x.or(y),
                }
            }
        }
    }

    pub(crate) fn floret_head(&self, u: f64, v: f64) -> Option<f64> {
        let rh = self.b;
        let cu = self.a - rh;
        let r2 = ((u - cu) / rh).powi(2) + (v / rh).powi(2);
        (r2 < 1.0).then(|| {
            let bumps = 0.07 * value_noise(u * 900.0, v * 900.0, self.seed);
            self.h * ((1.0 - r2).sqrt() * (1.0 + bumps)).max(0.05)
        })
    }

    pub(crate) fn floret_stem(&self, u: f64, v: f64) -> Option<f64> {
        let rs = self.b * 0.38;
        if u < -self.a || u > self.a - self.b || v.abs() >= rs {
            return None;
        }
        let hs = self.h * 0.45;
        Some(hs * (0.5 + 0.5 * (1.0 - (v / rs).powi(2)).sqrt()))
    }

    /// How much of the catalog's soft surface layer is present at (u, v), 0..1.
    /// Florets: the head carries the soft florets, the stem is bare core.
    pub fn layer_weight(&self, u: f64, v: f64) -> f64 {
        if self.shape != Shape::Floret {
            return 1.0;
        }
        match (self.floret_head(u, v), self.floret_stem(u, v)) {
            (Some(hh), Some(hs)) if hs >= hh => 0.0,
            (Some(_), _) => 1.0,
            _ => 0.0,
        }
    }

    /// Thickness of the soft outer layer at (u, v) relative to the catalog's `layer_mm`.
    /// Florets: the florets are shallow where the head springs from the stem and deep at
    /// the far end of the crown, so a probe near the stem meets the firm core within the
    /// 26 ms window and one on the crown does not.
    pub fn layer_scale(&self, u: f64, v: f64) -> f64 {
        if self.shape != Shape::Floret || self.layer_weight(u, v) <= 0.0 {
            return 1.0;
        }
        let start = self.a - 2.0 * self.b;
        let t = ((u - start) / (2.0 * self.b)).clamp(0.0, 1.0);
        0.2 + t
    }

    /// Outward-facing surface normal (not normalised) from the height field, local frame.
    pub fn normal(&self, u: f64, v: f64) -> [f64; 3] {
        let e = 0.0004;
        let hc = self.top(u, v).unwrap_or(0.0);
        let hx = self.top(u + e, v).unwrap_or(0.0) - self.top(u - e, v).unwrap_or(0.0);
        let hy = self.top(u, v + e).unwrap_or(0.0) - self.top(u, v - e).unwrap_or(0.0);
        let _ = hc;
        [-hx / (2.0 * e), -hy / (2.0 * e), 1.0]
    }

    /// Footprint radius along direction `ang` (local frame), found by bisection.
    pub fn boundary(&self, ang: f64) -> f64 {
        let (c, s) = (ang.cos(), ang.sin());
        let rmax = self.bound_radius() * 1.35;
        let mut hi = rmax;
        let mut lo = 0.0;
        // Outermost inside sample on a coarse scan, then bisect outwards.
        let n = 48;
        for k in (0..=n).rev() {
            let r = rmax * k as f64 / n as f64;
            if self.top(r * c, r * s).is_some() {
                lo = r;
                hi = (rmax * (k + 1) as f64 / n as f64).min(rmax);
                break;
            }
        }
        for _ in 0..20 {
            let m = 0.5 * (lo + hi);
            if self.top(m * c, m * s).is_some() {
                lo = m;
            } else {
                hi = m;
            }
        }
        lo
    }
}
